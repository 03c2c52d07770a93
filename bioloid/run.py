"""Maze runs: the behaviour, the vision and the servos in one loop.

``run_maze(seed)`` runs both Micro-Rato rounds in simulation, closed loop: the simulated webcam
(``sim://maze``) shows the maze from where the simulated robot is; the behaviour's commands
become gait poses sent through the servo HAL (``hal.robot.Robot`` on ``hal.servo.DynamixelBus``,
the real dynamixel-sdk) to emulated AX-12A servos on a pseudo-terminal; the walking model moves
the robot from the poses the servos received; the head servos' positions, read back through the
HAL, aim the webcam. Simulated time runs at ``POSE_S`` per gait pose (four poses a step), so a
run takes the time it would take the robot, whatever the machine's speed.

With a real camera and servo port the same loop drives the robot (no walking model, no
ground truth: the outcome is what the behaviour believes).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from bioloid.behaviour import MazeBehaviour
from bioloid.detect import MicroRatoPipeline, default_micro_rato_config
from bioloid.gait import WalkCommand, standing_pose, step_poses
from hal.robot import Robot, load_robot_description
from hal.servo import DynamixelBus
from hal.sim.maze import WEBCAM, BioloidState, MazeCamera, make_maze, webcam_pose

POSE_S = 0.125  # simulated seconds per gait pose: two steps a second
MAX_STEPS_PER_ROUND = 500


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
        return f"maze {self.seed}: {one}, {two} ({self.steps} steps, {self.bumps} wall bumps)"


def robot_description_path() -> Path:
    return Path(str(resources.files("bioloid").joinpath("data/bioloid-humanoid.toml")))


def run_maze(
    seed: int,
    *,
    max_steps: int = MAX_STEPS_PER_ROUND,
    record: str | Path | None = None,
    on_step: Callable[[int, str, BioloidState], None] | None = None,
) -> RunResult:
    """Both rounds in the simulated maze ``seed`` (see the module docstring)."""
    from bioloid.walking import WalkingModel
    from hal.sim.dynamixel import EmulatedServoBus

    maze = make_maze(seed)
    description = load_robot_description(robot_description_path())
    config = default_micro_rato_config()
    pipeline = MicroRatoPipeline(config, intrinsics=WEBCAM)
    behaviour = MazeBehaviour(WEBCAM)
    result = RunResult(seed)
    with contextlib.ExitStack() as stack:
        servos = stack.enter_context(EmulatedServoBus(description.ids, clock=lambda: 0.0))
        bus = stack.enter_context(DynamixelBus(servos.port, description.baudrate))
        camera = stack.enter_context(MazeCamera(maze, view="external", seed=seed))
        recorder = None
        if record is not None:
            from hal.recording import Recorder

            recorder = stack.enter_context(Recorder(record, camera.info))
        camera.apply(config.camera)
        robot = Robot(bus, description)
        robot.start()
        walking = WalkingModel(maze, servos, description, seed)

        def send(pose: dict[str, float]) -> None:
            seen = servos.packets_seen
            robot.set_pose(pose)
            servos.wait_for_packets(seen + 1)
            servos.advance(POSE_S)
            walking.observe()

        send({**standing_pose(), "head_pan": 0.0, "head_tilt": 0.0})
        command, pan, tilt, swing = WalkCommand(), 0.0, 0.0, "r"
        t = 0.0
        for round_number in (1, 2):
            if round_number == 2:
                behaviour.start_round_two()
            for _ in range(max_steps):
                head = {"head_pan": math.degrees(pan), "head_tilt": -math.degrees(tilt)}
                poses = [standing_pose()] if command.is_standing else step_poses(command, swing)
                for pose in poses:
                    send({**pose, **head})
                    t += POSE_S
                swing = "l" if swing == "r" else "r"
                result.steps += 1
                # What the robot knows of its head: the servos' positions, read through the HAL.
                angles = robot.positions(["head_pan", "head_tilt"])
                head_pan = math.radians(angles["head_pan"])
                head_tilt = -math.radians(angles["head_tilt"])
                camera.robot = walking.state
                frame = camera.capture()
                if recorder is not None:
                    recorder.write(frame)
                own_pose = webcam_pose(BioloidState(0.0, 0.0, 0.0, head_pan, head_tilt))
                found = pipeline.process(frame.yuyv, own_pose)
                command, pan, tilt = behaviour.decide(found, head_pan, head_tilt)
                if on_step is not None:
                    on_step(result.steps, behaviour.phase, walking.state)
                if behaviour.phase in ("at-beacon", "home"):
                    break
            s = walking.state
            if round_number == 1:
                result.reached_beacon = maze.in_beacon_area(s.x, s.y)
                result.beacon_time_s = t
                if not result.reached_beacon:
                    break
                t_beacon = t
            else:
                result.returned = maze.in_start_area(s.x, s.y)
                result.return_time_s = t - t_beacon
        result.bumps = walking.bumps
        result.believed = list(behaviour.log)
    return result
