"""Goal detection: posts as tall columns of a goal colour that stand on the carpet and rise
above its far edge, paired by the goal's known shape.

The thesis finds posts from horizontal scan lines with green on both sides of the goal colour,
clustered, a post being a cluster whose base touches the field. On real NAO V3 frames that rule
reports a goal in 17 % of the frames that show none: a far white line seen at a grazing angle
turns bluish and is classed "sky-blue" (the carpet above it looks like a post's base), the
shaded side of a near line and the white tee under the ball reach "yellow" (the simulator's
``SPL_HALL`` light, ``walk-to-ball``'s tee and ``centre-circle`` aim at these; the tests also
build them as index images). A post is not just a patch of a goal's colour; it has a shape and
a place. So here, per goal colour:

1. **Columns**: in every column of the index image, the longest vertical run of the colour
   (gaps of up to ``max_gap`` pixels bridged: noise, a net's string in front).
2. **Candidates**: neighbouring columns whose runs are at least ``min_run`` pixels long and end
   on about the same row, joined into one candidate (``measure_groups``): its columns
   ``x0..x1``, its top (the highest run's top) and its base (the median of the runs' bottoms, so
   that a line touching one column does not lower it). Where something in front (a robot, a
   person) hides part of a post's lower half, its columns end at different rows and group
   apart: touching groups with the same top in view, each tall and thin (``_post_piece``), are
   joined back into one post (``join_occluded``), whose foot is that of the columns reaching lowest.
   Where a tinted camera broke a post's colour up column by column (its pixels fall to no class
   in patches), touching groups each thinner than a post, around the tallest and sharing its
   rows, are one post too if together they have most of a post's shape and stand apart from
   their colour (``_join_fragments``).
3. **Rules**, in order (``POST_RULES``); each candidate keeps what was measured:

   * ``min_rise``: it rises above the carpet's far edge (the highest field boundary over the
     candidate and a margin beside it, so a wide near post's own notch does not count) by this
     many pixels: a line on the carpet never rises above the carpet. Where the carpet reaches
     the image's top row, that cannot be seen: the candidate must then be at least
     ``min_cut_height`` tall;
   * ``min_width`` and ``min_height``: at least as wide and (unless the image's top edge cuts
     it) as tall as a post at the far end of the field: 10 cm and 80 cm some 10 m away are
     3.6 and 29 px in a 320x240 index image, so a one- or two-pixel column of a goal colour
     (a dark cable, the seam of a pair of jeans, a noisy patch of the stands seen through a
     teal cast) is not one;
   * ``min_elongation``: height over width (a post is eight times taller than wide; a line
     seen at a grazing angle is wider than tall); not asked of a post the image's top edge
     cuts above the carpet's edge, whose visible part may be short;
   * ``min_carpet``: it stands on the carpet: in this share of its columns, carpet or line
     (``base_colours``) lies within ``base_rows`` below its base (or half its width, for a
     near post's shadow; past pixels no class holds, such as the dark far carpet, and past
     the ball lying before its foot); the base
     lies at least ``min_sink`` less ``base_blur`` below the carpet's far edge (a poster on
     the wall behind the goal ends above it, on the wall, whose paint may well pass for
     white; a far post's foot blurs into the carpet behind the goal line), ``crossbar_blur``
     less again for a post ``crossbar_min_elongation`` times taller than wide whose crossbar
     leaves its top toward one side only (``_bar_alone``: a goal at the carpet's far end
     stands just before that edge; a poster has no crossbar). A post whose
     lower end lies within ``base_rows`` of the image's bottom edge, no carpet found below
     it, is close by with its foot below the image (a robot at its own goal's post, on real
     frames of RoboCup 2009): its carpet is read beside its lowest ``base_rows`` rows instead,
     the lesser share of strips as wide as it on either side (``_carpet_beside``; none where a
     side edge cuts it too), and with the camera's pose it is placed by its top, or nowhere
     where the image's top edge cuts it too (``foot_below``). Any other post without the
     carpet below it may have a faded lower part (``faded_foot``: a thin post before the
     white boards behind a goal, on real frames of RoboCup 2009): where only pixels of no
     class and of its colour, that colour in ``faded_min_colour`` of their rows, lie between
     its columns' ends and the carpet, within ``faded_reach`` times its height (and the
     boards' white where its edge columns share their chroma, and specks of another class
     no more than ``faded_max_speckle`` rows long, the sensor's chroma noise), and that
     foot lies ``behind_min_sink`` below the carpet's far edge, its base is that foot
     (``faded``: how many rows of it faded; its colour measures are its coloured part's).
     This is read after ``join_occluded`` (``take_faded_foot``): the pieces of a post split by
     something in front are one post by then, and a piece's faded edge is not its foot;
   * ``min_colour``: its colour fills each quarter of its height (a yellow poster's corner
     above a line below is not one post); a row's run of the colour through its columns counts
     as far as it goes on beside them, up to its width (a post a rolled camera slants past its
     columns, whose other columns ended too high to group with them);
   * ``max_side_colour``: little of its colour beside it, in strips as wide as it on either
     side over its rows: a post stands apart from what is behind it, where a leg in jeans, a
     robot's blue parts or the stands seen through a teal cast are patches of the colour that
     go on sideways (on real frames of RoboCup 2009: 0.17-0.69 for those, 0.02-0.18 for most
     posts; of a post joined from pieces, beside the whole of it: each piece's strips held
     the others, and a leg in jeans is many pieces too);
   * ``width_tolerance``: with the camera's pose, its width is a post's where its base
     stands (of a post the image's side edge cuts, which shows less of its width, only that
     it is no wider).

   A candidate cut by the top edge where the carpet reaches the top row too, shorter than
   ``min_cut_height`` but passing the other rules, is a post only as one of a pair
   (``paired_only``): the lower end of a far goal's posts as a walking robot looks down. A
   joined post that fails only ``min_carpet`` (its foot hidden too) is likewise a post only in
   a pair, with the camera's pose: it is then placed on the ground by its top (the ray through
   its top meets the plane of the crossbar's upper edge), its foot must be seen on the carpet
   (no more than ``hidden_foot_margin`` above its far edge: the neighbouring field's goal,
   behind this one's, is not), and the goal's centre lies between the feet.

   A candidate that fails ``min_carpet`` alone, no side edge cutting it and
   ``behind_min_elongation`` times taller than wide (``behind_cut_min_elongation`` where the
   image's top edge cuts it) over all its own columns (``own_columns``: those beside it that
   hold its colour down most of its rows, their runs broken by the camera), is a post
   standing behind something that hides its foot (``stands_behind``: a person or a robot in
   front, most of the goals missed on real frames of RoboCup 2009) when the carpet begins
   below it within ``behind_reach`` times its visible height, more than ``base_rows`` below
   it and ``behind_min_sink`` below the carpet's far edge (the thing in front stands on the
   carpet: where the carpet begins at its far edge, the boards hide the foot of the
   neighbouring field's goal; that edge as it runs on behind the thing in front, read
   ``behind_edge_reach`` post heights to either side, where the boundary came down to its
   feet; or, at a goal's corner, its crossbar leaving its top to one side, nowhere above the
   image's bottom edge: something near the camera before it), and its colour makes at most
   ``max_surround`` of what lies around it (its own columns and crossbar left out), and no
   goal's net crosses it (``behind_max_mesh``). With the camera's pose it is placed by its
   top, and that foot must lie below the carpet's far edge and no lower than where the carpet
   begins below the thing in front; one the image's top edge cuts has no top to be placed
   by, and is then no post. One that nothing stands before so has its foot where its faded
   lower part meets the carpet, that foot sunk below the carpet's far edge only as far as an
   ordinary post's base (``min_sink`` less ``base_blur``), if its colour shows down to the
   carpet (``take_faded_foot``: a goal at the carpet's far end with a banner right behind it,
   on field B of RoboCup 2009; the goal behind the boards shows none of its colour over them).

4. **Goal**: among the posts, the pair that best fits one goal: bases far enough apart for the
   distance they imply (with the camera's pose, the bases' ground positions ``GOAL_POST_SPACING_M``
   apart within ``spacing_tolerance``; without it, the separation against the posts' widths,
   since both scale with distance), bases at similar heights, and when both tops are in view,
   a crossbar of the colour joining them (``min_crossbar``). Without such a pair, the tallest
   post alone, with the side its crossbar leaves toward when it is seen, among those that
   stand apart from their colour: at most ``max_lone_surround`` of the pixels around it
   (``surround``) hold it; where its own columns (``own_columns``) go on to the image's side
   edge, a post the edge cuts, they are left out of that too. On real frames of RoboCup
   2009, the robots' blue parts and legs in jeans that passed every rule as a lone sky-blue
   post had 0.09-0.35 of it around them (median 0.18), most posts 0.01-0.07. One whose top
   and foot are both in view must also be ``lone_min_elongation`` times taller than wide: a
   person's trousers on the carpet, seen sky-blue, were 2.3-3.1, whole posts alone 3.9 and
   more.

With the pose, the goal's centre on the ground and its distance and bearing from the camera
come from both posts' bases, or from one post and the direction its crossbar takes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from common.lazy import LazySequence
from hal.geometry import CameraPose, Intrinsics, plane_point
from hal.spl import GOAL_HEIGHT_M, GOAL_POST_DIAMETER_M, GOAL_POST_SPACING_M
from vision._bits import ALL_ONES, nonzero_bytes
from vision._bits import bit_count as _bit_count
from vision._bits import lowest_bit as _lowest_bit
from vision.index_image import as_words, every_byte
from vision.profile import GoalRules
from vision.stages import StageSpec

#: The goal stage (``vision.stages``): the goals, and every post candidate measured.
GOALS_STAGE = StageSpec("goals", ("index", "boundary", "pose"), ("goals", "post_candidates"))

#: The rules in the order they are tried; a candidate's ``rejected_by`` names the first it fails.
POST_RULES = (
    "min_rise",
    "min_width",
    "min_height",
    "min_elongation",
    "min_carpet",
    "min_colour",
    "max_side_colour",
    "width_tolerance",
)
_MIN_CARPET = POST_RULES.index("min_carpet")
_WIDTH_TOLERANCE = POST_RULES.index("width_tolerance")

#: Most column groups one colour is searched for in a frame (the rest are ignored).
MAX_GROUPS = 160

#: Most rows of the ball's colour, in post widths, that ``min_carpet`` looks past below a
#: post's base for the carpet: a ball (13 cm across, a post 10 cm wide) lying before the
#: post's foot, nearer the camera than the post, as on real frames of RoboCup 2009 of balls
#: kicked at a post.
_BALL_WIDTHS = 4


@numba.njit(cache=True, boundscheck=False)
def count_colour(words: np.ndarray, y: int, every: np.uint64, c0: int, c1: int) -> int:
    """How many of row ``y``'s pixels ``c0`` to ``c1`` (inclusive; none where ``c1 < c0``)
    hold a bit of a colour, eight at a time: ``words`` are ``as_words``' and ``every`` the
    colour's mask in each byte of a uint64. A word's bytes that hold it get their high bit
    set, without a carry from one byte into the next, and those bits are counted."""
    if c1 < c0:
        return 0
    k0, k1 = c0 >> 3, c1 >> 3
    total = 0
    for k in range(k0, k1 + 1):
        held = words[y, k] & every
        if k == k0:  # (the lowest byte is the first pixel: little-endian)
            held &= ALL_ONES << np.uint64(8 * (c0 & 7))
        if k == k1:
            held &= ALL_ONES >> np.uint64(8 * (7 - (c1 & 7)))
        total += int(_bit_count(nonzero_bytes(held)))
    return total


@numba.njit(cache=True, boundscheck=False)
def longest_runs(
    index: np.ndarray,
    words: np.ndarray,
    w: int,
    colours: np.ndarray,
    max_gap: int,
    runs: np.ndarray,
) -> None:
    """Per column and per colour of ``colours``, the longest run of that colour's pixels (gaps
    up to ``max_gap`` bridged): its first and last row into ``runs[c, 0]`` and ``runs[c, 1]``
    (-1 where the column has none; the first of two as long). ``index`` and ``words`` are
    ``as_words``' pixels and words, ``w`` the image's own width (the pixels may be padded to
    whole words); ``runs`` is (len(colours), 5, w) int32, rows 2-4 scratch for each column's
    open run.

    A goal's colour is sparse (a few percent of the pixels, even where a tinted camera scatters
    it over the stands), so the work goes by its pixels, not by all pixels: rows are read eight
    pixels at a time as one 64-bit word, once for every colour; the words that hold any of
    them are listed first, and in each only its pixels with a colour are visited, by their
    lowest set bit (a word's first pixel is its lowest byte: little-endian, as x86-64 and
    ARMv8 are); a run is closed only when the next pixel of its column shows it has ended. On
    the real 320x240 frames of RoboCup 2009, each frame in turn, 9-15 us for the yellow and
    30-40 us for the sky-blue, against 0.28 ms for a pass that updates every column at every
    row; listing the words without a branch on each, rather than testing each word and then
    each of its eight pixels, took that sky-blue from 34-49 us (noise on the stands, through a
    teal cast, holds it or not as no branch predictor learns)."""
    h = index.shape[0]
    k = colours.size
    every = np.empty(k, dtype=np.uint64)  # each colour in each byte
    union = np.uint64(0)
    for c in range(k):
        every[c] = every_byte(colours[c])
        union |= every[c]
    byte = np.uint64(0xFF)
    n_words = words.shape[1]
    live = np.empty(n_words, dtype=np.int64)  # a row's words that hold a colour
    for c in range(k):
        for x in range(w):
            runs[c, 0, x], runs[c, 1, x], runs[c, 2, x], runs[c, 3, x] = -1, -1, -1, -1
            runs[c, 4, x] = 0
    for y in range(h):
        row_words = words[y]
        # which words hold a colour, without a branch on each ...
        n = 0
        for q in range(n_words):
            live[n] = q
            n += (row_words[q] & union) != 0
        for i in range(n):
            q = live[i]
            for c in range(k):
                tops, bottoms = runs[c, 0], runs[c, 1]
                start, last, best = runs[c, 2], runs[c, 3], runs[c, 4]
                held = row_words[q] & every[c]
                # ... and in each, only its pixels that hold it, lowest byte first.
                while held:
                    b = _lowest_bit(held) >> np.uint64(3)  # its byte
                    held &= ~(byte << (b << np.uint64(3)))
                    x = 8 * q + int(b)
                    s, t = start[x], last[x]
                    if s < 0:
                        start[x] = y
                    elif y - t - 1 > max_gap:  # the open run ended max_gap rows after t
                        if t - s + 1 > best[x]:
                            best[x], tops[x], bottoms[x] = t - s + 1, s, t
                        start[x] = y
                    last[x] = y
    for c in range(k):
        for x in range(w):
            s, t = runs[c, 2, x], runs[c, 3, x]
            if s >= 0 and t - s + 1 > runs[c, 4, x]:
                runs[c, 0, x], runs[c, 1, x] = s, t


#: Columns of ``measure_groups``'s rows; ``_FOOT`` is measured only on the candidates
#: ``stands_behind`` looks at, ``_SURROUND`` on those and on the accepted (``find_candidates``),
#: -1 on the others; ``_BELOW`` is 1 where the foot lies below the image (``_carpet_beside``);
#: ``_FADED`` the rows of a post's faded lower part (``faded_foot``) its base took in, else 0.
_X0, _X1, _TOP, _BASE, _EDGE, _CARPET, _FILL, _SIDE, _FOOT, _SURROUND, _BELOW, _FADED = range(12)
_PIECES = 12  # how many column groups ``_join_fragments`` joined into it (1: it alone)
_ROW = _PIECES + 1
#: Columns ``find_candidates``' record adds to each row: the first rule failed (-1: none),
#: the flags (0 or 1), the width a post should have where it stands and that place (x, y; NaN
#: without the camera's pose).
_FAILED, _PAIRED, _JOINED, _BEHIND, _EXPECTED, _GROUND = range(_ROW, _ROW + 6)
_RECORD = _GROUND + 2


@numba.njit(cache=True, boundscheck=False)
def _group_columns(
    tops: np.ndarray,
    bottoms: np.ndarray,
    boundary: np.ndarray,
    min_run: int,
    edge_margin: int,
    out: np.ndarray,
) -> int:
    """``measure_groups``' groups, their shape only: columns, top, base and the carpet's far
    edge over and beside them into ``out`` (the other measures not yet taken); how many."""
    w = tops.size
    ends = np.empty(w, dtype=np.int64)  # a group's column ends, sorted for their median
    n = 0
    x = 0
    while x < w and n < out.shape[0]:
        if tops[x] < 0 or bottoms[x] - tops[x] + 1 < min_run:
            x += 1
            continue
        x0 = x
        x += 1
        while x < w and tops[x] >= 0 and bottoms[x] - tops[x] + 1 >= min_run:
            shorter = min(bottoms[x - 1] - tops[x - 1], bottoms[x] - tops[x]) + 1
            if abs(bottoms[x - 1] - bottoms[x]) > max(2, shorter // 4):
                break
            x += 1
        x1 = x - 1
        top = tops[x0]
        for c in range(x0, x1 + 1):
            top = min(top, tops[c])
        base = _median_floor(bottoms, x0, x1 + 1, ends)
        _set_group(out, n, x0, x1, top, base, boundary, edge_margin)
        n += 1
    return n


@numba.njit(cache=True, boundscheck=False)
def _set_group(
    out: np.ndarray,
    g: int,
    x0: int,
    x1: int,
    top: float,
    base: float,
    boundary: np.ndarray,
    edge_margin: int,
) -> None:
    """Row ``g`` of ``out``: a group's columns, top and base, and the carpet's far edge over it
    and ``edge_margin`` more than its width beside it (the other measures not yet taken)."""
    w = boundary.size
    pad = x1 - x0 + 1 + edge_margin
    edge = boundary[max(x0 - pad, 0)]
    for c in range(max(x0 - pad, 0), min(x1 + pad, w - 1) + 1):
        edge = min(edge, boundary[c])
    out[g, _X0], out[g, _X1], out[g, _TOP], out[g, _BASE] = x0, x1, top, base
    out[g, _EDGE], out[g, _FOOT], out[g, _SURROUND] = edge, -1.0, -1.0
    out[g, _BELOW], out[g, _FADED], out[g, _PIECES] = 0.0, 0.0, 1.0


@numba.njit(cache=True, boundscheck=False)
def _copy_rows(source: np.ndarray, a: int, b: int, target: np.ndarray, m: int) -> int:
    """Rows ``a`` to ``b - 1`` of ``source`` into ``target`` from its row ``m`` on (in place
    too, where ``m`` is at most ``a``); returns the row after them."""
    for q in range(a, b):
        target[m] = source[q]
        m += 1
    return m


@numba.njit(cache=True, boundscheck=False)
def _join_fragments(
    rows: np.ndarray,
    n: int,
    words: np.ndarray,
    colour: int,
    bottoms: np.ndarray,
    boundary: np.ndarray,
    edge_margin: int,
    min_width: float,
    min_elongation: float,
    max_side_colour: float,
) -> int:
    """Join the fragments of a post whose colour the camera broke up column by column: through
    a teal cast a post's pixels fall to no class or to a kindred class in patches (two pixels
    share their chroma), so each column's longest run is a different piece of it and the
    columns group apart, each thinner than ``min_width`` (on real frames of RoboCup 2009 a
    yellow post 8 px wide in pieces of 1-2 px, their runs 13-71 rows long, ending 54 rows
    apart). Around the tallest of a run of touching thin groups, the touching thin groups
    each with at least half its rows beside the tallest's are one post, if together they are
    as wide as ``min_width``, ``min_elongation`` times taller than wide (most of a post: a leg
    in jeans at the image's top edge, broken up so too, showed 2.7) and stand apart, their
    colour at most ``max_side_colour`` of strips as wide as them beside them (``side_colour``:
    a robot's blue parts and a person's jeans, broken up so too, go on sideways), and their
    tops are not all within a row of each other (pieces of one top are what something in front
    of a post left of it, ``join_occluded``'s to join, its foot hidden). Its top is
    their highest, its base their lowest (each piece's own base is its columns' median), and
    its columns' ends (``bottoms``) are at least that base: the carpet is looked for below the
    post, not below where a column's colour broke off. ``words`` are ``as_words``' of the
    index image. In place; returns how many rows are left."""
    w = bottoms.size
    m = 0
    k = 0
    while k < n:
        end = k
        while (
            end < n
            and rows[end, _X1] - rows[end, _X0] + 1 < min_width
            and (end == k or rows[end, _X0] == rows[end - 1, _X1] + 1)
        ):
            end += 1
        if end - k < 2:  # no run of thin pieces here: the group stays as it is
            rows[m] = rows[k]
            m += 1
            k += 1
            continue
        tallest = k
        for q in range(k + 1, end):
            if rows[q, _BASE] - rows[q, _TOP] > rows[tallest, _BASE] - rows[tallest, _TOP]:
                tallest = q
        first, last = tallest, tallest
        while first > k and _beside(rows, first - 1, tallest):
            first -= 1
        while last < end - 1 and _beside(rows, last + 1, tallest):
            last += 1
        m = _copy_rows(rows, k, first, rows, m)
        x0, x1 = int(rows[first, _X0]), int(rows[last, _X1])
        top, base = rows[first, _TOP], rows[first, _BASE]
        for q in range(first + 1, last + 1):
            top, base = min(top, rows[q, _TOP]), max(base, rows[q, _BASE])
        level = True  # their tops within a row: something in front split it (join_occluded)
        for q in range(first + 1, last + 1):
            level = level and abs(rows[q, _TOP] - rows[first, _TOP]) <= 1
        if (
            last > first
            and not level
            and x1 - x0 + 1 >= min_width
            and base - top + 1 >= min_elongation * (x1 - x0 + 1)
            and side_colour(words, w, colour, x0, x1, int(top), int(base)) <= max_side_colour
        ):
            _set_group(rows, m, x0, x1, top, base, boundary, edge_margin)
            rows[m, _PIECES] = last - first + 1
            for c in range(x0, x1 + 1):
                bottoms[c] = max(bottoms[c], int(base))
            m += 1
        else:
            m = _copy_rows(rows, first, last + 1, rows, m)
        m = _copy_rows(rows, last + 1, end, rows, m)
        k = end
    return m


@numba.njit(cache=True, boundscheck=False)
def _beside(rows: np.ndarray, q: int, p: int) -> bool:
    """Whether group ``q`` has at least half its rows beside group ``p``'s."""
    shared = min(rows[q, _BASE], rows[p, _BASE]) - max(rows[q, _TOP], rows[p, _TOP]) + 1
    half: bool = 2 * shared >= rows[q, _BASE] - rows[q, _TOP] + 1
    return half


@numba.njit(cache=True, boundscheck=False)
def _joinable(rows: np.ndarray, k: int, n: int, min_height: float) -> bool:
    """Whether ``join_occluded`` may join group ``k`` of ``n`` to a neighbour: both pieces of a
    post (``_post_piece``), touching, their tops in view and within 2 rows of each other (a
    run it joins has every top within a row of its first's)."""
    if rows[k, _TOP] <= 0 or not _post_piece(rows, k, min_height):
        return False
    for q in (k - 1, k + 1):
        if 0 <= q < n and rows[q, _TOP] > 0 and abs(rows[q, _TOP] - rows[k, _TOP]) <= 2:
            a, b = min(q, k), max(q, k)
            if rows[b, _X0] == rows[a, _X1] + 1 and _post_piece(rows, q, min_height):
                return True
    return False


@numba.njit(cache=True, boundscheck=False)
def measure_groups(
    index: np.ndarray,
    words: np.ndarray,
    colour: int,
    base_colours: int,
    boundary: np.ndarray,
    tops: np.ndarray,
    bottoms: np.ndarray,
    min_run: int,
    edge_margin: int,
    base_rows: int,
    ball: int,
    limits: np.ndarray,
    out: np.ndarray,
) -> int:
    """Group neighbouring long columns ending on about the same row (a post's columns all
    stand on its base; a crossbar's end higher up) and measure each group: its columns, top
    (the highest run's) and base (the median bottom: a line touching one column does not
    lower it), the carpet's far edge over it and beside it, the share of its columns with
    ``base_colours`` below each column's end (within ``base_rows`` classified pixels, or
    half the group's width, past up to ``_BALL_WIDTHS`` widths of the ``ball`` mask), and the
    least share, over the quarters of its height, of rows holding half the median row's count
    of the colour (a row's run through the group going on beside it counted up to the group's
    width), and the share of the colour in strips as wide as the group beside it. Those three
    colour measures are NaN on a group the shape rules (``_shape_rule``, with ``limits`` in
    ``_LIMITS``' order) reject, unless ``join_occluded`` may join it into a post with a
    neighbour (``_joinable``) or it may be a far post's lower end (``_far_end``). ``words``
    are ``as_words``' of ``index``. Rows into ``out``; returns how many."""
    h, w = index.shape
    counts = np.empty(h, dtype=np.int64)  # per row of a group: pixels of the colour
    every = every_byte(colour)
    hist = np.empty(w + 2, dtype=np.int64)  # how many rows have each count
    n = _group_columns(tops, bottoms, boundary, min_run, edge_margin, out)
    n = _join_fragments(
        out, n, words, colour, bottoms, boundary, edge_margin, limits[2], limits[25], limits[26]
    )
    for g in range(n):
        x0, x1 = int(out[g, _X0]), int(out[g, _X1])
        top, base, edge = int(out[g, _TOP]), int(out[g, _BASE]), out[g, _EDGE]
        width, height = x1 - x0 + 1, base - top + 1
        # The shape rules decide most groups (on real frames of RoboCup 2009 five in six: a
        # goal colour scattered over the stands through a teal cast, in patches a pixel or two
        # wide), and what they rule out needs nothing more measured (NaN: not measured); but
        # a piece join_occluded may join into a post, and a far post's lower end, do. (A thin
        # patch of the stands is the shape of a piece too, but alone: measuring each cost the
        # goal stage 0.01 ms a frame on field A's frames.)
        shape = _shape_rule(
            top, base, edge, width, limits[0], limits[1], limits[2], limits[3], limits[4]
        )
        if not (
            shape < 0
            or _far_end(shape, top <= 0, edge >= limits[0], width, limits[2])
            or _joinable(out, g, n, limits[3])
        ):
            out[g, _CARPET], out[g, _FILL], out[g, _SIDE] = np.nan, np.nan, np.nan
            continue
        on_carpet = 0
        # A near post's foot stands in its own shadow, a band of dark carpet no class holds
        # as wide as the post is: look that far down for carpet, at least base_rows (for a
        # group tall enough to be a post: not a patch of bluish line at the frame's top).
        tall = base - top + 1 >= 4 * width
        reach = max(base_rows, width // 2) if tall else base_rows
        # Look further, past unclassified pixels, below a post whose top is in view (its foot
        # stands in the dark far carpet) or one tall enough (a near post's foot stands in its
        # own shadow, darker still where a ball lies before it, as on real frames of RoboCup
        # 2009): not below a short patch the image's top edge cuts (a far bluish line along
        # the top of the frame, classed a goal colour, is no post).
        depth = 3 * reach if top > 0 or tall else reach
        for c in range(x0, x1 + 1):
            # Below each column's own end (a post slanting across the image, the camera
            # rolled, ends higher in some columns than the group's median base), past pixels
            # no class holds (the far carpet at a goal's feet is the darkest, and a tinted
            # camera leaves it out of every class).
            # And past the ball: lying on the carpet before a post's foot (in a goal's mouth,
            # kicked at a post) it hides the foot, and it is at most a few post widths tall;
            # below it, its own shadow, so the search starts again there.
            seen, start, past_ball = 0, bottoms[c], 0
            for y in range(bottoms[c] + 1, h):
                v = index[y, c]
                if v & base_colours:
                    on_carpet += 1
                    break
                if v & ball:
                    past_ball += 1
                    if past_ball > _BALL_WIDTHS * width:
                        break
                    seen, start = 0, y
                    continue
                if v != 0:
                    seen += 1
                if seen >= reach or y - start >= depth:
                    break
        # A row holds the post when it has at least half the group's median row width of the
        # colour: a post seen with the camera rolled (a robot leaning, walking) slants across
        # more columns than it is wide, and the box's fill would call it patchy.
        hist[: width + 1] = 0
        for y in range(top, base + 1):
            k = count_colour(words, y, every, x0, x1)  # (eight pixels at a time)
            # A post slanting past the group's columns (their runs end at rows too far apart
            # to group with the rest) holds the row in a run that goes on beside them: from
            # its first or last column, where that holds the colour.
            if k:
                a, b = x0, x1
                if index[y, x0] & colour:
                    while a > max(x0 - width, 0) and index[y, a - 1] & colour:
                        a -= 1
                if index[y, x1] & colour:
                    while b < min(x1 + width, w - 1) and index[y, b + 1] & colour:
                        b += 1
                k = max(k, min(width, x0 - a + b - x1 + k))
            counts[y - top] = k
            hist[k] += 1
        # the median row count, from the counts' histogram (no sort, no allocation)
        half, seen_rows, median = (height + 1) // 2, 0, 0
        while seen_rows + hist[median] < half:
            seen_rows += hist[median]
            median += 1
        least = max(1.0, 0.5 * median)
        fill = 1.0
        for k in range(4):
            a = (height * k) // 4
            b = max((height * (k + 1)) // 4, a + 1)
            held = 0
            for y in range(a, b):
                if counts[y] >= least:
                    held += 1
            fill = min(fill, held / (b - a))
        carpet = on_carpet / width
        # A post close by, its lower end within base_rows of the image's bottom edge and no
        # carpet found below it (the rows looked at run out of the image, whose last rows a
        # lens darkens): its foot is below the image, and the carpet it stands on shows beside
        # its lower end (on real frames of RoboCup 2009 a robot at its own goal's post).
        if base + base_rows >= h - 1 and carpet < limits[5]:
            carpet = _carpet_beside(index, base_colours, x0, x1, base, min(base_rows, height))
            out[g, _BELOW] = 1.0
        out[g, _CARPET], out[g, _FILL] = carpet, fill
        out[g, _SIDE] = side_colour(words, w, colour, x0, x1, top, base)
    return n


@numba.njit(cache=True, boundscheck=False)
def take_faded_foot(
    index: np.ndarray,
    row: np.ndarray,
    colour: int,
    field: int,
    base_colours: int,
    bottoms: np.ndarray,
    base_rows: int,
    limits: np.ndarray,
    buffer: np.ndarray,
    at_edge: bool,
) -> bool:
    """A post that the shape rules pass, found no carpet below it and does not reach the
    image's bottom edge takes the foot of its faded lower part (``faded_foot``) where most
    of its columns reach the carpet so and the colour shows in ``faded_min_colour`` of its
    rows: ``_BASE`` becomes that foot, ``_FADED`` the rows it added, ``_CARPET`` the share of
    columns that reached it (its colour measures stay those of its coloured part). Whether it
    took one.

    From its top (or the image's top edge) to that foot it must be ``behind_min_elongation``
    times taller than wide, and that foot must lie ``behind_min_sink`` below the carpet's far
    edge (below the boards the carpet begins right at that edge, where the neighbouring
    field's goal behind them stands); ``at_edge``: only as far as an ordinary post's base
    (``min_sink`` less ``base_blur``), where the post's colour shows down to the carpet (a
    goal at the carpet's far end before a banner, as on field B of RoboCup 2009; the boards
    hide the lower part of the goal behind them, which shows none of its colour there).
    ``find_candidates`` asks for that only of a post ``stands_behind`` refused: something
    before a post ends some of its columns on the carpet (a robot's arm crossing it), and
    where it stands is the post's foot. ``limits`` in ``_LIMITS``' order; ``buffer`` scratch
    of ``2 * w``."""
    h = index.shape[0]
    top, base, edge = row[_TOP], row[_BASE], row[_EDGE]
    x0, x1 = int(row[_X0]), int(row[_X1])
    if limits[20] <= 0 or not row[_CARPET] < limits[5] or row[_BELOW] > 0:
        return False
    if base + base_rows >= h - 1:
        return False
    shape = _shape_rule(
        top, base, edge, x1 - x0 + 1, limits[0], limits[1], limits[2], limits[3], limits[4]
    )
    if shape >= 0:
        return False
    reach = limits[20] * (base - top + 1)
    speckle = int(limits[27])
    foot, reached, patches, touching = faded_foot(
        index, colour, field, base_colours, x0, x1, bottoms, reach, base_rows, speckle, buffer
    )
    if at_edge:
        sunk = touching and foot - edge >= limits[6]
    else:
        sunk = foot - edge >= limits[11]
    # Down to that foot it is a post's shape, as slender as one behind something (whose lower
    # part is not seen in its colour either), cut by the image's top edge or not: a poster on
    # the wall, its lower edge above the unclassified hall down to the carpet, is not.
    slender = foot - max(top, 0.0) + 1 >= limits[9] * (x1 - x0 + 1)
    if reached >= limits[5] and patches >= limits[21] and sunk and slender and foot > base:
        row[_BASE], row[_FADED], row[_CARPET] = foot, foot - base, reached
        return True
    return False


@numba.njit(cache=True, boundscheck=False)
def _post_shows(index: np.ndarray, y: int, x0: int, x1: int, colour: int) -> bool:
    """Whether a faded post shows in row ``y`` of its columns ``x0..x1``: one of them holds
    its ``colour`` or no class (``faded_foot``)."""
    for c in range(x0, x1 + 1):
        v = index[y, c]
        if v == 0 or v & colour:
            return True
    return False


@numba.njit(cache=True, boundscheck=False)
def faded_foot(
    index: np.ndarray,
    colour: int,
    field: int,
    base_colours: int,
    x0: int,
    x1: int,
    bottoms: np.ndarray,
    reach: float,
    base_rows: int,
    max_speckle: int,
    buffer: np.ndarray,
) -> tuple[int, float, float, bool]:
    """Where a group's faded lower part meets the carpet: a thin post's lower part seen
    before something bright (the white boards behind a goal) shares its chroma with them
    (two pixels share it, the lens blurs it), and through a teal cast the post's own colour,
    barely one, fades to no class there, but stays darker than the boards. Below each
    column's end (``bottoms``), within ``reach`` rows, only pixels of no class and of the
    colour, to the ``field`` colour, or to a line (``base_colours``) with the field within
    ``base_rows`` below its first row (a post stands on the goal line). Two more go by on
    the way: the line's white with no field that near below it, the boards themselves where
    an edge column of the post shares their chroma (the post's colour shows the thinner
    there, and the neighbouring field's goal behind the boards, its foot at the carpet's far
    edge with none of its colour over them, stays out by that and by ``faded_min_colour``),
    and runs of another class no more than ``max_speckle`` rows long: the sensor's chroma
    noise, which runs down a column over two rows at most, dots a faded part with specks of
    the classes around (a robot or a person before the post is a longer patch, and ends the
    column). Each goes by only where the post still shows in that row (``_post_shows``):
    white or another class across all its columns is something before it.

    Returns the foot (the median of the rows just above where the columns reached the carpet,
    but no more than ``base_rows`` below the colour's last patch: past it, pixels of no class
    are the dark carpet at the post's foot, or the shadow of something before it; -1 where no
    column reached the carpet), the share of the columns that reached it, and the share of
    rows of the faded part (below the lowest column's end, to where the carpet begins) in
    which the colour shows in some column: a faded post keeps patches of its colour, the dark
    back of a person before a post (no class either) has none; and whether the colour shows
    in the foot's row or the one above it, down to the carpet. ``buffer`` is scratch of at
    least ``2 * (x1 - x0 + 1)``."""
    h = index.shape[0]
    n, lowest = 0, 0
    for c in range(x0, x1 + 1):
        lowest = max(lowest, bottoms[c])
        end = min(bottoms[c] + 1 + int(reach), h)
        speck = 0  # rows of another class so far, in a row
        for y in range(bottoms[c] + 1, end):
            v = index[y, c]
            if v & base_colours:
                z = y  # through a line to the carpet below it
                while z < min(y + base_rows, h - 1) and not index[z, c] & field:
                    z += 1
                if index[z, c] & field:
                    buffer[n] = y - 1
                    n += 1
                    break
                if not _post_shows(index, y, x0, x1, colour):
                    break  # white across the whole post is before it
                speck = 0  # the boards' white, no carpet near below: on down through it
            elif v != 0 and not (v & colour):
                speck += 1
                if speck > max_speckle or not _post_shows(index, y, x0, x1, colour):
                    break
            else:
                speck = 0
    if n == 0:
        return -1, 0.0, 0.0, False
    foot = _median_floor(buffer, 0, n, buffer[n:])
    held, last = 0, lowest  # rows with the colour, and the last of them
    for y in range(lowest + 1, foot + 1):
        for c in range(x0, x1 + 1):
            if index[y, c] & colour:
                held += 1
                last = y
                break
    patches = held / max(foot - lowest, 1)
    foot = min(foot, last + base_rows)
    return foot, n / (x1 - x0 + 1), patches, last >= foot - 1


@numba.njit(cache=True, boundscheck=False)
def _carpet_beside(
    index: np.ndarray, base_colours: int, x0: int, x1: int, base: int, rows: int
) -> float:
    """The carpet a post whose foot lies below the image stands on, seen beside it: of the
    strips as wide as columns ``x0..x1`` on either side over its lowest ``rows`` rows (to
    ``base``), the lesser share of ``base_colours`` (0 where the image has no column on one
    side: a post that edge cuts too shows nothing of what it stands on there)."""
    w = index.shape[1]
    width = x1 - x0 + 1
    least = 1.0
    for first, last in ((max(x0 - width, 0), x0 - 1), (x1 + 1, min(x1 + width, w - 1))):
        if last < first:
            return 0.0
        held = 0
        for y in range(base - rows + 1, base + 1):
            for c in range(first, last + 1):
                if index[y, c] & base_colours:
                    held += 1
        least = min(least, held / ((last - first + 1) * rows))
    return least


@numba.njit(cache=True, boundscheck=False)
def side_colour(
    words: np.ndarray, w: int, colour: int, x0: int, x1: int, top: int, base: int
) -> float:
    """The share of ``colour`` in strips as wide as columns ``x0..x1`` on either side of them,
    over rows ``top..base``: a post stands apart from its background; a leg's or a robot's
    patch continues sideways (0 where the image has no column beside it). ``words`` are
    ``as_words``' of an index image ``w`` pixels wide (counted eight pixels at a time)."""
    width = x1 - x0 + 1
    a0, a1 = max(x0 - width, 0), x0 - 1  # the strip left of the columns
    b0, b1 = x1 + 1, min(x1 + width, w - 1)  # and right of them
    every = every_byte(colour)
    held = 0
    for y in range(top, base + 1):
        held += count_colour(words, y, every, a0, a1) + count_colour(words, y, every, b0, b1)
    beside = (max(a1 - a0 + 1, 0) + max(b1 - b0 + 1, 0)) * max(base - top + 1, 0)
    return held / beside if beside else 0.0


@numba.njit(cache=True, boundscheck=False)
def _median_floor(values: np.ndarray, a: int, b: int, buffer: np.ndarray) -> int:
    """The median of ``values[a:b]`` (non-negative), rounded down, as ``int(np.median(...))``
    gives it, but sorted in ``buffer``: no allocation for each of a frame's many groups."""
    n = b - a
    for i in range(n):  # insertion sort: a group is a few columns, a near post some dozens
        v = values[a + i]
        j = i
        while j > 0 and buffer[j - 1] > v:
            buffer[j] = buffer[j - 1]
            j -= 1
        buffer[j] = v
    mid = n // 2
    return int(buffer[mid]) if n % 2 else int((buffer[mid - 1] + buffer[mid]) // 2)


@numba.njit(cache=True, boundscheck=False)
def _shape_rule(
    top: float,
    base: float,
    edge: float,
    width: float,
    min_rise: float,
    min_cut_height: float,
    min_width: float,
    min_height: float,
    min_elongation: float,
) -> int:
    """The first of the shape rules (``min_rise`` to ``min_elongation``, read off a group's
    columns, top, base and the carpet's far edge over it) that a group fails; -1: none."""
    height = base - top + 1
    cut = top <= 0
    # Cut by the image's top edge, a post shows only its lower part, whose shape says
    # little; that it rises above the carpet's edge says it stands up. Where the carpet
    # fills the top row too, neither can be seen: it must then be tall and thin.
    edge_seen = edge >= min_rise
    # (a post's top is above the camera, so above the carpet's far edge: one whose top is in
    # view below a carpet that fills the top row is a cable or a leg)
    if not ((edge - top >= min_rise) if edge_seen else (cut and height >= min_cut_height)):
        return 0
    if width < min_width:
        return 1
    if not (cut or height >= min_height):
        return 2
    if not ((cut and edge_seen) or height >= min_elongation * width):
        return 3
    return -1


@numba.njit(cache=True, boundscheck=False)
def _far_end(first: int, cut: bool, edge_seen: bool, width: float, min_width: float) -> bool:
    """Whether a group that fails shape rule ``first`` may still be the lower end of a far
    post in a pair (``judge_groups``): it fails only ``min_rise``, the image's top edge cuts it
    where the carpet reaches the top row too, and it is a post's width."""
    return first == 0 and cut and not edge_seen and width >= min_width


@numba.njit(cache=True, boundscheck=False)
def judge_groups(
    index: np.ndarray,
    colour: int,
    rows: np.ndarray,
    occluded: np.ndarray,
    w: int,
    min_rise: float,
    min_cut_height: float,
    min_width: float,
    min_height: float,
    min_elongation: float,
    min_carpet: float,
    min_sink: float,
    min_colour: float,
    max_side_colour: float,
    behind_min_elongation: float,
    behind_cut_min_elongation: float,
    min_crossbar: float,
    crossbar_blur: float,
    crossbar_min_elongation: float,
    failed: np.ndarray,
    paired: np.ndarray,
    behind: np.ndarray,
) -> None:
    """``POST_RULES`` but the width's, in their order, on each measured group (``rows`` of
    ``measure_groups``, after ``join_occluded``): into ``failed`` the index of the first rule
    it fails (-1: none), into ``paired`` whether it may still be a post in a pair, into
    ``behind`` whether it may be a post standing behind something that hides its foot (it
    fails only ``min_carpet``, the image's side edge does not cut it and it is
    ``behind_min_elongation`` times taller than wide, ``behind_cut_min_elongation`` where the
    image's top edge cuts it, over its own columns, ``own_columns``: ``stands_behind``
    decides). ``w`` is the
    index image's width. Compiled: written with numpy, these few dozen rows a
    frame cost more than finding them. ``min_sink`` is the profile's less its ``base_blur``;
    a group ``crossbar_min_elongation`` times taller than wide whose crossbar of ``colour``
    leaves its top toward one side only (``_bar_alone`` with ``min_crossbar`` on ``index``)
    may lie ``crossbar_blur`` more above the carpet's far edge."""
    for k in range(rows.shape[0]):
        top, base, edge = rows[k, _TOP], rows[k, _BASE], rows[k, _EDGE]
        width, height = rows[k, _X1] - rows[k, _X0] + 1, base - top + 1
        cut = top <= 0
        edge_seen = edge >= min_rise  # (not: the carpet fills the top row)
        first = _shape_rule(
            top, base, edge, width, min_rise, min_cut_height, min_width, min_height, min_elongation
        )
        carpet = rows[k, _CARPET] >= min_carpet
        sunk = base - edge >= min_sink
        if first < 0 and carpet and not sunk and base - edge >= min_sink - crossbar_blur:
            # A goal at the carpet's far end stands just before it, its foot blurred into the
            # dark carpet there; its crossbar says it is a goal, not a poster on the wall.
            x0, x1 = int(rows[k, _X0]), int(rows[k, _X1])
            sunk = _goal_corner(
                index, colour, x0, x1, int(top), int(base), crossbar_min_elongation, min_crossbar
            )
        checks = (
            carpet and sunk,
            rows[k, _FILL] >= min_colour,
            rows[k, _SIDE] <= max_side_colour,
        )
        if first < 0:
            for rule in range(len(checks)):
                if not checks[rule]:
                    first = _MIN_CARPET + rule
                    break
        failed[k] = first
        # The lower end of a post far away, below a frame's top edge the carpet also reaches:
        # too short to be sure of alone, a post where its pair is found (with the pose, when
        # its width fits too). A post whose lower part something in front hides
        # (``join_occluded``) may have its foot hidden too: without the carpet below, a post
        # only where its pair is found.
        in_colour = checks[1] and checks[2]  # min_colour and max_side_colour
        far_end = _far_end(first, cut, edge_seen, width, min_width) and checks[0] and in_colour
        only_carpet = first == _MIN_CARPET and in_colour
        hidden_foot = occluded[k] and only_carpet
        paired[k] = far_end or hidden_foot
        # (one the image's side edge cuts has no width nor surroundings to tell it from a
        # poster on the wall; one its top edge cuts shows only part of its height, which
        # must then be nearer a whole post's eight widths than a garment's)
        elongation = behind_cut_min_elongation if cut else behind_min_elongation
        behind[k] = False
        if only_carpet and not _cut_by_side(rows, k, w):
            x0, x1 = own_columns(
                index, colour, int(rows[k, _X0]), int(rows[k, _X1]), int(top), int(base)
            )
            behind[k] = 0 < x0 and x1 < w - 1 and height >= elongation * (x1 - x0 + 1)


#: Rows of carpet in a row that ``stands_behind`` takes for the carpet (a speck of noise in a
#: dark shirt is not).
_CARPET_RUN = 3


@numba.njit(cache=True, boundscheck=False)
def edge_behind(boundary: np.ndarray, x0: int, x1: int, span: int) -> float:
    """The carpet's far edge at the middle of columns ``x0..x1`` as it runs on behind what
    stands there: the line through its highest point within ``span`` columns on either side
    (infinite where a side has no column). A robot or a person in front of a post stands on
    the carpet and hides its far edge over their own width, where the field boundary comes
    down to their feet; beyond them the edge shows again, and straight, slanted or not."""
    last = boundary.size - 1
    left, at_left = np.inf, -1
    for c in range(max(x0 - span, 0), x0):
        if boundary[c] < left:
            left, at_left = boundary[c], c
    right, at_right = np.inf, -1
    for c in range(min(x1 + span, last), x1, -1):
        if boundary[c] < right:
            right, at_right = boundary[c], c
    if at_left < 0 or at_right < 0:
        return np.inf
    return left + (right - left) * (0.5 * (x0 + x1) - at_left) / (at_right - at_left)


@numba.njit(cache=True, boundscheck=False)
def stands_behind(
    index: np.ndarray,
    words: np.ndarray,
    row: np.ndarray,
    colour: int,
    field: int,
    base_colours: int,
    least_hidden: int,
    reach: float,
    min_sink: float,
    max_surround: float,
    max_mesh: float,
    boundary: np.ndarray,
    edge_reach: float,
    min_crossbar: float,
    bar_elongation: float,
    feet: np.ndarray,
    buffer: np.ndarray,
) -> bool:
    """Whether a candidate that fails only ``min_carpet`` (``judge_groups``' ``behind``) is a
    post standing behind something that hides its foot: a person sitting or a robot standing
    in front of a goal ends the post's columns in the air, above the carpet's far edge, with
    the thing in front below them (on real frames of RoboCup 2009 most of the goals missed).

    Below such a post, the carpet begins where the thing in front stands: per column, the first
    run of ``_CARPET_RUN`` rows that starts on ``field`` and goes on over ``field`` or
    ``base_colours`` (no run starts on white, which robots and shirts in front show; a line just
    past the carpet's start does not break one), the median row over its columns: more than
    ``least_hidden`` rows below its visible end (the rows ``min_carpet`` looked through), no
    further than ``reach`` times its visible height (some two fifths of the post in view), and
    at least ``min_sink`` rows below the carpet's far edge, for the thing in front stands on the
    carpet, nearer than that edge. That edge is the higher of the field boundary beside the post
    and the line it runs on behind the thing in front (``edge_behind``, from ``edge_reach``
    times the post's visible height to either side): a robot or a person wider than the boundary
    bridges brings it down to their feet. Where no carpet shows below most of its columns down
    to the image's bottom edge, or only in its last ``3 * least_hidden`` rows (on field C of
    RoboCup 2009 a robot's feet close to the camera), what hides its foot stands nearer than
    the image shows: a post then only at a goal's corner, ``bar_elongation`` times taller than
    wide with its crossbar leaving its top to one side (``_bar_alone``), its foot below the
    image. Where the carpet begins right at its far edge, what hides the foot is the field's
    end (the boards, a wall) and the post stands beyond it: the neighbouring field's goal, or
    a poster on the wall. And a post stands apart: its colour makes at most ``max_surround``
    of the pixels around it (three widths to either side, half its height above and below,
    the post itself and its own columns beside it (``own_columns``) left out, and its crossbar
    where one leaves its top: ``_bar_side`` with ``min_crossbar``), where a stand, a leg in
    jeans or a robot's blue parts seen through a teal cast scatter it about (on those frames
    0.01-0.06 around most posts, 0.09-0.55 around every such patch that passed the rest; the
    crossbar made 0.08-0.12 around the post a robot stood before in the simulator's QVGA
    frames). And no goal's net is in front of it: at most ``max_mesh`` of its own box is the
    line's white (``base_colours`` but not ``field``), where the neighbouring field's goal
    seen through this goal's net, over its back, is crossed by the mesh (0.11-0.14 in the
    simulator's ``crowd=2``; posts behind people on those frames 0.05 at most).

    The carpet's row and the share go into ``row[_FOOT]`` and ``row[_SURROUND]`` (-1: not
    measured, or no carpet found; the image's height for a foot below it). ``words`` are
    ``as_words``' of ``index``; ``feet`` and ``buffer`` are scratch of at least the
    candidate's width."""
    h = index.shape[0]
    x0, x1, top, base = int(row[_X0]), int(row[_X1]), int(row[_TOP]), int(row[_BASE])
    width, height = x1 - x0 + 1, base - top + 1
    deepest = min(h - 1, base + int(reach * height))
    for c in range(x0, x1 + 1):
        feet[c - x0] = h  # no carpet below this column
        run = 0
        for y in range(base + 1, h):
            v = index[y, c]
            # a run starts on the carpet and goes on over carpet or line (a line just past
            # the carpet's start is still the carpet)
            run = run + 1 if (v & field) or (run and v & base_colours) else 0
            if run == _CARPET_RUN:
                feet[c - x0] = y - _CARPET_RUN + 1
                break
    # no carpet below most, to the image's bottom edge or within its last rows (the feet of a
    # robot close to the camera, before the post)
    bare = _median_floor(feet, 0, width, buffer) >= h - 3 * least_hidden
    for c in range(width):
        if feet[c] > deepest:
            feet[c] = h  # (not within reach)
    foot = _median_floor(feet, 0, width, buffer)
    if foot >= h:
        # No carpet below most of its columns down to the image's bottom edge: what hides
        # its foot stands nearer than the image shows, so nearer than the carpet's far edge;
        # a goal's corner (its crossbar leaving its top to one side only, tall and thin) is a
        # post behind it.
        if not (
            bare and _goal_corner(index, colour, x0, x1, top, base, bar_elongation, min_crossbar)
        ):
            return False
        row[_FOOT] = h
    else:
        row[_FOOT] = foot
        edge = min(row[_EDGE], edge_behind(boundary, x0, x1, int(edge_reach * height)))
        if foot - base <= least_hidden or foot - edge < min_sink:
            return False
    side = _bar_side(index, colour, x0, x1, top, width, min_crossbar) if top > 0 else 0
    own0, own1 = own_columns(index, colour, x0, x1, top, base)
    share = surround(words, index.shape[1], own0, own1, top, base, colour, side)
    row[_SURROUND] = share
    if share > max_surround:
        return False
    # Seen through a goal's net, a post stands behind that goal: the net's white mesh crosses
    # its columns (the neighbouring field's goal, over this one's back).
    mesh = base_colours & ~field
    crossed = 0
    for y in range(top, base + 1):
        for c in range(x0, x1 + 1):
            if index[y, c] & mesh and not index[y, c] & colour:
                crossed += 1
    return crossed <= max_mesh * width * height


@numba.njit(cache=True, boundscheck=False)
def surround(
    words: np.ndarray,
    w: int,
    x0: int,
    x1: int,
    top: int,
    base: int,
    colour: int,
    bar_side: int = 0,
) -> float:
    """The share of ``colour`` among the pixels around a candidate in columns ``x0..x1``, rows
    ``top..base``: three widths to either side, half its height above and below, the
    candidate itself left out (1.0 where nothing is around it), and so are the rows of a
    crossbar leaving its top toward ``bar_side`` (-1, +1; 0: none) on that side, those
    ``_bar_side`` looks through: a post's own crossbar is no patch of its colour about it.
    ``words`` are ``as_words``' of an index image ``w`` pixels wide.

    Counted eight pixels at a time (``count_colour``): around a near post the pixels are tens
    of thousands (on the simulator's ``nao-v3`` frames a goal seen close took 0.05 ms a frame
    pixel by pixel)."""
    h = words.shape[0]
    width, height = x1 - x0 + 1, base - top + 1
    y0, y1 = max(top - height // 2, 0), min(base + height // 2, h - 1)
    c0, c1 = max(x0 - 3 * width, 0), min(x1 + 3 * width, w - 1)
    half = _near_rows(width)  # the rows _bar_side looked through about the top
    every = every_byte(colour)
    held, total = 0, 0
    for y in range(y0, y1 + 1):
        bar = bar_side != 0 and abs(y - top) <= half
        # the strip left of the candidate, its own columns, the strip right of it
        if not (bar and bar_side < 0):
            held += count_colour(words, y, every, c0, x0 - 1)
            total += x0 - c0
        if not top <= y <= base:
            held += count_colour(words, y, every, x0, x1)
            total += width
        if not (bar and bar_side > 0):
            held += count_colour(words, y, every, x1 + 1, c1)
            total += c1 - x1
    return held / total if total else 1.0


#: Least share of a post's rows in which a column beside it holds the post's colour for that
#: column to be the post's own (``own_columns``).
_OWN_COLUMN = 0.5


@numba.njit(cache=True, boundscheck=False)
def own_columns(
    index: np.ndarray, colour: int, x0: int, x1: int, top: int, base: int
) -> tuple[int, int]:
    """Columns ``x0..x1`` grown by each column beside them that holds ``colour`` in at least
    ``_OWN_COLUMN`` of rows ``top..base``: the post's own, its longest run ended short by
    the camera. Through a teal cast a post's edge columns share their chroma with the dark
    hall beside them and lose its colour every few rows (field B of RoboCup 2009: a post 6 px
    wide kept as its 3 middle columns), and what lies around the post and how slender it is
    are read past them (``judge_groups``' ``behind``, ``stands_behind``)."""
    w = index.shape[1]
    least = _OWN_COLUMN * (base - top + 1)
    while x0 > 0 and _column_count(index, colour, x0 - 1, top, base) >= least:
        x0 -= 1
    while x1 < w - 1 and _column_count(index, colour, x1 + 1, top, base) >= least:
        x1 += 1
    return x0, x1


@numba.njit(cache=True, boundscheck=False)
def _column_count(index: np.ndarray, colour: int, c: int, top: int, base: int) -> int:
    held = 0
    for y in range(top, base + 1):
        if index[y, c] & colour:
            held += 1
    return held


@numba.njit(cache=True, boundscheck=False)
def _cut_by_side(rows: np.ndarray, k: int, w: int) -> bool:
    """Whether group ``k`` touches the left or right edge of an image ``w`` columns wide
    (its width, and what lies beside it, are then not all in view)."""
    cut: bool = rows[k, _X0] <= 0 or rows[k, _X1] >= w - 1
    return cut


@numba.njit(cache=True, boundscheck=False)
def _post_piece(rows: np.ndarray, k: int, min_height: float) -> bool:
    """Whether column group ``k`` can be part of a post: at least half a far post's height and
    three times taller than wide (a crossbar's end is wider than tall; noise is short)."""
    height, width = rows[k, _BASE] - rows[k, _TOP] + 1, rows[k, _X1] - rows[k, _X0] + 1
    tall: bool = height >= min_height / 2 and height >= 3 * width
    return tall


@numba.njit(cache=True, boundscheck=False)
def _soft_edge(rows: np.ndarray, k: int, min_width: float, least: float) -> bool:
    """Whether column group ``k``, at an end of a run ``join_occluded`` joins, is a post's soft
    edge rather than a piece of it: narrower than ``min_width`` and shorter than ``least``
    rows."""
    soft: bool = rows[k, _X1] - rows[k, _X0] + 1 < min_width and (
        rows[k, _BASE] - rows[k, _TOP] + 1 < least
    )
    return soft


@numba.njit(cache=True, boundscheck=False)
def join_occluded(
    rows: np.ndarray,
    min_width: float,
    min_height: float,
    max_side_colour: float,
    out: np.ndarray,
    joined: np.ndarray,
) -> int:
    """Column groups ``measure_groups`` split where something in front hides part of a post: a
    robot or a person before its lower part ends some of its columns high, so they group apart
    from those that reach its foot. A run of touching groups whose tops are in view and within
    a pixel of the first's, each a piece of a post (``_post_piece``: a crossbar meeting its
    post at the same top is wider than tall), is one post: its columns all the groups', its
    top the highest, and its foot, carpet and fill those of the group that reaches lowest (the
    others' lower part is the thing in front). Pieces narrower than ``min_width`` at the run's
    ends, other than the lowest, stay apart when the lowest is a post's width itself: they are
    a post's soft edge (a column the post only partly covers ends early), not what something
    in front left of it. But where they crowd the lowest piece off ``max_side_colour`` and are
    at least half its height (and ``min_height``), they are the post's own columns, whose
    colour the boards or the net behind broke up where they ended (on real frames of RoboCup
    2009 a yellow post 12 px wide before the boards: columns of 1-3 px below one top, ending
    23-48 rows apart). Where every piece is that thin (a far post blurred into columns of 1-2
    px of its colour, as on real frames of RoboCup 2009), they are all of it. The rows go into
    ``out``, and into ``joined`` which of them were joined so (their foot may be hidden
    too: their place on the ground is read from their top; the strips beside them, which held
    the other pieces, are ``find_candidates``' to measure again); returns how many rows."""
    n = rows.shape[0]
    m = 0
    k = 0
    while k < n:
        end = k + 1
        while (
            end < n
            and rows[end, _X0] == rows[end - 1, _X1] + 1
            and min(rows[end, _TOP], rows[k, _TOP]) > 0  # the image's top edge says nothing
            and abs(rows[end, _TOP] - rows[k, _TOP]) <= 1
            and _post_piece(rows, end, min_height)
            and _post_piece(rows, k, min_height)
        ):
            end += 1
        deepest = k
        for q in range(k + 1, end):
            if rows[q, _BASE] > rows[deepest, _BASE]:
                deepest = q
        first, last = k, end - 1
        # (only beside a piece that is a post's width itself: a post whose every piece is
        # thinner, blurred into 1-2 px of its colour each, is all of them)
        if rows[deepest, _X1] - rows[deepest, _X0] + 1 >= min_width:
            least = np.inf  # every thin piece a soft edge (a NaN side colour: not measured)
            if rows[deepest, _SIDE] > max_side_colour:
                least = max(0.5 * (rows[deepest, _BASE] - rows[deepest, _TOP] + 1), min_height)
            while first < deepest and _soft_edge(rows, first, min_width, least):
                first += 1
            while last > deepest and _soft_edge(rows, last, min_width, least):
                last -= 1
        m = _copy_rows(rows, k, first, out, m)
        out[m] = rows[deepest]
        out[m, _X0], out[m, _X1] = rows[first, _X0], rows[last, _X1]
        for q in range(first, last + 1):
            out[m, _TOP] = min(out[m, _TOP], rows[q, _TOP])
            out[m, _EDGE] = min(out[m, _EDGE], rows[q, _EDGE])
        joined[m] = last > first
        m += 1
        m = _copy_rows(rows, last + 1, end, out, m)
        k = end
    return m


#: ``find_candidates``' rotation where there is no pose (not read).
_NO_ROTATION = np.eye(3)

#: The post rules' limits as ``find_candidates`` reads them (``GoalDetector._limits``).
_LIMITS = (
    "min_rise",
    "min_cut_height",
    "min_width",
    "min_height",
    "min_elongation",
    "min_carpet",
    "min_sink_blurred",  # the profile's min_sink less its base_blur
    "min_colour",
    "max_side_colour",
    "behind_min_elongation",
    "behind_reach",
    "behind_min_sink",
    "max_surround",
    "behind_max_mesh",
    "behind_edge_reach",
    "spacing_tolerance",
    "min_width_ratio",
    "max_width_ratio",
    "min_crossbar",
    "max_lone_surround",
    "faded_reach",
    "faded_min_colour",
    "behind_cut_min_elongation",
    "crossbar_blur",
    "crossbar_min_elongation",
    "fragments_min_elongation",
    "fragments_max_side_colour",
    "faded_max_speckle",
    "lone_min_elongation",
)


@numba.njit(cache=True, boundscheck=False)
def find_candidates(
    index: np.ndarray,
    pixels: np.ndarray,
    words: np.ndarray,
    colours: np.ndarray,
    field: int,
    base_colours: int,
    ball: int,
    boundary: np.ndarray,
    max_gap: int,
    min_run: int,
    edge_margin: int,
    base_rows: int,
    limits: np.ndarray,
    with_pose: bool,
    rotation: np.ndarray,
    camera: np.ndarray,
    runs: np.ndarray,
    measured: np.ndarray,
    possible: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Steps 1-4 of the module's text for each goal colour in one call (called once a frame;
    each call from Python costs as much as the work on a colour with few pixels, and each
    argument and array made there more):
    ``longest_runs``, ``measure_groups``, ``join_occluded``, ``take_faded_foot``,
    ``judge_groups``, then
    ``stands_behind`` on the candidates it leaves for that (accepted when it passes:
    ``behind[c]`` says which were; ``take_faded_foot`` at the carpet's far edge on those it
    refuses), ``surround`` on the others accepted, and with the camera's
    pose ``_place_posts`` (the width rule, and where each post stands) on those that may be
    posts: ``rotation`` is the pose's, ``camera`` holds its position (3), the focal length and
    principal point (full-resolution px), full-resolution px per index px, and the profile's
    ``min_sink``, ``hidden_foot_margin`` and ``width_tolerance``; where each post stands and
    the width it should have there are what it measures, NaN where it did not.

    ``pixels`` and ``words`` are ``as_words(index)``; ``ball`` the ball colour's mask (what
    ``min_carpet`` looks past, 0: nothing); ``limits`` holds the rules' limits in
    ``_LIMITS``'s order; without the camera's pose (``with_pose`` false) no candidate is a post
    in a pair only. ``runs`` is (len(colours), 5, w) int32 (``longest_runs``'), ``measured``
    (``MAX_GROUPS``, ``_ROW``) and ``possible`` (len(colours), ``MAX_GROUPS``) scratch.

    Returns the frame's candidates, ``record`` (len(colours), most candidates of a colour,
    ``_RECORD``): per colour ``c`` its first ``summary[c, 0]`` rows are its candidates as
    ``join_occluded`` and ``judge_groups`` give them, ``measure_groups``' measures and then
    ``_FAILED`` (the first rule failed, -1: none), ``_PAIRED``, ``_JOINED``, ``_BEHIND`` (0 or
    1), ``_EXPECTED`` and ``_GROUND`` (x, y); ``summary[c, 1:]`` is ``choose_goal``'s goal of
    them. Made here, one array each, a frame's own (the candidates are read after the next
    frame has come)."""
    w = index.shape[1]
    k_colours = colours.size
    rows = np.empty((k_colours, MAX_GROUPS, _ROW), dtype=np.float64)
    joined = np.zeros((k_colours, MAX_GROUPS), dtype=np.bool_)
    paired = np.zeros((k_colours, MAX_GROUPS), dtype=np.bool_)
    behind = np.zeros((k_colours, MAX_GROUPS), dtype=np.bool_)
    failed = np.empty((k_colours, MAX_GROUPS), dtype=np.int64)
    ground = np.full((k_colours, MAX_GROUPS, 2), np.nan)
    expected = np.full((k_colours, MAX_GROUPS), np.nan)
    summary = np.empty((k_colours, 4), dtype=np.int64)
    longest_runs(pixels, words, w, colours, max_gap, runs)
    need = np.empty(MAX_GROUPS, dtype=np.bool_)  # (for _place_posts)
    feet = np.empty(2 * w, dtype=np.int64)  # (for take_faded_foot)
    from_top = np.empty(MAX_GROUPS, dtype=np.bool_)
    for c in range(colours.size):
        tops, bottoms, scratch = runs[c, 0], runs[c, 1], runs[c, 2:5]
        n = measure_groups(
            index,
            words,
            colours[c],
            base_colours,
            boundary,
            tops,
            bottoms,
            min_run,
            edge_margin,
            base_rows,
            ball,
            limits,
            measured,
        )
        m = join_occluded(measured[:n], limits[2], limits[3], limits[8], rows[c], joined[c])
        for k in range(m):
            if joined[c, k]:  # each piece's strips held the others: beside the whole post
                row = rows[c, k]
                row[_SIDE] = side_colour(
                    words,
                    w,
                    colours[c],
                    int(row[_X0]),
                    int(row[_X1]),
                    int(row[_TOP]),
                    int(row[_BASE]),
                )
        for k in range(m):  # (a post split by something in front is one by now)
            take_faded_foot(
                index,
                rows[c, k],
                colours[c],
                field,
                base_colours,
                bottoms,
                base_rows,
                limits,
                feet,
                False,
            )
        judge_groups(
            index,
            colours[c],
            rows[c, :m],
            joined[c, :m],
            w,
            limits[0],
            limits[1],
            limits[2],
            limits[3],
            limits[4],
            limits[5],
            limits[6],
            limits[7],
            limits[8],
            limits[9],
            limits[22],
            limits[18],
            limits[23],
            limits[24],
            failed[c, :m],
            paired[c, :m],
            behind[c, :m],
        )
        for k in range(m):
            if behind[c, k]:
                behind[c, k] = stands_behind(
                    index,
                    words,
                    rows[c, k],
                    colours[c],
                    field,
                    base_colours,
                    base_rows,
                    limits[10],
                    limits[11],
                    limits[12],
                    limits[13],
                    boundary,
                    limits[14],
                    limits[18],
                    limits[24],
                    scratch[0],
                    scratch[1],
                )
                if behind[c, k]:
                    failed[c, k] = -1
                elif take_faded_foot(
                    index,
                    rows[c, k],
                    colours[c],
                    field,
                    base_colours,
                    bottoms,
                    base_rows,
                    limits,
                    feet,
                    True,
                ):
                    failed[c, k] = -1
            if not behind[c, k] and failed[c, k] < 0:  # (for a post alone: GoalDetector._goal)
                x0, x1 = int(rows[c, k, _X0]), int(rows[c, k, _X1])
                top, base = int(rows[c, k, _TOP]), int(rows[c, k, _BASE])
                own0, own1 = own_columns(index, colours[c], x0, x1, top, base)
                if own0 == 0 or own1 == w - 1:
                    # its colour goes on to the image's side edge: a post the edge cuts, whose
                    # columns beyond its longest runs are its own, not a patch beside it
                    x0, x1 = own0, own1
                rows[c, k, _SURROUND] = surround(words, w, x0, x1, top, base, colours[c])
        for k in range(m):
            paired[c, k] = paired[c, k] and with_pose
        if with_pose:
            for k in range(m):
                # A post whose foot is below the image is placed by its top, and one whose top
                # the image cuts too has no place on the ground to give, nor a width to check
                # there (its foot, nearer than the bottom row shows, is unseen).
                below = rows[c, k, _BELOW] > 0
                if behind[c, k] and rows[c, k, _TOP] <= 0:
                    # behind something, its top cut too: nothing to place it by, so nothing
                    # the pose could check says it stands on this carpet
                    failed[c, k], behind[c, k] = _MIN_CARPET, False
                need[k] = (failed[c, k] < 0 or paired[c, k]) and not (
                    below and rows[c, k, _TOP] <= 0
                )
                from_top[k] = joined[c, k] or behind[c, k] or below
            _place_posts(
                rows[c, :m],
                need[:m],
                from_top[:m],
                behind[c, :m],
                camera[6],
                rotation,
                camera[:3],
                camera[3],
                camera[4],
                camera[5],
                camera[7],
                camera[8],
                camera[9],
                w,
                ground[c, :m],
                expected[c, :m],
                failed[c, :m],
                paired[c, :m],
            )
        n = 0
        for k in range(m):
            if failed[c, k] < 0 or paired[c, k]:
                possible[c, n] = k
                n += 1
        summary[c, 0] = m
        choose_goal(
            index,
            colours[c],
            rows[c],
            possible[c, :n],
            failed[c],
            expected[c],
            ground[c],
            with_pose,
            limits[1],
            limits[15],
            limits[16],
            limits[17],
            limits[18],
            limits[19],
            limits[28],
            summary[c, 1:],
        )
    most = 0
    for c in range(k_colours):
        most = max(most, summary[c, 0])
    record = np.empty((k_colours, most, _RECORD), dtype=np.float64)
    for c in range(k_colours):
        for k in range(summary[c, 0]):
            out = record[c, k]
            out[:_ROW] = rows[c, k]
            out[_FAILED], out[_PAIRED] = failed[c, k], paired[c, k]
            out[_JOINED], out[_BEHIND] = joined[c, k], behind[c, k]
            out[_EXPECTED] = expected[c, k]
            out[_GROUND], out[_GROUND + 1] = ground[c, k, 0], ground[c, k, 1]
    return record, summary


@dataclass(frozen=True, slots=True)
class PostCandidate:
    """A column group of a goal colour and what the post rules measured on it (index px).

    ``rise`` is how far its top lies above the carpet's far edge (negative: below it), ``sink``
    how far its base lies below that edge;
    ``carpet`` the share of carpet or line just below its base (beside its lower end where its
    foot lies below the image, ``foot_below``); ``colour_fill`` the least fill
    of its colour over the quarters of its height (these two and ``side_colour`` None where
    the shape rules, ``min_rise`` to ``min_elongation``, rejected it without them);
    ``expected_width`` a post's width where its base stands and ``ground_m`` where that is on
    the ground, in the pose's frame (with the camera's pose, for the candidates the other
    rules leave). ``paired_only``: rejected alone, but a post when it pairs with another into
    a goal (see ``POST_RULES``).
    """

    colour: str
    x0: int
    x1: int
    top: int
    base: int
    rise: float
    sink: float
    cut_by_top: bool
    elongation: float
    carpet: float | None
    colour_fill: float | None
    expected_width: float | None
    accepted: bool
    rejected_by: str = ""
    paired_only: bool = False
    ground_m: tuple[float, float] | None = None
    #: Joined from column groups something in front split (``join_occluded``).
    occluded: bool = False
    #: The share of its colour in strips as wide as it on either side (None: not measured,
    #: as ``carpet``).
    side_colour: float | None = 0.0
    #: Accepted as a post behind something that hides its foot (``stands_behind``).
    behind: bool = False
    #: Where ``stands_behind`` found the carpet below it (row); None where not measured (the
    #: rules before decided, or no carpet was found).
    foot: int | None = None
    #: The share of its colour around it (``surround``), measured on the accepted and on
    #: those ``stands_behind`` looked at (None on the others).
    surround: float | None = None
    #: Its foot lies below the image (a post close by): ``carpet`` was read beside its lower
    #: end, and with the camera's pose it is placed by its top (not at all where the image's
    #: top edge cuts it too).
    foot_below: bool = False
    #: Rows of its faded lower part (``faded_foot``) that ``base`` takes in: its colour ends
    #: that many rows above its base (0: none).
    faded: int = 0
    #: How many column groups it was joined from, its colour broken up column by column
    #: (``_join_fragments``); 1: one group.
    pieces: int = 1

    @property
    def width(self) -> int:
        return self.x1 - self.x0 + 1

    @property
    def height(self) -> int:
        return self.base - self.top + 1

    @property
    def base_point(self) -> tuple[float, float]:
        """Where the post's axis meets the carpet: the middle of its bottom."""
        return (0.5 * (self.x0 + self.x1), float(self.base))


def _measured(value: float) -> float | None:
    """A colour measure of a candidate to three places, None where the shape rules decided
    without it (``measure_groups``)."""
    return None if math.isnan(value) else round(value, 3)


class PostCandidates(LazySequence[PostCandidate]):
    """One colour's measured column groups, each made a ``PostCandidate`` when read: most
    frames have dozens, and the detector itself reads none of them (``choose_goal`` works on
    the rows).

    ``record`` is the frame's ``find_candidates`` record for every goal colour, of which this
    one's are at ``c``, its first ``count`` rows."""

    def __init__(self, colour: str, c: int, count: int, record: np.ndarray) -> None:
        self.colour = colour
        self._c, self._count, self._record = c, count, record

    def __len__(self) -> int:
        return self._count

    def _make(self, i: int) -> PostCandidate:
        # Python floats first, in one call: numpy scalars cost ten times as much each
        values = self._record[self._c, i].tolist()
        x0, x1, top, base, edge, carpet, fill, side, foot, surround, below, faded, pieces = values[
            :_ROW
        ]
        x0, x1, top, base = int(x0), int(x1), int(top), int(base)
        failed = int(values[_FAILED])
        # without the camera's pose no candidate has a width to expect nor a place on the ground
        expected = values[_EXPECTED]
        known = not math.isnan(expected)
        return PostCandidate(
            self.colour,
            x0,
            x1,
            top,
            base,
            round(edge - top, 1),
            round(base - edge, 1),
            top <= 0,
            round((base - top + 1) / (x1 - x0 + 1), 2),
            _measured(carpet),
            _measured(fill),
            round(expected, 2) if known else None,
            failed < 0,
            "" if failed < 0 else POST_RULES[failed],
            values[_PAIRED] > 0,
            (values[_GROUND], values[_GROUND + 1]) if known else None,
            values[_JOINED] > 0,
            _measured(side),
            values[_BEHIND] > 0,
            int(foot) if foot >= 0 else None,
            round(surround, 3) if surround >= 0 else None,
            below > 0,
            int(faded),
            int(pieces),
        )


class Chained(LazySequence[PostCandidate]):
    """Several colours' candidates read as one sequence."""

    def __init__(self, parts: list[PostCandidates]) -> None:
        self._parts = parts

    def __len__(self) -> int:
        return sum(len(p) for p in self._parts)

    def _make(self, i: int) -> PostCandidate:
        for part in self._parts:
            if i < len(part):
                return part[i]
            i -= len(part)
        raise IndexError(i)


@dataclass(frozen=True, slots=True)
class GoalPost:
    """An accepted post: its colour, the base point, its top row, width and colour area.

    ``crossbar`` is -1 or +1 when a crossbar leaves its top toward smaller or larger x (the
    other post's side), 0 when none is seen.
    """

    colour: str
    base: tuple[float, float]
    area: int
    top: float = 0.0
    width: float = 0.0
    crossbar: int = 0


@dataclass(frozen=True, slots=True)
class Goal:
    """A goal of one colour: its posts (one or two, left to right) and its centre in the image
    (the midpoint of the two bases, or the single post's base).

    With the camera's pose: ``position_m``, the goal's centre on the ground in the pose's
    frame (None when one post is seen without its crossbar: the side is unknown);
    ``distance_m`` and ``bearing_rad`` (left positive, from the camera's heading) of that
    centre from the camera.
    """

    colour: str
    posts: tuple[GoalPost, ...]
    centre: tuple[float, float]
    position_m: tuple[float, float] | None = None
    distance_m: float | None = None
    bearing_rad: float | None = None


def _goal_post(colour: str, row: np.ndarray, crossbar: int) -> GoalPost:
    """A ``GoalPost`` of a candidate's row (``measure_groups``'), its crossbar leaving toward
    ``crossbar``."""
    values = row.tolist()
    x0, x1, top, base, fill = (values[k] for k in (_X0, _X1, _TOP, _BASE, _FILL))
    width, height = x1 - x0 + 1, base - top + 1
    return GoalPost(
        colour, (0.5 * (x0 + x1), base), int(width * height * fill), top, width, crossbar
    )


class GoalDetector:
    """Goal posts and goals of each goal colour (see the module's text).

    Parameters
    ----------
    rules : GoalRules
    colours : dict of str to int
        Each goal colour's index-image bit.
    field, base : int
        Masks of the carpet's colour and of what may lie below a post's base.
    ball : int
        Mask of the ball's colour, which may lie before a post's foot (0: none).
    """

    def __init__(
        self, rules: GoalRules, colours: dict[str, int], field: int, base: int, ball: int = 0
    ) -> None:
        self.rules = rules
        self.colours = colours
        self.field = field
        self.base_mask = base
        self.ball_mask = ball
        self._masks = np.array(list(colours.values()), dtype=np.int64)
        self._runs = np.empty((len(colours), 5, 0), dtype=np.int32)
        self._measured = np.empty((MAX_GROUPS, _ROW), dtype=np.float64)
        self._limits_of: GoalRules | None = None
        self._limit_values = np.empty(len(_LIMITS), dtype=np.float64)
        self._camera = np.zeros(10, dtype=np.float64)  # find_candidates' ``camera``
        k = len(colours)
        self._possible = np.empty((k, MAX_GROUPS), dtype=np.int64)  # (choose_goal's)

    def detect(
        self,
        index: np.ndarray,
        boundary: np.ndarray,
        pose: CameraPose | None = None,
        intrinsics: Intrinsics | None = None,
    ) -> tuple[list[Goal], Sequence[PostCandidate]]:
        """The goals in one index image and every post candidate with its measurements (a
        sequence that makes each candidate's record only when it is read).

        ``intrinsics`` is the full-resolution camera model (needed with ``pose``).
        """
        if pose is None or intrinsics is None:
            pose = intrinsics = None
        record, summary = self._find(index, boundary, pose, intrinsics)
        goals = []
        candidates = []
        width = index.shape[1]
        for c, (name, (count, left, right, side)) in enumerate(
            zip(self.colours, summary.tolist(), strict=True)
        ):
            candidates.append(PostCandidates(name, c, count, record))
            if left >= 0:
                goals.append(
                    self._goal(name, record[c], left, right, side, pose, intrinsics, width)
                )
        return goals, Chained(candidates)

    # --- posts ----------------------------------------------------------------------------

    def _find(
        self,
        index: np.ndarray,
        boundary: np.ndarray,
        pose: CameraPose | None,
        intrinsics: Intrinsics | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Each goal colour's column groups measured and judged by the post rules, and the
        posts of its goal: ``find_candidates``' record and summary. Without the camera's
        ``pose`` (and the full-resolution ``intrinsics``) there is no width to check, no place
        on the ground, and no post in a pair only."""
        r = self.rules
        w = index.shape[1]
        if self._runs.shape[2] != w:
            self._runs = np.empty((len(self.colours), 5, w), dtype=np.int32)
        with_pose = False
        if pose is not None and intrinsics is not None:
            with_pose = True
            rotation = np.ascontiguousarray(pose.rotation, dtype=np.float64)
            camera = self._camera
            camera[:3] = pose.position
            camera[3:7] = (
                intrinsics.focal_px,
                intrinsics.cx,
                intrinsics.cy,
                intrinsics.width / w,
            )
            camera[7:] = (r.min_sink, r.hidden_foot_margin, r.width_tolerance)
        else:
            # (not read: an array of the kind the kernel was compiled for)
            rotation, camera = _NO_ROTATION, self._camera
        record, summary = find_candidates(
            index,
            *as_words(index),
            self._masks,
            self.field,
            self.base_mask,
            self.ball_mask,
            boundary,
            r.max_gap,
            r.min_run,
            r.edge_margin,
            r.base_rows,
            self._limits(),
            with_pose,
            rotation,
            camera,
            self._runs,
            self._measured,
            self._possible,
        )
        return record, summary

    def _limits(self) -> np.ndarray:
        """The rules' limits in ``_LIMITS``'s order (made again when ``rules`` is replaced)."""
        r = self.rules
        if self._limits_of is not r:
            self._limit_values[:] = (
                r.min_rise,
                r.min_cut_height,
                r.min_width,
                r.min_height,
                r.min_elongation,
                r.min_carpet,
                r.min_sink - r.base_blur,
                r.min_colour,
                r.max_side_colour,
                r.behind_min_elongation,
                r.behind_reach,
                r.behind_min_sink,
                r.max_surround,
                r.behind_max_mesh,
                r.behind_edge_reach,
                r.spacing_tolerance,
                r.min_width_ratio,
                r.max_width_ratio,
                r.min_crossbar,
                r.max_lone_surround,
                r.faded_reach,
                r.faded_min_colour,
                r.behind_cut_min_elongation,
                r.crossbar_blur,
                r.crossbar_min_elongation,
                r.fragments_min_elongation,
                r.fragments_max_side_colour,
                r.faded_max_speckle,
                r.lone_min_elongation,
            )
            self._limits_of = r
        return self._limit_values

    # --- goals ----------------------------------------------------------------------------

    def _goal(
        self,
        colour: str,
        rows: np.ndarray,
        left: int,
        right: int,
        side: int,
        pose: CameraPose | None,
        intrinsics: Intrinsics | None,
        width: int,
    ) -> Goal:
        """The goal ``choose_goal`` chose of one colour's ``rows`` (its part of the record):
        posts ``left`` and ``right``, or ``left`` alone (``right`` -1), its crossbar leaving
        toward ``side``; placed on the field from the posts' ground points when each has one
        (with the camera's pose; ``width`` is the index image's)."""
        if right >= 0:
            a, b = _goal_post(colour, rows[left], +1), _goal_post(colour, rows[right], -1)
            centre = (0.5 * (a.base[0] + b.base[0]), 0.5 * (a.base[1] + b.base[1]))
            goal = Goal(colour, (a, b), centre)
            chosen: tuple[int, ...] = (left, right)
        else:
            post = _goal_post(colour, rows[left], side)
            goal, chosen = Goal(colour, (post,), post.base), (left,)
        if pose is not None and intrinsics is not None:
            points = [(float(rows[k, _GROUND]), float(rows[k, _GROUND + 1])) for k in chosen]
            if not any(math.isnan(x) for x, _ in points):
                goal = self._locate(goal, points, pose, intrinsics, width)
        return goal

    def _locate(
        self,
        goal: Goal,
        points: list[tuple[float, float]],
        pose: CameraPose,
        intrinsics: Intrinsics,
        width: int,
    ) -> Goal:
        """``goal`` with its place on the field, from its posts' ground ``points`` (in scalars:
        one goal a frame, on which numpy's per-call costs are most of the work)."""
        scale = intrinsics.width / width
        if len(goal.posts) == 2:
            (ax, ay), (bx, by) = points
            centre = ((ax + bx) / 2.0, (ay + by) / 2.0)
        else:
            post = goal.posts[0]
            if post.crossbar == 0:
                return goal
            # The crossbar's direction on the ground: its axis's plane, at the post's top and
            # three post widths further along it.
            # The camera may be below the crossbar: its rays then meet the crossbar's plane
            # going up, which is why this is not the ground's.
            along = post.base[0] + post.crossbar * 3 * post.width
            start = plane_point(
                pose, post.base[0] * scale, post.top * scale, intrinsics, GOAL_HEIGHT_M, upward=True
            )
            end = plane_point(
                pose, along * scale, post.top * scale, intrinsics, GOAL_HEIGHT_M, upward=True
            )
            if start is None or end is None:
                return goal
            dx, dy = end[0] - start[0], end[1] - start[1]
            norm = math.hypot(dx, dy)
            if norm < 1e-9:
                return goal
            half = GOAL_POST_SPACING_M / 2.0
            centre = (points[0][0] + dx / norm * half, points[0][1] + dy / norm * half)
        dx, dy = centre[0] - pose.position[0], centre[1] - pose.position[1]
        yaw = pose.angles[0]
        bearing = (math.atan2(dy, dx) - yaw + math.pi) % (2 * math.pi) - math.pi
        return Goal(
            goal.colour,
            goal.posts,
            goal.centre,
            (float(centre[0]), float(centre[1])),
            float(math.hypot(dx, dy)),
            float(bearing),
        )


@numba.njit(cache=True, boundscheck=False)
def _place_posts(
    rows: np.ndarray,
    need: np.ndarray,
    from_top: np.ndarray,
    behind: np.ndarray,
    scale: float,
    rotation: np.ndarray,
    position: np.ndarray,
    focal: float,
    cx: float,
    cy: float,
    min_sink: float,
    hidden_foot_margin: float,
    width_tolerance: float,
    w: int,
    ground: np.ndarray,
    expected: np.ndarray,
    failed: np.ndarray,
    paired: np.ndarray,
) -> None:
    """The camera's pose on the groups that ``need`` it (accepted, or a post in a pair only),
    compiled: a few rows a frame, on which numpy's calls cost ten times the arithmetic.

    Into ``ground`` where each one's base stands, ``(x, y)`` in the pose's frame, and into
    ``expected`` a post's width there in index pixels (left NaN where the base lies above the
    horizon). A row ``from_top`` (a post whose foot something in front may hide) is placed by
    its top instead: where its ray meets the plane of the post's top (the crossbar's upper
    edge), straight above the foot; its base then moves down to where that foot is seen, and
    it stays a post in a pair only if that foot lies no more than ``hidden_foot_margin`` less
    ``min_sink`` above the carpet's far edge (the neighbouring field's goal, behind this one's,
    lies beyond it). A row ``behind`` (accepted by ``stands_behind``) is placed so too, and
    fails ``min_carpet`` where that foot cannot be placed, lies less than ``min_sink`` below
    the carpet's far edge, or more than ``hidden_foot_margin`` rows below where
    ``stands_behind`` found the carpet beginning. Then
    the width rule: a row not as wide as a post where it stands (within ``width_tolerance``,
    a pixel either way; where the image's side edge cuts it, only no wider) fails it, and is no
    post in a pair. ``scale`` is full-resolution pixels per index pixel, ``w`` the index
    image's width; ``rotation`` and ``position`` are the pose's."""
    px, py, pz = position[0], position[1], position[2]
    top_height = GOAL_HEIGHT_M + GOAL_POST_DIAMETER_M / 2.0
    for k in range(rows.shape[0]):
        if not need[k]:
            continue
        u = 0.5 * (rows[k, _X0] + rows[k, _X1]) * scale
        v = (rows[k, _TOP] if from_top[k] else rows[k, _BASE]) * scale
        # the ray through (u, v), one metre along the optical axis, in the pose's frame
        r1, r2 = (cx - u) / focal, (cy - v) / focal
        wx = rotation[0, 0] + r1 * rotation[0, 1] + r2 * rotation[0, 2]
        wy = rotation[1, 0] + r1 * rotation[1, 1] + r2 * rotation[1, 2]
        wz = rotation[2, 0] + r1 * rotation[2, 1] + r2 * rotation[2, 2]
        if from_top[k]:  # the camera may be below the crossbar: the ray may go up to it
            t = (top_height - pz) / wz if abs(wz) > 1e-9 else 0.0
            hit = abs(wz) > 1e-9 and t > 0
        else:
            hit = wz < -1e-6 and pz > 0
            t = -pz / wz if hit else 0.0
        if not hit:
            paired[k] = False
            if behind[k]:  # no place for its foot: nothing says it stands on the carpet
                failed[k], behind[k] = _MIN_CARPET, False
            continue
        gx, gy = wx * t + px, wy * t + py
        ground[k, 0], ground[k, 1] = gx, gy
        # the foot (gx, gy, 0) in the camera's frame: its depth along the optical axis, and
        # how far above the axis it is (for the row it is seen in)
        dx, dy, dz = gx - px, gy - py, -pz
        depth = dx * rotation[0, 0] + dy * rotation[1, 0] + dz * rotation[2, 0]
        expected[k] = focal * GOAL_POST_DIAMETER_M / max(depth, 1e-6) / scale
        if from_top[k]:
            if depth <= 1e-9:  # the foot below the top is not in front of the camera: unseen
                paired[k] = False
                if behind[k]:
                    failed[k], behind[k] = _MIN_CARPET, False
            else:
                up = dx * rotation[0, 2] + dy * rotation[1, 2] + dz * rotation[2, 2]
                row_of_foot = (cy - focal * up / depth) / scale
                rows[k, _BASE] = max(rows[k, _BASE], np.rint(row_of_foot))
                if row_of_foot < rows[k, _EDGE] + (min_sink - hidden_foot_margin):
                    paired[k] = False
                # A post accepted alone behind something stands on this carpet, below its far
                # edge (the neighbouring field's goal, behind the boards, stands beyond it),
                # and behind the thing in front: its foot is no lower than where the carpet
                # begins below that thing (lower, the carpet between would show it: a poster
                # on the wall, seen over the wall).
                on_carpet = rows[k, _EDGE] + min_sink <= row_of_foot
                near = row_of_foot <= rows[k, _FOOT] + hidden_foot_margin
                if behind[k] and not (on_carpet and near):
                    failed[k], behind[k] = _MIN_CARPET, False
        width = rows[k, _X1] - rows[k, _X0] + 1
        # (a tolerance of 0, which a profile may set, lets no width pass: numpy's inf)
        least = expected[k] / width_tolerance - 1.0 if width_tolerance > 0 else math.inf
        # The image's side edge cutting it, it shows less than its width, never more.
        if _cut_by_side(rows, k, w) and width_tolerance > 0:
            least = 0.0
        if not least <= width <= expected[k] * width_tolerance + 1.0:
            if failed[k] < 0:
                failed[k] = _WIDTH_TOLERANCE
            paired[k] = False


@numba.njit(cache=True, boundscheck=False)
def choose_goal(
    index: np.ndarray,
    mask: int,
    rows: np.ndarray,
    possible: np.ndarray,
    failed: np.ndarray,
    expected: np.ndarray,
    ground: np.ndarray,
    with_pose: bool,
    min_cut_height: float,
    spacing_tolerance: float,
    min_width_ratio: float,
    max_width_ratio: float,
    min_crossbar: float,
    max_lone_surround: float,
    lone_min_elongation: float,
    out: np.ndarray,
) -> None:
    """Step 4 of the module's text on one colour's candidates, compiled (a frame's posts are
    a few, but read as records in Python they cost more than finding them): of the rows
    ``possible`` names (those that may be posts, left to right), the pair that best fits one
    goal, else the tallest post alone that stands apart from its colour and, its top and foot
    in view, is shaped like a post (``lone_min_elongation``). Into ``out`` the
    left and the right post's row (-1: none; a post alone is the left) and the side a lone
    post's crossbar leaves toward (-1, +1; 0 for none or a pair). With the camera's pose
    (``with_pose``), ``expected`` and ``ground`` are ``_place_posts``' (NaN: not placed)."""
    out[0], out[1], out[2] = -1, -1, 0
    n = possible.shape[0]
    best = np.inf
    for i in range(n):
        a = possible[i]
        ax0, ax1, atop, abase = rows[a, _X0], rows[a, _X1], rows[a, _TOP], rows[a, _BASE]
        for j in range(i + 1, n):
            b = possible[j]
            bx0, bx1, btop, bbase = rows[b, _X0], rows[b, _X1], rows[b, _TOP], rows[b, _BASE]
            wa, wb = ax1 - ax0 + 1, bx1 - bx0 + 1
            if with_pose and not (math.isnan(expected[a]) or math.isnan(expected[b])):
                # the bases' distance on the ground is the goal's width
                spacing = math.hypot(ground[b, 0] - ground[a, 0], ground[b, 1] - ground[a, 1])
                fits = abs(spacing - GOAL_POST_SPACING_M) <= spacing_tolerance * GOAL_POST_SPACING_M
            else:
                # Without a pose: both the separation and the widths scale as one over the
                # distance. A goal seen obliquely looks narrower (cos of the angle), a 2 px
                # post's width is coarse: hence the wide band.
                ratio = (0.5 * (bx0 + bx1) - 0.5 * (ax0 + ax1)) / (0.5 * (wa + wb))
                spaced = GOAL_POST_SPACING_M / GOAL_POST_DIAMETER_M
                fits = min_width_ratio * spaced <= ratio <= max_width_ratio * spaced
            if not fits:
                continue
            # a crossbar of the colour joins two tops in view (where a top is cut by the
            # image's edge the crossbar may be out of view)
            if atop > 0 and btop > 0 and bx0 - ax1 >= 2:
                thickness = float(max(wa, wb))
                bar = _bar_between(index, mask, int(ax1), int(atop), int(bx0), int(btop), thickness)
                if bar < min_crossbar:
                    continue
            score = abs(abase - bbase) / max(abase - atop + 1, bbase - btop + 1)
            if score < best:
                best, out[0], out[1] = score, a, b
    if out[0] >= 0:
        return
    # A post that counts only as one of a pair (``paired_only``) is no goal alone.
    # A post alone and something else of its colour (a robot's blue parts, a leg in jeans)
    # look alike; one scattered about by the stands behind it, through a teal cast, is refused
    # alone (a pair joined by its crossbar needs no such care). And one the image's top edge
    # cuts counts alone only where it shows at least min_cut_height of itself, as where the
    # carpet hides its edge: a few rows of a post's foot below the top edge say little (on
    # real frames of RoboCup 2009 the dark stands beyond the carpet, under the top edge,
    # classed sky-blue in patches 7-11 rows tall, were false goals). One whose top and foot
    # are in view shows its whole shape: alone, it must look like a post
    # (``lone_min_elongation``), which a person's trousers on the carpet did not.
    tallest, height, width = -1, -1.0, -1.0
    for i in range(n):
        k = possible[i]
        top, base = rows[k, _TOP], rows[k, _BASE]
        h, w = base - top + 1, rows[k, _X1] - rows[k, _X0] + 1
        whole = top > 0 and rows[k, _BELOW] == 0
        alone = (
            failed[k] < 0
            and 0 <= rows[k, _SURROUND] <= max_lone_surround
            and (top > 0 or h >= min_cut_height)
            and (not whole or h >= lone_min_elongation * w)
        )
        if alone and (h > height or (h == height and w > width)):
            tallest, height, width = k, h, w
    if tallest < 0:
        return
    out[0] = tallest
    top = int(rows[tallest, _TOP])
    if top > 0:
        out[2] = _bar_side(
            index,
            mask,
            int(rows[tallest, _X0]),
            int(rows[tallest, _X1]),
            top,
            int(width),
            min_crossbar,
        )


@numba.njit(cache=True, boundscheck=False)
def _bar_between(
    index: np.ndarray, mask: int, x1: int, top1: int, x0: int, top0: int, thickness: float
) -> float:
    """The crossbar between two posts' tops (``choose_goal``): the share of the columns
    strictly between ``x1`` and ``x0`` with ``mask`` within ``thickness`` rows of the straight
    line from ``(x1, top1)`` to ``(x0, top0)`` (computed as ``np.interp`` does, rounded as
    ``np.rint``)."""
    slope = (top0 - top1) / (x0 - x1)
    hits = 0
    for x in range(x1 + 1, x0):
        y = int(np.rint(slope * (x - x1) + top1))
        hits += _colour_near(index, mask, x, y, thickness)
    return hits / (x0 - x1 - 1)


@numba.njit(cache=True, boundscheck=False)
def _bar_shares(
    index: np.ndarray, mask: int, x0: int, x1: int, top: int, width: int
) -> tuple[float, float]:
    """Along a post's top row, up to four widths (at least 6 columns) to its left and to its
    right, the share of columns with ``mask`` near that row (``_colour_near``): where its
    crossbar leaves it (-1 for a side with fewer than 3 columns in the image: not looked at).
    """
    reach = max(4 * width, 6)
    left = min(reach, x0)  # columns x0 - 1 down to x0 - left
    right = min(reach, index.shape[1] - 1 - x1)  # columns x1 + 1 up to x1 + right
    shares = [-1.0, -1.0]
    for i, (s, first, count) in enumerate(((-1, x0 - 1, left), (1, x1 + 1, right))):
        if count < 3:
            continue
        hits = 0
        for k in range(count):
            hits += _colour_near(index, mask, first + s * k, top, float(width))
        shares[i] = hits / count
    return shares[0], shares[1]


@numba.njit(cache=True, boundscheck=False)
def _bar_side(
    index: np.ndarray, mask: int, x0: int, x1: int, top: int, width: int, least: float
) -> int:
    """The side a lone post's crossbar leaves toward (``choose_goal``): of ``_bar_shares``,
    the side whose share is the larger and at least ``least`` (+1 wins a tie); 0 for
    neither."""
    left, right = _bar_shares(index, mask, x0, x1, top, width)
    if right >= least and right >= left:
        return 1
    return -1 if left >= least else 0


@numba.njit(cache=True, boundscheck=False)
def _goal_corner(
    index: np.ndarray,
    mask: int,
    x0: int,
    x1: int,
    top: int,
    base: int,
    elongation: float,
    least: float,
) -> bool:
    """Whether a post (columns ``x0..x1``, rows ``top..base``) is a goal's corner: its top in
    view, ``elongation`` times taller than wide, its crossbar leaving its top toward one side
    only (``_bar_alone`` with ``least``)."""
    width = x1 - x0 + 1
    return (
        top > 0
        and base - top + 1 >= elongation * width
        and _bar_alone(index, mask, x0, x1, top, width, least)
    )


@numba.njit(cache=True, boundscheck=False)
def _bar_alone(
    index: np.ndarray, mask: int, x0: int, x1: int, top: int, width: int, least: float
) -> bool:
    """Whether a crossbar leaves a post's top toward one side only (``_bar_shares``: at least
    ``least`` on that side, less than ``1 - least`` on the other, or no room there): a goal's
    corner, where a robot's blue shoulders or the stands seen through a teal cast go on to
    both sides."""
    left, right = _bar_shares(index, mask, x0, x1, top, width)
    return (left >= least and right < 1.0 - least) or (right >= least and left < 1.0 - least)


@numba.njit(cache=True)
def _near_rows(thickness: float) -> int:
    """How many rows to either side of a crossbar's line ``_colour_near`` looks through: its
    ``thickness``, at least 2."""
    return max(int(thickness), 2)


@numba.njit(cache=True, boundscheck=False)
def _colour_near(index: np.ndarray, mask: int, x: int, y: int, thickness: float) -> int:
    """1 where column ``x`` has colour ``mask`` within ``thickness`` rows (at least 2) of
    ``y``, else 0."""
    half = _near_rows(thickness)
    for yy in range(max(y - half, 0), min(y + half + 1, index.shape[0])):
        if index[yy, x] & mask:
            return 1
    return 0
