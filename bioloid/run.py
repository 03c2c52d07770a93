"""Maze runs on the robot: the behaviour, the vision and the servos in one loop.

``run_robot(camera_uri, servo_port)`` runs both Micro-Rato rounds with a camera and a servo bus:
each step sends the gait's poses through the servo HAL (``hal.robot.Robot`` on
``hal.servo.DynamixelBus``), reads the head servos' positions back, computes the webcam's pose
from them (``hal.robots.bioloid``), takes a frame, and lets the behaviour decide. There is no
ground truth: the outcome is what the behaviour believes.

The same loop (``MazeLoop``) runs in simulation in ``bioloid.simulated_run``, where the camera
is ``sim://maze`` and the servos are emulated; this module imports nothing of the simulator.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import hal
from bioloid.behaviour import MazeBehaviour
from bioloid.detect import MicroRatoPipeline, default_micro_rato_config
from bioloid.gait import WalkCommand, standing_pose, step_poses
from hal.robot import Robot, load_robot_description
from hal.robots import RobotState
from hal.robots.bioloid import HEAD_JOINTS, WEBCAM, camera_pose, head_angles, head_joints
from hal.servo import DynamixelBus
from vision.camera_fit import apply_config

if TYPE_CHECKING:
    from hal.recording import Recorder

POSE_S = 0.125  # simulated seconds per gait pose: two steps a second
MAX_STEPS_PER_ROUND = 500
#: A lost or corrupt status packet is tried again this often before a run gives up on it.
BUS_RETRIES = 3


@dataclass
class RunResult:
    """The outcome of one run (simulated times in seconds)."""

    seed: int
    reached_beacon: bool = False
    beacon_time_s: float | None = None
    returned: bool = False
    return_time_s: float | None = None
    steps: int = 0
    bumps: int = 0
    bus_retries: int = 0
    believed: list[str] = field(default_factory=list)

    def summary(self) -> str:
        one = (
            f"beacon reached in {self.beacon_time_s:.0f} s"
            if self.reached_beacon
            else "beacon not reached"
        )
        two = (
            f"back in the start area {self.return_time_s:.0f} s later"
            if self.returned
            else "not back in the start area"
        )
        retries = f", {self.bus_retries} servo retries" if self.bus_retries else ""
        return (
            f"maze {self.seed}: {one}, {two} ({self.steps} steps, {self.bumps} wall bumps{retries})"
        )


def robot_description_path() -> Path:
    return Path(str(resources.files("bioloid").joinpath("data/bioloid-humanoid.toml")))


class MazeLoop:
    """One step at a time: gait poses out through the servo HAL, one frame in, a decision."""

    def __init__(
        self,
        robot: Robot,
        camera: hal.Camera,
        behaviour: MazeBehaviour,
        pipeline: MicroRatoPipeline,
        transmit: Callable[[dict[str, float]], None],
    ) -> None:
        self.robot, self.camera, self.behaviour, self.pipeline = robot, camera, behaviour, pipeline
        self.transmit = transmit  # sends one pose and lets its time pass
        self.command, self.pan, self.tilt, self.swing = WalkCommand(), 0.0, 0.0, "r"
        self.time_s = 0.0
        self.steps = 0

    def send(self, pose: dict[str, float]) -> None:
        self.transmit(pose)
        self.time_s += POSE_S

    def step(self) -> hal.Frame:
        head = head_joints(self.pan, self.tilt)
        c = self.command
        for pose in [standing_pose()] if c.is_standing else step_poses(c, self.swing):
            self.send({**pose, **head})
        self.swing = "l" if self.swing == "r" else "r"
        self.steps += 1
        # What the robot knows of its head: the servos' positions, read through the HAL.
        pan, tilt = head_angles(self.robot.positions(list(HEAD_JOINTS)))
        frame = self.camera.capture()
        own_pose = camera_pose(RobotState(head_yaw=pan, head_pitch=tilt))
        found = self.pipeline.process(frame.yuyv, own_pose)
        self.command, self.pan, self.tilt = self.behaviour.decide(found, pan, tilt)
        return frame


def run_rounds(
    loop: MazeLoop,
    max_steps: int,
    recorder: Recorder | None,
    on_step: Callable[[int, str], None] | None,
    check: Callable[[int], bool],
) -> None:
    """Round one, then (if ``check(1)`` allows) round two; ``check(n)`` records the outcome."""
    for round_number in (1, 2):
        if round_number == 2:
            loop.behaviour.start_round_two()
        for _ in range(max_steps):
            frame = loop.step()
            if recorder is not None:
                recorder.write(frame)
            if on_step is not None:
                on_step(loop.steps, loop.behaviour.phase)
            if loop.behaviour.phase in ("at-beacon", "home"):
                break
        if not check(round_number):
            return


def run_robot(
    camera_uri: str,
    servo_port: str,
    *,
    max_steps: int = MAX_STEPS_PER_ROUND,
    record: str | Path | None = None,
    on_step: Callable[[int, str], None] | None = None,
    force: bool = False,
    notes: Callable[[str], None] = lambda text: print(f"bioloid: {text}", file=sys.stderr),
) -> RunResult:
    """Both rounds with a real (or separately emulated) camera and servo bus, in real time.

    The config's camera settings go to the camera as far as it has them; ``notes`` hears about
    the rest, and (unless ``force``) about settings calibrated on another camera.

    There is no ground truth: ``reached_beacon`` and ``returned`` say what the behaviour
    concluded.
    """
    description = load_robot_description(robot_description_path())
    config = default_micro_rato_config()
    result = RunResult(seed=-1)
    with contextlib.ExitStack() as stack:
        camera = stack.enter_context(hal.open_camera(camera_uri))
        apply_config(camera, config, notes=notes, force=force)
        bus = stack.enter_context(
            DynamixelBus(servo_port, description.baudrate, retries=BUS_RETRIES)
        )
        recorder = open_recorder(stack, record, camera.info)
        robot = Robot(bus, description)
        robot.start()
        stack.callback(robot.relax)
        loop = MazeLoop(
            robot,
            camera,
            MazeBehaviour(WEBCAM),
            MicroRatoPipeline(config, intrinsics=WEBCAM),
            lambda pose: _send_and_wait(robot, pose),
        )
        beacon_time = 0.0

        def check(round_number: int) -> bool:
            nonlocal beacon_time
            if round_number == 1:
                result.reached_beacon = loop.behaviour.phase == "at-beacon"
                result.beacon_time_s = beacon_time = loop.time_s
                return result.reached_beacon
            result.returned = loop.behaviour.phase == "home"
            result.return_time_s = loop.time_s - beacon_time
            return True

        run_rounds(loop, max_steps, recorder, on_step, check)
        result.steps, result.bus_retries = loop.steps, bus.retried
        result.believed = list(loop.behaviour.log)
    return result


def _send_and_wait(robot: Robot, pose: dict[str, float]) -> None:
    """On the robot, a pose's time passes on the wall clock."""
    robot.set_pose(pose)
    time.sleep(POSE_S)


def open_recorder(
    stack: contextlib.ExitStack, record: str | Path | None, info: hal.CameraInfo
) -> Recorder | None:
    """A recorder for ``record`` closed with ``stack``, or None when there is nothing to keep."""
    if record is None:
        return None
    from hal.recording import Recorder

    recorder: Recorder = stack.enter_context(Recorder(record, info))
    return recorder
