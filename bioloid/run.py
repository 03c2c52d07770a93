"""Maze runs on the robot: the behaviour, the vision and the servos in one loop.

``run_robot(camera_uri, servo_port)`` runs both Micro-Rato rounds with a camera and a servo bus:
each step sends the gait's poses through the servo HAL (``hal.robot_description.Robot`` on
``hal.servo.DynamixelBus``), reads the head servos' positions and the hip servos' loads back
(a hip loaded past ``BUMP_LOAD_PERCENT``: a wall held the body), computes the webcam's pose
from the head (``hal.robots.bioloid``), takes a frame, and lets the behaviour decide. Each
step leaves a ``StepRecord`` (the command, the head, the pose believed and its covariance),
which a recording keeps beside the frame on ``BELIEF_TOPIC``. There is no ground truth: the
outcome is what the behaviour believes.

The same loop (``MazeLoop``) runs in simulation in ``bioloid.simulated_run``, where the camera
is ``sim://maze`` and the servos are emulated; this module imports nothing of the simulator.
"""

from __future__ import annotations

import contextlib
import math
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import hal
from bioloid.behaviour import MazeBehaviour
from bioloid.detect import MicroRatoPipeline, default_micro_rato_config
from bioloid.gait import WalkCommand, standing_pose, step_poses
from hal.robot_description import Robot, load_robot_description
from hal.robots import RobotState
from hal.robots.bioloid import HEAD_JOINTS, WEBCAM, camera_pose, head_angles, head_joints
from hal.servo import DynamixelBus
from vision.camera_fit import apply_config

if TYPE_CHECKING:
    from bioloid.rtdb_board import MazeBoard
    from hal.recording import Recorder

POSE_S = 0.125  # simulated seconds per gait pose: two steps a second
MAX_STEPS_PER_ROUND = 500
#: A lost or corrupt status packet is tried again this often before a run gives up on it.
BUS_RETRIES = 3
#: A hip servo loaded beyond this (percent of its torque) after a step: a wall held the body.
#: The simulated body loads it to 60 %; on a robot, measure a push against a wall first.
BUMP_LOAD_PERCENT = 30.0
HIP_JOINTS = ["r_hip_pitch", "l_hip_pitch"]
#: What the robot believed at each frame, beside the frames of a recording (``--record``).
BELIEF_TOPIC = "/bioloid/belief"
BELIEF_SCHEMA = (
    "humanoid_vision/msg/MazeBelief",
    """builtin_interfaces/Time stamp
uint32 step
uint8 round
string phase
float64 forward
float64 turn
float64 pan
float64 tilt
bool bumped
bool localised
float64 x
float64 y
float64 heading
float64[9] covariance
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec""",
)


@dataclass
class StepRecord:
    """One step of a run: what the robot did and believed, and (in simulation) where it was.

    Times in seconds, angles in radians, lengths in metres; ``pose`` and ``true_pose`` are
    ``(x, y, heading)`` in the arena's frame, ``covariance`` the believed pose's 3x3 covariance
    (None, like ``pose``, before the robot knows where it is).
    """

    step: int
    time_s: float
    round: int
    phase: str
    forward: float
    turn: float
    pan: float
    tilt: float
    bumped: bool
    pose: tuple[float, float, float] | None
    covariance: list[list[float]] | None
    true_pose: tuple[float, float, float] | None = None

    @property
    def pose_error_m(self) -> float | None:
        """How far the believed place is from the true one (simulation only)."""
        if self.pose is None or self.true_pose is None:
            return None
        return math.dist(self.pose[:2], self.true_pose[:2])

    def message(self, timestamp_ns: int) -> dict[str, Any]:
        """This step as a ``BELIEF_SCHEMA`` message stamped ``timestamp_ns`` (its frame's)."""
        pose = self.pose or (0.0, 0.0, 0.0)
        covariance = np.zeros(9) if self.covariance is None else np.ravel(self.covariance)
        return {
            "stamp": {
                "sec": timestamp_ns // 1_000_000_000,
                "nanosec": timestamp_ns % 1_000_000_000,
            },
            "step": self.step,
            "round": self.round,
            "phase": self.phase,
            "forward": self.forward,
            "turn": self.turn,
            "pan": self.pan,
            "tilt": self.tilt,
            "bumped": self.bumped,
            "localised": self.pose is not None,
            "x": pose[0],
            "y": pose[1],
            "heading": pose[2],
            "covariance": [float(v) for v in covariance],
        }

    def as_dict(self) -> dict[str, Any]:
        def rounded(values: Any) -> Any:
            if values is None:
                return None
            if isinstance(values, (list, tuple)):
                return [rounded(v) for v in values]
            return round(float(values), 5)

        out = {k: getattr(self, k) for k in ("step", "round", "phase", "bumped")}
        for name in ("time_s", "forward", "turn", "pan", "tilt", "pose", "covariance"):
            out[name] = rounded(getattr(self, name))
        if self.true_pose is not None:
            out["true_pose"] = rounded(self.true_pose)
            out["pose_error_m"] = rounded(self.pose_error_m)
        return out


