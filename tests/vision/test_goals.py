"""Goal posts and goals (vision.goals): the post rules on hand-built index images, and the
goal's place on the field from simulated frames with the camera's pose."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import hal
from hal.geometry import CameraPose
from hal.sim.scene import SplField, goal_posts
from tests.vision.test_detection import (
    CONFIG,
    MASK,
    SUBSAMPLED,
    disc,
    field,
    mask_lut,
    synthetic_yuyv,
)
from vision.goals import POST_RULES, _median_floor, longest_runs, side_colour, surround
from vision.index_image import as_words
from vision.pipeline import Pipeline

YELLOW, SKY, GREEN, WHITE = MASK["yellow"], MASK["sky_blue"], MASK["green"], MASK["white"]


@pytest.fixture(scope="module")
def pipeline():
    return Pipeline(CONFIG, SUBSAMPLED, track=False, lut=mask_lut())


def candidates(pipeline, image, colour):
    d = pipeline.process(synthetic_yuyv(image))
    return d, [c for c in d.post_candidates if c.colour == colour]


def goal_posts_of(image):
    """A field whose carpet edge is at row 20 with a yellow goal: posts at columns 40-45 and
    110-115 from row 5 to their bases on the carpet at row 59."""
    image[5:60, 40:46] = YELLOW
    image[5:60, 110:116] = YELLOW
    return image


def plain_longest_runs(index, colour, max_gap):
    """Column by column, the longest run of ``colour`` (gaps of up to ``max_gap`` bridged, the
    first of two as long): the plain reading of what ``longest_runs`` computes."""
    tops, bottoms = [], []
    for column in index.T:
        rows = np.flatnonzero(column & colour)
        best = None
        if rows.size:
            breaks = np.flatnonzero(np.diff(rows) > max_gap + 1)
            for first, last in zip(np.r_[0, breaks + 1], np.r_[breaks, rows.size - 1], strict=True):
                if best is None or rows[last] - rows[first] > best[1] - best[0]:
                    best = (rows[first], rows[last])
        tops.append(-1 if best is None else best[0])
        bottoms.append(-1 if best is None else best[1])
    return tops, bottoms


@pytest.mark.parametrize("width", [160, 77, 8, 3])
def test_longest_runs_are_each_columns_longest_run_at_any_width_and_layout(width):
    # Sparse pixels of the colour (as a goal colour is, even scattered by a tinted camera),
    # other classes' bits among them, some columns dense; a width that is no whole number of
    # 8-pixel words and a view of a wider image (not contiguous) take the padded path.
    rng = np.random.default_rng(width)
    for density in (0.02, 0.3, 0.9):
        wide = np.where(rng.random((90, width + 5)) < density, YELLOW, 0).astype(np.uint8)
        wide |= np.where(rng.random(wide.shape) < 0.3, GREEN, 0).astype(np.uint8)
        for index in (np.ascontiguousarray(wide[:, :width]), wide[:, 5:]):
            for max_gap in (0, 2):
                runs = np.empty((2, 5, width), np.int32)
                colours = np.array([YELLOW, GREEN])  # (each colour's runs in one pass)
                longest_runs(*as_words(index), width, colours, max_gap, runs)
                for c, colour in enumerate(colours):
                    expected = plain_longest_runs(index, colour, max_gap)
                    assert (runs[c, 0].tolist(), runs[c, 1].tolist()) == expected


def plain_surround(index, x0, x1, top, base, colour, bar_side):
    """The share of ``colour`` around a candidate's box, pixel by pixel, as ``surround``
    defines it: three widths to either side, half its height above and below, the box left
    out, and on ``bar_side`` the rows within its width (at least 2) of its top."""
    h, w = index.shape
    width, height = x1 - x0 + 1, base - top + 1
    rows = range(max(top - height // 2, 0), min(base + height // 2, h - 1) + 1)
    columns = range(max(x0 - 3 * width, 0), min(x1 + 3 * width, w - 1) + 1)
    near = max(width, 2)
    held = total = 0
    for y in rows:
        for c in columns:
            own = top <= y <= base and x0 <= c <= x1
            bar = bar_side and abs(y - top) <= near and (c < x0 if bar_side < 0 else c > x1)
            if not (own or bar):
                total += 1
                held += bool(index[y, c] & colour)
    return held / total if total else 1.0


def plain_side_colour(index, x0, x1, top, base, colour):
    """The share of ``colour`` in the strips as wide as columns ``x0..x1`` beside them."""
    w = index.shape[1]
    width = x1 - x0 + 1
    strips = index[
        top : base + 1,
        list(range(max(x0 - width, 0), x0)) + list(range(x1 + 1, min(x1 + width, w - 1) + 1)),
    ]
    return float(np.mean(strips & colour != 0)) if strips.size else 0.0


@pytest.mark.parametrize("width", [160, 77, 8, 3])
def test_the_colour_about_a_candidate_counted_by_words_is_what_its_pixels_hold(width):
    # surround and side_colour count eight pixels at a time: boxes that start and end inside
    # a word, at the image's edges, one column wide or as wide as the image, on images whose
    # width is no whole number of words, against the pixel by pixel reading.
    rng = np.random.default_rng(width)
    index = np.where(rng.random((60, width)) < 0.3, YELLOW, 0).astype(np.uint8)
    index |= np.where(rng.random(index.shape) < 0.4, GREEN | SKY, 0).astype(np.uint8)
    words = as_words(index)[1]
    for _ in range(300):
        x0 = int(rng.integers(0, width))
        x1 = int(rng.integers(x0, min(width, x0 + 20)))
        top = int(rng.integers(0, 60))
        base = int(rng.integers(top, 60))
        for colour in (YELLOW, GREEN | YELLOW):
            for side in (-1, 0, 1):
                expected = plain_surround(index, x0, x1, top, base, colour, side)
                found = surround(words, width, x0, x1, top, base, colour, side)
                assert found == pytest.approx(expected)
            expected = plain_side_colour(index, x0, x1, top, base, colour)
            assert side_colour(words, width, colour, x0, x1, top, base) == pytest.approx(expected)


def test_a_groups_base_is_the_median_of_its_column_ends_rounded_down():
    # The median measure_groups takes without allocating, against numpy's, at odd and even
    # counts (an even count's two middle ends may be an odd number apart) and out of order.
    rng = np.random.default_rng(3)
    buffer = np.empty(64, dtype=np.int64)
    for n in (1, 2, 3, 4, 7, 10, 41, 64):
        ends = rng.integers(0, 240, size=n + 6).astype(np.int32)
        assert _median_floor(ends, 3, 3 + n, buffer) == int(np.median(ends[3 : 3 + n]))


def test_a_post_rises_above_the_carpet_edge_and_stands_on_the_carpet(pipeline):
    image = field()
    image[5:60, 40:46] = YELLOW
    _, found = candidates(pipeline, image, "yellow")
    (post,) = found
    assert post.accepted and (post.x0, post.x1, post.top, post.base) == (40, 45, 5, 59)
    assert post.rise == 15 and post.sink == 39 and post.carpet == 1.0


def test_bluish_paint_on_the_carpet_is_no_post_however_tall_it_looks(pipeline):
    image = field()
    image[30:33, 10:150] = SKY  # a far line seen at a grazing angle, across the frame
    image[40:70, 70:73] = SKY  # a line running away from the robot: tall and thin
    d, found = candidates(pipeline, image, "sky_blue")
    assert d.goals == ()
    assert {c.rejected_by for c in found} == {"min_rise"}
    assert all(c.rise < 0 for c in found)  # both lie below the carpet's far edge


def test_what_the_shape_rules_reject_is_not_looked_at_for_colour(pipeline):
    # (--why shows nothing there) but a tall thin piece that something in front may have
    # split from a post is, where it touches another such piece: join_occluded may join them
    # into one. A piece alone is not (the stands seen through a teal cast are full of them:
    # measuring each cost the goal stage 0.01 ms a frame on real frames of RoboCup 2009).
    image = field()
    image[40:46, 20:22] = SKY  # a speck of bluish paint, short and thin
    image[40:70, 70:73] = SKY  # a line running away from the robot: tall and thin
    _, found = candidates(pipeline, image, "sky_blue")
    speck, piece = sorted(found, key=lambda c: c.height)
    assert speck.rejected_by == piece.rejected_by == "min_rise"
    assert (speck.carpet, speck.colour_fill, speck.side_colour) == (None, None, None)
    assert (piece.carpet, piece.colour_fill, piece.side_colour) == (None, None, None)
    image[41:56, 73:75] = SKY  # another piece beside it, ending higher, its top a row lower
    _, found = candidates(pipeline, image, "sky_blue")
    pieces = [c for c in found if c.x0 >= 70]
    assert len(pieces) == 2 and all(c.rejected_by == "min_rise" for c in pieces)
    assert all(None not in (c.carpet, c.colour_fill, c.side_colour) for c in pieces)


def test_paint_at_the_top_edge_of_a_frame_full_of_carpet_is_no_post(pipeline):
    image = np.full((120, 160), GREEN, dtype=np.uint8)
    image[0:6, 50:60] = SKY
    d, (found,) = candidates(pipeline, image, "sky_blue")
    assert d.goals == () and found.rejected_by == "min_rise"
    image[:] = GREEN
    image[0:40, 50:56] = SKY  # tall and thin: a post seen from close by, its top cut
    d, (found,) = candidates(pipeline, image, "sky_blue")
    assert found.accepted and found.cut_by_top


def test_a_poster_on_the_wall_behind_the_goal_does_not_stand_on_the_carpet(pipeline):
    image = field()
    image[:30] = 0  # a taller wall, so the poster is as tall as a post far away
    image[26:30] = WHITE  # the wall's lower part passes for white
    image[2:25, 100:104] = YELLOW
    d, (found,) = candidates(pipeline, image, "yellow")
    assert d.goals == () and found.rejected_by == "min_carpet" and found.sink < 0


def test_a_shaded_line_classed_yellow_is_no_post(pipeline):
    image = field()
    image[70:76, 20:140] = WHITE
    image[70:76, 60:90] = YELLOW  # its shaded stretch
    d, (found,) = candidates(pipeline, image, "yellow")
    assert d.goals == () and found.rejected_by == "min_rise"


def test_a_post_keeps_its_colour_along_its_height(pipeline):
    image = field()
    image[5:60, 40:46] = YELLOW
    image[5:20, 41:46] = 0  # the top quarter mostly something else: a yellow thing's corner
    _, (found,) = candidates(pipeline, image, "yellow")
    assert found.rejected_by == "min_colour" and found.colour_fill < 0.45


def test_a_patch_of_the_colour_that_goes_on_sideways_is_no_post(pipeline):
    """On a tinted camera a leg in jeans standing on the carpet is sky-blue here and there: its
    column runs make a post-shaped candidate inside a patch of the colour wider than it (real
    frames: 0.17-0.69 of the strips beside held the colour, above 0.5 rejected; posts mostly
    0.02-0.18). A post
    stands apart from what is behind it, even in front of a speckled wall."""
    rng = np.random.default_rng(3)
    leg = field()
    speckle = rng.random((50, 30)) < 0.6
    leg[10:60, 60:90][speckle] = SKY  # the jeans: specks of the colour over the whole leg
    leg[10:60, 70:75] = SKY  # ...and a column of it, as tall and thin as a post
    _, found = candidates(pipeline, leg, "sky_blue")
    # (the column and the specks that happen to line up beside it, grouped as one)
    solid = [c for c in found if c.x0 <= 70 and c.x1 >= 74]
    assert solid and solid[0].rejected_by == "max_side_colour" and solid[0].side_colour > 0.5
    assert not any(c.accepted for c in found)
    post = field()
    post[0:20][rng.random((20, 160)) < 0.1] = SKY  # the stands behind, a few specks of it
    post[5:60, 40:46] = SKY
    _, found = candidates(pipeline, post, "sky_blue")
    (accepted,) = [c for c in found if c.accepted]
    assert (accepted.x0, accepted.x1) == (40, 45) and accepted.side_colour < 0.2


def test_two_posts_joined_by_a_crossbar_make_a_goal_at_their_bases_midpoint(pipeline):
    image = goal_posts_of(field())
    image[5:9, 46:110] = YELLOW  # the crossbar
    d = pipeline.process(synthetic_yuyv(image))
    (goal,) = d.goals
    assert len(goal.posts) == 2 and goal.centre == pytest.approx((77.5, 59.0))
    assert goal.posts[0].crossbar == 1 and goal.posts[1].crossbar == -1


def test_two_posts_whose_tops_are_in_view_without_a_crossbar_are_not_one_goal(pipeline):
    d = pipeline.process(synthetic_yuyv(goal_posts_of(field())))
    (goal,) = d.goals
    assert len(goal.posts) == 1  # the better post alone


def test_posts_cut_by_the_frame_need_no_crossbar_but_the_right_separation(pipeline):
    image = goal_posts_of(field())
    image[0:5, 40:46] = YELLOW
    image[0:5, 110:116] = YELLOW
    (goal,) = pipeline.process(synthetic_yuyv(image)).goals
    assert len(goal.posts) == 2
    # Posts 6 px wide only 20 px apart are no goal of 1.5 m between 0.1 m posts.
    near = field()
    near[0:60, 40:46] = YELLOW
    near[0:60, 66:72] = YELLOW
    (goal,) = pipeline.process(synthetic_yuyv(near)).goals
    assert len(goal.posts) == 1


def test_the_lower_ends_of_a_far_goals_posts_are_a_goal_only_as_a_pair(pipeline):
    # A robot looking down at the carpet, which fills the frame to its top row: of a far goal
    # only the feet of its posts show, 8 rows under the top edge, too few to be sure of alone
    # (min_cut_height). With the pose they stand 1.4 m apart and are as wide as posts there,
    # 4 m away: together they are the goal; one alone is nothing.
    image = np.full((120, 160), GREEN, dtype=np.uint8)
    image[0:8, 40:44] = YELLOW
    image[0:8, 100:104] = YELLOW
    pose = CameraPose.from_angles((0.0, 0.0, 0.5), 0.0, 0.4)
    d = pipeline.process(synthetic_yuyv(image), pose)
    assert all(c.rejected_by == "min_rise" and c.paired_only for c in d.post_candidates)
    (goal,) = d.goals
    assert [post.base for post in goal.posts] == [(41.5, 7.0), (101.5, 7.0)]
    image[0:8, 100:104] = GREEN
    assert pipeline.process(synthetic_yuyv(image), pose).goals == ()


def test_of_the_pairs_that_fit_the_goal_is_the_one_whose_bases_are_level(pipeline):
    # Three posts, cut by the top edge (no crossbar to ask for), every two a goal's width
    # apart for their widths: the two whose feet stand on the same row are the goal (a third
    # post of the colour is the other goal's, or a robot's leg).
    image = field()
    image[0:60, 10:16] = YELLOW
    image[0:60, 80:86] = YELLOW
    image[0:52, 150:156] = YELLOW
    (goal,) = pipeline.process(synthetic_yuyv(image)).goals
    assert [post.base for post in goal.posts] == [(12.5, 59.0), (82.5, 59.0)]


def test_every_rule_a_candidate_can_fail_is_a_key_of_the_packaged_profile():
    """``rejected_by`` names the profile key to look at (and to tune)."""
    import tomllib
    from importlib import resources

    text = resources.files("vision").joinpath("data/profiles/nao-soccer.toml").read_text()
    assert set(POST_RULES) <= set(tomllib.loads(text)["goal"])


def test_rays_meet_a_plane_above_the_camera_going_up_and_never_behind_it():
    """The crossbar's plane lies above a NAO's camera: ground_intersections refuses it,
    plane_intersections finds it ahead and refuses the rays that meet it only behind."""
    from hal.geometry import CameraPose, Intrinsics, ground_intersections, plane_intersections

    nao = Intrinsics.nao()
    up = CameraPose.from_angles((0.0, 0.0, 0.5), 0.0, math.radians(-45))  # looking 45 deg up
    centre = np.array([[nao.cx, nao.cy]])
    points, hit = plane_intersections(up, centre, nao, 0.8)
    assert hit.all() and points[0] == pytest.approx((0.3, 0.0), abs=1e-9)
    assert not ground_intersections(up, centre, nao, 0.8)[1].any()
    down = CameraPose.from_angles((0.0, 0.0, 0.5), 0.0, math.radians(45))
    assert not plane_intersections(down, centre, nao, 0.8)[1].any()  # behind the camera
    points, hit = plane_intersections(down, centre, nao, 0.0)
    assert hit.all() and points[0] == pytest.approx(ground_intersections(down, centre, nao)[0][0])


def _true_centre(colour: str) -> tuple[float, float]:
    posts = [(x, y) for c, _, x, y in goal_posts(SplField()) if c == colour]
    return (sum(p[0] for p in posts) / 2, sum(p[1] for p in posts) / 2)


def simulated(scenario: str, frames: int):
    """Each of a scenario's first ``frames`` frames (seed 1, the packaged config) with what the
    pipeline found in it, given the camera's pose."""
    pipeline = Pipeline(CONFIG, track=False)
    with hal.open_camera(f"sim://spl?scenario={scenario}&seed=1") as camera:
        camera.apply(CONFIG.camera)
        for _ in range(frames):
            frame = camera.capture()
            yield frame, pipeline.process(frame.yuyv, frame.truth.camera_pose)


