"""Colour-calibration helpers behind the calibration page (``vision serve``, ``/calib``).

The functions take a frame's pixels as HSV (``vision.colorspace``: H in degrees 0..359, S and
V 0..255), or its YUYV bytes where they read single pixels or a region, and return ranges for
a ``ColourClass``. Hue is an angle, so a hue range may wrap
through 0 (``lo > hi``) and its percentiles are taken after cutting the circle at its widest
empty gap, where no pixel of the class can be.

The thesis's NaoCalib has the sliders and the pixel read-out; widening a class to a clicked
pixel, setting one from a dragged region and the automatic proposals are additions.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import ndimage

from vision.colorspace import yuv_to_hsv, yuyv_to_yuv444
from vision.config import ColourClass, Config

#: Percentiles a region's ranges span: a few stray pixels (an edge, a reflection) stay out.
ROBUST_PERCENTILES = (3.0, 97.0)
#: Percentiles the field's ranges span. The field is the frame's largest object and the
#: dominant hue cluster already leaves out every other colour, so its tails are its own
#: shadows (at the posts' and robots' feet) and highlights, which the goal detector needs,
#: not strays. On the simulator's two sensors, 3 to 97 lost 47 % to 91 % of the goals in
#: walk-to-ball; 0.5 to 99.5 finds what the hand-made classes find.
FIELD_PERCENTILES = (0.5, 99.5)
#: Slack added on each side of a region's ranges, in hue degrees and S/V levels: the frame's
#: noise, so the next frame of the same object is still inside.
HUE_MARGIN_DEG = 4
SV_MARGIN = 10
#: Most hue degrees ``grow_margins`` widens each side of a class by, as far as nothing else in
#: the frame comes in: for a region dragged inside a post (``class_from_region``) and for the
#: object clicked (``propose_from_click``, the ball), if its pixels are pale (``hue_reach``).
#: A post's pale paint seen through a teal cast has a hue the noise spreads wide and each
#: field's light moves: on real frames of RoboCup 2009 the yellow made on each field spanned
#: hues 57-116, 50-126 and 77-136. With 8 (the noise margins' reach) goals seen A 95.1, B
#: 88.5 %, B with A's classes 65.4, C with A's 81.6 %; with 32 97.6, 92.3, 82.7 and 93.9 %, no
#: false goal more (16: 95.1, 90.4, 71.2, 83.7; 48 to 90 about as 32). The ball's orange has a
#: narrower hue; with 16 the one-click calibration (auto: all) found balls B 86.8 -> 89.5 %, C
#: 62.5 -> 75.0 %, the clicked one the same, no false ball more (with 24, C's clicked 95.8 ->
#: 87.5 %, auto: all B 73.7 %).
REGION_HUE_REACH = 32
CLICK_HUE_REACH = 16
#: The chroma (S * V / 255) at and above which a class's hue grows by the noise margins'
#: reach alone: a sound camera's saturated posts and ball, whose hues the noise hardly moves
#: (a yellow post's 150 or more), so that a post's class does not reach the ball's hue where
#: the ball is not in the frame. The posts on those real frames showed 19-33 (yellow) and
#: 45-47 (sky-blue): with 150 they grow as with the flat reach above, every figure the same;
#: with 100, goals seen B 92.3 -> 90.4 %, B with A's classes 82.7 -> 76.9 %.
PALE_CHROMA = 150.0
#: Pixels below these are too grey or too dark for their hue to mean anything.
CHROMATIC_MIN_S = 40
CHROMATIC_MIN_V = 30
#: How alike a pixel must be to a clicked one to join its object (``propose_from_click``).
CLICK_HUE_DEG = 20
CLICK_SV = 70


def frame_yuv_hsv(yuyv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel YUV ``(H, W, 3)`` uint8 and HSV ``(H, W, 3)`` int16 of a YUYV ``(H, 2W)``
    frame, through exactly the conversions the colour table is built on."""
    yuv = yuyv_to_yuv444(yuyv)
    return yuv, yuv_to_hsv(yuv)


