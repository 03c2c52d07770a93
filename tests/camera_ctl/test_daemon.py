"""The calibration daemon: re-converges after a lighting step, holds still in band, obeys its
control socket, stops cleanly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

import hal
from camera_ctl.continuous import ContinuousCalibration
from camera_ctl.errors import ServiceError
from camera_ctl.service import send, serve
from camera_ctl.tuning import load_tuning
from vision.config import default_config


def run(camera, calibration, frames):
    log = []
    for _ in range(frames):
        frame = camera.capture()
        writes = calibration.step(frame)
        if writes:
            camera.apply(writes)
        log.append((frame.sequence, calibration.last_stats.soft_msv, calibration.state, writes))
    return log


@pytest.fixture(scope="module")
def imx219_tuning():
    """What camctl identify + camctl tune make for the imx219-class module."""
    from camera_ctl.design import tune
    from camera_ctl.identify import excite, identify

    with hal.open_camera("sim://spl?scenario=white-card&sensor=imx219&report=written") as cam:
        observations, delays = excite(cam, default_config())
        found = identify(observations, delays, cam.control_info(), cam.info.fps)
    return tune(found.plant, load_tuning())[0]


@pytest.mark.parametrize("white", ["none", "lut"])
@pytest.mark.parametrize("sensor", ["default", "imx219"])
def test_light_halving_and_doubling_back_in_band_quickly_without_oscillation(
    white, sensor, imx219_tuning
):
    config = default_config()
    tuning = imx219_tuning if sensor == "imx219" else load_tuning()
    uri = f"sim://spl?scenario=lighting-step&seed=2&sensor={sensor}&report=written"
    with hal.open_camera(uri) as camera:
        camera.apply(config.camera)
        calibration = ContinuousCalibration(camera.control_info(), config, tuning, white=white)
        log = run(camera, calibration, 180)  # the light halves at 60, doubles back at 120
    band = tuning.exposure.band
    in_band = [abs(msv - tuning.exposure.target) <= band for _, msv, _, _ in log]
    for step in (60, 120):
        after = in_band[step + 1 : step + 60]
        back = after.index(True)
        assert back <= 6
        crossings = sum(a != b for a, b in zip(after[back:], after[back + 1 :], strict=False))
        assert crossings <= 1
        assert "converged" in [state for _, _, state, _ in log[step + 1 : step + 20]]
    # No writes while converged, and none at all in the steady first half once settled.
    assert not any(writes for _, _, state, writes in log if state == "converged")
    assert not any(writes for seq, _, _, writes in log if 15 <= seq < 60)


def test_a_light_change_is_noticed_where_the_msv_hardly_moves(imx219_tuning):
    """On a camera that leaves its black level in, halving the light moves the MSV by less than
    the wide band; the linear light level, with the model's black level removed, halves."""
    config = default_config()
    uri = "sim://spl?scenario=lighting-step&sensor=imx219&report=written"
    with hal.open_camera(uri) as camera:
        camera.apply(config.camera)
        calibration = ContinuousCalibration(camera.control_info(), config, imx219_tuning)
        log = run(camera, calibration, 64)
        msv_before, msv_after = log[58][1], log[60][1]
    assert abs(msv_after - msv_before) < imx219_tuning.daemon.msv_leave  # the MSV alone: no
    assert "searching" in [state for _, _, state, _ in log[60:64]]


def test_the_lut_white_holds_while_the_white_class_is_not_its_reference():
    config = default_config()
    with hal.open_camera("sim://spl?scenario=lighting-step&seed=0") as camera:
        camera.apply(config.camera)
        calibration = ContinuousCalibration(
            camera.control_info(), config, load_tuning(), white="lut"
        )
        log = run(camera, calibration, 61)
        status = calibration.status()
    # The frame the light halves, the class keeps only its brightest pixels: no white
    # reference that frame, so the white balance writes nothing but exposure and gain.
    assert "holding the white balance" in status["white"]
    assert calibration.last_stats.u is None
    assert set(log[-1][3]) <= {"exposure", "gain"}


