"""Our conversions against OpenCV's, with the differences of convention documented in
``vision.colorspace``: the thesis's YUV is OpenCV's YCrCb (channels Y, Cr = V, Cb = U), not its
``COLOR_YUV2*`` (analogue YUV, other coefficients), and OpenCV's 8-bit hue is degrees / 2."""

from __future__ import annotations

import cv2
import numpy as np

from vision.colorspace import rgb_to_hsv, yuv_to_rgb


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
