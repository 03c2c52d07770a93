"""A camera whose white balance is off in a hall of curtains, as real NAO V3 frames of RoboCup
2009 showed them.

``sim://spl?tint=teal`` starves red and lifts blue before anything the controls change: the
green carpet turns teal, the ball a dull pinkish red, yellow posts olive, white lines bluish.
``hall=curtains`` surrounds the field with dark grey-green curtains and stands, which the cast
paints in the carpet's hue, a little greyer. Through both the packaged classes see nothing, as
on the real frames; a field class from the carpet's hue holds the curtains too; the page's
steps, scripted as a user clicks them (``vision.evaluation.scripted_calibration``), must get the
detectors back, with the rectangles a user drags taken from the simulator's own materials.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import hal
from hal.sim.scene import Material
from hal.sim.sensor import REAL_LENS_SHADING
from vision.config import default_config
from vision.evaluation.evaluate import Evaluation, evaluate, score_frame
from vision.evaluation.scripted_calibration import (
    BallFrame,
    PostRegion,
    calibrate,
    choose_ball_frames,
    reread_carpet,
)
from vision.pipeline import Pipeline
from vision.profile import load_profile
from vision.serve.class_ranges import (
    FIELD_PERCENTILES,
    class_from_pixels,
    dominant_hue_mask,
    frame_yuv_hsv,
    propose_field,
)

TINT = "&sensor=nao-v3&tint=teal&hall=curtains"
ROLES = {"field": "green", "white": "white", "ball": "orange"}


def post_rectangle(material: np.ndarray, goal: Material) -> tuple[int, int, int, int]:
    """A rectangle inside the leftmost post of ``goal``, as a user drags one: its tall
    columns, the middle of its height."""
    ys, xs = np.nonzero(material == goal)
    columns = np.bincount(xs, minlength=material.shape[1])
    tall = set(np.flatnonzero(columns > 0.6 * columns.max()).tolist())
    x0 = x1 = min(tall)
    while x1 + 1 in tall:
        x1 += 1
    rows = ys[(xs >= x0) & (xs <= x1)]
    return (x0 + 1, int(np.percentile(rows, 20)), max(x1 - 1, x0 + 2), int(np.percentile(rows, 80)))


def calibrate_through(look: str):
    """The packaged config and the README's steps scripted on frames of ``look`` (URI
    parameters): a rectangle in a yellow post of ``walk-to-ball``'s and in a sky-blue one of
    ``ball-in-goal``'s, clicks on three of the walk's balls."""
    config = default_config()
    frames = []
    with hal.open_camera("sim://spl?scenario=walk-to-ball&seed=1" + look) as camera:
        camera.apply(config.camera)
        for i in range(45):
            frame = camera.capture()
            if i == 20:
                yellow = PostRegion(
                    "yellow", frame.yuyv, post_rectangle(frame.truth.material, Material.YELLOW_GOAL)
                )
            if i % 10 == 0:
                (x, y), r = frame.truth.ball_center_px, frame.truth.ball_radius_px
                frames.append(BallFrame(frame.yuyv, ((x, y, r),)))
    with hal.open_camera("sim://spl?scenario=ball-in-goal&seed=1" + look) as camera:
        camera.apply(config.camera)
        for _ in range(10):
            frame = camera.capture()
        material = frame.truth.material
        sky = PostRegion("sky_blue", frame.yuyv, post_rectangle(material, Material.SKY_BLUE_GOAL))
    done = calibrate(config, choose_ball_frames(frames, 3), [yellow, sky], ROLES)
    assert done.frames_used <= 5
    return config, done.config


@pytest.fixture(scope="module")
def tinted_calibration():
    return calibrate_through(TINT)


def test_the_packaged_classes_see_nothing_through_the_cast(tinted_calibration):
    packaged, _ = tinted_calibration
    figures = evaluate(
        Pipeline(packaged), "sim://spl?scenario=walk-to-ball&seed=2" + TINT, 20
    ).figures()
    assert figures["ball_detection_rate"] == 0.0


@pytest.mark.parametrize("scenario", ["walk-to-ball", "no-ball"])
def test_the_scripted_calibration_brings_the_detectors_back(tinted_calibration, scenario):
    _, calibrated = tinted_calibration
    uri = f"sim://spl?scenario={scenario}&seed=2" + TINT
    figures = evaluate(Pipeline(calibrated), uri, 30).figures()
    if figures["ball_detection_rate"] is not None:
        assert figures["ball_detection_rate"] >= 0.9, figures
    assert figures["ball_false_positives_per_frame"] == 0.0, figures
    if figures["goal_detection_rate"] is not None:
        assert figures["goal_detection_rate"] >= 0.9, figures
    assert figures["goal_false_frames"] == 0, figures


#: Another field of the venue, under other lamps: less green in the cast. The three fields of
#: RoboCup 2009 in one hall so differed: the carpet classes clicked on them began 12-19 levels
#: apart in saturation (B's paler) and brightness (C's darker), and with field A's classes
#: field C's balls on its dark carpet went unseen (70.8 % found; 83.3 % with C's carpet).
OTHER_FIELD = TINT.replace("tint=teal", "tint=0.45,0.8,1.9")


def test_on_another_field_of_the_venue_the_carpet_read_again_brings_the_goals_back(
    tinted_calibration,
):
    # The classes made on the first field (teal), on the other: the ball still, half the
    # goals (the far carpet at the posts' feet outside the field's class). Auto: field and
    # auto: white again on the other field's frames, no click: every goal, nothing false.
    _, venue = tinted_calibration
    frames = []
    with hal.open_camera("sim://spl?scenario=walk-to-ball&seed=1" + OTHER_FIELD) as camera:
        camera.apply(venue.camera)
        for i in range(45):
            frame = camera.capture()
            if i % 10 == 0:
                frames.append(BallFrame(frame.yuyv, ()))
    again = reread_carpet(venue, frames, ROLES)
    assert again.steps[0].startswith("auto: field") and again.steps[1].startswith("auto: white")
    assert again.config.colour("orange") == venue.colour("orange")
    assert again.config.colour("sky_blue") == venue.colour("sky_blue")
    uri = "sim://spl?scenario=walk-to-ball&seed=2" + OTHER_FIELD
    as_made = evaluate(Pipeline(venue), uri, 30).figures()
    read_again = evaluate(Pipeline(again.config), uri, 30).figures()
    assert as_made["goal_detection_rate"] <= 0.7, as_made
    assert read_again["goal_detection_rate"] >= 0.95, read_again
    for figures in (as_made, read_again):
        assert figures["ball_detection_rate"] >= 0.95, figures
        assert figures["ball_false_positives_per_frame"] == 0.0, figures
        assert figures["goal_false_frames"] == 0, figures
    with pytest.raises(ValueError, match="a frame of the field"):
        reread_carpet(venue, [], ROLES)


def test_a_bad_tint_is_refused():
    with pytest.raises(hal.CameraUriError, match="tint="):
        hal.open_camera("sim://spl?tint=purple")
    with pytest.raises(hal.CameraUriError, match="tint="):
        hal.open_camera("sim://spl?tint=1,2")
    with hal.open_camera("sim://spl?tint=1,1,1") as camera:
        assert camera.capture().width == 640


def test_the_curtains_stay_out_of_the_field_class():
    config = default_config()
    with hal.open_camera("sim://spl?scenario=walk-to-ball&seed=1" + TINT) as camera:
        camera.apply(config.camera)
        for _ in range(20):
            frame = camera.capture()
    _, hsv = frame_yuv_hsv(frame.yuyv)
    material = frame.truth.material
    hall = (material == Material.WALL) | (material == Material.FLOOR)
    carpet = material == Material.CARPET
    assert hall.mean() > 0.15  # a fifth of the frame is hall
    field = propose_field(config.colour("green"), hsv)
    assert field.contains(hsv)[hall].mean() < 0.2
    assert field.contains(hsv)[carpet].mean() > 0.9
    # what the proposal did before: the dominant hue's span, which holds the curtains too
    by_hue = class_from_pixels(
        config.colour("green"), hsv[dominant_hue_mask(hsv)], FIELD_PERCENTILES
    )
    assert by_hue.contains(hsv)[hall].mean() > 0.9


CROWD = "&crowd=1"


def test_a_crowd_is_in_view():
    """``crowd=1`` puts in view what real frames of a competition showed (the failures the
    tests below guard against): people's jeans and bare hands, red cables on the carpet, a red
    NAO's pads, and the neighbouring field's sky-blue goal behind the yellow one."""
    with hal.open_camera("sim://spl?scenario=walk-to-ball&seed=2" + CROWD) as camera:
        for _ in range(6):
            frame = camera.capture()
    material = frame.truth.material
    things = (Material.JEANS, Material.SKIN, Material.CABLE_RED, Material.ROBOT_RED)
    for thing in (*things, Material.RED_MARKER):  # (the band's red: bands and knee pads)
        assert (material == thing).sum() > 100, thing.name
    assert (material == Material.SKY_BLUE_GOAL).sum() > 500  # the field's own is behind
    assert not any(p.visible for p in frame.truth.posts if p.goal == "sky-blue")


@pytest.mark.parametrize("tinted, goals", [(False, 0.9), (True, 0.85)])
def test_the_crowd_makes_no_false_ball_or_goal_and_hides_few_goals(
    tinted_calibration, tinted, goals
):
    """A robot before a post hid its foot and split it (goals seen 33 % plain, 13 % tinted,
    before ``vision.goals.join_occluded``; 93 % and 80 % with it, 87 % tinted once a post
    behind something could show 3.5 times its width); a faded foot read on one piece before
    the pieces were joined kept it apart from them (80 % again: ``take_faded_foot`` comes
    after the join). The neighbour's goal behind, placed by its top, must not pass for this
    field's; red pads, cables and skin are no ball."""
    packaged, calibrated = tinted_calibration
    config, look = (calibrated, TINT) if tinted else (packaged, "&sensor=nao-v3")
    uri = "sim://spl?scenario=walk-to-ball&seed=2" + look + CROWD
    figures = evaluate(Pipeline(config), uri, 30).figures()
    assert figures["ball_detection_rate"] >= 0.9, figures
    assert figures["ball_false_positives_per_frame"] == 0.0, figures
    assert figures["goal_both_posts_frames"] == 30, figures
    assert figures["goal_detection_rate"] >= goals, figures
    assert figures["goal_false_frames"] == 0, figures


