"""Each input that once escaped as a raw exception or a traceback, as found by the hardening
review: now the project's own error, on one line, and nothing lost or left behind."""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import replace
from pathlib import Path

import pytest

import hal
from vision.cli import main as vision
from vision.config import (
    ConfigError,
    default_config,
    from_binary,
    from_toml,
    save_config,
    to_binary,
)

HEAD = 'format = "humanoid-vision-config"\nversion = 2\n'


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (HEAD + "[[colours]]\nbit = 1\n", "colours: expected a table of colour classes"),
        (HEAD + "colours = 5\n", "colours: expected a table of colour classes, found int"),
        ("a = " + "[" * 3000 + "]" * 3000, "nested too deeply"),
        (HEAD + "gain = " + "9" * 4400 + "\n", "a number of more than 4300 digits"),
        (
            HEAD + '[colours."ball\\n"]\nbit = 0\nhue = [1, 2]\nsaturation = [1, 2]\n'
            "value = [1, 2]\n",
            "is not a valid class name",
        ),
    ],
    ids=["array-of-tables", "number", "deep", "huge-integer", "newline-name"],
)
def test_bad_config_text_is_one_config_error(text, message):
    with pytest.raises(ConfigError, match=message) as caught:
        from_toml(text, "bad.toml")
    assert "\n" not in str(caught.value)


def test_saving_through_a_symlinked_config_writes_the_file_it_points_to(tmp_path):
    # Issue 29, item 4: the save replaced the link with a regular file, and the file it
    # pointed to, which other tools load, was left unchanged.
    from vision.config import load_config

    shared = tmp_path / "team" / "vision.toml"
    shared.parent.mkdir()
    save_config(default_config(), shared)
    link = tmp_path / "robot.toml"
    link.symlink_to(Path("team") / "vision.toml")  # relative, as users make them
    config = default_config()
    ball = replace(config.colour("orange"), hue=(1, 9))
    changed = replace(
        config, colours=tuple(ball if c.name == "orange" else c for c in config.colours)
    )
    save_config(changed, link)
    assert link.is_symlink() and os.readlink(link) == str(Path("team") / "vision.toml")
    assert load_config(shared).colour("orange").hue == (1, 9)
    assert not [p for p in tmp_path.rglob("*.tmp")]


def test_a_path_with_a_nul_byte_is_a_config_error():
    from vision.config import load_config

    with pytest.raises(ConfigError, match="not a usable path"):
        load_config("conf\x00ig.toml")


def test_a_binary_config_with_a_class_twice_is_refused():
    blob = bytearray(to_binary(default_config()))
    payload = blob[12:-4]
    # Rename the second class to the first one's name (both are five letters long here).
    names = [c.name.encode() for c in default_config().colours]
    first, second = names[0], next(n for n in names[1:] if len(n) == len(names[0]))
    payload = payload.replace(second, first, 1) if payload.count(first) == 1 else payload
    body = bytes(blob[:12]) + bytes(payload)
    blob = body + struct.pack("<I", zlib.crc32(body))
    with pytest.raises(ConfigError, match="appears twice"):
        from_binary(blob, "twice.bin")


def test_config_commands_print_one_line_not_a_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(HEAD + "colours = 5\n")
    assert vision(["config", "show", str(bad)]) == 1
    assert vision(["config", "convert", str(bad), str(tmp_path / "out.bin")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("vision: error: ") for line in err)
    assert not (tmp_path / "out.bin").exists()


def test_a_save_cleans_up_what_killed_saves_left_and_nothing_else(tmp_path):
    target = tmp_path / "vision.toml"
    dead = tmp_path / ".vision.toml.999999.abcd1234.tmp"  # no such process
    alive = tmp_path / f".vision.toml.{os.getpid()}.efgh5678.tmp"  # a save under way
    foreign = tmp_path / ".vision.toml.notes.tmp"  # not of the save's naming
    for path in (dead, alive, foreign):
        path.write_text("half a config")
    save_config(default_config(), target)
    assert not dead.exists() and alive.exists() and foreign.exists()
    assert target.read_text().startswith("# Vision configuration")


@pytest.mark.parametrize(
    "uri",
    ["sim://[spl", "sim://spl＃x", "sim://spl?seed=-1", "sim://spl:99999999", "sim://maze?seed=-1"],
)
def test_malformed_uris_are_camera_uri_errors(uri):
    with pytest.raises(hal.CameraUriError) as caught:
        hal.open_camera(uri)
    assert "\n" not in str(caught.value)


def test_vision_run_on_a_malformed_uri_is_one_line(capsys):
    assert vision(["run", "--camera", "sim://[spl", "--frames", "1"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is malformed" in err[0]


def test_control_updates_with_odd_keys_are_control_errors():
    with hal.open_camera("sim://spl") as camera:
        with pytest.raises(hal.ControlError, match="unknown camera control 'foo', 1"):
            camera.apply({1: 2, "foo": 3})
