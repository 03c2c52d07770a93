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


def test_the_sensitivity_with_a_black_level_is_the_tone_curve_s_own_slope():
    """A pixel's predicted answer to the exposure, black level removed, is the finite
    difference of its luma under the camera model's tone curve."""
    from camera_ctl.plant import Plant
    from camera_ctl.stats import linear_level, soft_msv, soft_msv_sensitivity

    plant = Plant(gamma=2.2, black_level=0.0626)
    for signal in (0.05, 0.15, 0.4):
        step = 0.02  # in ln exposure

        def msv_at(s):
            hist = np.zeros(256)
            y = plant.luma(s)
            low = int(np.floor(y))
            hist[low], hist[low + 1] = low + 1 - y, y - low  # luma between two bins
            return hist

        slope = (soft_msv(msv_at(signal * np.exp(step))) - soft_msv(msv_at(signal))) / step
        predicted = soft_msv_sensitivity(msv_at(signal), plant.gamma, plant.black_level)
        assert predicted == pytest.approx(slope, rel=0.05)
        # And the light level is the signal itself, the black level taken off.
        level = linear_level(msv_at(signal), plant.gamma, plant.black_level)
        assert level == pytest.approx(signal, rel=0.03)
