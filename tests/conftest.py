"""Shared fixtures: cameras in manual mode with known-good settings."""

from __future__ import annotations

import pytest

import hal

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
