"""One capture, as every camera backend delivers it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hal.settings import CameraSettings


@dataclass(frozen=True, slots=True)
class HeadJoints:
    """The head joints a robot read when the frame was taken, radians (yaw left positive,
    pitch down positive): what a NAO knows of where its camera looks, unlike the simulator's
    ground truth of where the robot stands."""

    yaw: float
    pitch: float


@dataclass(frozen=True, slots=True)
class Frame:
    """One captured image and what was in effect when it was exposed.

    Attributes
    ----------
    yuyv : numpy.ndarray
        Shape ``(height, 2 * width)``, dtype uint8: packed ``Y0 U Y1 V`` macropixels, exactly
        the bytes V4L2 delivers for ``V4L2_PIX_FMT_YUYV``.
    width, height : int
        Image size in pixels.
    timestamp_ns : int
        Start of exposure on the monotonic clock, in nanoseconds.
    sequence : int
        Frame counter of the stream; a gap means frames were dropped.
    camera : str
        Which camera took it (``"lower"``, ``"upper"``, or the device's name).
    settings : CameraSettings
        The controls in effect while this frame was exposed (after any control delay).
    truth : object or None
        Ground truth, for simulated frames only (``hal.sim.GroundTruth``); robot-side code
        never reads it.
    head : HeadJoints or None
        The robot's head joints at the frame, from a backend that knows them (the simulated
        robot reports its own); None otherwise.
    """

    yuyv: np.ndarray
    width: int
    height: int
    timestamp_ns: int
    sequence: int
    camera: str
    settings: CameraSettings
    truth: Any = None
    head: HeadJoints | None = None

    def __post_init__(self) -> None:
        expected = (self.height, 2 * self.width)
        if self.yuyv.shape != expected or self.yuyv.dtype != np.uint8:
            raise ValueError(
                f"a YUYV frame of {self.width}x{self.height} must be a uint8 array of shape "
                f"{expected}, got {self.yuyv.dtype} {self.yuyv.shape}"
            )

    @property
    def luma(self) -> np.ndarray:
        """The Y plane, shape ``(height, width)`` (a view, no copy)."""
        return self.yuyv[:, 0::2]
