"""The renderer's geometry against the pinhole model, computed independently here."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hal.geometry import CameraPose, Intrinsics
from hal.robots import RobotState
from hal.robots.nao import camera_pose
from hal.sim.raycast import intersect_cylinder, intersect_sphere
from hal.sim.render import Renderer
from hal.sim.scenarios import make_scenario
from hal.sim.scene import Material, Scene, SplField, goal_posts
from hal.sim.truth import make_truth

NAO = Intrinsics.nao()
SPL = SplField()


def test_nao_focal_length_follows_from_the_58_degree_diagonal():
    assert NAO.focal_px == pytest.approx(400 / math.tan(math.radians(29)), rel=1e-9)
    assert 715 < NAO.focal_px < 725  # Aldebaran's figure: near 720 px


@pytest.mark.parametrize("distance", [0.4, 0.7, 1.0, 1.6, 2.2, 2.7, 3.5])
def test_ball_projects_to_the_radius_the_pinhole_model_predicts(distance):
    renderer = Renderer(Scene(distractors=False), NAO)
    r = SPL.ball_radius
    # Camera at ball height looking straight at it along the x axis.
    pose = CameraPose.from_angles((-2.0, 0.3, r), yaw=0.0, pitch=0.0)
    result = renderer.render(pose, (-2.0 + distance, 0.3))
    ball = result.material == Material.BALL
    measured = math.sqrt(ball.sum() / math.pi)
    predicted = NAO.focal_px * r / math.sqrt(distance**2 - r**2)
    assert abs(measured - predicted) <= 1.0
    vs, us = np.nonzero(ball)
    assert abs(us.mean() - NAO.cx) < 0.5 and abs(vs.mean() - NAO.cy) < 0.5
    truth = make_truth(
        pose=pose,
        intrinsics=NAO,
        material=result.material,
        spl=SPL,
        robot=RobotState(-2.0, 0.3),
        ball=(-2.0 + distance, 0.3),
        hflip=False,
        vflip=False,
        camera="lower",
        scenario="test",
        light=1.0,
    )
    assert truth.ball_radius_px == pytest.approx(predicted, rel=1e-9)
    assert truth.ball_center_px == pytest.approx((NAO.cx, NAO.cy))
    assert truth.ball_visible_fraction > 0.95


def test_goal_post_base_lands_where_the_pose_says():
    renderer = Renderer(Scene(distractors=False), NAO)
    goal, side, x, y = next(p for p in goal_posts(SPL) if p[0] == "yellow")
    cam = np.array([x - 2.5, y - 0.4, 0.45])
    yaw = math.atan2(y - cam[1], x - cam[0]) + 0.1
    pitch = math.radians(8.0)
    pose = CameraPose.from_angles(tuple(cam), yaw, pitch)
    # Independent projection: express the post base in the camera's own axes by hand.
    forward = np.array(
        [math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), -math.sin(pitch)]
    )
    left = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    up = np.cross(forward, left)
    rel = np.array([x, y, 0.0]) - cam
    u = NAO.cx - NAO.focal_px * (rel @ left) / (rel @ forward)
    v = NAO.cy - NAO.focal_px * (rel @ up) / (rel @ forward)
    material = renderer.render(pose, None).material
    ui, vi = round(u), round(v)
    assert material[vi - 3, ui] == Material.YELLOW_GOAL
    assert material[vi + 4, ui] in (Material.CARPET, Material.LINE)
    truth = make_truth(
        pose=pose,
        intrinsics=NAO,
        material=material,
        spl=SPL,
        robot=RobotState(cam[0], cam[1]),
        ball=None,
        hflip=False,
        vflip=False,
        camera="lower",
        scenario="test",
        light=1.0,
    )
    post = next(p for p in truth.posts if (p.goal, p.side) == (goal, side))
    assert post.base_px == pytest.approx((u, v), abs=1e-6)
    assert post.visible


def test_a_line_seen_from_above_has_the_width_the_camera_height_predicts():
    renderer = Renderer(Scene(distractors=False), NAO)
    height = 0.5
    # Straight down over the centre line (x = 0), image "up" along +x.
    pose = CameraPose.from_angles((0.0, 1.0, height), yaw=0.0, pitch=math.pi / 2)
    mask = renderer.render(pose, None).material == Material.LINE
    column_counts = mask[:, int(NAO.cx)]
    assert column_counts.sum() == pytest.approx(NAO.focal_px * SPL.line_width / height, abs=1.5)
    rows = np.nonzero(column_counts)[0]
    assert abs(rows.mean() - NAO.cy) < 1.0


def test_static_layer_is_cached_and_the_ball_does_not_leak_into_it():
    renderer = Renderer(Scene(), NAO)
    pose = CameraPose.from_angles((-2.0, 0.0, 0.45), 0.0, math.radians(30))
    first = renderer.render(pose, (-1.3, 0.0))
    assert (first.material == Material.BALL).any()
    static = renderer.render_static(pose)
    assert renderer.render_static(pose) is static
    assert not (static.material == Material.BALL).any()


def test_ball_behind_a_robot_is_hidden():
    scenario = make_scenario("static-ball", seed=0)
    renderer = Renderer(scenario.scene, NAO)
    robot = scenario.scene.robots[0]
    pose = CameraPose.from_angles((robot.x - 1.5, robot.y, 0.45), 0.0, math.radians(10))
    hidden = renderer.render(pose, (robot.x + 0.2, robot.y))
    assert not (hidden.material == Material.BALL).any()


def test_upper_camera_is_mounted_upside_down():
    state = make_scenario("goal-view", seed=0).state(60)
    _, _, roll = camera_pose(state.robot, "upper").angles
    assert abs(abs(roll) - math.pi) < 0.05
    assert abs(camera_pose(state.robot, "lower").angles[2]) < 0.05


unit = st.floats(-1, 1, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.tuples(unit, unit, unit).filter(lambda d: np.linalg.norm(d) > 0.1), st.floats(0.05, 1.0))
def test_sphere_hits_lie_on_the_sphere(direction, radius):
    d = np.array([direction], dtype=np.float32)
    d /= np.linalg.norm(d)
    o = np.array([0.0, 0.0, 0.0])
    centre = np.array([1.5, 0.2, -0.1])
    t, normal = intersect_sphere(o, d, centre, radius)
    if np.isfinite(t[0]):
        hit = o + t[0] * d[0]
        assert np.linalg.norm(hit - centre) == pytest.approx(radius, abs=1e-4)
        assert np.linalg.norm(normal[0]) == pytest.approx(1.0, abs=1e-4)


@settings(max_examples=60, deadline=None)
@given(st.tuples(unit, unit, unit).filter(lambda d: np.linalg.norm(d) > 0.1))
def test_cylinder_hits_lie_on_its_side_within_its_extent(direction):
    d = np.array([direction], dtype=np.float32)
    d /= np.linalg.norm(d)
    o = np.array([0.0, 0.0, 0.3])
    t, _ = intersect_cylinder(o, d, axis=2, centre=(1.0, 0.2), radius=0.05, extent=(0.0, 0.8))
    if np.isfinite(t[0]):
        hit = o + t[0] * d[0]
        assert math.hypot(hit[0] - 1.0, hit[1] - 0.2) == pytest.approx(0.05, abs=1e-4)
        assert -1e-4 <= hit[2] <= 0.8 + 1e-4


def test_a_ball_behind_a_goal_net_shows_through_it_veiled():
    spl = SPL
    # Looking into the yellow goal from its side, through the side net, at a ball inside.
    ball = (spl.half_length + 0.25, 0.0)
    y_side = spl.post_offset_y
    pose = CameraPose.from_angles((ball[0], y_side + 1.0, 0.3), -math.pi / 2, math.radians(15))
    renderer = Renderer(Scene(), NAO)
    netted = renderer.render(pose, ball)
    bare = Renderer(Scene(spl_markings=False), NAO).render(pose, ball)
    seen = netted.material == Material.BALL
    assert seen.any(), "a net is a mesh: the ball shows between the strings"
    assert (netted.material == Material.NET).any()
    # Where the ball shows, the strings' share of each pixel veils it: paler, not the same.
    veiled = netted.radiance[:, seen].mean(axis=1)
    plain = bare.radiance[:, bare.material == Material.BALL].mean(axis=1)
    assert veiled[2] > plain[2] * 1.2  # white strings add blue to an orange ball
    assert seen.sum() < (bare.material == Material.BALL).sum()


def test_a_far_net_fades_to_an_even_veil_instead_of_stripes():
    net = SplField()
    from hal.sim.scene import goal_nets

    back = goal_nets(net)[0]  # the yellow goal's back panel
    o = np.array([0.0, 0.0, 0.4])
    targets = np.stack(
        [np.full(200, back.at), np.linspace(-0.5, 0.5, 200), np.full(200, 0.4)], axis=1
    )
    d = targets - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    _, alpha = back.cover(o, d, NAO.focal_px / 8)  # pixels 8x larger than the mesh's strings
    assert 0.05 < alpha.mean() < 0.3 and alpha.std() < 0.05
