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

The columns are read once a frame (``column_runs``): every scanned column, gathered and
run-length encoded, feeds both the vertical scans and the field boundary, which then walk
runs, not pixels (a column of a real frame is some 18 runs of 240 pixels). The rows are read
eight pixels at a time (``as_words``): a row without the colour is passed over at once, and
one with it is turned into bitsets of the colour and of its background, a bit a pixel, in
which each stretch and what lies before and after it are found 64 pixels at a time
(``_scan_row``). On the real 320x240 frames of RoboCup 2009, each frame in turn with the
OpenCV way's work between them, the horizontal scan took 16-22 against 26-36 us a frame with
each row run-length encoded (the same lines on every frame).

``scan_pairs`` finds the Bioloid port's two-coloured posts: a run of colour A followed, within a
few pixels, by a run of colour B.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numba
import numpy as np

from vision._bits import bit_count, highest_bit, lowest_bit
from vision.index_image import as_words, every_byte
from vision.stages import StageSpec

#: The stages of this module (``vision.stages``): the columns run-length encoded once, the
#: field's edge and the vertical scan lines read from those runs, the horizontal scan lines,
#: and the white lines' points taken from the scan lines below that edge.
COLUMN_RUNS_STAGE = StageSpec("column_runs", ("index",), ("column_runs",))
FIELD_BOUNDARY_STAGE = StageSpec("field_boundary", ("column_runs",), ("boundary",))
SCAN_HORIZONTAL_STAGE = StageSpec("scan_horizontal", ("index", "boundary"), ("horizontal",))
SCAN_VERTICAL_STAGE = StageSpec("scan_vertical", ("column_runs",), ("vertical",))
LINE_POINTS_STAGE = StageSpec(
    "line_points", ("horizontal", "vertical", "boundary"), ("line_points",)
)

HORIZONTAL = 0
VERTICAL = 1
MAX_LINES = 8192
_ALL_BYTES = np.uint64(0xFFFFFFFFFFFFFFFF)
_LOW_7 = np.uint64(0x7F7F7F7F7F7F7F7F)  # each byte's low seven bits
_HIGH_1 = np.uint64(0x8080808080808080)  # each byte's high bit
_GATHER = np.uint64(0x0102040810204080)  # byte i's low bit to bit 56 + i (``_byte_bits``)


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


@numba.njit(cache=True, boundscheck=False)
def _runs(px, n, relevant, values, starts):
    """Run-length encode one line's ``relevant`` bits: ``values[i]`` held from ``starts[i]``
    to ``starts[i+1]``. Returns the number of runs and the OR of all values.

    Bits no spec reads are dropped first, so that a noisy row whose pixels flip between
    classes no scan looks at is one run, not dozens.
    """
    m = 0
    prev = -1
    present = 0
    for pos in range(n):
        v = px[pos] & relevant
        if v != prev:
            values[m] = v
            starts[m] = pos
            m += 1
            prev = v
            present |= v
    starts[m] = n
    return m, present


@numba.njit(cache=True, boundscheck=False)
def _scan_runs(values, starts, m, n, line, k, spec, out, count):
    """Algorithm 2 for one spec over a run-length encoded line (same result as walking the
    pixels one by one, in far fewer steps: a carpet row is a few dozen runs)."""
    colour, background = spec[0], spec[1]
    before_min, colour_min, after_min, window, colour_max = (
        spec[2],
        spec[3],
        spec[4],
        spec[5],
        spec[6],
    )
    i = 0
    while i < m:
        before = 0
        while i < m and (values[i] & background) != 0 and (values[i] & colour) == 0:
            before += starts[i + 1] - starts[i]
            i += 1
        if i >= m:
            break
        stretch = starts[i]
        first = -1
        last = -1
        found = 0
        while i < m and not ((values[i] & background) != 0 and (values[i] & colour) == 0):
            if values[i] & colour:
                found += starts[i + 1] - starts[i]
                if first < 0:
                    first = starts[i]
                last = starts[i + 1] - 1
            i += 1
        pos = starts[i]
        stop = min(pos + window, n)
        after = 0
        j = i
        while j < m and starts[j] < stop:
            if (values[j] & background) != 0 and (values[j] & colour) == 0:
                after += min(starts[j + 1], stop) - starts[j]
            j += 1
        # The image border is unknown, not "not background": next to it, ask only for as
        # much background as the image shows on that side, but always for some.
        reaches_border = stretch - before == 0
        need_before = min(before_min, max(before, 1)) if reaches_border else before_min
        need_after = max(1, min(after_min, n - pos))
        ok = before >= need_before and found >= colour_min and after >= need_after
        if ok and (colour_max == 0 or found <= colour_max) and count < out.shape[0]:
            out[count, 0] = k
            out[count, 1] = line
            out[count, 2] = first
            out[count, 3] = last
            out[count, 4] = found
            count += 1
    return count