def test_a_control_the_camera_refuses_is_named_once_and_left_alone(tmp_path, capsys):
    config = default_config()

    class ReadOnlyBrightness:
        """A camera that lists brightness but will not take it (a read-only V4L2 control)."""

        def __init__(self, camera):
            self.camera, self.refusals = camera, 0

        def __getattr__(self, name):
            return getattr(self.camera, name)

        def apply(self, settings):
            values = settings.as_dict() if hasattr(settings, "as_dict") else dict(settings)
            if "brightness" in values:
                self.refusals += 1
                raise hal.ControlError("brightness: permission denied (read-only)")
            self.camera.apply(values)

    with hal.open_camera("sim://spl?scenario=white-card") as inner:
        camera = ReadOnlyBrightness(inner)
        calibration = ContinuousCalibration(camera.control_info(), config, load_tuning())
        count = serve(camera, calibration, tmp_path / "c.sock", frames=20, max_fps=0)
    assert count == 20 and camera.refusals == 2  # the whole start, then brightness alone
    err = capsys.readouterr().err
    assert err.count("not writing brightness") == 1
    assert calibration.status()["state"] == "converged"


def test_locked_means_no_writes_even_when_the_light_changes():
    config, tuning = default_config(), load_tuning()
    with hal.open_camera("sim://spl?scenario=lighting-step") as camera:
        camera.apply(config.camera)
        calibration = ContinuousCalibration(camera.control_info(), config, tuning, white="none")
        run(camera, calibration, 10)
        calibration.lock()
        log = run(camera, calibration, 60)
        assert calibration.status()["state"] == "locked"
    assert not any(writes for *_, writes in log)


def test_an_override_holds_one_control_while_the_loop_moves_the_other():
    config, tuning = default_config(), load_tuning()
    # Light at 0.6: gain held at 20 leaves the exposure enough range to make up for it.
    with hal.open_camera("sim://spl?scenario=white-card&light=0.6") as camera:
        camera.apply(config.camera)
        calibration = ContinuousCalibration(camera.control_info(), config, tuning)
        calibration.override("gain", 20)
        camera.apply({"gain": 20})
        log = run(camera, calibration, 30)
        settings = camera.capture().settings
    assert all(w.get("gain", 20) == 20 for *_, w in log)
    assert settings.gain == 20 and settings.exposure > config.camera.exposure
    assert log[-1][2] == "converged"
    with pytest.raises(hal.ControlError, match="'hue' is not one the loops move"):
        calibration.override("hue", 3)


def test_the_control_socket_answers_status_lock_and_set(tmp_path):
    config, tuning = default_config(), load_tuning()
    path = tmp_path / "camctl.sock"
    with hal.open_camera("sim://spl?scenario=lighting-step&realtime=1") as camera:
        calibration = ContinuousCalibration(camera.control_info(), config, tuning, white="none")
        thread = threading.Thread(
            target=serve, args=(camera, calibration, path), kwargs={"frames": 150}
        )
        thread.start()
        try:
            for _ in range(100):
                if path.exists():
                    break
                time.sleep(0.05)
            status = send(path, {"command": "status"})
            assert status["ok"] and status["state"] in ("searching", "converged")
            held = send(path, {"command": "set", "control": "gain", "value": "30"})
            assert held["ok"] and held["overrides"] == {"gain": 30}
            refused = send(path, {"command": "set", "control": "gain", "value": "300"})
            assert not refused["ok"] and "out of range 0..255" in refused["error"]
            assert send(path, {"command": "lock"})["state"] == "locked"
            assert send(path, {"command": "unlock"})["state"] != "locked"
            released = send(path, {"command": "set", "control": "gain", "value": "auto"})
            assert released["overrides"] == {}
            assert not send(path, {"command": "fly"})["ok"]
        finally:
            thread.join(timeout=20)
    assert not path.exists()
    with pytest.raises(ServiceError, match="no daemon listening"):
        send(path, {"command": "status"})


