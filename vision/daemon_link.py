"""The calibration daemon's control socket as seen from outside it: where it is and one
request to it (one JSON object per line each way; ``camera_ctl.service`` is the daemon's side).

It lives here, below ``camera_ctl``, because the frame server shows the daemon's state and
``vision`` may not import ``camera_ctl``.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
from pathlib import Path
from typing import Any

from hal.datafile import loads_json
from vision.errors import VisionError


class DaemonUnreachable(VisionError):
    """No daemon answered at the socket; the text says why."""


def default_socket_path() -> Path:
    """``$XDG_RUNTIME_DIR/camctl.sock``, else ``/tmp/camctl-UID/camctl.sock`` (a private
    directory: ``/tmp`` itself is anyone's to squat in)."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime:
        return Path(runtime) / "camctl.sock"
    return Path(f"/tmp/camctl-{os.getuid()}") / "camctl.sock"


def ask_daemon(socket_path: Path, request: dict[str, Any], timeout: float = 5.0) -> Any:
    """The daemon's answer to one request; ``DaemonUnreachable`` when none listens or none
    answers."""
    client = socket.socket(socket.AF_UNIX)
    client.settimeout(timeout)
    try:
        client.connect(str(socket_path))
    except (FileNotFoundError, ConnectionRefusedError):
        raise DaemonUnreachable(
            f"no daemon listening on {socket_path}; start one with camctl daemon"
        ) from None
    except OSError as exc:
        raise DaemonUnreachable(f"cannot reach a daemon at {socket_path}: {exc.strerror}") from None
    with client:
        # A busy daemon answers and closes before reading: its answer is still there to read.
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):
            client.sendall((json.dumps(request) + "\n").encode())
        data = b""
        while not data.endswith(b"\n"):
            try:
                chunk = client.recv(65536)
            except (ConnectionResetError, TimeoutError):
                break
            if not chunk:
                break
            data += chunk
    try:
        return loads_json(data)
    except ValueError:
        raise DaemonUnreachable(f"the daemon at {socket_path} sent no answer") from None
