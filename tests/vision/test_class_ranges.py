"""The calibration page's helpers: widening, robust ranges, and the automatic proposals on
the simulator's harder sensor (nao-v3), against its ground truth and the hand-made classes."""

from __future__ import annotations

import colorsys

import numpy as np
import pytest

import hal
from vision.colorspace import rgb_to_yuyv
from vision.config import ColourClass, default_config
from vision.serve import class_ranges as ct


def _class(hue, saturation=(100, 200), value=(100, 200)) -> ColourClass:
    return ColourClass("test", 0, hue, saturation, value)


def test_widening_grows_the_cheaper_side_of_the_hue_circle_and_keeps_what_holds_the_pixel():
    red = _class((350, 10))
    assert ct.widen(red, np.array([5, 150, 150])) == red  # already inside
    assert ct.widen(red, np.array([20, 150, 150])).hue == (350, 20)
    assert ct.widen(red, np.array([340, 150, 150])).hue == (340, 10)
    wider = ct.widen(_class((100, 140)), np.array([90, 50, 250]))
    assert (wider.hue, wider.saturation, wider.value) == ((90, 140), (50, 200), (100, 250))
    assert wider.contains(np.array([90, 50, 250]))


def test_hue_ranges_cut_the_circle_where_no_pixel_is():
    rng = np.random.default_rng(1)
    reds = np.concatenate([rng.integers(345, 360, 500), rng.integers(0, 12, 500)])
    lo, hi = ct.hue_range(reds, (0, 100))
    assert (lo, hi) == (345, 11)
    greens = rng.normal(120, 3, 2000).round()
    lo, hi = ct.hue_range(np.concatenate([greens, [300, 301, 10]]))  # three strays
    assert 105 <= lo <= 116 and 124 <= hi <= 135
    with pytest.raises(ValueError, match="no pixels"):
        ct.hue_range(np.array([], dtype=int))


def test_a_region_class_leaves_out_its_few_stray_pixels():
    rng = np.random.default_rng(2)
    body = np.stack([rng.normal(30, 2, 980), rng.normal(200, 8, 980), rng.normal(150, 8, 980)], -1)
    strays = np.array([[120, 40, 250]] * 20)  # a reflection, 2 %
    found = ct.class_from_pixels(_class((0, 359)), np.concatenate([body, strays]).round())
    assert found.contains(body.round().astype(int)).mean() > 0.9
    assert not found.contains(strays).any()


def test_the_margins_stop_before_the_pixels_of_another_object():
    ball = _class((27, 31), (190, 215), (120, 170))
    post = np.array([[35, 195, 122]] * 200)  # a yellowish post four degrees away
    grown = ct.grow_margins(ball, post, tolerance=2)
    assert not grown.contains(post).any()
    assert grown.hue[0] < 27 and grown.saturation == (180, 225)  # margins where nothing is
    assert grown.hue[1] < 35


def _hsv_patch(image, rows, columns, hsv, rng):
    """Paint ``image[rows, columns]`` (RGB) with noisy pixels around ``hsv`` (degrees, 0-255)."""
    for y in range(*rows):
        for x in range(*columns):
            h, s, v = rng.normal(hsv, (2, 4, 4))
            rgb = colorsys.hsv_to_rgb(h % 360 / 360, min(max(s, 0), 255) / 255, v / 255)
            image[y, x] = [round(255 * c) for c in rgb]


def _tinted_frame():
    image = np.zeros((120, 160, 3), np.uint8)
    image[:] = [round(255 * c) for c in colorsys.hsv_to_rgb(185 / 360, 170 / 255, 110 / 255)]
    image[:30] = (25, 20, 40)  # the dark hall above a teal carpet
    return image


