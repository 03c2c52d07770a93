"""The ``Camera`` protocol every backend implements, and the description a camera gives."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from hal.frame import Frame
from hal.settings import CameraSettings, ControlInfo


@dataclass(frozen=True, slots=True)
class CameraInfo:
    """What a camera is.

    Attributes
    ----------
    uri : str
        The URI it was opened with.
    driver : str
        Backend name (``"sim"``, ``"nao"``, ``"uvc"``, ``"replay"``).
    width, height : int
        Image size in pixels.
    fps : float
        Nominal frame rate.
    cameras : tuple of str
        Names accepted by ``select`` (one name for single-camera devices).
    card : str
        What the device calls itself (V4L2's ``card``, e.g. ``"UVC Camera (046d:0825)"``).
    kernel_driver : str
        The kernel driver's name (V4L2's ``driver``, e.g. ``"uvcvideo"``); empty when none.
    """

    uri: str
    driver: str
    width: int
    height: int
    fps: float
    cameras: tuple[str, ...]
    card: str = ""
    kernel_driver: str = ""


@runtime_checkable
class Camera(Protocol):
    """A source of ``Frame`` objects with controls.

    Use it as a context manager; ``capture`` blocks until the next frame. ``apply`` takes full
    ``CameraSettings`` or a mapping of some controls (the others are kept); values are checked
    against ``control_info()`` first, and nothing is written when any value is refused.
    """

    info: CameraInfo

    def __enter__(self) -> Camera: ...

    def __exit__(self, *exc: object) -> None: ...

    def close(self) -> None: ...

    def capture(self, timeout: float = 1.0) -> Frame: ...

    @property
    def settings(self) -> CameraSettings: ...

    def apply(self, settings: CameraSettings | Mapping[str, Any]) -> None: ...

    def control_info(self) -> dict[str, ControlInfo]: ...

    @property
    def selected(self) -> str: ...

    def select(self, name: str) -> None: ...
