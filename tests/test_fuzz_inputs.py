"""Fuzzing what comes in from files, URIs, callers and peers: the config (TOML text and binary),
camera URIs, control values, team-comm datagrams, RtDB block files and values, and the frame
server's WebSocket requests. Every input ends in the project's own error type with a one-line
message (or a documented close code), never another exception; a config that loads saves and
loads back the same.

Bounded so the suite stays quick; ``python benchmarks/fuzz.py --minutes N`` runs the same
properties for longer.
"""

from __future__ import annotations

import logging

import hypothesis.strategies as st
import pytest
from hypothesis import HealthCheck, given, settings

from rtdb import RtDB
from tests.fuzz_properties import (
    binary_config_bytes,
    check_binary_config,
    check_config_text,
    check_control_values,
    check_damaged_block,
    check_rtdb_put,
    check_server_message,
    check_team_datagram,
    check_uri,
    config_texts,
    control_updates,
    rtdb_damage,
    rtdb_values,
    server_messages,
    team_datagrams,
    team_schema,
    uris,
)
from tests.vision.serving import background_server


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


@given(team_datagrams())
@settings(max_examples=300, deadline=None)
def test_team_datagrams(case):
    check_team_datagram(case)


@pytest.fixture(scope="module")
def rtdb_directory(tmp_path_factory):
    return str(tmp_path_factory.mktemp("rtdb"))


@given(damage=rtdb_damage())
@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
def test_damaged_rtdb_blocks(rtdb_directory, damage):
    check_damaged_block(rtdb_directory, damage)


@pytest.fixture(scope="module")
def database(tmp_path_factory):
    with RtDB.open(team_schema(), 1, directory=tmp_path_factory.mktemp("put")) as db:
        yield db


@given(name=st.sampled_from(["ball", "state", "walls"]), value=rtdb_values)
@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
def test_rtdb_put_values(database, name, value):
    check_rtdb_put(database, name, value)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with background_server(record_dir=tmp_path_factory.mktemp("recordings")) as running:
        yield running


@given(text=server_messages())
@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
def test_frame_server_requests(server, text, caplog):
    caplog.set_level(logging.ERROR)  # each closed connection is logged, as it should be
    check_server_message(server, text)
