"""Clusters, object validation and tracking on hand-built data where the answer is known."""

from __future__ import annotations

import colorsys
import dataclasses
import math

import numpy as np
import pytest

from hal.spl import BALL_RADIUS_M
from vision.ball import BallDetector
from vision.ball_position import ground_position
from vision.clusters import blobs_from
from vision.colorspace import rgb_to_yuyv
from vision.config import default_config
from vision.errors import ConfigError, VisionError
from vision.lut import lut_yuv
from vision.pipeline import Pipeline
from vision.profile import TrackingRules, load_profile, parse_profile
from vision.scanlines import convex_boundary
from vision.stages import Stage, check_data_flow
from vision.tracking import BallTracker

CONFIG = default_config()
MASK = {c.name: c.mask for c in CONFIG.colours}


def synthetic_yuyv(index_like: np.ndarray) -> np.ndarray:
    """A 2x-size YUYV frame whose index image (through an identity-like LUT) is given."""
    h, w = index_like.shape
    yuyv = np.zeros((2 * h, 4 * w), dtype=np.uint8)
    yuyv[0::2, 0::4] = index_like  # Y0 of each macropixel of the even rows carries the mask
    return yuyv


#: The packaged profile for the synthetic frames: 2x the size of their index images, so they
#: are subsampled as a 640x480 frame is (a frame this small would be classified at every pixel).
#: Their luma is a mask, not a colour, so no hue is asked of a ball (``min_core``: tested on
#: frames of real colours below).
_PACKAGED = load_profile("nao-soccer")
SUBSAMPLED = dataclasses.replace(
    _PACKAGED, index_width=160, ball=dataclasses.replace(_PACKAGED.ball, core_hue_span=0.0)
)


def mask_lut() -> np.ndarray:
    """LUT mapping Y to itself: a synthetic frame's luma *is* its colour mask."""
    return lut_yuv(np.arange(1 << 24))[0].astype(np.uint8)


def field(h=120, w=160) -> np.ndarray:
    image = np.full((h, w), MASK["green"], dtype=np.uint8)
    image[:20] = 0  # wall above the field edge
    return image


def disc(image, cx, cy, r, value):
    yy, xx = np.mgrid[: image.shape[0], : image.shape[1]]
    image[(xx - cx) ** 2 + (yy - cy) ** 2 <= r * r] = value


@pytest.fixture(scope="module")
def pipeline():
    return Pipeline(CONFIG, SUBSAMPLED, track=False, lut=mask_lut())


def test_clusters_keep_apart_what_is_apart_and_a_tall_post_together():
    rows = np.array([[10, 5, 9, 5], [12, 5, 9, 5], [10, 50, 54, 5], [12, 50, 54, 5]])
    blobs = blobs_from("x", rows, step=2, distance=15)
    assert sorted(b.centre for b in blobs) == [(7.0, 11.0), (52.0, 11.0)]
    assert blobs[0].area == 20 and blobs[0].bbox == (5, 10, 9, 12) and blobs[0].lines == 2
    tall = np.array([[r, 30, 33, 4] for r in range(0, 60, 2)])
    assert len(blobs_from("post", tall, step=2, distance=15, join_touching=False)) > 1
    assert len(blobs_from("post", tall, step=2, distance=15, join_touching=True)) == 1


def test_ball_is_found_with_its_centre_and_radius(pipeline):
    image = field()
    disc(image, 80.3, 70.6, 6, MASK["orange"])
    d = pipeline.process(synthetic_yuyv(image))
    assert d.ball is not None
    assert math.dist(d.ball.centre, (80.3, 70.6)) < 0.8
    assert d.ball.radius == pytest.approx(6.5, abs=0.8)


def test_each_frame_is_judged_afresh_whatever_the_frame_before_held(pipeline):
    # The ball kernels mark the pixels they flood in a buffer the detector keeps from frame
    # to frame: a mark left over from one frame would hide the next frame's ball there.
    first, second = field(), field()
    disc(first, 80.3, 70.6, 6, MASK["orange"])
    disc(second, 30, 90, 5, MASK["orange"])
    for blob in range(12):  # orange specks all over the first: many components to clear
        disc(first, 10 + 12 * blob, 30 + 5 * (blob % 3), 1, MASK["orange"])
    frames = [synthetic_yuyv(first), synthetic_yuyv(second), synthetic_yuyv(field())]
    for image, centre in [(0, (80.3, 70.6)), (0, (80.3, 70.6)), (1, (30, 90)), (2, None)] * 2:
        d = pipeline.process(frames[image])
        if centre is None:
            assert d.ball is None
        else:
            assert d.ball is not None and math.dist(d.ball.centre, centre) < 1.0


