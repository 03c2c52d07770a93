"""Object validation (thesis section 4.8): ball, goals and white line points from blobs.

Coordinates are index-image pixels ``(x, y)``.

Ball: found by ``vision.ball`` from the index image; ``Ball`` is what the pipeline reports.

Goal: blobs of a goal colour whose base stands on the field; with two or more posts, the two
whose bases lie closest to one height (the thesis's "parallel" posts) form the goal and its
centre is the midpoint of their bases; with one, that post.

Line points: the centres of white scan lines below the field boundary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hal.geometry import CameraPose, Intrinsics, ground_intersections
from vision.clusters import Blob
from vision.profile import GoalRules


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


@dataclass(frozen=True, slots=True)
class GoalPost:
    colour: str
    base: tuple[float, float]
    area: int


@dataclass(frozen=True, slots=True)
class Goal:
    """A goal of one colour: its posts (one or two) and its centre (the midpoint of the two
    posts' bases, or the single post's base)."""

    colour: str
    posts: tuple[GoalPost, ...]
    centre: tuple[float, float]


@dataclass(frozen=True, slots=True)
class LinePoints:
    """Centres of white scan lines, ``(n, 2)`` float32 ``(x, y)``."""

    points: np.ndarray

    def __len__(self) -> int:
        return len(self.points)


def _boundary_at(boundary: np.ndarray, x: float) -> float:
    return float(boundary[min(max(round(x), 0), boundary.size - 1)])


def validate_goal(
    colour: str, blobs: list[Blob], boundary: np.ndarray, rules: GoalRules
) -> Goal | None:
    """The goal of ``colour`` among its blobs, or None."""
    posts = []
    for blob in blobs:
        if blob.area < rules.min_area:
            continue
        base = (blob.centre[0], float(blob.bbox[3]))
        if base[1] < _boundary_at(boundary, base[0]) - rules.boundary_margin:
            continue
        posts.append(GoalPost(colour, base, blob.area))
    if not posts:
        return None
    if len(posts) == 1:
        return Goal(colour, (posts[0],), posts[0].base)
    best = None
    for i in range(len(posts)):
        for j in range(i + 1, len(posts)):
            a, b = posts[i], posts[j]
            if abs(a.base[0] - b.base[0]) < rules.min_post_separation:
                continue
            score = abs(a.base[1] - b.base[1])
            if best is None or score < best[0]:
                best = (score, a, b)
    if best is None:
        post = max(posts, key=lambda p: p.area)
        return Goal(colour, (post,), post.base)
    _, a, b = best
    left, right = sorted((a, b), key=lambda p: p.base[0])
    centre = ((left.base[0] + right.base[0]) / 2.0, (left.base[1] + right.base[1]) / 2.0)
    return Goal(colour, (left, right), centre)


# --- metric positions -------------------------------------------------------------------------


def distance_from_size(radius_px: float, intrinsics: Intrinsics, ball_radius_m: float) -> float:
    """Distance to a ball of known size from its apparent radius (pinhole model)."""
    return intrinsics.focal_px * ball_radius_m / max(radius_px, 1e-6)


def ground_position(
    x: float, y: float, pose: CameraPose, intrinsics: Intrinsics, height_m: float
) -> tuple[float, float] | None:
    """``(x, y)`` where the ray through full-resolution image point ``(x, y)`` meets the plane
    at ``height_m`` (the ball centre's height), in the frame ``pose`` is given in, or None if it
    points above that plane (``hal.geometry.ground_intersections``)."""
    points, hit = ground_intersections(pose, np.array([[x, y]]), intrinsics, height_m)
    if not hit[0]:
        return None
    return float(points[0, 0]), float(points[0, 1])
