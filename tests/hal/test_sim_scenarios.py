"""Scenarios do what their names promise, deterministically per seed."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import hal
from hal.sim.scenarios import SCENARIO_NAMES, STATIC_BALL_DISTANCES, make_scenario


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_every_scenario_delivers_frames_with_truth(name, open_manual):
    camera = open_manual(f"sim://spl?scenario={name}&seed=2")
    frame = camera.capture()
    truth = frame.truth
    assert truth.scenario == name
    assert truth.line_mask.shape == (480, 640)
    assert len(truth.posts) == 4
    json = truth.to_json()
    assert json["ball"]["visible"] == truth.ball_visible


def test_the_qvga_mode_gives_320x240_frames_and_their_truth_in_their_own_pixels(open_manual):
    # As many teams ran the NAO V3 at RoboCup 2009 (the real frames of Graz are 320x240): the
    # same scene, each frame pixel the mean of a 2x2 block of the 640x480 array.
    vga = open_manual("sim://spl?scenario=goal-view&seed=1")
    qvga = open_manual("sim://spl?scenario=goal-view&seed=1&width=320&height=240")
    assert (qvga.info.width, qvga.info.height) == (320, 240)
    for _ in range(40):  # (goal-view shows one post, then from its 35th frame both)
        big, small = vga.capture(), qvga.capture()
    assert small.yuyv.shape == (240, 640) and (small.width, small.height) == (320, 240)
    assert small.truth.material.shape == small.truth.line_mask.shape == (240, 320)
    # pixel (u, v) of the frame is the block around (2u + 0.5, 2v + 0.5) of the array
    for a, b in zip(big.truth.posts, small.truth.posts, strict=True):
        assert a.visible == b.visible
        if a.base_px is not None:
            assert np.allclose(b.base_px, (np.array(a.base_px) - 0.5) / 2)
            assert b.radius_px == pytest.approx(a.radius_px / 2)
    assert sum(p.visible for p in small.truth.posts) == 2
    # and what the frame shows is the array's, averaged: the image's luma, block by block
    luma = big.yuyv[:, 0::2].astype(float).reshape(240, 2, 320, 2).mean(axis=(1, 3))
    assert np.median(np.abs(small.yuyv[:, 0::2] - luma)) < 8  # (each frame its own noise)


@pytest.mark.parametrize(
    "query, named",
    [("width=100", "width='100'"), ("width=320&height=480", "240 with width=320")],
)
def test_a_frame_size_the_module_lacks_is_refused(query, named):
    with pytest.raises(hal.CameraUriError, match=named):
        hal.open_camera(f"sim://spl?{query}")


def test_same_seed_same_frames_other_seed_other_frames(open_manual):
    a = open_manual("sim://spl?scenario=ball-toward&seed=4")
    b = open_manual("sim://spl?scenario=ball-toward&seed=4")
    c = open_manual("sim://spl?scenario=ball-toward&seed=5")
    fa, fb, fc = a.capture(), b.capture(), c.capture()
    assert np.array_equal(fa.yuyv, fb.yuyv)
    assert fa.truth.ball_position_m == fb.truth.ball_position_m
    assert fa.truth.ball_position_m != fc.truth.ball_position_m


def test_static_ball_visits_the_thesis_distances_with_the_ball_in_view():
    scenario = make_scenario("static-ball", seed=1, hold=2)
    assert scenario.length == 2 * len(STATIC_BALL_DISTANCES)
    with hal.open_camera("sim://spl?scenario=static-ball&seed=1&hold=2") as camera:
        frames = [camera.capture() for _ in range(scenario.length)]
    distances = sorted({round(f.truth.ball_distance_m, 1) for f in frames})
    assert distances == pytest.approx(list(STATIC_BALL_DISTANCES), abs=0.11)
    assert all(f.truth.ball_visible_fraction > 0.9 for f in frames)
    radii = [f.truth.ball_radius_px for f in frames[::2]]
    assert radii == sorted(radii, reverse=True)  # farther, smaller


def test_ball_toward_comes_closer_and_stops():
    scenario = make_scenario("ball-toward", seed=0)
    d = [
        np.hypot(s.ball[0] - s.robot.x, s.ball[1] - s.robot.y)
        for s in map(scenario.state, range(scenario.length))
    ]
    assert d[0] == pytest.approx(2.0, abs=0.05)
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(d))
    assert d[-1] == pytest.approx(0.25, abs=0.01)


def test_walking_moves_and_rolls_the_camera():
    from hal.robots.nao import camera_pose

    scenario = make_scenario("walk-to-ball", seed=0)
    assert scenario.moving
    poses = [camera_pose(scenario.state(i).robot, "lower") for i in range(0, 30)]
    rolls = [p.angles[2] for p in poses]
    heights = [p.position[2] for p in poses]
    assert max(rolls) - min(rolls) > 0.05
    assert max(heights) - min(heights) > 0.01


def test_walking_blurs_the_image(open_manual):
    def sharpness(uri):
        camera = open_manual(uri)
        frame = [camera.capture() for _ in range(6)][-1]
        return np.abs(np.diff(frame.luma.astype(float), axis=0)).mean()

    still = sharpness("sim://spl?scenario=walk-to-ball&seed=0&flicker=0")
    # The same scene with ten times the exposure blurs ten times as far.
    blurred = sharpness("sim://spl?scenario=walk-to-ball&seed=0&flicker=0&light=0.1")
    assert blurred < still


def test_goal_view_shows_one_post_then_both(open_manual):
    camera = open_manual("sim://spl?scenario=goal-view&seed=0")
    counts = []
    for _ in range(90):
        frame = camera.capture()
        counts.append(sum(p.visible for p in frame.truth.posts if p.goal == "yellow"))
    assert counts[0] == 1
    assert counts[-1] == 2


def test_no_ball_has_no_ball():
    scenario = make_scenario("no-ball", seed=0)
    assert all(scenario.state(i).ball is None for i in range(0, scenario.length, 10))


def test_lighting_step_halves_the_light(open_manual):
    camera = open_manual("sim://spl?scenario=lighting-step&seed=0&flicker=0")
    frames = [camera.capture() for _ in range(120)]
    assert frames[59].truth.light == 1.0 and frames[60].truth.light == 0.5
    ratio = frames[61].luma.mean() / frames[58].luma.mean()
    assert 0.6 < ratio < 0.85  # half the light, seen through the gamma curve


def test_upper_camera_frames_are_upright_after_select(open_manual):
    from hal.sim.scene import GROUND_MATERIALS, Material

    def ground_below_walls(frame):
        rows = np.arange(480)[:, None]
        material = frame.truth.material
        ground = np.isin(material, GROUND_MATERIALS)
        wall = material == Material.WALL
        return (rows * ground).sum() / ground.sum() > (rows * wall).sum() / wall.sum()

    # Looking at a ball 0.4 m away, the upper camera (40 degrees above the lower) sees the
    # carpet and the hall's walls beyond it.
    camera = open_manual("sim://spl?scenario=static-ball&seed=0")
    camera.select("upper")
    frame = camera.capture()
    assert frame.camera == "upper"
    assert frame.settings.hflip and frame.settings.vflip
    assert ground_below_walls(frame)
    camera.apply({"hflip": False, "vflip": False})  # as mounted: upside down
    assert not ground_below_walls(camera.capture())
    camera.select("lower")
    assert not camera.capture().settings.hflip


def test_white_card_fills_the_white_reference_rectangle(open_manual):
    from camera_ctl.stats import mean_uv
    from hal.sim.scenarios import WHITE_REFERENCE
    from hal.sim.scene import Material
    from vision.config import default_config

    x, y, w, h = WHITE_REFERENCE
    assert default_config().white_reference == type(default_config().white_reference)(x, y, w, h)
    frame = open_manual("sim://spl?scenario=white-card&seed=0").capture()
    assert (frame.truth.material[y : y + h, x : x + w] == Material.WHITE_CARD).all()
    u, v = mean_uv(frame.yuyv, x, y, w, h)
    assert abs(u - 128) < 3 and abs(v - 128) < 3  # the packaged settings balance it
    with hal.open_camera("sim://spl?scenario=white-card&temperature=3000") as warm:
        warm.apply(default_config().camera)
        u, v = mean_uv(warm.capture().yuyv, x, y, w, h)
    assert v > 133 and u < 123  # warm light: the card turns orange until re-balanced


def test_a_late_reader_of_a_realtime_camera_gets_the_newest_frame():
    import time

    with hal.open_camera("sim://spl?scenario=lighting-step&realtime=1") as camera:
        time.sleep(0.3)  # nine frame periods: those frames are gone, as from a real camera
        frames = [camera.capture() for _ in range(4)]
    assert frames[0].sequence >= 6
    for a, b in itertools.pairwise(frames):
        assert b.sequence > a.sequence  # never a stale frame twice; a slow reader skips
        period_ns = (b.timestamp_ns - a.timestamp_ns) / (b.sequence - a.sequence)
        assert period_ns == pytest.approx(1e9 / 30, abs=1e3)


def test_far_ball_holds_the_ball_from_2_5_to_6_m_then_rolls_it_back():
    from hal.sim.scenarios import FAR_BALL_DISTANCES

    scenario = make_scenario("far-ball", seed=1)
    assert scenario.sensor == "nao-v3"
    with hal.open_camera("sim://spl?scenario=far-ball&seed=1") as camera:
        truths = [camera.capture().truth for _ in range(scenario.length)]
    still = [t.ball_distance_m for t in truths[: 12 * len(FAR_BALL_DISTANCES)]]
    assert still[0] == pytest.approx(2.5, abs=0.11) and still[-1] == pytest.approx(6.0, abs=0.11)
    rolling = [t.ball_distance_m for t in truths[12 * len(FAR_BALL_DISTANCES) :]]
    assert rolling[0] > 5.5 and rolling[-1] < 2.6
    assert all(t.ball_visible_fraction > 0.9 for t in truths)
    # 4.7 px at 2.5 m down to about 2 px at 6 m, in the 320x240 index image.
    radii = [t.ball_radius_px / 2 for t in truths]
    assert max(radii) == pytest.approx(4.7, abs=0.3) and min(radii) == pytest.approx(2.0, abs=0.2)


def test_ball_in_goal_puts_the_ball_before_on_and_behind_the_goal_line_with_the_net_behind():
    from hal.sim.scene import Material

    spl = make_scenario("ball-in-goal", seed=1).scene.spl
    line = -spl.half_length
    with hal.open_camera("sim://spl?scenario=ball-in-goal&seed=1") as camera:
        frames = [camera.capture() for _ in range(90)]
    xs = {round(f.truth.ball_position_m[0] - line, 2) for f in frames}
    assert xs == {0.25, 0.0, -0.25}
    behind = [f for f in frames if f.truth.ball_position_m[0] < line]
    assert all((f.truth.material == Material.NET).any() for f in behind)
    assert all((f.truth.material == Material.GOAL_BASE).any() for f in behind)
    assert all(f.truth.ball_visible_fraction > 0.5 for f in frames)


def test_ball_at_feet_shows_the_robots_own_toes_and_red_shell_at_the_bottom():
    from hal.sim.scene import Material

    with hal.open_camera("sim://spl?scenario=ball-at-feet&seed=1") as camera:
        frames = [camera.capture() for _ in range(30)]
    for frame in frames:
        bottom = frame.truth.material[-60:]  # the lowest eighth of the frame
        assert (bottom == Material.ROBOT).mean() > 0.15
        assert (bottom == Material.ROBOT_RED).mean() > 0.15
        assert frame.truth.ball_visible_fraction == 1.0
        assert frame.truth.ball_radius_px / 2 > 25  # a ball at the feet: some 40 px at 320x240
        assert (frame.truth.material == Material.LINE).sum() > 1000  # lying on a line


def test_a_simulated_frame_carries_its_robot_s_head_joints_as_a_nao_would():
    """Robot-side code takes the camera's pose from ``Frame.head`` (what a NAO reads off its
    joints), never from ``Frame.truth`` (the simulator's knowledge)."""
    with hal.open_camera("sim://spl?scenario=walk-to-ball&seed=1") as camera:
        for _ in range(3):
            frame = camera.capture()
    robot = frame.truth.robot
    assert frame.head == hal.HeadJoints(robot.head_yaw, robot.head_pitch)
    assert frame.head.pitch != 0.0  # a walking robot's head looks down
