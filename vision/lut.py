"""The colour look-up table (thesis section 4.5): 2^24 entries, one for each ``Y, U, V``, or a
coarser one of ``2 ** (3 * bits)`` entries indexed ``Y' << 2b | U' << b | V'`` by the top
``b = bits`` of each channel.

The full table's entries are not in the thesis's order (``Y << 16 | U << 8 | V``) but in
blocks: each 64-byte cache line holds a 4x4x4 cube of YUV values, and each 4 KiB page the
cubes of all lumas over 4x4 chromas (``lut_index``: a channel's low two bits place it in the
cube, its high six bits the cube). A frame's pixels crowd about a few colours (the carpet, the
lines) whose noise spreads them over a few levels of each channel, and the luma most: in
blocks they touch a third of the cache lines the thesis's order does (on real and simulated
frames about 1,000 lines a frame against 2,500-3,000), and between the other stages' work,
which evicts the table, the index image is that much faster (``benchmarks/vision_pipeline.py``).

Each entry is the "colour mask" of that YUV value: bit ``b`` is set when the value falls in the
HSV box of the colour class with bit ``b`` (several classes may claim one colour). Entries are
computed through exactly the conversions of ``vision.colorspace`` (the thesis's YUV -> RGB,
clipped to bytes, then RGB -> HSV), in float32 like the numpy versions, so the table and
``ColourClass.contains(yuv_to_hsv(...))`` agree on every entry.

A coarse table (``bits`` 5 to 7; B-Human uses 6 bits, 64x64x64, rUNSWift 7) gives each cell of
``2 ** (3 * (8 - bits))`` YUV values the classes most of them have, a bit-by-bit majority over
the full table. It is what stays in the cache: 256 KiB at 6 bits against 16 MiB, which matters
on real, noisy frames whose colours are spread over many entries (``benchmarks/
vision_pipeline.py`` measures both, and how many pixels they classify differently).

Building the whole table takes a fraction of a second with numba and is cached on disk by a
hash of the colour ranges and the resolution. For live colour calibration, ``LutEditor`` keeps
the HSV of every entry in memory, so changing one class's ranges only reruns its comparisons.
"""

from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path

import numba
import numpy as np

from common.atomic import atomic_write
from vision.config import ColourClass, Config

LUT_SIZE = 1 << 24
#: Channel resolutions a table may have: 8 is the full table.
LUT_BITS = (5, 6, 7, 8)
#: Bumped whenever the conversion behind the table or its order changes, so old cached tables
#: are not used (2: the full table in blocks, ``lut_index``).
LUT_FORMAT = 2


def _places(low: int, high: int) -> np.ndarray:
    value = np.arange(256, dtype=np.uint32)
    return ((value & 3) << low) | ((value >> 2) << high)


#: Where each channel's value goes in a full table's index, rows Y, U, V (``lut_index``):
#: three look-ups and two ors per pixel, which the kernels take as an argument.
LUT_PLACES = np.stack([_places(0, 6), _places(2, 12), _places(4, 18)])
LUT_PLACES.setflags(write=False)


def lut_index(y, u, v):
    """The full table's entry of YUV ``(y, u, v)`` (ints or integer arrays, 0..255): bits 0-5
    the place in a 4x4x4 cube (two bits of each channel), then the cube's luma, U and V."""
    return LUT_PLACES[0][y] | LUT_PLACES[1][u] | LUT_PLACES[2][v]


def lut_yuv(index):
    """The YUV ``(y, u, v)`` of full-table entry ``index`` (an int or an integer array), the
    inverse of ``lut_index``."""
    y = ((index >> 6) & 63) << 2 | (index & 3)
    u = ((index >> 12) & 63) << 2 | ((index >> 2) & 3)
    v = (index >> 18) << 2 | ((index >> 4) & 3)
    return y, u, v


log = logging.getLogger(__name__)

_F128 = np.float32(128.0)
_HALF = np.float32(0.5)
_C_RV = np.float32(1.403)
_C_GU = np.float32(0.344)
_C_GV = np.float32(0.714)
_C_BU = np.float32(1.773)
_F255 = np.float32(255.0)
_F60 = np.float32(60.0)
_F120 = np.float32(120.0)
_F240 = np.float32(240.0)
_F360 = np.float32(360.0)


@numba.njit(cache=True, inline="always")
def _byte(x):
    # clip(x + 0.5, 0, 255) then truncate, as yuv_to_rgb does (truncation is floor here,
    # the value being non-negative after the clip).
    x = x + _HALF
    if x <= 0:
        return np.float32(0.0)
    if x >= _F255:
        return _F255
    return np.float32(np.int32(x))


