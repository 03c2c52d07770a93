"""What every camera that plays stored frames back shares: it has no controls, and it closes.

``hal.replay.ReplayCamera`` (MCAP recordings) and ``hal.raw_frames.RawFramesCamera`` (frame
dumps) build on ``Playback``; each says in ``no_controls`` why nothing can be re-exposed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self

from hal.camera import CameraInfo
from hal.errors import CameraClosedError
from hal.settings import CameraSettings, ControlInfo, refuse_writes


class Playback:
    """The ``Camera`` protocol's parts a playback has in common (see the module docstring)."""

    info: CameraInfo
    #: Completes "URI ..." in the message that refuses a control write.
    no_controls = "plays stored frames and cannot re-expose them"
    _closed = False

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._closed = True

    def control_info(self) -> dict[str, ControlInfo]:
        return {}

    def apply(self, settings: CameraSettings | Mapping[str, Any]) -> None:
        refuse_writes(settings, f"{self.info.uri} {self.no_controls}")

    def _check_open(self) -> None:
        if self._closed:
            raise CameraClosedError(f"camera {self.info.uri} is closed")
