"""Per-frame image statistics for camera control (thesis section 4.4).

The Mean Sample Value splits the luma histogram into five equal regions ``j = 0..4`` and
weights each by ``j + 1``::

    MSV = sum_j (j + 1) x_j / sum_j x_j

with ``x_j`` the number of pixels in region ``j`` (libcamera's soft-ISP AGC reads the thesis's
"sum of the gray values in region j" the same way). MSV runs from 1 (all black) to 5 (all
white); the thesis aims for 2.5 +/- 0.2.

White balance is judged on a white object inside a known rectangle: its mean U and V should be
near 128 (the thesis accepts 125..129).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TypedDict

import numpy as np

from camera_ctl.plant import Plant, linear_signal

MSV_REGIONS = 5


def luma_histogram(yuyv: np.ndarray, step: int = 1) -> np.ndarray:
    """256-bin histogram of the Y samples of a YUYV frame ``(H, 2W)``.

    ``step`` > 1 samples every ``step``-th row and luma sample, which is enough for exposure
    control and proportionally cheaper.
    """
    luma = yuyv[::step, 0 :: 2 * step]
    return np.bincount(luma.ravel(), minlength=256)


def mean_sample_value(histogram: np.ndarray) -> float:
    """The 5-region Mean Sample Value of a 256-bin histogram (1..5; NaN when empty).

    Region ``j`` holds the values ``[51.2 j, 51.2 (j + 1))``.
    """
    histogram = np.asarray(histogram, dtype=np.float64)
    if histogram.shape != (256,):
        raise ValueError(f"expected a 256-bin histogram, got shape {histogram.shape}")
    total = histogram.sum()
    if total == 0:
        return float("nan")
    region = (np.arange(256) * MSV_REGIONS) // 256
    counts = np.bincount(region, weights=histogram, minlength=MSV_REGIONS)
    return float(np.dot(np.arange(1, MSV_REGIONS + 1), counts) / total)


def mean_uv(yuyv: np.ndarray, x: int, y: int, width: int, height: int) -> tuple[float, float]:
    """Mean U and V over a rectangle of full-resolution pixels (chroma is per pixel pair, so
    the rectangle is widened to whole macropixels)."""
    h, w2 = yuyv.shape
    if width <= 0 or height <= 0 or x < 0 or y < 0 or x + width > w2 // 2 or y + height > h:
        raise ValueError(
            f"rectangle x={x} y={y} width={width} height={height} is not inside the "
            f"{w2 // 2}x{h} image"
        )
    pairs = yuyv[y : y + height, 4 * (x // 2) : 4 * ((x + width + 1) // 2)]
    return float(pairs[:, 1::4].mean()), float(pairs[:, 3::4].mean())


def reference_patch(
    yuyv: np.ndarray, white: tuple[int, int, int, int]
) -> tuple[float, float, float, float]:
    """Mean U, V and luma, and the luma's spread, over a white-reference rectangle
    ``(x, y, width, height)`` of full-resolution pixels."""
    u, v = mean_uv(yuyv, *white)
    x, y, w, h = white
    patch = yuyv[y : y + h, 2 * x : 2 * (x + w) : 2]
    return u, v, float(patch.mean()), float(patch.std())


# Interpolated MSV: each luma value's weight rises linearly from 1 at the centre of region 0
# (25.6) to 5 at the centre of region 4 (230.4), so it equals the region number at each region's
# centre. Unlike the 5-region MSV it does not jump when the carpet, most of an SPL view, crosses
# a region boundary, which makes it the quantity to control; the thesis's MSV stays the test.
_REGION = 256.0 / MSV_REGIONS
_LEVELS = np.arange(256, dtype=np.float64)
_SOFT_WEIGHT = 1.0 + np.clip(_LEVELS / _REGION - 0.5, 0.0, MSV_REGIONS - 1.0)
_SOFT_SLOPE = np.where(
    (_LEVELS >= _REGION / 2) & (_LEVELS < 256.0 - _REGION / 2), 1.0 / _REGION, 0.0
)


def soft_msv(histogram: np.ndarray) -> float:
    """The interpolated Mean Sample Value (1..5) of a 256-bin histogram."""
    total = histogram.sum()
    return float(np.dot(_SOFT_WEIGHT, histogram) / total) if total else float("nan")


def soft_msv_sensitivity(histogram: np.ndarray, gamma: float, black_level: float = 0.0) -> float:
    """d(soft MSV) / d(ln total exposure) predicted from the histogram.

    Under a tone curve ``Y = 255 (b + (1 - b) s) ** (1 / gamma)`` of a linear signal ``s``
    proportional to the exposure, a pixel at luma ``y`` moves by ``y / gamma (1 - b / L)`` per
    unit of ``ln E``, with ``L = (y / 255) ** gamma``: only the part of its light above the
    black level ``b`` answers the exposure. Clipped and near-black pixels move the soft MSV not
    at all.
    """
    total = histogram.sum()
    if not total:
        return 0.0
    return float(np.dot(_SOFT_SLOPE * _answer(gamma, black_level), histogram) / total)


@lru_cache(maxsize=16)
def _answer(gamma: float, black_level: float) -> np.ndarray:
    """d(luma)/d(ln E) of each luma level (see ``soft_msv_sensitivity``); one tone curve's
    table, made once."""
    levels = np.maximum(_LEVELS, 0.5)
    if not black_level:
        return _LEVELS / gamma
    light = (levels / 255.0) ** gamma
    return _LEVELS / gamma * np.clip(1.0 - black_level / light, 0.0, 1.0)


@lru_cache(maxsize=16)
def _signal(gamma: float, black_level: float) -> np.ndarray:
    """The linear signal of each luma level, black level removed (one table per tone curve)."""
    return linear_signal(_LEVELS, gamma, black_level)


def linear_level(histogram: np.ndarray, gamma: float, black_level: float = 0.0) -> float:
    """Mean linear signal of a luma histogram (0..1 of full scale, the black level removed):
    the quantity that halves when the light halves, on any camera (unlike luma or MSV, which a
    black level and the tone curve compress)."""
    total = histogram.sum()
    if not total:
        return float("nan")
    return float(np.dot(_signal(gamma, black_level), histogram) / total)


@dataclass(frozen=True, slots=True)
class FrameStatistics:
    """What camera control reads off one frame.

    Attributes
    ----------
    msv : float
        The thesis's 5-region Mean Sample Value (1..5).
    soft_msv : float
        The interpolated MSV (see ``soft_msv``).
    sensitivity : float
        Predicted d(soft MSV)/d(ln exposure), for the tone curve given to ``measure``.
    mean_y : float
        Mean luma.
    level : float
        Mean linear signal, black level removed (``linear_level``).
    u, v, white_y, white_y_std : float or None
        Over the white-reference rectangle: mean U, V and luma, and the luma's spread.
    """

    msv: float
    soft_msv: float
    sensitivity: float
    mean_y: float
    level: float = float("nan")
    u: float | None = None
    v: float | None = None
    white_y: float | None = None
    white_y_std: float | None = None


def measure(
    yuyv: np.ndarray,
    white: tuple[int, int, int, int] | None = None,
    step: int = 2,
    gamma: float = 2.2,
    black_level: float = 0.0,
) -> FrameStatistics:
    """All statistics of one frame (with a white-reference rectangle ``(x, y, w, h)``, its
    chroma and luma too), for the tone curve ``gamma`` with ``black_level``
    (``camera_ctl.plant``)."""
    hist = luma_histogram(yuyv, step)
    mean_y = float(np.dot(_LEVELS, hist) / max(hist.sum(), 1))
    u = v = white_y = white_std = None
    if white is not None:
        u, v, white_y, white_std = reference_patch(yuyv, white)
    return FrameStatistics(
        mean_sample_value(hist),
        soft_msv(hist),
        soft_msv_sensitivity(hist, gamma, black_level),
        mean_y,
        linear_level(hist, gamma, black_level),
        u,
        v,
        white_y,
        white_std,
    )


class Tone(TypedDict):
    """``measure``'s tone-curve arguments."""

    gamma: float
    black_level: float


