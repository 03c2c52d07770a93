"""The index image (thesis section 4.5, Algorithm 1) and its "painted" view.

``index_image`` turns a 640x480 YUYV frame into a 320x240 image of colour masks: every other
row, and one macropixel ``Y0 U Y1 V`` per output pixel, read as one 32-bit word (the thesis's
type cast of the buffer to ``unsigned int``), its ``Y0 U V`` indexing the LUT (whose entries lie
in blocks of nearby colours, ``vision.lut.lut_index``). It reads a quarter of the frame's
bytes. ``index_image_full`` labels every pixel instead (each luma with its macropixel's
chroma).

``classify`` picks one of the two for a frame so that the index image is about as wide as the
profile's ``index_width`` (320): a 640x480 frame is subsampled, a 320x240 frame labelled at
every pixel, so the detectors' thresholds in pixels mean the same on both.

``paint`` draws the index image in pure colours per class and grey where no class claims the
pixel, with crosses and circles for detections, as the thesis's figures show.
"""

from __future__ import annotations

import numba
import numpy as np

from vision.config import Config
from vision.lut import LUT_PLACES, lut_bits_of
from vision.stages import StageSpec

#: The index image stage (``vision.stages``): the colour table applied to every pixel of
#: the frame, subsampled or not (``subsampling``).
INDEX_STAGE = StageSpec("index_image", ("yuyv",), ("index",))


def _check(yuyv: np.ndarray, lut: np.ndarray) -> int:
    """Refuse what is not a YUYV frame and a colour table; the table's bits per channel."""
    if yuyv.dtype != np.uint8 or yuyv.ndim != 2 or yuyv.shape[1] % 4:
        raise ValueError(
            f"expected a YUYV frame, uint8 of shape (H, 2W) with W even; got {yuyv.dtype} "
            f"{yuyv.shape}"
        )
    if lut.dtype != np.uint8:
        raise ValueError(f"expected a uint8 colour table, got {lut.dtype}")
    return lut_bits_of(lut)


@numba.njit(cache=True, boundscheck=False)
def _subsampled(words, lut, places, out):
    # places: vision.lut.LUT_PLACES, each channel's bits of the full table's index
    y_at, u_at, v_at = places[0], places[1], places[2]
    rows, cols = out.shape
    for r in range(rows):
        src = words[2 * r]
        dst = out[r]
        for c in range(cols):
            x = src[c]  # little-endian bytes Y0 U Y1 V -> Y0 | U << 8 | Y1 << 16 | V << 24
            dst[c] = lut[y_at[x & 0xFF] | u_at[(x >> 8) & 0xFF] | v_at[x >> 24]]


@numba.njit(cache=True, boundscheck=False)
def _subsampled_coarse(words, lut, keep, y_up, u_down, v_down, out):
    # The top bits of Y0, U and V moved into place with masks and shifts of one type (uint32):
    # index = (Y0 >> s) << 2b | (U >> s) << b | V >> s for b bits, s = 8 - b.
    u_keep = keep << np.uint32(8)
    rows, cols = out.shape
    for r in range(rows):
        src = words[2 * r]
        dst = out[r]
        for c in range(cols):
            x = src[c]
            dst[c] = lut[((x & keep) << y_up) | ((x & u_keep) >> u_down) | (x >> v_down)]


def _coarse_shifts(bits: int) -> tuple[np.uint32, ...]:
    s = 8 - bits
    return tuple(np.uint32(v) for v in ((0xFF >> s) << s, 2 * bits - s, 8 + s - bits, 24 + s))


