"""Scan lines (thesis section 4.6, Algorithm 2; section 5.2.2 for colour pairs).

A scan runs along every ``step``-th row (horizontal) or column (vertical) of the index image
and looks for *background - colour - background* transitions: a run of at least ``before``
background pixels, then a stretch of non-background pixels holding at least ``colour`` pixels
of the colour searched, then at least ``after`` background pixels among the next ``window``
pixels. Background is green for the SPL (the thesis's GPB / CP / GPA counters); the ball's
background may also include white so that a ball on a line is still found. The scan line
reported runs from the first to the last colour pixel of the stretch.

All colours of one direction are found in one pass over each line. The kernels never read
outside the image, whatever its shape (a property test checks this).

Both directions scan bitsets, a bit a pixel (``_scan_bits``): in those of the colour and of
the background, each stretch around a pixel of the colour and what lies before and after it
are found 64 pixels at a time, rather than pixel by pixel or run by run, whose branches on
every change of class a real frame's noise makes unpredictable. The rows are read eight pixels
at a time (``as_words``): a row without the colour is passed over at once, and one with it is
turned into the bitsets (``_row_bits``). The columns are read once a frame into a bitset per
class bit (``column_bits``), which feeds both the vertical scans and the field boundary. On the
real 320x240 frames of RoboCup 2009, each frame in turn with the OpenCV way's work between
them, the horizontal scan took 16-22 against 26-36 us a frame with each row run-length encoded
(the same lines on every frame).

``scan_pairs`` finds the Bioloid port's two-coloured posts: a run of colour A followed, within a
few pixels, by a run of colour B.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numba
import numpy as np

from vision._bits import ALL_ONES, bit_count, highest_bit, lowest_bit, nonzero_bytes
from vision.index_image import as_words, every_byte
from vision.stages import StageSpec

#: The stages of this module (``vision.stages``): the columns made bitsets once, the field's
#: edge and the vertical scan lines read from those, the horizontal scan lines, and the white
#: lines' points taken from the scan lines below that edge.
COLUMN_BITS_STAGE = StageSpec("column_bits", ("index",), ("column_bits",))
FIELD_BOUNDARY_STAGE = StageSpec("field_boundary", ("column_bits",), ("boundary",))
SCAN_HORIZONTAL_STAGE = StageSpec("scan_horizontal", ("index", "boundary"), ("horizontal",))
SCAN_VERTICAL_STAGE = StageSpec("scan_vertical", ("column_bits", "boundary"), ("vertical",))
LINE_POINTS_STAGE = StageSpec(
    "line_points", ("horizontal", "vertical", "boundary"), ("line_points",)
)

HORIZONTAL = 0
VERTICAL = 1
MAX_LINES = 8192
_NO_BITS = np.uint64(0)
_GATHER = np.uint64(0x0102040810204080)  # byte i's low bit to bit 56 + i (``_byte_bits``)
# (``_column_bits``' transposition: the halves, quarters and eighths of a word it swaps)
_M32 = np.uint64(0x00000000FFFFFFFF)
_M16 = np.uint64(0x0000FFFF0000FFFF)
_M8 = np.uint64(0x00FF00FF00FF00FF)
_LOW_BITS = np.uint64(0x0101010101010101)  # each byte's lowest bit


@dataclass(frozen=True, slots=True)
class ScanSpec:
    """What one colour's scan looks for (all counts in index-image pixels).

    Attributes
    ----------
    colour : int
        Mask of the colour searched.
    background : int
        Mask of the colours that count as background (green, perhaps white).
    before, colour_min, after : int
        The thesis's GPB, CP and GPA thresholds (``colour_min`` at least 1: a stretch with
        no pixel of the colour is no line of it).
    window : int
        How far past the stretch the ``after`` background pixels are counted (thesis: 20).
    colour_max : int
        Longest acceptable run of colour pixels (0: no limit); rejects, for instance, robot
        bodies when looking for thin white lines.
    """

    colour: int
    background: int
    before: int
    colour_min: int
    after: int
    window: int = 20
    colour_max: int = 0

    def __post_init__(self) -> None:
        if self.colour_min < 1:
            raise ValueError(f"a scan's colour_min must be at least 1, not {self.colour_min}")


@dataclass(frozen=True, slots=True)
class ScanLine:
    """One valid scan line, in index-image pixels: along ``line`` from ``start`` to ``end``
    (inclusive), with ``count`` colour pixels; ``direction`` 0 horizontal, 1 vertical."""

    direction: int
    line: int
    start: int
    end: int
    count: int

    @property
    def centre(self) -> tuple[float, float]:
        """``(x, y)`` of its middle."""
        mid = 0.5 * (self.start + self.end)
        return (mid, float(self.line)) if self.direction == HORIZONTAL else (float(self.line), mid)


@dataclass(frozen=True, slots=True)
class ScanLines:
    """The scan lines found for each spec of one direction, as arrays (one row a line):
    columns ``spec, line, start, end, count``. ``names`` names the specs in order, so a caller
    asks for ``of("ball")`` rather than for a position in the spec list."""

    direction: int
    rows: np.ndarray
    names: tuple[str, ...] = ()

    def named(self, names: tuple[str, ...]) -> ScanLines:
        """The same lines with the specs named (``names[k]`` is spec ``k``; ValueError where
        a line's spec has no name)."""
        if len(self.rows) and int(self.rows[:, 0].max()) >= len(names):
            raise ValueError(
                f"scan lines of spec {int(self.rows[:, 0].max())}, but only {len(names)} names"
            )
        return ScanLines(self.direction, self.rows, tuple(names))

    def of(self, spec: int | str) -> np.ndarray:
        """Rows of the lines found for a spec, by name or position (columns line, start, end,
        count)."""
        if isinstance(spec, str):
            try:
                spec = self.names.index(spec)
            except ValueError:
                raise KeyError(
                    f"no scan spec {spec!r}; these are {', '.join(self.names) or 'unnamed'}"
                ) from None
        if len(self.names) == 1 and spec == 0:  # every row is that spec's (a view, no mask)
            return self.rows[:, 1:]
        return self.rows[self.rows[:, 0] == spec, 1:]

    def lines(self, spec: int | str) -> list[ScanLine]:
        return [ScanLine(self.direction, *map(int, r)) for r in self.of(spec)]


def specs_array(specs) -> np.ndarray:
    """Pack ``ScanSpec`` objects for the kernels (do it once, not per frame)."""
    return np.array(
        [
            [s.colour, s.background, s.before, s.colour_min, s.after, s.window, s.colour_max]
            for s in specs
        ],
        dtype=np.int32,
    ).reshape(-1, 7)


@numba.njit(cache=True, inline="always")
def _byte_bits(word, pattern):
    """The bytes of an eight-pixel ``word`` holding any bit of ``pattern`` (the mask in every
    byte) as the 8 low bits of the result, pixel 0 lowest: a byte's high bit set where it holds
    one, then the eight high bits gathered by one multiplication (no two partial products
    meet, so nothing carries into the top byte)."""
    high = nonzero_bytes(word & pattern)
    return ((high >> np.uint64(7)) * _GATHER) >> np.uint64(56)


@numba.njit(cache=True, inline="always")
def _next_set(bits, i, beyond):
    """The first bit at or after ``i`` set in the bitset ``bits`` (uint64 words, bit ``j`` of
    word ``j // 64``), else ``beyond``."""
    k = i >> 6
    if k >= bits.size:
        return beyond
    word = bits[k] & (ALL_ONES << np.uint64(i & 63))
    while word == 0:
        k += 1
        if k >= bits.size:
            return beyond
        word = bits[k]
    return 64 * k + int(lowest_bit(word))


@numba.njit(cache=True, inline="always")
def _last_set(bits, i, flip=_NO_BITS):
    """The last bit before ``i`` set in the bitset ``bits`` (with ``flip`` all ones: not set),
    else -1."""
    if i <= 0:
        return -1
    k = (i - 1) >> 6
    word = (bits[k] ^ flip) & (ALL_ONES >> np.uint64(63 - ((i - 1) & 63)))
    while word == 0:
        k -= 1
        if k < 0:
            return -1
        word = bits[k] ^ flip
    return 64 * k + int(highest_bit(word))


@numba.njit(cache=True, inline="always")
def _count_set(bits, a, b):
    """How many bits of the bitset ``bits`` are set in ``[a, b)``."""
    if b <= a:
        return 0
    total = 0
    for k in range(a >> 6, min((b + 63) >> 6, bits.size)):
        word = bits[k]
        if k == a >> 6:
            word &= ALL_ONES << np.uint64(a & 63)
        if k == (b - 1) >> 6:
            word &= ALL_ONES >> np.uint64(63 - ((b - 1) & 63))
        total += int(bit_count(word))
    return total


@numba.njit(cache=True, boundscheck=False)
def _scan_bits(colour_bits, ground_bits, n, line, k, spec, out, count, skip=0):
    """Algorithm 2 for one spec along one line of ``n`` pixels, a bit a pixel: in the bitsets
    of the colour's pixels and of the background's (background and not the colour), each
    stretch (what is not background) around a pixel of the colour, the background just before
    it and the background among the ``window`` pixels after it are found and counted 64
    pixels at a time (the oracle test of ``tests/vision/test_scanlines.py`` holds this to a
    pixel-by-pixel walk of the thesis's counters). Lines into ``out`` from row ``count``;
    returns the new count. A stretch whose pixels of the colour all lie before pixel ``skip``
    is left out, and one that reaches it is read whole."""
    before_min, colour_min, after_min, window, colour_max = (
        spec[2],
        spec[3],
        spec[4],
        spec[5],
        spec[6],
    )
    pos = skip  # the pixels before it are read
    while True:
        c = _next_set(colour_bits, pos, n)  # the next pixel of the colour
        if c >= n:
            break
        start = _last_set(ground_bits, c) + 1  # the stretch: what is not background
        if start < pos:  # (only where the first stretch begins before ``skip``)
            c = _next_set(colour_bits, start, n)
        end = min(_next_set(ground_bits, c, n), n)
        found = _count_set(colour_bits, c, end)
        last = _last_set(colour_bits, end)
        before = start - 1 - _last_set(ground_bits, start, ALL_ONES)  # background before it
        after = _count_set(ground_bits, end, min(end + window, n))
        # The image border is unknown, not "not background": next to it, ask only for as
        # much background as the image shows on that side, but always for some.
        reaches_border = start - before == 0
        need_before = min(before_min, max(before, 1)) if reaches_border else before_min
        need_after = max(1, min(after_min, n - end))
        ok = before >= need_before and found >= colour_min and after >= need_after
        if ok and (colour_max == 0 or found <= colour_max) and count < out.shape[0]:
            out[count, 0] = k
            out[count, 1] = line
            out[count, 2] = c
            out[count, 3] = last
            out[count, 4] = found
            count += 1
        pos = end
    return count


@numba.njit(cache=True, boundscheck=False)
def _row_bits(row_words, colour, background, colour_bits, ground_bits):
    """A row's eight-pixel words (``as_words``) as ``_scan_bits``' bitsets for one spec's
    ``colour`` and ``background``; False, with nothing made, where the row holds no pixel of
    the colour (most rows of a frame hold no line)."""
    in_colour, in_ground = every_byte(colour), every_byte(background)
    held = np.uint64(0)
    for q in range(row_words.size):
        held |= row_words[q] & in_colour
    if held == 0:
        return False
    n = row_words.size
    for b in range(colour_bits.size):
        colours, grounds = np.uint64(0), np.uint64(0)
        for j in range(min(8, n - 8 * b)):
            word = row_words[8 * b + j]
            c = _byte_bits(word, in_colour)
            colours |= c << np.uint64(8 * j)
            grounds |= (_byte_bits(word, in_ground) & ~c) << np.uint64(8 * j)
        colour_bits[b], ground_bits[b] = colours, grounds
    return True


@numba.njit(cache=True, boundscheck=False)
def _scan_rows(words, w, step, first, specs, out):
    n = (words.shape[1] + 7) // 8  # a row's bitsets: 64 pixels a word
    colour_bits = np.empty(n, dtype=np.uint64)
    ground_bits = np.empty(n, dtype=np.uint64)
    count = 0
    for line in range(first, words.shape[0], step):
        for k in range(specs.shape[0]):
            spec = specs[k]
            if _row_bits(words[line], spec[0], spec[1], colour_bits, ground_bits):
                count = _scan_bits(colour_bits, ground_bits, w, line, k, spec, out, count)
    return count


@numba.njit(cache=True, boundscheck=False)
def _scan_columns(planes, first, bits_step, every, height, specs, from_row, out):
    n = planes.shape[2]
    colour_bits = np.empty(n, dtype=np.uint64)
    ground_bits = np.empty(n, dtype=np.uint64)
    count = 0
    for q in range(0, planes.shape[1], every):
        line = first + q * bits_step
        for k in range(specs.shape[0]):
            spec = specs[k]
            if not _mask_bits(planes, q, spec[0], colour_bits):
                continue  # (a column without the colour has no line of it)
            _mask_bits(planes, q, spec[1], ground_bits)
            for b in range(n):
                ground_bits[b] &= ~colour_bits[b]
            count = _scan_bits(
                colour_bits, ground_bits, height, line, k, spec, out, count, from_row
            )
    return count


@numba.njit(cache=True)
def spec_bits(specs):
    """The bits any spec of a ``specs_array`` table reads: its colour and its background (the
    bits ``column_bits`` must keep for a scan of them)."""
    relevant = 0
    for k in range(specs.shape[0]):
        relevant |= specs[k, 0] | specs[k, 1]
    return relevant


def scan(
    index: np.ndarray,
    direction: int,
    specs,
    step: int = 2,
    first: int = 0,
    names: tuple[str, ...] = (),
) -> ScanLines:
    """Scan every ``step``-th row (``HORIZONTAL``) or column (``VERTICAL``) from ``first`` for
    the transitions of each ``ScanSpec`` (or of a table from ``specs_array``); ``names``, if
    given, names the specs in order (as ``ScanLines.named`` does, checked before the scan)."""
    _check_index(index)
    if step < 1 or first < 0:
        raise ValueError(f"step must be >= 1 and first >= 0, got step={step} first={first}")
    table = _table(specs, names)
    if direction == VERTICAL:
        bits = column_bits(index, int(spec_bits(table)), step=step, first=first)
        return scan_columns(bits, table, step, names)
    out = _scratch()
    n = _scan_rows(as_words(index)[1], index.shape[1], step, first, table, out)
    return ScanLines(direction, out[:n].copy(), names)


def _table(specs, names: tuple[str, ...]) -> np.ndarray:
    # (a table is specs_array's, made once of checked ScanSpecs: not checked again per frame)
    table = specs if isinstance(specs, np.ndarray) else specs_array(specs)
    if names and len(names) < len(table):
        raise ValueError(f"{len(table)} scan specs, but only {len(names)} names")
    return table


def scan_columns(
    bits: ColumnBits,
    specs,
    step: int | None = None,
    names: tuple[str, ...] = (),
    from_row: int = 0,
) -> ScanLines:
    """The vertical scan (``scan(index, VERTICAL, ...)``) read off a frame's column bitsets:
    every ``step``-th column from their first (default: every column they hold). With
    ``from_row``, only the lines with a pixel of their colour at or below that row (read
    whole): the pipeline's vertical scan starts at the field boundary's highest point
    (``first_row_below``), above which no line's centre is a line point.

    Raises ValueError where the bitsets do not hold those columns or lack a bit a spec reads.
    """
    table = _table(specs, names)
    step = bits.step if step is None else step
    every = bits.every(step)
    missing = int(spec_bits(table)) & ~bits.relevant
    if missing:
        raise ValueError(
            f"the column bitsets keep the bits {bits.relevant:#x}; the scan also reads {missing:#x}"
        )
    out = _scratch()
    n = _scan_columns(
        bits.planes, bits.first, bits.step, every, bits.height, table, max(from_row, 0), out
    )
    return ScanLines(VERTICAL, out[:n].copy(), names)


_SCRATCH = threading.local()


def _scratch() -> np.ndarray:
    """The kernels' output buffer, one per thread: 160 KiB allocated afresh on every call
    was an mmap, page faults and a munmap per scan."""
    out = getattr(_SCRATCH, "out", None)
    if out is None:
        out = _SCRATCH.out = np.empty((MAX_LINES, 5), dtype=np.int32)
    return out


def first_row_below(boundary: np.ndarray, step: int) -> int:
    """The first of every ``step``-th row from 0 that reaches the field: no row above the
    field boundary's highest point (its least row) holds a line point (``line_points`` keeps
    a line's centre on or below the boundary), so the horizontal scan starts here. On real
    frames of RoboCup 2009 a third of the rows (the stands above the carpet) are left unread,
    and the horizontal scan took 0.030-0.031 ms against 0.034-0.035 ms."""
    top = _least(boundary) if boundary.size else 0.0  # (np.min: 5 us a frame, mostly calling)
    return step * math.ceil(top / step) if math.isfinite(top) and top > 0 else 0


@numba.njit(cache=True)
def _least(values):
    least = values[0]
    for v in values:
        least = min(least, v)
    return float(least)


def scan_horizontal(index, specs, step: int = 2) -> ScanLines:
    return scan(index, HORIZONTAL, specs, step)


def scan_vertical(index, specs, step: int = 2) -> ScanLines:
    return scan(index, VERTICAL, specs, step)


# --- column bitsets ------------------------------------------------------------------------


@dataclass(slots=True)
class ColumnBits:
    """Every ``step``-th column of an index image from ``first``, as a bitset over its rows for
    each bit of ``relevant``: bit ``r`` of ``planes[b, q]`` (64 rows a uint64 word) is set where
    row ``r`` of column ``first + q * step`` holds class bit ``b``. Made by ``column_bits``,
    which may fill the same array frame after frame."""

    first: int
    step: int
    relevant: int
    height: int
    width: int
    planes: np.ndarray  # (8, columns, words) uint64; only the relevant bits' are filled

    def every(self, step: int) -> int:
        """How many of the bitsets' columns apart every ``step``-th column is (ValueError
        where they do not hold them)."""
        if step < 1 or step % self.step:
            raise ValueError(
                f"column bitsets taken {self.step} columns apart hold no scan {step} apart"
            )
        return step // self.step

    def fits(self, shape: tuple[int, int], relevant: int, step: int, first: int) -> bool:
        return (self.height, self.width, self.relevant, self.step, self.first) == (
            *shape,
            relevant,
            step,
            first,
        )


@numba.njit(cache=True, boundscheck=False)
def _mask_bits(planes, q, mask, out):
    """Column ``q``'s bitset of the pixels holding any bit of ``mask`` (the OR of its bits'
    planes) into ``out``; whether any is set."""
    held = np.uint64(0)
    first = True
    for b in range(8):
        if (mask >> b) & 1:
            for k in range(out.size):
                out[k] = planes[b, q, k] if first else out[k] | planes[b, q, k]
                held |= out[k]
            first = False
    if first:
        out[:] = 0
    return held != 0


@numba.njit(cache=True, boundscheck=False, inline="always")
def _eight_rows(words, r0, n, q, b):
    """Rows ``r0`` to ``r0 + n - 1`` (``n`` at most 8) of word ``q`` (eight pixels of each row)
    as one uint64: bit ``i`` of byte ``j`` set where row ``r0 + i`` holds class bit ``b`` at
    pixel ``j``. Each row's word is shifted so that bit ``b`` of every byte is its lowest,
    masked, and shifted up to bit ``i``: byte ``j`` then gathers the rows of pixel ``j``, a bit
    a row (three operations a row; testing each byte for any bit of a mask took six)."""
    gathered = np.uint64(0)
    for i in range(n):
        gathered |= ((words[r0 + i, q] >> b) & _LOW_BITS) << np.uint64(i)
    return gathered


@numba.njit(cache=True, boundscheck=False, inline="always")
def _sixty_four_rows(words, r, h, q, b):
    """Rows ``r`` to ``r + 63`` of word ``q`` as eight ``_eight_rows``, the image's rows only:
    where all are in it (every word of the bitsets but the last), eight rows each, a constant
    count the compiler unrolls with no test of a row (the columns took 10-30 % longer with one
    test a row)."""
    if r + 64 <= h:
        return (
            _eight_rows(words, r, 8, q, b),
            _eight_rows(words, r + 8, 8, q, b),
            _eight_rows(words, r + 16, 8, q, b),
            _eight_rows(words, r + 24, 8, q, b),
            _eight_rows(words, r + 32, 8, q, b),
            _eight_rows(words, r + 40, 8, q, b),
            _eight_rows(words, r + 48, 8, q, b),
            _eight_rows(words, r + 56, 8, q, b),
        )
    return (
        _eight_rows(words, r, _rows_of(r, h), q, b),
        _eight_rows(words, r + 8, _rows_of(r + 8, h), q, b),
        _eight_rows(words, r + 16, _rows_of(r + 16, h), q, b),
        _eight_rows(words, r + 24, _rows_of(r + 24, h), q, b),
        _eight_rows(words, r + 32, _rows_of(r + 32, h), q, b),
        _eight_rows(words, r + 40, _rows_of(r + 40, h), q, b),
        _eight_rows(words, r + 48, _rows_of(r + 48, h), q, b),
        _eight_rows(words, r + 56, _rows_of(r + 56, h), q, b),
    )


@numba.njit(cache=True, inline="always")
def _rows_of(r0, h):
    """How many of the eight rows from ``r0`` an image of ``h`` rows has."""
    return max(0, min(8, h - r0))


@numba.njit(cache=True, inline="always")
def _swap_bytes(a, b, shift, mask):
    t = ((a >> shift) ^ b) & mask
    return a ^ (t << shift), b ^ t


@numba.njit(cache=True, boundscheck=False)
def _column_bits(words, w, first, step, relevant, planes):
    """Each relevant bit's plane of the chosen columns, 64 rows by 8 columns at a time: eight
    ``_eight_rows`` of a word (byte ``j`` of the ``k``-th: its pixel ``j``'s rows ``8k`` to
    ``8k + 7``) are transposed as an 8x8 matrix of bytes (three rounds of swaps), which leaves
    in the ``j``-th the 64 rows of pixel ``j``: one word of that column's bitset, stored once.
    Held in registers, not in an array: in one, the same work took twice as long."""
    h, n_words = words.shape
    columns, n64 = planes.shape[1], planes.shape[2]
    s32, s16, s8 = np.uint64(32), np.uint64(16), np.uint64(8)
    for b in range(8):
        if not (relevant >> b) & 1:
            continue
        bit = np.uint64(b)
        for k in range(n64):
            r = 64 * k
            for q in range(n_words):
                x0 = 8 * q  # the word's first pixel, and its first column read
                c = 0 if x0 <= first else (x0 - first + step - 1) // step
                if c >= columns or first + c * step > x0 + 7:
                    continue
                g0, g1, g2, g3, g4, g5, g6, g7 = _sixty_four_rows(words, r, h, q, bit)
                g0, g4 = _swap_bytes(g0, g4, s32, _M32)
                g1, g5 = _swap_bytes(g1, g5, s32, _M32)
                g2, g6 = _swap_bytes(g2, g6, s32, _M32)
                g3, g7 = _swap_bytes(g3, g7, s32, _M32)
                g0, g2 = _swap_bytes(g0, g2, s16, _M16)
                g1, g3 = _swap_bytes(g1, g3, s16, _M16)
                g4, g6 = _swap_bytes(g4, g6, s16, _M16)
                g5, g7 = _swap_bytes(g5, g7, s16, _M16)
                g0, g1 = _swap_bytes(g0, g1, s8, _M8)
                g2, g3 = _swap_bytes(g2, g3, s8, _M8)
                g4, g5 = _swap_bytes(g4, g5, s8, _M8)
                g6, g7 = _swap_bytes(g6, g7, s8, _M8)
                x = first + c * step
                while x <= x0 + 7 and c < columns:
                    j = x - x0
                    if j < 4:
                        bits = g0 if j == 0 else g1 if j == 1 else g2 if j == 2 else g3
                    else:
                        bits = g4 if j == 4 else g5 if j == 5 else g6 if j == 6 else g7
                    planes[b, c, k] = bits
                    c += 1
                    x += step


def column_bits(
    index: np.ndarray,
    relevant: int,
    *,
    step: int = 2,
    first: int = 0,
    out: ColumnBits | None = None,
) -> ColumnBits:
    """Every ``step``-th column of ``index`` from ``first`` as bitsets of its rows, one for each
    bit of ``relevant``, made once for every reader of the columns (``scan_columns``,
    ``boundary_from_bits``). ``out``: the bitsets of an earlier frame of the same shape, filled
    again.

    On the real 320x240 frames of RoboCup 2009 a column is some 18 runs of 240 pixels: read
    pixel by pixel and run-length encoded, the columns took 53-57 us a frame, most of it in
    branches on noise; as bitsets, in which every step is the same whatever the pixels, 31-34
    us (each frame in its own buffer, the OpenCV way's work between frames; alternate runs).
    Each row's bit taken by a shift rather than a test of its byte, and no test of a row in
    the words wholly inside the image: 18-19 us against 24-25 us for the carpet's and the
    lines' bits of every other column (the kernel alone, after the OpenCV way's work, its
    index image read just before as the pipeline's is).
    """
    _check_index(index)
    h, w = index.shape
    if step < 1 or first < 0:
        raise ValueError(f"step must be >= 1 and first >= 0, got step={step} first={first}")
    if out is None or not out.fits((h, w), relevant, step, first):
        k = len(range(first, w, step))
        planes = np.zeros((8, k, (h + 63) // 64), dtype=np.uint64)  # (all words stored)
        out = ColumnBits(first, step, relevant, h, w, planes)
    _column_bits(as_words(index)[1], w, first, step, relevant & 0xFF, out.planes)
    return out


# --- line points ----------------------------------------------------------------------------


@numba.njit(cache=True)
def _line_centres(horizontal, vertical, boundary, out):
    n = 0
    last = boundary.size - 1
    for i in range(horizontal.shape[0]):
        x = 0.5 * (horizontal[i, 1] + horizontal[i, 2])
        y = float(horizontal[i, 0])
        if y >= boundary[min(max(int(x + 0.5), 0), last)]:
            out[n, 0], out[n, 1] = x, y
            n += 1
    for i in range(vertical.shape[0]):
        x = float(vertical[i, 0])
        y = 0.5 * (vertical[i, 1] + vertical[i, 2])
        if y >= boundary[min(max(int(x + 0.5), 0), last)]:
            out[n, 0], out[n, 1] = x, y
            n += 1
    return n


@dataclass(frozen=True, slots=True)
class LinePoints:
    """Centres of white scan lines, ``(n, 2)`` float32 ``(x, y)``."""

    points: np.ndarray

    def __len__(self) -> int:
        return len(self.points)


def line_points(horizontal: np.ndarray, vertical: np.ndarray, boundary: np.ndarray) -> np.ndarray:
    """Centres ``(x, y)`` of white scan lines (rows ``line, start, end, count``) on or below
    the field boundary: ``(n, 2)`` float32, horizontal lines first."""
    out = np.empty((len(horizontal) + len(vertical), 2), dtype=np.float32)
    return out[: _line_centres(horizontal, vertical, boundary, out)]


# --- colour pairs (Bioloid posts) -----------------------------------------------------------


@numba.njit(cache=True, boundscheck=False)
def _pairs(lines, step, mask_a, mask_b, min_a, min_b, max_gap, out):
    count = 0
    n = lines.shape[1]
    for line in range(0, lines.shape[0], step):
        px = lines[line]
        pos = 0
        while pos < n and count < out.shape[0]:
            if (px[pos] & mask_a) == 0:
                pos += 1
                continue
            start_a = pos
            while pos < n and (px[pos] & mask_a) != 0:
                pos += 1
            end_a = pos - 1
            gap = 0
            while pos < n and gap <= max_gap and (px[pos] & mask_b) == 0:
                gap += 1
                pos += 1
            if end_a - start_a + 1 < min_a or gap > max_gap or pos >= n:
                continue
            start_b = pos
            while pos < n and (px[pos] & mask_b) != 0:
                pos += 1
            if pos - start_b >= min_b:
                out[count, 0] = line
                out[count, 1] = start_a
                out[count, 2] = end_a
                out[count, 3] = start_b
                out[count, 4] = pos - 1
                count += 1
    return count


def _check_index(index: np.ndarray) -> None:
    if index.ndim != 2 or index.dtype != np.uint8:
        raise ValueError(f"expected a uint8 index image, got {index.dtype} {index.shape}")


def scan_pairs(
    index: np.ndarray,
    direction: int,
    mask_a: int,
    mask_b: int,
    *,
    min_a: int = 2,
    min_b: int = 2,
    max_gap: int = 2,
    step: int = 2,
) -> np.ndarray:
    """Colour A then colour B along each scanned line (section 5.2.2).

    Returns
    -------
    numpy.ndarray
        ``(n, 5)`` int32 rows ``line, start_a, end_a, start_b, end_b``.
    """
    _check_index(index)
    lines = index if direction == HORIZONTAL else np.ascontiguousarray(index.T)
    out = np.empty((MAX_LINES, 5), dtype=np.int32)
    n = _pairs(lines, step, mask_a, mask_b, min_a, min_b, max_gap, out)
    return out[:n].copy()


# --- field boundary -------------------------------------------------------------------------


#: The carpet beyond a line (``_boundary_samples``): at least this many rows of it, at most
#: ``_LINE_ROWS`` rows between it and the run of carpet below.
_STRIP_ROWS = 2
_LINE_ROWS = 2


@numba.njit(cache=True, boundscheck=False)
def _boundary_samples(planes, every, green, min_run, h, samples):
    n = samples.size
    lifted = np.empty(n, dtype=np.int32)  # each sample's edge lifted to the carpet beyond a line
    carpet = np.empty(planes.shape[2], dtype=np.uint64)
    strips = 0
    for j in range(n):
        _mask_bits(planes, j * every, green, carpet)
        top = lift = h  # no field in this column
        # Up from the bottom, +2 a carpet pixel and -1 any other: the edge is the top of a
        # run of at least min_run carpet pixels where that score peaks. Lines, a ball or a
        # robot on the carpet cost less than the carpet beyond them gives back (a ball at
        # the feet may be taller than the carpet seen above it); carpet-coloured pixels in
        # the hall above (noise, jeans, a dark stand seen through a teal cast) make up for
        # the rows of hall between only where they are over a third of them. Read by runs of
        # the carpet's bitset: in a run the score grows to its top, so only a run's top can
        # be the edge. Lifted, the edge may also be the top of _STRIP_ROWS carpet rows at most
        # _LINE_ROWS above such a run's top (the carpet beyond a line), read in the same pass.
        score = 0
        best = best_lift = -2 * h - 1
        solid = False  # whether the lifted edge so far is the top of a run of min_run rows
        above = h  # the rows from here down are read
        # (until even carpet in every row above could not bring the score back to either peak)
        while above > 0 and score + 2 * above >= min(best, best_lift):
            bottom = _last_set(carpet, above)  # the next run of carpet up, by its lowest row
            if bottom < 0:
                break  # (no carpet above: the score only falls)
            score -= above - 1 - bottom
            begin = _last_set(carpet, bottom, ALL_ONES) + 1
            end = bottom + 1
            rows = end - begin
            score += 2 * rows
            if rows >= min_run:
                if score >= best:
                    best, top = score, begin
                if score >= best_lift:
                    best_lift, lift, solid = score, begin, True
            elif solid and rows >= _STRIP_ROWS and lift - end <= _LINE_ROWS:
                if score >= best_lift:
                    best_lift, lift, solid = score, begin, False
            above = begin
        samples[j], lifted[j] = top, lift
        strips += lift < top
    # The carpet just beyond a line, too thin for a run of the edge, lifts it where it goes
    # on in a neighbouring sample: at the field's far end the strip behind the goal line is
    # 2-3 rows deep (on real frames of RoboCup 2009), and the goal's posts stand on that
    # line; a speck of the carpet's colour in the hall just above its edge goes on sideways
    # no further than itself.
    if strips < 2:
        return
    previous = h  # the sample before this one, as it was before it was lifted
    for j in range(n):
        solid_here = samples[j]
        if lifted[j] < solid_here:
            left = (
                j > 0 and lifted[j - 1] < previous and abs(lifted[j - 1] - lifted[j]) <= _LINE_ROWS
            )
            right = (
                j + 1 < n
                and lifted[j + 1] < samples[j + 1]
                and abs(lifted[j + 1] - lifted[j]) <= _LINE_ROWS
            )
            if left or right:
                samples[j] = lifted[j]
        previous = solid_here


@numba.njit(cache=True, boundscheck=False)
def _bridge(samples, step, bridge, h, out):
    # The highest edge among `bridge` neighbouring samples, then linear interpolation.
    w = out.size
    half = bridge // 2
    last = samples.size - 1
    for j in range(samples.size):
        best = h
        for q in range(max(j - half, 0), min(j + half, last) + 1):
            best = min(best, samples[q])
        out[min(j * step, w - 1)] = best
    for j in range(last):
        a, b = j * step, min((j + 1) * step, w - 1)
        for x in range(a + 1, b):
            out[x] = out[a] + (out[b] - out[a]) * (x - a) / (b - a)
    for x in range(last * step + 1, w):
        out[x] = out[last * step]


@numba.njit(cache=True, boundscheck=False)
def _boundary(planes, every, green, min_run, h, step, bridge, out):
    # _boundary_samples then _bridge in one call from Python (each costs a few microseconds)
    samples = np.empty((out.size + step - 1) // step, dtype=np.int32)
    _boundary_samples(planes, every, green, min_run, h, samples)
    _bridge(samples, step, bridge, h, out)


#: The field boundary's sampling: every BOUNDARY_STEP-th column.
BOUNDARY_STEP = 4
#: The least run of carpet (rows) whose top the field boundary takes for the carpet's edge.
BOUNDARY_MIN_RUN = 4


def field_boundary(
    index: np.ndarray,
    green: int,
    *,
    step: int = BOUNDARY_STEP,
    min_run: int = BOUNDARY_MIN_RUN,
    bridge: int = 9,
) -> np.ndarray:
    """The top edge of the field in each column: ``(w,)`` float32 row, ``h`` where no field.

    Per ``step``-th column, the top of the run of ``min_run`` or more green pixels (or of at
    least ``_STRIP_ROWS`` of them at most ``_LINE_ROWS`` above such a run, where a sampled
    column beside it shows the same within ``_LINE_ROWS``: the carpet beyond the far goal line)
    where a score counted up from the bottom (+2 green, -1 anything else) peaks; then the
    highest edge among ``bridge`` neighbouring samples, so a robot or post standing on the
    field does not cut a notch into it; then interpolated to every column.
    """
    bits = column_bits(index, green, step=step)
    return boundary_from_bits(bits, green, step=step, min_run=min_run, bridge=bridge)


def boundary_from_bits(
    bits: ColumnBits,
    green: int,
    *,
    step: int = BOUNDARY_STEP,
    min_run: int = BOUNDARY_MIN_RUN,
    bridge: int = 9,
) -> np.ndarray:
    """``field_boundary`` read off a frame's column bitsets, which must hold every ``step``-th
    column from column 0 and keep the ``green`` bits (ValueError otherwise)."""
    if bits.first != 0 or green & ~bits.relevant:
        raise ValueError(
            f"the field boundary needs column bitsets from column 0 keeping the bits "
            f"{green:#x}; these start at column {bits.first} and keep {bits.relevant:#x}"
        )
    every = bits.every(step)
    out = np.empty(bits.width, dtype=np.float32)
    if bits.width == 0:
        return out  # (the kernels index the last sample, which an empty image has not)
    _boundary(bits.planes, every, green, min_run, bits.height, step, max(bridge, 1), out)
    return out


@numba.njit(cache=True, boundscheck=False)
def _convex_minorant(boundary, step, height, hull_x, hull_y, out):
    w = boundary.size
    n = 0
    for j in range((w - 1) // step + 2):
        x = min(j * step, w - 1)
        y = boundary[x]
        if y >= height or (n and hull_x[n - 1] == x):
            continue  # no carpet in this column (or the last column, sampled already)
        # Andrew's monotone chain: the last vertex is dropped while it lies below (a larger
        # row than) the chord from the one before it to this point: it is then no vertex of
        # the greatest convex function at or above them all
        while n >= 2:
            x1, y1, x2, y2 = hull_x[n - 2], hull_y[n - 2], hull_x[n - 1], hull_y[n - 1]
            if (y2 - y1) * (x - x1) >= (y - y1) * (x2 - x1):
                n -= 1
            else:
                break
        hull_x[n], hull_y[n] = x, y
        n += 1
    k = 0
    for x in range(w):
        out[x] = boundary[x]
        if n < 2 or x < hull_x[0] or x > hull_x[n - 1]:
            continue
        while k + 2 < n and hull_x[k + 1] <= x:
            k += 1
        x1, y1, x2, y2 = hull_x[k], hull_y[k], hull_x[k + 1], hull_y[k + 1]
        out[x] = min(out[x], y1 + (y2 - y1) * (x - x1) / (x2 - x1))


#: The columns apart at which ``convex_boundary`` samples the field boundary.
CONVEX_STEP = 4


def convex_boundary(
    boundary: np.ndarray,
    height: int,
    step: int = CONVEX_STEP,
    out: np.ndarray | None = None,
    hull: np.ndarray | None = None,
) -> np.ndarray:
    """The field boundary's convex minorant: ``(w,)`` float32, the greatest convex function
    of the column (rows grow downward) at or above ``boundary``'s every ``step``-th column
    that shows carpet (a row above ``height``, the index image's).

    The carpet seen from on it is a convex region of the image, so its far edge is a convex
    function of the column. A robot, a laptop or a person standing on the carpet hides its
    far edge over their width, and ``field_boundary`` comes down to their feet there where
    they are wider than it bridges; the minorant runs on above them, along the edge beside.
    (B-Human's field boundary is such a hull.) Beyond the first and last columns that show
    carpet, and where fewer than two do, it is ``boundary`` itself.

    ``out`` (``(w,)`` float32) and ``hull`` (``(2, w + 1)`` float64 scratch) are buffers a
    caller that runs every frame keeps (``vision.ball.BallDetector``): without them each call
    allocates its own.
    """
    w = boundary.size
    if hull is None:
        hull = np.empty((2, w + 1), dtype=np.float64)
    if out is None:
        out = np.empty(w, dtype=np.float32)
    if out.shape != (w,) or out.dtype != np.float32 or hull.shape != (2, w + 1):
        raise ValueError(
            f"buffers for a boundary of {w} columns: out (w,) float32 and hull (2, w + 1), "
            f"got {out.dtype} {out.shape} and {hull.shape}"
        )
    _convex_minorant(boundary, max(int(step), 1), height, hull[0], hull[1], out)
    return out
