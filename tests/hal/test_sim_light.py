"""The hall's light in the renderer: shadows keep the warm bounced light, far line paint mirrors
the cool sheen, and a still ball sits on a white tee."""

from __future__ import annotations

import dataclasses

import numpy as np

from hal.robots import RobotState
from hal.robots.nao import INTRINSICS, camera_pose, look_at
from hal.sim.render import Renderer, shadowed
from hal.sim.scenarios import make_scenario
from hal.sim.scene import SPL_HALL, Box, Material, Scene


def test_a_box_shadows_the_floor_on_the_side_away_from_its_lamp():
    box = np.array([0.0, 0.0, 0.0, 0.1, 0.1, 0.5])
    x, y = np.array([0.05, -0.1, 0.3, 0.05]), np.array([0.05, 0.05, 0.05, -0.3])
    # A lamp straight above: the shadow is the box's footprint.
    assert shadowed(x, y, box, np.zeros(2)).tolist() == [True, False, False, False]
    # A lamp toward -x: the shadow reaches out toward +x, as far as 0.5 m * 0.4.
    assert shadowed(x, y, box, np.array([-0.4, 0.0])).tolist() == [True, False, True, False]


def _render(scene: Scene, robot: RobotState, ball=None):
    renderer = Renderer(scene, INTRINSICS)
    return renderer.render(camera_pose(robot, "lower"), ball)


def test_floor_in_a_shadow_keeps_the_warm_bounced_light():
    # A screen whose nearest lamp (at x = 0) lies beyond it: it throws its shadow toward the
    # robot.
    robot = look_at(RobotState(-2.0, 0.0, 0.0), (-0.9, 0.0, 0.0))
    wall = Box((-0.6, -0.5, 0.0), (-0.55, 0.5, 1.0), Material.WALL, name="screen")
    lit = _render(Scene(), robot)
    shaded = _render(Scene(extra=(wall,)), robot)
    carpet = (lit.material == Material.CARPET) & (shaded.material == Material.CARPET)
    dark = carpet & (shaded.radiance[1] < 0.8 * lit.radiance[1])
    assert dark.sum() > 1000  # the screen's shadow is in view
    ratio = lambda r: r.radiance[0][dark] / r.radiance[2][dark]  # noqa: E731
    assert np.median(ratio(shaded)) > 1.2 * np.median(ratio(lit))
    # Without shadows (as the maze is lit), the screen's side is as bright as the rest.
    even = _render(
        Scene(extra=(wall,), lighting=dataclasses.replace(SPL_HALL, shadows=False)), robot
    )
    assert np.allclose(even.radiance[:, dark], lit.radiance[:, dark], rtol=1e-5)


def test_line_paint_seen_far_and_flat_turns_bluish_and_near_paint_does_not():
    robot = RobotState(-2.8, 0.0, 0.0)
    matt = Scene(lighting=dataclasses.replace(SPL_HALL, line_gloss=0.0))

    def blue_over_red(scene, target, offset, rows):
        render = _render(scene, look_at(robot, target, image_offset=offset))
        line = render.material[rows] == Material.LINE
        return np.median(render.radiance[2][rows][line] / render.radiance[0][rows][line])

    near = ((-2.4, 0.0, 0.0), 0.1, slice(240, 480))  # the goal area's line, 0.4 m away
    far = ((2.4, 0.0, 0.0), -0.4, slice(0, 60))  # the far penalty area's, 5.2 m away
    assert blue_over_red(Scene(), *near) < 1.02 * blue_over_red(matt, *near)
    assert blue_over_red(Scene(), *far) > 1.3 * blue_over_red(matt, *far)


def test_a_still_ball_sits_on_a_white_tee():
    scenario = make_scenario("walk-to-ball", 1)
    state = scenario.state(scenario.length - 1)
    render = _render(scenario.scene, state.robot, state.ball)
    tee = render.material == Material.TEE
    ball = render.material == Material.BALL
    assert tee.sum() > 100 and ball.sum() > 1000
    rows = np.nonzero(tee)[0]
    assert rows.max() > np.nonzero(ball)[0].max()  # its rim shows below the ball
