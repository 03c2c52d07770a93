"""The calibration page's steps, scripted as a user clicks them, from labelled frames.

The README's "Calibrating a field, step by step" (steps 4 to 7) on frames whose balls are
labelled and whose posts have a rectangle dragged inside them, without a browser: the same
``vision.serve.class_ranges`` calls the page's buttons make, each change checked by the config
file's own validator (``LiveCalibration``), so a benchmark or a test can score what a user
would get from the proposals and a few clicks, and no range is set by hand:

1. *auto: field* and *auto: white* on the frame that shows the carpet most plainly: a user
   ticks *the class alone*, and where jeans or the stands turn green too, freezes another
   frame and presses *auto: field* again; scripted, of the frames looked through
   (``field_frames``, by default the ball frames), the one whose field proposal is the
   narrowest in hue and saturation (``_plainest_field``); then, on the first frame with a
   fully visible ball, *auto: ball* with a click on the ball's centre;
2. on that frame and, as the README's step 6 says, on one with the ball in shadow and one
   with it far away (``choose_ball_frames``): a shift-click (widen) on each of up to
   ``clicks_per_frame`` ball pixels the class still misses, the one nearest the ball's
   centre first, as a user hovers over the ball's grey holes in *the class alone*; only the
   ball's inner disc (``CLICK_RADIUS`` of its radius) is clicked, since its rim blends with
   the carpet, and only pixels that still look like the ball (a hue within ``CLICK_HUE_DEG``
   of the class's range: a user clicks an orange or brownish hole, not a teal-grey
   reflection);
3. for each goal colour, a rectangle dragged inside one post (``class_from_region``).

At another field of the same venue, ``reread_carpet`` takes the calibration made there and does
step 1 alone on the new field's frames: the carpet and the lines read again, no click, the
ball's and the posts' classes kept.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from vision.config import ColourClass, Config
from vision.serve.class_ranges import (
    CLICK_HUE_DEG,
    class_from_region,
    frame_yuv_hsv,
    propose_field,
    propose_from_click,
    propose_white,
    widen,
)
from vision.serve.live_calibration import LiveCalibration

#: Share of a labelled ball's radius a user's clicks keep within.
CLICK_RADIUS = 0.6


@dataclass(frozen=True, slots=True)
class BallFrame:
    """A frame (YUYV bytes) and the centres and radii of the fully visible balls in it,
    in frame pixels."""

    yuyv: np.ndarray
    balls: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True, slots=True)
class PostRegion:
    """A rectangle ``[x0, y0, x1, y1]`` (frame pixels) dragged inside a post of ``colour``."""

    colour: str
    yuyv: np.ndarray
    rect: tuple[int, int, int, int]


@dataclass
class ScriptedCalibration:
    """What the script did and the configuration it ended with."""

    config: Config
    steps: list[str] = field(default_factory=list)
    frames_used: int = 0


def _disc(shape: tuple[int, ...], x: float, y: float, r: float) -> np.ndarray:
    rows, cols = np.ogrid[: shape[0], : shape[1]]
    inside: np.ndarray = (cols - x) ** 2 + (rows - y) ** 2 <= r * r
    return inside


def _hue_near(hsv: np.ndarray, colour: ColourClass) -> np.ndarray:
    """Pixels whose hue lies within ``CLICK_HUE_DEG`` of ``colour``'s hue range."""
    lo, hi = colour.hue
    span = (hi - lo) % 360
    off_low = (lo - hsv[..., 0].astype(np.int32)) % 360  # degrees below the range's start
    off_high = (hsv[..., 0].astype(np.int32) - hi) % 360  # degrees past its end
    inside = ((hsv[..., 0].astype(np.int32) - lo) % 360) <= span
    near: np.ndarray = inside | (off_low <= CLICK_HUE_DEG) | (off_high <= CLICK_HUE_DEG)
    return near


def _ball_brightness(frame: BallFrame) -> float:
    """The median brightness (HSV value) of the inner discs of a frame's balls."""
    _, hsv = frame_yuv_hsv(frame.yuyv)
    inside = np.zeros(hsv.shape[:2], dtype=bool)
    for x, y, r in frame.balls:
        inside |= _disc(hsv.shape, x, y, max(r * CLICK_RADIUS, 1.0))
    return float(np.median(hsv[..., 2][inside])) if inside.any() else 255.0


def choose_ball_frames(frames: Sequence[BallFrame], count: int = 3) -> list[BallFrame]:
    """The frames a user freezes for the ball, of ``frames`` (each with a fully visible
    ball, in the order of the recording): the first; then, as the README's step 6 says, the
    one whose ball lies in the deepest shadow and the one whose ball is furthest (smallest);
    then the next ones in order, up to ``count``."""
    if not frames:
        return []
    chosen = [0]
    darkest = min(range(len(frames)), key=lambda k: _ball_brightness(frames[k]))
    smallest = min(range(len(frames)), key=lambda k: min(b[2] for b in frames[k].balls))
    for k in (darkest, smallest, *range(len(frames))):
        if len(chosen) >= count:
            break
        if k not in chosen:
            chosen.append(k)
    return [frames[k] for k in chosen]


