"""A local daemon's control socket seen from outside: where one lives by default, and one
request to it (one JSON object per line each way).

The calibration daemon (``camctl daemon``, ``camera_ctl.service``) serves one; ``camctl`` and
the frame server's page, which shows the daemon's state, are its clients.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
from pathlib import Path
from typing import Any

from common.datafile import loads_json
from common.errors import Error


class DaemonUnreachable(Error):
    """No daemon answered at the socket; the text says why."""


def default_socket_path(daemon: str) -> Path:
    """``$XDG_RUNTIME_DIR/DAEMON.sock``, else ``/tmp/DAEMON-UID/DAEMON.sock`` (a private
    directory: ``/tmp`` itself is anyone's to squat in)."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime:
        return Path(runtime) / f"{daemon}.sock"
    return Path(f"/tmp/{daemon}-{os.getuid()}") / f"{daemon}.sock"


def camctl_socket_path() -> Path:
    """The calibration daemon's default socket, where ``camctl`` and ``vision serve`` look."""
    return default_socket_path("camctl")


def ask_daemon(socket_path: Path, request: dict[str, Any], timeout: float = 5.0) -> Any:
    """The daemon's answer to one request; ``DaemonUnreachable`` when none listens or none
    answers."""
    client = socket.socket(socket.AF_UNIX)
    client.settimeout(timeout)
    try:
        client.connect(str(socket_path))
    except (FileNotFoundError, ConnectionRefusedError):
        raise DaemonUnreachable(f"no daemon listening on {socket_path}") from None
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
