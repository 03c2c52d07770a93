"""Our conversions against OpenCV's, with the differences of convention documented in
``vision.colorspace``: the thesis's YUV is OpenCV's YCrCb (channels Y, Cr = V, Cb = U), not its
``COLOR_YUV2*`` (analogue YUV, other coefficients), and OpenCV's 8-bit hue is degrees / 2."""

from __future__ import annotations

import cv2
import numpy as np

from vision.colorspace import rgb_to_hsv, yuv_to_rgb, yuyv_to_grey, yuyv_to_yuv444


def test_yuv_to_rgb_matches_opencv_ycrcb():
    rng = np.random.default_rng(1)
    yuv = rng.integers(0, 256, (200, 200, 3), dtype=np.uint8)
    ours = yuv_to_rgb(yuv).astype(int)
    ycrcb = np.ascontiguousarray(yuv[..., [0, 2, 1]])
    theirs = cv2.cvtColor(ycrcb, cv2.COLOR_YCrCb2RGB).astype(int)
    assert np.abs(ours - theirs).max() <= 1
    # OpenCV's "YUV" is another colour space: up to tens of levels apart on saturated colours.
    analogue = cv2.cvtColor(yuv, cv2.COLOR_YUV2RGB).astype(int)
    assert np.abs(ours - analogue).max() > 10


def test_rgb_to_hsv_matches_opencv_with_hue_halved():
    rng = np.random.default_rng(2)
    rgb = rng.integers(0, 256, (200, 200, 3), dtype=np.uint8)
    ours = rgb_to_hsv(rgb).astype(int)
    theirs = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV).astype(int)
    hue_diff = np.abs(ours[..., 0] / 2.0 - theirs[..., 0])
    hue_diff = np.minimum(hue_diff, 180 - hue_diff)  # 0 and 179.5 are neighbours
    assert hue_diff.max() <= 1.0
    assert np.abs(ours[..., 1] - theirs[..., 1]).max() <= 1
    assert np.array_equal(ours[..., 2], theirs[..., 2])


def test_packed_yuyv_in_opencv_is_video_range_as_documented():
    rng = np.random.default_rng(3)
    yuyv = rng.integers(16, 236, (60, 160), dtype=np.uint8)
    theirs = cv2.cvtColor(yuyv.reshape(60, 80, 2), cv2.COLOR_YUV2RGB_YUY2).astype(float)
    yuv = yuyv_to_yuv444(yuyv).astype(float)
    y, v = yuv[..., 0] - 16.0, yuv[..., 2] - 128.0
    video_range_red = 1.164 * y + 1.596 * v
    assert np.abs(np.clip(video_range_red, 0, 255) - theirs[..., 0]).max() <= 2
    assert np.abs(yuv_to_rgb(yuv).astype(float) - theirs).max() > 5  # full range differs


def test_grey_is_the_luma_plane():
    yuyv = np.array([[10, 128, 20, 128, 30, 128, 40, 128]], dtype=np.uint8)
    assert yuyv_to_grey(yuyv).tolist() == [[10, 20, 30, 40]]
    assert cv2.cvtColor(yuyv.reshape(1, 4, 2), cv2.COLOR_YUV2GRAY_YUY2).tolist() == [
        [10, 20, 30, 40]
    ]
