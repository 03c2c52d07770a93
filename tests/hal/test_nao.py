"""The NAO backend on the emulated NAO: camera select over I2C, per-camera settings, the V4
layout, and the vision pipeline on its frames."""

from __future__ import annotations

import errno

import pytest
import smbus2
import v4l2

import hal
from hal.emulated.devices import add_nao
from hal.emulated.i2c import EmulatedSMBus


def test_auto_modes_are_off_at_start_and_lower_camera_upright(emulated_nao):
    with hal.open_camera("nao:///dev/video0") as camera:
        assert camera.selected == "lower"
        s = camera.settings
        assert (s.auto_exposure, s.auto_gain, s.auto_white_balance) == (False, False, False)
        assert (s.hflip, s.vflip) == (False, False)
    assert emulated_nao.board.writes[0] == (220, (2,))


def test_select_switches_over_i2c_and_flips_the_upper_camera(emulated_nao):
    video = emulated_nao.video
    with hal.open_camera("nao:///dev/video0") as camera:
        camera.select("upper")
        assert emulated_nao.board.writes[-1] == (220, (1,))
        frame = camera.capture()
        assert frame.camera == "upper"
        shown = video.recent[frame.sequence]  # the simulated camera's frame behind it
        assert shown.camera == "upper"
        assert (shown.settings.hflip, shown.settings.vflip) == (True, True)
        assert camera.last_switch_s is not None and camera.last_switch_s > 0
        camera.select("lower")
        assert emulated_nao.board.writes[-1] == (220, (2,))
        shown = video.recent[camera.capture().sequence]
        assert (shown.camera, shown.settings.hflip) == ("lower", False)


def test_each_camera_keeps_its_own_settings_across_switches(emulated_nao):
    values = emulated_nao.video.values
    with hal.open_camera("nao:///dev/video0") as camera:
        camera.apply({"exposure": 300})
        camera.select("upper")
        camera.apply({"exposure": 700})
        camera.select("lower")
        assert camera.settings.exposure == 300
        assert values[v4l2.V4L2_CID_EXPOSURE] == 300  # written to the driver again
        camera.select("upper")
        assert camera.settings.exposure == 700
        assert values[v4l2.V4L2_CID_HFLIP] == 1


def test_a_board_older_than_v3_is_refused_and_nothing_leaks(emulated_kernel):
    add_nao(emulated_kernel, version=1)
    with pytest.raises(hal.DeviceError, match=r"reports version 1 \(register 170\)"):
        hal.open_camera("nao:///dev/video0")
    assert emulated_kernel.open_fds == 0


def test_no_board_on_the_bus_is_reported(emulated_nao):
    emulated_nao.kernel.node("/dev/i2c-0").chips.clear()
    with pytest.raises(hal.DeviceError, match="no NAO camera board at I2C address 8"):
        hal.open_camera("nao:///dev/video0")
    assert emulated_nao.kernel.open_fds == 0


def test_no_i2c_adapter_points_to_the_v4_layout(emulated_kernel):
    add_nao(emulated_kernel, layout="v4")
    with pytest.raises(hal.DeviceError, match=r"i2c-0.*layout=v4"):
        hal.open_camera("nao:///dev/video0")
    with hal.open_camera("nao://?layout=v4") as camera:
        assert camera.info.cameras == ("lower", "upper")


def test_v4_layout_streams_from_the_selected_cameras_device(emulated_kernel):
    robot = add_nao(emulated_kernel, layout="v4")
    top, bottom = robot.videos["/dev/video0"], robot.videos["/dev/video1"]
    with hal.open_camera("nao://?layout=v4&camera=upper") as camera:
        camera.capture()
        assert (top.frames_served, bottom.frames_served) == (1, 0)
        assert camera.settings.hflip is True
        camera.select("lower")
        camera.capture()
        assert (top.frames_served, bottom.frames_served) == (1, 1)
        assert camera.settings.hflip is False
        assert "red_balance" in camera.missing_controls()  # V4: colour temperature instead
    assert emulated_kernel.open_fds == 0