def test_ball_touching_a_line_is_found(pipeline):
    image = field()
    image[60:66, :] = MASK["white"]
    disc(image, 80, 70, 6, MASK["orange"])
    d = pipeline.process(synthetic_yuyv(image))
    assert d.ball is not None and math.dist(d.ball.centre, (80, 70)) < 1.0


def test_the_ball_nearest_the_robot_wins_and_off_field_orange_is_ignored(pipeline):
    image = field()
    disc(image, 40, 50, 5, MASK["orange"])
    disc(image, 120, 90, 5, MASK["orange"])  # nearer the bottom centre
    image[2:14, 60:80] = MASK["orange"]  # an orange poster above the field
    d = pipeline.process(synthetic_yuyv(image))
    assert math.dist(d.ball.centre, (120, 90)) < 1.0
    assert len(d.ball_candidates) == 2
    # the pipeline reads the ball off the candidates' arrays; their records say the same
    (chosen,) = [c for c in d.ball_candidates if math.dist(c.centre, d.ball.centre) < 1e-9]
    assert (chosen.radius, chosen.area) == (d.ball.radius, d.ball.area) and chosen.accepted
    # and each record's box and area are its own component's: the painted disc's pixels
    ys, xs = np.nonzero(image[:, 100:] == MASK["orange"])
    assert chosen.bbox == (100 + xs.min(), ys.min(), 100 + xs.max(), ys.max())
    assert chosen.area == len(xs)


def test_the_ball_s_distance_is_read_with_the_camera_the_pipeline_has_now():
    image = field()
    disc(image, 80, 70, 6, MASK["orange"])
    frame = synthetic_yuyv(image)
    pipeline = Pipeline(CONFIG, SUBSAMPLED, track=False, lut=mask_lut())
    camera = pipeline.intrinsics
    ball = pipeline.process(frame).ball
    # pinhole: the index image sees the camera at its own scale (160 of 640 columns here)
    focal = camera.focal_px * 160 / camera.width
    assert ball.distance_m == pytest.approx(focal * BALL_RADIUS_M / ball.radius)
    # a longer lens put in place between frames makes the same ball twice as far
    pipeline.intrinsics = dataclasses.replace(camera, focal_px=2 * camera.focal_px)
    assert pipeline.process(frame).ball.distance_m == pytest.approx(2 * ball.distance_m)


def test_a_far_ball_of_two_pixels_radius_is_found_and_noise_specks_are_not(pipeline):
    image = field()
    disc(image, 80, 70, 2.3, MASK["orange"])  # a ball 5 m away at 320x240
    d = pipeline.process(synthetic_yuyv(image))
    assert d.ball is not None and math.dist(d.ball.centre, (80, 70)) < 0.8
    specks = field()
    specks[70:72, 80:82] = MASK["orange"]  # four pixels: noise, not a ball
    specks[40, 30] = specks[90, 120] = MASK["orange"]
    assert pipeline.process(synthetic_yuyv(specks)).ball is None


def test_a_ball_half_hidden_by_a_foot_keeps_its_centre_and_radius(pipeline):
    image = field()
    disc(image, 80, 70, 12, MASK["orange"])
    image[70:90, 60:100] = MASK["white"]  # the robot's own toe over the ball's lower half
    d = pipeline.process(synthetic_yuyv(image))
    assert d.ball is not None
    assert math.dist(d.ball.centre, (80, 70)) < 1.0
    assert d.ball.radius == pytest.approx(12.5, abs=1.0)


def test_a_ball_cut_by_the_image_border_is_fitted_by_its_round_edge(pipeline):
    image = field()
    disc(image, 150, 80, 15, MASK["orange"])  # a third of it beyond the right border
    d = pipeline.process(synthetic_yuyv(image))
    assert d.ball is not None and d.ball.radius == pytest.approx(15.5, abs=1.0)
    assert math.dist(d.ball.centre, (150, 80)) < 1.0


def test_a_hoops_arc_and_orange_on_a_red_shell_are_not_balls(pipeline):
    for inner, rule in ((18, "min_visible"), (14, "min_fill")):
        hoop = field()
        disc(hoop, 80, 70, 20, MASK["orange"])
        disc(hoop, 80, 70, inner, MASK["green"])  # a ring 2 (or 6) pixels thick
        d = pipeline.process(synthetic_yuyv(hoop))
        assert d.ball is None
        assert [c.rejected_by for c in d.ball_candidates] == [rule]
    shell = field()
    shell[60:90, 50:110] = MASK["red"]
    disc(shell, 80, 60, 4, MASK["orange"])  # an orange-looking rim of a red robot's foot
    d = pipeline.process(synthetic_yuyv(shell))
    assert d.ball is None and d.ball_candidates[0].rejected_by == "max_reject"


