"""One choice of loops and start settings (``camera_ctl.loops``) for the one-shot calibration
and the daemon: on each kind of emulated camera both run the same loops, write the same kind of
controls and leave the same auto modes."""

from __future__ import annotations

import contextlib
import dataclasses

import pytest
import v4l2

import hal
from camera_ctl.calibrate import calibrate
from camera_ctl.continuous import ContinuousCalibration
from camera_ctl.errors import CameraControlError
from camera_ctl.loops import choose_loops
from camera_ctl.tuning import load_tuning
from hal.emulated import devices
from hal.emulated.kernel import EmulatedKernel
from hal.syscalls import installed
from vision.config import default_config

SCENE = "scenario=white-card"


@contextlib.contextmanager
def webcam_without_white_balance():
    """The real UVC backend on an emulated webcam that has no white-balance temperature."""
    temperature = v4l2.V4L2_CID_WHITE_BALANCE_TEMPERATURE
    plain = dataclasses.replace(
        devices.UVC_WEBCAM,
        controls=tuple(c for c in devices.UVC_WEBCAM.controls if c.cid != temperature),
        to_source=lambda v: devices.UVC_WEBCAM.to_source({**v, temperature: 4500}),
    )
    kernel = EmulatedKernel()
    devices.add_uvc(kernel, source=f"sim://spl?{SCENE}", profile=plain)
    with installed(kernel), hal.open_camera("uvc:///dev/video0") as camera:
        yield camera


KINDS = {
    "gains": (lambda: hal.open_camera(f"nao:///dev/video0?emulate=1&{SCENE}"), {"red_balance"}),
    "temperature": (
        lambda: hal.open_camera(f"uvc:///dev/video0?emulate=1&{SCENE}"),
        {"white_balance_temperature"},
    ),
    "none": (webcam_without_white_balance, set()),
}


@pytest.mark.parametrize("kind", list(KINDS))
def test_calibrate_and_the_daemon_run_the_same_loops_on_each_kind_of_camera(kind):
    opened, white_controls = KINDS[kind]
    config, tuning = default_config(), load_tuning()
    with opened() as camera:
        infos = camera.control_info()
        assert choose_loops(infos).white == kind
        result = calibrate(camera, config, tuning)
        one_shot = {k for r in result.trace for k in r["written"]}
    with opened() as camera:
        daemon = ContinuousCalibration(camera.control_info(), config, tuning)
        camera.apply(daemon.start_settings(config))
        continuous: set[str] = set()
        for _ in range(25):
            writes = daemon.step(camera.capture())
            continuous |= set(writes)
            camera.apply(writes)
        started = camera.settings
    assert daemon.status()["loops"] == choose_loops(infos).describe()
    white = {"red_balance", "blue_balance", "white_balance_temperature"}
    assert one_shot & white >= white_controls and continuous & white >= white_controls
    assert one_shot & white == continuous & white  # the same white loop, or none in both
    # the same auto modes: the camera's own white balance on only where no loop balances it
    assert result.settings.auto_white_balance == started.auto_white_balance == (kind == "none")


def test_no_white_reference_leaves_the_white_balance_to_the_camera():
    infos = {
        "exposure": object(),
        "gain": object(),
        "red_balance": object(),
        "blue_balance": object(),
        "auto_white_balance": object(),
    }
    assert choose_loops(infos).white == "gains"
    assert choose_loops(infos, white_reference=False).white == "none"
    assert choose_loops(infos, white_reference=False).manual(infos)["auto_white_balance"] is True
    with pytest.raises(CameraControlError, match="no gain control: leave it in auto mode"):
        choose_loops({"exposure": object()})
