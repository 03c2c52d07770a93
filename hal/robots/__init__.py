"""Robot bodies: where each robot carries its camera, and the camera's pose from its joints.

One ``RobotState`` describes a robot for either body: where its feet are on the floor, which
way it faces, its head joints and the sway of a walking gait. Each body's module turns that
state into a ``hal.CameraPose``:

``hal.robots.nao``      NAO V3: head yaw and pitch, the lower or upper camera
``hal.robots.bioloid``  Robotis Bioloid: a webcam on the pan/tilt head servos

The simulator places its cameras with these functions, and the robot code computes the pose of
the real camera with the same ones from the joint angles it reads or commands, so the two can
never disagree about the robot's geometry.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class RobotState:
    """A robot on the floor: feet position, heading, head joints, gait motion.

    In the world frame of the arena (``x``, ``y`` in metres), or in the robot's own frame when
    ``x = y = heading = 0`` (``x`` ahead, ``y`` left). Angles in radians: ``heading`` and
    ``head_yaw`` turn left (a Bioloid's pan), ``head_pitch`` looks down (its tilt),
    ``body_roll`` and ``body_pitch`` tilt the body about the feet; ``bob`` lifts it (m).
    """

    x: float = 0.0
    y: float = 0.0
    heading: float = 0.0
    head_yaw: float = 0.0
    head_pitch: float = 0.0
    body_roll: float = 0.0
    body_pitch: float = 0.0
    bob: float = 0.0


__all__ = ["RobotState"]
