"""Scenarios: what happens in front of the simulated camera, frame by frame.

They reproduce the thesis's experiments (section 5.1.1) and add the ones later work needs:

``static-ball``
    Robot standing still, ball placed in front of it from 0.4 m to 2.7 m (0.4, 0.7, ... 2.5 and
    2.7 m), ``hold`` frames at each distance; the head looks at the ball, as a NAO does.
``ball-toward``
    Ball rolled at the standing robot from 2 m (1 m/s, slowing on the carpet), stopped 0.25 m
    in front of it.
``walk-to-ball``
    Robot walking (0.2 m/s) from 2.2 m to 0.3 m of a still ball; the gait bobs, rolls and
    sways the camera, and the motion blurs the image.
``dribble``
    Robot walking with the ball just ahead of its feet, the head bent fully down.
``goal-view``
    Robot 2.5 m in front of the yellow goal turning its head: one post in view, then both.
``no-ball``
    No ball: the robot turns on the spot, seeing goals, robots and the off-field distractors.
``lighting-step``
    Still robot and ball; the light halves in the middle of the sequence.
``white-card``
    The thesis's calibration set-up: a still robot, and a white card held up so that it fills
    the white-reference rectangle at the top middle of the image.

A scenario repeats after ``length`` frames, so a camera on it never runs dry.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from hal.robots import RobotState
from hal.robots.nao import INTRINSICS as NAO
from hal.robots.nao import camera_pose, look_at
from hal.sim.scene import Box, Material, RobotPlacement, Scene, SplField
from hal.spl import BALL_RADIUS_M

FRAME_RATE = 30.0


@dataclass(frozen=True, slots=True)
class SceneState:
    """Everything that changes in a frame."""

    robot: RobotState
    ball: tuple[float, float] | None
    light: float = 1.0


def gait(robot: RobotState, t: float, step_hz: float = 1.8) -> RobotState:
    """Add a walking gait's motion to a robot state: bob, roll, pitch and yaw sway."""
    w = 2.0 * math.pi * step_hz
    return replace(
        robot,
        bob=robot.bob + 0.008 * math.sin(2.0 * w * t),
        body_roll=robot.body_roll + 0.05 * math.sin(w * t),
        body_pitch=robot.body_pitch + 0.03 * math.sin(2.0 * w * t + 0.7),
        heading=robot.heading + 0.03 * math.sin(w * t + 1.3),
    )


DEFAULT_ROBOTS = (
    RobotPlacement(0.8, 1.2, "red"),
    RobotPlacement(1.6, -1.0, "blue"),
    RobotPlacement(-0.6, -1.6, "red"),
)


@dataclass(frozen=True)
class Scenario:
    """A named sequence: its scene, its length in frames, and its state at each frame.

    ``moving`` says whether the camera moves (then every frame is rendered afresh and blurred).
    """

    name: str
    summary: str
    length: int
    state_at: Callable[[int], SceneState]
    moving: bool = False
    scene: Scene = field(default_factory=lambda: Scene(robots=DEFAULT_ROBOTS))

    def state(self, index: int) -> SceneState:
        """State at frame ``index``, repeating after ``length`` frames."""
        return self.state_at(index % self.length)


STATIC_BALL_DISTANCES = (0.4, 0.7, 1.0, 1.3, 1.6, 1.9, 2.2, 2.5, 2.7)


def _static_ball(hold: int, seed: int) -> Scenario:
    start = RobotState(-2.6, 0.0, 0.0)
    lateral = np.random.default_rng([seed, 1001]).uniform(-0.08, 0.08, len(STATIC_BALL_DISTANCES))

    def state_at(i: int) -> SceneState:
        step = i // hold
        ball = (start.x + STATIC_BALL_DISTANCES[step], start.y + float(lateral[step]))
        return SceneState(look_at(start, (*ball, BALL_RADIUS_M)), ball)

    return Scenario("static-ball", "still robot, ball at 0.4..2.7 m", hold * 9, state_at)


def _ball_toward(seed: int) -> Scenario:
    start = RobotState(-2.6, 0.2, 0.0)
    # The ball comes along a straight line at a small angle to the robot's heading.
    angle = float(np.random.default_rng([seed, 1002]).uniform(-0.1, 0.1))
    v0, decel, d0, d_stop = 1.0, 0.25, 2.0, 0.25

    def distance(t: float) -> float:
        t = min(t, v0 / decel)
        return max(d0 - (v0 * t - 0.5 * decel * t * t), d_stop)

    def at(d: float) -> tuple[float, float]:
        return (start.x + d * math.cos(angle), start.y + d * math.sin(angle))

    def state_at(i: int) -> SceneState:
        t = i / FRAME_RATE
        # The head follows the ball with two frames of lag, as a tracking loop does.
        seen = at(distance(max(t - 2.0 / FRAME_RATE, 0.0)))
        return SceneState(look_at(start, (*seen, BALL_RADIUS_M)), at(distance(t)))

    # 2.6 s to stop at the robot's feet, then held there until the 3 s sequence repeats.
    return Scenario("ball-toward", "ball rolled at a still robot from 2 m", 90, state_at)


def _walk_to_ball(seed: int) -> Scenario:
    ball = (-0.4, float(np.random.default_rng([seed, 1003]).uniform(-0.15, 0.15)))
    start_x, speed, frames = -2.6, 0.2, 285

    def state_at(i: int) -> SceneState:
        t = i / FRAME_RATE
        body = RobotState(start_x + speed * t, 0.1 * (1 - t / (frames / FRAME_RATE)), 0.0)
        body = look_at(body, (*ball, BALL_RADIUS_M))
        return SceneState(gait(body, t), ball)

    return Scenario(
        "walk-to-ball", "robot walking 2.2 m to a still ball", frames, state_at, moving=True
    )