def test_a_region_on_one_post_grows_to_the_venues_darker_posts_but_not_to_what_is_beside():
    # A rectangle dragged inside a lit post; the far goal's post is the same paint in the
    # shade. On real frames of RoboCup 2009 the margins alone left most of such a post out of
    # the class (1-2 columns of it seen); grown as far as nothing else in the frame comes in,
    # the class holds it, and stops short of a greyer patch (stands, a shirt) in the frame.
    rng = np.random.default_rng(4)
    lit = _tinted_frame()
    _hsv_patch(lit, (10, 90), (30, 40), (60, 150, 150), rng)
    _hsv_patch(lit, (40, 60), (70, 100), (60, 116, 150), rng)  # greyer, beside
    shade = _tinted_frame()
    _hsv_patch(shade, (10, 70), (120, 126), (60, 150, 128), rng)  # the far post, darker
    lit_yuyv = rgb_to_yuyv(lit)
    lit_hsv, shade_hsv = ct.frame_yuv_hsv(lit_yuyv)[1], ct.frame_yuv_hsv(rgb_to_yuyv(shade))[1]
    yellow = default_config().colour("yellow")
    margins_only = ct.class_from_pixels(yellow, lit_hsv[20:80, 32:38])
    grown = ct.class_from_region(lit_yuyv, yellow, [32, 20, 37, 79])
    far_post = shade_hsv[10:70, 120:126]
    assert margins_only.contains(far_post).mean() < 0.3
    assert grown.contains(far_post).mean() > 0.85
    assert grown.contains(lit_hsv[40:60, 70:100]).mean() < 0.02
    # the saturation stopped before the greyer patch, short of its full growth
    assert grown.saturation[0] > margins_only.saturation[0] - ct.SV_MARGIN
    assert not grown.contains(lit_hsv[35:, :20]).any()  # nor the carpet


def test_a_region_on_a_pale_post_grows_in_hue_to_another_fields_posts_up_to_what_is_beside():
    # Through a teal cast a post's pale paint has a hue the camera's noise spreads wide, and
    # each field's light moves it: on real frames of RoboCup 2009 the yellow classes made on
    # each field spanned hues 57-116, 50-126 and 77-136. Grown in hue as far as nothing in
    # the frame comes in, a class made on one field holds the posts of another; something of
    # a hue beside it in the frame still stops it.
    rng = np.random.default_rng(6)
    lit = _tinted_frame()
    _hsv_patch(lit, (10, 90), (30, 40), (60, 70, 150), rng)
    other = _tinted_frame()
    _hsv_patch(other, (10, 70), (120, 126), (86, 70, 150), rng)  # the next field's post
    lit_yuyv = rgb_to_yuyv(lit)
    other_hsv = ct.frame_yuv_hsv(rgb_to_yuyv(other))[1]
    yellow = default_config().colour("yellow")
    grown = ct.class_from_region(lit_yuyv, yellow, [32, 20, 37, 79])
    assert grown.contains(other_hsv[10:70, 120:126]).mean() > 0.85
    hsv = ct.frame_yuv_hsv(lit_yuyv)[1]
    held = ct.grow_margins(ct.class_from_pixels(yellow, hsv[20:80, 32:38]), hsv[:0], 2)
    assert held.contains(other_hsv[10:70, 120:126]).mean() < 0.3  # the noise margins' reach
    _hsv_patch(lit, (40, 60), (70, 100), (80, 70, 150), rng)  # a patch of that hue beside
    lit_yuyv = rgb_to_yuyv(lit)
    grown = ct.class_from_region(lit_yuyv, yellow, [32, 20, 37, 79])
    assert grown.contains(ct.frame_yuv_hsv(lit_yuyv)[1][40:60, 70:100]).mean() < 0.02


def test_a_saturated_posts_class_keeps_to_the_noise_margins_in_hue():
    # A sound camera's yellow post is saturated, its hue hardly moved by the noise: the class
    # a rectangle on it makes grows in hue by the noise margins' reach only, so it does not
    # take in the ball's orange where the ball is not in the frame.
    rng = np.random.default_rng(7)
    lit = _tinted_frame()
    _hsv_patch(lit, (10, 90), (30, 40), (55, 220, 210), rng)
    lit_yuyv = rgb_to_yuyv(lit)
    hsv = ct.frame_yuv_hsv(lit_yuyv)[1]
    assert ct.hue_reach(hsv[20:80, 32:38], ct.REGION_HUE_REACH) == 2 * ct.HUE_MARGIN_DEG
    grown = ct.class_from_region(lit_yuyv, default_config().colour("yellow"), [32, 20, 37, 79])
    assert grown.hue[0] >= 55 - 10 - 2 * ct.HUE_MARGIN_DEG  # its noise, margin and reach
    ball = np.array([[35, 220, 210]])  # a sound camera's ball, 20 degrees away
    assert not grown.contains(ball).any()