def test_the_goal_is_placed_on_the_field_from_both_posts_or_one_post_and_its_crossbar():
    """goal-view: the head turns from one post in view to both; the pipeline has the pose."""
    centre = _true_centre("yellow")
    by_posts = {1: [], 2: []}
    for frame, found in simulated("goal-view", 90):
        pose = frame.truth.camera_pose
        for goal in found.goals:
            if goal.position_m is None:
                continue
            error = math.dist(goal.position_m, centre)
            bearing = math.atan2(centre[1] - pose.position[1], centre[0] - pose.position[0])
            bearing_error = (goal.bearing_rad - (bearing - pose.angles[0]) + math.pi) % (
                2 * math.pi
            ) - math.pi
            by_posts[len(goal.posts)].append((error, abs(bearing_error)))
    assert len(by_posts[2]) >= 40 and len(by_posts[1]) >= 5
    for n, tolerance_m in ((2, 0.05), (1, 0.25)):
        errors = np.array(by_posts[n])
        assert np.median(errors[:, 0]) < tolerance_m, n
        assert np.median(errors[:, 1]) < math.radians(3.0), n


def test_with_the_pose_a_post_must_be_as_wide_as_a_post_where_it_stands(pipeline):
    # One 6-pixel column of yellow standing on the carpet. Seen from 0.5 m up and tilted down
    # 0.2 rad, its base is 2.5 m away, where a post is 7 index pixels wide: a post. Tilted
    # down 0.05 rad, the same base is 11 m away, where a post is under 2 pixels: too wide.
    image = field()
    image[5:60, 40:46] = YELLOW
    found = {}
    for pitch in (0.2, 0.05):
        pose = CameraPose.from_angles((0.0, 0.0, 0.5), 0.0, pitch)
        (found[pitch],) = pipeline.process(synthetic_yuyv(image), pose).post_candidates
    near, far = found[0.2], found[0.05]
    assert near.accepted and near.expected_width == pytest.approx(7.0, abs=0.1)
    assert near.ground_m == pytest.approx((2.53, 0.53), abs=0.01)
    assert far.rejected_by == "width_tolerance" and far.expected_width < 2.0
    assert far.ground_m[0] > 10.0
    # a profile may ask for no tolerance at all (every number >= 0 is one): no width passes
    exact = dataclasses.replace(
        SUBSAMPLED, goal=dataclasses.replace(SUBSAMPLED.goal, width_tolerance=0.0)
    )
    strict = Pipeline(CONFIG, exact, track=False, lut=mask_lut())
    pose = CameraPose.from_angles((0.0, 0.0, 0.5), 0.0, 0.2)
    (near,) = strict.process(synthetic_yuyv(image), pose).post_candidates
    assert near.rejected_by == "width_tolerance"