def _dribble(seed: int) -> Scenario:
    phase = float(np.random.default_rng([seed, 1004]).uniform(0, 2 * math.pi))

    def state_at(i: int) -> SceneState:
        t = i / FRAME_RATE
        body = RobotState(-2.0 + 0.12 * t, 0.3, 0.0)
        ball = (
            body.x + 0.17 + 0.05 * math.sin(2 * math.pi * 0.5 * t),
            body.y + 0.04 * math.sin(2 * math.pi * 0.3 * t + phase),
        )
        head = look_at(body, (*ball, BALL_RADIUS_M), image_offset=0.0)
        return SceneState(gait(head, t), ball)

    return Scenario(
        "dribble", "robot walking with the ball at its feet", 150, state_at, moving=True
    )


def _goal_view(seed: int) -> Scenario:
    y0 = float(np.random.default_rng([seed, 1005]).uniform(-0.3, 0.3))
    sweep, hold = 45, 45
    x0 = 0.6
    # The head turns from 30 degrees left of the goal's centre to looking straight at it.
    centre_yaw = math.atan2(-y0, SplField().half_length - x0)

    def state_at(i: int) -> SceneState:
        yaw = centre_yaw + math.radians(30.0) * max(0.0, 1.0 - i / sweep)
        robot = RobotState(x0, y0, 0.0, head_yaw=yaw, head_pitch=math.radians(-37.0))
        return SceneState(robot, (1.8, -0.5))

    return Scenario(
        "goal-view",
        "head turning toward the yellow goal: one post, then two",
        sweep + hold,
        state_at,
        moving=True,
    )


def _no_ball(seed: int) -> Scenario:
    turn0 = float(np.random.default_rng([seed, 1006]).uniform(0, 2 * math.pi))
    frames = 180

    def state_at(i: int) -> SceneState:
        heading = turn0 + 2 * math.pi * i / frames
        robot = RobotState(0.0, -0.5, heading, head_pitch=math.radians(-28.0))
        return SceneState(robot, None)

    return Scenario(
        "no-ball",
        "no ball; the robot turns on the spot among distractors",
        frames,
        state_at,
        moving=True,
    )


def _lighting_step(seed: int) -> Scenario:
    start = RobotState(-2.6, 0.0, 0.0)
    ball = (start.x + 1.0, float(np.random.default_rng([seed, 1007]).uniform(-0.1, 0.1)))
    frames = 120

    def state_at(i: int) -> SceneState:
        return SceneState(
            look_at(start, (*ball, BALL_RADIUS_M)), ball, light=1.0 if i < frames // 2 else 0.5
        )

    return Scenario(
        "lighting-step", "still scene; the light halves at the middle frame", frames, state_at
    )


#: Where the thesis's calibration looks for white: the top middle of the image (Fig. 4.15),
#: full-resolution pixels (x, y, width, height). The packaged config uses the same rectangle.
WHITE_REFERENCE = (280, 20, 80, 40)


def _white_card(seed: int) -> Scenario:
    """The thesis's calibration set-up: a still robot looking at the field, a white card held
    up so that it fills the white-reference rectangle at the top middle of the image."""
    start = RobotState(-2.6, 0.0, 0.0)
    ball = (start.x + 1.0, float(np.random.default_rng([seed, 1008]).uniform(-0.1, 0.1)))
    robot = look_at(start, (*ball, BALL_RADIUS_M))
    pose = camera_pose(robot, "lower")
    x, y, w, h = WHITE_REFERENCE
    distance = 0.8
    # Card centre: on the ray through the rectangle's centre; wide enough to cover it with a
    # margin of a quarter of its size on each side.
    u, v = x + w / 2 - NAO.cx, y + h / 2 - NAO.cy
    ray = pose.rotation @ np.array([NAO.focal_px, -u, -v])
    centre = np.asarray(pose.position) + distance * ray / np.linalg.norm(ray)
    half_w = 0.75 * w * distance / NAO.focal_px
    half_h = 0.75 * h * distance / NAO.focal_px + 0.02
    card = Box(
        (centre[0] - 0.005, centre[1] - half_w, centre[2] - half_h),
        (centre[0] + 0.005, centre[1] + half_w, centre[2] + half_h),
        Material.WHITE_CARD,
        name="white-card",
    )

    def state_at(i: int) -> SceneState:
        return SceneState(robot, ball)

    return Scenario(
        "white-card",
        "still robot; a white card fills the white-reference area",
        60,
        state_at,
        scene=Scene(robots=DEFAULT_ROBOTS, extra=(card,)),
    )


SCENARIO_NAMES = (
    "static-ball",
    "ball-toward",
    "walk-to-ball",
    "dribble",
    "goal-view",
    "no-ball",
    "lighting-step",
    "white-card",
)


def make_scenario(name: str, seed: int, hold: int = 10) -> Scenario:
    """Build a scenario by name.

    Parameters
    ----------
    name : str
        One of ``SCENARIO_NAMES``.
    seed : int
        Seeds the scenario's random choices (ball offsets, phases).
    hold : int
        Frames per ball distance in ``static-ball``.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    """
    builders = {
        "static-ball": lambda: _static_ball(hold, seed),
        "ball-toward": lambda: _ball_toward(seed),
        "walk-to-ball": lambda: _walk_to_ball(seed),
        "dribble": lambda: _dribble(seed),
        "goal-view": lambda: _goal_view(seed),
        "no-ball": lambda: _no_ball(seed),
        "lighting-step": lambda: _lighting_step(seed),
        "white-card": lambda: _white_card(seed),
    }
    if name not in builders:
        raise ValueError(f"unknown scenario {name!r}; known: {', '.join(SCENARIO_NAMES)}")
    return builders[name]()