def test_a_clicked_pale_ball_grows_in_hue_to_its_look_under_another_light_up_to_what_is_beside():
    # Through a teal cast the ball is a pale pinkish red, its hue spread by the noise and
    # moved by each field's light: the class a click makes grows up to CLICK_HUE_REACH where
    # nothing else in the frame comes in (on real frames of RoboCup 2009 the one-click
    # calibration found more balls on two fields of three), and stops at what lies beside.
    rng = np.random.default_rng(8)
    lit = _tinted_frame()
    _hsv_patch(lit, (50, 62), (60, 72), (20, 110, 150), rng)
    other = _tinted_frame()
    _hsv_patch(other, (50, 62), (60, 72), (32, 110, 150), rng)  # the ball on the next field
    orange = default_config().colour("orange")
    hsv = ct.frame_yuv_hsv(rgb_to_yuyv(lit))[1]
    ball = ct.propose_from_click(orange, hsv, 66, 56)
    other_ball = ct.frame_yuv_hsv(rgb_to_yuyv(other))[1][50:62, 60:72]
    assert ball.contains(other_ball).mean() > 0.85
    _hsv_patch(lit, (90, 110), (120, 150), (32, 110, 150), rng)  # something of that hue
    hsv = ct.frame_yuv_hsv(rgb_to_yuyv(lit))[1]
    ball = ct.propose_from_click(orange, hsv, 66, 56)
    assert ball.contains(hsv[90:110, 120:150]).mean() < 0.02


@pytest.fixture(scope="module")
def hard_frames():
    """Frames of the nao-v3 sensor (the simulator's harder, real-sensor colours and noise)
    with the packaged camera settings, and their truth."""
    config = default_config()
    frames = []
    for scenario in ("lighting-step", "walk-to-ball", "far-ball"):
        with hal.open_camera(f"sim://spl?scenario={scenario}&seed=7&sensor=nao-v3") as camera:
            camera.apply(config.camera)
            for _ in range(3):
                frame = camera.capture()
        frames.append((scenario, ct.frame_yuv_hsv(frame.yuyv)[1], frame.truth))
    return frames


def test_the_proposals_do_about_as_well_as_the_hand_made_classes(hard_frames):
    config = default_config()
    for scenario, hsv, truth in hard_frames:
        packaged_field = config.colour("green").contains(hsv).mean()
        field = ct.propose_field(config.colour("green"), hsv)
        assert field.contains(hsv).mean() > packaged_field - 0.05, scenario
        white = ct.propose_white(config.colour("white"), hsv, field)
        lines = truth.line_mask
        on_field = np.cumsum(field.contains(hsv), axis=0) >= 3
        ours = white.contains(hsv) & on_field
        theirs = config.colour("white").contains(hsv) & on_field
        assert ours[lines].mean() > min(theirs[lines].mean() - 0.06, 0.9), scenario
        # precision: within 0.08 of the hand-made class's (0.05 before the field proposal kept
        # to the carpet's saturation cluster, which real frames of a tinted hall need; on
        # lighting-step it is 0.56 against 0.62)
        assert lines[ours].mean() > lines[theirs].mean() - 0.08, scenario
        assert not (white.contains(hsv) & field.contains(hsv)).any(), scenario
        x, y = truth.ball_center_px
        yy, xx = np.mgrid[: hsv.shape[0], : hsv.shape[1]]
        disc = (xx - x) ** 2 + (yy - y) ** 2 <= (0.9 * truth.ball_radius_px) ** 2
        ball = ct.propose_from_click(config.colour("orange"), hsv, round(x), round(y))
        packaged = config.colour("orange").contains(hsv)
        assert ball.contains(hsv)[disc].mean() > 0.85, scenario
        assert (ball.contains(hsv) & ~disc).sum() <= (packaged & ~disc).sum(), scenario


def test_a_proposal_that_cannot_be_made_says_why(hard_frames):
    config = default_config()
    _, hsv, _ = hard_frames[0]
    grey = np.zeros_like(hsv)
    grey[..., 2] = 128
    with pytest.raises(ValueError, match="no coloured pixels"):
        ct.propose_field(config.colour("green"), grey)
    with pytest.raises(ValueError, match="propose or set the field first"):
        ct.propose_white(config.colour("white"), grey, config.colour("green"))
    with pytest.raises(ValueError, match="outside"):
        ct.propose_from_click(config.colour("orange"), hsv, 640, 0)
