"""A config that knows its camera: settings fitted to the camera at hand, the camera they were
calibrated on recorded (format version 2, which still reads version 1), and one line when they
are applied to another camera."""

from __future__ import annotations

import dataclasses
import re

import pytest

import hal
from camera_ctl.cli import main as camctl
from vision.camera_fit import camera_record, fit_settings, mismatch
from vision.cli import main as vision
from vision.config import (
    CameraRecord,
    default_config,
    default_config_text,
    from_binary,
    from_toml,
    load_config,
    to_binary,
    to_toml,
)

UVC = "uvc:///dev/video0?emulate=1&scenario=static-ball"
NAO = "nao:///dev/video0?emulate=1"


def test_a_webcam_gets_the_controls_it_has_and_keeps_its_own_white_balance():
    with hal.open_camera(UVC) as camera:
        fitted, left = fit_settings(camera.control_info(), default_config().camera)
        assert left == ["red_balance", "blue_balance", "hue", "auto_gain", "hflip", "vflip"]
        assert fitted.auto_white_balance is True and fitted.red_balance is None
        assert fitted.exposure == default_config().camera.exposure
        # Said to be another camera's, the picture controls are left to this one as well.
        config = default_config()
        _, left = fit_settings(
            camera.control_info(), config.camera, config.calibrated_on, camera.info
        )
        assert {"brightness", "contrast", "saturation", "sharpness"} <= set(left)
        camera.apply(fitted)  # every value is in the webcam's ranges


def test_a_value_out_of_the_cameras_range_is_still_refused():
    with hal.open_camera(UVC) as camera:
        fitted, _ = fit_settings(camera.control_info(), hal.CameraSettings(exposure=10**6))
        with pytest.raises(hal.ControlError, match="exposure"):
            camera.apply(fitted)


def test_the_packaged_config_says_it_was_made_on_the_simulator():
    record = default_config().calibrated_on
    assert record is not None and record.backend == "sim"
    with hal.open_camera("sim://spl") as camera:
        assert mismatch(record, camera) is None
    with hal.open_camera(NAO) as camera:
        assert "NAO V3 camera (OV7670) (nao, nao-v3)" in mismatch(record, camera)


def test_other_control_ranges_are_a_mismatch_too():
    with hal.open_camera("sim://spl") as camera:
        record = camera_record(camera)
        narrower = dataclasses.replace(
            record, ranges=tuple((n, lo, 100 if n == "gain" else hi) for n, lo, hi in record.ranges)
        )
        assert "gain 0..100 there, 0..255 here" in mismatch(narrower, camera)


def test_the_record_round_trips_and_version_1_files_load():
    config = dataclasses.replace(
        default_config(),
        calibrated_on=CameraRecord("nao", "NAO V3 camera (OV7670)", "nao-v3", (("gain", 0, 127),)),
    )
    text = to_toml(config)
    assert from_toml(text) == config and to_toml(from_binary(to_binary(config))) == text
    v1 = re.sub(r"\n# The camera these.*?(?=\n# Where)", "", default_config_text(), flags=re.S)
    v1 = v1.replace("version = 2", "version = 1")
    old = from_toml(v1, "old.toml")
    assert old.calibrated_on is None and old.colours == default_config().colours
    with pytest.raises(Exception, match="needs format version 2"):
        from_toml(default_config_text().replace("version = 2", "version = 1"), "mixed.toml")


def test_vision_run_on_a_webcam_names_what_it_leaves_once(capsys):
    assert vision(["run", "--camera", UVC, "--frames", "2"]) == 0
    err = capsys.readouterr().err.splitlines()
    left = [line for line in err if "not on this camera" in line]
    assert left == [
        "vision: not on this camera, left to the camera: red_balance, blue_balance, "
        "brightness, contrast, saturation, hue, sharpness, auto_gain, hflip, vflip"
    ]
    assert sum("were calibrated on simulated NAO V3 camera (sim)" in line for line in err) == 1
    assert vision(["run", "--camera", UVC, "--frames", "2", "--force"]) == 0
    assert "calibrated on" not in capsys.readouterr().err


def test_calibrate_then_run_on_the_emulated_nao_finds_the_ball(tmp_path, capsys):
    config = tmp_path / "nao.toml"
    assert (
        camctl(["calibrate", "--camera", f"{NAO}&scenario=white-card", "--config", str(config)])
        == 0
    )
    record = load_config(config).calibrated_on
    assert (record.backend, record.card) == ("nao", "NAO V3 camera (OV7670)")
    assert dict((n, (lo, hi)) for n, lo, hi in record.ranges)["exposure"] == (0, 1023)
    capsys.readouterr()
    for scenario, frames, needed in (("static-ball", 40, 0.95), ("walk-to-ball", 60, 0.90)):
        code = vision(
            [
                "run",
                "--camera",
                f"{NAO}&scenario={scenario}",
                "--config",
                str(config),
                "--frames",
                str(frames),
            ]
        )
        out = capsys.readouterr()
        assert code == 0 and "calibrated on" not in out.err  # it is this camera's config now
        seen = int(re.search(r"ball in (\d+)", out.out).group(1))
        assert seen >= needed * frames, (scenario, seen)


@pytest.mark.parametrize(
    "uri",
    [
        "nao:///dev/video0?emulate=1&scenario=static-ball",
        "nao://?layout=v4&emulate=1&scenario=static-ball",
        "uvc:///dev/video0?emulate=1&scenario=static-ball",
    ],
    ids=["nao-v3", "nao-v4", "uvc"],
)
def test_every_applying_command_runs_on_every_emulated_camera(tmp_path, capsys, uri):
    """What the README says they print: one line for what is left to the camera (where
    anything is), one for the camera the settings were made on, then their own output."""
    commands = [
        ["run", "--camera", uri, "--frames", "3"],
        ["capture", "--camera", uri, "--frames", "1", "--out", str(tmp_path / "c")],
        [
            "record",
            "--camera",
            uri,
            "--frames",
            "2",
            "--out",
            str(tmp_path / "r.mcap"),
            "--config",
            "vision/data/default.toml",
        ],
    ]
    for words in commands:
        assert vision(words) == 0, words
        out = capsys.readouterr()
        lines = out.err.splitlines()
        assert sum("not on this camera, left to the camera:" in line for line in lines) <= 1
        assert (
            sum("were calibrated on simulated NAO V3 camera (sim)" in line for line in lines) == 1
        )
    assert (
        camctl(
            [
                "calibrate",
                "--camera",
                uri.replace("static-ball", "white-card"),
                "--config",
                str(tmp_path / "cam.toml"),
            ]
        )
        == 0
    )
    assert "written to" in capsys.readouterr().out