def test_a_post_the_side_edge_cuts_may_be_narrower_than_a_post_there_never_wider(pipeline):
    """The image's side edge cutting a post, it shows less of its width: a post 3 columns
    wide at the left edge where a post is 7 stands, its top cut by the top edge too. Something
    wider than a post where it stands is no post for being cut: in the simulator's ``no-ball``
    a yellow poster on the wall, cut by the image's top and left edges and 107 columns wide,
    stood on its faded foot down the curtains to the carpet, and with nothing asked of its
    width it was a goal."""
    pose = CameraPose.from_angles((0.0, 0.0, 0.5), 0.0, 0.2)  # a post 7 px wide at the base
    found = {}
    for width in (3, 30):
        image = field()
        image[0:60, 0:width] = YELLOW
        (found[width],) = pipeline.process(synthetic_yuyv(image), pose).post_candidates
    narrow, wide = found[3], found[30]
    assert narrow.accepted and narrow.expected_width == pytest.approx(7.0, abs=0.5)
    assert wide.rejected_by == "width_tolerance"


# --- what real frames of RoboCup 2009 showed (issue 27), as index images -----------------------


def test_a_post_slanted_by_a_rolled_camera_keeps_its_colour(pipeline):
    image = field()
    for row in range(5, 60):  # 6 px wide, leaning 8 columns over its height
        x = 40 + (row - 5) * 8 // 55
        image[row, x : x + 6] = YELLOW
    _, found = candidates(pipeline, image, "yellow")
    post = max(found, key=lambda c: c.height)
    assert post.accepted, post
    assert post.colour_fill >= 0.9


def test_a_post_slanting_past_its_columns_holds_its_rows_beside_them(pipeline):
    # On real frames of RoboCup 2009 a rolled camera's post, cut by the top edge, wavered
    # across its columns: those of its upper half ended too high to group with the rest, and
    # in the group's columns its upper quarters held 2 of 6-8 px (min_colour)
    image = field()
    image[0:21, 40:46] = YELLOW
    image[21:60, 44:50] = YELLOW
    _, found = candidates(pipeline, image, "yellow")
    post = max(found, key=lambda c: c.height)
    assert (post.x0, post.x1, post.top, post.base) == (44, 49, 0, 59)
    assert post.accepted and post.colour_fill == 1.0, post


def test_a_far_posts_blurred_foot_may_end_just_above_the_carpets_edge(pipeline):
    image = np.full((120, 160), GREEN, dtype=np.uint8)
    image[:41] = 0  # the hall and the dark far carpet behind the goal line, to row 40
    image[5:41, 60:64] = YELLOW  # a far goal whose posts' feet blur down to the carpet's edge
    image[5:41, 106:110] = YELLOW
    image[5:7, 60:110] = YELLOW
    d, found = candidates(pipeline, image, "yellow")
    posts = [c for c in found if c.height > 10]
    assert len(posts) == 2 and all(c.accepted and c.sink == -1 for c in posts), posts
    assert [g.colour for g in d.goals] == ["yellow"] and len(d.goals[0].posts) == 2


def test_columns_thinner_or_shorter_than_a_far_post_are_not_posts(pipeline):
    image = field()
    image[8:40, 30:32] = SKY  # two columns wide: a cable, a seam of jeans
    image[10:22, 90:96] = SKY  # 12 rows: shorter than a post 10 m away
    d, found = candidates(pipeline, image, "sky_blue")
    assert d.goals == ()
    assert sorted(c.rejected_by for c in found) == ["min_height", "min_width"]


def test_a_bluish_line_along_the_top_of_the_frame_is_no_post(pipeline):
    # centre-circle's lines 4 m and more away, classed sky-blue at the frame's top edge above
    # a band no class holds: the carpet far below a group the top edge cuts is not its foot
    image = field()
    image[0:10, 100:106] = SKY
    image[10:20, 100:106] = 0
    d, found = candidates(pipeline, image, "sky_blue")
    assert d.goals == ()
    assert [c.rejected_by for c in found] == ["min_carpet"]


def test_a_near_posts_foot_behind_the_ball_and_its_shadow_stands_on_the_carpet(pipeline):
    # On real frames of RoboCup 2009 a ball kicked at a post lay before its foot, the post cut
    # by the frame's top edge: below its columns, its own dark foot, the ball, the ball's
    # shadow, then the carpet (carpet found under 2 or 3 of its 6-9 columns before)
    image = field()
    image[0:50, 60:66] = YELLOW
    image[50:60, 60:66] = 0  # the post's shadow at its foot, darker than any class
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.accepted and post.carpet == 1.0 and post.cut_by_top
    disc(image, 63, 57, 5, MASK["orange"])  # the ball before its foot, wider than the post
    image[62:65, 58:69] = 0  # and the ball's own shadow
    _, found = candidates(pipeline, image, "yellow")
    (post,) = (c for c in found if c.height > 10)
    assert post.accepted and post.carpet == 1.0, post


def test_centre_circle_shows_no_goal():
    # the frames where a post that counts only as one of a pair, the lower end of a far
    # yellow goal's, was reported alone (frames 5 and 22; a far bluish line along the top
    # standing on carpet, seed 2's, is test_a_bluish_line_along_the_top_of_the_frame_is_no_post)
    for frame, found in simulated("centre-circle", 25):
        assert found.goals == (), frame.sequence


