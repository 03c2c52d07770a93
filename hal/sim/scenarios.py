"""Scenarios: what happens in front of the simulated camera, frame by frame.

They reproduce the thesis's experiments (section 5.1.1) and add the ones later work needs:

``static-ball``
    Robot standing still, ball placed in front of it from 0.4 m to 2.7 m (0.4, 0.7, ... 2.5 and
    2.7 m), ``hold`` frames at each distance; the head looks at the ball, as a NAO does.
``ball-toward``
    Ball rolled at the standing robot from 2 m (1 m/s, slowing on the carpet), stopped 0.25 m
    in front of it.
``walk-to-ball``
    Robot walking (0.2 m/s) from 2.2 m to 0.3 m of a still ball on its white tee, toward the
    yellow goal 5.7 to 3.8 m away; the gait bobs, rolls and sways the camera, and the motion
    blurs the image.
``dribble``
    Robot walking with the ball just ahead of its feet, the head bent fully down.
``goal-view``
    Robot 2.5 m in front of the yellow goal turning its head: one post in view, then both.
``no-ball``
    No ball: the robot turns on the spot, seeing goals, robots and the off-field distractors.
``lighting-step``
    Still robot and ball (on its tee); the light halves in the middle of the sequence.
``white-card``
    The thesis's calibration set-up: a still robot, and a white card held up so that it fills
    the white-reference rectangle at the top middle of the image.

The rest show how real frames defeat detectors tuned on clean ones, and are seen
through the ``nao-v3`` sensor unless the URI names another:

``far-ball``
    Still robot, ball still at 2.5 to 6 m (``FAR_BALL_DISTANCES``), then rolling from 6 m back
    to 2.5 m; a white robot near the ball's path. At 320x240 the ball's radius is 4.7 px at
    2.5 m and 2 px at 6 m.
``ball-in-goal``
    Robot 2.7 to 3.7 m in front of the sky-blue goal, the ball in front of, on and behind the
    goal line: the net's white mesh behind and above it, its green base frame, a white goalie
    beside it.
``ball-at-feet``
    The ball at the robot's feet on the centre line, head bent fully down: the robot's own white
    feet and a dark red band of its shell across the bottom of the frame.
``ball-at-edge``
    Still robot 3.5 m from the carpet's side edge, where a person stands; the ball lies in six
    places just before the person's legs. Seen through a teal cast (``tint=teal``), the ring
    around the ball lies half on the jeans and half on the carpet in the person's shadow, as
    balls before people and robots at the carpet's far edge did on real frames of RoboCup 2009.

``ball-at-post``
    Still robot 3 to 5 m from the ball, which lies touching a yellow post's foot on the
    robot's side; the robot looks at the carpet ahead of it, so the image's top edge cuts the
    post, and the ball and its shadow hide the post's foot, as balls kicked at a post did on
    real frames of RoboCup 2009.

``at-post``
    Still robot 0.45 to 0.75 m from a yellow post, looking at it (a goalie beside its own
    post): the post crosses the whole frame, its foot below the image's bottom edge and its
    top above the top edge, the carpet beside its lower end, as on a real frame of RoboCup
    2009.

``ball-beyond-laptop``
    Still robot; an open laptop on the carpet 1.8 to 2.1 m away out to the image's right
    edge, then its left, its screen hiding the carpet from its foot up to a thin band of the
    far carpet, where the ball lies 3.5 to 4.5 m away: the field boundary comes down to the
    laptop's foot there, with no carpet beyond it in view at that edge, as a team's laptop on
    real frames of RoboCup 2009 brought it down.

``centre-circle``
    No goal in view: the robot walks from its own goal area toward the centre circle, sweeping
    its head, lines 4 m and more away along the top of the frame, where the paint, seen at a
    grazing angle, turns bluish (``hal.sim.scene.SPL_HALL``); the yellow goal above the frame.

``no-ball`` also has the distractors of a real hall on the carpet: a red hoop lying on it and a
robot with dark red feet.

A scenario repeats after ``length`` frames, so a camera on it never runs dry.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from hal.robots import RobotState
from hal.robots.nao import HEAD_PITCH_LIMITS, camera_pose, look_at
from hal.robots.nao import INTRINSICS as NAO
from hal.sim.scene import (
    LAPTOP_HALF_WIDTH_M,
    Box,
    Material,
    RobotPlacement,
    Scene,
    SceneObject,
    SplField,
    feet_objects,
    goal_posts,
    hoop_objects,
    laptop_objects,
    person_objects,
    tee_objects,
)
from hal.spl import BALL_RADIUS_M

FRAME_RATE = 30.0
#: The head bent fully down.
HEAD_DOWN = HEAD_PITCH_LIMITS[1]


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

    ``moving`` says whether the camera moves (then every frame is rendered afresh and blurred);
    ``sensor`` names the sensor model it is seen through unless the URI names another
    (``hal.sim.sensor.SENSORS``).
    """

    name: str
    summary: str
    length: int
    state_at: Callable[[int], SceneState]
    moving: bool = False
    scene: Scene = field(default_factory=lambda: Scene(robots=DEFAULT_ROBOTS))
    sensor: str = "default"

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
        "walk-to-ball",
        "robot walking 2.2 m to a still ball on a tee",
        frames,
        state_at,
        moving=True,
        scene=Scene(robots=DEFAULT_ROBOTS, extra=tuple(tee_objects(ball))),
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