def _plainest_field(
    colour: ColourClass, frames: Sequence[BallFrame]
) -> tuple[int, ColourClass, np.ndarray]:
    """Of the frames' field proposals, the narrowest in hue times saturation: where the carpet
    fills the frame, its class holds the carpet alone; where legs or cables fill much of it,
    their colours stretch the class. Its frame's number, the class and the frame's HSV."""
    best: tuple[int, ColourClass, np.ndarray] | None = None
    best_size = np.inf
    for k, frame in enumerate(frames):
        _, hsv = frame_yuv_hsv(frame.yuyv)
        field = propose_field(colour, hsv)
        size = ((field.hue[1] - field.hue[0]) % 360 + 1) * (
            field.saturation[1] - field.saturation[0] + 1
        )
        if size < best_size:
            best, best_size = (k, field, hsv), size
    assert best is not None
    return best


def _carpet_steps(
    cal: LiveCalibration,
    frames: Sequence[BallFrame],
    roles: Mapping[str, str],
    out: ScriptedCalibration,
) -> int:
    """Step 1's *auto: field* and *auto: white* on the plainest of ``frames`` (into ``cal``,
    the steps into ``out``); which frame that was."""
    k, field, hsv = _plainest_field(cal.colour(roles["field"]), frames)
    cal.change(field)
    out.steps.append(f"auto: field (frame {k})")
    cal.change(propose_white(cal.colour(roles["white"]), hsv, cal.colour(roles["field"])))
    out.steps.append(f"auto: white (frame {k})")
    return k


def reread_carpet(
    config: Config, frames: Sequence[BallFrame], roles: Mapping[str, str]
) -> ScriptedCalibration:
    """``config`` (a calibration made on another field of the venue) with the carpet and the
    lines read again on this field: *auto: field* and *auto: white* on the plainest of
    ``frames``, no click. The ball's and the posts' classes stay as they were made."""
    if not frames:
        raise ValueError("re-reading the carpet needs a frame of the field")
    cal = LiveCalibration(config, None)
    out = ScriptedCalibration(config)
    _carpet_steps(cal, frames, roles, out)
    out.config, out.frames_used = cal.config, len(frames)  # (looked through for the plainest)
    return out


def calibrate(
    config: Config,
    ball_frames: Sequence[BallFrame],
    posts: Sequence[PostRegion],
    roles: Mapping[str, str],
    *,
    clicks_per_frame: int = 3,
    field_frames: Sequence[BallFrame] = (),
) -> ScriptedCalibration:
    """The configuration ``config`` becomes after the scripted steps (module docstring).

    Parameters
    ----------
    config : Config
        The start (the packaged configuration, for a new field).
    ball_frames : sequence of BallFrame
        The frames with a fully visible ball, in the order a user freezes them; the first
        one gets the click of *auto: ball*.
    posts : sequence of PostRegion
        One rectangle per goal colour (a later one of a colour replaces an earlier one, as
        dragging again on the page does).
    roles : mapping
        The class names of ``"field"``, ``"white"`` and ``"ball"``.
    clicks_per_frame : int
        Shift-clicks on missed ball pixels per frame.
    field_frames : sequence of BallFrame
        The frames a user looks through for the field (default: ``ball_frames``).
    """
    if not ball_frames:
        raise ValueError("the calibration needs a frame with a fully visible ball")
    cal = LiveCalibration(config, None)
    out = ScriptedCalibration(config)
    looked_at = list(field_frames) or list(ball_frames)
    k = _carpet_steps(cal, looked_at, roles, out)
    first = ball_frames[0]
    _, hsv = frame_yuv_hsv(first.yuyv)
    x, y, _ = first.balls[0]
    cal.change(propose_from_click(cal.colour(roles["ball"]), hsv, round(x), round(y)))
    out.steps.append(f"auto: ball, click ({round(x)}, {round(y)})")
    frames = {id(first.yuyv), id(looked_at[k].yuyv)}
    for frame in ball_frames:
        frames.add(id(frame.yuyv))
        _, hsv = frame_yuv_hsv(frame.yuyv)
        for bx, by, br in frame.balls:
            inner = _disc(hsv.shape, bx, by, max(br * CLICK_RADIUS, 1.0))
            for _ in range(clicks_per_frame):
                ball = cal.colour(roles["ball"])
                missed = np.argwhere(inner & ~ball.contains(hsv) & _hue_near(hsv, ball))
                if len(missed) == 0:
                    break
                d = np.hypot(missed[:, 1] - bx, missed[:, 0] - by)
                py, px = (int(v) for v in missed[int(np.argmin(d))])
                cal.change(widen(ball, hsv[py, px]))
                out.steps.append(f"shift-click ({px}, {py})")
    for region in posts:
        frames.add(id(region.yuyv))
        colour = cal.colour(region.colour)
        cal.change(class_from_region(region.yuyv, colour, list(region.rect)))
        out.steps.append(f"region {region.colour} {list(region.rect)}")
    out.config, out.frames_used = cal.config, len(frames)
    return out