def close_post(image):
    """A post close by, crossing the frame from its top edge to the lens's dark last rows (no
    class), the carpet on both sides of its lower end."""
    image[0:118, 60:80] = YELLOW
    image[118:] = 0
    return image


def test_a_post_whose_foot_is_below_the_image_stands_on_the_carpet_beside_it(pipeline):
    # On real frames of RoboCup 2009 a robot at its own goal's post saw the post cross the
    # whole frame, its foot below the image: no carpet below its columns, but beside them
    d, (post,) = candidates(pipeline, close_post(field()), "yellow")
    assert post.accepted and post.foot_below and post.cut_by_top and post.carpet == 1.0
    assert [len(g.posts) for g in d.goals] == [1]


def test_a_patch_to_the_bottom_edge_without_carpet_beside_it_is_no_post(pipeline):
    # Something other than carpet on one side of its lower end (a robot's or a person's legs
    # before it): nothing says it stands on the carpet
    image = close_post(field())
    image[80:, 40:60] = 0
    d, (post,) = candidates(pipeline, image, "yellow")
    assert post.foot_below and post.rejected_by == "min_carpet" and d.goals == ()
    # nor does a side edge that cuts it, leaving nothing of the carpet on that side in view
    image = close_post(field())
    image[:, 80:] = YELLOW
    image[118:] = 0
    d, (post,) = candidates(pipeline, image, "yellow")
    assert post.foot_below and post.rejected_by == "min_carpet" and d.goals == ()


def test_at_post_sees_the_post_crossing_the_frame_and_claims_no_place_for_it():
    # the simulator's scene of the real frame above (a goalie beside its own post): the post
    # was seen in none of the 60 frames before the carpet beside a post whose foot is below
    # the image counted. With the camera's pose, neither of its ends is in view to place it by.
    seen = 0
    for frame, found in simulated("at-post", 60):
        true_columns = [
            (p.base_px[0] / 2, p.radius_px / 2)
            for p in frame.truth.posts
            if p.goal == "yellow" and p.base_px is not None
        ]
        for goal in found.goals:
            assert goal.colour == "yellow" and goal.position_m is None, goal
            ((x, _),) = (post.base for post in goal.posts)
            assert any(abs(x - u) <= 3 + r for u, r in true_columns), (x, true_columns)
            seen += 1
    assert seen >= 57, seen


def test_ball_at_post_sees_the_post_whose_foot_the_ball_hides():
    # the simulator's scene of the real frames of the test above: the goal was seen in 50 of 60
    # frames before the search for the carpet below a post looked past the ball and a near
    # post's dark foot, in all 60 after
    seen = sum(
        any(g.colour == "yellow" for g in found.goals) for _, found in simulated("ball-at-post", 60)
    )
    assert seen >= 58, seen


def test_ball_at_post_with_a_handler_sees_the_cut_post_behind_them_only_without_the_pose():
    """The simulator's scene of field B's cut post behind something: ``crowd=2``'s handler
    crouches before the yellow goal's left post, whose top the frame's top edge cuts, at
    320x240. Without the pose (as the real frames) the post above them is a post; with it,
    nothing places such a post on the ground for the pose to check, and it is none."""
    pipeline = Pipeline(CONFIG, track=False)
    uri = "sim://spl?scenario=ball-at-post&seed=1&crowd=2&width=320&height=240"
    seen = {True: 0, False: 0}
    with hal.open_camera(uri) as camera:
        camera.apply(CONFIG.camera)
        for i in range(30):
            frame = camera.capture()
            if i < 20:  # (the third stand of the robot's is the one behind the handler)
                continue
            for with_pose in (True, False):
                found = pipeline.process(frame.yuyv, frame.truth.camera_pose if with_pose else None)
                seen[with_pose] += any(
                    c.accepted and c.behind and c.cut_by_top for c in found.post_candidates
                )
    assert seen[False] >= 2 and seen[True] == 0, seen


def test_a_robot_in_front_of_a_posts_lower_part_leaves_one_post(pipeline):
    """Real frames and ``crowd=1``: a robot standing before a post hides its lower left part,
    so those columns end high and group apart from the strip that reaches the foot."""
    image = field()
    image[5:60, 40:46] = YELLOW
    image[30:60, 40:44] = 0  # the robot in front, from row 30 down, over four of six columns
    _, found = candidates(pipeline, image, "yellow")
    (post,) = found
    assert post.occluded and post.accepted
    assert (post.x0, post.x1, post.top, post.base) == (40, 45, 5, 59)


def test_a_post_blurred_into_thin_pieces_something_in_front_split_is_all_of_them(pipeline):
    # On real frames of RoboCup 2009 a far post behind a robot showed as columns of 1-2 px of
    # its colour, each ending at another row: joined, they are the post (none alone is wide
    # enough to keep the others as its soft edge)
    image = field()
    image[5:31, 40:42] = YELLOW
    image[5:51, 42:44] = YELLOW  # the piece that reaches the carpet
    image[5:39, 44:46] = YELLOW
    image[31:60, 40:42] = 0  # a robot in front of the rest
    image[39:60, 44:46] = 0
    _, found = candidates(pipeline, image, "yellow")
    (post,) = found
    assert post.occluded and post.accepted, post
    assert (post.x0, post.x1, post.top, post.base) == (40, 45, 5, 50)


def test_a_posts_own_columns_its_colour_broke_up_are_no_soft_edge(pipeline):
    """Field C of RoboCup 2009: a yellow post 12 px wide before the white boards showed as
    columns of 1-3 px below one top, ending 23-48 rows apart where the boards broke its
    colour up; kept apart as soft edges, they crowded the one piece reaching the carpet off
    ``max_side_colour``. Where they crowd it so, a thin piece at least half as tall as that
    piece (and a far post's ``min_height``) is the post's; a shorter one is still its soft
    edge, and where they do not, every thin one is, as before."""
    image = field()
    image[5:60, 40:48] = WHITE  # the boards behind where the colour broke up
    image[5:17, 40] = YELLOW  # 12 rows: a soft edge
    image[5:41, 41] = YELLOW  # 36 rows
    image[5:60, 42:45] = YELLOW  # the piece reaching the carpet, 55 rows
    image[5:45, 45] = YELLOW
    image[5:60, 46] = YELLOW
    image[5:43, 47] = YELLOW
    d, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 <= 42 <= c.x1)
    assert post.accepted and (post.x0, post.x1, post.top, post.base) == (41, 47, 5, 59), found
    assert post.side_colour < 0.1 and [g.colour for g in d.goals] == ["yellow"]
    image[5:41, 41] = WHITE  # ...but a piece shorter than half of it is its soft edge:
    image[5:26, 41] = YELLOW  # 21 rows
    _, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 <= 42 <= c.x1)
    assert (post.x0, post.x1) == (42, 47), found
    image[5:41, 41] = YELLOW  # 36 rows again, but nothing on the other side to crowd it:
    image[5:60, 45:48] = WHITE
    _, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 <= 42 <= c.x1)
    assert post.accepted and (post.x0, post.x1, post.occluded) == (42, 44, False), found


def test_thin_pieces_joined_from_a_patch_that_goes_on_sideways_are_no_post(pipeline):
    # A leg in jeans classed sky-blue: a few of its columns rise to the same top and end at
    # different rows, so they join like a post's pieces; the colour beside them is measured
    # beside all of them (on real frames of RoboCup 2009 one such was half of a false goal)
    image = field()
    image[20:60, 90:110] = SKY
    image[20:46, 114:130] = SKY
    image[10:41, 110:112] = SKY
    image[10:56, 112:114] = SKY
    image[41:60, 110:112] = 0
    image[56:60, 112:114] = 0
    _, found = candidates(pipeline, image, "sky_blue")
    joined = [c for c in found if c.occluded]
    assert joined and all(c.rejected_by == "max_side_colour" for c in joined), found


def broken_up_post(image: np.ndarray, colour: int) -> np.ndarray:
    """A post in columns 40-47 from row 10 to its base at row 59 on the carpet, its colour
    broken up as a teal cast breaks it on real frames of RoboCup 2009: each pair of columns
    (two pixels share their chroma) loses it over four rows, each pair at another height, so
    each column's longest run is another piece of the post."""
    image[10:60, 40:48] = colour
    for pair, at in enumerate((0.36, 0.7, 0.2, 0.56)):  # where each pair's colour drops out
        row = 10 + int(at * 50)
        image[row : row + 4, 40 + 2 * pair : 42 + 2 * pair] = 0
    return image