def test_the_far_goal_stands_on_the_thin_carpet_beyond_its_line(tinted_calibration):
    """Seen from the other half of the field, through the cast, the carpet behind the far
    goal line is 2-3 rows deep, fewer than a run of the field's edge needs, as on field A of
    RoboCup 2009: the edge was read below the line, under the feet of the posts standing on
    it, and the right post failed ``min_carpet`` (2-5 px above that edge): both posts seen in
    16 of the crowd walk's first 20 frames. ``vision.scanlines`` takes in that strip where it
    goes on beside: 19."""
    _, calibrated = tinted_calibration
    pipeline = Pipeline(calibrated, track=False)
    uri = "sim://spl?scenario=walk-to-ball&seed=2" + TINT + CROWD
    both = 0
    with hal.open_camera(uri) as camera:
        camera.apply(calibrated.camera)
        for _ in range(20):
            frame = camera.capture()
            d = pipeline.process(frame.yuyv, frame.truth.camera_pose)
            both += any(len(g.posts) == 2 for g in d.goals)
    assert both >= 19, both


def test_the_crowd_at_qvga_hides_few_goals():
    """The same walk through the NAO V3's QVGA mode (320x240, as the real frames of RoboCup
    2009): the robot before the right post hides its foot, and the crossbar leaving its top
    made 0.08-0.12 of the pixels around the rest (``max_surround`` 0.06): goals seen in 10 of
    these 30 frames before that crossbar was left out of them (``vision.goals.surround``)."""
    uri = "sim://spl?scenario=walk-to-ball&seed=2&sensor=nao-v3&width=320&height=240" + CROWD
    figures = evaluate(Pipeline(default_config()), uri, 30).figures()
    assert figures["goal_both_posts_frames"] == 30, figures
    assert figures["goal_detection_rate"] >= 0.85, figures
    assert figures["goal_false_frames"] == 0, figures
    assert figures["ball_detection_rate"] >= 0.9, figures


