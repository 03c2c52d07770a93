"""Continuous calibration beside the vision process (the thesis's future work, section 6.1).

``ContinuousCalibration`` runs the one-shot loops (``camera_ctl.calibrate``) on every frame
it is given, with hysteresis: while the picture is in band it writes nothing; it starts
searching only when the MSV leaves a wider band (or U/V theirs) for two frames running, and
stops once both are back in the narrow band for three. Statistics are the cheap per-frame ones
(a strided histogram and a rectangle's mean). The white reference is the configured rectangle,
or the pixels the colour table classifies as white (field lines, for a robot on the field with
no card in front of it), or none (exposure only).

What users of libcamera and picamera2 ask for is here: a state that says converged /
searching / failed, ``lock`` (keep everything as it is) and ``unlock``, and a manual override of
one control (``set gain=40``) while the others stay automatic.

``serve`` runs it on a camera with a local control socket (one JSON object per line each
way): ``camctl status``, ``lock``, ``unlock``, ``set CONTROL=VALUE``, ``set CONTROL=auto``.
SIGTERM stops it cleanly, SIGHUP reloads the configuration.
"""

from __future__ import annotations

import dataclasses
import json
import os
import queue
import signal
import socket
import socketserver
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import hal
from camera_ctl.calibrate import MANUAL, ExposureControl, WhiteBalanceControl
from camera_ctl.stats import FrameStatistics, measure
from camera_ctl.tuning import Tuning
from vision.config import Config

WHITE_SOURCES = ("rect", "lut", "none")
LOOP_CONTROLS = ("exposure", "gain", "red_balance", "blue_balance")
MIN_WHITE_PIXELS = 40


def default_socket_path() -> Path:
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    return Path(runtime) / "camctl.sock" if runtime else Path(f"/tmp/camctl-{os.getuid()}.sock")


@dataclass
class Hysteresis:
    """Band widths: enter within ``enter``, leave beyond ``leave``."""

    enter: float
    leave: float


