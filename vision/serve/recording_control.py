"""The viewer's record button: start a recording of the served loop under a fresh name, or
stop it.

Requires
    the vision loop (it writes the frames and their detections on its writer's thread) and
    the folder recordings go to.
Provides
    the recording's status for the reply (path, frames written so far), or None when none
    runs.
"""

from __future__ import annotations

import asyncio
import time
from pathlib import Path
from typing import Any

from vision.serve.vision_loop import VisionLoop


def fresh_path(folder: Path, now: float | None = None) -> Path:
    """``folder/serve-YYYYmmdd-HHMMSS.mcap``, with ``-2``, ``-3``... when a recording of the
    same second is already there."""
    stem = time.strftime("serve-%Y%m%d-%H%M%S", time.localtime(now))
    path, n = folder / f"{stem}.mcap", 1
    while path.exists():
        n += 1
        path = folder / f"{stem}-{n}.mcap"
    return path


class RecordingControl:
    """Starts and stops the vision loop's recording, off the event loop's thread (opening and
    closing a file may block)."""

    def __init__(self, loop: VisionLoop, folder: Path) -> None:
        self.loop = loop
        self.folder = folder

    async def switch(self, on: bool) -> dict[str, Any]:
        aio = asyncio.get_running_loop()
        status: dict[str, Any] | None
        if on:
            status = await aio.run_in_executor(
                None, self.loop.start_recording, fresh_path(self.folder)
            )
        else:
            status = await aio.run_in_executor(None, self.loop.stop_recording)
        return {"recording": status, "on": on}