def test_the_boards_stand_behind_the_goal_and_a_posts_lower_part_before_them():
    """``boards=1``: white boards beyond the carpet behind each goal, as real frames of
    RoboCup 2009 showed them; seen from the field, the yellow posts' lower part stands before
    them, and the boards' white lies beside it."""
    uri = "sim://spl?scenario=walk-to-ball&seed=1&width=320&height=240&boards=1"
    with hal.open_camera(uri) as camera:
        frame = camera.capture()
    material = frame.truth.material
    boards = material == Material.BOARD
    assert boards.sum() > 2000
    rows = np.flatnonzero(boards.any(axis=1))
    posts = np.flatnonzero((material[rows] == Material.YELLOW_GOAL).any(axis=0))
    edges = np.setdiff1d(np.r_[posts - 1, posts + 1], posts)  # the columns beside them
    assert posts.size >= 8 and edges.size >= 4
    assert (material[rows][:, edges] == Material.BOARD).mean() > 0.5
    with pytest.raises(hal.CameraUriError, match="boards="):
        hal.open_camera("sim://spl?boards=2")


def test_posts_before_the_boards_behind_the_crowd_stand_on_their_feet_at_qvga(tinted_calibration):
    """``boards=1`` with the crowd, at 320x240 through the cast, as field B of RoboCup 2009
    showed it: the right post's lower part, seen before the white boards and partly behind a
    red robot, fades to no class with patches of yellow, and its columns end in the air;
    ``vision.goals.faded_foot`` finds its foot on the carpet below. In walk-to-ball's first 60
    frames, goals seen without the pose 19 -> 24; with the pose 54 either way, once that foot
    was bounded to ``base_rows`` below the last patch (read on into the dark carpet it was
    7-9 px too low, and those posts paired no more). Through the boards' white in the post's
    edge columns and specks of other classes (``faded_max_speckle``): 24 -> 32 without the
    pose, 55 -> 57 with it, posts on faded feet 5 -> 13."""
    ev, faded = walk_before_the_boards(tinted_calibration[1], TINT + "&width=320&height=240")
    assert faded >= 10, faded
    assert ev[True].goal_seen >= 56 and ev[False].goal_seen >= 30
    assert all(e.figures()["goal_false_frames"] == 0 for e in ev.values())


