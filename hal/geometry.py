"""Camera geometry: poses, the pinhole model (the NAO's by default), rotations.

World frame (the SPL field): origin at the centre spot, ``x`` toward the yellow goal, ``y`` to
the left when looking along ``x``, ``z`` up; metres. A camera's own frame has ``x`` forward
(the optical axis), ``y`` left and ``z`` up; a pixel ``(u, v)`` (``u`` right, ``v`` down, origin
at the top-left corner) looks along ``(f, cx - u, cy - v)`` in that frame.

A rotation built as ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` has positive pitch looking *down* and
positive yaw turning *left*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: NAO V3 camera: 640x480 with a 58 degree diagonal field of view (Aldebaran's figure).
NAO_WIDTH = 640
NAO_HEIGHT = 480
NAO_DIAGONAL_FOV_DEG = 58.0


def rot_x(angle: float) -> np.ndarray:
    """Rotation about ``x`` by ``angle`` radians (roll)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Rotation about ``y`` by ``angle`` radians; positive tilts ``x`` down (pitch)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation about ``z`` by ``angle`` radians; positive turns ``x`` left (yaw)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, slots=True)
class Intrinsics:
    """Pinhole camera: focal length and principal point in pixels, image size.

    The NAO's lenses are close enough to distortion-free at this resolution that the thesis
    (and most SPL teams of that era) used a plain pinhole model.
    """

    width: int
    height: int
    focal_px: float
    cx: float
    cy: float

    @classmethod
    def from_diagonal_fov(cls, width: int, height: int, fov_deg: float) -> Intrinsics:
        half_diagonal = 0.5 * math.hypot(width, height)
        focal = half_diagonal / math.tan(math.radians(fov_deg) / 2.0)
        return cls(width, height, focal, (width - 1) / 2.0, (height - 1) / 2.0)

    @classmethod
    def nao(cls) -> Intrinsics:
        """The NAO V3 camera (focal length about 721.6 px at 640x480)."""
        return cls.from_diagonal_fov(NAO_WIDTH, NAO_HEIGHT, NAO_DIAGONAL_FOV_DEG)

    def scaled(self, factor: float) -> Intrinsics:
        """The same camera seen at ``factor`` times the resolution, where pixel ``(u, v)`` of
        the scaled image samples pixel ``(u / factor, v / factor)`` of the full one (as the
        index image samples every other row and column)."""
        return Intrinsics(
            round(self.width * factor),
            round(self.height * factor),
            self.focal_px * factor,
            self.cx * factor,
            self.cy * factor,
        )

    def binned(self, k: int) -> Intrinsics:
        """The same camera whose image is the mean of each ``k`` x ``k`` block of this one's
        (a sensor's scaled mode): pixel ``(u, v)`` of it is the block around
        ``(k u + (k - 1) / 2, k v + (k - 1) / 2)``."""
        return Intrinsics(
            self.width // k,
            self.height // k,
            self.focal_px / k,
            (self.cx - (k - 1) / 2) / k,
            (self.cy - (k - 1) / 2) / k,
        )

    def pixel_directions(self) -> np.ndarray:
        """Unit viewing directions of every pixel centre in the camera frame, ``(H, W, 3)``."""
        u = np.arange(self.width, dtype=np.float64)
        v = np.arange(self.height, dtype=np.float64)
        uu, vv = np.meshgrid(u, v)
        d = np.stack([np.full_like(uu, self.focal_px), self.cx - uu, self.cy - vv], axis=-1)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return d.astype(np.float32)


