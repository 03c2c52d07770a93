"""What the frame-server tests share: a server on a free port, and a recording to serve."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import hal
from hal.recording import Recorder
from vision.config import Config, default_config
from vision.pipeline import Pipeline
from vision.serve.frame_server import BackgroundServer, make_server
from vision.serve.live_calibration import LiveCalibration


def background_server(
    camera: str = "sim://spl?seed=3",
    *,
    config: Config | None = None,
    config_path: Path | None = None,
    max_fps: float = 30.0,
    **options: Any,
) -> BackgroundServer:
    config = config or default_config()
    server = make_server(
        camera,
        Pipeline(config),
        LiveCalibration(config, config_path),
        max_fps=max_fps,
        port=0,
        **{"camctl_socket": None, **options},
    )
    return BackgroundServer(server)


def record_frames(path: Path, frames: int, uri: str = "sim://spl?seed=5") -> list[hal.Frame]:
    """A short recording of ``uri`` at ``path``; the frames it holds."""
    kept = []
    with hal.open_camera(uri) as camera, Recorder(path, camera.info) as recorder:
        for _ in range(frames):
            frame = camera.capture()
            recorder.write(frame)
            kept.append(frame)
    return kept


def run(coroutine: Callable[[], Awaitable[Any]]) -> Any:
    return asyncio.run(asyncio.wait_for(coroutine(), 60))
