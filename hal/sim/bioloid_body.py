"""The Bioloid's simulated body: how the commanded gait moves it through the maze.

``WalkingModel`` reads the goal positions its servos were sent (from the emulated servos'
control tables: the bytes that came over the bus, not what the behaviour meant to send,
through a ``read_register(servo_id, name)`` the caller gives, for example
``hal.emulated.dynamixel.EmulatedServoBus.register``) and moves the robot as a
biped moves: while a foot is planted, turning its leg at the hip carries the body over it. The
stance leg is the one whose knee is straighter (the other is lifted); between two poses the
body moves ``-L * d(hip pitch)`` forward and turns ``-d(hip yaw)`` with that leg. In double
support (both knees alike) it does not move. Each step slips a little (seeded noise), and a
wall stops it: the robot cannot walk into one.

The head's pan and tilt are the head servos' present positions, so the webcam looks where the
servos actually are.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from hal.robot import RobotDescription
from hal.robots import RobotState
from hal.robots.bioloid import FOOTPRINT_RADIUS, HEAD_JOINTS, LEG_LENGTH_M, head_angles
from hal.servo import AX12A_REGISTERS
from hal.sim.maze import Maze

LIFTED_KNEE_DIFFERENCE_DEG = 10.0
SLIP = 0.05  # relative noise of each step's travel and turn
GAIT_BOB_M = 0.008


class WalkingModel:
    """The robot's pose in ``maze``, moved by the gait its servos receive.

    Parameters
    ----------
    maze : Maze
        Walls to bump into; the robot starts at its start pose.
    read_register : callable
        ``read_register(servo_id, register_name)``: a servo's raw register value.
    description : RobotDescription
        Which servo is which joint.
    seed : int
        Seed of the slip noise.
    """

    def __init__(
        self,
        maze: Maze,
        read_register: Callable[[int, str], int],
        description: RobotDescription,
        seed: int = 0,
    ) -> None:
        self.maze = maze
        self.read_register = read_register
        self.joints = description.joints
        self.state = RobotState(*maze.start, maze.start_heading)
        self.rng = np.random.default_rng(seed)
        self.bumps = 0
        self.distance_m = 0.0
        self._previous = self._goals()

    def _angle(self, name: str, register: str) -> float:
        """Joint ``name``'s angle in degrees from its servo's ``register``."""
        joint = self.joints[name]
        raw = self.read_register(joint.id, register)
        return joint.from_servo(AX12A_REGISTERS[register].from_raw(raw))

    def _goals(self) -> dict[str, float]:
        return {name: self._angle(name, "goal_position") for name in self.joints}

    def _stance(self, pose: dict[str, float]) -> str | None:
        difference = pose["r_knee"] - pose["l_knee"]
        if abs(difference) < LIFTED_KNEE_DIFFERENCE_DEG:
            return None
        return "l" if difference > 0 else "r"

    def observe(self) -> RobotState:
        """Take in the pose the servos were just sent; returns the robot's new state."""
        now = self._goals()
        stance = self._stance(self._previous) or self._stance(now)
        s = self.state
        heading, x, y = s.heading, s.x, s.y
        if stance is not None:
            d_pitch = math.radians(
                now[f"{stance}_hip_pitch"] - self._previous[f"{stance}_hip_pitch"]
            )
            d_yaw = math.radians(now[f"{stance}_hip_yaw"] - self._previous[f"{stance}_hip_yaw"])
            travel = -d_pitch * LEG_LENGTH_M * (1 + SLIP * self.rng.standard_normal())
            turn = -d_yaw * (1 + SLIP * self.rng.standard_normal())
            mid = heading + turn / 2
            nx, ny = x + travel * math.cos(mid), y + travel * math.sin(mid)
            if self.maze.clearance(nx, ny) >= FOOTPRINT_RADIUS - 0.05:
                x, y = nx, ny
                self.distance_m += abs(travel)
            else:
                self.bumps += 1
            heading = (heading + turn + math.pi) % (2 * math.pi) - math.pi
        lifted = stance is not None
        self._previous = now
        pan, tilt = head_angles({j: self._angle(j, "present_position") for j in HEAD_JOINTS})
        self.state = replace(
            s,
            x=x,
            y=y,
            heading=heading,
            head_yaw=pan,
            head_pitch=tilt,
            bob=GAIT_BOB_M if lifted else 0.0,
        )
        return self.state