def test_the_i2c_emulator_answers_smbus2_as_the_kernel_does(emulated_nao):
    with EmulatedSMBus("/dev/i2c-0", kernel=emulated_nao.kernel) as bus:
        assert isinstance(bus, smbus2.SMBus)
        assert bus.read_byte_data(8, 170) == 2
        bus.write_block_data(8, 220, [1, 0])
        assert emulated_nao.board.selected == "upper"
        with pytest.raises(OSError) as err:
            bus.read_byte_data(9, 170)
        assert err.value.errno == errno.ENXIO
        with pytest.raises(OSError) as err:
            bus.write_block_data(8, 220, [3, 0])
        assert err.value.errno == errno.EIO
    assert emulated_nao.kernel.open_fds == 0


def test_the_vision_pipeline_finds_the_ball_on_nao_frames(emulated_kernel):
    from vision.config import default_config
    from vision.pipeline import Pipeline

    robot = add_nao(emulated_kernel, source="sim://spl?scenario=static-ball&seed=2")
    config = default_config()
    pipeline = Pipeline(config, "nao-soccer")
    # The packaged config's exposure is in the simulated camera's units (0-255); the NAO
    # driver's run 0-1023 and its gain 0-127.
    s = config.camera
    with hal.open_camera("nao:///dev/video0") as camera:
        camera.apply(s.replace(exposure=round(s.exposure * 1023 / 255), gain=s.gain // 2))
        errors = []
        for _ in range(12):
            frame = camera.capture()
            truth = robot.video.recent[frame.sequence].truth
            ball = pipeline.process(frame.yuyv).ball
            assert ball is not None
            u, v = truth.ball_center_px
            errors.append(max(abs(ball.centre[0] - u / 2), abs(ball.centre[1] - v / 2)))
    assert max(errors) < 2.0  # index-image pixels


def test_the_v3_start_up_inits_the_sensor_and_sets_the_standard_before_the_format(emulated_nao):
    video = emulated_nao.video
    with hal.open_camera("nao:///dev/video0") as camera:
        assert camera.v3_started == ["V4L2_CID_CAM_INIT", "VIDIOC_S_STD"]
        camera.capture()
    assert video.standard == 0x08000000  # 640x480
    assert video.values[v4l2.V4L2_CID_BASE + 33] == 0


def test_a_driver_without_the_v3_extensions_is_a_warning_not_an_error(emulated_kernel, caplog):
    import dataclasses

    from hal.emulated import devices

    plain = dataclasses.replace(devices.NAO_V3, standards=())
    original = devices.NAO_V3
    devices.NAO_V3 = plain
    try:
        add_nao(emulated_kernel)
    finally:
        devices.NAO_V3 = original
    with hal.open_camera("nao:///dev/video0") as camera:
        camera.capture()
    assert "VIDIOC_S_STD failed" in caplog.text


def test_short_or_flagged_frames_never_reach_the_caller(emulated_nao):
    video = emulated_nao.video
    with hal.open_camera("nao:///dev/video0") as camera:
        first = camera.capture()
        video.damage_frames(["short", "error", "short"])
        frame = camera.capture()
        assert camera.device.damaged == 3
        shown = video.recent[frame.sequence]
        assert (frame.yuyv == shown.yuyv).all()  # the whole next good frame
        assert frame.sequence > first.sequence + 3


def test_the_fixture_covers_cameras_opened_in_other_threads(emulated_nao):
    import threading

    seen = {}

    def worker():
        with hal.open_camera("nao:///dev/video0") as camera:
            seen["frame"] = camera.capture()

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join(timeout=10)
    assert seen["frame"].sequence in emulated_nao.video.recent  # the emulated device's frame


def test_emulate_shows_the_scenario_through_the_sensor_the_uri_names():
    import numpy as np

    def frame(extra):
        with hal.open_camera(f"nao:///dev/video0?emulate=1&scenario=static-ball{extra}") as cam:
            return cam.capture().yuyv

    clean, real = frame(""), frame("&sensor=nao-v3")
    assert not np.array_equal(clean, real)
    assert np.array_equal(clean, frame("&sensor=default"))
    with pytest.raises(hal.CameraUriError, match="sensor"):
        hal.open_camera("nao:///dev/video0?sensor=nao-v3")  # only with emulate=1
    with pytest.raises(hal.CameraUriError, match="sensor"):
        hal.open_camera("nao:///dev/video0?emulate=1&sensor=nao-v9")
