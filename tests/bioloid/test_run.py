"""The gait through the servo HAL, the walking model, and whole maze runs."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from bioloid.cli import main as bioloid
from bioloid.gait import WalkCommand, standing_pose, step_poses
from bioloid.run import BELIEF_TOPIC, BUS_RETRIES, robot_description_path
from bioloid.simulated_run import run_maze
from hal.emulated.dynamixel import EmulatedServoBus
from hal.recording import RecordingReader
from hal.robot_description import Robot, load_robot_description
from hal.robots import RobotState
from hal.servo import DynamixelBus
from hal.sim.bioloid_body import WalkingModel
from hal.sim.maze import make_maze


@pytest.fixture
def body():
    """A robot on emulated servos in maze 1, standing at its start: the walking model, a
    ``walk(command, steps)`` that walks it, and the robot on the HAL (to read its servos),
    whose bus retries as a run's does (``BUS_RETRIES``: on a machine two test runs share, an
    emulated servo's status packet came after the read had given up on it)."""
    description = load_robot_description(robot_description_path())
    with (
        EmulatedServoBus(description.ids, clock=lambda: 0.0) as servos,
        DynamixelBus(servos.port, description.baudrate, retries=BUS_RETRIES) as bus,
    ):
        robot = Robot(bus, description)
        robot.start()
        walking = WalkingModel(make_maze(1), servos.register, description, 0, servos.apply_torque)

        def walk(command: WalkCommand, steps: int) -> RobotState:
            for k in range(steps):
                for pose in step_poses(command, "r" if k % 2 == 0 else "l"):
                    before = servos.packets_seen
                    robot.set_pose({**pose, "head_pan": 0.0, "head_tilt": 0.0})
                    assert servos.wait_for_packets(before + 1, timeout=10)
                    servos.advance(0.125)
                    walking.observe()
            return walking.state

        robot.set_pose(standing_pose())
        yield walking, walk, robot


def test_a_straight_walk_moves_the_robot_forward_by_its_stride(body):
    walking, walk, _ = body
    start = walking.state
    end = walk(WalkCommand(forward=1.0), 10)
    moved = math.hypot(end.x - start.x, end.y - start.y)
    assert moved == pytest.approx(10 * WalkCommand(1.0).metres_per_step(), rel=0.1)
    direction = math.atan2(end.y - start.y, end.x - start.x)
    assert abs((direction - start.heading + math.pi) % (2 * math.pi) - math.pi) < 0.1


def test_turning_on_the_spot_turns_by_the_commanded_angle(body):
    walking, walk, _ = body
    start = walking.state
    end = walk(WalkCommand(turn=-0.5), 6)
    turned = (end.heading - start.heading + math.pi) % (2 * math.pi) - math.pi
    assert turned == pytest.approx(6 * WalkCommand(turn=-0.5).radians_per_step(), rel=0.1)
    assert math.hypot(end.x - start.x, end.y - start.y) < 0.01


def test_standing_does_not_move_and_a_wall_stops_the_walk(body):
    walking, walk, _ = body
    start = walking.state
    assert walk(WalkCommand(), 4) == start
    for _ in range(30):  # 30 steps toward some wall: far more than the arena is wide
        walk(WalkCommand(forward=1.0), 10)
    assert walking.bumps > 0
    assert walking.maze.clearance(walking.state.x, walking.state.y) > 0.05


def test_a_backward_walk_moves_the_robot_back_by_its_stride(body):
    walking, walk, _ = body
    start = walking.state
    end = walk(WalkCommand(forward=-1.0), 4)
    moved = math.hypot(end.x - start.x, end.y - start.y)
    assert moved == pytest.approx(4 * WalkCommand(1.0).metres_per_step(), rel=0.2)
    direction = math.atan2(start.y - end.y, start.x - end.x)  # from the end back to the start
    assert abs((direction - start.heading + math.pi) % (2 * math.pi) - math.pi) < 0.15


def test_a_wall_that_holds_the_body_loads_the_stance_hip_and_the_hal_reads_it(body):
    walking, walk, robot = body
    hips = ["r_hip_pitch", "l_hip_pitch"]

    def hip_load() -> float:
        return max(abs(v) for v in robot.loads(hips).values())

    walk(WalkCommand(forward=1.0), 1)
    assert hip_load() < 5  # walking free: no load from outside
    loads = []
    for _ in range(120):
        bumps = walking.bumps
        walk(WalkCommand(forward=1.0), 1)
        if walking.bumps > bumps:
            loads.append(hip_load())
    assert loads and min(loads) > 30  # every step a wall stopped, the hip felt it


