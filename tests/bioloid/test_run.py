"""The gait through the servo HAL, the walking model, and whole maze runs."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from bioloid.cli import main as bioloid
from bioloid.gait import WalkCommand, standing_pose, step_poses
from bioloid.run import robot_description_path
from bioloid.simulated_run import run_maze
from hal.emulated.dynamixel import EmulatedServoBus
from hal.robot import Robot, load_robot_description
from hal.robots import RobotState
from hal.servo import DynamixelBus
from hal.sim.bioloid_body import WalkingModel
from hal.sim.maze import make_maze


@pytest.fixture
def body():
    """A robot on emulated servos in maze 1, standing at its start."""
    description = load_robot_description(robot_description_path())
    with (
        EmulatedServoBus(description.ids, clock=lambda: 0.0) as servos,
        DynamixelBus(servos.port) as bus,
    ):
        robot = Robot(bus, description)
        robot.start()
        walking = WalkingModel(make_maze(1), servos.register, description, seed=0)

        def walk(command: WalkCommand, steps: int) -> RobotState:
            for k in range(steps):
                for pose in step_poses(command, "r" if k % 2 == 0 else "l"):
                    before = servos.packets_seen
                    robot.set_pose({**pose, "head_pan": 0.0, "head_tilt": 0.0})
                    servos.wait_for_packets(before + 1)
                    servos.advance(0.125)
                    walking.observe()
            return walking.state

        robot.set_pose(standing_pose())
        yield walking, walk


def test_a_straight_walk_moves_the_robot_forward_by_its_stride(body):
    walking, walk = body
    start = walking.state
    end = walk(WalkCommand(forward=1.0), 10)
    moved = math.hypot(end.x - start.x, end.y - start.y)
    assert moved == pytest.approx(10 * WalkCommand(1.0).metres_per_step(), rel=0.1)
    direction = math.atan2(end.y - start.y, end.x - start.x)
    assert abs((direction - start.heading + math.pi) % (2 * math.pi) - math.pi) < 0.1


def test_turning_on_the_spot_turns_by_the_commanded_angle(body):
    walking, walk = body
    start = walking.state
    end = walk(WalkCommand(turn=-0.5), 6)
    turned = (end.heading - start.heading + math.pi) % (2 * math.pi) - math.pi
    assert turned == pytest.approx(6 * WalkCommand(turn=-0.5).radians_per_step(), rel=0.1)
    assert math.hypot(end.x - start.x, end.y - start.y) < 0.01


def test_standing_does_not_move_and_a_wall_stops_the_walk(body):
    walking, walk = body
    start = walking.state
    assert walk(WalkCommand(), 4) == start
    for _ in range(30):  # 30 steps toward some wall: far more than the arena is wide
        walk(WalkCommand(forward=1.0), 10)
    assert walking.bumps > 0
    assert walking.maze.clearance(walking.state.x, walking.state.y) > 0.05


def test_gait_poses_respect_the_joint_limits():
    description = load_robot_description(robot_description_path())
    for command in (WalkCommand(1.0, 1.0), WalkCommand(1.0, -1.0), WalkCommand(0.0, 1.0)):
        for swing in "rl":
            for pose in step_poses(command, swing):
                for name, angle in pose.items():
                    description.joints[name].to_servo(angle)  # JointLimitError if beyond


def test_a_maze_run_reaches_the_beacon_and_returns(tmp_path):
    record = tmp_path / "run.mcap"
    result = run_maze(4, record=record)
    assert result.reached_beacon and result.returned, result.believed
    assert result.bumps == 0
    assert result.beacon_time_s < 60
    assert record.stat().st_size > 0


def test_bioloid_run_prints_the_outcome(capsys):
    assert bioloid(["run", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("maze 2: beacon reached in ") and "back in the start area" in out


def test_bioloid_emulate_serves_dynamixel_tools_until_terminated():
    process = subprocess.Popen(
        [sys.executable, "-m", "bioloid.cli", "emulate", "--ids", "4,7"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        line = process.stdout.readline()
        port = line.split(" on ")[1].split()[0]
        with DynamixelBus(port) as bus:
            assert bus.scan(range(1, 10)) == [4, 7]
    finally:
        process.terminate()
        assert process.wait(timeout=5) == 0