def walk_before_the_boards(calibrated, look: str) -> tuple[dict[bool, Evaluation], int]:
    """walk-to-ball's first 60 frames with ``boards=1`` and the crowd through ``look`` (URI
    parameters, the size among them), scored with the camera's pose and without it
    (``{pose: Evaluation}``), and in how many of them a post stood on its faded foot."""
    uri = "sim://spl?scenario=walk-to-ball&seed=1&boards=1" + look + CROWD
    pipeline = Pipeline(calibrated, track=False)
    ev, faded = {pose: Evaluation("walk-to-ball") for pose in (True, False)}, 0
    with hal.open_camera(uri) as camera:
        camera.apply(calibrated.camera)
        for _ in range(60):
            frame = camera.capture()
            for pose, evaluation in ev.items():
                detections = pipeline.process(frame.yuyv, frame.truth.camera_pose if pose else None)
                score_frame(evaluation, frame, detections, pipeline.profile.index_width)
                faded += pose and any(c.accepted and c.faded for c in detections.post_candidates)
    return ev, faded


def test_a_handler_before_a_post_hides_its_foot_and_the_post_stays_a_post():
    """``crowd=2``: a handler crouching in front of the yellow goal's left post, as people sat
    and knelt at the goals of RoboCup 2009's real frames, hides the post's lower half, so its
    columns end in the air above the carpet's edge. In goal-view's first 30 frames that post
    alone is in view: the goal was seen in none of them before ``vision.goals.stands_behind``,
    in all 30 after. With the pose, a post behind someone is placed by its top: no false goal
    either."""
    config = default_config()
    pipeline = Pipeline(config)
    uri = "sim://spl?scenario=goal-view&seed=1&sensor=nao-v3&crowd=2"
    ev, seen, hidden = None, 0, 0
    with hal.open_camera(uri) as camera:
        camera.apply(config.camera)
        for _ in range(30):
            frame = camera.capture()
            truth = frame.truth
            left = next(p for p in truth.posts if (p.goal, p.side) == ("yellow", "left"))
            u, v = (round(c) for c in left.base_px)
            if 0 <= u < 640 and 2 <= v < 482:  # its foot in view: just above, the handler
                hidden += truth.material[v - 2, u] == Material.SHIRT
            ev = ev or Evaluation(truth.scenario)
            detections = pipeline.process(frame.yuyv, truth.camera_pose)
            score_frame(ev, frame, detections)
            seen += any(g.colour == "yellow" for g in detections.goals)
    assert hidden >= 25
    assert seen >= 28, seen
    assert ev.figures()["goal_false_frames"] == 0


