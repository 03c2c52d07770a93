"""The Bioloid's simulated body: how the commanded gait moves it through the maze.

``WalkingModel`` reads the goal positions its servos were sent (from the emulated servos'
control tables: the bytes that came over the bus, not what the behaviour meant to send,
through a ``read_register(servo_id, name)`` the caller gives, for example
``hal.emulated.dynamixel.EmulatedServoBus.register``) and moves the robot as a
biped moves: while a foot is planted, turning its leg at the hip carries the body over it. The
stance leg is the one whose knee is straighter (the other is lifted); between two poses the
body moves ``-L * d(hip pitch)`` forward and turns ``-d(hip yaw)`` with that leg. In double
support (both knees alike) it does not move. Each robot's steps are a little short of the
nominal stride and drift to one side (``STRIDE_SHARE``, ``DRIFT_SIGMA``, drawn from the seed),
each step slips a little more (seeded noise), and a wall stops it: the robot cannot walk into
one. A leg that pushes the body against a wall is pushed back: its hip pitch servo feels
``WALL_LOAD_PERCENT`` of its torque (through the ``push(servo_id, percent)`` the caller gives,
for example ``hal.emulated.dynamixel.EmulatedServoBus.apply_torque``), which the servo reports
as its present load, as a real AX-12A would.

The head's pan and tilt are the head servos' present positions, so the webcam looks where the
servos actually are.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from hal.robot_description import RobotDescription
from hal.robots import RobotState
from hal.robots.bioloid import FOOTPRINT_RADIUS, HEAD_JOINTS, LEG_LENGTH_M, head_angles
from hal.servo import AX12A_REGISTERS
from hal.sim.maze import Maze

LIFTED_KNEE_DIFFERENCE_DEG = 10.0
SLIP = 0.05  # relative noise of each step's travel and turn
#: Each robot (each seed) walks its own way: its steps cover a share of the nominal stride
#: drawn from this range (feet slide back on carpet), and it drifts to one side by a turn per
#: radian of hip travel drawn with this standard deviation (one leg pushes harder; 0.1 is
#: about 1.6 degrees a full step). Odometry that assumes the nominal gait is off by both.
STRIDE_SHARE = (0.85, 1.05)
DRIFT_SIGMA = 0.1
GAIT_BOB_M = 0.008
#: The load on the stance leg's hip servo while a wall holds the body (percent of the servo's
#: maximum torque): the leg pushes the robot's weight against it. A guess, not a measurement.
WALL_LOAD_PERCENT = 60.0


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
    push : callable, optional
        ``push(servo_id, percent)``: an outside torque on a servo (a wall pushing back on a
        leg); without it, bumps are only counted.
    """

    def __init__(
        self,
        maze: Maze,
        read_register: Callable[[int, str], int],
        description: RobotDescription,
        seed: int = 0,
        push: Callable[[int, float], None] | None = None,
    ) -> None:
        self.maze = maze
        self.push = push
        self.read_register = read_register
        self.joints = description.joints
        self.state = RobotState(*maze.robot_start_place, maze.start_heading)
        self.rng = np.random.default_rng(seed)
        self.stride_share = float(self.rng.uniform(*STRIDE_SHARE))
        self.drift = float(DRIFT_SIGMA * self.rng.standard_normal())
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

    def _push_back(self, stance: str, blocked: bool) -> None:
        """The wall pushes on the stance leg's hip while it holds the body, on neither hip
        otherwise."""
        if self.push is None:
            return
        for side in "rl":
            held = blocked and side == stance
            self.push(self.joints[f"{side}_hip_pitch"].id, WALL_LOAD_PERCENT if held else 0.0)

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
            slip = 1 + SLIP * self.rng.standard_normal()
            travel = -d_pitch * LEG_LENGTH_M * self.stride_share * slip
            turn = -d_yaw * (1 + SLIP * self.rng.standard_normal()) + self.drift * abs(d_pitch)
            mid = heading + turn / 2
            nx, ny = x + travel * math.cos(mid), y + travel * math.sin(mid)
            blocked = self.maze.clearance(nx, ny) < FOOTPRINT_RADIUS - 0.05
            if not blocked:
                x, y = nx, ny
                self.distance_m += abs(travel)
            else:
                self.bumps += 1
            self._push_back(stance, blocked)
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