def test_the_curved_rim_of_a_red_robot_part_is_not_a_ball(pipeline):
    """On a tinted camera a red robot's parts pass the ball's colour: a part's curved rim, white
    plastic inside its curve, is fitted by a ball-sized circle it fills only a third of (on real
    frames 0.28-0.44; every fully visible ball filled 0.49 or more)."""
    rim = field()
    rim[50:95, 55:105] = MASK["white"]  # the robot's white shell, on the carpet
    disc(rim, 80, 70, 10, MASK["orange"])
    disc(rim, 80, 75, 10, MASK["white"])  # the plastic inside the curve: a crescent is left
    d = pipeline.process(synthetic_yuyv(rim))
    assert d.ball is None
    (candidate,) = d.ball_candidates
    assert candidate.rejected_by == "min_visible" and 0.25 < candidate.visible < 0.4
    shaded = field()
    disc(shaded, 80, 70, 10, MASK["orange"])
    shaded[73:81, 60:100] = 0  # a ball's shaded lower part, which no class holds
    d = pipeline.process(synthetic_yuyv(shaded))
    assert d.ball is not None and d.ball_candidates[0].visible < 0.75


def test_orange_seen_through_a_net_is_one_thing_not_many_small_balls(pipeline):
    image = field()
    image[30:46, 20:140] = MASK["orange"]  # an orange mat behind a goal, on the field's edge
    image[30:46, 24:140:5] = MASK["white"]  # the net's strings, one pixel wide
    image[34:46:5, 20:140] = MASK["white"]
    d = pipeline.process(synthetic_yuyv(image))
    assert d.ball is None
    assert len(d.ball_candidates) == 1 and d.ball_candidates[0].rejected_by == "max_aspect"


def test_with_the_pose_a_ball_of_the_wrong_size_for_its_place_is_refused():
    from hal.robots import RobotState
    from hal.robots.nao import camera_pose
    from vision.ball import expected_radius

    pipeline = Pipeline(CONFIG, SUBSAMPLED, track=False, lut=mask_lut())
    pose = camera_pose(RobotState(head_pitch=0.3))
    image = field()
    # This test's index images are 160 px wide: a ball's radius at (80, 90) in them.
    right = expected_radius(80.0, 90.0, image.shape[1], pose, pipeline.intrinsics, 0.0325)
    disc(image, 80, 90, right, MASK["orange"])
    assert pipeline.process(synthetic_yuyv(image), pose).ball is not None
    huge = field()
    disc(huge, 80, 90, 1.6 * right, MASK["orange"])
    d = pipeline.process(synthetic_yuyv(huge), pose)
    assert d.ball is None and d.ball_candidates[0].rejected_by == "size_tolerance"
    assert pipeline.process(synthetic_yuyv(huge)).ball is not None  # no pose: no size check
    # A blurred ball whose rim fell out of its class looks smaller than it is (real frames of
    # RoboCup 2009: down to 0.55 of the labelled radius), a speck there much smaller still.
    blurred = field()
    disc(blurred, 80, 90, 0.65 * right, MASK["orange"])
    assert pipeline.process(synthetic_yuyv(blurred), pose).ball is not None
    speck = field()
    disc(speck, 80, 90, 0.4 * right, MASK["orange"])
    d = pipeline.process(synthetic_yuyv(speck), pose)
    assert d.ball is None and d.ball_candidates[0].rejected_by == "size_tolerance"
    assert pipeline.process(synthetic_yuyv(speck)).ball is not None


def test_line_points_lie_on_the_lines_below_the_field_edge(pipeline):
    image = field()
    image[80:83, :] = MASK["white"]
    image[5:15, 10:14] = MASK["white"]  # white above the field edge: not a line
    points = pipeline.process(synthetic_yuyv(image)).line_points.points
    assert len(points) > 20
    assert (np.abs(points[:, 1] - 81) <= 1).all()


def test_ground_projection_of_the_image_centre():
    from hal.geometry import CameraPose, Intrinsics

    nao = Intrinsics.nao()
    pose = CameraPose.from_angles((0.0, 0.0, 0.5), 0.0, math.radians(45))
    x, y = ground_position(nao.cx, nao.cy, pose, nao, 0.0)
    assert (x, y) == pytest.approx((0.5, 0.0), abs=1e-9)
    assert ground_position(nao.cx, 0, CameraPose.from_angles((0, 0, 0.5), 0, 0), nao, 0.0) is None


