"""Scan lines against hand-built index images and a pure-Python Algorithm 2."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from vision.scanlines import (
    HORIZONTAL,
    VERTICAL,
    ScanSpec,
    boundary_from_bits,
    column_bits,
    field_boundary,
    first_row_below,
    line_points,
    scan,
    scan_columns,
    scan_pairs,
)

G, OR, W = 1, 2, 4  # green, orange, white bits
BALL = ScanSpec(OR, G, before=5, colour_min=3, after=5, window=20)


def row(*runs):
    """A one-row index image from (value, length) runs."""
    return np.array([[v for v, n in runs for _ in range(n)]], dtype=np.uint8)


def test_one_valid_scan_line():
    lines = scan(row((G, 8), (OR, 6), (G, 8)), HORIZONTAL, [BALL], step=1).lines(0)
    assert [(s.line, s.start, s.end, s.count) for s in lines] == [(0, 8, 13, 6)]
    assert lines[0].centre == (10.5, 0.0)


@pytest.mark.parametrize(
    "image",
    [
        row((0, 3), (G, 4), (OR, 6), (G, 8)),  # one green pixel short before
        row((G, 8), (OR, 2), (G, 8)),  # one colour pixel short
        row((G, 8), (OR, 6), (G, 4), (0, 16), (G, 10)),  # one green short in the window
    ],
    ids=["before", "colour", "after"],
)
def test_one_short_of_a_threshold_is_no_scan_line(image):
    assert len(scan(image, HORIZONTAL, [BALL], step=1).of(0)) == 0


def test_green_after_counts_within_the_window_even_when_interrupted():
    image = row((G, 8), (OR, 6), (0, 3), (G, 5), (0, 20))
    assert len(scan(image, HORIZONTAL, [BALL], step=1).of(0)) == 1


def test_a_ball_on_a_white_line_needs_white_as_background():
    # The ball lies on a line that runs on to the image's edge: no green ever follows it.
    image = row((G, 8), (OR, 6), (W, 30))
    green_only = ScanSpec(OR, G, 5, 3, 5)
    green_white = ScanSpec(OR, G | W, 5, 3, 5)
    assert len(scan(image, HORIZONTAL, [green_only], step=1).of(0)) == 0
    assert len(scan(image, HORIZONTAL, [green_white], step=1).of(0)) == 1


def test_near_the_image_border_some_background_is_enough():
    cut_right = row((G, 10), (OR, 6), (G, 2))
    cut_left = row((G, 2), (OR, 6), (G, 10))
    touching = row((OR, 6), (G, 10))
    assert len(scan(cut_right, HORIZONTAL, [BALL], step=1).of(0)) == 1
    assert len(scan(cut_left, HORIZONTAL, [BALL], step=1).of(0)) == 1
    assert len(scan(touching, HORIZONTAL, [BALL], step=1).of(0)) == 0  # no evidence at all


def test_colour_max_rejects_long_runs():
    thin = ScanSpec(W, G, 5, 1, 5, colour_max=4)
    assert len(scan(row((G, 8), (W, 4), (G, 8)), HORIZONTAL, [thin], step=1).of(0)) == 1
    assert len(scan(row((G, 8), (W, 5), (G, 8)), HORIZONTAL, [thin], step=1).of(0)) == 0


def test_vertical_scans_every_step_th_column():
    image = np.full((30, 6), G, dtype=np.uint8)
    image[10:16, :] = OR
    lines = scan(image, VERTICAL, [BALL], step=2)
    assert lines.of(0)[:, 0].tolist() == [0, 2, 4]
    assert lines.lines(0)[0].centre == (0.0, 12.5)


def test_each_named_spec_gives_its_own_lines_and_every_spec_needs_a_name():
    line = ScanSpec(W, G, before=3, colour_min=2, after=3, window=20)
    image = row((G, 8), (OR, 6), (G, 8), (W, 3), (G, 8))
    both = scan(image, HORIZONTAL, [BALL, line], step=1)
    named = both.named(("ball", "line"))
    assert named.of("ball")[:, 1:3].tolist() == [[8, 13]]
    assert named.of("line")[:, 1:3].tolist() == [[22, 24]]
    alone = scan(image, HORIZONTAL, [line], step=1).named(("line",))
    assert alone.of("line").tolist() == named.of("line").tolist()
    with pytest.raises(ValueError, match="only 1 names"):
        both.named(("ball",))  # the white line's spec would be read as the ball's
    with pytest.raises(ValueError, match="2 scan specs, but only 1 names"):
        scan(image, HORIZONTAL, [BALL, line], step=1, names=("ball",))
    given = scan(image, VERTICAL, [BALL, line], step=1, names=("ball", "line"))
    assert given.names == ("ball", "line")
    with pytest.raises(KeyError, match="ball"):
        alone.of("ball")


def reference(px, spec):
    """Algorithm 2 walked pixel by pixel, written for clarity (the oracle)."""

    def bg(v):
        return bool(v & spec.background) and not (v & spec.colour)

    n, pos, found_lines = len(px), 0, []
    while pos < n:
        before = 0
        while pos < n and bg(px[pos]):
            before, pos = before + 1, pos + 1
        if pos >= n:
            break
        stretch, first, last, count = pos, -1, -1, 0
        while pos < n and not bg(px[pos]):
            if px[pos] & spec.colour:
                count += 1
                first = pos if first < 0 else first
                last = pos
            pos += 1
        after = sum(bg(v) for v in px[pos : pos + spec.window])
        need_before = min(spec.before, max(before, 1)) if stretch == before else spec.before
        need_after = max(1, min(spec.after, n - pos))
        if (
            before >= need_before
            and count >= spec.colour_min
            and after >= need_after
            and (spec.colour_max == 0 or count <= spec.colour_max)
        ):
            found_lines.append((first, last, count))
    return found_lines


index_images = hnp.arrays(
    np.uint8,
    hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=40),
    elements=st.sampled_from([0, G, OR, W, G | OR, OR | W]),
)


@settings(max_examples=150, deadline=None)
@given(index_images, st.integers(1, 3), st.integers(0, 6), st.integers(1, 4), st.integers(0, 6))
def test_kernel_agrees_with_the_reference_on_any_image(image, step, before, colour_min, after):
    # Two specs in one pass, of other colours, backgrounds and windows: the rows are made
    # bitsets from words of eight pixels, the columns eight rows by eight at a time, and both
    # must give the walk's lines, in its order, for each spec (any shape: a row's last word is
    # padded, a column's last rows are fewer than eight).
    ball = ScanSpec(OR, G | W, before, colour_min, after, window=8)
    line = ScanSpec(W, G, after, 1, before, window=5, colour_max=3)
    for direction in (HORIZONTAL, VERTICAL):
        lines = image if direction == HORIZONTAL else image.T
        scanned = scan(image, direction, [ball, line], step=step)
        for k, spec in enumerate((ball, line)):
            found = scanned.of(k)
            expected = [
                (i, *r)
                for i in range(0, lines.shape[0], step)
                for r in reference(lines[i].tolist(), spec)
            ]
            assert [tuple(map(int, f)) for f in found] == expected
            n = lines.shape[1]
            assert ((found[:, 1] >= 0) & (found[:, 2] < n) & (found[:, 1] <= found[:, 2])).all()


large_index_images = hnp.arrays(
    np.uint8,
    hnp.array_shapes(min_dims=2, max_dims=2, min_side=65, max_side=140),
    elements=st.sampled_from([0, 0, OR, OR, G | OR, G, G, W]),
)


@settings(max_examples=20, deadline=None)
@given(large_index_images, st.integers(1, 2), st.integers(0, 30), st.integers(1, 20))
def test_lines_longer_than_a_word_of_bits_agree_with_the_reference(image, step, before, after):
    # Rows and columns of more than 64 pixels: stretches, the background before them and
    # the window after them that cross from one word of the bitsets into the next, and
    # columns whose last 64-row word is partly past the image's bottom.
    spec = ScanSpec(OR, G | W, before, 1, after, window=20)
    for direction in (HORIZONTAL, VERTICAL):
        lines = image if direction == HORIZONTAL else image.T
        found = scan(image, direction, [spec], step=step).of(0)
        expected = [
            (i, *r)
            for i in range(0, lines.shape[0], step)
            for r in reference(lines[i].tolist(), spec)
        ]
        assert [tuple(map(int, f)) for f in found] == expected
    boundary = boundary_from_bits(column_bits(image, G, step=2), G, step=4, bridge=1)
    assert boundary[::4].tolist() == reference_edges(image, G, 4, 4)


def test_a_scan_asks_for_at_least_one_pixel_of_its_colour():
    with pytest.raises(ValueError, match="colour_min must be at least 1"):
        ScanSpec(W, G, 1, 0, 1)


@settings(max_examples=150, deadline=None)
@given(index_images, st.integers(1, 3), st.data())
def test_rows_above_the_field_boundary_hold_no_line_point(image, step, data):
    # The pipeline's scans start at first_row_below: the line points are those of a scan of
    # every row and column, whatever the boundary (a row per column, on the image or below).
    h, w = image.shape
    rows = st.floats(0.0, float(h), allow_nan=False)
    boundary = np.array(data.draw(st.lists(rows, min_size=w, max_size=w)), dtype=np.float32)
    lines = ScanSpec(W, G, before=1, colour_min=1, after=1, window=4)
    first = first_row_below(boundary, step)
    assert first % step == 0 and first <= max(float(boundary.min()), 0.0) + step
    none = np.empty((0, 4), dtype=np.int32)
    everything = line_points(scan(image, HORIZONTAL, [lines], step=step).of(0), none, boundary)
    below = scan(image, HORIZONTAL, [lines], step=step, first=first).of(0)
    assert np.array_equal(line_points(below, none, boundary), everything)
    # and the vertical scan from the boundary's highest row (each line that reaches it, whole)
    columns = scan(image, VERTICAL, [lines], step=step).of(0)
    everything = line_points(none, columns, boundary)
    top = first_row_below(boundary, 1)
    below = scan_columns(column_bits(image, G | W, step=step), [lines], from_row=top).of(0)
    assert below.tolist() == columns[columns[:, 2] >= top].tolist()
    assert np.array_equal(line_points(none, below, boundary), everything)


def test_the_first_row_below_the_boundary_is_on_the_scan_rows():
    assert first_row_below(np.array([40.0, 37.5, 90.0]), 2) == 38
    assert first_row_below(np.array([37.0]), 2) == 38  # row 37 is not scanned; 36 lies above
    assert first_row_below(np.array([0.0, 50.0]), 2) == 0  # the carpet reaches the top row
    assert first_row_below(np.array([], dtype=np.float32), 2) == 0


@settings(max_examples=60, deadline=None)
@given(index_images)
def test_pair_scan_and_boundary_stay_inside_any_image(image):
    pairs = scan_pairs(image, VERTICAL, OR, W, min_a=1, min_b=1)
    h, w = image.shape
    assert (pairs[:, 0] < w).all() and (pairs[:, 1:] < h).all() and (pairs >= 0).all()
    boundary = field_boundary(image, G, step=2, min_run=1, bridge=3)
    assert boundary.shape == (w,) and ((boundary >= 0) & (boundary <= h)).all()


def test_pair_scan_finds_a_two_coloured_post():
    image = np.full((40, 4), G, dtype=np.uint8)
    image[5:15, 1] = OR
    image[16:26, 1] = W  # one pixel gap
    pairs = scan_pairs(image, VERTICAL, OR, W, min_a=5, min_b=5, max_gap=2, step=1)
    assert pairs.tolist() == [[1, 5, 14, 16, 25]]
    assert scan_pairs(image, VERTICAL, W, OR, min_a=5, min_b=5, step=1).size == 0  # order matters


def test_field_boundary_bridges_an_object_standing_on_the_field():
    image = np.zeros((60, 80), dtype=np.uint8)
    image[20:, :] = G
    image[5:40, 30:36] = W  # a robot in front of the field edge
    boundary = field_boundary(image, G, step=4, min_run=4, bridge=5)
    assert np.allclose(boundary, 20)


def test_field_boundary_takes_in_the_thin_carpet_beyond_the_far_goal_line():
    # At the field's far end the carpet behind the goal line is 2-3 rows deep, fewer than a
    # run of the edge needs, and the line between may be too dark for its class (on real
    # frames of RoboCup 2009): the edge was read below the line, under the feet of the
    # goal's posts standing on it.
    image = np.zeros((60, 80), dtype=np.uint8)
    image[20:23, :] = G  # the strip behind the goal line, 3 rows
    image[23:25, :] = W  # the goal line
    image[23:25, 40:] = 0  # (too dark for white there)
    image[25:, :] = G

    def edge(image):
        return field_boundary(image, G, step=4, min_run=4, bridge=5)

    assert np.allclose(edge(image), 20)
    # no further than that: the same strip 3 rows above the line is the hall's, a thin line
    # of carpet beyond it another's, and a strip in one sampled column alone a speck
    image[20:23, :], image[17:20, :] = 0, G
    assert np.allclose(edge(image), 25)
    image[17:20, :], image[20:23, :], image[16:18, :] = 0, G, G
    assert np.allclose(edge(image), 20)
    image[16:18, :], image[20:23, :], image[20:23, 40] = 0, 0, G
    assert np.allclose(edge(image), 25)
    # nor beyond three rows of something else: a line is two at most
    image[20:23, 40], image[19:22, :], image[22:25, :] = 0, G, 0
    assert np.allclose(edge(image), 25)
    image[22, :] = G  # (and 4 rows of carpet are a run of the edge's own)
    assert np.allclose(edge(image), 19)


def test_field_boundary_ignores_carpet_coloured_specks_in_the_hall_above():
    # Through a teal cast the hall above the field is speckled with the carpet's class: runs
    # of it high up must not lift the edge; a ball taller than the carpet seen above it must
    # not lower it.
    rng = np.random.default_rng(3)
    image = np.where(rng.random((120, 80)) < 0.25, G, 0).astype(np.uint8)
    image[::9, :] = 0
    image[0:8, 10:14] = G  # one run of eight in the hall
    image[50:, :] = G
    image[70:110, 30:40] = OR  # a big ball near the bottom, 40 rows tall
    boundary = field_boundary(image, G, step=4, min_run=4, bridge=5)
    assert np.all(np.abs(boundary - 50) <= 2)


def reference_edge(column, green, min_run, strips=False):
    """The field's edge in one column, pixel by pixel from the bottom (the oracle): the top
    of a run of at least ``min_run`` carpet pixels where a score, +2 carpet and -1 anything
    else, peaks (the highest such row on a tie); ``len(column)`` where there is none. With
    ``strips``, also the top of a run of at least 2 that begins at most 2 rows above the top
    of such a run where the edge then was (the carpet beyond a line)."""
    h = len(column)
    score, best, top, run, solid = 0, None, h, 0, False
    below = (h, False)  # the edge where the current run began, and whether a long run's
    for r in range(h - 1, -1, -1):
        carpet = bool(column[r] & green)
        score += 2 if carpet else -1
        if carpet and not run:
            below = (top, solid)
        run = run + 1 if carpet else 0
        strip = strips and run >= 2 and below[1] and below[0] - (r + run) <= 2
        if (run >= min_run or strip) and (best is None or score >= best):
            best, top, solid = score, r, run >= min_run
    return top


def reference_edges(image, green, min_run, step):
    """Every ``step``-th column's edge: ``reference_edge``, lifted to the carpet beyond a line
    where a neighbouring sample is lifted too, to within 2 rows of it."""
    columns = [image[:, x].tolist() for x in range(0, image.shape[1], step)]
    solid = [reference_edge(c, green, min_run) for c in columns]
    lifted = [reference_edge(c, green, min_run, strips=True) for c in columns]
    edges = list(solid)
    for j, edge in enumerate(lifted):
        neighbours = [k for k in (j - 1, j + 1) if 0 <= k < len(columns)]
        if edge < solid[j] and any(
            lifted[k] < solid[k] and abs(lifted[k] - edge) <= 2 for k in neighbours
        ):
            edges[j] = edge
    return edges


strips_of_carpet = hnp.arrays(
    np.uint8,
    hnp.array_shapes(min_dims=2, max_dims=2, min_side=4, max_side=40),
    elements=st.sampled_from([0, G, W]),
).map(lambda image: np.repeat(image, 4, axis=1))  # (sampled every 2nd: in pairs alike)


@settings(max_examples=150, deadline=None)
@given(index_images, st.integers(1, 5), st.sampled_from([G, G | W]))
def test_the_field_s_edge_read_off_column_bitsets_is_the_one_pixels_give(image, min_run, green):
    # Columns are made bitsets once for the vertical scans and the field boundary both:
    # every second column's, of the bits either reads, give each sampled column's edge as
    # the pixels do, and the vertical scans the plain scan gives.
    bits = column_bits(image, G | OR | W, step=2)
    boundary = boundary_from_bits(bits, green, step=4, min_run=min_run, bridge=1)
    assert boundary[::4].tolist() == reference_edges(image, green, min_run, 4)
    assert boundary.tolist() == field_boundary(image, green, min_run=min_run, bridge=1).tolist()
    spec = ScanSpec(OR, G, 2, 1, 2, window=8)  # white is in the bitsets, not in the scan
    for step in (2, 4):
        assert (
            scan_columns(bits, [spec], step).rows.tolist()
            == scan(image, VERTICAL, [spec], step=step).rows.tolist()
        )


@settings(max_examples=150, deadline=None)
@given(strips_of_carpet, st.integers(3, 5))
def test_the_carpet_beyond_a_line_lifts_the_edge_as_the_pixels_say(image, min_run):
    # Thin strips of carpet above lines, alike in neighbouring samples (each column four times
    # over, sampled every second one: in pairs), where the edge may be lifted.
    bits = column_bits(image, G | W, step=2)
    boundary = boundary_from_bits(bits, G, step=2, min_run=min_run, bridge=1)
    assert boundary[::2].tolist() == reference_edges(image, G, min_run, 2)


def test_column_bitsets_refuse_a_reader_they_cannot_serve():
    image = np.full((8, 12), G, dtype=np.uint8)
    bits = column_bits(image, G | OR, step=2)
    with pytest.raises(ValueError, match="taken 2 columns apart hold no scan 3 apart"):
        scan_columns(bits, [BALL], 3)
    with pytest.raises(ValueError, match="also reads 0x4"):
        scan_columns(bits, [ScanSpec(W, G, 1, 1, 1)], 2)
    with pytest.raises(ValueError, match="keeping the bits 0x4"):
        boundary_from_bits(bits, W)
    with pytest.raises(ValueError, match="start at column 1"):
        boundary_from_bits(column_bits(image, G, step=2, first=1), G)
    assert field_boundary(np.zeros((8, 0), dtype=np.uint8), G).shape == (0,)
