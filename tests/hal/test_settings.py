from __future__ import annotations

import re

import pytest

from hal import CameraSettings, ControlError, ControlInfo, check_settings


def test_unset_controls_are_left_out_and_merge_keeps_the_base():
    base = CameraSettings(exposure=10, gain=3, hflip=True)
    update = CameraSettings(gain=7)
    assert update.as_dict() == {"gain": 7}
    assert update.merged_over(base) == CameraSettings(exposure=10, gain=7, hflip=True)


def test_from_mapping_and_replace_refuse_unknown_names():
    with pytest.raises(ControlError, match="'iso'"):
        CameraSettings.from_mapping({"iso": 100})
    with pytest.raises(ControlError, match="'iso'"):
        CameraSettings().replace(iso=100)


def test_control_info_checks_range_grid_and_type():
    info = ControlInfo("exposure", 0, 1023, 2, 100)
    assert info.check(4) == 4
    with pytest.raises(ControlError, match=re.escape("out of range 0..1023 in steps of 2")):
        info.check(1024)
    with pytest.raises(ControlError, match="not on the grid"):
        info.check(3)
    with pytest.raises(ControlError, match="takes an integer"):
        info.check(4.0)
    with pytest.raises(ControlError, match="takes an integer"):
        info.check(True)


def test_check_settings_names_the_device_and_its_controls():
    infos = {"gain": ControlInfo("gain", 0, 127)}
    with pytest.raises(
        ControlError, match="webcam has no control 'exposure'; its controls are: gain"
    ):
        check_settings(CameraSettings(exposure=5), infos, "webcam")
