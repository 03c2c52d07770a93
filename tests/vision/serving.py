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


#: Ranges no object of the simulator's field has: classes set to them see nothing.
LOST = {"hue": (300, 305), "saturation": (250, 255), "value": (250, 255)}


def blind_start(names: tuple[str, ...]) -> Config:
    """The packaged configuration with the classes ``names`` set where nothing is."""
    from dataclasses import replace

    packaged = default_config()
    return replace(
        packaged,
        colours=tuple(replace(c, **LOST) if c.name in names else c for c in packaged.colours),
    )


def calibrate_on_a_frozen_frame(
    uri: str, start: Config, path: Path, requests: list[dict[str, Any]]
) -> list[dict[str, Any]]:
    """What a user does on a new field, through the protocol: ``vision serve`` on ``uri``
    with ``start`` (its file ``path``), the packaged camera settings, a frozen frame after
    three, each of ``requests`` (``type`` and its fields), then save. Their replies."""
    from vision.camera_fit import apply_config_settings
    from vision.config import save_config
    from vision.serve.frame_client import FrameClient

    save_config(start, path)
    serving = background_server(uri, config=start, config_path=path)
    apply_config_settings(serving.server.vision.camera, default_config())  # as vision serve does
    with serving as running:

        async def scenario() -> list[dict[str, Any]]:
            async with await FrameClient.connect(running.url) as client:
                for _ in range(3):
                    await client.next_frame()
                assert (await client.request("freeze", on=True))["ok"]
                replies = [
                    await client.request(r["type"], **{k: v for k, v in r.items() if k != "type"})
                    for r in requests
                ]
                assert (await client.request("save"))["ok"]
                return replies

        replies: list[dict[str, Any]] = run(scenario)
    return replies
