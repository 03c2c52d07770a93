"""The simulated robot's body: how the commanded gait moves it through the maze.

``WalkingModel`` reads the goal positions the servos of an ``EmulatedServoBus`` were sent (the
bytes that came over the bus, not what the behaviour meant to send) and moves the robot as a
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
from dataclasses import replace

import numpy as np

from bioloid.gait import LEG_LENGTH_M
from hal.robot import RobotDescription
from hal.sim.dynamixel import EmulatedServoBus
from hal.sim.maze import ROBOT_RADIUS, BioloidState, Maze

LIFTED_KNEE_DIFFERENCE_DEG = 10.0
SLIP = 0.05  # relative noise of each step's travel and turn
GAIT_BOB_M = 0.008


class WalkingModel:
    """The robot's pose in ``maze``, moved by the gait its servos receive.

    Parameters
    ----------
    maze : Maze
        Walls to bump into; the robot starts at its start pose.
    servos : EmulatedServoBus
        The bus the robot's servos are on.
    description : RobotDescription
        Which servo is which joint.
    seed : int
        Seed of the slip noise.
    """

    def __init__(
        self, maze: Maze, servos: EmulatedServoBus, description: RobotDescription, seed: int = 0
    ) -> None:
        self.maze = maze
        self.servos = servos
        self.joints = description.joints
        self.state = BioloidState(*maze.start, maze.start_heading)
        self.rng = np.random.default_rng(seed)
        self.bumps = 0
        self.distance_m = 0.0
        self._previous = self._goals()

    def _angle(self, name: str, address: int) -> float:
        joint = self.joints[name]
        table = self.servos.servos[joint.id].table
        raw = table[address] | table[address + 1] << 8
        return joint.from_servo((raw - 512) * 300.0 / 1024.0)

    def _goals(self) -> dict[str, float]:
        return {name: self._angle(name, 30) for name in self.joints}

    def _stance(self, pose: dict[str, float]) -> str | None:
        difference = pose["r_knee"] - pose["l_knee"]
        if abs(difference) < LIFTED_KNEE_DIFFERENCE_DEG:
            return None
        return "l" if difference > 0 else "r"

    def observe(self) -> BioloidState:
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
            if self.maze.clearance(nx, ny) >= ROBOT_RADIUS - 0.05:
                x, y = nx, ny
                self.distance_m += abs(travel)
            else:
                self.bumps += 1
            heading = (heading + turn + math.pi) % (2 * math.pi) - math.pi
        lifted = stance is not None
        self._previous = now
        self.state = replace(
            s,
            x=x,
            y=y,
            heading=heading,
            pan=math.radians(self._angle("head_pan", 36)),
            tilt=-math.radians(self._angle("head_tilt", 36)),
            bob=GAIT_BOB_M if lifted else 0.0,
        )
        return self.state