@numba.njit(cache=True, inline="always")
def _byte_bits(word, pattern):
    """The bytes of an eight-pixel ``word`` holding any bit of ``pattern`` (the mask in every
    byte) as the 8 low bits of the result, pixel 0 lowest: a byte's high bit set where it holds
    one, then the eight high bits gathered by one multiplication (no two partial products
    meet, so nothing carries into the top byte)."""
    held = word & pattern
    high = (((held & _LOW_7) + _LOW_7) | held) & _HIGH_1
    return ((high >> np.uint64(7)) * _GATHER) >> np.uint64(56)


@numba.njit(cache=True, inline="always")
def _next_set(bits, i, beyond):
    """The first bit at or after ``i`` set in the bitset ``bits`` (uint64 words, bit ``j`` of
    word ``j // 64``), else ``beyond``."""
    k = i >> 6
    if k >= bits.size:
        return beyond
    word = bits[k] & (_ALL_BYTES << np.uint64(i & 63))
    while word == 0:
        k += 1
        if k >= bits.size:
            return beyond
        word = bits[k]
    return 64 * k + int(lowest_bit(word))


@numba.njit(cache=True, inline="always")
def _last_set(bits, i):
    """The last bit before ``i`` set in the bitset ``bits``, else -1."""
    if i <= 0:
        return -1
    k = (i - 1) >> 6
    word = bits[k] & (_ALL_BYTES >> np.uint64(63 - ((i - 1) & 63)))
    while word == 0:
        k -= 1
        if k < 0:
            return -1
        word = bits[k]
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
            word &= _ALL_BYTES << np.uint64(a & 63)
        if k == (b - 1) >> 6:
            word &= _ALL_BYTES >> np.uint64(63 - ((b - 1) & 63))
        total += int(bit_count(word))
    return total


@numba.njit(cache=True, boundscheck=False)
def _scan_row(row_words, w, line, k, spec, colour_bits, ground_bits, other_bits, out, count):
    """Algorithm 2 for one spec along one row, a bit a pixel: the row's eight-pixel words
    (``as_words``) turned into a bitset of the colour's pixels and one of the background's
    (background, not the colour), in which each stretch (what is not background) around a
    pixel of the colour, the background before it and the ``window`` after it are found and
    counted 64 pixels at a time. The lines are ``_scan_runs``' on the row's runs (the oracle
    test of ``tests/vision/test_scanlines.py`` holds both to a pixel-by-pixel walk); a stretch
    with no pixel of the colour, which the runs also walk, is no line of it."""
    colour, background = spec[0], spec[1]
    before_min, colour_min, after_min, window, colour_max = (
        spec[2],
        spec[3],
        spec[4],
        spec[5],
        spec[6],
    )
    in_colour, in_ground = every_byte(colour), every_byte(background)
    held = np.uint64(0)
    for q in range(row_words.size):
        held |= row_words[q] & in_colour
    if held == 0:
        return count  # (most rows of a frame hold no line)
    n = row_words.size
    for b in range(colour_bits.size):
        colours, grounds = np.uint64(0), np.uint64(0)
        for j in range(min(8, n - 8 * b)):
            word = row_words[8 * b + j]
            c = _byte_bits(word, in_colour)
            colours |= c << np.uint64(8 * j)
            grounds |= (_byte_bits(word, in_ground) & ~c) << np.uint64(8 * j)
        colour_bits[b], ground_bits[b] = colours, grounds
        other_bits[b] = ~grounds  # (bits past the row's end: no background)
    pos = 0  # the pixels before it are read
    while True:
        c = _next_set(colour_bits, pos, w)  # the next pixel of the colour
        if c >= w:
            break
        start = _last_set(ground_bits, c) + 1  # the stretch: what is not background
        end = min(_next_set(ground_bits, c, w), w)
        found = _count_set(colour_bits, c, end)
        last = _last_set(colour_bits, end)
        before = start - 1 - _last_set(other_bits, start)  # the background just before it
        after = _count_set(ground_bits, end, min(end + window, w))
        # The image border is unknown, not "not background": next to it, ask only for as
        # much background as the image shows on that side, but always for some.
        reaches_border = start - before == 0
        need_before = min(before_min, max(before, 1)) if reaches_border else before_min
        need_after = max(1, min(after_min, w - end))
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
def _scan_rows(words, w, step, first, specs, out):
    n = (words.shape[1] + 7) // 8  # a row's bitsets: 64 pixels a word
    colour_bits = np.empty(n, dtype=np.uint64)
    ground_bits = np.empty(n, dtype=np.uint64)
    other_bits = np.empty(n, dtype=np.uint64)
    count = 0
    for line in range(first, words.shape[0], step):
        for k in range(specs.shape[0]):
            count = _scan_row(
                words[line],
                w,
                line,
                k,
                specs[k],
                colour_bits,
                ground_bits,
                other_bits,
                out,
                count,
            )
    return count