def test_a_post_whose_colour_the_camera_broke_up_column_by_column_is_one_post(pipeline):
    d, found = candidates(pipeline, broken_up_post(field(), YELLOW), "yellow")
    (post,) = [c for c in found if c.accepted]
    assert (post.x0, post.x1, post.top, post.base, post.pieces) == (40, 47, 10, 59, 4), found
    assert [g.colour for g in d.goals] == ["yellow"]
    # the carpet is looked for below the post, not below where a piece's colour broke off
    assert post.carpet == 1.0


def test_pieces_of_the_colour_that_go_on_sideways_or_are_short_are_no_broken_up_post(pipeline):
    # A robot's blue parts and a person's jeans break up so too, but their colour goes on
    # beside them (real frames of RoboCup 2009: 0.19-0.42 of it, such posts 0.00-0.03) ...
    image = broken_up_post(field(), SKY)
    image[10:60:7, 32:40] = SKY  # a row of the colour in seven beside it, on either side
    image[13:60:7, 48:56] = SKY
    d, found = candidates(pipeline, image, "sky_blue")
    assert not any(c.pieces > 1 for c in found) and not d.goals, found
    # ... and a leg cut by the image's top edge shows less than most of a post's height (2.7
    # times its width there; a post 8)
    image = field()
    for pair, (top, base) in enumerate(((0, 20), (6, 33), (0, 22), (8, 33))):
        image[top : base + 1, 40 + 2 * pair : 42 + 2 * pair] = SKY
    d, found = candidates(pipeline, image, "sky_blue")
    assert not any(c.pieces > 1 for c in found) and not d.goals, found


def test_a_crossbar_meeting_its_post_at_the_same_top_is_not_joined_to_it(pipeline):
    image = field()
    image[5:60, 40:46] = YELLOW
    image[5:9, 46:110] = YELLOW  # the crossbar's end, four rows deep, wider than tall
    _, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 == 40)
    assert (post.x1, post.base, post.occluded) == (45, 59, False)


def behind_a_person() -> np.ndarray:
    """A field whose carpet's far edge is at row 20, a yellow post from row 5 whose lower part
    a person crouching in front of it hides: their dark back (no class) from row 36 down to
    where they sit on the carpet, row 70."""
    image = field()
    image[5:36, 40:46] = YELLOW
    image[36:71, 28:58] = 0
    return image


def test_a_post_behind_a_person_in_front_of_it_is_a_post(pipeline):
    """Real frames of RoboCup 2009: most goals missed had a person sitting or a robot standing
    before the post, its columns ending in the air above the carpet's edge."""
    d, (post,) = candidates(pipeline, behind_a_person(), "yellow")
    assert post.accepted and post.behind and post.base == 35
    assert post.foot == 71 and post.surround == 0.0  # the carpet begins below the person
    assert [g.colour for g in d.goals] == ["yellow"]


def test_a_near_post_behind_something_shows_less_than_four_times_its_width(pipeline):
    """Field B of RoboCup 2009: near sky-blue posts behind a person or a robot showed 3.7-3.9
    times their width above them (``behind_min_elongation``)."""
    image = behind_a_person()
    image[5:36, 40:48] = YELLOW  # 31 rows of it in view, 8 px wide: 3.9
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.accepted and post.behind and post.elongation == 3.88
    image[5:36, 40:50] = YELLOW  # 10 px wide: 3.1, a patch rather than a post
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.rejected_by == "min_carpet" and not post.behind


def test_a_post_cut_by_the_top_behind_something_shows_six_times_its_width(pipeline):
    """Field B of RoboCup 2009: a yellow post cut by the image's top edge, its foot behind a
    robot's head, showed 11.8 times its width; on field A a person's trousers cut so showed
    4.4 and passed every other rule of a post behind something
    (``behind_cut_min_elongation``). With the camera's pose such a post is none: its top out of
    view and its foot hidden, nothing places it on the ground for the pose to check."""
    image = behind_a_person()
    image[0:36, 40:46] = YELLOW  # 36 rows in view, 6 px wide: 6
    d, (post,) = candidates(pipeline, image, "yellow")
    assert post.accepted and post.behind and post.cut_by_top and post.foot == 71
    assert [g.colour for g in d.goals] == ["yellow"]
    pose = CameraPose.from_angles((0.0, 0.0, 0.5), 0.0, 0.2)
    placed = next(
        c
        for c in pipeline.process(synthetic_yuyv(image), pose).post_candidates
        if c.colour == "yellow"
    )
    assert placed.rejected_by == "min_carpet" and not placed.behind and placed.ground_m is None
    image[0:36, 40:49] = YELLOW  # 9 px wide: 4, a garment rather than a post
    d, (post,) = candidates(pipeline, image, "yellow")
    assert post.rejected_by == "min_carpet" and not post.behind and d.goals == ()


def test_a_post_behind_something_stands_apart_from_its_colour(pipeline):
    """The stands seen through a teal cast scatter the sky-blue class about: a patch of it
    above a person in jeans is shaped like a post, but its colour goes on around it."""
    rng = np.random.default_rng(5)
    image = behind_a_person()
    stand = rng.random((20, 160)) < 0.3  # a speckled stand behind, around the post
    stand[:, 40:46] = False
    image[0:20][stand] = YELLOW
    _, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 <= 40 and c.x1 >= 45)
    assert post.rejected_by == "min_carpet" and not post.behind and post.surround > 0.06


def test_a_post_behind_something_is_not_crowded_by_its_own_crossbar(pipeline):
    """The simulator's QVGA mode with ``crowd=1``: a robot before the right post hides its
    foot, and the crossbar leaving the post's top made 0.08-0.12 of the pixels around it,
    over ``max_surround`` (goals seen with the pose in 10 of walk-to-ball's 40 frames); its
    own crossbar is no patch of its colour about it."""
    image = field()
    image[5:25, 40:44] = YELLOW  # a post 4 px wide, its lower part hidden from row 25...
    image[25:51, 30:54] = 0  # ...by a robot on the carpet down to row 50
    image[5:10, 44:110] = YELLOW  # its crossbar, leaving its top toward the right
    d, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 == 40)
    assert (post.x1, post.top, post.base, post.foot) == (43, 5, 24, 51)
    assert post.accepted and post.behind and post.surround == 0.0
    assert [g.colour for g in d.goals] == ["yellow"]
    # the same colour elsewhere about it still counts
    image[12:24, 50:54] = YELLOW
    _, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 == 40)
    assert post.rejected_by == "min_carpet" and post.surround > 0.06


def test_a_post_behind_something_is_not_crowded_by_its_own_broken_edge_columns(pipeline):
    """Field B of RoboCup 2009: a post behind a person, 6 px wide, its edge columns sharing
    their chroma with the dark hall beside them, lost its colour every few rows there; their
    runs ended short of the rest, the group kept the 3 middle columns and its edge columns made
    0.079 of the pixels around it, over ``max_surround``. A column beside a post that holds its
    colour down most of its rows is the post's own (``own_columns``), and the post is as
    slender as all its columns show: a garment in the post's colour, its edges broken so, is
    wider than a post behind something (the simulator's crowd in jeans seen sky-blue)."""

    def broken(image, columns):
        for c in columns:
            image[5:36, c] = YELLOW
            image[9:36:8, c] = image[10:36:8, c] = image[11:36:8, c] = 0  # three rows in eight

    image = behind_a_person()
    image[5:36, 40:46] = 0
    image[5:36, 41:44] = YELLOW  # the post's 3 middle columns...
    broken(image, (39, 40, 44, 45))  # ...and its edge columns, 7 px in all: 31 rows, 4.4
    d, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 <= 42 <= c.x1)
    assert (post.x0, post.x1) == (41, 43)
    assert post.accepted and post.behind and post.surround == 0.0
    assert [g.colour for g in d.goals] == ["yellow"]
    broken(image, (35, 36, 37, 38, 46, 47, 48, 49))  # 15 px in all: 2.1, a garment
    d, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 <= 42 <= c.x1)
    assert post.rejected_by == "min_carpet" and not post.behind and d.goals == ()


