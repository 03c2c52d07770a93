"""The NAO V3's head: its two cameras' mounts, and a camera's pose from the head joints.

Figures from Aldebaran's documentation: the head joint's height when standing, each camera's
offset from the head joint, the lower camera's 40 degree downward mount, the upper camera
mounted upside down, and the head joints' limits.

On the robot, ``camera_pose(RobotState(head_yaw=..., head_pitch=...), "lower")`` is the camera's
pose in the robot's own frame (origin on the floor between the feet, ``x`` ahead, ``y`` left), so
ground positions computed with it are relative to the robot. The simulator gives the same
function the robot's place on the field and gets the world pose.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from hal.geometry import CameraPose, Intrinsics, rot_x, rot_y, rot_z
from hal.robots import RobotState

NECK_HEIGHT = 0.43  # m, head joint above the floor when standing
#: camera name -> (offset from the head joint in m, mount pitch and roll in rad)
CAMERA_MOUNTS = {
    "lower": ((0.0488, 0.0, 0.0238), math.radians(40.0), 0.0),
    "upper": ((0.0539, 0.0, 0.0679), 0.0, math.pi),  # mounted upside down
}
CAMERAS = tuple(CAMERA_MOUNTS)
HEAD_PITCH_LIMITS = (math.radians(-38.5), math.radians(29.5))  # negative looks up
HEAD_YAW_LIMIT = math.radians(119.5)
#: Both cameras: 640x480 with a 58 degree diagonal field of view.
INTRINSICS = Intrinsics.nao()


def camera_pose(state: RobotState, camera: str = "lower") -> CameraPose:
    """Pose of the ``"lower"`` or ``"upper"`` camera of a NAO in ``state``.

    Parameters
    ----------
    state : RobotState
        Head yaw and pitch (rad), and the body's place and sway (all zero: the robot's frame).
    camera : {"lower", "upper"}
    """
    try:
        offset, mount_pitch, mount_roll = CAMERA_MOUNTS[camera]
    except KeyError:
        raise ValueError(f"NAO camera {camera!r}: expected one of {', '.join(CAMERAS)}") from None
    body = rot_z(state.heading) @ rot_x(state.body_roll) @ rot_y(state.body_pitch)
    head = body @ rot_z(state.head_yaw) @ rot_y(state.head_pitch)
    neck = np.array([state.x, state.y, 0.0]) + body @ np.array([0.0, 0.0, NECK_HEIGHT + state.bob])
    position = neck + head @ np.asarray(offset)
    rotation = head @ rot_y(mount_pitch) @ rot_x(mount_roll)
    x, y, z = (float(c) for c in position)
    return CameraPose((x, y, z), rotation)


def head_camera_pose(head_yaw: float, head_pitch: float, camera: str = "lower") -> CameraPose:
    """The camera's pose in the robot's own frame from the two head joints (rad): what the
    robot knows of its camera without a model of its legs."""
    return camera_pose(RobotState(head_yaw=head_yaw, head_pitch=head_pitch), camera)


def clamp_head(head_yaw: float, head_pitch: float) -> tuple[float, float]:
    """Head angles (rad) within the joints' limits."""
    yaw = max(-HEAD_YAW_LIMIT, min(HEAD_YAW_LIMIT, head_yaw))
    return yaw, max(HEAD_PITCH_LIMITS[0], min(HEAD_PITCH_LIMITS[1], head_pitch))


def look_at(
    state: RobotState, target: tuple[float, float, float], image_offset: float = 0.1
) -> RobotState:
    """Head angles that put ``target`` in the lower camera's view, ``image_offset`` of the
    image height below the centre (clamped to the head joints' limits)."""
    yaw = math.atan2(target[1] - state.y, target[0] - state.x) - state.heading
    yaw, _ = clamp_head((yaw + math.pi) % (2 * math.pi) - math.pi, 0.0)
    looking = replace(state, head_yaw=yaw, head_pitch=0.0)
    below_centre = math.atan(image_offset * INTRINSICS.height / INTRINSICS.focal_px)
    for _ in range(3):  # the camera's height depends slightly on the head pitch
        cam = camera_pose(looking, "lower").position
        dist = math.hypot(target[0] - cam[0], target[1] - cam[1])
        depression = math.atan2(cam[2] - target[2], dist)
        pitch = depression - below_centre - CAMERA_MOUNTS["lower"][1]
        _, pitch = clamp_head(yaw, pitch)
        looking = replace(looking, head_pitch=pitch)
    return looking
