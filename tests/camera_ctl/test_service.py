"""The daemon's control socket under bad input and abuse: no request stops it, it deletes only
what it created, a bad reload keeps the old config, the socket is private, many clients are
served, and it does not run flat out on a camera that does not pace itself."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

import hal
from camera_ctl.continuous import ContinuousCalibration
from camera_ctl.errors import CameraControlError, ServiceError
from camera_ctl.service import MAX_CLIENTS, MAX_REQUEST_BYTES, MAX_SOCKET_PATH, send, serve
from camera_ctl.tuning import load_tuning
from common.control_socket import camctl_socket_path
from tests.fuzz_properties import daemon_requests
from vision.config import default_config


class Daemon:
    """``serve`` in a thread on the simulator, stopped at the end."""

    def __init__(self, path: Path, max_fps: float = 200.0, white: str = "none") -> None:
        self.path = path
        self.stop = threading.Event()
        self.camera = hal.open_camera("sim://spl?scenario=white-card")
        config = default_config()
        self.calibration = ContinuousCalibration(
            self.camera.control_info(), config, load_tuning(), white=white
        )
        self.count = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 10
        while True:  # until it answers (its socket appears once it listens)
            assert time.monotonic() < deadline and self.error is None, self.error
            with contextlib.suppress(ServiceError):
                if path.exists() and send(path, {"command": "status"})["ok"]:
                    break
            time.sleep(0.01)
        self._max_fps = max_fps

    def _run(self) -> None:
        try:
            self.count = serve(
                self.camera, self.calibration, self.path, stop=self.stop, max_fps=200.0
            )
        except BaseException as exc:  # reported by alive()
            self.error = exc

    def alive(self) -> bool:
        return self.thread.is_alive() and self.error is None

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=10)
        self.camera.close()


@pytest.fixture
def daemon(tmp_path):
    d = Daemon(tmp_path / "camctl.sock")
    yield d
    d.close()


def raw_exchange(path: Path, data: bytes, timeout: float = 5.0) -> bytes:
    with socket.socket(socket.AF_UNIX) as s:
        s.settimeout(timeout)
        s.connect(str(path))
        s.sendall(data)
        out = b""
        while not out.endswith(b"\n"):
            chunk = s.recv(65536)
            if not chunk:
                break
            out += chunk
        return out


@pytest.mark.parametrize(
    "request_",
    [
        {"command": "set", "control": "gain", "value": None},
        {"command": "set", "control": "gain", "value": [1]},
        {"command": "set", "control": "gain", "value": {"a": 1}},
        {"command": "set", "control": "gain", "value": 1.5},
        {"command": "set", "control": "gain", "value": True},
        {"command": "set", "control": "gain", "value": 10**30},
        {"command": "set", "control": "gain", "value": 10**309},  # OverflowError once
        {"command": "set", "control": "gain", "value": "9" * 400},
        {"command": "set", "control": "hue", "value": 3},
        {"command": "set", "control": ["gain"], "value": 3},
        {"command": "set"},
        {"command": 5},
        [],
        "status",
    ],
)
def test_a_bad_request_is_answered_and_the_daemon_goes_on(daemon, request_):
    reply = send(daemon.path, request_)
    assert reply["ok"] is False and reply["error"]
    assert daemon.alive()
    assert send(daemon.path, {"command": "status"})["ok"] is True


def test_infinity_and_garbage_bytes_are_answered(daemon):
    for data in (
        b'{"command":"set","control":"gain","value":Infinity}\n',
        b"\xff\xfe\n",
        b"{\n",
        b"[" * 2000 + b"]" * 2000 + b"\n",  # nested past the parser's recursion (issue 29)
        b'{"command": "status", "x": ' + b"[" * 1500 + b"]" * 1500 + b"}\n",
        b'{"command": "set", "control": "gain", "value": ' + b"9" * 4000 + b"}\n",
    ):
        reply = json.loads(raw_exchange(daemon.path, data))
        assert reply["ok"] is False
    assert daemon.alive()


def test_a_good_set_still_works(daemon):
    reply = send(daemon.path, {"command": "set", "control": "gain", "value": "20"})
    assert reply["ok"] is True and reply["overrides"] == {"gain": 20}
    assert send(daemon.path, {"command": "set", "control": "gain", "value": "auto"})["ok"]


@given(request_=daemon_requests)
@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
def test_fuzzed_requests_never_stop_the_daemon(daemon, request_):
    with contextlib.suppress(ServiceError):
        reply = send(daemon.path, request_)
        assert isinstance(reply, dict) and "ok" in reply
    assert daemon.alive()


def test_a_regular_file_at_the_socket_path_is_refused_not_deleted(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("mine")
    camera = hal.open_camera("sim://spl")
    calibration = ContinuousCalibration(camera.control_info(), default_config(), load_tuning())
    with pytest.raises(ServiceError, match="exists and is not a socket"):
        serve(camera, calibration, path, frames=1)
    assert path.read_text() == "mine"
    camera.close()


@pytest.mark.parametrize(
    ("path", "message"),
    [
        ("missing-dir/camctl.sock", "is not a directory"),
        ("x" * 120 + ".sock", "at most 107"),
    ],
)
def test_unusable_socket_paths_are_one_clear_error(tmp_path, path, message):
    camera = hal.open_camera("sim://spl")
    calibration = ContinuousCalibration(camera.control_info(), default_config(), load_tuning())
    with pytest.raises(ServiceError, match=message):
        serve(camera, calibration, tmp_path / path, frames=1)
    camera.close()


@pytest.mark.parametrize("longest", [False, True])
def test_the_socket_appears_only_once_it_listens_and_nothing_else_is_left(tmp_path, longest):
    # It is bound under a name of its own beside the path and then linked there, so a client
    # that sees the path connects at once (bound there directly, one that came between the
    # bind and the listen was refused). A path with no room for that name is bound directly.
    directory = tmp_path
    if longest:  # the socket's path one byte short of the limit
        directory = tmp_path / ("d" * (MAX_SOCKET_PATH - len(os.fsencode(tmp_path)) - 9))
        directory.mkdir()
    d = Daemon(directory / "c.sock")
    try:
        with socket.socket(socket.AF_UNIX) as client:
            client.connect(str(d.path))
        assert sorted(p.name for p in directory.iterdir()) == ["c.sock"]
        assert len(os.fsencode(d.path)) <= MAX_SOCKET_PATH
    finally:
        d.close()
    assert not d.path.exists()


def test_the_socket_is_private_whatever_the_umask(tmp_path):
    old = os.umask(0)
    try:
        d = Daemon(tmp_path / "open.sock")
    finally:
        os.umask(old)
    try:
        assert stat.S_IMODE(os.stat(d.path).st_mode) == 0o600
    finally:
        d.close()


def test_the_default_path_without_xdg_is_a_private_directory(monkeypatch):
    monkeypatch.delenv("XDG_RUNTIME_DIR", raising=False)
    path = camctl_socket_path()
    assert path.parent.name == f"camctl-{os.getuid()}"


def test_many_concurrent_clients_and_idle_ones_are_served(daemon):
    idle = [socket.socket(socket.AF_UNIX) for _ in range(3 * MAX_CLIENTS)]
    for s in idle:
        s.connect(str(daemon.path))
    replies: list[dict] = []

    def ask():
        for _ in range(100):  # a busy answer means: try again
            reply = send(daemon.path, {"command": "status"})
            if reply.get("ok"):
                replies.append(reply)
                return
            time.sleep(0.05)

    threads = [threading.Thread(target=ask) for _ in range(200)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    for s in idle:
        s.close()
    assert len(replies) == 200
    assert threading.active_count() < 200 + MAX_CLIENTS + 20
    assert daemon.alive()


def test_an_overlong_request_is_refused_without_reading_it_all(daemon):
    reply = json.loads(raw_exchange(daemon.path, b"x" * (16 * MAX_REQUEST_BYTES) + b"\n"))
    assert reply == {"ok": False, "error": f"a request is at most {MAX_REQUEST_BYTES} bytes"}
    assert daemon.alive()


def test_the_loop_is_paced_on_a_camera_that_is_not(tmp_path):
    camera = hal.open_camera("sim://spl?scenario=white-card")
    calibration = ContinuousCalibration(camera.control_info(), default_config(), load_tuning())
    stop = threading.Event()
    threading.Timer(1.0, stop.set).start()
    count = serve(camera, calibration, tmp_path / "paced.sock", stop=stop, max_fps=10.0)
    camera.close()
    assert 1 <= count <= 12  # paced: flat out, the simulator gives over a hundred a second


def test_lut_white_needs_a_white_class():
    config = default_config()
    without = type(config)(
        config.camera,
        tuple(c for c in config.colours if c.name != "white"),
        config.white_reference,
        config.ignore,
    )
    with hal.open_camera("sim://spl") as camera:
        infos = camera.control_info()
    with pytest.raises(CameraControlError, match="needs a colour class 'white'"):
        ContinuousCalibration(infos, without, load_tuning(), white="lut")


def test_sighup_with_a_bad_config_keeps_the_old_one(tmp_path):
    config = tmp_path / "vision.toml"
    config.write_text(Path("vision/data/default.toml").read_text())
    sock = tmp_path / "d.sock"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "camera_ctl.cli",
            "daemon",
            "--config",
            str(config),
            "--socket",
            str(sock),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 30
        while not sock.exists():
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        config.write_text("format = 'nonsense'\n")
        process.send_signal(signal.SIGHUP)
        for _ in range(100):
            status = send(sock, {"command": "status"})
            if status["config_error"]:
                break
            time.sleep(0.05)
        assert "format" in status["config_error"] and status["config_reloads"] == 0
        assert process.poll() is None
    finally:
        process.send_signal(signal.SIGTERM)
        _, err = process.communicate(timeout=20)
    assert process.returncode == 0
    assert "reload failed, keeping the configuration in use" in err


def test_the_daemon_takes_its_signals_before_its_socket_exists(tmp_path, monkeypatch):
    """Whoever sees the socket may signal the daemon at once (the tests above do): a SIGHUP
    before its handler would kill it. The handlers are in place when the socket is made, and
    put back when the daemon stops."""
    import camera_ctl.service as service
    from camera_ctl.continuous import ContinuousCalibration
    from camera_ctl.tuning import load_tuning
    from vision.config import default_config

    before = signal.getsignal(signal.SIGHUP)
    at_bind = {}
    real_bind = service._bind

    def bind(path, answer):
        at_bind["hup"] = signal.getsignal(signal.SIGHUP)
        return real_bind(path, answer)

    monkeypatch.setattr(service, "_bind", bind)
    with hal.open_camera("sim://spl?scenario=white-card") as camera:
        calibration = ContinuousCalibration(camera.control_info(), default_config(), load_tuning())
        service.serve(camera, calibration, tmp_path / "s.sock", frames=1, max_fps=0)
    assert at_bind["hup"] not in (before, signal.SIG_DFL)
    assert signal.getsignal(signal.SIGHUP) == before