def test_a_goals_corner_behind_a_leg_down_to_the_images_bottom_is_a_post(pipeline):
    """Field C of RoboCup 2009: a near goal's post behind a person's leg that reaches the
    image's bottom edge, no carpet below the post at all. What hides its foot stands nearer
    than the image shows; where the post is tall and thin and its crossbar leaves its top to
    one side only (a goal's corner), it stands behind that leg. A patch without a crossbar,
    or one whose colour goes on to both sides at its top (the stands), is none."""
    image = field()
    image[5:51, 40:46] = YELLOW  # 46 rows, 6 px wide: 7.7
    image[5:9, 46:120] = YELLOW  # its crossbar, to the right
    image[51:, 28:58] = 0  # a leg in front of it down to the bottom row
    assert_a_corner_behind(pipeline, image)
    image[5:9, 46:120] = 0  # no crossbar: a patch of the colour
    assert_refused_behind(pipeline, image)
    image[5:9, 0:40] = image[5:9, 46:120] = YELLOW  # its colour on both sides at its top
    assert not yellow_post_at(pipeline, image, 40)[1].behind


def yellow_post_at(pipeline, image, x0):
    """The frame's detections and its yellow candidate whose columns begin at ``x0``."""
    d, found = candidates(pipeline, image, "yellow")
    return d, next(c for c in found if c.x0 == x0)


def assert_a_corner_behind(pipeline, image):
    """The yellow post at column 40 is a goal's corner behind something, its foot below the
    image, and the goal is seen."""
    d, post = yellow_post_at(pipeline, image, 40)
    assert post.accepted and post.behind and post.foot == image.shape[0]
    assert [g.colour for g in d.goals] == ["yellow"]


def assert_refused_behind(pipeline, image):
    """The yellow post at column 40 fails min_carpet and stands behind nothing."""
    post = yellow_post_at(pipeline, image, 40)[1]
    assert post.rejected_by == "min_carpet" and not post.behind


def test_a_goals_corner_behind_a_robot_near_the_camera_is_a_post_however_far_the_bottom_is(
    pipeline,
):
    """Field C of RoboCup 2009: a goal's corner behind a robot standing near the camera, whose
    body hid the post from a third of the way down to the image's bottom edge, more than
    ``behind_reach`` of the post's height in view below it. With no carpet below the post
    down to the bottom, what hides its foot stands nearer than the image shows, however far
    that bottom is (or where the carpet shows only in the image's last ``3 * base_rows``
    rows, below the robot's feet: goals seen on C 93.9 -> 95.9 %); where the carpet shows
    below it further up than that and than ``behind_reach``, the post stands too far behind
    it to be placed (goals seen on C with A's classes 95.9 -> 98.0 %)."""
    image = np.full((120, 160), GREEN, dtype=np.uint8)
    image[:40] = 0  # the hall, to the carpet's far edge at row 40
    image[5:35, 40:44] = YELLOW  # 30 rows, 4 px wide: 7.5, its visible end above that edge
    image[5:8, 44:120] = YELLOW  # its crossbar, to the right
    image[35:, 26:60] = 0  # a robot in front of it down to the bottom row
    assert_a_corner_behind(pipeline, image)
    # Its feet in the image's last rows, the carpet showing below them (field C: a robot
    # close to the camera), within 3 * base_rows of the bottom edge: the same
    image[109:, 26:60] = GREEN
    assert_a_corner_behind(pipeline, image)
    image[100:, 26:60] = GREEN  # the carpet below the robot, 65 rows below the post
    assert_refused_behind(pipeline, image)


def test_a_post_whose_foot_the_boards_hide_stands_beyond_the_carpet(pipeline):
    """The neighbouring field's goal, or a poster on the wall: below what hides its foot the
    carpet begins right at its far edge, not nearer, where a person in front would sit."""
    image = np.full((120, 160), GREEN, dtype=np.uint8)
    image[:40] = 0  # the hall, to the carpet's far edge at row 40
    image[5:34, 40:46] = YELLOW  # its foot hidden from row 34: the boards, the floor beyond
    d, (post,) = candidates(pipeline, image, "yellow")
    assert d.goals == () and post.rejected_by == "min_carpet" and not post.behind
    assert post.foot == 40 and post.surround is None  # the carpet begins at its far edge
    image[34:48, 30:56] = 0  # ...but with someone sitting in front, down to row 47
    d, (post,) = candidates(pipeline, image, "yellow")
    assert post.accepted and post.behind and post.foot == 48


def test_a_post_behind_someone_wider_than_the_boundary_bridges_is_read_against_the_edge_beyond(
    pipeline,
):
    """Someone in front of a goal, wider than the field boundary bridges, brings it down to
    their feet over their width: read there, the carpet begins right at its "far edge", as
    below the boards. Beyond them that edge shows again, and runs on behind them: read
    against it, the post stands behind someone on the carpet (on real frames of RoboCup 2009,
    goals seen on fields B and C with A's classes 53.8 -> 55.8 %, 67.3 -> 71.4 %)."""
    image = np.full((120, 160), GREEN, dtype=np.uint8)
    image[:40] = 0  # the hall, to the carpet's far edge at row 40
    image[2:30, 40:46] = YELLOW
    image[28:45, 16:70] = 0  # a person sitting in front, 54 px wide, on the carpet to row 44
    d, (post,) = candidates(pipeline, image, "yellow")
    assert d.boundary[36:50].min() >= 44  # the boundary came down to their feet, and beside
    assert post.accepted and post.behind and post.foot == 45
    # Behind the boards the edge beyond is where the carpet begins below the post, slanted
    # or not: there the post still stands beyond the carpet.
    slanted = np.full((120, 160), GREEN, dtype=np.uint8)
    for c in range(160):
        slanted[: 30 + c // 8, c] = 0  # the far edge from row 30 at the left to row 49
    slanted[2:28, 40:46] = YELLOW  # its foot hidden from row 28 to where the carpet begins
    d, (post,) = candidates(pipeline, slanted, "yellow")
    assert post.rejected_by == "min_carpet" and not post.behind, post


def test_a_post_seen_through_a_goals_net_stands_behind_that_goal(pipeline):
    """``crowd=2``: the neighbouring field's goal, seen through this goal's net over its back,
    ends in the air as a post behind a person does; the net's white mesh crosses it."""
    image = behind_a_person()
    image[5:36:4, 30:56] = WHITE  # the mesh's strings, every fourth row
    _, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 <= 40 and c.x1 >= 45)
    assert post.rejected_by == "min_carpet" and not post.behind
    assert post.foot == 71 and post.surround == 0.0  # all else as behind a person


def test_with_the_pose_a_post_behind_something_is_placed_by_its_top(pipeline):
    # From 0.5 m up, tilted down 0.2 rad, the post's top (row 5) at the crossbar's height puts
    # its foot 3.7 m away, seen at row 48: below the carpet's far edge and above row 71, where
    # the carpet begins below the person: a post behind them. Tilted 0.05 rad, that foot is
    # seen at row 114, so the carpet from row 71 down would show it standing there: no post;
    # tilted 0.27 rad, it lies 14 m away, beyond the carpet's far edge: no post of this field.
    image = synthetic_yuyv(behind_a_person())
    found = {}
    for pitch in (0.2, 0.05, 0.27):
        pose = CameraPose.from_angles((0.0, 0.0, 0.5), 0.0, pitch)
        found[pitch] = next(
            c for c in pipeline.process(image, pose).post_candidates if c.colour == "yellow"
        )
    placed = found[0.2]
    assert placed.accepted and placed.behind and placed.base == 48
    assert placed.ground_m == pytest.approx((3.66, 0.73), abs=0.01)
    for pitch in (0.05, 0.27):
        assert found[pitch].rejected_by == "min_carpet" and not found[pitch].behind, pitch
    assert found[0.27].ground_m[0] > 10.0


def before_the_boards(carpet_from: int = 50) -> np.ndarray:
    """The carpet's far edge at row 40 and white boards beyond it (rows 25-39); a yellow post
    in columns 40-45 whose colour ends at row 30 before the boards, below which its faded
    part holds no class with patches of yellow (rows 34-35, 40-41, 46-47) down to the carpet
    at ``carpet_from``: as real frames of RoboCup 2009 show a thin post before the boards."""
    image = np.full((120, 160), GREEN, dtype=np.uint8)
    image[:40] = 0
    image[25:40] = WHITE
    image[5:31, 40:46] = YELLOW
    image[31:carpet_from, 40:46] = 0
    for row in range(34, carpet_from - 1, 6):
        image[row : row + 2, 40:46] = YELLOW
    return image


