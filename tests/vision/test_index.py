from __future__ import annotations

import numpy as np
import pytest

from vision.config import default_config
from vision.index_image import (
    classify,
    draw_circle,
    draw_cross,
    index_image,
    index_image_full,
    index_shape,
    paint,
    palette,
    subsampling,
)
from vision.lut import LUT_BITS, LUT_SIZE, lut_index, lut_yuv


def identity_lut():
    """A LUT whose entry is its Y (so the index image shows which luma was read)."""
    return lut_yuv(np.arange(LUT_SIZE))[0].astype(np.uint8)


def test_index_image_reads_y0_of_every_macropixel_of_every_other_row():
    yuyv = np.zeros((4, 8), dtype=np.uint8)  # 4x4 pixels
    yuyv[:, 0::4] = np.arange(4)[:, None] * 10 + np.arange(2)[None, :]  # Y0 per macropixel
    yuyv[:, 2::4] = 99  # Y1: never read at half resolution
    idx = index_image(yuyv, identity_lut())
    assert idx.tolist() == [[0, 1], [20, 21]]


def test_lut_is_indexed_by_y_u_v():
    lut = np.zeros(LUT_SIZE, dtype=np.uint8)
    lut[lut_index(50, 60, 70)] = 5
    yuyv = np.array([[50, 60, 1, 70], [0, 0, 0, 0]], dtype=np.uint8)
    assert index_image(yuyv, lut).tolist() == [[5]]
    full = index_image_full(np.array([[50, 60, 50, 70]], dtype=np.uint8), lut)
    assert full.tolist() == [[5, 5]]


@pytest.mark.parametrize("bits", LUT_BITS)
def test_every_pixel_is_looked_up_with_its_own_luma_and_its_macropixels_chroma(bits):
    # the plain reading of a YUYV frame at full resolution, against any table size: pixel x
    # has luma Y0 or Y1 of macropixel x // 2, and that macropixel's U and V
    rng = np.random.default_rng(bits)
    yuyv = rng.integers(0, 256, size=(6, 40), dtype=np.uint8)
    lut = rng.integers(0, 256, size=1 << (3 * bits), dtype=np.uint8)
    s = 8 - bits
    luma = yuyv[:, 0::2].astype(np.int64) >> s
    u = np.repeat(yuyv[:, 1::4], 2, axis=1).astype(np.int64) >> s
    v = np.repeat(yuyv[:, 3::4], 2, axis=1).astype(np.int64) >> s
    if bits == 8:
        expected = lut[lut_index(luma, u, v)]
    else:
        expected = lut[(luma << (2 * bits)) | (u << bits) | v]
    assert np.array_equal(index_image_full(yuyv, lut), expected)
    half = index_image(yuyv, lut)  # every other row, each macropixel's first luma
    assert np.array_equal(half, expected[0::2, 0::2])


def test_bad_shapes_are_refused_with_the_expected_form():
    with pytest.raises(ValueError, match=r"\(H, 2W\) with W even"):
        index_image(np.zeros((4, 6), np.uint8), identity_lut())
    with pytest.raises(ValueError, match=r"colour table of 2\*\*15, 2\*\*18, .* entries"):
        index_image(np.zeros((4, 8), np.uint8), np.zeros(10, np.uint8))
    with pytest.raises(ValueError, match="out must be uint8 of shape"):
        index_image(np.zeros((4, 8), np.uint8), identity_lut(), out=np.empty((3, 3), np.uint8))


def test_painting_uses_pure_colours_lowest_bit_first_and_grey_for_none():
    config = default_config()
    orange, green = config.colour("orange"), config.colour("green")
    index = np.array([[0, orange.mask, green.mask, orange.mask | green.mask]], dtype=np.uint8)
    painted = paint(index, config)
    assert painted[0, 0].tolist() == [128, 128, 128]
    assert painted[0, 1].tolist() == [255, 128, 0]
    assert painted[0, 2].tolist() == [0, 150, 0]
    assert painted[0, 3].tolist() == painted[0, 1].tolist()  # orange has the lower bit
    assert palette(config).shape == (256, 3)


def test_markers_are_clipped_to_the_image():
    image = np.zeros((10, 10, 3), np.uint8)
    draw_cross(image, 0, 0, 3, (255, 0, 0))
    draw_circle(image, 9, 9, 4, (0, 255, 0))
    assert image[0, :4, 0].tolist() == [255] * 4 and image[:4, 0, 0].tolist() == [255] * 4
    assert image[..., 1].any()


def test_frames_are_classified_at_the_profiles_index_width():
    rng = np.random.default_rng(7)
    lut = rng.integers(0, 256, LUT_SIZE, dtype=np.uint8)
    wide = rng.integers(0, 256, (480, 1280), dtype=np.uint8)  # 640x480
    narrow = rng.integers(0, 256, (240, 640), dtype=np.uint8)  # 320x240
    assert subsampling(640) == 2 and subsampling(320) == 1 and subsampling(640, 160) == 2
    assert np.array_equal(classify(wide, lut), index_image(wide, lut))
    assert np.array_equal(classify(narrow, lut), index_image_full(narrow, lut))
    assert index_shape(narrow.shape) == (240, 320) and index_shape(wide.shape) == (240, 320)
    assert np.array_equal(classify(narrow, lut, 160), index_image(narrow, lut))
    out = np.empty((240, 320), dtype=np.uint8)
    assert classify(narrow, lut, out=out) is out