def tone_of(plant: Plant) -> Tone:
    """``measure``'s tone-curve arguments from a camera model."""
    return {"gamma": plant.gamma, "black_level": plant.black_level}


MIN_WHITE_PIXELS = 40


@dataclass(frozen=True, slots=True)
class WhitePixels:
    """The pixels a colour table calls white, as a white reference.

    Attributes
    ----------
    count : int
        Unclipped white pixels found.
    u, v, y : float
        Their mean U, V and luma.
    chroma_std : float
        The spread of their colour (RMS distance of U, V from the means). Their luma spreads
        widely (lines near and far, lit and shaded), which says nothing of whether they are one
        colour; the chroma does.
    """

    count: int
    u: float
    v: float
    y: float
    chroma_std: float


def lut_white(yuyv: np.ndarray, white: np.ndarray) -> WhitePixels | None:
    """The unclipped pixels a colour table calls white (None when fewer than
    ``MIN_WHITE_PIXELS``).

    Parameters
    ----------
    yuyv : numpy.ndarray
        The frame ``(H, 2W)``.
    white : numpy.ndarray
        bool ``(H / 2, W / 2)``: the index-image pixels classified white (one per macropixel of
        every other row).
    """
    macro = yuyv[::2].reshape(yuyv.shape[0] // 2, -1, 4)[white]
    macro = macro[macro[:, 0] < 250]  # clipped whites carry no colour
    if len(macro) < MIN_WHITE_PIXELS:
        return None
    u, v = macro[:, 1].astype(float), macro[:, 3].astype(float)
    spread = float(np.sqrt(u.var() + v.var()))
    return WhitePixels(
        len(macro), float(u.mean()), float(v.mean()), float(macro[:, 0].mean()), spread
    )