@numba.njit(cache=True, inline="always")
def yuv_hsv(luma, chroma_u, chroma_v):
    """HSV (degrees, 0..255, 0..255) of YUV ``(luma, chroma_u, chroma_v)``, as
    vision.colorspace computes."""
    y = np.float32(luma)
    u = np.float32(chroma_u) - _F128
    v = np.float32(chroma_v) - _F128
    r = _byte(y + _C_RV * v)
    g = _byte((y - _C_GU * u) - _C_GV * v)
    b = _byte(y + _C_BU * u)
    hi = max(r, g, b)
    delta = hi - min(r, g, b)
    s = _F255 * delta / hi if hi > 0 else np.float32(0.0)
    h = np.float32(0.0)
    if delta > 0:
        if hi == r:
            h = _F60 * (g - b) / delta
        elif hi == g:
            h = _F120 + _F60 * (b - r) / delta
        else:
            h = _F240 + _F60 * (r - g) / delta
        if h < 0:
            h = h + _F360
    # Both are non-negative: truncation of x + 0.5 rounds half up, as floor(x + 0.5) does.
    hue = np.int32(h + _HALF)
    if hue >= 360:
        hue -= 360
    return hue, np.int32(s + _HALF), np.int32(hi)


@numba.njit(cache=True)
def _build(lut, places, hue_bits, sat_bits, val_bits):
    for y in range(256):
        for u in range(256):
            for v in range(256):
                h, s, value = yuv_hsv(y, u, v)
                lut[places[0, y] | places[1, u] | places[2, v]] = (
                    hue_bits[h] & sat_bits[s] & val_bits[value]
                )


@numba.njit(cache=True)
def _hsv_table(places, h_out, s_out, v_out):
    for y in range(256):
        for u in range(256):
            for v in range(256):
                index = places[0, y] | places[1, u] | places[2, v]
                h_out[index], s_out[index], v_out[index] = yuv_hsv(y, u, v)


@numba.njit(cache=True)
def _set_class(lut, h_tab, s_tab, v_tab, hue_bits, sat_bits, val_bits, bit):
    keep = np.uint8(0xFF ^ bit)
    for index in range(lut.size):
        lut[index] = (lut[index] & keep) | (
            hue_bits[h_tab[index]] & sat_bits[s_tab[index]] & val_bits[v_tab[index]]
        )


