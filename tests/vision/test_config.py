"""The configuration file: lossless in both encodings, refuses bad input, saves atomically."""

from __future__ import annotations

import dataclasses
import os
import re
import struct
import zlib

import pytest

from common import atomic
from hal import CameraSettings
from vision.config import (
    ColourClass,
    Config,
    Rect,
    default_config,
    from_binary,
    from_toml,
    load_config,
    save_config,
    to_binary,
    to_toml,
)
from vision.errors import ConfigError

RICH = Config(
    camera=CameraSettings(exposure=82, gain=16, hue=-20, auto_exposure=False, hflip=True),
    colours=(
        ColourClass("red", 5, (340, 20), (77, 212), (81, 171)),
        ColourClass("orange", 0, (10, 33), (160, 240), (95, 232)),
    ),
    white_reference=Rect(280, 20, 80, 40),
    ignore=(Rect(0, 400, 640, 80), Rect(10, 10, 5, 5)),
)


def test_packaged_default_is_valid_and_has_the_soccer_classes():
    config = default_config()
    assert {"orange", "green", "white", "yellow", "sky_blue"} <= set(config.names)
    assert config.camera.auto_exposure is False
    assert config.white_reference is not None


@pytest.mark.parametrize(
    "config", [RICH, default_config(), Config()], ids=["rich", "default", "empty"]
)
def test_toml_binary_toml_is_identical(config):
    text = to_toml(config)
    again = to_toml(from_binary(to_binary(from_toml(text))))
    assert again == text
    assert from_toml(text) == dataclasses.replace(
        config, colours=tuple(sorted(config.colours, key=lambda c: c.bit))
    )


def test_colour_classes_are_sorted_by_bit_and_hue_wraps():
    config = from_toml(to_toml(RICH))
    assert config.names == ("orange", "red")
    import numpy as np

    hsv = np.array([[350, 100, 100], [10, 100, 100], [180, 100, 100]])
    assert config.colour("red").contains(hsv).tolist() == [True, True, False]


def test_files_round_trip_in_both_encodings(tmp_path):
    save_config(RICH, tmp_path / "a.toml")
    save_config(load_config(tmp_path / "a.toml"), tmp_path / "a.bin")
    save_config(load_config(tmp_path / "a.bin"), tmp_path / "b.toml")
    assert (tmp_path / "a.toml").read_bytes() == (tmp_path / "b.toml").read_bytes()
    assert len((tmp_path / "a.bin").read_bytes()) < len((tmp_path / "a.toml").read_bytes())


GOOD = to_toml(RICH)


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (("[camera]", "[camera]\nshutter = 3"), r"camera: unknown key 'shutter'; the keys "),
        (
            ("hue = [340, 20]", "hue = [400, 20]"),
            r"colours.red.hue\[0\]: 400 is out of range"
            r" 0..359",
        ),
        (
            ("saturation = [77, 212]", "saturation = [212, 77]"),
            r"colours.red.saturation: minimum 212 is above maximum 77; swap them",
        ),
        (("bit = 5", "bit = 0"), r"colours.red.bit: bit 0 is already used by 'orange'"),
        (("bit = 5", "bit = 9"), r"colours.red.bit: 9 is out of range 0..7"),
        (("value = [81, 171]", "value = 81"), r"colours.red.value: 81 is not a \[minimum"),
        (("version = 2", "version = 3"), r"version: unsupported version 3; .*newer release"),
        (("hflip = true", "hflip = 1"), r"camera.hflip: 1 is not true or false"),
        (("exposure = 82", 'exposure = "high"'), r"camera.exposure: 'high' is not an integer"),
        (("[colours.red]", "[colours.Red]"), r"colours.Red: 'Red' is not a valid class name"),
        (("width = 80", "width = 0"), r"white_reference.width: 0 is out of range 1..65535"),
        (
            ("[white_reference]", "[white_reference]\ndepth = 1"),
            r"white_reference: unknown key 'depth'",
        ),
        (("format = ", "formats = "), r"top level: unknown key 'formats'"),
        (("exposure = 82", "exposure = "), r"not valid TOML"),
    ],
)
def test_bad_toml_is_refused_naming_file_field_and_fix(edit, expected):
    old, new = edit
    assert old in GOOD
    with pytest.raises(ConfigError, match=r"^my\.toml: " + expected):
        from_toml(GOOD.replace(old, new, 1), "my.toml")