@numba.njit(cache=True, boundscheck=False)
def _full(words, lut, places, out):
    # Each macropixel read as one word, as _subsampled does, and both its lumas looked up with
    # its chroma: the kernel alone, on 980 distinct real 320x240 buffers, 0.068 ms a frame
    # against 0.088 reading its four bytes one by one. (In benchmarks/vision_pipeline.py the
    # full table's cache misses, between the other stages' work, hide the difference.)
    y_at, u_at, v_at = places[0], places[1], places[2]
    rows, cols = out.shape
    for r in range(rows):
        src = words[r]
        dst = out[r]
        for m in range(cols // 2):
            x = src[m]  # Y0 | U << 8 | Y1 << 16 | V << 24
            uv = u_at[(x >> 8) & 0xFF] | v_at[x >> 24]
            dst[2 * m] = lut[y_at[x & 0xFF] | uv]
            dst[2 * m + 1] = lut[y_at[(x >> 16) & 0xFF] | uv]


@numba.njit(cache=True, boundscheck=False)
def _full_coarse(words, lut, keep, y_up, u_down, v_down, y1_down, out):
    # as _subsampled_coarse, the second luma's top bits moved down from bits 16-23
    u_keep = keep << np.uint32(8)
    y1_keep = keep << np.uint32(16)
    rows, cols = out.shape
    for r in range(rows):
        src = words[r]
        dst = out[r]
        for m in range(cols // 2):
            x = src[m]
            uv = ((x & u_keep) >> u_down) | (x >> v_down)
            dst[2 * m] = lut[((x & keep) << y_up) | uv]
            dst[2 * m + 1] = lut[((x & y1_keep) >> y1_down) | uv]


def index_image(yuyv: np.ndarray, lut: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Colour masks at half resolution: ``(H/2, W/2)`` uint8 from a YUYV ``(H, 2W)`` frame.

    Output pixel ``(r, c)`` is the LUT entry of row ``2r``'s macropixel ``c`` (its first luma).
    ``lut`` is a full or a coarse table (``vision.lut``; its size says which). Pass ``out`` to
    reuse a buffer.
    """
    bits = _check(yuyv, lut)
    h, w2 = yuyv.shape
    shape = (h // 2, w2 // 4)
    if out is None:
        out = np.empty(shape, dtype=np.uint8)
    elif out.shape != shape or out.dtype != np.uint8:
        raise ValueError(f"out must be uint8 of shape {shape}, got {out.dtype} {out.shape}")
    words = np.ascontiguousarray(yuyv).view(np.uint32)
    if bits == 8:
        _subsampled(words, lut, LUT_PLACES, out)
    else:
        _subsampled_coarse(words, lut, *_coarse_shifts(bits), out)
    return out


def index_image_full(
    yuyv: np.ndarray, lut: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """Colour masks at full resolution, ``(H, W)`` uint8 (``out``: a buffer to reuse)."""
    bits = _check(yuyv, lut)
    shape = (yuyv.shape[0], yuyv.shape[1] // 2)
    if out is None:
        out = np.empty(shape, dtype=np.uint8)
    elif out.shape != shape or out.dtype != np.uint8:
        raise ValueError(f"out must be uint8 of shape {shape}, got {out.dtype} {out.shape}")
    words = np.ascontiguousarray(yuyv).view(np.uint32)
    if bits == 8:
        _full(words, lut, LUT_PLACES, out)
    else:
        # Y1's top b bits (at bit 16 + s, s = 8 - b) go to bit 2b: down by 24 - 3b
        _full_coarse(words, lut, *_coarse_shifts(bits), np.uint32(24 - 3 * bits), out)
    return out


def as_words(index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``index`` as C-contiguous rows of whole 64-bit words, eight pixels each: its pixels
    (``index`` itself where its rows are contiguous and whole words, else a copy padded with
    pixels of no class) and those viewed as words. The kernels that go by a class's pixels
    read a row eight pixels at a time so, and skip the words without it (``vision.ball``,
    ``vision.goals``)."""
    h, w = index.shape
    if w % 8 or not index.flags.c_contiguous:
        padded = np.zeros((h, -(-w // 8) * 8), dtype=np.uint8)
        padded[:, :w] = index
        index = padded
    return index, index.view(np.uint64)


@numba.njit(cache=True)
def every_byte(colour: int) -> np.uint64:
    """A colour's mask (its low byte) in each byte of a uint64: ``as_words``' words ANDed with
    it hold the colour's pixels (eight at a time, in ``vision.goals`` and the ball's kernels)."""
    return np.uint64(colour & 0xFF) * np.uint64(0x0101010101010101)


def subsampling(frame_width: int, index_width: int = 320) -> int:
    """How many frame pixels one index-image pixel spans each way: 2 for a frame at least
    twice ``index_width`` wide (every other row and column), else 1 (every pixel)."""
    return 2 if frame_width >= 2 * index_width else 1


def index_shape(frame_shape: tuple[int, ...], index_width: int = 320) -> tuple[int, int]:
    """The index image's ``(rows, columns)`` for a YUYV frame of shape ``(H, 2W)``."""
    step = subsampling(frame_shape[1] // 2, index_width)
    return frame_shape[0] // step, frame_shape[1] // 2 // step


def classify(
    yuyv: np.ndarray, lut: np.ndarray, index_width: int = 320, out: np.ndarray | None = None
) -> np.ndarray:
    """The index image of a YUYV ``(H, 2W)`` frame at the resolution ``index_width`` asks
    for (``subsampling``): ``index_image`` for a wide frame, ``index_image_full`` else."""
    if subsampling(yuyv.shape[1] // 2, index_width) == 2:
        return index_image(yuyv, lut, out)
    return index_image_full(yuyv, lut, out)


# --- painting --------------------------------------------------------------------------------

PAINT_COLOURS = {
    "orange": (255, 128, 0),
    "green": (0, 150, 0),
    "white": (255, 255, 255),
    "yellow": (255, 230, 0),
    "sky_blue": (0, 190, 255),
    "blue": (0, 0, 230),
    "red": (230, 0, 0),
    "pink": (255, 80, 180),
    "black": (0, 0, 0),
}
NO_CLASS_GREY = (128, 128, 128)


def _paint_colour(colour) -> tuple[int, int, int]:
    if colour.name in PAINT_COLOURS:
        return PAINT_COLOURS[colour.name]
    # Unknown class: the pure colour at the middle of its hue range.
    lo, hi = colour.hue
    hue = ((lo + ((hi - lo) % 360) / 2.0) % 360) / 60.0
    x = 1.0 - abs(hue % 2.0 - 1.0)
    rgb = [(1, x, 0), (x, 1, 0), (0, 1, x), (0, x, 1), (x, 0, 1), (1, 0, x)][int(hue) % 6]
    return tuple(int(255 * c) for c in rgb)


def palette(config: Config) -> np.ndarray:
    """RGB for each of the 256 colour masks: the colour of the lowest bit set, else grey."""
    table = np.empty((256, 3), dtype=np.uint8)
    table[:] = NO_CLASS_GREY
    masks = np.arange(256)
    for colour in sorted(config.colours, key=lambda c: c.bit, reverse=True):
        table[(masks & colour.mask) != 0] = _paint_colour(colour)
    return table


def paint(index: np.ndarray, config: Config) -> np.ndarray:
    """The painted image: ``(h, w, 3)`` uint8, pure colour per class, grey for none."""
    return palette(config)[index]


def draw_cross(image: np.ndarray, x: float, y: float, size: int, colour) -> None:
    """A ``+`` of half-width ``size`` centred at ``(x, y)``, clipped to the image."""
    h, w = image.shape[:2]
    xi, yi = round(x), round(y)
    if 0 <= yi < h:
        image[yi, max(xi - size, 0) : min(xi + size + 1, w)] = colour
    if 0 <= xi < w:
        image[max(yi - size, 0) : min(yi + size + 1, h), xi] = colour


def draw_circle(image: np.ndarray, x: float, y: float, radius: float, colour) -> None:
    """A one-pixel circle outline, clipped to the image."""
    h, w = image.shape[:2]
    steps = max(int(2 * np.pi * radius * 1.5), 8)
    angles = np.linspace(0.0, 2 * np.pi, steps, endpoint=False)
    us = np.rint(x + radius * np.cos(angles)).astype(int)
    vs = np.rint(y + radius * np.sin(angles)).astype(int)
    inside = (us >= 0) & (us < w) & (vs >= 0) & (vs < h)
    image[vs[inside], us[inside]] = colour