def pixel_values(yuyv: np.ndarray, x: int, y: int) -> tuple[list[int], list[int]]:
    """One pixel's Y U V (its macropixel's chroma) and H S V, as ``vision.colorspace``
    computes them, from a YUYV ``(H, 2W)`` frame."""
    pair = yuyv_to_yuv444(yuyv[y : y + 1, (x // 2) * 4 : (x // 2) * 4 + 4])[0, x % 2]
    return [int(c) for c in pair], [int(c) for c in yuv_to_hsv(pair)]


def class_from_region(yuyv: np.ndarray, colour: ColourClass, rect: list[int]) -> ColourClass:
    """``colour`` set from the pixels of the rectangle ``[x0, y0, x1, y1]`` (frame pixels,
    either corner first, clipped to the frame) of a YUYV frame: their ranges with the noise
    margins (``class_from_pixels``), then each bound grown further as far as nothing else in
    the frame comes in (``grow_margins``).

    A rectangle is dragged inside one post, under the light where it stands; the venue's
    other posts (the far goal, the shaded side, a post that looks olive through a teal
    cast) are the same paint a little darker, greyer or yellower. On real frames of RoboCup
    2009, with the margins alone most of a far post's pixels fell just outside the class and
    it showed 1-2 columns wide (goals seen with each field's own classes 63-76 %); grown,
    the yellow took them in, and the sky-blue, whose bounds the navy stands and jeans stop,
    stayed about where it was (63 -> 76 %, 67 -> 71 %, 76 -> 73 %; with field A's classes on
    B 38 -> 54 %; no false goal more). What the rectangle's colour reaches, joined to it (the
    rest of the post, its crossbar), is the object, not something else."""
    h, w = yuyv.shape[0], yuyv.shape[1] // 2
    x0, x1 = sorted((max(0, min(rect[0], w)), max(0, min(rect[2], w))))
    y0, y1 = sorted((max(0, min(rect[1], h)), max(0, min(rect[3], h))))
    if x1 - x0 < 2 or y1 - y0 < 2:
        raise ValueError("drag a rectangle of at least 2x2 pixels inside the frame")
    x0 -= x0 % 2  # whole macropixels: each holds two pixels' chroma
    x1 += x1 % 2
    _, hsv = frame_yuv_hsv(yuyv)
    found = class_from_pixels(colour, hsv[y0:y1, x0:x1])
    held = found.contains(hsv)
    held[y0:y1, x0:x1] = True
    labels, _ = ndimage.label(held)
    joined = np.unique(labels[y0:y1, x0:x1])
    region = np.isin(labels, joined[joined > 0])
    others = hsv[~ndimage.binary_dilation(region, iterations=2)]
    reach = hue_reach(hsv[y0:y1, x0:x1], REGION_HUE_REACH)
    return grow_margins(found, others, max(2, int(region.sum()) // 200), reach)


def classes_holding(config: Config, hsv: np.ndarray) -> list[str]:
    """The names of the classes whose box holds one HSV value ``(3,)``."""
    return [c.name for c in config.colours if bool(c.contains(np.asarray(hsv)))]


def _arc(lo: int, hi: int) -> int:
    """Length in degrees of the hue range ``lo..hi`` (wrapping when ``lo > hi``), minus one."""
    return (hi - lo) % 360


def widen(colour: ColourClass, hsv: np.ndarray) -> ColourClass:
    """``colour`` with its ranges grown just enough to hold the pixel ``hsv`` ``(3,)``.

    The hue range grows on the side that adds fewer degrees; a pixel already inside leaves
    the class as it is.
    """
    h, s, v = (int(c) for c in hsv)
    if colour.contains(np.array([h, s, v])):
        return colour
    lo, hi = colour.hue
    inside_hue = (_arc(lo, h) <= _arc(lo, hi)) if _arc(lo, hi) < 359 else True
    if not inside_hue:
        grow_low, grow_high = (lo - h) % 360, (h - hi) % 360
        lo, hi = (h, hi) if grow_low <= grow_high else (lo, h)
    return replace(
        colour,
        hue=(lo, hi),
        saturation=(min(colour.saturation[0], s), max(colour.saturation[1], s)),
        value=(min(colour.value[0], v), max(colour.value[1], v)),
    )


def hue_range(
    hues: np.ndarray, percentiles: tuple[float, float] = ROBUST_PERCENTILES
) -> tuple[int, int]:
    """The hue range ``(lo, hi)`` in degrees holding the given percentiles of ``hues``.

    The circle is cut at its widest gap without any of the hues, the hues are unrolled from
    the first one after it, and the percentiles taken on the straight line; ``lo > hi`` when the
    range passes through 0 (red).
    """
    hues = np.asarray(hues, dtype=np.int64).ravel() % 360
    if hues.size == 0:
        raise ValueError("no pixels to take a hue range from")
    present = np.flatnonzero(np.bincount(hues, minlength=360))
    gaps = np.diff(np.append(present, present[0] + 360))
    widest = int(np.argmax(gaps))
    cut = int(present[(widest + 1) % present.size])  # the first hue after the widest gap
    unrolled = (hues - cut) % 360
    lo, hi = np.percentile(unrolled, percentiles)
    return int(np.floor(lo) + cut) % 360, int(np.ceil(hi) + cut) % 360


def _span(values: np.ndarray, percentiles: tuple[float, float], margin: int) -> tuple[int, int]:
    lo, hi = np.percentile(values, percentiles)
    return max(int(np.floor(lo)) - margin, 0), min(int(np.ceil(hi)) + margin, 255)


def class_from_pixels(
    colour: ColourClass,
    hsv: np.ndarray,
    percentiles: tuple[float, float] = ROBUST_PERCENTILES,
    *,
    any_hue: bool = False,
    margins: bool = True,
) -> ColourClass:
    """``colour`` with ranges spanning ``percentiles`` of the pixels ``hsv`` ``(..., 3)``,
    plus the noise margins (unless ``margins`` is false); ``any_hue`` keeps every hue (white
    and black have none)."""
    pixels = np.asarray(hsv).reshape(-1, 3)
    if len(pixels) == 0:
        raise ValueError(f"no pixels to set {colour.name!r} from")
    hue_margin, sv_margin = (HUE_MARGIN_DEG, SV_MARGIN) if margins else (0, 0)
    if any_hue:
        hue = (0, 359)
    else:
        lo, hi = hue_range(pixels[:, 0], percentiles)
        if _arc(lo, hi) + 2 * hue_margin >= 359:
            hue = (0, 359)
        else:
            hue = ((lo - hue_margin) % 360, (hi + hue_margin) % 360)
    return replace(
        colour,
        hue=hue,
        saturation=_span(pixels[:, 1], percentiles, sv_margin),
        value=_span(pixels[:, 2], percentiles, sv_margin),
    )


def _chromatic(hsv: np.ndarray) -> np.ndarray:
    return (hsv[..., 1] >= CHROMATIC_MIN_S) & (hsv[..., 2] >= CHROMATIC_MIN_V)


def dominant_hue_mask(hsv: np.ndarray, *, bin_deg: int = 4, fall_to: float = 0.1) -> np.ndarray:
    """The pixels of the frame's dominant hue cluster: chromatic pixels whose hue lies in the
    run of histogram bins around the highest one that stay above ``fall_to`` of its count."""
    chromatic = _chromatic(hsv)
    hues = hsv[..., 0][chromatic]
    if hues.size == 0:
        raise ValueError("the frame has no coloured pixels: no dominant hue to propose")
    bins = 360 // bin_deg
    counts = np.bincount(hues // bin_deg, minlength=bins)[:bins].astype(float)
    smooth = (np.roll(counts, 1) + counts + np.roll(counts, -1)) / 3.0
    peak = int(np.argmax(smooth))
    floor = fall_to * smooth[peak]
    lo = hi = peak
    while smooth[(lo - 1) % bins] > floor and (peak - lo) < bins // 2:
        lo -= 1
    while smooth[(hi + 1) % bins] > floor and (hi - peak) < bins // 2:
        hi += 1
    bin_of = hsv[..., 0] // bin_deg
    in_run = ((bin_of - lo) % bins) <= (hi - lo)
    mask: np.ndarray = chromatic & in_run
    return mask


def dominant_colour_mask(
    hsv: np.ndarray, *, hue_bin: int = 4, sat_bin: int = 8, fall_to: float = 0.08
) -> np.ndarray:
    """The pixels of the frame's dominant cluster in hue and saturation together: chromatic
    pixels whose (hue, saturation) cell of a smoothed 2-D histogram is connected to its
    highest cell through cells above ``fall_to`` of it.

    One dimension at a time cannot part what a teal cast makes alike: jeans and stands a
    little bluer and greyer than the carpet continue its hue run and its saturation run, but
    lie apart from it in the plane of both."""
    chromatic = _chromatic(hsv)
    if not chromatic.any():
        raise ValueError("the frame has no coloured pixels: no dominant colour to propose")
    hues, sats = hsv[..., 0] // hue_bin, hsv[..., 1] // sat_bin
    h_bins, s_bins = 360 // hue_bin, 256 // sat_bin
    counts = np.zeros((h_bins, s_bins))
    np.add.at(counts, (hues[chromatic], sats[chromatic]), 1.0)
    smooth = ndimage.uniform_filter(counts, size=3, mode=("wrap", "nearest"))
    peak_h, peak_s = np.unravel_index(int(np.argmax(smooth)), smooth.shape)
    shift = h_bins // 2 - int(peak_h)  # the peak's hue in the middle: no wrap to handle
    rolled = np.roll(smooth, shift, axis=0)
    labels, _ = ndimage.label(rolled > fall_to * rolled[h_bins // 2, peak_s])
    cells = np.roll(labels == labels[h_bins // 2, peak_s], -shift, axis=0)
    inside: np.ndarray = chromatic & cells[hues, sats]
    return inside


def propose_field(colour: ColourClass, hsv: np.ndarray) -> ColourClass:
    """The field green: ``colour`` spanning the dominant cluster in hue and saturation of the
    frame's lower half (``dominant_colour_mask``), and the brightness of every pixel of the
    frame in that hue and saturation (``FIELD_PERCENTILES`` of each, plus the noise margins).
    """
    # Hue and saturation from the lower half, where a camera that shows the field has carpet
    # and no hall: through a teal cast the curtains and stands lie next to the carpet in both.
    lower = hsv[hsv.shape[0] // 2 :]
    cluster = dominant_colour_mask(lower)
    hue_and_saturation = class_from_pixels(colour, lower[cluster], FIELD_PERCENTILES)
    # Its brightness from every pixel of the frame in that hue and saturation: the carpet's
    # darkest parts (the far carpet at the posts' feet, high in the frame, and shadows) are
    # fewer than their histogram cells need to join the cluster, and the goals need them
    # (from the lower half alone, walk-to-ball's goals were never found on nao-v3).
    held = replace(hue_and_saturation, value=(0, 255)).contains(hsv)
    value = _span(hsv[..., 2][held], FIELD_PERCENTILES, SV_MARGIN)
    return replace(hue_and_saturation, value=value)


def propose_white(colour: ColourClass, hsv: np.ndarray, field: ColourClass) -> ColourClass:
    """White: pixels on the field that are less saturated than nearly all of it and brighter
    than nearly all of it (lines, goal posts' feet, robots), given the field's class
    ``field`` for this frame."""
    on_field = field.contains(hsv)
    if not on_field.any():
        raise ValueError(
            f"no pixel of the frame is in {field.name!r}: propose or set the field first"
        )
    # The carpet's greyer tail (its hue, less saturated than the field's class: the shaded
    # carpet the cluster of ``propose_field`` leaves out) bounds white's saturation too, or
    # white takes it in.
    carpet_hued = replace(field, saturation=(min(CHROMATIC_MIN_S, field.saturation[0]), 255))
    field_s = np.percentile(hsv[..., 1][carpet_hued.contains(hsv)], 5)
    field_v = np.percentile(hsv[..., 2][on_field], 95)
    # The lines lie on the field: only pixels with field in their column above them count,
    # which leaves out the grey walls, the sky and the people beyond the field.
    on_field_below = np.cumsum(on_field, axis=0) >= 3
    white = on_field_below & (hsv[..., 1] < field_s) & (hsv[..., 2] > field_v)
    if white.sum() < 20:
        raise ValueError(
            "nothing in the frame is brighter and greyer than the field: point the camera at "
            "a line or a goal post"
        )
    # The candidates' edges blend into the field; the class keeps to their brighter, greyer
    # part, and never reaches the field's own saturation and brightness.
    s_max = min(int(np.percentile(hsv[..., 1][white], 80)) + SV_MARGIN, int(field_s) - 1)
    v_min = max(int(np.percentile(hsv[..., 2][white], 20)) - SV_MARGIN, int(field_v) + 1)
    # Nor may it share a colour with the field's class: where both ranges overlap, the one
    # bound that keeps more of the candidates moves.
    if s_max >= field.saturation[0] and v_min <= field.value[1]:
        keep_if_s = (white & (hsv[..., 1] < field.saturation[0])).sum()
        keep_if_v = (white & (hsv[..., 2] > field.value[1])).sum()
        if keep_if_s >= keep_if_v:
            s_max = field.saturation[0] - 1
        else:
            v_min = field.value[1] + 1
    return replace(
        colour, hue=(0, 359), saturation=(0, max(s_max, 0)), value=(min(v_min, 255), 255)
    )


def object_mask(hsv: np.ndarray, x: int, y: int) -> np.ndarray:
    """The connected pixels around ``(x, y)`` whose colour is close to that pixel's."""
    h0, s0, v0 = (int(c) for c in hsv[y, x])
    hue_off = np.abs(((hsv[..., 0].astype(np.int32) - h0) + 180) % 360 - 180)
    alike = (
        (hue_off <= CLICK_HUE_DEG)
        & (np.abs(hsv[..., 1].astype(np.int32) - s0) <= CLICK_SV)
        & (np.abs(hsv[..., 2].astype(np.int32) - v0) <= CLICK_SV)
    )
    labels, _ = ndimage.label(alike)
    mask: np.ndarray = labels == labels[y, x]
    return mask


def _bounds(colour: ColourClass) -> list[int]:
    return [*colour.hue, *colour.saturation, *colour.value]


def _with_bounds(colour: ColourClass, b: list[int]) -> ColourClass:
    return replace(colour, hue=(b[0], b[1]), saturation=(b[2], b[3]), value=(b[4], b[5]))


def hue_reach(pixels: np.ndarray, most: int) -> int:
    """How many hue degrees a class of ``pixels`` (HSV, any shape ``(..., 3)``) may grow by
    (``grow_margins``): the noise margins' ``2 * HUE_MARGIN_DEG`` for pixels whose chroma
    (S * V / 255, their distance from grey) is ``PALE_CHROMA`` or more, and more for paler
    ones, in inverse proportion to it, up to ``most``: a pixel's hue is known to within its
    noise over its chroma."""
    flat = pixels.reshape(-1, 3).astype(np.float64)
    chroma = float(np.median(flat[:, 1] * flat[:, 2])) / 255.0 if flat.size else PALE_CHROMA
    base = 2 * HUE_MARGIN_DEG
    return int(min(max(base * PALE_CHROMA / max(chroma, 1.0), base), most))


def grow_margins(
    colour: ColourClass, others: np.ndarray, tolerance: int, reach: int = 2 * HUE_MARGIN_DEG
) -> ColourClass:
    """Widen each of ``colour``'s six bounds, one step at a time, its hue by up to ``reach``
    degrees (``hue_reach``) and its saturation and value by up to their noise margin, stopping
    a bound before the step that would take in more than ``tolerance`` of the ``others``
    pixels (``(n, 3)`` HSV that are not the object): the margin where nothing else is, a tight
    edge where something else is close (an orange ball beside a yellow post)."""
    steps = [(-1, reach), (1, reach)] + [
        (-2, SV_MARGIN),
        (2, SV_MARGIN),
    ] * 2
    bounds = _bounds(colour)
    held = int(colour.contains(others).sum())
    for k, (step, most) in enumerate(steps):
        for _ in range(abs(most // step)):
            trial = list(bounds)
            trial[k] = (trial[k] + step) % 360 if k < 2 else min(max(trial[k] + step, 0), 255)
            if k < 2 and _arc(trial[0], trial[1]) < _arc(bounds[0], bounds[1]):
                break  # the hue range would wrap round onto itself
            count = int(_with_bounds(colour, trial).contains(others).sum())
            if count - held > tolerance:
                break
            bounds, held = trial, count
    return _with_bounds(colour, bounds)


def propose_from_click(colour: ColourClass, hsv: np.ndarray, x: int, y: int) -> ColourClass:
    """``colour`` set from the object clicked at ``(x, y)`` (the ball).

    The object is the connected region of pixels like the clicked one; its core (its edge
    pixels blend with what surrounds it) gives the robust percentiles, and each bound then
    takes its noise margin only as far as no other part of the frame comes in.
    """
    h, w = hsv.shape[:2]
    if not (0 <= x < w and 0 <= y < h):
        raise ValueError(f"pixel ({x}, {y}) is outside the {w}x{h} frame")
    region = object_mask(hsv, x, y)
    core = ndimage.binary_erosion(region, iterations=1)
    if core.sum() < 20:
        core = region
    tight = class_from_pixels(colour, hsv[core], margins=False)
    others = hsv[~ndimage.binary_dilation(region, iterations=2)]
    reach = hue_reach(hsv[core], CLICK_HUE_REACH)
    return grow_margins(tight, others, max(2, int(core.sum()) // 200), reach)


def histograms(hsv: np.ndarray, step: int = 2) -> dict[str, list[int]]:
    """The frame's H (4-degree bins), S and V (4-level bins) histograms, over every
    ``step``-th pixel each way."""
    sample = hsv[::step, ::step].reshape(-1, 3)
    return {
        "h": np.bincount(sample[:, 0] // 4, minlength=90)[:90].tolist(),
        "s": np.bincount(sample[:, 1] // 4, minlength=64)[:64].tolist(),
        "v": np.bincount(sample[:, 2] // 4, minlength=64)[:64].tolist(),
    }
