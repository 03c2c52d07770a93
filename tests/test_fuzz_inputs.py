"""Fuzzing what comes in from files, URIs and callers: the config (TOML text and binary), camera
URIs and control values. Every input ends in the project's own error type with a one-line
message, never another exception; and a config that loads saves and loads back the same.

Bounded so the suite stays quick; ``python benchmarks/fuzz.py --minutes N`` runs the same
properties for longer.
"""

from __future__ import annotations

import hypothesis.strategies as st
from hypothesis import given, settings

from tests.fuzz_properties import (
    binary_config_bytes,
    check_binary_config,
    check_config_text,
    check_control_values,
    check_uri,
    config_texts,
    control_updates,
    uris,
)


@given(config_texts())
@settings(max_examples=300, deadline=None)
def test_config_text(text):
    check_config_text(text)


@given(binary_config_bytes())
@settings(max_examples=300, deadline=None)
def test_binary_config(blob):
    check_binary_config(blob)


@given(uris())
@settings(max_examples=300, deadline=None)
def test_camera_uris(text):
    check_uri(text)


@given(control_updates())
@settings(max_examples=300, deadline=None)
def test_control_values(update):
    check_control_values(update)


@given(st.text(max_size=40))
@settings(max_examples=100, deadline=None)
def test_any_text_as_a_uri(text):
    check_uri(text)
