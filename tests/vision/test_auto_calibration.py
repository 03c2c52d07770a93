"""*auto: all*: every class from one frozen frame, no click (vision.serve.auto_calibration)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import hal
from tests.vision.serving import blind_start, calibrate_on_a_frozen_frame
from tests.vision.test_detection import MASK
from tests.vision.test_goals import before_the_boards
from vision.colorspace import rgb_to_yuyv
from vision.config import default_config, load_config
from vision.evaluation.evaluate import evaluate
from vision.goals import Goal, GoalPost, PostCandidate
from vision.pipeline import Detections, Pipeline
from vision.profile import load_profile
from vision.serve.auto_calibration import (
    NARROW_SPANS,
    _best_post,
    _empty,
    _goal_share,
    _narrow_windows,
    _post_class,
    propose_all,
)
from vision.serve.server_requests import Malformed, parse_request

ROLES = ("orange", "green", "white", "yellow", "sky_blue")


def frame_of(uri: str) -> hal.Frame:
    with hal.open_camera(uri) as camera:
        camera.apply(default_config().camera)
        for _ in range(3):
            frame = camera.capture()
    return frame


def test_one_press_on_one_frame_finds_the_ball_and_the_goal_elsewhere(tmp_path):
    """Through the protocol, as the page's button does: a config none of whose five classes
    sees anything, one frozen frame of a robot walking to the ball with the yellow goal in
    view, *auto: all*, save. The file finds every ball and goal of another walk, with no false
    one; the start found none. On the harder nao-v3 sensor (the default one: the same figures,
    measured while developing)."""
    sensor = "nao-v3"
    wrong = blind_start(ROLES)
    path = tmp_path / "field.toml"
    uri = f"sim://spl?scenario=walk-to-ball&seed=3&sensor={sensor}"
    (reply,) = calibrate_on_a_frozen_frame(uri, wrong, path, [{"type": "auto", "what": "all"}])
    assert reply["ok"], reply
    assert {c["name"] for c in reply["classes"]} == set(ROLES)
    assert reply["found"]["orange"].startswith("the ball at")
    assert reply["found"]["yellow"].startswith("the post in columns")
    elsewhere = f"sim://spl?scenario=walk-to-ball&seed=1&sensor={sensor}"
    before = evaluate(Pipeline(wrong), elsewhere, 10).figures()
    after = evaluate(Pipeline(load_config(path)), elsewhere, 40).figures()
    assert before["ball_detection_rate"] == 0.0 and before["goal_detection_rate"] == 0.0
    assert after["ball_detection_rate"] >= 0.9
    assert after["ball_false_positives_per_frame"] == 0.0
    assert after["goal_detection_rate"] >= 0.9 and after["goal_false_frames"] == 0


def test_what_it_does_not_find_it_names_and_leaves_empty():
    """A frame with no goal in view: the posts' classes are not guessed. Each holds nothing
    (kept as it was, a class made for another camera may hold this one's carpet, which then
    gives way to it: posts everywhere), and the reply says to drag a rectangle."""
    frame = frame_of("sim://spl?scenario=lighting-step&seed=3")
    proposal = propose_all(blind_start(ROLES), load_profile("nao-soccer"), frame.yuyv)
    by_name = {c.name: c for c in proposal.classes}
    assert proposal.found["orange"].startswith("the ball at")
    for colour in ("yellow", "sky_blue"):
        assert "drag a rectangle" in proposal.found[colour]
        assert by_name[colour].saturation == (255, 255) and by_name[colour].value == (0, 0)


def hall_behind_a_post(hall_rgb: tuple[int, int, int]) -> np.ndarray:
    """A 320x240 frame: teal carpet from row 90 with a white line, a hall of ``hall_rgb``
    above it, and a sky-blue post (hue about 220 degrees) in columns 150-159 from row 20 to
    its foot on the carpet at row 150."""
    rgb = np.zeros((240, 320, 3), dtype=np.uint8)
    rgb[:90] = hall_rgb
    rgb[90:] = (30, 120, 90)  # the carpet
    rgb[190:196] = (200, 200, 200)  # a line across it
    rgb[20:151, 150:160] = (20, 60, 140)  # the post
    return rgb_to_yuyv(rgb)


def test_a_post_the_wide_class_sees_as_part_of_the_hall_is_found_in_a_narrower_hue():
    """Field C of RoboCup 2009: through the teal cast the hall behind a sky-blue post was
    bluish too, the wide sky-blue window held both, and the post was part of one patch with
    the hall: no post. A window of that hue range 20-40 degrees wide holds the post alone; the
    class set from it is kept, for classified with it the frame shows its goal again."""
    profile = load_profile("nao-soccer")
    bluish = hall_behind_a_post((40, 110, 140))  # hue about 198 degrees, in the wide window
    proposal = propose_all(blind_start(ROLES), profile, bluish)
    assert proposal.found["sky_blue"] == "the post in columns 150-159", proposal.found
    sky = next(c for c in proposal.classes if c.name == "sky_blue")
    assert 200 < sky.hue[0] <= sky.hue[1] < 245, sky
    start = blind_start(ROLES)
    by_name = {c.name: c for c in proposal.classes}
    config = replace(start, colours=tuple(by_name.get(c.name, c) for c in start.colours))
    found = Pipeline(config, profile, track=False).process(bluish)
    assert [g.colour for g in found.goals] == ["sky_blue"]
    # a hall no wide class holds: the wide class alone finds the post, as before
    grey = hall_behind_a_post((90, 90, 90))
    assert propose_all(blind_start(ROLES), profile, grey).found["sky_blue"] == (
        "the post in columns 150-159"
    )


def test_a_posts_class_is_kept_only_where_the_frame_shows_its_goal_again():
    """On field A of RoboCup 2009 narrower windows found a leg in jeans shaped like a post; the
    class set from it found no goal in the frame, where a true post's class finds its goal and
    holds little but that post."""
    profile = load_profile("nao-soccer")
    frame = hall_behind_a_post((90, 90, 90))
    start = blind_start(ROLES)
    by_name = {c.name: c for c in propose_all(start, profile, frame).classes}
    config = replace(start, colours=tuple(by_name.get(c.name, c) for c in start.colours))
    assert _goal_share(config, profile, frame, "sky_blue") > 0.9
    nothing = replace(
        config,
        colours=tuple(_empty(c) if c.name == "sky_blue" else c for c in config.colours),
    )
    assert _goal_share(nothing, profile, frame, "sky_blue") is None


def test_narrower_windows_lie_inside_the_wide_one_wrapping_or_not():
    for wide in ((185, 255), (300, 45)):
        arc = (wide[1] - wide[0]) % 360
        for lo, hi in _narrow_windows(wide):
            assert (hi - lo) % 360 in NARROW_SPANS
            assert (lo - wide[0]) % 360 + (hi - lo) % 360 <= arc


def test_the_request_is_one_of_the_protocol():
    assert parse_request('{"type": "auto", "what": "all"}')["what"] == "all"
    with pytest.raises(Malformed, match="field, white, ball or all"):
        parse_request('{"type": "auto", "what": "goal"}')


def test_a_posts_class_is_set_from_its_coloured_part_not_its_faded_foot():
    """A post whose lower part faded before the boards (``PostCandidate.faded``) keeps a few
    patches of the class there, of a greyer colour: the class is set from the part above."""
    index = before_the_boards()
    hsv = np.zeros((*index.shape, 3), dtype=np.int16)  # (as frame_yuv_hsv gives it)
    hsv[...] = (50, 200, 160)  # the post's colour above, and the patches below greyer
    hsv[31:50] = (100, 60, 90)
    post = PostCandidate(
        "yellow", 40, 45, 5, 49, 35.0, 9.0, False, 7.5, 1.0, 1.0, None, True, faded=19
    )
    colour = default_config().colour("yellow")
    proposed = _post_class(colour, hsv, index, MASK["yellow"], post, 1.0)
    assert proposed is not None and proposed.hue[0] <= 50 <= proposed.hue[1] < 100
    unfaded = _post_class(colour, hsv, index, MASK["yellow"], replace(post, faded=0), 1.0)
    assert unfaded is not None and unfaded.hue[1] >= 100  # (what it took in without it)


def test_of_a_goals_post_split_in_two_the_half_whose_colour_reaches_its_foot_sets_the_class():
    """Field B of RoboCup 2009: a post before a dark curtain above and the boards below
    grouped into two halves side by side; the goal took the taller, whose lower part faded
    before the boards, and its class saw 11.5 % of the field's goals, the other's 40.4 %."""

    def post(x0, x1, top, base, faded=0):
        return PostCandidate(
            "yellow", x0, x1, top, base, 1.0, 1.0, False, 20.0, 1.0, 1.0, None, True, faded=faded
        )

    faded, whole, apart = (
        post(160, 163, 76, 180, faded=22),
        post(164, 167, 102, 179),
        post(200, 203, 10, 150),
    )
    goal = Goal("yellow", (GoalPost("yellow", (161.5, 180.0), 300),), (161.5, 180.0))
    found = Detections(ball=None, goals=(goal,), post_candidates=[faded, whole, apart])
    assert _best_post(found, "yellow") is whole  # (not the one apart from the goal's post)
    found = Detections(ball=None, goals=(goal,), post_candidates=[faded, apart])
    assert _best_post(found, "yellow") is faded  # where it is all there is