def test_more_than_eight_classes_is_refused():
    extra = "".join(
        f"\n[colours.c{i}]\nbit = {i}\nhue = [0, 1]\nsaturation = [0, 1]\nvalue = [0, 1]\n"
        for i in range(9)
    )
    with pytest.raises(ConfigError, match="9 classes; the index image has 8 bits"):
        from_toml(to_toml(Config()) + extra, "x.toml")


def test_binary_refuses_corruption_truncation_bad_magic_and_version():
    blob = to_binary(RICH)
    flipped = bytearray(blob)
    flipped[20] ^= 0x01
    with pytest.raises(ConfigError, match="checksum mismatch"):
        from_binary(bytes(flipped), "robot.bin")
    with pytest.raises(ConfigError, match="truncated"):
        from_binary(blob[:-5], "robot.bin")
    with pytest.raises(ConfigError, match="bad magic"):
        from_binary(b"JUNK" + blob[4:], "robot.bin")
    newer = bytearray(blob)
    newer[4:6] = struct.pack("<H", 3)
    body = bytes(newer[:-4])
    newer[-4:] = struct.pack("<I", zlib.crc32(body))
    with pytest.raises(ConfigError, match="version 3, this release reads versions 1, 2"):
        from_binary(bytes(newer), "robot.bin")


def test_binary_with_valid_checksum_but_bad_content_is_still_validated():
    bad = Config(colours=(ColourClass("x", 0, (0, 10), (9, 3), (0, 1)),))
    blob = to_binary(bad)  # the encoder does not validate; the decoder must
    with pytest.raises(
        ConfigError, match=re.escape("colours.x.saturation: minimum 9 is above maximum 3")
    ):
        from_binary(blob, "robot.bin")


def test_unreadable_or_unknown_files_are_refused(tmp_path):
    with pytest.raises(ConfigError, match=re.escape("missing.toml: cannot read")):
        load_config(tmp_path / "missing.toml")
    junk = tmp_path / "junk.toml"
    junk.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(ConfigError, match="neither TOML text nor a binary"):
        load_config(junk)
    with pytest.raises(ConfigError, match=re.escape("unknown config suffix '.yaml'")):
        save_config(RICH, tmp_path / "c.yaml")


def test_a_crash_during_save_leaves_the_old_file_intact(tmp_path, monkeypatch):
    path = tmp_path / "nao.toml"
    save_config(RICH, path)
    before = path.read_bytes()

    def crash(src, dst):
        raise OSError(5, "Input/output error")  # power lost before the rename

    monkeypatch.setattr(atomic.os, "replace", crash)
    with pytest.raises(ConfigError, match=r"cannot write .*the old file, if any, is unchanged"):
        save_config(default_config(), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nao.toml"]  # no temporary left


def test_a_crash_while_writing_the_data_leaves_the_old_file_intact(tmp_path, monkeypatch):
    path = tmp_path / "nao.bin"
    save_config(RICH, path)
    before = path.read_bytes()
    real_fsync = os.fsync
    calls = []

    def dying_fsync(fd):
        calls.append(fd)
        raise KeyboardInterrupt  # killed half-way

    monkeypatch.setattr(atomic.os, "fsync", dying_fsync)
    with pytest.raises(KeyboardInterrupt):
        save_config(default_config(), path)
    monkeypatch.setattr(atomic.os, "fsync", real_fsync)
    assert calls and path.read_bytes() == before
    assert load_config(path) == load_config(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nao.bin"]


def test_save_keeps_the_file_mode(tmp_path):
    path = tmp_path / "nao.toml"
    save_config(RICH, path)
    path.chmod(0o640)
    save_config(default_config(), path)
    assert path.stat().st_mode & 0o777 == 0o640