def test_tracker_coasts_through_misses_and_gates_outliers():
    tracker = BallTracker(
        TrackingRules(coast_frames=3, gate=9.21, position_noise=1.0, acceleration_noise=60.0)
    )
    for i in range(10):
        (x, _), predicted = tracker.update((100.0 + 2 * i, 50.0))
        assert not predicted
    (x, _), predicted = tracker.update(None)
    assert predicted and x == pytest.approx(120.0, abs=1.5)
    (x, _), predicted = tracker.update((10.0, 10.0))  # far off: an outlier, not the ball
    assert predicted and x == pytest.approx(122.0, abs=2.0)
    tracker.update(None)
    tracker.update(None)
    assert tracker.update(None) is None  # coasted too long: track dropped
    assert tracker.update((10.0, 10.0)) == ((10.0, 10.0), False)  # a new track


def test_a_stage_needing_what_nobody_provides_is_refused():
    stages = [Stage("a", ("yuyv",), ("index",), dict), Stage("b", ("blobs",), ("ball",), dict)]
    with pytest.raises(VisionError, match="'b' requires blobs, which no earlier stage"):
        check_data_flow(stages, given=("yuyv",))


def test_every_stage_is_timed(pipeline):
    d = pipeline.process(synthetic_yuyv(field()))
    assert [s.name for s in pipeline.stages] == list(d.timings_ms)
    assert all(t >= 0 for t in d.timings_ms.values())


def test_a_kept_index_image_stays_that_frames_after_the_next(pipeline):
    # A caller keeping a frame's detections (a recorder, a viewer, a scorer) keeps its index
    # image: the pipeline's own buffer is overwritten by the next frame.
    first = field()
    disc(first, 80, 70, 6, MASK["orange"])
    kept = pipeline.process(synthetic_yuyv(first), keep_index=True)
    pipeline.process(synthetic_yuyv(field()), keep_index=True)
    assert np.array_equal(kept.index, first)


def test_a_config_without_the_profiles_colours_is_refused():
    config = dataclasses.replace(
        CONFIG, colours=tuple(c for c in CONFIG.colours if c.name != "orange")
    )
    with pytest.raises(VisionError, match="needs colour class 'orange', which the config lacks"):
        Pipeline(config, SUBSAMPLED, lut=mask_lut())


def test_profiles_refuse_unknown_keys_and_wrong_types():
    assert load_profile("nao-soccer").ball.min_area == 8
    with pytest.raises(ConfigError, match="ball: unknown key 'min_size'"):
        parse_profile("[ball]\nmin_size = 3\n", "p.toml")
    with pytest.raises(ConfigError, match=r"goal\.min_run: expected a whole number"):
        parse_profile("[goal]\nmin_run = 'big'\n", "p.toml")
    with pytest.raises(ConfigError, match="unknown profile 'basketball'"):
        load_profile("basketball")
    with pytest.raises(ConfigError, match=r"p\.toml: lines\.colour_min must be at least 1"):
        parse_profile("[lines]\ncolour_min = 0\n", "p.toml")


def test_pipeline_reports_the_track_through_a_missed_frame_and_an_outlier():
    tracking = Pipeline(CONFIG, SUBSAMPLED, track=True, lut=mask_lut())
    here = field()
    disc(here, 80, 70, 6, MASK["orange"])
    for _ in range(5):
        ball = tracking.process(synthetic_yuyv(here)).ball
        assert not ball.tracked and math.dist(ball.centre, (80, 70)) < 1.0
    missed = tracking.process(synthetic_yuyv(field())).ball
    assert missed.tracked and math.dist(missed.centre, (80, 70)) < 1.5
    assert missed.radius == pytest.approx(ball.radius)
    elsewhere = field()
    disc(elsewhere, 20, 110, 6, MASK["orange"])  # a jump no ball makes in two frames
    outlier = tracking.process(synthetic_yuyv(elsewhere)).ball
    assert outlier.tracked and math.dist(outlier.centre, (80, 70)) < 2.0


def test_the_tracker_keeps_up_with_a_walking_camera():
    """The gait shakes the image by about 11 px at up to ~5600 px/s^2: a gate tuned for a
    still camera threw real detections out and reported stale predictions instead."""
    from vision.evaluation.evaluate import evaluate

    tracking = Pipeline(CONFIG, track=True)
    figures = evaluate(tracking, "sim://spl?scenario=walk-to-ball&seed=1", 60).figures()
    assert figures["ball_detection_rate"] == 1.0
    assert figures["ball_false_positives_per_frame"] == 0.0