@dataclass
class RunResult:
    """The outcome of one run (simulated times in seconds).

    ``reached_beacon`` and ``returned`` are the simulator's truth in simulation and the
    behaviour's belief on a robot; ``bumps`` counts the poses a wall stopped (simulation
    only), ``bumps_felt`` the steps the robot felt one.
    """

    seed: int
    reached_beacon: bool = False
    beacon_time_s: float | None = None
    returned: bool = False
    return_time_s: float | None = None
    steps: int = 0
    bumps: int = 0
    bumps_felt: int = 0
    bus_retries: int = 0
    believed: list[str] = field(default_factory=list)
    track: list[StepRecord] = field(default_factory=list)
    #: The centres of the cells the robot's wall map holds for walls at the end, metres.
    wall_cells: list[tuple[float, float]] | None = None
    beacon_believed: tuple[float, float] | None = None
    #: In simulation: the maze's walls (x0, y0, x1, y1), beacon and start, metres.
    truth: dict[str, Any] | None = None

    @property
    def final_pose_error_m(self) -> float | None:
        errors = [r.pose_error_m for r in self.track if r.pose_error_m is not None]
        return errors[-1] if errors else None

    @property
    def median_pose_error_m(self) -> float | None:
        errors = [r.pose_error_m for r in self.track if r.pose_error_m is not None]
        return float(statistics.median(errors)) if errors else None

    def as_dict(self, track: bool = True) -> dict[str, Any]:
        """Everything, for JSON; ``track=False`` leaves the step records out."""
        out: dict[str, Any] = {
            k: getattr(self, k)
            for k in (
                "seed",
                "reached_beacon",
                "beacon_time_s",
                "returned",
                "return_time_s",
                "steps",
                "bumps",
                "bumps_felt",
                "bus_retries",
                "believed",
            )
        }
        for name in ("final_pose_error_m", "median_pose_error_m"):
            value = getattr(self, name)
            out[name] = None if value is None else round(value, 4)
        out["beacon_believed"] = self.beacon_believed
        if self.truth is not None:
            out["truth"] = self.truth
        if track:
            out["track"] = [r.as_dict() for r in self.track]
        return out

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
        error = self.final_pose_error_m
        pose = "" if error is None else f", final pose error {error:.2f} m"
        return (
            f"maze {self.seed}: {one}, {two} ({self.steps} steps, {self.bumps} wall bumps"
            f"{pose}{retries})"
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
        board: MazeBoard | None = None,
    ) -> None:
        self.robot, self.camera, self.behaviour, self.pipeline = robot, camera, behaviour, pipeline
        self.board = board  # the robot's real-time database, when the run publishes to it
        self.transmit = transmit  # sends one pose and lets its time pass
        self.command, self.pan, self.tilt, self.swing = WalkCommand(), 0.0, 0.0, "r"
        self.time_s = 0.0
        self.steps = 0
        self.track: list[StepRecord] = []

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
        # What the robot knows of its head: the servos' positions, read through the HAL; and
        # of walls it walked into: its hips' load.
        pan, tilt = head_angles(self.robot.positions(list(HEAD_JOINTS)))
        loads = self.robot.loads(HIP_JOINTS)
        bumped = not c.is_standing and max(abs(v) for v in loads.values()) > BUMP_LOAD_PERCENT
        frame = self.camera.capture()
        own_pose = camera_pose(RobotState(head_yaw=pan, head_pitch=tilt))
        found = self.pipeline.process(frame.yuyv, own_pose)
        self.command, self.pan, self.tilt = self.behaviour.decide(found, pan, tilt, bumped)
        belief = self.behaviour.belief
        if self.board is not None:
            self.board.publish(found, pan, belief)
        self.track.append(
            StepRecord(
                self.steps,
                self.time_s,
                self.behaviour.round,
                self.behaviour.phase,
                c.forward,
                c.turn,
                pan,
                tilt,
                bumped,
                None if belief is None else belief.pose,
                None if belief is None else belief.covariance.tolist(),
            )
        )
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
                recorder.write_message(
                    BELIEF_TOPIC, loop.track[-1].message(frame.timestamp_ns), frame.timestamp_ns
                )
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
    rtdb: bool = False,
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
            open_board(stack, rtdb),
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
        keep_beliefs(result, loop)
    return result


def keep_beliefs(result: RunResult, loop: MazeLoop) -> None:
    """What the robot believed at the end of a run, into its result."""
    behaviour = loop.behaviour
    result.believed, result.track = list(behaviour.log), loop.track
    result.bumps_felt = behaviour.bumps_felt
    walls = behaviour.walls
    result.wall_cells = [walls.centre(int(r), int(c)) for r, c in np.argwhere(walls.occupied())]
    result.beacon_believed = behaviour.beacon_at


def _send_and_wait(robot: Robot, pose: dict[str, float]) -> None:
    """On the robot, a pose's time passes on the wall clock."""
    robot.set_pose(pose)
    time.sleep(POSE_S)


def open_board(stack: contextlib.ExitStack, rtdb: bool) -> MazeBoard | None:
    """The robot's real-time database for the run's records (closed with ``stack``), or None."""
    if not rtdb:
        return None
    from bioloid.rtdb_board import MazeBoard

    board = MazeBoard(WEBCAM)
    stack.callback(board.close)
    return board


def open_recorder(
    stack: contextlib.ExitStack, record: str | Path | None, info: hal.CameraInfo
) -> Recorder | None:
    """A recorder for ``record`` closed with ``stack``, or None when there is nothing to keep."""
    if record is None:
        return None
    from hal.recording import Recorder

    recorder: Recorder = stack.enter_context(
        Recorder(record, info, topics={BELIEF_TOPIC: BELIEF_SCHEMA})
    )
    return recorder