def test_a_red_robots_pads_in_the_balls_class_are_refused_by_their_hue(tinted_calibration):
    """On real frames of RoboCup 2009 the class a click on the ball proposes reached from 21
    down to -55 degrees of hue and 69 of value (field A: the ball's shaded half, its blurred
    rim), and a red NAO's knee and shoulder pads, the team's red 25-50 degrees to the red side
    of the ball through the cast, lay in it: round, ball-sized, against the white shell and the
    carpet, they passed every rule but the ball's own hue (``min_core``). ``crowd=1``'s red
    NAO has such pads; with the simulator's class reaching as far, they pass every other rule
    too, and that one refuses them while the ball stays."""
    _, calibrated = tinted_calibration
    ball_class = calibrated.colour("orange")
    reaching = replace(ball_class, hue=(305, ball_class.hue[1]), value=(69, ball_class.value[1]))
    config = replace(
        calibrated,
        colours=tuple(reaching if c.name == "orange" else c for c in calibrated.colours),
    )
    packaged = load_profile("nao-soccer")
    without = replace(packaged, ball=replace(packaged.ball, core_hue_span=0.0))
    pipelines = {
        "with": Pipeline(config, track=False),
        "without": Pipeline(config, without, track=False),
    }
    pads = {name: 0 for name in pipelines}
    refused = balls = 0
    with hal.open_camera("sim://spl?scenario=walk-to-ball&seed=2" + TINT + CROWD) as camera:
        camera.apply(config.camera)
        for _ in range(30):
            frame = camera.capture()
            material = frame.truth.material
            for name, pipeline in pipelines.items():
                found = pipeline.process(frame.yuyv)
                for c in found.ball_candidates:
                    on_pad = _material_at(material, c.centre) == Material.RED_MARKER
                    pads[name] += on_pad and c.accepted
                    refused += name == "with" and on_pad and c.rejected_by == "min_core"
                if name == "with" and found.ball is not None:
                    balls += _material_at(material, found.ball.centre) == Material.BALL
    assert pads["without"] >= 5, pads
    assert pads["with"] == 0 and refused >= pads["without"], (pads, refused)
    assert balls == 30


def _material_at(material: np.ndarray, centre: tuple[float, float]) -> int:
    """What the frame shows at an index-image point (the index image is half the frame)."""
    h, w = material.shape
    return material[min(round(2 * centre[1]), h - 1), min(round(2 * centre[0]), w - 1)]


@pytest.mark.parametrize("crowd", ["", "&crowd=1"])
def test_a_ball_before_a_person_at_the_carpets_edge_is_found(tinted_calibration, crowd):
    # Real frames of RoboCup 2009: balls before a person's legs or a robot's feet at the
    # carpet's far edge, their rings half on those and half on the carpet in their shadow,
    # which no class holds (`ball-at-edge`; and in one frame of 120 a ball touched the carpet
    # across its blurred edge at a pixel or two only). Judged by the whole ring, and by the
    # roundness of those pixels, 87-90 % of these balls were found (seed 2).
    _, calibrated = tinted_calibration
    uri = "sim://spl?scenario=ball-at-edge&seed=2" + TINT + crowd
    figures = evaluate(Pipeline(calibrated, track=False), uri, 60).figures()
    assert figures["ball_detection_rate"] >= 0.95, figures
    assert figures["ball_false_positives_per_frame"] == 0.0, figures