class ContinuousCalibration:
    """The calibration loops on every frame, with hysteresis, lock and overrides.

    Parameters
    ----------
    infos : dict
        The camera's ``control_info()``.
    config : Config
        Settings to start from, white-reference rectangle and colour classes.
    tuning : Tuning
    white : str
        ``"rect"`` (the config's white reference), ``"lut"`` (pixels classified white) or
        ``"none"``.
    lut : numpy.ndarray, optional
        Colour table for ``white="lut"`` (built from the config when not given).
    """

    def __init__(
        self,
        infos,
        config: Config,
        tuning: Tuning,
        *,
        white: str = "rect",
        lut: np.ndarray | None = None,
    ) -> None:
        if white not in WHITE_SOURCES:
            raise ValueError(f"white reference {white!r}; use one of {', '.join(WHITE_SOURCES)}")
        if white == "rect" and config.white_reference is None:
            raise ValueError(
                "the config has no white_reference rectangle; add one or use white='lut' or 'none'"
            )
        self.infos, self.tuning, self.white_source = infos, tuning, white
        t = tuning
        self.msv_band = Hysteresis(t.exposure.band, 1.75 * t.exposure.band)
        self.uv_band = Hysteresis(t.white_balance.band, t.white_balance.band + 2.0)
        self.exposure, self.white = ExposureControl(), WhiteBalanceControl()
        self.state = "searching"
        self.reason = ""
        self.locked = False
        self.overrides: dict[str, int] = {}
        self._out_frames = 0
        self._in_frames = 0
        self._last_written: dict[str, int] = {}
        self.last_stats: FrameStatistics | None = None
        self.settings: hal.CameraSettings | None = None
        self.reloads = -1  # reload() counts itself, including this first load
        self.reload(config, lut)

    def reload(self, config: Config, lut: np.ndarray | None = None) -> None:
        """Take a (new) configuration: settings to start from, white reference, classes."""
        self.config = config
        self.reloads += 1
        settings = config.camera.replace(**MANUAL)
        self.exposure.configure(self.infos, self.tuning, settings, config.camera.exposure or 1)
        self.white.configure(self.infos, self.tuning, settings)
        for control, value in self.overrides.items():
            self._hold(control, value)
        self._white_mask = 0
        if self.white_source == "lut":
            from vision.lut import cached_lut

            self.lut = cached_lut(config) if lut is None else lut
            self._white_mask = config.colour("white").mask

    # --- commands ---------------------------------------------------------------------------

    def lock(self) -> None:
        self.locked = True

    def unlock(self) -> None:
        self.locked = False

    def override(self, control: str, value: int | None) -> None:
        """Hold one loop control at ``value`` (``None``: back to automatic)."""
        if control not in LOOP_CONTROLS:
            raise hal.ControlError(
                f"{control!r} is not one the loops move; choose one of {', '.join(LOOP_CONTROLS)}"
            )
        if value is not None:
            self.infos[control].check(value)
            self.overrides[control] = value
        else:
            self.overrides.pop(control, None)
        self._hold(control, value)
        self.state = "searching"

    def _hold(self, control: str, value: int | None) -> None:
        unit = self.exposure if control in ("exposure", "gain") else self.white
        unit.hold(control, value)

    # --- frames -----------------------------------------------------------------------------

    def statistics(self, frame: hal.Frame) -> FrameStatistics:
        gamma = self.tuning.plant.gamma
        if self.white_source == "rect":
            r = self.config.white_reference
            return measure(frame.yuyv, (r.x, r.y, r.width, r.height), gamma=gamma)
        stats = measure(frame.yuyv, gamma=gamma)
        if self.white_source == "lut":
            u, v, white_y, white_std = self._lut_white(frame.yuyv)
            stats = dataclasses.replace(stats, u=u, v=v, white_y=white_y, white_y_std=white_std)
        return stats

    def _lut_white(self, yuyv: np.ndarray):
        from vision.index import index_image

        white = (index_image(yuyv, self.lut) & self._white_mask) != 0
        macro = yuyv[::2].reshape(yuyv.shape[0] // 2, -1, 4)[white]
        macro = macro[macro[:, 0] < 250]  # clipped whites carry no colour
        if len(macro) < MIN_WHITE_PIXELS:
            return None, None, None, None
        y = macro[:, 0].astype(float)
        return float(macro[:, 1].mean()), float(macro[:, 3].mean()), float(y.mean()), float(y.std())

    def _in(self, stats: FrameStatistics, msv_width: float, uv_width: float) -> bool:
        t = self.tuning
        msv_ok = abs(stats.soft_msv - t.exposure.target) <= msv_width
        if stats.u is None or self.white_source == "none":
            return msv_ok
        return (
            msv_ok
            and abs(stats.u - t.white_balance.target) <= uv_width
            and abs(stats.v - t.white_balance.target) <= uv_width
        )

    def step(self, frame: hal.Frame) -> dict[str, int]:
        """Process one frame; return the controls to write (empty while holding)."""
        stats = self.statistics(frame)
        self.last_stats, self.settings = stats, frame.settings
        if self.locked:
            return {}
        if self.state == "converged":
            outside = not self._in(stats, self.msv_band.leave, self.uv_band.leave)
            self._out_frames = self._out_frames + 1 if outside else 0
            if self._out_frames < 2:
                return {}
            self.state, self._in_frames = "searching", 0
        inside = self._in(stats, self.msv_band.enter, self.uv_band.enter)
        self._in_frames = self._in_frames + 1 if inside else 0
        if self._in_frames >= 3:
            self.state, self._out_frames, self.reason = "converged", 0, ""
            return {}
        t = self.tuning
        near = abs(stats.soft_msv - t.exposure.target) <= t.white_balance.start_within
        self.exposure.process(stats, frame.settings)
        if self.white_source != "none":
            self.white.process(stats, near, frame.settings)
        if self.exposure.at_maximum and stats.soft_msv < t.exposure.target - t.exposure.band:
            self.state, self.reason = "failed", "too dark at maximum exposure and gain"
        elif self.state == "failed":
            self.state, self.reason = "searching", ""
        writes = self.exposure.prepare()
        if self.white_source != "none":
            writes.update(self.white.prepare())
        changed = {
            k: v
            for k, v in writes.items()
            if getattr(frame.settings, k) != v and self._last_written.get(k) != v
        }
        self._last_written.update(changed)
        return changed

    def status(self) -> dict[str, Any]:
        s = self.last_stats
        return {
            "state": "locked" if self.locked else self.state,
            "reason": self.reason,
            "overrides": dict(self.overrides),
            "config_reloads": self.reloads,
            "settings": None if self.settings is None else self.settings.as_dict(),
            "msv": None if s is None else round(s.soft_msv, 3),
            "msv_5_region": None if s is None else round(s.msv, 3),
            "u": None if s is None or s.u is None else round(s.u, 2),
            "v": None if s is None or s.v is None else round(s.v, 2),
        }


# --- the daemon: camera loop + control socket ---------------------------------------------------


class _Handler(socketserver.StreamRequestHandler):
    def handle(self) -> None:
        line = self.rfile.readline()
        try:
            request = json.loads(line)
            reply = self.server.answer(request)  # type: ignore[attr-defined]
        except (ValueError, KeyError, hal.HalError) as exc:
            reply = {"ok": False, "error": str(exc)}
        self.wfile.write((json.dumps(reply) + "\n").encode())


class _Server(socketserver.ThreadingUnixStreamServer):
    daemon_threads = True


def serve(
    camera: hal.Camera,
    calibration: ContinuousCalibration,
    socket_path: Path,
    *,
    frames: int | None = None,
    reload: Callable[[], Config] | None = None,
) -> int:
    """Run ``calibration`` on ``camera`` until SIGTERM (or ``frames`` frames), answering the
    control socket at ``socket_path``. Returns the number of frames processed."""
    commands: queue.Queue = queue.Queue()
    status_lock = threading.Lock()
    snapshot: dict[str, Any] = calibration.status()

    def answer(request: dict) -> dict:
        command = request.get("command")
        if command == "status":
            with status_lock:
                return {"ok": True, **snapshot}
        if command in ("lock", "unlock", "set"):
            done: queue.Queue = queue.Queue()
            commands.put((request, done))
            return done.get(timeout=5.0)
        return {
            "ok": False,
            "error": f"unknown command {command!r}; commands: status, lock, unlock, set",
        }

    if socket_path.exists():
        probe = socket.socket(socket.AF_UNIX)
        try:
            probe.connect(str(socket_path))
            raise hal.HalError(f"a daemon is already listening on {socket_path}")
        except ConnectionRefusedError:
            socket_path.unlink()  # left over from a daemon that died
        finally:
            probe.close()
    server = _Server(str(socket_path), _Handler)
    server.answer = answer  # type: ignore[attr-defined]
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    stop = threading.Event()
    wants_reload = threading.Event()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGHUP)}
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
        signal.signal(signal.SIGHUP, lambda *_: wants_reload.set())
    count = 0
    try:
        camera.apply(calibration.config.camera.replace(**MANUAL))
        while not stop.is_set() and (frames is None or count < frames):
            while not commands.empty():
                request, done = commands.get()
                done.put(_run_command(calibration, camera, request))
            if wants_reload.is_set() and reload is not None:
                wants_reload.clear()
                calibration.reload(reload())
            frame = camera.capture()
            writes = calibration.step(frame)
            if writes:
                camera.apply(writes)
            with status_lock:
                snapshot = calibration.status()
            count += 1
    finally:
        server.shutdown()
        server.server_close()
        socket_path.unlink(missing_ok=True)
        if threading.current_thread() is threading.main_thread():
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    return count


def _run_command(calibration: ContinuousCalibration, camera, request: dict) -> dict:
    command = request["command"]
    try:
        if command == "lock":
            calibration.lock()
        elif command == "unlock":
            calibration.unlock()
        else:
            control, value = request["control"], request["value"]
            calibration.override(control, None if value == "auto" else int(value))
            if value != "auto":
                camera.apply({control: int(value)})
    except (hal.HalError, ValueError, KeyError) as exc:
        return {"ok": False, "error": str(exc)}
    return {"ok": True, **calibration.status()}


def send(socket_path: Path, request: dict, timeout: float = 5.0) -> dict:
    """One request to a running daemon; raises ``hal.HalError`` when none listens."""
    client = socket.socket(socket.AF_UNIX)
    client.settimeout(timeout)
    try:
        client.connect(str(socket_path))
    except (FileNotFoundError, ConnectionRefusedError):
        raise hal.HalError(
            f"no daemon listening on {socket_path}; start one with camctl daemon"
        ) from None
    with client:
        client.sendall((json.dumps(request) + "\n").encode())
        data = b""
        while not data.endswith(b"\n"):
            chunk = client.recv(65536)
            if not chunk:
                break
            data += chunk
    return json.loads(data)
