"""The Robotis Bioloid humanoid: its webcam on the pan/tilt head servos, its legs and footprint.

The webcam sits ``CAMERA_FORWARD`` ahead of the pan axis at ``CAMERA_HEIGHT`` above the floor
(the Micro-Rato build of the thesis's chapter 5). The head servos ``head_pan`` and
``head_tilt`` are in the robot description's joint degrees (``hal.robot_description``): pan left
positive, tilt *up* positive, as the servos are mounted; ``head_angles`` turns them into the
``RobotState`` convention (pitch down positive, radians).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from hal.geometry import CameraPose, Intrinsics, rot_x, rot_y, rot_z
from hal.robots import RobotState

CAMERA_HEIGHT = 0.38  # m, webcam above the floor
CAMERA_FORWARD = 0.03  # m, webcam ahead of the pan axis
#: A 640x480 webcam with a 60 degree diagonal field of view.
WEBCAM = Intrinsics.from_diagonal_fov(640, 480, 60.0)
FOOTPRINT_RADIUS = 0.15  # m, for collisions and path checks
LEG_LENGTH_M = 0.16  # hip to ankle: a hip pitch of a radians moves the body L * a
HEAD_JOINTS = ("head_pan", "head_tilt")


def camera_pose(state: RobotState) -> CameraPose:
    """The webcam's pose for a robot in ``state`` (``head_yaw`` is the pan, ``head_pitch`` the
    tilt, ``body_roll`` the gait's roll; zero place and heading: the robot's own frame)."""
    yaw = state.heading + state.head_yaw
    position = (
        state.x + CAMERA_FORWARD * math.cos(yaw),
        state.y + CAMERA_FORWARD * math.sin(yaw),
        CAMERA_HEIGHT + state.bob,
    )
    return CameraPose(position, rot_z(yaw) @ rot_y(state.head_pitch) @ rot_x(state.body_roll))


def head_angles(joints: Mapping[str, float]) -> tuple[float, float]:
    """``(pan, tilt)`` in radians (pan left, tilt down positive) from the head servos' joint
    angles in degrees (``{"head_pan": ..., "head_tilt": ...}``)."""
    return math.radians(joints["head_pan"]), -math.radians(joints["head_tilt"])


def head_joints(pan: float, tilt: float) -> dict[str, float]:
    """The head servos' joint angles in degrees for a pan and tilt in radians."""
    return {"head_pan": math.degrees(pan), "head_tilt": -math.degrees(tilt)}


def head_camera_pose(joints: Mapping[str, float]) -> CameraPose:
    """The webcam's pose in the robot's own frame from the head servos' joint angles."""
    pan, tilt = head_angles(joints)
    return camera_pose(RobotState(head_yaw=pan, head_pitch=tilt))