@pytest.mark.parametrize("look", ["tint", "real chroma"])
def test_the_steps_field_class_holds_as_little_of_the_hall_as_on_real_frames(request, look):
    """Real frames of RoboCup 2009: above the carpet's far edge the hall's saturation was 0.53
    of the carpet's (its 90th percentile below the carpet's 10th), and the field class the
    page's steps made held 0.2-0.8 % of it. The simulator's curtains, as saturated as 0.8 of
    the carpet, were 4.7 % of them in that class through ``nao-v3`` and 13 % through
    ``nao-v3-chroma``: a field boundary climbing the hall there, which real frames did not
    show."""
    if look == "tint":
        look, calibrated = TINT, request.getfixturevalue("tinted_calibration")[1]
    else:
        look, calibrated = REAL_CHROMA, request.getfixturevalue("real_chroma_calibration")
    pipeline = Pipeline(calibrated, track=False)
    field = calibrated.colour("green").mask
    held, hall, saturation = 0, 0, {Material.WALL: [], Material.CARPET: []}
    for scenario in ("walk-to-ball", "no-ball"):
        with hal.open_camera(f"sim://spl?scenario={scenario}&seed=2" + look) as camera:
            camera.apply(calibrated.camera)
            for i in range(30):
                frame = camera.capture()
                if i % 5:
                    continue
                index = pipeline.process(frame.yuyv, keep_index=True).index
                material = frame.truth.material
                k = material.shape[0] // frame.yuyv.shape[0]
                shown = material[::k, ::k]  # what each frame pixel shows
                step = shown.shape[0] // index.shape[0]
                walls = shown[::step, ::step] == Material.WALL
                held += int((index[walls] & field != 0).sum())
                hall += int(walls.sum())
                _, hsv = frame_yuv_hsv(frame.yuyv)
                for kind, values in saturation.items():
                    values.append(hsv[..., 1][shown == kind])
    assert hall > 10_000 and held / hall <= 0.01, held / hall
    wall, carpet = (np.median(np.concatenate(v)) for v in saturation.values())
    assert 0.5 <= wall / carpet <= 0.7, (wall, carpet)


def test_a_far_ball_beyond_a_laptop_at_the_images_side_edge_is_found(tinted_calibration):
    # Real frames of RoboCup 2009: a laptop on the carpet out to the image's side edge hid the
    # carpet from its foot up to a thin band of its far part, where a far ball lay; the field
    # boundary came down to the laptop's foot, and the ball above it was off the field
    # (`ball-beyond-laptop`, on each side edge in turn: 0 of its balls found, seed 3). Carried
    # over the notch where the carpet shows above it (`side_notch_min_rise`), all of them.
    _, calibrated = tinted_calibration
    uri = "sim://spl?scenario=ball-beyond-laptop&seed=3" + TINT
    profile = load_profile("nao-soccer")
    with_rule, without = (
        evaluate(
            Pipeline(calibrated, replace(profile, ball=replace(profile.ball, **rise)), track=False),
            uri,
            60,
        ).figures()
        for rise in ({}, {"side_notch_min_rise": 1000.0})
    )
    assert with_rule["ball_detection_rate"] >= 0.95, with_rule
    assert with_rule["ball_false_positives_per_frame"] == 0.0, with_rule
    assert without["ball_detection_rate"] <= 0.5, without


#: The cast at 320x240 through the sensor with the real frames' chroma noise
#: (``hal.sim.sensor``'s ``nao-v3-chroma``: twice ``nao-v3``'s, running down the columns).
REAL_CHROMA = TINT.replace("nao-v3", "nao-v3-chroma") + "&width=320&height=240"


@pytest.fixture(scope="module")
def real_chroma_calibration():
    return calibrate_through(REAL_CHROMA)[1]