def test_a_posts_faded_lower_part_before_the_boards_reaches_the_carpet(pipeline):
    """Field B of RoboCup 2009: a thin yellow post before the white boards shares its chroma
    with them and fades to no class, darker than the boards, from where they begin to its
    foot on the carpet; its base is that foot, and the colour measures are its coloured
    part's."""
    d, (post,) = candidates(pipeline, before_the_boards(), "yellow")
    assert post.accepted and (post.top, post.base, post.faded) == (5, 49, 19)
    assert post.sink == 9 and post.carpet == 1.0 and post.colour_fill == 1.0
    assert [g.colour for g in d.goals] == ["yellow"]
    assert d.goals[0].posts[0].base == (42.5, 49.0)
    # standing on the goal line, its foot is where the line begins
    image = before_the_boards()
    image[46:50, 40:46] = WHITE
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.accepted and (post.base, post.faded) == (45, 15)
    # Below its last patch of colour, the dark carpet at its foot no class holds, or the
    # shadow of a robot before it (the simulator's walk-to-ball, crowd=1 and boards=1 at
    # 320x240 through tint=teal: feet 7-9 px below the true ones): the foot is base_rows
    # below that last patch at most.
    image = before_the_boards(carpet_from=56)
    image[48:56, 40:46] = 0  # the last patch at rows 46-47...
    image[37:39, 40:46] = YELLOW  # (...and one more above, for faded_min_colour)
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.accepted and (post.base, post.faded) == (51, 21)


def cut_before_the_boards(x0: int, x1: int) -> np.ndarray:
    """``before_the_boards`` with the carpet from row 45 and, in columns ``x0`` to ``x1 - 1``,
    16 rows of yellow from the image's top edge, then 29 rows faded down to the carpet, with
    patches of yellow every six rows."""
    image = before_the_boards(carpet_from=45)
    image[0:16, x0:x1] = YELLOW  # 16 rows of its colour in view, from the top edge...
    image[16:45, x0:x1] = 0  # ...then 29 rows faded, with patches of its colour
    for row in range(19, 44, 6):
        image[row : row + 2, x0:x1] = YELLOW
    return image


def test_a_post_cut_by_the_top_edge_may_show_less_of_its_colour_than_of_its_faded_part(pipeline):
    """Field A of RoboCup 2009: a yellow post cut by the image's top edge showed 15 rows of
    its colour, then 22 rows faded before the boards down to the carpet: its faded part may
    be up to ``faded_reach`` (2) times what shows of its colour."""
    image = cut_before_the_boards(40, 46)
    d, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 == 40)
    assert post.cut_by_top and post.accepted and (post.base, post.faded) == (44, 29)
    assert [g.colour for g in d.goals] == ["yellow"]
    shorter = dataclasses.replace(
        SUBSAMPLED, goal=dataclasses.replace(SUBSAMPLED.goal, faded_reach=1.5)
    )
    found = Pipeline(CONFIG, shorter, track=False, lut=mask_lut()).process(synthetic_yuyv(image))
    post = next(c for c in found.post_candidates if c.x0 == 40)
    assert post.rejected_by == "min_carpet" and post.faded == 0


def test_a_faded_foot_is_a_slender_posts_not_a_posters_on_the_wall(pipeline):
    """The simulator's ``no-ball`` through ``tint=teal``, its curtains as far from the carpet
    as the real frames' hall: a yellow poster on the wall, cut by the image's top edge, above
    curtains no class holds down to the carpet, with specks of its colour, took them as its
    faded foot, and was a goal without the camera's pose. Down to such a foot a post is as
    slender as one behind something (``behind_min_elongation``); the post before the boards
    (6 columns, 45 rows to its foot) is, the poster (30 columns) is not."""
    for x0, x1, accepted in ((40, 46, True), (30, 60, False)):
        d, found = candidates(pipeline, cut_before_the_boards(x0, x1), "yellow")
        (post,) = [c for c in found if c.x0 == x0]
        assert post.cut_by_top and post.accepted == accepted, post
        assert post.faded == (29 if accepted else 0)
        assert bool(d.goals) == accepted


def test_a_faded_part_is_no_foot_at_the_carpets_far_edge_crossed_or_without_its_colour(
    pipeline,
):
    # Its foot at the carpet's far edge (the carpet begins right below the boards: the
    # neighbouring field's goal behind them, none of its colour over their lower rows), no
    # more than behind something.
    image = before_the_boards(carpet_from=42)
    image[40:42, 40:46] = 0
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.rejected_by == "min_carpet" and post.faded == 0 and post.base == 30
    # Crossed by something of another class (the boards' white), or without patches of its
    # colour (what a person's dark back before a post is: behind_a_person), its foot is not
    # seen: it is at most a post behind something (stands_behind), its base where its
    # colour ends.
    for change in ("crossed by white", "crossed by a robot's blue", "no patches"):
        image = before_the_boards(carpet_from=60)
        if change == "no patches":
            image[31:60, 40:46] = 0
        else:  # (white with no carpet after it: not the goal line)
            image[48:50, 40:46] = WHITE if change == "crossed by white" else SKY
        _, (post,) = candidates(pipeline, image, "yellow")
        assert post.behind and post.faded == 0 and post.base == 30, change


def test_a_goal_at_the_carpets_end_stands_on_its_faded_foot_where_its_colour_meets_the_carpet(
    pipeline,
):
    """Field B of RoboCup 2009: a far goal with a banner right behind it, the carpet's far edge
    at its posts' feet; a post's lower part fades before the banner in patches of its colour
    down to the carpet. Its foot need lie only as far below that edge as an ordinary post's
    base (``min_sink`` less ``base_blur``: 1 px above it; the neighbouring field's goal behind
    the boards shows none of its colour there), where nothing is found before it first
    (``stands_behind``)."""
    for carpet_from in (40, 41, 42):  # the foot 1 px above, at and 1 px below the edge
        image = before_the_boards(carpet_from=carpet_from)
        image[carpet_from - 2 : carpet_from, 40:46] = YELLOW  # its colour down to the carpet
        d, (post,) = candidates(pipeline, image, "yellow")
        assert post.accepted and not post.behind, carpet_from
        assert (post.base, post.faded) == (carpet_from - 1, carpet_from - 31), carpet_from
        assert [g.colour for g in d.goals] == ["yellow"], carpet_from
    # 2 px above it (higher than min_sink less base_blur): a poster on the wall, no foot
    image = before_the_boards(carpet_from=39)
    image[37:39, 40:46] = YELLOW
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.rejected_by == "min_carpet" and post.faded == 0
    # A robot's arm before half its columns, the carpet at the edge below the other half:
    # what stands before it is found first, and the post's foot is where that stands
    # (the simulator's crowd=1 walk-to-ball: a red NAO's arm before a post)
    image = before_the_boards(carpet_from=60)
    image[36:40, 40:43] = MASK["red"]
    image[38:40, 43:46] = YELLOW
    image[40:, 43:46] = GREEN
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.accepted and post.behind and (post.base, post.foot, post.faded) == (30, 50, 0)


def test_a_faded_part_goes_on_through_the_boards_white_and_specks_of_noise(pipeline):
    """Real frames of RoboCup 2009 at 320x240: before the boards, a post's edge columns share
    the boards' chroma and show their white, and the sensor's chroma noise (running down a
    column over two rows) dots the faded part with specks of the classes around; the foot is
    still where the carpet begins. A patch of another class two rows long in most of its
    columns is something before it (``faded_max_speckle`` 1)."""
    image = before_the_boards()
    image[31:49:3, 40] = WHITE  # its edge columns: the boards' white, no carpet near below
    image[32:49:4, 45] = WHITE
    image[37, 41] = image[42, 43] = SKY  # specks of one row
    image[44, 42] = MASK["orange"]
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.accepted and (post.base, post.faded, post.carpet) == (49, 19, 1.0)
    # (its foot not seen, it is at most a post behind something, its base where its colour
    # ends: stands_behind)
    image[43:45, 40:44] = SKY  # two rows of it in four of its six columns
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.behind and post.faded == 0 and post.base == 30
    # With no specks allowed, a row of them in four of its columns ends those (two of six
    # reach the carpet)...
    strict = dataclasses.replace(
        SUBSAMPLED, goal=dataclasses.replace(SUBSAMPLED.goal, faded_max_speckle=0)
    )
    image = before_the_boards()
    image[37, 41:45] = SKY
    found = Pipeline(CONFIG, strict, track=False, lut=mask_lut()).process(synthetic_yuyv(image))
    post = next(c for c in found.post_candidates if c.x0 == 40)
    assert post.behind and post.faded == 0 and post.base == 30
    _, (post,) = candidates(pipeline, image, "yellow")  # ...one row of them in four: specks
    assert post.accepted and post.faded == 19


