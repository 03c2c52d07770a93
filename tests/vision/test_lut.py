"""The LUT says exactly what the HSV ranges say, and its cache is safe."""

from __future__ import annotations

import numpy as np
import pytest

import vision.lut as lut_module
from vision.colorspace import yuv_to_hsv
from vision.config import ColourClass, Config, default_config
from vision.lut import LUT_SIZE, LutEditor, build_lut, cached_lut, lut_index, lut_yuv

WRAPPING = Config(
    colours=(
        ColourClass("red", 0, (340, 20), (80, 255), (60, 255)),
        ColourClass("warm", 1, (0, 60), (50, 255), (50, 255)),  # overlaps red: two bits at once
        ColourClass("white", 2, (0, 359), (0, 40), (150, 255)),
    )
)


def expected_bits(config, indices):
    yuv = np.stack(lut_yuv(indices), axis=-1)
    hsv = yuv_to_hsv(yuv)
    bits = np.zeros(len(indices), dtype=np.uint8)
    for c in config.colours:
        bits |= np.where(c.contains(hsv), c.mask, 0).astype(np.uint8)
    return bits


@pytest.mark.parametrize("config", [default_config(), WRAPPING], ids=["default", "wrapping"])
def test_every_sampled_entry_matches_the_hsv_ranges(config):
    lut = build_lut(config)
    assert lut.shape == (LUT_SIZE,) and lut.dtype == np.uint8
    rng = np.random.default_rng(7)
    indices = np.concatenate([rng.integers(0, LUT_SIZE, 300_000), np.arange(0, LUT_SIZE, 7919)])
    assert np.array_equal(lut[indices], expected_bits(config, indices))


def test_overlapping_classes_set_several_bits_and_hue_wraps():
    lut = build_lut(WRAPPING)
    # Saturated red (RGB 255, 0, 0) is YUV (76, 85, 255): red and warm at once.
    assert lut[lut_index(76, 85, 255)] == 0b011
    # A magenta-red at hue ~345 degrees is red but not warm.
    from vision.colorspace import rgb_to_hsv

    assert rgb_to_hsv(np.array([[250, 30, 90]]))[0, 0] > 330
    y, u, v = 0.299 * 250 + 0.587 * 30 + 0.114 * 90, 0, 0
    u = round(128 + 0.564 * (90 - y))
    v = round(128 + 0.713 * (250 - y))
    assert lut[lut_index(round(y), u, v)] == 0b001
    assert lut[lut_index(200, 128, 128)] == 0b100  # light grey is white


def test_every_yuv_value_has_an_entry_of_its_own_and_back():
    every = np.arange(LUT_SIZE)
    y, u, v = lut_yuv(every)
    assert min(y.min(), u.min(), v.min()) == 0 and max(y.max(), u.max(), v.max()) == 255
    assert np.array_equal(lut_index(y, u, v), every)
    assert lut_yuv(lut_index(12, 200, 7)) == (12, 200, 7)


def test_a_small_cube_of_yuv_values_lies_in_one_cache_line():
    # What the table's order is for: a colour's noise over a few levels of each channel reads
    # few 64-byte lines (the index image's speed between the other stages' work).
    rng = np.random.default_rng(3)
    for y0, u0, v0 in 4 * rng.integers(0, 64, size=(50, 3)):
        cube = np.mgrid[y0 : y0 + 4, u0 : u0 + 4, v0 : v0 + 4].reshape(3, -1)
        entries = np.sort(lut_index(*cube))
        assert entries[0] % 64 == 0 and np.array_equal(entries, entries[0] + np.arange(64))
    # and the lumas of one 4x4 block of chromas share a 4 KiB page
    lumas = lut_index(np.arange(256), 130, 90) // 4096
    assert np.all(lumas == lumas[0])


def test_editing_one_class_equals_a_full_rebuild():
    config = default_config()
    editor = LutEditor(config)
    assert np.array_equal(editor.lut, build_lut(config))
    orange = config.colour("orange")
    wider = ColourClass("orange", orange.bit, (0, 45), (100, 255), (50, 255))
    editor.set_class(wider)
    changed = Config(
        config.camera, tuple(wider if c.name == "orange" else c for c in config.colours)
    )
    assert np.array_equal(editor.lut, build_lut(changed))


def test_cache_is_written_once_and_reused(tmp_path, monkeypatch):
    config = default_config()
    first = cached_lut(config, tmp_path)
    files = list(tmp_path.iterdir())
    assert len(files) == 1 and files[0].stat().st_size == LUT_SIZE

    def no_build(_):
        raise AssertionError("rebuilt although cached")

    monkeypatch.setattr(lut_module, "build_lut", no_build)
    assert np.array_equal(cached_lut(config, tmp_path), first)


def test_a_truncated_cache_file_is_rebuilt(tmp_path):
    config = default_config()
    path = tmp_path / f"lut-{lut_module.lut_key(config)}.bin"
    path.write_bytes(b"\x00" * 100)
    assert np.array_equal(cached_lut(config, tmp_path), build_lut(config))
    assert path.stat().st_size == LUT_SIZE


def test_an_unwritable_cache_still_gives_the_table(tmp_path):
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("x")
    lut = cached_lut(default_config(), blocker / "cache")
    assert lut.size == LUT_SIZE


def test_the_key_changes_with_the_ranges_only():
    a = default_config()
    b = Config(a.camera.replace(gain=99), a.colours)
    c = Config(a.camera, (ColourClass("orange", 0, (0, 40), (1, 255), (1, 255)),))
    assert lut_module.lut_key(a) == lut_module.lut_key(b) != lut_module.lut_key(c)


def test_the_carpet_and_the_lines_give_way_to_the_objects():
    from dataclasses import replace

    from vision.pipeline import Pipeline

    config = default_config()
    # A navy post inside a broad teal carpet class, as a tinted camera shows both: the
    # carpet's class holds every colour of the post's.
    post = config.colour("sky_blue")
    carpet = replace(config.colour("green"), hue=(150, 260), saturation=(40, 255), value=(20, 255))
    broad = replace(
        config, colours=tuple(carpet if c.name == "green" else c for c in config.colours)
    )
    table = build_lut(broad)
    both = ((table & post.mask) != 0) & ((table & carpet.mask) != 0)
    assert both.any()
    prepared = Pipeline(broad, track=False).lut
    assert not (((prepared & post.mask) != 0) & ((prepared & carpet.mask) != 0)).any()
    # every post cell is still the post's, every other carpet cell still the carpet's
    assert np.array_equal(prepared & post.mask, table & post.mask)
    assert np.array_equal((prepared & carpet.mask) != 0, ((table & carpet.mask) != 0) & ~both)
    # a cell of the carpet's alone is untouched; the table given to a pipeline is used as is
    sample = np.flatnonzero(((table & carpet.mask) != 0) & ~both)[:1000]
    assert np.array_equal(prepared[sample], table[sample])
    assert Pipeline(broad, track=False, lut=table).lut is table
