"""Shared fixtures: the compiled kernels, cameras in manual mode with known-good settings."""

from __future__ import annotations

import fcntl
import tempfile
from pathlib import Path

import pytest

import hal


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """The pipeline's numba kernels compiled before any test runs.

    On a fresh clone the first frame through the pipeline compiles them: 17 s on a quiet
    two-core machine, twice that with two workers compiling at once. A test that waits 10 s
    for a server's first frame then fails, and which one depends on the order. So each
    worker runs one frame through the pipeline here, one worker at a time (the first compiles
    and fills numba's on-disk cache, the others load it).
    """
    from vision.config import default_config
    from vision.pipeline import Pipeline

    lock = Path(tempfile.gettempdir()) / "humanoid-vision-kernels.lock"
    with open(lock, "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        with hal.open_camera("sim://spl?seed=3") as camera:
            frame = camera.capture()
        Pipeline(default_config()).process(frame.yuyv, frame.truth.camera_pose)


MANUAL = {"auto_exposure": False, "auto_gain": False, "auto_white_balance": False}


@pytest.fixture
def open_manual():
    """Open a camera URI in manual mode with the packaged config's settings."""
    from vision.config import default_config

    opened = []

    def _open(uri: str, **controls):
        camera = hal.open_camera(uri)
        opened.append(camera)
        camera.apply(default_config().camera.replace(**controls))
        return camera

    yield _open
    for camera in opened:
        camera.close()
