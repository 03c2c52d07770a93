"""Micro-Rato detection on simulated maze frames, against their ground truth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import hal
from bioloid.detect import (
    CORNERS,
    MicroRatoPipeline,
    default_micro_rato_config,
    load_micro_rato_profile,
)
from bioloid.evaluate import score_detection
from hal.robots import RobotState
from hal.robots.bioloid import WEBCAM
from hal.robots.bioloid import camera_pose as webcam_pose
from hal.sim.maze import MazeCamera, make_maze
from vision.errors import ConfigError


@pytest.fixture(scope="module")
def pipeline():
    return MicroRatoPipeline(default_micro_rato_config(), intrinsics=WEBCAM)


def test_posts_beacon_and_false_posts_on_tour_frames(pipeline):
    """The issue's targets on a sample (the full figures: ``bioloid eval``)."""
    score = score_detection(range(40, 44), 12, pipeline=pipeline)
    figures = score.as_dict()
    assert figures["posts_visible"] >= 20
    assert figures["post_found_percent"] >= 95, score.misses
    assert figures["false_post_frames_percent"] <= 1, score.false_posts
    assert figures["beacon_found_percent"] >= 90


def test_the_colour_order_says_which_corner(pipeline):
    config = default_micro_rato_config()
    maze = make_maze(3)
    for name, (x, y) in maze.posts:
        camera = MazeCamera(maze, view="external", seed=3)
        camera.apply(config.camera)
        # Stand 1.5 m from the post, inside the arena, looking at it.
        sx, sy = np.sign([x, y])
        robot = RobotState(x - sx * 1.2, y - sy * 0.9, float(np.arctan2(sy * 0.9, sx * 1.2)))
        camera.robot = robot
        camera.capture()
        frame = camera.capture()
        found = pipeline.process(frame.yuyv, webcam_pose(robot))
        post = found.post(name)
        assert post is not None, name
        assert post.corner == CORNERS[name]
        assert [p.name for p in found.posts] == [name]
        assert post.distance_m == pytest.approx(frame.truth.post(name).distance_m, rel=0.15)


def test_the_thesis_area_rule_loses_far_and_near_posts(pipeline):
    """Why the profile departs from the thesis's [500, 2000] px."""
    thesis = load_micro_rato_profile()
    thesis = dataclasses.replace(
        thesis, posts=dataclasses.replace(thesis.posts, min_area=500, max_area=2000)
    )
    old = score_detection(
        range(40, 42),
        12,
        pipeline=MicroRatoPipeline(default_micro_rato_config(), thesis, intrinsics=WEBCAM),
    )
    new = score_detection(range(40, 42), 12, pipeline=pipeline)
    assert old.as_dict()["post_found_percent"] < 80 < new.as_dict()["post_found_percent"]


def test_a_wall_ahead_is_measured_on_the_floor(pipeline):
    config = default_micro_rato_config()
    maze = make_maze(1)
    camera = MazeCamera(maze, view="external", seed=1)
    camera.apply(config.camera)
    # 0.3 m from the north wall's inner face, facing it, head looking at the floor.
    robot = RobotState(0.0, 1.5 - 0.025 - 0.3, np.pi / 2, head_pitch=np.radians(38))
    camera.robot = robot
    camera.capture()
    frame = camera.capture()
    own = webcam_pose(RobotState(head_pitch=robot.head_pitch))
    ahead = pipeline.process(frame.yuyv, own).walls.nearest_ahead()
    assert ahead == pytest.approx(0.3 - 0.03, abs=0.04)  # from the camera, 3 cm ahead of the feet


def test_a_profile_with_a_bad_pair_is_refused(tmp_path):
    bad = tmp_path / "p.toml"
    bad.write_text('[posts]\npairs = ["pink"]\n')
    with pytest.raises(ConfigError, match="'pink' is not COLOUR-COLOUR"):
        load_micro_rato_profile(bad)
    bad.write_text("[posts]\nmin_area = -3\n")
    with pytest.raises(ConfigError, match="negative"):
        load_micro_rato_profile(bad)


def test_sim_maze_uri_and_its_truth():
    with hal.open_camera("sim://maze?seed=2&view=start") as camera:
        frame = camera.capture()
    assert frame.yuyv.shape == (480, 1280)
    assert {p.name for p in frame.truth.posts} == set(CORNERS)
    assert frame.truth.beacon.visible_fraction > 0.5  # the start looks at the beacon
    with pytest.raises(hal.CameraUriError, match="view='up' is not valid"):
        hal.open_camera("sim://maze?view=up")
