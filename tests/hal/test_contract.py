"""The contract every camera backend keeps; each test runs against each backend: the simulated
camera, the real NAO (V3 and V4 layouts) and UVC backends on the emulated kernel devices, the
OpenCV fallback, and the replay of a recording."""

from __future__ import annotations

import numpy as np
import pytest

import hal
from hal.recording import Recorder

#: Backends with controls, and backends without (a webcam read through OpenCV, a recording).
WITH_CONTROLS = [
    "sim://spl?scenario=static-ball&seed=3",
    "nao:///dev/video0?emulate=1&seed=3",
    "nao://?emulate=1&layout=v4&seed=3",
    "nao:///dev/video0?emulate=1&zero_copy=1&buffers=2",
    "uvc:///dev/video0?emulate=1&seed=3",
]
WITHOUT_CONTROLS = [
    "uvc:///dev/video0?emulate=1&opencv=1",
    "file://{recording}?rate=fast",
]
BACKENDS = WITH_CONTROLS + WITHOUT_CONTROLS


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """Frames from both cameras of the simulated NAO, recorded."""
    path = tmp_path_factory.mktemp("recording") / "run.mcap"
    with (
        hal.open_camera("sim://spl?scenario=static-ball&seed=3") as cam,
        Recorder(path, cam.info) as rec,
    ):
        for name in ("lower", "upper"):
            cam.select(name)
            for _ in range(6):
                rec.write(cam.capture())
    return path


def opened(uri: str, recording):
    return hal.open_camera(uri.format(recording=recording))


@pytest.fixture(params=BACKENDS)
def camera(request, recording):
    with opened(request.param, recording) as cam:
        yield cam


@pytest.fixture(params=WITH_CONTROLS)
def controlled(request, recording):
    with opened(request.param, recording) as cam:
        assert cam.control_info(), f"{request.param} is listed as having controls"
        yield cam


@pytest.fixture(params=WITHOUT_CONTROLS)
def uncontrolled(request, recording):
    with opened(request.param, recording) as cam:
        yield cam


def test_is_a_camera(camera):
    assert isinstance(camera, hal.Camera)
    assert camera.info.width > 0 and camera.info.height > 0
    assert camera.selected in camera.info.cameras


def test_frames_are_packed_yuyv_with_increasing_sequence_and_time(camera):
    frames = [camera.capture(timeout=2.0) for _ in range(3)]
    for f in frames:
        assert f.yuyv.dtype == np.uint8
        assert f.yuyv.shape == (camera.info.height, 2 * camera.info.width)
        assert (f.width, f.height) == (camera.info.width, camera.info.height)
        assert f.camera == camera.selected
    assert [f.sequence for f in frames] == sorted({f.sequence for f in frames})
    assert frames[0].timestamp_ns < frames[1].timestamp_ns < frames[2].timestamp_ns


def test_control_info_covers_the_vocabulary_and_defaults_are_in_range(camera):
    infos = camera.control_info()
    assert set(infos) <= set(hal.CONTROL_NAMES)
    for name, info in infos.items():
        assert info.name == name
        assert info.minimum <= info.default <= info.maximum
        assert info.step >= 1


def test_written_settings_read_back_and_reach_frames(controlled):
    camera = controlled
    infos = camera.control_info()
    numeric = [n for n, i in infos.items() if not i.is_boolean and not n.startswith("auto")]
    manual = {n: False for n in ("auto_exposure", "auto_gain", "auto_white_balance") if n in infos}
    name = numeric[0]
    value = infos[name].minimum + infos[name].step
    camera.apply({**manual, name: value})
    assert getattr(camera.settings, name) == value
    frames = [camera.capture() for _ in range(4)]
    assert getattr(frames[-1].settings, name) == value


def test_out_of_range_value_is_refused_naming_control_value_and_range(controlled):
    camera = controlled
    name, info = next((n, i) for n, i in camera.control_info().items() if not i.is_boolean)
    before = camera.settings
    with pytest.raises(hal.ControlError) as err:
        camera.apply({name: info.maximum + 1})
    text = str(err.value)
    assert name in text and str(info.maximum + 1) in text
    assert f"{info.minimum}..{info.maximum}" in text
    assert camera.settings == before


def test_unknown_control_is_refused_listing_the_known_ones(camera):
    with pytest.raises(hal.ControlError, match="known controls: exposure, gain"):
        camera.apply({"shutter_speed": 3})


def test_switch_given_a_number_is_refused(controlled):
    camera = controlled
    name = next(n for n, i in camera.control_info().items() if i.is_boolean)
    with pytest.raises(hal.ControlError, match="true or false"):
        camera.apply({name: 1})


def test_select_accepts_its_cameras_and_refuses_others(camera):
    for name in camera.info.cameras:
        camera.select(name)
        assert camera.selected == name
        assert camera.capture().camera == name
    with pytest.raises(hal.CameraSelectError, match="unknown camera 'middle'"):
        camera.select("middle")


def test_closed_camera_refuses_to_capture(camera):
    camera.close()
    with pytest.raises(hal.CameraClosedError):
        camera.capture()


def test_a_backend_without_controls_refuses_every_write(uncontrolled):
    assert uncontrolled.control_info() == {}
    with pytest.raises(hal.ControlError, match="exposure"):
        uncontrolled.apply({"exposure": 10})
