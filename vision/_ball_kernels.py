"""The compiled kernels of ``vision.ball``: components, circle fits, the measurements.

numba code, kept apart from the typed API of ``vision.ball`` (which calls ``find_measured``:
``components``, then ``measure_all``); see that module for what each measurement means.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from vision.index_image import every_byte
from vision.lut import yuv_hsv
from vision.scanlines import BOUNDARY_MIN_RUN, CONVEX_STEP, _convex_minorant

# Columns of the component statistics.
AREA, SX, SY, X0, Y0, X1, Y1, P0, P1 = range(9)
# Columns of the per-candidate measurements (FAILED: the index of the first rule failed in
# vision.ball.RULES, -1 for none; CORE is NaN where it was not measured), then the component's
# box (BOX_X0 to BOX_Y1, inclusive) and its pixel count (PIXELS), so that one row is all a
# candidate's record is made from.
CX, CY, R, FILL, VISIBLE, OVERHANG, ROUND, BG, RJ, OWN, BELOW, CORE, FAILED = range(13)
BOX_X0, BOX_Y0, BOX_X1, BOX_Y1, PIXELS = range(FAILED + 1, FAILED + 6)
#: Columns of a row of measurements.
MEASURED = PIXELS + 1
#: The least share of a candidate's circle whose edge pixels touch the carpet for its
#: roundness to count (``_roundness``).
MIN_TOUCHING = 0.1
#: How far past the ball's edge (px, plus 0.3 of the radius) the outer background ring lies:
#: beyond the 2 to 4 px over which real frames blur a ball into what it lies on.
FAR_RING_PX = 3.0


@numba.njit(cache=True, boundscheck=False)
def components(
    index,
    words,
    colour,
    field,
    reject,
    step,
    reach,
    boundary,
    margin,
    visited,
    stack,
    stats,
    points,
):
    """Flood every component of ``colour`` met on the seed grid; edge pixels into ``points``.

    Pixels up to ``reach`` apart (Chebyshev distance) are connected, so an orange thing seen
    through a net's strings, or broken by noise, is one component and not a crowd of small
    round ones. ``points`` rows are ``x, y, 1 if the pixel touches the carpet (field) else 0``.
    An edge pixel whose every other 4-neighbour is of ``reject`` (the red of robots) is not
    written: a ball's lit top, brighter than its class, falls in that red, and the border
    between the two lies inside the ball (on real frames of RoboCup 2009 the circle fitted
    with it was a third too small).

    Returns the number of components and of points written.
    """
    h, w = index.shape
    visited[:] = 0
    n = 0
    npts = 0
    # Rows are read 8 pixels at a time (``words``: the index rows as uint64, zero-padded to
    # whole words): a word with no pixel of the colour is skipped at once, and most are.
    pattern = every_byte(colour)
    for r in range(0, h, step):
        row = words[r]
        for k in range(row.size):
            if (row[k] & pattern) == 0:
                continue
            for c in range(8 * k, min(8 * k + 8, w)):
                if (index[r, c] & colour) == 0 or visited[r, c] != 0:
                    continue
                if r < boundary[c] - margin:
                    continue
                if n >= stats.shape[0]:
                    return n, npts
                n, npts = _flood(
                    index,
                    colour,
                    field,
                    reject,
                    reach,
                    r,
                    c,
                    visited,
                    stack,
                    stats,
                    points,
                    n,
                    npts,
                )
    return n, npts


@numba.njit(cache=True, boundscheck=False)
def _flood(index, colour, field, reject, reach, r, c, visited, stack, stats, points, n, npts):
    """Flood the component holding pixel ``(r, c)`` into row ``n`` of ``stats``."""
    h, w = index.shape
    visited[r, c] = 1
    stack[0] = r * w + c
    top = 1
    area = 0
    sx = 0.0
    sy = 0.0
    x0, y0, x1, y1 = w, h, -1, -1
    start = npts
    while top > 0:
        top -= 1
        p = stack[top]
        y = p // w
        x = p - y * w
        area += 1
        sx += x
        sy += y
        x0 = min(x0, x)
        x1 = max(x1, x)
        y0 = min(y0, y)
        y1 = max(y1, y)
        # The 8 neighbours join the component; an edge pixel (a 4-neighbour inside
        # the image is not the colour) also reaches across gaps up to `reach` wide.
        edge = False
        on_field = False
        outer = False  # a 4-neighbour neither of the colour nor of reject: the ball's edge
        for dy in range(-1, 2):
            ny = y + dy
            if ny < 0 or ny >= h:
                continue
            for dx in range(-1, 2):
                nx = x + dx
                if nx < 0 or nx >= w or (dx == 0 and dy == 0):
                    continue
                if index[ny, nx] & colour:
                    if visited[ny, nx] == 0:
                        visited[ny, nx] = 1
                        stack[top] = ny * w + nx
                        top += 1
                elif dx == 0 or dy == 0:
                    edge = True
                    if index[ny, nx] & field:
                        on_field = True
                    if not index[ny, nx] & reject:
                        outer = True
        if edge and reach > 1:
            for dy in range(-reach, reach + 1):
                ny = y + dy
                if ny < 0 or ny >= h:
                    continue
                for dx in range(-reach, reach + 1):
                    nx = x + dx
                    if nx < 0 or nx >= w or (abs(dx) <= 1 and abs(dy) <= 1):
                        continue
                    if (index[ny, nx] & colour) and visited[ny, nx] == 0:
                        visited[ny, nx] = 1
                        stack[top] = ny * w + nx
                        top += 1
        if outer and npts < points.shape[0]:
            points[npts, 0] = x
            points[npts, 1] = y
            points[npts, 2] = 1.0 if on_field else 0.0
            npts += 1
    stats[n, AREA] = area
    stats[n, SX] = sx
    stats[n, SY] = sy
    stats[n, X0] = x0
    stats[n, Y0] = y0
    stats[n, X1] = x1
    stats[n, Y1] = y1
    stats[n, P0] = start
    stats[n, P1] = npts
    return n + 1, npts


@numba.njit(cache=True, inline="always")
def _det3(a, b, c, d, e, f, g, h, i):
    """Determinant of the 3x3 matrix with rows (a, b, c), (d, e, f), (g, h, i)."""
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


@numba.njit(cache=True)
def _kasa(points, keep):
    """Least-squares circle through the kept points: (cx, cy, r), r < 0 when it fails."""
    n = 0
    sx = sy = sxx = syy = sxy = sxz = syz = sz = 0.0
    for i in range(points.shape[0]):
        if not keep[i]:
            continue
        x, y = points[i, 0], points[i, 1]
        z = x * x + y * y
        n += 1
        sx += x
        sy += y
        sxx += x * x
        syy += y * y
        sxy += x * y
        sxz += x * z
        syz += y * z
        sz += z
    if n < 3:
        return 0.0, 0.0, -1.0
    # Normal equations of x^2 + y^2 = p x + q y + c (a symmetric 3x3), by Cramer's rule.
    det = _det3(sxx, sxy, sx, sxy, syy, sy, sx, sy, float(n))
    if abs(det) < 1e-9:
        return 0.0, 0.0, -1.0
    p = _det3(sxz, sxy, sx, syz, syy, sy, sz, sy, float(n)) / det
    q = _det3(sxx, sxz, sx, sxy, syz, sy, sx, sz, float(n)) / det
    c = _det3(sxx, sxy, sxz, sxy, syy, syz, sx, sy, sz) / det
    cx, cy = p / 2.0, q / 2.0
    r2 = c + cx * cx + cy * cy
    if not r2 > 0.0:
        return 0.0, 0.0, -1.0
    return cx, cy, math.sqrt(r2)


@numba.njit(cache=True, inline="always")
def _circumcircle(ax, ay, bx, by, cx, cy):
    """The circle through three points: (x, y, r), r < 0 when they are collinear."""
    d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if abs(d) < 1e-9:
        return 0.0, 0.0, -1.0
    a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    x = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
    y = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    return x, y, math.hypot(ax - x, ay - y)


@numba.njit(cache=True, inline="always")
def _on_circle(points, cx, cy, r):
    """How many points lie within ``max(1, 0.08 r)`` of the circle."""
    tolerance = max(1.0, 0.08 * r)
    count = 0
    for q in range(points.shape[0]):
        dx, dy = points[q, 0] - cx, points[q, 1] - cy
        if abs(math.sqrt(dx * dx + dy * dy) - r) <= tolerance:
            count += 1
    return count


@numba.njit(cache=True)
def _robust_circle(points, max_radius, trials):
    """The circle most edge points agree with, refitted to them by least squares.

    Edge points sorted by angle around their centroid; circles through three points a third,
    a quarter or a sixth of the way round from each other (so that some triple lies on the
    visible arc alone), for ``trials`` starting points each; the one with the most
    points within ``max(1, 0.08 r)`` of it wins (a visible arc outvotes the straight edge of
    whatever hides the rest of the ball), then Kasa's fit to those points. Circles larger than
    ``max_radius`` are not considered. Returns (cx, cy, r), r < 0 when no circle is found.
    """
    n = points.shape[0]
    if n < 3:
        return 0.0, 0.0, -1.0
    # Most balls are in full view: when the plain fit has 90 % of the points on it, it is the
    # circle, and the search below is not needed.
    keep = np.ones(n, dtype=np.bool_)
    cx, cy, r = _kasa(points, keep)
    if 0.0 < r <= max_radius and _on_circle(points, cx, cy, r) >= 0.9 * n:
        return cx, cy, r
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += points[i, 0]
        my += points[i, 1]
    mx /= n
    my /= n
    angles = np.empty(n)
    for i in range(n):
        angles[i] = math.atan2(points[i, 1] - my, points[i, 0] - mx)
    order = np.argsort(angles)
    best = -1
    bx = by = br = 0.0
    stride = max(1, n // trials)
    # Score against at most 64 edge points spread round the edge: a large ball has hundreds.
    every = max(1, n // 64)
    scored = points[order[::every]]
    for span in (3, 4, 6):  # triples spread over a third, a quarter, a sixth of the edge
        step = max(n // span, 1)
        for start in range(0, n, stride):
            i, j, k = order[start], order[(start + step) % n], order[(start + 2 * step) % n]
            x, y, r = _circumcircle(
                points[i, 0], points[i, 1], points[j, 0], points[j, 1], points[k, 0], points[k, 1]
            )
            if r <= 0.0 or r > max_radius:
                continue
            inliers = _on_circle(scored, x, y, r)
            if inliers > best:
                best, bx, by, br = inliers, x, y, r
    if best < 3:
        return 0.0, 0.0, -1.0
    tolerance = max(1.0, 0.08 * br)
    for q in range(n):
        dx, dy = points[q, 0] - bx, points[q, 1] - by
        keep[q] = abs(math.sqrt(dx * dx + dy * dy) - br) <= tolerance
    cx, cy, r = _kasa(points, keep)
    return (cx, cy, r) if r > 0.0 else (bx, by, br)


@numba.njit(cache=True, boundscheck=False)
def _fill(index, colour, field, cx, cy, r):
    """Share of ``colour`` among the circle's pixels of ``colour`` or ``field`` (the carpet
    showing through): what hides part of a ball (a foot, a post, its own shadow) counts neither
    way, the carpet inside a hoop counts against it."""
    h, w = index.shape
    seen = 0
    hits = 0
    r2 = r * r
    step = 1 if r < 8.0 else 2  # a share: every other row and column of a large ball will do
    for y in range(max(int(cy - r), 0), min(int(cy + r) + 1, h), step):
        for x in range(max(int(cx - r), 0), min(int(cx + r) + 1, w), step):
            if (x - cx) ** 2 + (y - cy) ** 2 <= r2:
                v = index[y, x]
                if v & colour:
                    hits += 1
                    seen += 1
                elif v & field:
                    seen += 1
    return hits / seen if seen else 0.0


@numba.njit(cache=True)
def _roundness(points, cx, cy, r):
    """Share of the edge pixels that touch the carpet lying on the circle (within a pixel, or
    a tenth of the radius: noise makes a large ball's edge ragged): where a ball meets the
    carpet its edge is round; a straight edge there is a box or a mat, whatever hides the rest
    of it. 1 where fewer than ``MIN_TOUCHING`` of the circle's length, or 3 pixels, touch it:
    a ball's blurred edge is a band no class holds, and the one or two of its pixels that touch
    the carpet across it show no straight edge (on real frames of RoboCup 2009 a ball before a
    robot, 2 of 41, off its circle by a pixel's protrusion)."""
    touching = 0
    on_circle = 0
    tolerance = max(1.0, 0.1 * r)
    for i in range(points.shape[0]):
        if points[i, 2] > 0.0:
            touching += 1
            # Edge pixels are pixel centres half a pixel inside the edge (r has that added).
            dx, dy = points[i, 0] - cx, points[i, 1] - cy
            if abs(math.sqrt(dx * dx + dy * dy) - (r - 0.5)) <= tolerance:
                on_circle += 1
    if touching < max(3.0, MIN_TOUCHING * 2.0 * math.pi * r):
        return 1.0
    return on_circle / touching


@numba.njit(cache=True, boundscheck=False)
def _ring(index, cx, cy, radius, colour, background, reject, boundary):
    """Shares of ``background``, ``reject`` and ``colour`` pixels on a circle of ``radius``
    (the part inside the image); all zero when none of it is. Where at least a quarter of the
    circle lies below the carpet's far edge (``boundary``, per column) the background's share
    is the better of the whole circle's and that part's: a ball at the far edge lies on the
    carpet, and the part above shows what stands beyond it, which says nothing of what the
    ball lies on (on real frames of RoboCup 2009, balls before a robot's feet or a person's
    legs at the edge, with the dark carpet along it in no class, had 0.16-0.29 of the whole
    ring)."""
    h, w = index.shape
    samples = max(16, int(2.0 * math.pi * radius))
    seen = 0
    bg = 0
    rj = 0
    own = 0
    seen_on = 0
    bg_on = 0
    for k in range(samples):
        a = 2.0 * math.pi * k / samples
        x = round(cx + radius * math.cos(a))
        y = round(cy + radius * math.sin(a))
        if x < 0 or x >= w or y < 0 or y >= h:
            continue
        v = index[y, x]
        seen += 1
        on = y > boundary[x]
        seen_on += on
        if v & colour:
            own += 1
        elif v & reject:
            rj += 1
        elif v & background:
            bg += 1
            bg_on += on
    if seen == 0:
        return 0.0, 0.0, 0.0
    share = max(bg_on / seen_on, bg / seen) if 4 * seen_on >= seen else bg / seen
    return share, rj / seen, own / seen


#: Most pixels of a candidate whose hue ``_core_share`` reads (a grid over its box).
CORE_SAMPLES = 64.0


@numba.njit(cache=True, boundscheck=False)
def _core_share(yuyv, step, index, colour, x0, y0, x1, y1, lo, span):
    """Share of the ``colour`` pixels in a box whose hue (from the frame's own YUV, as the
    table computes it) lies within ``span`` degrees above ``lo``; NaN when none is read.

    ``step`` is the index image's subsampling (2: index pixel ``(r, c)`` is row ``2r``'s
    macropixel ``c``; 1: pixel ``c`` of row ``r``, with its macropixel's chroma). At most
    about ``CORE_SAMPLES`` pixels are read, on a grid, so a near ball costs no more than a
    far one.
    """
    stride = max(1, int(math.sqrt((x1 - x0 + 1) * (y1 - y0 + 1) / CORE_SAMPLES)))
    seen = 0
    core = 0
    for y in range(y0, y1 + 1, stride):
        for x in range(x0, x1 + 1, stride):
            if (index[y, x] & colour) == 0:
                continue
            if step == 2:
                row = yuyv[2 * y]
                at = 4 * x
                luma = np.int64(row[at])
            else:
                row = yuyv[y]
                at = 4 * (x >> 1)
                luma = np.int64(row[at + 2 * (x & 1)])
            hue, _, _ = yuv_hsv(luma, row[at + 1], row[at + 3])
            seen += 1
            if (hue - lo) % 360 <= span:
                core += 1
    return core / seen if seen else np.nan


@numba.njit(cache=True, inline="always")
def _whole_disc_on_carpet(r, fill, visible, roundness, edge_seen, below, least_r, shape, depth):
    """Whether a candidate is a ball whose own shape says enough to need nothing of the
    carpet around it (``min_background``): a disc at least ``least_r`` px in radius, filled,
    in view and round to ``shape``, lying ``depth`` of its radii or more below the carpet's
    far edge (so on the field, not beyond it). On real frames of RoboCup 2009 a ball resting
    against a robot's feet had 0.07 of its ring on carpet or line, fill, roundness and view
    0.999-1; tiny specks (a radius of 2 px) are round by default and stay asked."""
    return r >= least_r and min(fill, roundness, visible) >= shape and edge_seen and below >= depth


@numba.njit(cache=True)
def measure_all(index, stats, n, points, min_area, masks, limits, boundary, yuyv, step, core, out):
    """Measure every component of at least ``min_area`` pixels and try the rules on it.

    ``masks``: colour, field, background, reject. ``limits``: the thresholds in ``RULES``
    order (all but the size check, which needs the pose), then ``_whole_disc_on_carpet``'s
    three (``bare_min_radius``, ``bare_min_shape``, ``bare_min_radii_below_edge``), then
    ``touched_max_visible`` (a component reaching beyond its circle is no ball unless its area
    lies between its circle's and that many times it) and ``side_notch_min_rise`` (read by
    ``find_measured``). ``yuyv`` is the frame the index image was made from, ``step`` its
    subsampling, and ``core`` the hue window (lowest hue, width, degrees) of the ball's own
    colour, which a candidate that passed every other rule is measured against (a negative
    width: not measured). ``out`` rows
    (``MEASURED`` columns): the measurements, the index of the first rule failed (-1: none),
    and the component's box and area. Returns the number of rows written.
    """
    colour, field, background, reject = masks[0], masks[1], masks[2], masks[3]
    m = 0
    for i in range(n):
        area = stats[i, AREA]
        if area < min_area:
            continue
        x0, y0, x1, y1 = stats[i, X0], stats[i, Y0], stats[i, X1], stats[i, Y1]
        bw, bh = x1 - x0 + 1.0, y1 - y0 + 1.0
        size = max(bw, bh) / 2.0
        edge = points[int(stats[i, P0]) : int(stats[i, P1])]
        cx, cy, r = _robust_circle(edge, 1.5 * size, 8)
        if 0.3 * size <= r <= 1.5 * size:
            # Edge pixels are pixel centres; the ball's edge lies half a pixel beyond them.
            r += 0.5
        else:
            cx, cy, r = stats[i, SX] / area, stats[i, SY] / area, size
        fill = _fill(index, colour, field, cx, cy, r)
        visible = area / (math.pi * r * r)
        # How far the component's pixels (their centres) reach beyond the circle.
        overhang = max(max(cx - r - x0, x1 - cx - r), max(cy - r - y0, y1 - cy - r))
        roundness = _roundness(edge, cx, cy, r)
        bg, rj, own = _ring(index, cx, cy, r + 1.0 + 0.15 * r, colour, background, reject, boundary)
        # A blurred ball's edge (motion, focus, chroma shared by two pixels) is a band of 2 to
        # 4 px no class holds; what it lies on shows beyond it. The background is the better
        # of the near ring and one past that band.
        far_bg, _, _ = _ring(
            index, cx, cy, r + FAR_RING_PX + 0.3 * r, colour, background, reject, boundary
        )
        bg = max(bg, far_bg)
        column = min(max(round(cx), 0), boundary.size - 1)
        # How many of its radii the centre lies below the carpet's far edge: a ball on the
        # ground is never more than the camera's height over the ball's radius below the
        # horizon, which lies above that edge (vision.ball, step 5). Where the carpet reaches
        # the top row, the horizon may be out of view or something green above it: no check.
        below = (cy - boundary[column]) / r
        edge_seen = boundary[column] > 0.0
        failed = -1
        if max(bw / bh, bh / bw) > limits[0]:
            failed = 0
        elif overhang > 1.0 + limits[1] * r and not 1.0 <= visible <= limits[14]:
            # (where its area lies between its circle's and touched_max_visible times it, the
            # component is the whole disc and a little more: the ball and something of its
            # colour touching it, a hand; a strip with a round end holds far more)
            failed = 1
        elif visible < limits[2]:
            failed = 2
        elif fill < limits[3]:
            failed = 3
        elif roundness < limits[4]:
            failed = 4
        elif bg < limits[5] and not _whole_disc_on_carpet(
            r, fill, visible, roundness, edge_seen, below, limits[11], limits[12], limits[13]
        ):
            failed = 5
        elif rj > limits[6]:
            failed = 6
        elif own > limits[7]:
            failed = 7
        elif cy < boundary[column] - limits[8]:
            failed = 8
        elif edge_seen and below > limits[9]:
            failed = 9
        share = np.nan
        if failed < 0 and core[1] >= 0.0:
            # Only for what passed the rest: the frame's bytes are read for a few pixels.
            share = _core_share(
                yuyv, step, index, colour, int(x0), int(y0), int(x1), int(y1), core[0], core[1]
            )
            if not share >= limits[10]:
                failed = 10
        row = out[m]
        row[CX], row[CY], row[R] = cx, cy, r
        row[FILL], row[VISIBLE], row[OVERHANG], row[ROUND] = fill, visible, overhang, roundness
        row[BG], row[RJ], row[OWN], row[BELOW] = bg, rj, own, below
        row[CORE], row[FAILED] = share, failed
        row[BOX_X0], row[BOX_Y0], row[BOX_X1], row[BOX_Y1] = x0, y0, x1, y1
        row[PIXELS] = area
        m += 1
    return m


@numba.njit(cache=True, boundscheck=False)
def _carpet_top(index, field, c, row, reach, min_run):
    """The first row within ``reach`` rows of ``row`` where column ``c`` shows a run of
    ``min_run`` rows of ``field``; -1 where none starts there."""
    h = index.shape[0]
    y0, y1 = max(int(row - reach), 0), min(int(row + reach), h - 1)
    run = 0
    for y in range(y0, min(y1 + min_run, h)):
        if index[y, c] & field:
            run += 1
            if run >= min_run:
                start = y - run + 1
                return start if start <= y1 else -1
        else:
            run = 0
    return -1


@numba.njit(cache=True, boundscheck=False)
def bridge_side_notches(index, field, field_edge, boundary, step, min_rise, min_run, tops):
    """Carry ``boundary`` (the field boundary's convex minorant) on over a notch at either
    side edge of the image: something standing on the carpet out to that edge (a laptop, a
    person's legs) hides the carpet's far edge there, and the boundary (``field_edge``)
    comes down to its foot, with no carpet beyond it in view for the minorant to bridge to.
    Such a notch is where, going in from the edge over the columns ``step`` apart that the
    boundary and its minorant were read at (``vision.scanlines``: column 0, every ``step``-th
    and the last), the boundary rises by more than ``min_rise`` rows at once and stays up.
    Where at least half the notch's columns show the carpet (``min_run`` rows of ``field``)
    starting within ``min_rise`` rows of the boundary's row just inside it, the boundary
    there is where that carpet starts (in a column that shows none, a ball's own, the one
    before it's). A carpet that truly ends at the notch shows no carpet above it there. In
    place (``tops``: scratch of at least ``boundary``'s size); returns whether it carried the
    boundary over a notch."""
    w = boundary.size
    carried = False
    h = index.shape[0]
    last = (w - 1) // step + 1  # the sample of column w - 1 (min(j * step, w - 1) for j <= last)
    for direction in (1, -1):
        j = last if direction > 0 else 0
        edge = min(j * step, w - 1)
        if field_edge[edge] >= h:
            continue  # no carpet at the edge column: nothing stands on it there
        previous = field_edge[edge]
        inner = -1
        j -= direction
        while 0 <= j <= last and min(j * step, w - 1) != edge:
            x = min(j * step, w - 1)
            if field_edge[x] < previous - min_rise:
                inner = x  # the notch's inner end: the boundary rises at once
                break
            previous = field_edge[x]
            j -= direction
        if inner < 0:
            continue
        level = field_edge[inner]
        shown = 0
        c = inner + direction
        while 0 <= c < w:
            tops[c] = _carpet_top(index, field, c, level, min_rise, min_run)
            shown += tops[c] >= 0
            c += direction
        if 2 * shown < abs(edge - inner):
            continue
        top = level
        c = inner + direction
        while 0 <= c < w:
            if tops[c] >= 0:
                top = tops[c]
            boundary[c] = min(boundary[c], top)
            c += direction
        carried = True
    return carried


@numba.njit(cache=True)
def find_measured(
    index,
    words,
    masks,
    seeds,
    min_area,
    limits,
    field_edge,
    hull,
    boundary,
    yuyv,
    step,
    core,
    visited,
    stack,
    stats,
    points,
    out,
):
    """The field boundary's convex minorant (``vision.scanlines.convex_boundary``, of
    ``field_edge`` into ``boundary``, with ``hull`` its scratch) carried over the notches at
    the image's side edges (``bridge_side_notches``), ``components``, then
    ``measure_all`` on them, in one call: each call from Python costs a few microseconds of a
    frame's budget, and three to six times as many when the CPU has just done other work, as a
    robot's does between frames. ``masks``: colour, field, background, reject; ``seeds``: the
    seed step and the reach (px) ``components`` reads, and ``limits[8]`` is the boundary
    margin. Returns how many rows of ``out`` were written."""
    _convex_minorant(field_edge, CONVEX_STEP, index.shape[0], hull[0], hull[1], boundary)
    if bridge_side_notches(
        index,
        masks[1],
        field_edge,
        boundary,
        CONVEX_STEP,
        limits[15],
        BOUNDARY_MIN_RUN,  # (the carpet as the field boundary takes it)
        hull[0],  # (free until the minorant is made again)
    ):
        # the carpet's edge read over the notch is convex too: a ball at it, hiding it in its
        # own columns, is bridged as elsewhere
        _convex_minorant(boundary, CONVEX_STEP, index.shape[0], hull[0], hull[1], boundary)
    n, _ = components(
        index,
        words,
        masks[0],
        masks[1],
        masks[3],
        seeds[0],
        seeds[1],
        boundary,
        limits[8],
        visited,
        stack,
        stats,
        points,
    )
    return measure_all(
        index, stats, n, points, min_area, masks, limits, boundary, yuyv, step, core, out
    )