@numba.njit(cache=True, boundscheck=False)
def _scan_columns(values, starts, counts, present, first, run_step, every, height, specs, out):
    count = 0
    for q in range(0, counts.size, every):
        line = first + q * run_step
        for k in range(specs.shape[0]):
            if present[q] & specs[k, 0]:
                count = _scan_runs(
                    values[q], starts[q], counts[q], height, line, k, specs[k], out, count
                )
    return count


@numba.njit(cache=True)
def spec_bits(specs):
    """The bits any spec of a ``specs_array`` table reads: its colour and its background (the
    bits ``column_runs`` must keep for a scan of them)."""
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
        runs = column_runs(index, int(spec_bits(table)), step=step, first=first)
        return scan_columns(runs, table, step, names)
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
    runs: ColumnRuns, specs, step: int | None = None, names: tuple[str, ...] = ()
) -> ScanLines:
    """The vertical scan (``scan(index, VERTICAL, ...)``) read off a frame's column runs:
    every ``step``-th column from the runs' first (default: every column they hold).

    Raises ValueError where the runs do not hold those columns or lack a bit a spec reads.
    """
    table = _table(specs, names)
    step = runs.step if step is None else step
    every = runs.every(step)
    missing = int(spec_bits(table)) & ~runs.relevant
    if missing:
        raise ValueError(
            f"the column runs keep the bits {runs.relevant:#x}; the scan also reads {missing:#x}"
        )
    out = _scratch()
    n = _scan_columns(
        runs.values,
        runs.starts,
        runs.counts,
        runs.present,
        runs.first,
        runs.step,
        every,
        runs.height,
        table,
        out,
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


# --- column runs ----------------------------------------------------------------------------


@dataclass(slots=True)
class ColumnRuns:
    """Every ``step``-th column of an index image from ``first``, run-length encoded over the
    ``relevant`` bits: column ``first + q * step`` holds ``values[q, i]`` from row
    ``starts[q, i]`` to ``starts[q, i + 1]``, for ``i < counts[q]``; ``present[q]`` is the OR
    of its values. Made by ``column_runs``, which may fill the same arrays frame after frame.
    """

    first: int
    step: int
    relevant: int
    height: int
    width: int
    values: np.ndarray
    starts: np.ndarray
    counts: np.ndarray
    present: np.ndarray

    def every(self, step: int) -> int:
        """How many of the runs' columns apart every ``step``-th column is (ValueError where
        the runs do not hold them)."""
        if step < 1 or step % self.step:
            raise ValueError(
                f"column runs taken {self.step} columns apart hold no scan {step} apart"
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
def _column_runs(index, first, step, relevant, values, starts, counts, present):
    h = index.shape[0]
    buffer = np.empty(h, dtype=np.uint8)  # a column's pixels, gathered
    for q in range(counts.size):
        column = first + q * step
        for i in range(h):
            buffer[i] = index[i, column]
        m, bits = _runs(buffer, h, relevant, values[q], starts[q])
        counts[q] = m
        present[q] = bits


def column_runs(
    index: np.ndarray,
    relevant: int,
    *,
    step: int = 2,
    first: int = 0,
    out: ColumnRuns | None = None,
) -> ColumnRuns:
    """Run-length encode every ``step``-th column of ``index`` from ``first`` over the
    ``relevant`` bits, once for every reader of the columns (``scan_columns``,
    ``boundary_from_runs``). ``out``: the runs of an earlier frame of the same shape, whose
    arrays are filled again (a frame's runs are some 190 KiB, fresh pages on every call)."""
    _check_index(index)
    h, w = index.shape
    if step < 1 or first < 0:
        raise ValueError(f"step must be >= 1 and first >= 0, got step={step} first={first}")
    if out is None or not out.fits((h, w), relevant, step, first):
        k = len(range(first, w, step))
        out = ColumnRuns(
            first,
            step,
            relevant,
            h,
            w,
            np.empty((k, h), dtype=np.uint8),
            np.empty((k, h + 1), dtype=np.int32),
            np.empty(k, dtype=np.int32),
            np.empty(k, dtype=np.uint8),
        )
    _column_runs(index, first, step, relevant, out.values, out.starts, out.counts, out.present)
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
def _boundary_samples(values, starts, counts, every, green, min_run, h, samples):
    n = samples.size
    lifted = np.empty(n, dtype=np.int32)  # each sample's edge lifted to the carpet beyond a line
    strips = 0
    for j in range(n):
        q = j * every
        top = lift = h  # no field in this column
        # Up from the bottom, +2 a carpet pixel and -1 any other: the edge is the top of a
        # run of at least min_run carpet pixels where that score peaks. Lines, a ball or a
        # robot on the carpet cost less than the carpet beyond them gives back (a ball at
        # the feet may be taller than the carpet seen above it); carpet-coloured pixels in
        # the hall above (noise, jeans, a dark stand seen through a teal cast) make up for
        # the rows of hall between only where they are over a third of them. Read by runs:
        # in a run of carpet the score grows to its top, so only a run's top can be the edge.
        # Lifted, the edge may also be the top of _STRIP_ROWS carpet rows at most _LINE_ROWS
        # above such a run's top (the carpet beyond a line), read in the same pass.
        score = 0
        best = best_lift = -2 * h - 1
        solid = False  # whether the lifted edge so far is the top of a run of min_run rows
        i = counts[q] - 1
        while i >= 0:
            end = starts[q, i + 1]
            if values[q, i] & green:
                while i >= 0 and values[q, i] & green:  # runs of carpet and other bits
                    i -= 1
                begin = starts[q, i + 1]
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
            else:
                score -= end - starts[q, i]
                i -= 1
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
def _boundary(values, starts, counts, every, green, min_run, h, step, bridge, out):
    # _boundary_samples then _bridge in one call from Python (each costs a few microseconds)
    samples = np.empty((out.size + step - 1) // step, dtype=np.int32)
    _boundary_samples(values, starts, counts, every, green, min_run, h, samples)
    _bridge(samples, step, bridge, h, out)


#: The field boundary's sampling: every BOUNDARY_STEP-th column.
BOUNDARY_STEP = 4


def field_boundary(
    index: np.ndarray, green: int, *, step: int = BOUNDARY_STEP, min_run: int = 4, bridge: int = 9
) -> np.ndarray:
    """The top edge of the field in each column: ``(w,)`` float32 row, ``h`` where no field.

    Per ``step``-th column, the top of the run of ``min_run`` or more green pixels (or of at
    least ``_STRIP_ROWS`` of them at most ``_LINE_ROWS`` above such a run, where a sampled
    column beside it shows the same within ``_LINE_ROWS``: the carpet beyond the far goal line)
    where a score counted up from the bottom (+2 green, -1 anything else) peaks; then the
    highest edge among ``bridge`` neighbouring samples, so a robot or post standing on the
    field does not cut a notch into it; then interpolated to every column.
    """
    runs = column_runs(index, green, step=step)
    return boundary_from_runs(runs, green, step=step, min_run=min_run, bridge=bridge)


def boundary_from_runs(
    runs: ColumnRuns,
    green: int,
    *,
    step: int = BOUNDARY_STEP,
    min_run: int = 4,
    bridge: int = 9,
) -> np.ndarray:
    """``field_boundary`` read off a frame's column runs, which must hold every ``step``-th
    column from column 0 and keep the ``green`` bits (ValueError otherwise)."""
    if runs.first != 0 or green & ~runs.relevant:
        raise ValueError(
            f"the field boundary needs runs from column 0 keeping the bits {green:#x}; "
            f"these start at column {runs.first} and keep {runs.relevant:#x}"
        )
    every = runs.every(step)
    out = np.empty(runs.width, dtype=np.float32)
    if runs.width == 0:
        return out  # (the kernels index the last sample, which an empty image has not)
    _boundary(
        runs.values,
        runs.starts,
        runs.counts,
        every,
        green,
        min_run,
        runs.height,
        step,
        max(bridge, 1),
        out,
    )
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


def convex_boundary(
    boundary: np.ndarray,
    height: int,
    step: int = 4,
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
