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

import numpy as np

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


def soft_msv_sensitivity(histogram: np.ndarray, gamma: float) -> float:
    """d(soft MSV) / d(ln total exposure) predicted from the histogram.

    Under a tone curve ``Y ~ E ** (1 / gamma)`` a pixel at luma ``y`` moves by ``y / gamma``
    per unit of ``ln E``; clipped and near-black pixels move the soft MSV not at all.
    """
    total = histogram.sum()
    if not total:
        return 0.0
    return float(np.dot(_SOFT_SLOPE * _LEVELS / gamma, histogram) / total)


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
        Predicted d(soft MSV)/d(ln exposure), for ``gamma`` given to ``measure``.
    mean_y : float
        Mean luma.
    u, v, white_y, white_y_std : float or None
        Over the white-reference rectangle: mean U, V and luma, and the luma's spread.
    """

    msv: float
    soft_msv: float
    sensitivity: float
    mean_y: float
    u: float | None = None
    v: float | None = None
    white_y: float | None = None
    white_y_std: float | None = None


def measure(
    yuyv: np.ndarray,
    white: tuple[int, int, int, int] | None = None,
    step: int = 2,
    gamma: float = 2.2,
) -> FrameStatistics:
    """All statistics of one frame (with a white-reference rectangle ``(x, y, w, h)``, its
    chroma and luma too)."""
    hist = luma_histogram(yuyv, step)
    mean_y = float(np.dot(_LEVELS, hist) / max(hist.sum(), 1))
    u = v = white_y = white_std = None
    if white is not None:
        u, v = mean_uv(yuyv, *white)
        x, y, w, h = white
        patch = yuyv[y : y + h, 2 * x : 2 * (x + w) : 2]
        white_y, white_std = float(patch.mean()), float(patch.std())
    return FrameStatistics(
        mean_sample_value(hist),
        soft_msv(hist),
        soft_msv_sensitivity(hist, gamma),
        mean_y,
        u,
        v,
        white_y,
        white_std,
    )


MIN_WHITE_PIXELS = 40


def lut_white(
    yuyv: np.ndarray, white: np.ndarray
) -> tuple[float | None, float | None, float | None, float | None]:
    """Mean U, V, luma and luma spread of the unclipped pixels a colour table calls white.

    Parameters
    ----------
    yuyv : numpy.ndarray
        The frame ``(H, 2W)``.
    white : numpy.ndarray
        bool ``(H / 2, W / 2)``: the index-image pixels classified white (one per macropixel of
        every other row).

    Returns
    -------
    tuple
        ``(u, v, y, y_std)``, all None when fewer than ``MIN_WHITE_PIXELS`` are usable.
    """
    macro = yuyv[::2].reshape(yuyv.shape[0] // 2, -1, 4)[white]
    macro = macro[macro[:, 0] < 250]  # clipped whites carry no colour
    if len(macro) < MIN_WHITE_PIXELS:
        return None, None, None, None
    y = macro[:, 0].astype(float)
    return float(macro[:, 1].mean()), float(macro[:, 3].mean()), float(y.mean()), float(y.std())