# --- what real frames of RoboCup 2009 showed (issue 27), as index images -----------------------


def test_a_ball_whose_edge_blurs_into_the_carpet_is_found(pipeline):
    # motion, focus and chroma shared by two pixels blur a real ball's edge over 2 to 4 px
    # into colours no class holds: the ring just outside it sees none of the carpet
    image = field()
    disc(image, 80, 70, 9, 0)
    disc(image, 80, 70, 6, MASK["orange"])
    d = pipeline.process(synthetic_yuyv(image))
    assert d.ball is not None and math.dist(d.ball.centre, (80, 70)) < 1.0
    (found,) = d.ball_candidates
    assert found.background >= 0.3


def test_a_blurred_ball_touching_the_carpet_at_a_pixel_or_two_shows_no_straight_edge(pipeline):
    # Real frames of RoboCup 2009: a ball before a robot, its blurred edge a band no class
    # holds, touched the carpet across it at two pixels of a protrusion, off its circle: its
    # roundness was 0 (balls found on field B 92.1 -> 94.7 %, B with A's classes 89.5 -> 94.7 %)
    image = field()
    disc(image, 80, 70, 8, 0)  # the blurred edge
    disc(image, 80, 70, 6, MASK["orange"])
    image[70, 72:74] = MASK["orange"]  # a pixel's protrusion across it to the carpet
    d = pipeline.process(synthetic_yuyv(image))
    (found,) = d.ball_candidates
    assert d.ball is not None and found.roundness == 1.0


def test_a_ball_whose_lit_top_is_classed_red_is_fitted_by_its_round_edge(pipeline):
    # Real frames of RoboCup 2009: a near ball's lit top, brighter than its class, fell in the
    # robots' red (the ball's reject colour), with specks of orange in it; the circle fitted to
    # the border between the two came out a third too small (balls found on B 94.7 -> 97.4 %,
    # C 91.7 -> 95.8 %). That border lies inside the ball: it is no edge of it.
    clean = field()
    disc(clean, 80, 60, 12, MASK["orange"])
    (whole,) = pipeline.process(synthetic_yuyv(clean)).ball_candidates
    yy = np.mgrid[: clean.shape[0], : clean.shape[1]][0]
    for seed in range(1, 6):
        rng = np.random.default_rng(seed)
        image = clean.copy()
        lit = (image == MASK["orange"]) & (yy < 57 + rng.integers(-1, 2, size=image.shape))
        image[lit] = MASK["red"]
        image[lit & (rng.random(image.shape) < 0.08)] = MASK["orange"]
        d = pipeline.process(synthetic_yuyv(image))
        assert d.ball is not None
        assert math.dist(d.ball.centre, whole.centre) < 0.2
        assert abs(d.ball.radius - whole.radius) < 0.15


def test_a_nearer_speck_does_not_hide_the_ball(pipeline):
    # on real frames a few ball-coloured pixels on a robot's hand, nearer the robot, passed
    # every rule beside the ball itself
    image = field()
    disc(image, 60, 50, 6, MASK["orange"])
    disc(image, 80, 80, 1.8, MASK["orange"])  # a speck nearer the bottom middle
    d = pipeline.process(synthetic_yuyv(image))
    assert sum(c.accepted for c in d.ball_candidates) == 2
    assert math.dist(d.ball.centre, (60, 50)) < 1.0


def test_a_speck_too_small_for_how_near_it_lies_is_not_a_ball(pipeline):
    # On real frames of RoboCup 2009 a red cable's pieces on the near carpet, 2 px across,
    # passed every other rule: a ball that far below the carpet's far edge is near the robot
    # and far bigger (no pose needed: from a camera H above the ground a ball of radius R lies
    # at most (H - R) / R of its radii below the horizon, which lies above that edge).
    image = field()
    image[:20] = MASK["green"]
    image[:5] = 0  # the carpet's far edge at row 5
    disc(image, 80, 110, 1.8, MASK["orange"])
    d = pipeline.process(synthetic_yuyv(image))
    (speck,) = d.ball_candidates
    assert d.ball is None and speck.rejected_by == "max_radii_below_edge"
    assert speck.below_edge > 36
    ball = image.copy()
    disc(ball, 80, 110, 6, MASK["orange"])  # a ball there: 16 of its radii below the edge
    d = pipeline.process(synthetic_yuyv(ball))
    (found,) = d.ball_candidates
    assert d.ball is not None and found.accepted and 14 < found.below_edge < 18
    far = field()
    far[:20] = MASK["green"]
    far[:5] = 0
    disc(far, 80, 40, 1.8, MASK["orange"])  # the same speck far away: a ball's size there
    assert pipeline.process(synthetic_yuyv(far)).ball is not None
    # Where the carpet reaches the image's top row, the horizon may be in view behind a green
    # wall the boundary took for the carpet: the rule cannot tell, and asks nothing.
    walled = np.full_like(image, MASK["green"])
    disc(walled, 80, 110, 1.8, MASK["orange"])
    assert pipeline.process(synthetic_yuyv(walled)).ball is not None


