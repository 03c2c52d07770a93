"""The calibration daemon's service: the camera loop and a local control socket.

``serve`` runs a ``camera_ctl.continuous.ContinuousCalibration`` on a camera, one frame at a time,
and answers a Unix socket (one JSON object per line each way): ``camctl status``, ``lock``,
``unlock``, ``set CONTROL=VALUE``, ``set CONTROL=auto``. Commands that change the loops are
checked in the socket's thread and queued to the camera loop, so only that thread touches the
camera and the loops. SIGTERM stops it cleanly, SIGHUP reloads the configuration.

What comes in from outside never stops the service and never reaches it unchecked:

* a request that is not a JSON object of a known command with values of the right type is
  answered with an error; so is one longer than ``MAX_REQUEST_BYTES``;
* at most ``MAX_CLIENTS`` connections are served at once (others are told the daemon is busy),
  each for at most ``CLIENT_TIMEOUT_S`` of silence, from a listen queue of ``BACKLOG``;
* a reload that fails (an invalid config, a missing file) keeps the configuration in use and
  reports why in ``status``;
* the socket is created with mode 0600, inside a directory only its user can enter (the
  default without ``XDG_RUNTIME_DIR`` is ``/tmp/camctl-UID/camctl.sock``, created 0700 and
  refused if someone else owns it); at start a stale socket left by a dead daemon is removed,
  anything else at that path is refused, never deleted.

Only the controls the camera takes are written: one it refuses is named once and left alone
(``apply_taken``).

The loop runs at most at ``max_fps`` (30 by default), so a camera that does not pace its own
frames (the simulator without ``realtime=1``) does not take a whole core.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import signal
import socket
import socketserver
import stat
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import hal
from camera_ctl.continuous import LOOP_CONTROLS, ContinuousCalibration
from camera_ctl.errors import CameraControlError, ServiceError
from common.control_socket import DaemonUnreachable, ask_daemon, camctl_socket_path
from common.datafile import loads_json
from common.errors import Error
from vision.config import Config

MAX_REQUEST_BYTES = 4096
#: The largest value ``set`` takes: more than any control's range, fewer digits than a request.
MAX_SET_VALUE = 2**31 - 1
MAX_CLIENTS = 16
CLIENT_TIMEOUT_S = 1.0  # a client sends its one line at once; silence frees its slot
BACKLOG = 256
COMMANDS = ("status", "lock", "unlock", "set")
#: A Unix socket's path holds at most this many bytes (sun_path is 108, with its NUL).
MAX_SOCKET_PATH = 107


def check_request(request: Any) -> dict[str, Any]:
    """A request as the camera loop may run it, or ``ServiceError`` saying what is wrong.

    ``set`` values are whole numbers (or their text, as ``camctl set gain=40`` sends them)
    or ``"auto"``."""
    if not isinstance(request, dict):
        raise ServiceError(f"a request is a JSON object, got {type(request).__name__}")
    command = request.get("command")
    if command not in COMMANDS:
        raise ServiceError(f"unknown command {command!r}; commands: {', '.join(COMMANDS)}")
    if command != "set":
        return {"command": command}
    control, value = request.get("control"), request.get("value")
    if control not in LOOP_CONTROLS:
        raise ServiceError(
            f"set: control {control!r} is not one the loops move; choose one of "
            f"{', '.join(LOOP_CONTROLS)}"
        )
    if value == "auto":
        return {"command": "set", "control": control, "value": None}
    if isinstance(value, str) and value.strip().lstrip("+-").isdigit():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or abs(value) > MAX_SET_VALUE:
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
        raise ServiceError(
            f'set: {control} takes a whole number (|n| <= {MAX_SET_VALUE}) or "auto", not {shown}'
        )
    return {"command": "set", "control": control, "value": value}


class _Handler(socketserver.StreamRequestHandler):
    timeout = CLIENT_TIMEOUT_S  # an idle client is dropped, its thread freed

    def handle(self) -> None:
        server: _Server = self.server  # type: ignore[assignment]
        try:
            line = self.rfile.readline(MAX_REQUEST_BYTES + 1)
        except OSError:  # the client went quiet (timeout) or away
            return
        if len(line) > MAX_REQUEST_BYTES:
            server.log(f"refused a request longer than {MAX_REQUEST_BYTES} bytes")
            reply = {"ok": False, "error": f"a request is at most {MAX_REQUEST_BYTES} bytes"}
        else:
            try:
                reply = server.answer(check_request(loads_json(line)))
            except ValueError as exc:  # loads_json's every complaint
                reply = {"ok": False, "error": f"not a JSON request: {exc}"}
            except Error as exc:  # any of the project's: hal, vision, camera_ctl
                reply = {"ok": False, "error": str(exc)}
        with contextlib.suppress(OSError):
            self.wfile.write((json.dumps(reply) + "\n").encode())


class _Server(socketserver.ThreadingUnixStreamServer):
    daemon_threads = True
    request_queue_size = BACKLOG

    def __init__(self, path: str, answer: Callable[[dict], dict]) -> None:
        self.answer = answer
        self._slots = threading.BoundedSemaphore(MAX_CLIENTS)
        super().__init__(path, _Handler)

    def log(self, text: str) -> None:
        print(f"camctl daemon: {text}", file=sys.stderr, flush=True)

    def process_request(self, request, client_address) -> None:
        if not self._slots.acquire(blocking=False):
            with contextlib.suppress(OSError):
                request.sendall(b'{"ok": false, "error": "the daemon is busy; try again"}\n')
            self.shutdown_request(request)
            return
        super().process_request(request, client_address)

    def process_request_thread(self, request, client_address) -> None:
        try:
            super().process_request_thread(request, client_address)
        finally:
            self._slots.release()


def _prepare_socket_path(socket_path: Path) -> None:
    """Refuse a path that cannot hold our socket; make the private default directory; remove a
    stale socket of a dead daemon, and nothing else."""
    if len(os.fsencode(str(socket_path))) > MAX_SOCKET_PATH:
        raise ServiceError(
            f"socket path {socket_path} is {len(os.fsencode(str(socket_path)))} bytes long; a "
            f"Unix socket's path is at most {MAX_SOCKET_PATH}: choose a shorter --socket"
        )
    parent = socket_path.parent
    if socket_path == camctl_socket_path() and not os.environ.get("XDG_RUNTIME_DIR"):
        with contextlib.suppress(FileExistsError):
            parent.mkdir(mode=0o700)
        info = parent.lstat()
        if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o077:
            raise ServiceError(
                f"{parent} is not a private directory of this user (owner {info.st_uid}, mode "
                f"{stat.S_IMODE(info.st_mode):o}); remove it or give --socket elsewhere"
            )
    if not parent.is_dir():
        raise ServiceError(f"cannot create the socket {socket_path}: {parent} is not a directory")
    try:
        info = socket_path.lstat()
    except FileNotFoundError:
        return
    if not stat.S_ISSOCK(info.st_mode):
        raise ServiceError(
            f"{socket_path} exists and is not a socket; refusing to replace it: give --socket "
            "a free path"
        )
    probe = socket.socket(socket.AF_UNIX)
    try:
        probe.connect(str(socket_path))
        raise ServiceError(f"a daemon is already listening on {socket_path}")
    except (ConnectionRefusedError, FileNotFoundError):
        socket_path.unlink(missing_ok=True)  # a socket left over by a daemon that died
    finally:
        probe.close()


def _bind(socket_path: Path, answer: Callable[[dict], dict]) -> _Server:
    """The server, its socket created with mode 0600 (no window with a wider mode) and
    listening before it appears at ``socket_path``: it is bound under a name of its own beside
    it and then linked there, so whoever sees the path can connect at once (bound there
    directly, a client could find the path between the bind and the listen and be refused;
    under load a test did). A path too long for that is bound directly."""
    staging = socket_path.with_name(f".{socket_path.name}.{os.getpid()}")
    if len(os.fsencode(staging)) > MAX_SOCKET_PATH:
        staging = socket_path
    old_umask = os.umask(0o177)
    try:
        if staging != socket_path:
            staging.unlink(missing_ok=True)  # (ours: its name holds this process's id)
        server = _Server(str(staging), answer)
        if staging != socket_path:
            try:
                os.link(staging, socket_path)  # fails if another daemon came in between
            except OSError:
                server.server_close()
                raise
            finally:
                staging.unlink(missing_ok=True)
        return server
    except FileExistsError:
        raise ServiceError(f"a daemon is already listening on {socket_path}") from None
    except OSError as exc:
        raise ServiceError(f"cannot create the socket {socket_path}: {exc.strerror}") from None
    finally:
        os.umask(old_umask)


def serve(
    camera: hal.Camera,
    calibration: ContinuousCalibration,
    socket_path: Path,
    *,
    frames: int | None = None,
    reload: Callable[[], Config] | None = None,
    max_fps: float = 30.0,
    stop: threading.Event | None = None,
    on_status: Callable[[dict[str, Any]], None] | None = None,
) -> int:
    """Run ``calibration`` on ``camera`` until SIGTERM, ``stop`` or ``frames`` frames, answering
    the control socket at ``socket_path``; ``on_status`` hears the state after each frame (the
    real-time database's publisher). Returns the number of frames processed.

    Raises
    ------
    ServiceError
        The socket path is unusable (see the module docstring).
    """
    commands: queue.Queue = queue.Queue()
    status_lock = threading.Lock()
    snapshot: dict[str, Any] = calibration.status()

    def answer(request: dict) -> dict:
        if request["command"] == "status":
            with status_lock:
                # The camera's URI lets a frame server tell whether this daemon tunes its camera.
                return {"ok": True, "camera": camera.info.uri, **snapshot}
        done: queue.Queue = queue.Queue()
        commands.put((request, done))
        try:
            return done.get(timeout=5.0)
        except queue.Empty:
            return {"ok": False, "error": "the camera loop did not take the command in 5 s"}

    stop = stop or threading.Event()
    wants_reload = threading.Event()
    main = threading.current_thread() is threading.main_thread()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGHUP)}

    def restore_signals() -> None:
        if main:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    # The handlers go in before the socket exists: whoever sees the socket may signal the
    # daemon at once, and a SIGHUP that came before its handler would kill the process.
    if main:
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
        signal.signal(signal.SIGHUP, lambda *_: wants_reload.set())
    try:
        _prepare_socket_path(socket_path)
        server = _bind(socket_path, answer)
    except BaseException:
        restore_signals()
        raise
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    period = 1.0 / max_fps if max_fps > 0 else 0.0
    count = 0
    try:
        refused: set[str] = set()
        apply_taken(camera, calibration.start_settings(calibration.config).as_dict(), refused)
        while not stop.is_set() and (frames is None or count < frames):
            started = time.monotonic()
            while not commands.empty():
                request, done = commands.get()
                done.put(_run_command(calibration, camera, request))
            if wants_reload.is_set() and reload is not None:
                wants_reload.clear()
                _reload(calibration, reload, server)
            frame = camera.capture()
            writes = calibration.step(frame)
            if writes:
                apply_taken(camera, writes, refused)
            with status_lock:
                snapshot = calibration.status()
            if on_status is not None:
                on_status(snapshot)
            count += 1
            rest = period - (time.monotonic() - started)
            if rest > 0:
                stop.wait(rest)
    finally:
        server.shutdown()
        server.server_close()
        socket_path.unlink(missing_ok=True)
        restore_signals()
    return count


def apply_taken(camera: hal.Camera, values: dict[str, Any], refused: set[str]) -> None:
    """Write ``values``, all but the controls this camera refuses: each refused one is named
    once on stderr, added to ``refused`` and not written again. (A config made on another
    camera can name a control this one lists but will not take, a brightness a driver keeps
    read-only, say: that is no reason for the daemon not to run.)"""
    values = {k: v for k, v in values.items() if k not in refused}
    if not values:
        return
    try:
        camera.apply(values)
        return
    except hal.ControlError:
        pass
    # One at a time, the auto modes first: a manual control is refused while its mode is on.
    for name in sorted(values, key=lambda n: not n.startswith("auto_")):
        try:
            camera.apply({name: values[name]})
        except hal.ControlError as exc:
            refused.add(name)
            print(f"camctl daemon: not writing {name}: {exc}", file=sys.stderr, flush=True)


def _reload(calibration: ContinuousCalibration, reload: Callable[[], Config], server) -> None:
    """SIGHUP: the new configuration, or (it does not load or does not fit) the old one kept."""
    try:
        calibration.reload(reload())
    except (Error, OSError) as exc:
        calibration.config_error = str(exc)
        server.log(f"reload failed, keeping the configuration in use: {exc}")
    else:
        calibration.config_error = ""


def _run_command(calibration: ContinuousCalibration, camera, request: dict) -> dict:
    """A checked request (``check_request``), on the camera loop's thread."""
    command = request["command"]
    try:
        if command == "lock":
            calibration.lock()
        elif command == "unlock":
            calibration.unlock()
        else:
            control, value = request["control"], request["value"]
            calibration.override(control, value)
            if value is not None:
                camera.apply({control: value})
    except (hal.HalError, CameraControlError) as exc:
        return {"ok": False, "error": str(exc)}
    except Exception as exc:  # the loop must survive whatever a command runs into
        return {"ok": False, "error": f"the command failed: {exc!r}"}
    return {"ok": True, **calibration.status()}


def send(socket_path: Path, request: dict, timeout: float = 5.0) -> dict:
    """One request to a running daemon; raises ``ServiceError`` when none listens."""
    try:
        return ask_daemon(socket_path, request, timeout)
    except DaemonUnreachable as exc:
        raise ServiceError(f"{exc}; start one with camctl daemon") from None
