from __future__ import annotations

import numpy as np
import pytest

from vision.colorspace import rgb_to_hsv, yuv_to_rgb, yuyv_to_rgb, yuyv_to_yuv444


def test_grey_stays_grey_and_primaries_match_bt601():
    grey = yuv_to_rgb(np.array([[100, 128, 128]]))
    assert grey.tolist() == [[100, 100, 100]]
    # BT.601 full range: pure red is Y 76, U 85, V 255 (thesis Table 4.1 gives 76, 84, 255).
    red = yuv_to_rgb(np.array([[76, 85, 255]]))
    assert red[0, 0] >= 250 and red[0, 1] <= 3 and red[0, 2] <= 3


def test_yuyv_unpacking_shares_chroma_per_macropixel():
    yuyv = np.array([[10, 20, 30, 40, 50, 60, 70, 80]], dtype=np.uint8)
    yuv = yuyv_to_yuv444(yuyv)
    assert yuv.tolist() == [[[10, 20, 40], [30, 20, 40], [50, 60, 80], [70, 60, 80]]]
    assert yuyv_to_rgb(yuyv).shape == (1, 4, 3)


@pytest.mark.parametrize(
    ("rgb", "hsv"),
    [
        ((255, 0, 0), (0, 255, 255)),
        ((0, 255, 0), (120, 255, 255)),
        ((0, 0, 255), (240, 255, 255)),
        ((255, 255, 0), (60, 255, 255)),
        ((255, 0, 128), (330, 255, 255)),
        ((128, 128, 128), (0, 0, 128)),
        ((0, 0, 0), (0, 0, 0)),
        ((200, 100, 50), (20, 191, 200)),
    ],
)
def test_rgb_to_hsv_known_values(rgb, hsv):
    assert tuple(rgb_to_hsv(np.array([rgb]))[0]) == hsv