def test_a_ball_before_a_robot_wider_than_the_boundary_bridges_is_on_the_field(pipeline):
    # Real frames of RoboCup 2009: a ball lying before a robot's feet or a laptop on the
    # carpet, which hide the carpet's far edge over their width; the field boundary came down
    # to where they stand, and the ball lay above it (balls found on field C 75.0 -> 79.2 %,
    # B with A's classes 84.2 -> 89.5 %, C with A's 66.7 -> 70.8 %, reading its convex minorant).
    image = field()  # the carpet's far edge at row 20
    image[10:55, 45:115] = 0  # a robot standing on the carpet, 70 px wide...
    image[55:72, 45:115] = MASK["white"]  # ...its white shins and feet down to row 71
    disc(image, 80, 62, 5, MASK["orange"])  # a ball before them
    d = pipeline.process(synthetic_yuyv(image))
    assert d.boundary[80] >= 70  # (the boundary as it is: down to the robot's feet)
    assert d.ball is not None and math.dist(d.ball.centre, (80, 62)) < 1
    assert d.ball_candidates[0].below_edge > 8  # below the carpet's edge beyond the robot


def test_a_ball_at_the_carpets_far_edge_is_judged_by_the_carpet_it_lies_on(pipeline):
    # Real frames of RoboCup 2009: balls lying at the carpet's far edge, before a robot's feet
    # or a person's legs; the rings' upper halves on them, their lower halves partly in the
    # dark band along the edge that no class holds (balls found on field C 79.2 -> 91.7 %,
    # A 92.6 -> 96.3 %): what a ball lies on is the part of the ring below that edge.
    image = field()  # the carpet's far edge at row 20, the wall above it
    image[20:28, 60:101] = 0  # the dark band at the edge, around the ball
    disc(image, 80, 20, 6, MASK["orange"])
    d = pipeline.process(synthetic_yuyv(image))
    (found,) = d.ball_candidates
    assert d.ball is not None and found.accepted and found.background > 0.5


def test_a_whole_ball_against_a_robots_feet_needs_no_carpet_around_it(pipeline):
    # Real frames of RoboCup 2009 (field B): a ball resting against a robot's feet, the dark
    # clutter of its legs and shadow all around it, had 0.07 of its ring on carpet or line. A
    # whole, round disc of a ball's size on the field says it is one by itself
    # (bare_min_radius, bare_min_shape, bare_min_radii_below_edge: balls found on B 97.4 ->
    # 100 %); a speck, a part of a disc, or one at the carpet's far edge is still asked.
    image = field()
    image[50:95, 50:110] = 0  # the robot's feet and shadow, no class
    disc(image, 80, 70, 6, MASK["orange"])
    d = pipeline.process(synthetic_yuyv(image))
    (found,) = d.ball_candidates
    assert found.background < 0.1 and found.accepted and d.ball is not None
    image[50:95, 50:110] = 0
    disc(image, 80, 70, 2, MASK["orange"])  # a speck
    (speck,) = pipeline.process(synthetic_yuyv(image)).ball_candidates
    assert speck.rejected_by == "min_background"
    image[50:95, 50:110] = 0
    disc(image, 80, 70, 6, MASK["orange"])
    image[64:77, 80:87] = 0  # a third of it hidden: not a whole disc
    (part,) = pipeline.process(synthetic_yuyv(image)).ball_candidates
    assert part.rejected_by == "min_background"
    image = field()
    image[20:40, 50:110] = 0  # the clutter at the carpet's far edge, the ball on it
    disc(image, 80, 24, 6, MASK["orange"])
    (at_edge,) = pipeline.process(synthetic_yuyv(image)).ball_candidates
    assert at_edge.rejected_by == "min_background"


