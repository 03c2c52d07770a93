from __future__ import annotations

import math

import numpy as np
import pytest

from camera_ctl.stats import luma_histogram, mean_sample_value, mean_uv, measure


def histogram_at(*values_counts):
    h = np.zeros(256)
    for value, count in values_counts:
        h[value] = count
    return h


def test_msv_of_single_regions_is_the_region_number():
    assert mean_sample_value(histogram_at((0, 10))) == 1.0
    assert mean_sample_value(histogram_at((51, 10))) == 1.0  # 51 < 51.2: still region 0
    assert mean_sample_value(histogram_at((52, 10))) == 2.0
    assert mean_sample_value(histogram_at((128, 7))) == 3.0
    assert mean_sample_value(histogram_at((255, 3))) == 5.0


def test_msv_is_the_count_weighted_mean_of_regions():
    # Half black, half white: (1 + 5) / 2.
    assert mean_sample_value(histogram_at((0, 5), (255, 5))) == 3.0
    # The thesis's target 2.5: equal counts in regions 1 and 2 (values 60 and 110).
    assert mean_sample_value(histogram_at((60, 4), (110, 4))) == 2.5
    assert math.isnan(mean_sample_value(np.zeros(256)))
    with pytest.raises(ValueError, match="256-bin"):
        mean_sample_value(np.zeros(10))


def test_histogram_and_uv_read_the_right_bytes():
    yuyv = np.zeros((4, 16), dtype=np.uint8)
    yuyv[:, 0::2] = 200
    yuyv[:, 1::4] = 110
    yuyv[:, 3::4] = 140
    assert luma_histogram(yuyv)[200] == 32
    assert luma_histogram(yuyv, step=2)[200] == 8
    assert mean_uv(yuyv, 1, 1, 3, 2) == (110.0, 140.0)
    stats = measure(yuyv, white=(0, 0, 8, 4))
    assert (stats.msv, stats.mean_y, stats.u, stats.v) == (4.0, 200.0, 110.0, 140.0)
    assert stats.white_y == 200.0 and stats.white_y_std == 0.0
    with pytest.raises(ValueError, match="not inside the 8x4 image"):
        mean_uv(yuyv, 6, 0, 4, 1)