def channel_bits(colours) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-channel bitmask tables: which classes' ranges hold each hue (0..359), saturation
    and value (0..255).

    An HSV box is the product of three intervals, so an entry's colour mask is
    ``hue_bits[h] & sat_bits[s] & val_bits[v]``: three look-ups whatever the number of classes.
    """
    hue = np.zeros(360, dtype=np.uint8)
    sat = np.zeros(256, dtype=np.uint8)
    val = np.zeros(256, dtype=np.uint8)
    degrees = np.arange(360)
    for c in colours:
        lo, hi = c.hue
        wraps = lo > hi
        in_hue = (degrees >= lo) | (degrees <= hi) if wraps else (degrees >= lo) & (degrees <= hi)
        hue[in_hue] |= c.mask
        sat[c.saturation[0] : c.saturation[1] + 1] |= c.mask
        val[c.value[0] : c.value[1] + 1] |= c.mask
    return hue, sat, val


@numba.njit(cache=True)
def _coarsen(full, places, shift, out):
    """Each cell of ``out`` gets every class held by at least half of its full-table entries."""
    bits = 8 - shift
    side = 1 << shift
    half = (side * side * side + 1) // 2
    counts = np.zeros(8, dtype=np.int32)
    for cell in range(out.size):
        y0 = (cell >> (2 * bits)) << shift
        u0 = ((cell >> bits) & ((1 << bits) - 1)) << shift
        v0 = (cell & ((1 << bits) - 1)) << shift
        counts[:] = 0
        for y in range(y0, y0 + side):
            for u in range(u0, u0 + side):
                base = places[0, y] | places[1, u]
                for v in range(v0, v0 + side):
                    m = full[base | places[2, v]]
                    for b in range(8):
                        if m & (1 << b):
                            counts[b] += 1
        mask = 0
        for b in range(8):
            if counts[b] >= half:
                mask |= 1 << b
        out[cell] = mask


def check_lut_bits(bits: int) -> int:
    if bits not in LUT_BITS:
        raise ValueError(f"a colour table has 5 to 8 bits per channel, not {bits}")
    return bits


def lut_bits_of(lut: np.ndarray) -> int:
    """The channel resolution of a table from its size; a ``ValueError`` for any other size."""
    for bits in LUT_BITS:
        if lut.shape == (1 << (3 * bits),):
            return bits
    raise ValueError(
        f"expected a colour table of 2**15, 2**18, 2**21 or 2**24 entries, got {lut.shape}"
    )


def build_lut(config: Config, bits: int = 8) -> np.ndarray:
    """The table for a configuration's colour classes: ``(2 ** (3 * bits),)`` uint8, the full
    one for ``bits = 8``."""
    check_lut_bits(bits)
    lut = np.empty(LUT_SIZE, dtype=np.uint8)
    _build(lut, LUT_PLACES, *channel_bits(config.colours))
    if bits == 8:
        return lut
    coarse = np.empty(1 << (3 * bits), dtype=np.uint8)
    _coarsen(lut, LUT_PLACES, 8 - bits, coarse)
    return coarse


def lut_key(config: Config, bits: int = 8) -> str:
    """Hash of what the table depends on: the classes' bits and ranges, the resolution and
    the LUT format."""
    text = repr((LUT_FORMAT, [(c.bit, c.hue, c.saturation, c.value) for c in config.colours]))
    if bits != 8:
        text += f" bits={bits}"  # the full table keeps the key it always had
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def default_cache_dir() -> Path:
    """``$HUMANOID_VISION_CACHE``, else ``$XDG_CACHE_HOME/humanoid-vision``, else
    ``~/.cache/humanoid-vision``."""
    explicit = os.environ.get("HUMANOID_VISION_CACHE")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "humanoid-vision"


def cached_lut(config: Config, cache_dir: Path | None = None, bits: int = 8) -> np.ndarray:
    """The table for ``config`` (``bits`` per channel), from the disk cache when it is there,
    else built and stored.

    A cache that cannot be written (a read-only robot file system) is logged and skipped; a
    cached file of the wrong size is rebuilt.
    """
    check_lut_bits(bits)
    size = 1 << (3 * bits)
    directory = default_cache_dir() if cache_dir is None else Path(cache_dir)
    path = directory / f"lut-{lut_key(config, bits)}.bin"
    try:
        lut = np.fromfile(path, dtype=np.uint8)
        if lut.size == size:
            return lut
        log.warning("%s has %d entries, not %d: rebuilding it", path, lut.size, size)
    except (FileNotFoundError, NotADirectoryError):
        pass
    lut = build_lut(config, bits)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lut.tobytes())
    except OSError as exc:
        log.warning(
            "cannot cache the LUT in %s (%s); it will be rebuilt next time", directory, exc.strerror
        )
    return lut


@numba.njit(cache=True, boundscheck=False)
def _give_way(lut, yielding, winning):
    keep = np.uint8(0xFF ^ yielding)
    for i in range(lut.size):
        v = lut[i]
        if v & winning:
            lut[i] = v & keep


def give_way(lut: np.ndarray, yielding: int, winning: int) -> np.ndarray:
    """A copy of ``lut`` in which the classes of mask ``yielding`` (the carpet, the lines)
    lose every cell that a class of mask ``winning`` (the ball's, the goals') also holds.

    The carpet and the lines are the broad classes a calibration makes first, and through a
    tinted camera their boxes hold the colours of what stands on them: a navy post and an
    olive one inside the carpet's and the lines' ranges. A pixel of both is the object's, or
    the carpet's far edge runs over the post and the ball's ring sees carpet in the post.
    """
    out = np.array(lut, dtype=np.uint8, copy=True)
    if yielding and winning:
        _give_way(out, np.uint8(yielding & ~winning & 0xFF), np.uint8(winning))
    return out


class LutEditor:
    """A table that follows slider changes of one colour class at a time.

    Holds the HSV of all 2^24 entries (64 MiB, beside the 16 MiB table) so that
    ``set_class`` only compares.

    Parameters
    ----------
    config : Config
        The starting classes.
    """

    def __init__(self, config: Config) -> None:
        self.h = np.empty(LUT_SIZE, dtype=np.int16)
        self.s = np.empty(LUT_SIZE, dtype=np.uint8)
        self.v = np.empty(LUT_SIZE, dtype=np.uint8)
        _hsv_table(LUT_PLACES, self.h, self.s, self.v)
        self.lut = np.zeros(LUT_SIZE, dtype=np.uint8)
        for colour in config.colours:
            self.set_class(colour)

    def set_class(self, colour: ColourClass) -> None:
        """Give ``colour.bit`` to exactly the entries inside ``colour``'s HSV box."""
        _set_class(self.lut, self.h, self.s, self.v, *channel_bits([colour]), colour.mask)
