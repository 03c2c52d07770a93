"""The calibration daemon's service: the camera loop and a local control socket.

``serve`` runs a ``camera_ctl.daemon.ContinuousCalibration`` on a camera, one frame at a time,
and answers a Unix socket (one JSON object per line each way): ``camctl status``, ``lock``,
``unlock``, ``set CONTROL=VALUE``, ``set CONTROL=auto``. Commands that change the loops are
queued to the camera loop, so only that thread touches the camera and the loops. SIGTERM stops
it cleanly, SIGHUP reloads the configuration.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import socket
import socketserver
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import hal
from camera_ctl.calibrate import MANUAL
from camera_ctl.daemon import ContinuousCalibration
from camera_ctl.errors import CameraControlError, ServiceError
from vision.config import Config


def default_socket_path() -> Path:
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    return Path(runtime) / "camctl.sock" if runtime else Path(f"/tmp/camctl-{os.getuid()}.sock")


class _Handler(socketserver.StreamRequestHandler):
    def handle(self) -> None:
        line = self.rfile.readline()
        try:
            request = json.loads(line)
            reply = self.server.answer(request)  # type: ignore[attr-defined]
        except (ValueError, KeyError, hal.HalError, CameraControlError) as exc:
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
            raise ServiceError(f"a daemon is already listening on {socket_path}")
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
    """One request to a running daemon; raises ``ServiceError`` when none listens."""
    client = socket.socket(socket.AF_UNIX)
    client.settimeout(timeout)
    try:
        client.connect(str(socket_path))
    except (FileNotFoundError, ConnectionRefusedError):
        raise ServiceError(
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
