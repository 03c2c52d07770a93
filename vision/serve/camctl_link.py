"""The calibration daemon's state for the viewer: its socket asked once a second.

Requires
    the daemon's control socket (``camctl daemon``; ``common.control_socket``) and the URI of
    the camera this server reads, to say whether the daemon drives the same one.
Provides
    ``state``: the daemon's state, the reason, its statistics and settings and
    ``same_camera``; None while no daemon answers (none started, or it went away).
"""

from __future__ import annotations

import asyncio
import contextlib
from pathlib import Path
from typing import Any

from common.control_socket import DaemonUnreachable, ask_daemon

#: How often the daemon is asked (s).
POLL_S = 1.0
#: How long one question waits for the daemon's answer (s): a busy daemon is skipped.
ANSWER_S = 0.5
#: What of the daemon's status the viewer shows.
SHOWN = ("state", "reason", "msv", "u", "v", "settings", "camera")


class CamctlLink:
    def __init__(self, socket_path: Path, camera_uri: str | None) -> None:
        self.socket_path = socket_path
        self.camera_uri = camera_uri
        self.state: dict[str, Any] | None = None

    async def ask(self) -> dict[str, Any] | None:
        """The daemon's state now, None when none answers."""
        if not self.socket_path.exists():
            return None
        with contextlib.suppress(DaemonUnreachable, OSError):
            answer = await asyncio.get_running_loop().run_in_executor(
                None, ask_daemon, self.socket_path, {"command": "status"}, ANSWER_S
            )
            if isinstance(answer, dict) and answer.get("ok"):
                state = {k: answer.get(k) for k in SHOWN}
                state["same_camera"] = answer.get("camera") == self.camera_uri
                return state
        return None

    async def poll(self) -> None:
        """Keep ``state`` current until cancelled."""
        while True:
            self.state = await self.ask()
            await asyncio.sleep(POLL_S)