def test_a_post_alone_in_its_colour_scattered_about_makes_no_goal(pipeline):
    """Real frames of RoboCup 2009: a robot's blue parts or a leg in jeans, seen sky-blue
    through a teal cast among the specks the stands scatter, pass every post rule; alone,
    without a pair, a post must stand apart from its colour (``max_lone_surround``)."""
    rng = np.random.default_rng(7)
    image = field()
    specks = rng.random((60, 60)) < 0.35  # the stands and the robot's other parts about it
    specks[:, 28:33] = False
    image[0:60, 40:100][specks] = SKY
    image[10:60, 68:73] = SKY  # ...and a column of it standing on the carpet, post-shaped
    d, found = candidates(pipeline, image, "sky_blue")
    (column,) = [c for c in found if c.x0 <= 68 and c.x1 >= 72 and c.height > 40]
    assert column.accepted and column.side_colour <= 0.5 and column.surround > 0.15
    assert d.goals == ()
    # a post whose stand behind holds a few specks of its colour stands apart: a goal alone
    image = field()
    image[0:20][rng.random((20, 160)) < 0.1] = SKY
    image[5:60, 40:46] = SKY
    d, found = candidates(pipeline, image, "sky_blue")
    (post,) = [c for c in found if c.accepted]
    assert post.surround < 0.15 and [g.colour for g in d.goals] == ["sky_blue"]


def test_a_post_cut_by_the_side_edge_counts_its_patchy_edge_columns_as_its_own(pipeline):
    """Real frames of RoboCup 2009 (field B with field A's classes): a near sky-blue post at
    the image's left edge, its columns toward the edge holding its colour only in patches (a
    teal cast), was kept as its inner columns; around those, the patchy ones and the stands'
    specks made 0.19 of the pixels, over ``max_lone_surround``, and the goal alone was lost
    (0.10 without the patchy columns). Where a post's own columns (``own_columns``) go on to
    the side edge they are the post's, not a patch beside it; away from the edge the same
    columns still count against a post alone."""
    patchy = np.arange(5, 60) % 7 < 4  # four rows of the colour in seven: no run long enough

    def post_beside_patch(x0, patch0):
        image = field()
        image[0:20][np.random.default_rng(3).random((20, 160)) < 0.3] = SKY  # the stands
        image[0:5, x0 : x0 + 8] = 0  # (its top in view)
        image[5:60, x0 : x0 + 8] = SKY
        image[5:60][patchy, patch0:x0] = SKY
        d, found = candidates(pipeline, image, "sky_blue")
        (post,) = [c for c in found if c.accepted]
        assert (post.x0, post.x1, post.top, post.base) == (x0, x0 + 7, 5, 59)
        return d.goals, post, surround(as_words(image)[1], 160, x0, x0 + 7, 5, 59, SKY)

    goals, post, around_its_runs = post_beside_patch(14, 0)  # the patch runs to the edge
    assert around_its_runs > 0.15 and post.surround < 0.1
    assert [g.colour for g in goals] == ["sky_blue"]
    goals, post, around_its_runs = post_beside_patch(60, 46)  # the same in the middle
    assert post.surround == pytest.approx(around_its_runs, abs=5e-4) and post.surround > 0.15
    assert goals == ()


def test_a_patch_of_a_goal_colour_on_the_carpet_not_shaped_like_a_post_is_no_goal_alone(
    pipeline,
):
    """Real frames of RoboCup 2009: a seated person's trousers and a crouching person's jeans
    on the carpet, seen sky-blue through a teal cast, rose above the carpet's far edge, stood
    on the carpet and stood apart from their colour: a goal alone, 2-3 times taller than wide.
    A post whose top and foot are both in view shows its whole shape, and alone it must be
    ``lone_min_elongation`` times taller than wide; as one of a pair, or its top cut by the
    image's edge, it need not."""
    image = field()
    image[10:35, 60:70] = SKY  # 25 rows, 10 columns: the trousers
    d, (patch,) = candidates(pipeline, image, "sky_blue")
    assert patch.accepted and 2.0 <= patch.elongation < 3.5 and patch.surround == 0.0
    assert d.goals == ()
    image = field()
    image[5:35, 60:66] = SKY  # 30 rows, 6 columns: a post
    d, (post,) = candidates(pipeline, image, "sky_blue")
    assert post.accepted and post.elongation >= 3.5
    assert [g.colour for g in d.goals] == ["sky_blue"]
    image = field()
    image[0:25, 60:70] = SKY  # the trousers' shape with the top cut: a near post's foot
    d, (cut,) = candidates(pipeline, image, "sky_blue")
    assert cut.accepted and cut.cut_by_top and cut.elongation < 3.5
    assert [g.colour for g in d.goals] == ["sky_blue"]
    pair = field()
    pair[10:35, 30:38] = SKY  # two short wide posts as far apart as a goal's, a crossbar
    pair[10:35, 120:128] = SKY  # joining their tops: a goal
    pair[10:14, 38:120] = SKY
    (goal,) = pipeline.process(synthetic_yuyv(pair)).goals
    assert len(goal.posts) == 2


def test_a_few_rows_under_the_top_edge_are_no_goal_alone_but_one_of_a_pair(pipeline):
    """Real frames of RoboCup 2009: the dark stands beyond the carpet, at the image's top edge,
    classed sky-blue in patches 7-11 rows tall that rose above the carpet's far edge, were a
    goal alone. A post the top edge cuts shows its foot only; alone it must show as much of
    itself as one where the carpet hides its edge (``min_cut_height``); in a pair it needs
    less."""
    image = np.full((120, 160), GREEN, dtype=np.uint8)
    image[:4] = 0  # the stands, to the carpet's far edge at row 4
    image[0:10, 70:76] = SKY  # a patch under the top edge, down onto the carpet
    d, (patch,) = candidates(pipeline, image, "sky_blue")
    assert patch.accepted and patch.cut_by_top and patch.height < 20
    assert d.goals == ()
    image[0:24, 70:76] = SKY  # as tall as min_cut_height: a post seen close, its top cut
    d, (post,) = candidates(pipeline, image, "sky_blue")
    assert post.height >= 20 and [g.colour for g in d.goals] == ["sky_blue"]
    pair = np.full((120, 160), GREEN, dtype=np.uint8)
    pair[:4] = 0
    pair[0:10, 40:46] = SKY  # two such feet as far apart as a goal's posts: a goal
    pair[0:10, 110:116] = SKY
    (goal,) = pipeline.process(synthetic_yuyv(pair)).goals
    assert len(goal.posts) == 2


def test_a_goal_at_the_carpets_far_end_stands_just_before_that_edge(pipeline):
    """On real frames of RoboCup 2009 a goal at the far end of the field stood so near the
    carpet's far edge that its post's foot, blurred into the dark carpet there, ended 2-3 px
    above it, or, behind someone sitting in front, the carpet began only 3 px below it. A
    crossbar leaving the post's top toward one side only says it is a goal there, which a
    poster on the wall and the neighbouring field's goal behind the boards are not."""
    image = np.full((120, 160), GREEN, dtype=np.uint8)
    image[:40] = 0  # the hall, to the carpet's far edge at row 40
    image[10:38, 40:43] = YELLOW  # a post 3 px wide, 28 rows tall, ending 3 rows above it
    _, (post,) = candidates(pipeline, image, "yellow")
    assert post.rejected_by == "min_carpet" and post.sink == -3
    image[10:13, 43:80] = YELLOW  # its crossbar, leaving its top toward the right
    d, found = candidates(pipeline, image, "yellow")
    post = next(c for c in found if c.x0 == 40)
    assert post.accepted and [g.colour for g in d.goals] == ["yellow"]
    # the colour going on to both sides of its top is no goal's corner (a robot's arms)
    image[10:13, 20:40] = YELLOW
    _, found = candidates(pipeline, image, "yellow")
    assert not any(c.accepted for c in found)
    image[10:13, 20:40] = 0
    # nor a post 4 rows above that edge, nor one shorter than crossbar_min_elongation widths
    image[37, 40:43] = 0
    _, found = candidates(pipeline, image, "yellow")
    assert next(c for c in found if c.x0 == 40).rejected_by == "min_carpet"
    squat = np.full((120, 160), GREEN, dtype=np.uint8)
    squat[:40] = 0
    squat[16:38, 40:44] = YELLOW  # 4 px wide, 22 rows: 5.5 widths
    squat[16:19, 44:80] = YELLOW
    _, found = candidates(pipeline, squat, "yellow")
    assert next(c for c in found if c.x0 == 40).rejected_by == "min_carpet"
