"""What the pipeline reports of the ball (thesis section 4.8): ``Ball``, and its place, the
distance from its size and the ground position of image points with the camera's pose.

Coordinates are index-image pixels ``(x, y)``. The ball is found by ``vision.ball`` from the
index image; goals are ``vision.goals``'s, line points ``vision.scanlines``'s.
"""

from __future__ import annotations

from dataclasses import dataclass

from hal.geometry import CameraPose, Intrinsics, plane_point
from vision.stages import StageSpec

#: The ball's place (``vision.stages``): its distance from its size, its ground position from
#: the camera's pose.
BALL_POSITION_STAGE = StageSpec(
    "ball_position", ("ball_detected", "index", "pose"), ("ball_located",)
)


@dataclass(frozen=True, slots=True)
class Ball:
    """The ball, in index-image pixels; metric fields are None when unknown.

    ``distance_m`` comes from the apparent size (thesis Fig. 4.26: size falls as one over the
    distance), ``position_m`` from the ground-plane projection when the camera pose is known.
    ``tracked`` marks a position the tracker predicted in a frame without a detection.
    """

    centre: tuple[float, float]
    radius: float
    area: int
    distance_m: float | None = None
    position_m: tuple[float, float] | None = None
    tracked: bool = False


# --- metric positions -------------------------------------------------------------------------


def distance_from_size(radius_px: float, intrinsics: Intrinsics, ball_radius_m: float) -> float:
    """Distance to a ball of known size from its apparent radius (pinhole model)."""
    return intrinsics.focal_px * ball_radius_m / max(radius_px, 1e-6)


def ground_position(
    x: float, y: float, pose: CameraPose, intrinsics: Intrinsics, height_m: float
) -> tuple[float, float] | None:
    """``(x, y)`` where the ray through full-resolution image point ``(x, y)`` meets the plane
    at ``height_m`` (the ball centre's height), in the frame ``pose`` is given in, or None if it
    points above that plane (``hal.geometry.plane_point``)."""
    return plane_point(pose, x, y, intrinsics, height_m)
