"""Object validation (thesis section 4.8): ball, goals and white line points from blobs.

Coordinates are index-image pixels ``(x, y)``.

Ball: orange blobs at least ``min_area`` large, roughly round, not above the field boundary
(orange things off the field: boxes, posters, people); of those, the one closest to the robot
(the bottom-centre of the image, as the thesis does without a pose). Its centre and radius come
from a circle fitted to the scan lines' ends, which stays right when the ball's shaded underside
or a line in front of it drops out of the orange class.

Goal: blobs of a goal colour whose base stands on the field; with two or more posts, the two
whose bases lie closest to one height (the thesis's "parallel" posts) form the goal and its
centre is the midpoint of their bases; with one, that post.

Line points: the centres of white scan lines below the field boundary.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hal.geometry import CameraPose, Intrinsics, ground_intersections
from vision.clusters import Blob
from vision.profile import BallRules, GoalRules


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


def fit_circle(points: np.ndarray) -> tuple[float, float, float] | None:
    """Least-squares (Kasa) circle through ``(n, 2)`` points: ``(cx, cy, r)`` or None.

    Solves ``x^2 + y^2 = p x + q y + c`` by its 3x3 normal equations.
    """
    if len(points) < 3:
        return None
    x, y = points[:, 0], points[:, 1]
    a = np.column_stack([x, y, np.ones_like(x)])
    b = x * x + y * y
    try:
        p, q, c = np.linalg.solve(a.T @ a, a.T @ b)
    except np.linalg.LinAlgError:
        return None
    cx, cy = p / 2.0, q / 2.0
    r2 = c + cx * cx + cy * cy
    if not np.isfinite(r2) or r2 <= 0:
        return None
    return float(cx), float(cy), float(math.sqrt(r2))


def _boundary_at(boundary: np.ndarray, x: float) -> float:
    return float(boundary[min(max(round(x), 0), boundary.size - 1)])


def validate_ball(
    blobs: list[Blob],
    ends: Callable[[int], np.ndarray],
    boundary: np.ndarray,
    rules: BallRules,
    image_shape: tuple[int, int],
) -> tuple[Ball | None, list[Blob]]:
    """Pick the ball among orange blobs.

    Parameters
    ----------
    blobs : list of Blob
    ends : callable
        ``ends(i)`` gives blob ``i``'s scan-line ends as ``(n, 2)`` points (asked only for
        blobs that pass the size test).
    boundary : numpy.ndarray
        Field boundary row per column.
    rules : BallRules
    image_shape : tuple of int
        ``(h, w)`` of the index image.

    Returns
    -------
    ball : Ball or None
    candidates : list of Blob
        Blobs that passed the size, shape and field tests (the thesis's small circles).
    """
    h, w = image_shape
    robot = (w / 2.0, float(h))
    best, best_d, candidates = None, math.inf, []
    for i, blob in enumerate(blobs):
        if blob.area < rules.min_area:
            continue
        aspect = blob.width / max(blob.height, 1)
        if aspect > rules.max_aspect or 1.0 / aspect > rules.max_aspect:
            continue
        size = max(blob.width, blob.height) / 2.0
        fit = fit_circle(ends(i))
        if fit is not None and 0.3 * size <= fit[2] <= 1.5 * size:
            # Line ends are pixel centres; the ball's edge lies half a pixel beyond them.
            cx, cy, radius = fit[0], fit[1], fit[2] + 0.5
        else:
            cx = (blob.bbox[0] + blob.bbox[2]) / 2.0
            cy = (blob.bbox[1] + blob.bbox[3]) / 2.0
            radius = size
        if cy < _boundary_at(boundary, cx) - rules.boundary_margin:
            continue
        candidates.append(blob)
        d = math.hypot(cx - robot[0], cy - robot[1])
        if d < best_d:
            best, best_d = Ball((cx, cy), radius, blob.area), d
    return best, candidates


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