def test_gait_poses_respect_the_joint_limits():
    description = load_robot_description(robot_description_path())
    commands = (WalkCommand(1.0, 1.0), WalkCommand(1.0, -1.0), WalkCommand(0.0, 1.0))
    for command in (*commands, WalkCommand(-1.0, 1.0), WalkCommand(-1.0, -1.0)):
        for swing in "rl":
            for pose in step_poses(command, swing):
                for name, angle in pose.items():
                    description.joints[name].to_servo(angle)  # JointLimitError if beyond


def test_a_maze_run_reaches_the_beacon_and_returns_and_knows_where_it_is(tmp_path):
    record = tmp_path / "run.mcap"
    result = run_maze(4, record=record)
    assert result.reached_beacon and result.returned, result.believed
    assert result.bumps == 0
    assert result.beacon_time_s < 60
    assert result.final_pose_error_m < 0.15
    # Every step's record has the pose believed and its covariance once the start's post
    # was seen, and the truth beside it.
    known = [r for r in result.track if r.pose is not None]
    assert len(known) > 0.9 * len(result.track)
    assert all(np.asarray(r.covariance).shape == (3, 3) for r in known)
    assert all(r.true_pose is not None for r in result.track)
    # The recording holds the frames and, for a ROS 2 reader, what the robot believed.
    frames = list(RecordingReader(record).frames(None))
    with open(record, "rb") as file:
        reader = make_reader(file, decoder_factories=[DecoderFactory()])
        beliefs = [m for *_, m in reader.iter_decoded_messages(topics=[BELIEF_TOPIC])]
    assert len(frames) == len(beliefs) == result.steps
    last = beliefs[-1]
    assert last.localised and last.phase == "home"
    assert (last.x, last.y) == pytest.approx(result.track[-1].pose[:2])
    assert list(last.covariance) == pytest.approx(np.ravel(result.track[-1].covariance))


def test_bioloid_run_prints_the_outcome_and_plots_it(capsys, tmp_path):
    plot = tmp_path / "run.png"
    assert bioloid(["run", "--seed", "2", "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("maze 2: beacon reached in ") and "back in the start area" in out
    assert plot.read_bytes().startswith(b"\x89PNG")
    assert not list(tmp_path.glob(".*partial"))


def test_a_run_that_ran_exits_0_whatever_its_outcome_and_says_what_happened(capsys):
    # Five steps a round: the beacon is never reached, and still the run ran.
    assert bioloid(["run", "--seed", "2", "--max-steps", "5", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["reached_beacon"] is False and result["steps"] == 5
    assert len(result["track"]) == 5
    assert {"pose", "covariance", "true_pose", "phase", "time_s"} <= set(result["track"][0])
    assert result["truth"]["start"] == list(make_maze(2).start)


def test_a_plot_file_it_cannot_write_is_refused_before_the_run(capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        bioloid(["run", "--plot", str(tmp_path / "run.gif")])
    assert exit_info.value.code == 2
    assert "expected a .png, .svg or .pdf file" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        bioloid(["run", "--plot", str(tmp_path / "nowhere" / "run.png")])
    assert "no directory" in capsys.readouterr().err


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


def test_a_run_with_rtdb_puts_its_posts_beacon_walls_and_pose_on_the_database(
    tmp_path, monkeypatch
):
    import math

    from bioloid.rtdb_board import schema_path
    from rtdb import RtDB, load_schema

    monkeypatch.setenv("HUMANOID_RTDB_DIR", str(tmp_path))
    with RtDB.open(load_schema(schema_path()), 1) as reader:  # another process on the robot
        result = run_maze(2, max_steps=2, rtdb=True)  # the first look sees the start post
        pose = reader.get(1, "pose")
        known, x, y, _, sigma = pose.value
        assert known and (x, y) == pytest.approx(result.track[-1].pose[:2], abs=1e-5)
        assert 0 < sigma < 0.3
        posts = reader.get(1, "posts").value
        assert posts["seen"].sum() >= 1
        for i in np.flatnonzero(posts["seen"]):
            assert abs(posts["bearing"][i]) < math.pi and posts["distance"][i] > 0
        walls = reader.get(1, "walls").value
        assert walls["n"] <= 64
        assert reader.get(1, "beacon") is not None
