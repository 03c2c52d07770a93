"""Maze runs in simulation: the robot's own loop, closed through the simulator.

``run_maze(seed)`` runs both Micro-Rato rounds of ``bioloid.run.MazeLoop`` in the simulated
maze ``seed``: the simulated webcam (``sim://maze``) shows the maze from where the simulated
robot is; the behaviour's commands become gait poses sent through the servo HAL
(``hal.robot_description.Robot`` on ``hal.servo.DynamixelBus``, the real dynamixel-sdk) to
emulated AX-12A servos on a pseudo-terminal (``hal.emulated.dynamixel``); the simulated body
(``hal.sim.bioloid_body``) moves the robot from the poses the servos received; the head servos'
positions, read back through the HAL, aim the webcam. Simulated time runs at ``POSE_S`` per
gait pose (four poses a step), so a run takes the time it would take the robot, whatever the
machine's speed. The simulator knows where the robot really is, so the outcome is the truth,
not the behaviour's belief.

An evaluation module: it may import the simulator, robot-side code may not.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from pathlib import Path

from bioloid.behaviour import MazeBehaviour
from bioloid.detect import MicroRatoPipeline, default_micro_rato_config
from bioloid.gait import standing_pose
from bioloid.run import (
    BUS_RETRIES,
    MAX_STEPS_PER_ROUND,
    POSE_S,
    MazeLoop,
    RunResult,
    keep_beliefs,
    open_board,
    open_recorder,
    robot_description_path,
    run_rounds,
)
from hal.emulated.dynamixel import EmulatedServoBus
from hal.robot_description import Robot, load_robot_description
from hal.robots import RobotState
from hal.robots.bioloid import WEBCAM
from hal.servo import DynamixelBus
from hal.sim.bioloid_body import WalkingModel
from hal.sim.maze import MazeCamera, make_maze


def run_maze(
    seed: int,
    *,
    max_steps: int = MAX_STEPS_PER_ROUND,
    record: str | Path | None = None,
    on_step: Callable[[int, str, RobotState], None] | None = None,
    rtdb: bool = False,
) -> RunResult:
    """Both rounds in the simulated maze ``seed`` (see the module docstring)."""
    maze = make_maze(seed)
    description = load_robot_description(robot_description_path())
    config = default_micro_rato_config()
    result = RunResult(seed)
    with contextlib.ExitStack() as stack:
        servos = stack.enter_context(EmulatedServoBus(description.ids, clock=lambda: 0.0))
        bus = stack.enter_context(
            DynamixelBus(servos.port, description.baudrate, retries=BUS_RETRIES)
        )
        camera = stack.enter_context(MazeCamera(maze, view="external", seed=seed))
        recorder = open_recorder(stack, record, camera.info)
        camera.apply(config.camera)
        robot = Robot(bus, description)
        robot.start()
        walking = WalkingModel(maze, servos.register, description, seed, servos.apply_torque)

        def transmit(pose: dict[str, float]) -> None:
            # The SYNC_WRITE has no reply: wait until the bus has handled it, then let the
            # servos and the body take the pose's time. A loaded machine can take its time
            # over the pseudo-terminal; the physics must not run ahead of the pose.
            before = servos.packets_seen
            robot.set_pose(pose)
            servos.wait_for_packets(before + 1, timeout=5.0)
            servos.advance(POSE_S)
            walking.observe()
            camera.robot = walking.state

        loop = MazeLoop(
            robot,
            camera,
            MazeBehaviour(WEBCAM),
            MicroRatoPipeline(config, intrinsics=WEBCAM),
            transmit,
            open_board(stack, rtdb),
        )
        loop.send({**standing_pose(), "head_pan": 0.0, "head_tilt": 0.0})
        beacon_time = 0.0

        def check(round_number: int) -> bool:
            nonlocal beacon_time
            s = walking.state
            if round_number == 1:
                result.reached_beacon = maze.in_beacon_area(s.x, s.y)
                result.beacon_time_s = beacon_time = loop.time_s
                return result.reached_beacon
            result.returned = maze.in_start_area(s.x, s.y)
            result.return_time_s = loop.time_s - beacon_time
            return True

        def step_hook(i: int, phase: str) -> None:
            s = walking.state  # the truth, beside what the robot believes
            loop.track[-1].true_pose = (s.x, s.y, s.heading)
            if on_step is not None:
                on_step(i, phase, s)

        run_rounds(loop, max_steps, recorder, step_hook, check)
        result.steps, result.bumps, result.bus_retries = loop.steps, walking.bumps, bus.retried
        keep_beliefs(result, loop)
        result.truth = {
            "walls": [(w.x0, w.y0, w.x1, w.y1) for w in maze.walls],
            "beacon": maze.beacon,
            "start": maze.start,
        }
    return result