def test_sighup_reloads_the_config_and_sigterm_stops_the_daemon_cleanly(tmp_path):
    from vision.config import save_config

    path = tmp_path / "d.sock"
    config = tmp_path / "nao.toml"
    save_config(default_config(), config)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    command = [
        sys.executable,
        "-m",
        "camera_ctl.cli",
        "daemon",
        "--socket",
        str(path),
        "--config",
        str(config),
        "--white",
        "none",
    ]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    try:
        for _ in range(200):
            if path.exists():
                break
            time.sleep(0.05)
        assert path.exists(), process.stderr.read() if process.poll() is not None else ""
        assert send(path, {"command": "status"})["config_reloads"] == 0
        process.send_signal(signal.SIGHUP)
        for _ in range(100):
            if send(path, {"command": "status"})["config_reloads"] == 1:
                break
            time.sleep(0.05)
        assert send(path, {"command": "status"})["config_reloads"] == 1
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, err
    assert "stopped after" in out and not path.exists()


def test_the_hysteresis_is_tuning_not_code():
    import dataclasses

    config, tuning = default_config(), load_tuning()
    assert tuning.daemon.enter_frames == 3 and tuning.daemon.leave_frames == 2

    def first_converged(daemon_tuning):
        t = dataclasses.replace(tuning, daemon=daemon_tuning)
        with hal.open_camera("sim://spl?scenario=white-card") as camera:
            camera.apply(config.camera)
            calibration = ContinuousCalibration(camera.control_info(), config, t)
            log = run(camera, calibration, 30)
        return next(i for i, (*_, state, _) in enumerate(log) if state == "converged")

    quick = first_converged(dataclasses.replace(tuning.daemon, enter_frames=1))
    slow = first_converged(dataclasses.replace(tuning.daemon, enter_frames=6))
    assert slow - quick == 5


def test_one_step_serves_both_loops_through_the_frame_context():
    from camera_ctl.algorithm import FrameContext, run_step
    from camera_ctl.stats import measure

    order = []

    class Probe:
        def configure(self, session):
            pass

        def process(self, frame: FrameContext):
            order.append(("process", frame.msv_error))

        def prepare(self, frame: FrameContext):
            order.append(("prepare", dict(frame.writes)))

    config, tuning = default_config(), load_tuning()
    with hal.open_camera("sim://spl?scenario=white-card") as camera:
        camera.apply(config.camera)
        calibration = ContinuousCalibration(camera.control_info(), config, tuning)
        frame = camera.capture()
    stats = measure(frame.yuyv, (280, 20, 80, 40), gamma=tuning.plant.gamma)
    context = run_step([calibration.exposure, Probe()], stats, frame.sequence)
    # The exposure loop's error reaches the next algorithm's process; its writes reach prepare.
    assert order[0] == ("process", pytest.approx(stats.soft_msv - tuning.exposure.target))
    assert set(order[1][1]) == {"exposure", "gain"}
    assert set(context.writes) == {"exposure", "gain"}


def test_camctl_daemon_publishes_its_state_to_the_real_time_database(tmp_path, monkeypatch):
    from camera_ctl.cli import main as camctl
    from rtdb import RtDB, load_schema, team_schema_path

    monkeypatch.setenv("HUMANOID_RTDB_DIR", str(tmp_path))
    socket_path = tmp_path / "d.sock"
    with RtDB.open(load_schema(team_schema_path()), 2) as reader:  # the robot's other process
        args = ["daemon", "--socket", str(socket_path), "--white", "none", "--frames", "40"]
        assert camctl([*args, "--rtdb", "2", "--fps", "1000"]) == 0
        got = reader.get(2, "camera_ctl")
    assert got is not None
    state, msv, _, _, exposure, gain, _, _ = got.value
    assert state in (0, 1)  # searching or converged: it ran
    assert 0 < msv < 5 and exposure > 0 and gain >= 0