@pytest.mark.parametrize("crowd, goals", [("", 0.95), (CROWD, 0.85)])
def test_through_the_real_chroma_noise_the_steps_bring_the_detectors_back(
    real_chroma_calibration, crowd, goals
):
    # calibrated on its own frames: all of the walk's goals and balls, 90 % of the goals
    # with the crowd, nothing false
    uri = "sim://spl?scenario=walk-to-ball&seed=2" + REAL_CHROMA + crowd
    figures = evaluate(Pipeline(real_chroma_calibration), uri, 30).figures()
    assert figures["ball_detection_rate"] >= 0.95, figures
    assert figures["ball_false_positives_per_frame"] == 0.0, figures
    assert figures["goal_detection_rate"] >= goals, figures
    assert figures["goal_false_frames"] == 0, figures


def test_through_the_real_chroma_noise_posts_before_the_boards_stand_on_their_feet(
    real_chroma_calibration,
):
    """The walk before the boards through ``nao-v3-chroma`` at 320x240: the chroma noise of
    the real frames dots each post's faded part with specks of other classes, which ended
    every column they fell in (posts on faded feet 0 of 60, goals seen without the pose 17);
    a speck one row long no more does (``faded_max_speckle``: 4, and 21; with the pose 51 ->
    52). Without the pose 5 of its frames showed a false goal, the crowd's jeans seen sky-blue
    behind a robot, narrow columns of them left as a post behind something. The noise breaks
    the edge columns of posts and garments alike, their runs ending short of the middle
    ones': read over all its own columns (``vision.goals.own_columns``), a post stands apart
    from its colour and the jeans are too wide (with the pose 52 -> 56, false goals without
    it 5 -> 0, as on field B of RoboCup 2009)."""
    ev, faded = walk_before_the_boards(real_chroma_calibration, REAL_CHROMA)
    assert faded >= 3, faded
    assert ev[True].goal_seen >= 55 and ev[False].goal_seen >= 20
    assert all(e.figures()["goal_false_frames"] == 0 for e in ev.values())


def test_through_the_real_chroma_noise_the_neighbours_goal_is_no_goal(real_chroma_calibration):
    """Through ``nao-v3-chroma`` the neighbouring field's sky-blue goal, 4.6-5.1 m away and
    2.1-2.5 m aside, stands on the floor beyond this field's carpet, its foot above the
    carpet's far edge (``min_carpet``). While the curtains were as saturated as 0.8 of the
    carpet (the real frames' hall: 0.53), the green class the steps make from the noisier
    carpet held 13 % of them, which lifted that edge above the goal's foot: a lone post with
    its width where it stands, false goals in 4 of these 30 frames (none through ``nao-v3``),
    as the neighbour's goal beyond the boards was on the real frames."""
    uri = "sim://spl?scenario=ball-at-post&seed=2" + REAL_CHROMA + CROWD
    figures = evaluate(Pipeline(real_chroma_calibration), uri, 30).figures()
    assert figures["goal_false_frames"] == 0, figures


#: ``REAL_CHROMA`` through the real frames' lens too (``hal.sim.sensor.REAL_LENS_SHADING``).
REAL_LENS = REAL_CHROMA + f"&shading={REAL_LENS_SHADING}"


@pytest.mark.xfail(strict=True, reason="the lens's dark corners make false goals of the crowd")
def test_through_the_real_lens_the_walk_before_the_boards_shows_no_false_goal():
    """Known not to hold yet: through the real frames' lens shading as well as their chroma
    noise, with the steps scripted on frames of that look, the boards walk with the crowd
    shows a false goal in 2 of its 60 frames without the camera's pose (none with it, none
    without the shading): the jeans of the person behind the yellow goal, darker toward the
    image's side, turn sky-blue and stand as a post behind the boards (``stands_behind``).
    Real frames showed a false goal in at most 1.2 % of a field's frames."""
    calibrated = calibrate_through(REAL_LENS)[1]
    ev, _ = walk_before_the_boards(calibrated, REAL_LENS)
    assert all(e.figures()["goal_false_frames"] == 0 for e in ev.values())