@dataclass(frozen=True, slots=True)
class CameraPose:
    """Where a camera is and how it is turned, in the world frame.

    Attributes
    ----------
    position : tuple of float
        Optical centre ``(x, y, z)`` in metres.
    rotation : numpy.ndarray
        3x3 matrix taking camera-frame vectors to world-frame vectors.
    """

    position: tuple[float, float, float]
    rotation: np.ndarray

    @classmethod
    def from_angles(
        cls, position: tuple[float, float, float], yaw: float, pitch: float, roll: float = 0.0
    ) -> CameraPose:
        """A pose from yaw (left positive), pitch (down positive) and roll, in radians."""
        x, y, z = (float(c) for c in position)
        return cls((x, y, z), rot_z(yaw) @ rot_y(pitch) @ rot_x(roll))

    @property
    def angles(self) -> tuple[float, float, float]:
        """``(yaw, pitch, roll)`` in radians of the rotation ``Rz(yaw) Ry(pitch) Rx(roll)``."""
        r = self.rotation
        pitch = math.asin(max(-1.0, min(1.0, -float(r[2, 0]))))
        yaw = math.atan2(float(r[1, 0]), float(r[0, 0]))
        roll = math.atan2(float(r[2, 1]), float(r[2, 2]))
        return yaw, pitch, roll

    def key(self) -> tuple[float, ...]:
        """A hashable identity of the pose, for caching renders of a camera that does not move."""
        return (*self.position, *np.round(self.rotation, 12).ravel().tolist())

    def project(self, points: np.ndarray, intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
        """Project world points ``(..., 3)`` to pixels.

        Returns
        -------
        pixels : numpy.ndarray
            ``(..., 2)`` pixel coordinates ``(u, v)``; meaningless where ``depth <= 0``.
        depth : numpy.ndarray
            Distance along the optical axis in metres (negative behind the camera).
        """
        rel = np.asarray(points, dtype=np.float64) - np.asarray(self.position)
        cam = rel @ self.rotation  # world -> camera frame (rotation is orthonormal)
        depth = cam[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = intrinsics.cx - intrinsics.focal_px * cam[..., 1] / depth
            v = intrinsics.cy - intrinsics.focal_px * cam[..., 2] / depth
        return np.stack([u, v], axis=-1), depth


def _world_rays(pose: CameraPose, pixels: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """The rays through full-resolution pixels ``(n, 2)`` in the pose's frame, ``(n, 3)``
    (not unit length: one metre along the optical axis)."""
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    f = intrinsics.focal_px
    rays = np.stack(
        [
            np.ones(len(pixels)),
            (intrinsics.cx - pixels[:, 0]) / f,
            (intrinsics.cy - pixels[:, 1]) / f,
        ],
        axis=1,
    )
    world: np.ndarray = rays @ pose.rotation.T
    return world


def world_ray(
    pose: CameraPose, u: float, v: float, intrinsics: Intrinsics
) -> tuple[float, float, float]:
    """The ray through one full-resolution pixel ``(u, v)`` in the pose's frame (not unit
    length: one metre along the optical axis). The scalar case of the rays of
    ``ground_intersections``, for code that places one thing a frame: for a single point
    numpy's per-call costs are many times the arithmetic."""
    f = intrinsics.focal_px
    r1, r2 = (intrinsics.cx - u) / f, (intrinsics.cy - v) / f
    (a, b, c), (d, e, g), (h, i, j) = pose.rotation.tolist()
    return a + r1 * b + r2 * c, d + r1 * e + r2 * g, h + r1 * i + r2 * j


def plane_point(
    pose: CameraPose,
    u: float,
    v: float,
    intrinsics: Intrinsics,
    height_m: float = 0.0,
    *,
    upward: bool = False,
) -> tuple[float, float] | None:
    """Where the ray through one full-resolution pixel meets the horizontal plane at
    ``height_m``: ``(x, y)`` in metres, or None where ``ground_intersections`` (or, with
    ``upward``, ``plane_intersections``: a plane above the camera too) says it does not."""
    wx, wy, wz = world_ray(pose, u, v, intrinsics)
    ox, oy, oz = pose.position
    if upward:
        if abs(wz) <= 1e-9:
            return None
        t = (height_m - oz) / wz
        if t <= 0:
            return None
    else:
        above = oz - height_m
        if not (wz < -1e-6 and above > 0):
            return None
        t = -above / wz
    return wx * t + ox, wy * t + oy


def ground_intersections(
    pose: CameraPose, pixels: np.ndarray, intrinsics: Intrinsics, height_m: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Where the rays through full-resolution pixels meet the horizontal plane at ``height_m``.

    Parameters
    ----------
    pose : CameraPose
        The camera's pose, in the frame the points are wanted in (the robot's own frame gives
        robot-relative points, the world frame world points).
    pixels : numpy.ndarray
        ``(n, 2)`` pixel coordinates ``(u, v)`` of the full-resolution image.
    intrinsics : Intrinsics
    height_m : float
        Height of the plane (0: the floor; a ball's radius: its centre's plane).

    Returns
    -------
    points : numpy.ndarray
        ``(n, 2)`` ``(x, y)`` in metres, meaningless where ``hit`` is false.
    hit : numpy.ndarray
        bool ``(n,)``: the ray points down to the plane (not at or above the horizon, and the
        camera is above the plane).
    """
    world = _world_rays(pose, pixels, intrinsics)
    origin = np.asarray(pose.position, dtype=np.float64)
    above = origin[2] - height_m
    hit = (world[:, 2] < -1e-6) & (above > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(hit, -above / world[:, 2], 0.0)
    return world[:, :2] * t[:, None] + origin[:2], hit


def plane_intersections(
    pose: CameraPose, pixels: np.ndarray, intrinsics: Intrinsics, height_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Where the rays through full-resolution pixels meet the horizontal plane at ``height_m``
    ahead of the camera, whether they point down to it or up (a goal's crossbar above a NAO's
    camera): as ``ground_intersections``, ``hit`` false where a ray runs parallel to the
    plane or meets it only behind the camera."""
    world = _world_rays(pose, pixels, intrinsics)
    origin = np.asarray(pose.position, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (height_m - origin[2]) / world[:, 2]
    hit = (np.abs(world[:, 2]) > 1e-9) & (t > 0)
    t = np.where(hit, t, 0.0)
    return world[:, :2] * t[:, None] + origin[:2], hit
