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


@dataclass(frozen=True, slots=True)
class FrameStatistics:
    """What camera control reads off one frame."""

    msv: float
    mean_y: float
    u: float | None
    v: float | None


def measure(
    yuyv: np.ndarray, white: tuple[int, int, int, int] | None = None, step: int = 2
) -> FrameStatistics:
    """MSV, mean luma and (with a white-reference rectangle ``(x, y, w, h)``) mean U and V."""
    hist = luma_histogram(yuyv, step)
    mean_y = float(np.dot(np.arange(256), hist) / max(hist.sum(), 1))
    u = v = None
    if white is not None:
        u, v = mean_uv(yuyv, *white)
    return FrameStatistics(mean_sample_value(hist), mean_y, u, v)
