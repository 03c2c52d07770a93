"""Ground truth carried by every simulated frame, in the delivered image's pixel coordinates."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hal.geometry import CameraPose, Intrinsics
from hal.robots import RobotState
from hal.sim.scene import Material, SplField, goal_posts

_POST_MATERIAL = {"yellow": Material.YELLOW_GOAL, "sky-blue": Material.SKY_BLUE_GOAL}


@dataclass(frozen=True, slots=True)
class PostTruth:
    """One goal post: its goal's colour, its side seen from the field, where its base is.

    ``base_px`` is the projection of the point where the post's axis meets the ground, in
    full-resolution pixels ``(u, v)``; ``visible`` is true when that point is inside the image
    and the post itself (not something in front of it) is what the pixel just above it shows.
    ``radius_px`` is the post's apparent radius at its base (None when behind the camera).
    """

    goal: str
    side: str
    base_px: tuple[float, float] | None
    visible: bool
    radius_px: float | None = None


@dataclass(frozen=True, slots=True)
class GroundTruth:
    """What a simulated frame really shows.

    Pixel coordinates are ``(u, v)`` of the delivered 640x480 image (after any flips).

    Attributes
    ----------
    ball_position_m : tuple of float or None
        Ball centre in the world frame, metres (None in scenarios without a ball).
    ball_distance_m : float or None
        Ground distance from the robot's feet to the ball centre.
    ball_center_px, ball_radius_px
        Projection of the ball's centre and its apparent radius (pinhole model).
    ball_pixels : int
        Pixels that show the ball (occlusion and image borders accounted for).
    ball_visible_fraction : float
        ``ball_pixels`` over the area of the projected disc (0 when out of view).
    posts : tuple of PostTruth
    line_mask : numpy.ndarray
        bool ``(H, W)``: pixels showing white field-line paint.
    material : numpy.ndarray
        uint8 ``(H, W)`` ``Material`` per pixel.
    camera_pose : CameraPose
        The camera's pose in the world frame (where the robot is on the field).
    robot : hal.robots.RobotState
        The robot's place and joints. A real NAO knows its head joints (``head_yaw``,
        ``head_pitch``) and not its place; ``hal.robots.nao.head_camera_pose`` gives the pose
        it can know, in its own frame.
    camera : str
    scenario : str
    light : float
        Light intensity relative to the scenario's nominal light.
    """

    ball_position_m: tuple[float, float, float] | None
    ball_distance_m: float | None
    ball_center_px: tuple[float, float] | None
    ball_radius_px: float | None
    ball_pixels: int
    ball_visible_fraction: float
    posts: tuple[PostTruth, ...]
    line_mask: np.ndarray
    material: np.ndarray
    camera_pose: CameraPose
    robot: RobotState
    camera: str
    scenario: str
    light: float

    @property
    def ball_visible(self) -> bool:
        return self.ball_pixels > 0

    def to_json(self) -> dict[str, Any]:
        """Everything but the per-pixel arrays, as plain JSON types."""
        yaw, pitch, roll = self.camera_pose.angles
        return {
            "scenario": self.scenario,
            "camera": self.camera,
            "light": self.light,
            "ball": {
                "visible": self.ball_visible,
                "position_m": _floats(self.ball_position_m),
                "distance_m": self.ball_distance_m,
                "center_px": _floats(self.ball_center_px),
                "radius_px": self.ball_radius_px,
                "pixels": self.ball_pixels,
                "visible_fraction": self.ball_visible_fraction,
            },
            "posts": [
                {
                    "goal": p.goal,
                    "side": p.side,
                    "base_px": _floats(p.base_px),
                    "visible": p.visible,
                    "radius_px": p.radius_px,
                }
                for p in self.posts
            ],
            "line_pixels": int(self.line_mask.sum()),
            "robot": {
                "x_m": self.robot.x,
                "y_m": self.robot.y,
                "heading_deg": math.degrees(self.robot.heading),
                "head_yaw_deg": math.degrees(self.robot.head_yaw),
                "head_pitch_deg": math.degrees(self.robot.head_pitch),
            },
            "camera_pose": {
                "position_m": list(self.camera_pose.position),
                "yaw_deg": math.degrees(yaw),
                "pitch_deg": math.degrees(pitch),
                "roll_deg": math.degrees(roll),
            },
        }


def _floats(values):
    return None if values is None else [float(v) for v in values]


def make_truth(
    *,
    pose: CameraPose,
    intrinsics: Intrinsics,
    material: np.ndarray,
    spl: SplField,
    robot: RobotState,
    ball: tuple[float, float] | None,
    hflip: bool,
    vflip: bool,
    camera: str,
    scenario: str,
    light: float,
) -> GroundTruth:
    """Ground truth from a render's material map and the geometry (before flips are applied
    to the image, which this function applies to the coordinates and maps itself)."""
    w, h = intrinsics.width, intrinsics.height

    def flip(px: np.ndarray) -> tuple[float, float]:
        u, v = float(px[0]), float(px[1])
        return (w - 1 - u if hflip else u, h - 1 - v if vflip else v)

    ball_position = ball_distance = centre = radius_px = None
    ball_pixels, fraction = 0, 0.0
    if ball is not None:
        r = spl.ball_radius
        ball_position = (float(ball[0]), float(ball[1]), r)
        ball_distance = math.hypot(ball[0] - robot.x, ball[1] - robot.y)
        px, depth = pose.project(np.array(ball_position), intrinsics)
        ball_pixels = int(np.count_nonzero(material == Material.BALL))
        if depth > r:
            centre = flip(px)
            radius_px = float(intrinsics.focal_px * r / math.sqrt(depth * depth - r * r))
            fraction = min(1.0, ball_pixels / (math.pi * radius_px**2))

    posts = []
    for goal, side, x, y in goal_posts(spl):
        px, depth = pose.project(np.array([x, y, 0.0]), intrinsics)
        base = visible = radius = None
        if depth > 0:
            base = flip(px)
            radius = float(intrinsics.focal_px * spl.post_radius / depth)
            u, v = int(np.rint(px[0])), int(np.rint(px[1])) - 2
            visible = bool(0 <= u < w and 0 <= v < h and material[v, u] == _POST_MATERIAL[goal])
        posts.append(PostTruth(goal, side, base, bool(visible), radius))

    flips = (slice(None, None, -1 if vflip else 1), slice(None, None, -1 if hflip else 1))
    material = material[flips]
    return GroundTruth(
        ball_position_m=ball_position,
        ball_distance_m=ball_distance,
        ball_center_px=centre,
        ball_radius_px=radius_px,
        ball_pixels=ball_pixels,
        ball_visible_fraction=fraction,
        posts=tuple(posts),
        line_mask=material == Material.LINE,
        material=material,
        camera_pose=pose,
        robot=robot,
        camera=camera,
        scenario=scenario,
        light=light,
    )