def test_a_ball_with_a_hand_of_its_colour_on_it_is_found_a_strip_with_a_round_end_is_not(
    pipeline,
):
    # Real frames of RoboCup 2009 (field C with field A's classes): a sitting person's hand on
    # the ball, classed orange with it, reached 0.3-1.1 radii beyond the ball's circle, over
    # max_overhang. Such a component holds the whole disc and a little more (1.09-1.13 of it:
    # touched_max_visible, 1.25); an orange strip with a round end holds more (balls found on
    # C with A's classes 70.8 -> 79.2 %, with C's carpet read again 83.3 -> 91.7 %).
    image = field()
    disc(image, 80, 70, 6, MASK["orange"])
    disc(image, 88, 66, 2.5, MASK["orange"])  # the hand on its side
    (touched,) = pipeline.process(synthetic_yuyv(image)).ball_candidates
    assert touched.overhang > 1.0 + 0.2 * touched.radius and 1.0 <= touched.visible <= 1.25
    assert touched.accepted and math.dist(touched.centre, (80, 70)) < 1
    for length, height in ((10, 5), (14, 3)):
        image = field()
        disc(image, 80, 70, 6, MASK["orange"])
        image[70 - height // 2 : 70 - height // 2 + height, 80 : 86 + length] = MASK["orange"]
        (strip,) = pipeline.process(synthetic_yuyv(image)).ball_candidates
        assert math.dist(strip.centre, (80, 70)) < 1  # its circle is its round end's...
        assert strip.visible > 1.25 and strip.rejected_by == "max_overhang"  # ...and more


def test_a_ball_beyond_a_laptop_at_the_images_side_edge_is_on_the_field(pipeline):
    # Real frames of RoboCup 2009 (field C): a laptop lying on the carpet out to the image's
    # right edge; the field boundary came down to its foot, 97 rows below the carpet's far
    # edge, and the convex minorant has no carpet beyond it to bridge to: a far ball on the
    # carpet above the laptop was never a candidate. Over such a notch at a side edge the
    # ball's boundary follows on the edge's line where the columns show the carpet near it;
    # where the carpet truly ends there, nothing above that edge is on the field.
    image = field()  # the carpet's far edge at row 20
    image[35:100, 125:160] = 0  # the laptop, out to the right edge
    disc(image, 148, 27, 4, MASK["orange"])  # a far ball on the carpet beyond it
    d = pipeline.process(synthetic_yuyv(image))
    assert d.boundary[150] >= 99  # (the boundary itself: down to the laptop's foot)
    assert d.ball is not None and math.dist(d.ball.centre, (148, 27)) < 1
    image[20:35, 125:160] = 0  # no carpet above it: the carpet ends there
    disc(image, 148, 27, 4, MASK["orange"])  # something orange beyond its edge
    d = pipeline.process(synthetic_yuyv(image))
    assert d.ball is None and not d.ball_candidates


def test_the_field_boundarys_convex_minorant_bridges_notches_and_follows_the_edge():
    row = np.full(160, 40.0, dtype=np.float32)
    row[60:100] = 90  # a notch down to someone's feet
    hull = convex_boundary(row, 120)
    assert np.allclose(hull, 40.0)
    slanted = (30 + np.arange(160) / 8).astype(np.float32)  # an edge seen at an angle...
    notched = slanted.copy()
    notched[60:100] = 90  # ...and the notch in it
    assert np.allclose(convex_boundary(notched, 120), slanted, atol=0.01)
    # a corner of the carpet seen from on it points up: the hull keeps it; columns without
    # carpet (the index image's height) neither bound it nor are bounded
    corner = (40 + np.abs(np.arange(160) - 80) / 2).astype(np.float32)
    corner[:20] = 120
    hull = convex_boundary(corner, 120)
    assert np.allclose(hull[20:], corner[20:], atol=0.01) and (hull[:20] == 120).all()
    # into a caller's buffers, the same; buffers of another width are refused, not overrun
    out, scratch = np.empty(160, np.float32), np.empty((2, 161))
    assert convex_boundary(corner, 120, out=out, hull=scratch) is out
    assert np.array_equal(out, hull)
    with pytest.raises(ValueError, match="buffers for a boundary of 160 columns"):
        convex_boundary(corner, 120, out=np.empty(120, np.float32), hull=scratch)


def _hsv_frame(h=240, w=320) -> np.ndarray:
    """A teal-cast field in RGB: the carpet from row 40 down, a dark hall above it."""
    rgb = np.empty((h, w, 3), dtype=np.uint8)
    rgb[:] = _rgb(200, 0.2, 0.25)
    rgb[40:] = _rgb(175, 0.5, 0.45)
    return rgb


def _rgb(hue: float, s: float, v: float) -> tuple[int, ...]:
    return tuple(round(255 * c) for c in colorsys.hsv_to_rgb((hue % 360) / 360, s, v))


def test_a_red_robot_part_of_the_balls_class_but_not_its_hue_is_not_a_ball():
    # On real frames of RoboCup 2009 the clicked ball class reached from 21 down to -55
    # degrees of hue (a small ball's shaded half and blurred rim, seen through a teal cast),
    # and red robot parts, pads and knees against white shells, lay in it at -25 to -50:
    # ball-sized, round, on carpet and white, they passed every other rule. A ball, however
    # small, shows its own hue on its lit part: there at least a quarter of its pixels lie
    # within 38 degrees of the class's upper bound; those parts had none.
    config = dataclasses.replace(
        CONFIG,
        colours=tuple(
            {
                "orange": dataclasses.replace(
                    c, hue=(305, 21), saturation=(37, 147), value=(69, 137)
                ),
                "green": dataclasses.replace(
                    c, hue=(150, 200), saturation=(60, 255), value=(40, 255)
                ),
                "white": dataclasses.replace(c, hue=(0, 359), saturation=(0, 50), value=(150, 255)),
            }.get(c.name, c)
            for c in CONFIG.colours
        ),
    )
    rgb = _hsv_frame()
    disc(rgb, 100, 150, 8, _rgb(-35, 0.35, 0.35))  # the ball: its shaded lower half...
    disc(rgb[:150], 100, 146, 8, _rgb(5, 0.45, 0.45))  # ...its lit top (the rows above 150)
    disc(rgb, 240, 120, 3, _rgb(-35, 0.35, 0.35))  # a far ball, only its top lit
    disc(rgb[:119], 240, 119, 3, _rgb(5, 0.45, 0.45))
    rgb[150:200, 160:200] = _rgb(190, 0.1, 0.8)  # a robot's white shell, on the carpet...
    disc(rgb, 180, 205, 6, _rgb(-38, 0.45, 0.4))  # ...and its red knee pad below it
    yuyv = rgb_to_yuyv(rgb)
    d = Pipeline(config, track=False).process(yuyv)
    by_place = {round(c.centre[0] / 20): c for c in d.ball_candidates}
    ball, far, pad = by_place[5], by_place[12], by_place[9]
    assert ball.accepted and ball.core > 0.4
    assert far.accepted and far.core >= 0.25
    assert pad.rejected_by == "min_core" and pad.core < 0.1
    assert d.ball is not None and math.dist(d.ball.centre, ball.centre) < 1
    # Without the rule the pad passes every other one, and, nearer the robot, is the ball.
    packaged = load_profile("nao-soccer")
    off = dataclasses.replace(packaged, ball=dataclasses.replace(packaged.ball, core_hue_span=0))
    d = Pipeline(config, off, track=False).process(yuyv)
    assert [c.accepted for c in d.ball_candidates].count(True) == 3
    assert math.dist(d.ball.centre, pad.centre) < 1
    # The rule reads the frame's own bytes: a frame that is not the index image's is refused.
    detector = BallDetector(
        packaged.ball, MASK["orange"], MASK["green"], 0, MASK["green"], (305, 21)
    )
    index = np.zeros((240, 320), dtype=np.uint8)
    with pytest.raises(ValueError, match="not the frame of an index image"):
        detector.find(index, np.zeros(320, np.float32), yuyv=yuyv[:, :320])


def test_a_slow_first_frame_says_once_that_the_kernels_are_compiling(monkeypatch, caplog):
    """On a fresh install numba builds the kernels at their first call, some 20 s of the first
    frames: the pipeline says so once, while it waits, and stops watching once frames run fast."""
    import time

    import vision.pipeline as module

    real = module.run_stages

    def slow(stages, data):  # a first frame, as a cold cache makes it
        time.sleep(0.3)
        return real(stages, data)

    pipeline = Pipeline(CONFIG, SUBSAMPLED, track=False, lut=mask_lut())
    monkeypatch.setattr(module, "COMPILE_NOTICE_S", 0.1)
    monkeypatch.setattr(module, "run_stages", slow)
    monkeypatch.setattr(module, "_said_compiling", module.threading.Event())
    frame = synthetic_yuyv(field())
    with caplog.at_level("WARNING", logger="vision"):
        pipeline.process(frame)
        pipeline.process(frame)
    said = [r.getMessage() for r in caplog.records if "compiling" in r.getMessage()]
    assert len(said) == 1 and "once per install" in said[0]
    monkeypatch.setattr(module, "run_stages", real)
    for _ in range(30):
        pipeline.process(frame)
    assert not pipeline._compiling  # watched no longer: no timer a frame