#: The no-ball scenario's red-footed robot and red hoop, on the carpet near the turning robot.
RED_FOOTED_ROBOT = RobotPlacement(-1.0, 0.4, "red")
HOOP_CENTRE = (0.9, 0.5)


def _no_ball(seed: int) -> Scenario:
    turn0 = float(np.random.default_rng([seed, 1006]).uniform(0, 2 * math.pi))
    frames = 180

    def state_at(i: int) -> SceneState:
        heading = turn0 + 2 * math.pi * i / frames
        robot = RobotState(0.0, -0.5, heading, head_pitch=math.radians(-28.0))
        return SceneState(robot, None)

    red_feet = feet_objects(RED_FOOTED_ROBOT.x, RED_FOOTED_ROBOT.y, Material.ROBOT_RED, "red-feet")
    extra = (*red_feet, *hoop_objects(HOOP_CENTRE))
    return Scenario(
        "no-ball",
        "no ball; the robot turns on the spot among distractors",
        frames,
        state_at,
        moving=True,
        scene=Scene(robots=(*DEFAULT_ROBOTS, RED_FOOTED_ROBOT), extra=extra),
    )


FAR_BALL_DISTANCES = (2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0)


def _far_ball(seed: int) -> Scenario:
    rng = np.random.default_rng([seed, 1009])
    start = RobotState(-3.0, -1.5, 0.0)
    bearing = math.radians(25.0) + float(rng.uniform(-0.05, 0.05))
    hold, roll_frames = 12, 90
    lateral = rng.uniform(-0.1, 0.1, len(FAR_BALL_DISTANCES))

    def at(d: float, offset: float) -> tuple[float, float]:
        return (
            start.x + d * math.cos(bearing) - offset * math.sin(bearing),
            start.y + d * math.sin(bearing) + offset * math.cos(bearing),
        )

    still = hold * len(FAR_BALL_DISTANCES)

    def state_at(i: int) -> SceneState:
        if i < still:
            ball = at(FAR_BALL_DISTANCES[i // hold], float(lateral[i // hold]))
        else:
            # Rolled back toward the robot at a steady 1.2 m/s along a slightly skew line.
            t = (i - still) / FRAME_RATE
            d = max(6.0 - 1.2 * t, 2.5)
            ball = at(d, 0.15 * (6.0 - d) / 3.5)
        return SceneState(look_at(start, (*ball, BALL_RADIUS_M)), ball)

    # A white robot a little beside the ball's path, at about 4 m.
    beside = at(4.2, 0.45)
    scene = Scene(robots=(*DEFAULT_ROBOTS, RobotPlacement(*beside, "blue")))
    return Scenario(
        "far-ball",
        "still robot, ball at 2.5..6 m, still then rolling",
        still + roll_frames,
        state_at,
        scene=scene,
        sensor="nao-v3",
    )


def _ball_in_goal(seed: int) -> Scenario:
    rng = np.random.default_rng([seed, 1010])
    spl = SplField()
    goal_line = -spl.half_length
    # (robot x, ball x) pairs: the ball in front of, on and behind the sky-blue goal's line.
    placements = [
        (robot_x, goal_line + offset) for robot_x in (-0.3, 0.4) for offset in (0.25, 0.0, -0.25)
    ]
    hold = 15
    # Beside the goalie (at y = 0.45), never behind it: a ball it hides is no test of the
    # detector, and a tracker rightly coasts it.
    lateral = rng.uniform(-0.5, 0.1, len(placements))
    robot_y = rng.uniform(-0.3, 0.3, len(placements))

    def state_at(i: int) -> SceneState:
        k = i // hold
        robot_x, ball_x = placements[k]
        robot = RobotState(robot_x, float(robot_y[k]), math.pi)
        ball = (ball_x, float(lateral[k]))
        return SceneState(look_at(robot, (*ball, BALL_RADIUS_M)), ball)

    goalie = RobotPlacement(goal_line + 0.15, 0.45, "blue")
    return Scenario(
        "ball-in-goal",
        "ball in front of, on and behind the goal line, the net behind it",
        hold * len(placements),
        state_at,
        scene=Scene(robots=(*DEFAULT_ROBOTS, goalie)),
        sensor="nao-v3",
    )


def own_body_objects(robot: RobotState) -> list[SceneObject]:
    """What a NAO's lower camera sees of its own body when it looks down: the white toes of its
    feet and the dark red shell over them (for a robot facing +x)."""
    feet = feet_objects(robot.x, robot.y, Material.ROBOT, "own-foot")
    # The lower camera, bent fully down, sees the ground from 7 cm ahead of the ankles: the
    # toes and the front of the shell over them.
    shell = Box(
        (robot.x + 0.05, robot.y - 0.1, 0.045),
        (robot.x + 0.085, robot.y + 0.1, 0.06),
        Material.ROBOT_RED,
        name="own-shell",
    )
    return [*feet, shell]


def _ball_at_feet(seed: int) -> Scenario:
    phase = float(np.random.default_rng([seed, 1011]).uniform(0, 2 * math.pi))
    # On the centre line (x = 0), which runs across the image, away from the centre circle.
    robot = RobotState(-0.2, -1.2, 0.0)
    frames = 90

    def state_at(i: int) -> SceneState:
        t = i / FRAME_RATE
        ball = (
            robot.x + 0.2 + 0.04 * math.sin(2 * math.pi * 0.4 * t + phase),
            robot.y + 0.07 * math.sin(2 * math.pi * 0.25 * t),
        )
        head = replace(robot, head_pitch=HEAD_DOWN)
        return SceneState(head, ball)

    return Scenario(
        "ball-at-feet",
        "the ball at the robot's feet on a line, the robot's feet and ankles in view",
        frames,
        state_at,
        scene=Scene(robots=DEFAULT_ROBOTS, extra=tuple(own_body_objects(robot))),
        sensor="nao-v3",
    )


#: Where ``ball-at-edge``'s person stands: on the carpet, a quarter metre from its side edge.
EDGE_PERSON_INSET_M = 0.25


def _ball_at_edge(seed: int) -> Scenario:
    rng = np.random.default_rng([seed, 1013])
    spl = SplField()
    _, half_width = spl.carpet_half_extent
    person = (2.3, -half_width + EDGE_PERSON_INSET_M)
    # The person's legs stand 0.1 m to either side of ``person`` along y, 0.07 m thick: the
    # ball lies beyond the field-side leg, toward the field, up to a quarter metre along x.
    places = [
        (person[0] + float(rng.uniform(-0.25, 0.25)), person[1] + float(rng.uniform(0.22, 0.4)))
        for _ in range(6)
    ]
    hold = 10
    robot = RobotState(person[0] - 1.0, person[1] + 3.5, -math.pi / 2 + 0.3)

    def state_at(i: int) -> SceneState:
        ball = places[i // hold]
        return SceneState(look_at(robot, (*ball, BALL_RADIUS_M)), ball)

    return Scenario(
        "ball-at-edge",
        "still robot; the ball before a person standing at the carpet's side edge",
        hold * len(places),
        state_at,
        scene=Scene(extra=tuple(person_objects(*person))),
        sensor="nao-v3",
    )


def _at_each_yellow_post(
    spl: SplField, distances: tuple[float, ...]
) -> list[tuple[float, float, float]]:
    """Each of ``distances`` (m) once at each of the yellow goal's posts, the posts in turn:
    ``(post x, post y, distance)``, the stands of the post scenarios."""
    posts = [(x, y) for colour, _, x, y in goal_posts(spl) if colour == "yellow"]
    return [(*posts[k % 2], d) for k, d in enumerate(distances * 2)]


#: How far ``ball-at-post``'s robot stands from the ball (m), and how far ahead on the carpet
#: it looks (m): the post some 7-12 px wide in a 320x240 index image, narrower than the ball
#: before its foot, and cut by the image's top edge, as balls kicked at a post were seen on
#: real frames of RoboCup 2009.
BALL_AT_POST_DISTANCES_M = (3.0, 4.0, 5.0)
BALL_AT_POST_LOOK_M = 1.5


def _ball_at_post(seed: int) -> Scenario:
    rng = np.random.default_rng([seed, 1014])
    spl = SplField()
    hold = 10
    placements = []
    for px, py, distance in _at_each_yellow_post(spl, BALL_AT_POST_DISTANCES_M):
        heading = float(rng.uniform(-0.4, 0.4))
        ahead = np.array([math.cos(heading), math.sin(heading)])
        # The ball touches the post on the robot's side, up to 4 cm (two fifths of the post's
        # width) off the line from the robot through the post: it hides all or part of the
        # post's foot.
        gap = spl.post_radius + BALL_RADIUS_M + float(rng.uniform(0.0, 0.03))
        aside = float(rng.uniform(-0.04, 0.04)) * np.array([-ahead[1], ahead[0]])
        ball = np.array([px, py]) - gap * ahead + aside
        robot = ball - distance * ahead
        placements.append((RobotState(float(robot[0]), float(robot[1]), heading), tuple(ball)))

    def state_at(i: int) -> SceneState:
        robot, ball = placements[i // hold]
        ahead = (
            robot.x + BALL_AT_POST_LOOK_M * math.cos(robot.heading),
            robot.y + BALL_AT_POST_LOOK_M * math.sin(robot.heading),
            0.0,
        )
        return SceneState(look_at(robot, ahead), ball)

    return Scenario(
        "ball-at-post",
        "still robot 3-5 m from the ball, which lies at a yellow post's foot before it",
        hold * len(placements),
        state_at,
        scene=Scene(),  # (no robot between: the ball is what hides the foot)
        sensor="nao-v3",
    )


#: Where ``ball-beyond-laptop``'s laptops stand (one on each side of the field's long axis).
LAPTOP_PLACES_M = ((0.5, -1.0), (-0.5, 1.0))


def _ball_beyond_laptop(seed: int) -> Scenario:
    rng = np.random.default_rng([seed, 1016])
    half_fov = math.atan(NAO.cx / NAO.focal_px)
    hold = 10
    placements = []
    for k in range(6):
        # A laptop on the image's right edge (even k), then on its left: its screen's inner
        # end 0.10-0.14 rad inside the edge, 1.8-2.1 m away; the ball 3.5-4.5 m away in the
        # columns the screen hides, seen just above it.
        side = -1.0 if k % 2 == 0 else 1.0
        lx, ly = LAPTOP_PLACES_M[k % 2]
        heading = (0.0 if side < 0 else math.pi) - side * float(rng.uniform(0.1, 0.3))
        near = float(rng.uniform(1.8, 2.1))
        inner = side * (half_fov - float(rng.uniform(0.10, 0.14)))
        centre = inner + side * math.atan(LAPTOP_HALF_WIDTH_M / near)
        robot = (lx - near * math.cos(heading + centre), ly - near * math.sin(heading + centre))
        bearing = heading + side * (half_fov - float(rng.uniform(0.03, 0.09)))
        far = float(rng.uniform(3.5, 4.5))
        ball = (robot[0] + far * math.cos(bearing), robot[1] + far * math.sin(bearing))
        placements.append((RobotState(robot[0], robot[1], heading), ball))

    def state_at(i: int) -> SceneState:
        robot, ball = placements[i // hold]
        ahead = (robot.x + 2.5 * math.cos(robot.heading), robot.y + 2.5 * math.sin(robot.heading))
        return SceneState(look_at(robot, (*ahead, 0.0)), ball)

    laptops = [laptop_objects(x, y, -1.0 if y < 0 else 1.0) for x, y in LAPTOP_PLACES_M]
    return Scenario(
        "ball-beyond-laptop",
        "still robot; a laptop on the carpet at the image's side edge, a far ball beyond it",
        hold * len(placements),
        state_at,
        scene=Scene(extra=tuple(o for laptop in laptops for o in laptop)),
        sensor="nao-v3",
    )


AT_POST_DISTANCES_M = (0.45, 0.6, 0.75)
#: Where ``at-post`` looks on the post: this high above its foot, so that the image's bottom
#: edge cuts the post above the foot and the top edge below the crossbar.
AT_POST_LOOK_HEIGHT_M = 0.3


def _at_post(seed: int) -> Scenario:
    rng = np.random.default_rng([seed, 1015])
    hold = 10
    placements = []
    for px, py, distance in _at_each_yellow_post(SplField(), AT_POST_DISTANCES_M):
        # On the field side of the post, up to 35 degrees off the goal line's normal, toward
        # the goal's middle or away from it, the post a little off the image's middle.
        off = float(rng.uniform(-0.6, 0.6))
        robot = (px - distance * math.cos(off), py + distance * math.sin(off))
        heading = math.atan2(py - robot[1], px - robot[0])
        aside = float(rng.uniform(-0.08, 0.08))
        target = (px - aside * math.sin(heading), py + aside * math.cos(heading))
        placements.append((RobotState(robot[0], robot[1], heading), target))

    def state_at(i: int) -> SceneState:
        robot, (tx, ty) = placements[i // hold]
        return SceneState(look_at(robot, (tx, ty, AT_POST_LOOK_HEIGHT_M), 0.0), None)

    return Scenario(
        "at-post",
        "still robot a step from a yellow post, looking at it: the post crosses the frame",
        hold * len(placements),
        state_at,
        sensor="nao-v3",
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
        "lighting-step",
        "still scene; the light halves at the middle frame",
        frames,
        state_at,
        scene=Scene(robots=DEFAULT_ROBOTS, extra=tuple(tee_objects(ball))),
    )


def _centre_circle(seed: int) -> Scenario:
    rng = np.random.default_rng([seed, 1012])
    y0 = float(rng.uniform(-0.4, 0.4))
    phase = float(rng.uniform(0, 2 * math.pi))
    frames, speed = 150, 0.1
    # From the robot's own goal area, the ground 4.2 m ahead held at the frame's top edge: the
    # centre circle in the upper half, the side lines far away (bluish) at the top, the far
    # penalty area and the yellow goal just above it.
    far = (1.4, y0, 0.0)

    def state_at(i: int) -> SceneState:
        t = i / FRAME_RATE
        body = RobotState(-2.8 + speed * t, y0, 0.0)
        head = look_at(body, far, image_offset=-0.5)
        sweep = 0.25 * math.sin(2 * math.pi * 0.25 * t + phase)
        return SceneState(gait(replace(head, head_yaw=head.head_yaw + sweep), t), None)

    return Scenario(
        "centre-circle",
        "no goal in view; walking toward the centre circle, far lines along the frame's top",
        frames,
        state_at,
        moving=True,
        sensor="nao-v3",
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
    "far-ball",
    "ball-in-goal",
    "ball-at-feet",
    "centre-circle",
    "ball-at-edge",
    "ball-at-post",
    "at-post",
    "ball-beyond-laptop",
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
        "far-ball": lambda: _far_ball(seed),
        "ball-in-goal": lambda: _ball_in_goal(seed),
        "ball-at-feet": lambda: _ball_at_feet(seed),
        "centre-circle": lambda: _centre_circle(seed),
        "ball-at-edge": lambda: _ball_at_edge(seed),
        "ball-at-post": lambda: _ball_at_post(seed),
        "at-post": lambda: _at_post(seed),
        "ball-beyond-laptop": lambda: _ball_beyond_laptop(seed),
    }
    if name not in builders:
        raise ValueError(f"unknown scenario {name!r}; known: {', '.join(SCENARIO_NAMES)}")
    return builders[name]()
