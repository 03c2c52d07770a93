"""Ball detection: orange components, a robust circle fit and a colour check around the ball.

The thesis finds the ball from horizontal scan lines that want green on both sides of enough
orange. On real NAO frames that rule loses the two cases that matter most (measured on 160 real
NAO V3 frames, and reproduced by the ``far-ball``, ``ball-in-goal`` and ``ball-at-feet``
scenarios): a far ball of 2 to 5 px radius, two or three scan lines of a few orange pixels,
often in front of a goal's white net and green base; and a ball at the robot's feet, lying on a
line with the robot's own white toes and red shell below it. So here:

1. **Candidates** are the components of the ball's colour in the index image (pixels up to
   ``reach`` apart connected: across a net's string or a noisy pixel), seeded from a grid of
   every ``seed_step``-th row and column at or below the field boundary (a ball whose centre is
   on the field has pixels there), each flooded whole.
2. **Circle**: the circle most of the component's edge pixels agree with (circles through
   three edge pixels spread round the component, scored by the edge pixels near them), refitted
   by least squares (Kasa) to those, so that a ball partly hidden by a robot's foot, a post or a
   line in front of it is fitted by its visible round edge, not by the straight one. Edge pixels
   on the image border are not edges of the ball.
3. **Shape**: the component's box is not too elongated and lies within its circle (an orange
   strip is wider than the circle fitted to its round end); it covers enough of its circle (a
   ball mostly hidden is not looked for, an arc fitted by a circle far larger than it is not a
   ball); the ball's colour fills the circle where it is not hidden (orange against carpet
   showing through it: a hoop's thin arc does not fill its circle); and where its edge meets
   the carpet, the edge is round (a box or a mat seen between a robot and a post is straight
   there).
4. **Colour check around**: on a ring just outside the circle, enough of what a ball lies on or
   in front of (carpet, line: the ``background`` colours), little of what no ball touches (the
   ``reject`` colours: a red robot's shell, a red hoop), and little of its own colour (the
   circle would then be a piece of something larger and orange).
5. **On the field**: the centre lies no more than ``boundary_margin`` above the field boundary;
   and when the camera's pose is known, the radius is within ``size_tolerance`` of the radii a
   ball can have at that point of the image, given a pose whose pitch may be off by
   ``pose_pitch_error_deg`` (a ball far away is small; an orange box behind the goal is too
   big for a ball that far).

Of the balls left, the nearest to the robot (the bottom middle of the image) is the ball, as in
the thesis.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import overload

import numba
import numpy as np

from hal.geometry import CameraPose, Intrinsics, ground_intersections

#: Most components one frame is searched for (the rest are ignored, never overrun).
MAX_COMPONENTS = 256

# Columns of the component statistics.
_AREA, _SX, _SY, _X0, _Y0, _X1, _Y1, _P0, _P1 = range(9)


@dataclass(frozen=True, slots=True)
class BallCandidate:
    """A component of the ball's colour and what the rules measured on it (index-image px).

    ``accepted`` is true when it passed every rule; ``rejected_by`` names the first rule it
    failed otherwise.
    """

    centre: tuple[float, float]
    radius: float
    area: int
    bbox: tuple[int, int, int, int]
    fill: float
    visible: float
    overhang: float
    roundness: float
    background: float
    reject: float
    own_colour: float
    accepted: bool
    rejected_by: str = ""


@numba.njit(cache=True, boundscheck=False)
def _components(
    index, words, colour, field, step, reach, boundary, margin, visited, stack, stats, points
):
    """Flood every component of ``colour`` met on the seed grid; edge pixels into ``points``.

    Pixels up to ``reach`` apart (Chebyshev distance) are connected, so an orange thing seen
    through a net's strings, or broken by noise, is one component and not a crowd of small
    round ones. ``points`` rows are ``x, y, 1 if the pixel touches the carpet (field) else 0``.

    Returns the number of components and of points written.
    """
    h, w = index.shape
    visited[:] = 0
    n = 0
    npts = 0
    # Rows are read 8 pixels at a time (``words``: the index rows as uint64, zero-padded to
    # whole words): a word with no pixel of the colour is skipped at once, and most are.
    pattern = np.uint64(colour) * np.uint64(0x0101010101010101)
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
                    index, colour, field, reach, r, c, visited, stack, stats, points, n, npts
                )
    return n, npts


@numba.njit(cache=True, boundscheck=False)
def _flood(index, colour, field, reach, r, c, visited, stack, stats, points, n, npts):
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
        if edge and npts < points.shape[0]:
            points[npts, 0] = x
            points[npts, 1] = y
            points[npts, 2] = 1.0 if on_field else 0.0
            npts += 1
    stats[n, _AREA] = area
    stats[n, _SX] = sx
    stats[n, _SY] = sy
    stats[n, _X0] = x0
    stats[n, _Y0] = y0
    stats[n, _X1] = x1
    stats[n, _Y1] = y1
    stats[n, _P0] = start
    stats[n, _P1] = npts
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
def _on_circle(points, cx, cy, r, stride):
    """How many points lie within ``max(1, 0.08 r)`` of the circle."""
    tolerance = max(1.0, 0.08 * r)
    count = 0
    for q in range(0, points.shape[0], stride):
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
    if 0.0 < r <= max_radius and _on_circle(points, cx, cy, r, 1) >= 0.9 * n:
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
            inliers = _on_circle(scored, x, y, r, 1)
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
    """Share of the edge pixels that touch the carpet lying on the circle (within a pixel),
    and how many touch it: where a ball meets the carpet its edge is round; a straight edge
    there is a box or a mat, whatever hides the rest of it."""
    touching = 0
    on_circle = 0
    for i in range(points.shape[0]):
        if points[i, 2] > 0.0:
            touching += 1
            # Edge pixels are pixel centres half a pixel inside the edge (r has that added).
            if abs(math.hypot(points[i, 0] - cx, points[i, 1] - cy) - (r - 0.5)) <= 1.0:
                on_circle += 1
    return (on_circle / touching if touching else 1.0), touching


@numba.njit(cache=True, boundscheck=False)
def _ring(index, cx, cy, radius, colour, background, reject):
    """Shares of ``background``, ``reject`` and ``colour`` pixels on a circle of ``radius``
    (the part inside the image); all zero when none of it is."""
    h, w = index.shape
    samples = max(16, int(2.0 * math.pi * radius))
    seen = 0
    bg = 0
    rj = 0
    own = 0
    for k in range(samples):
        a = 2.0 * math.pi * k / samples
        x = round(cx + radius * math.cos(a))
        y = round(cy + radius * math.sin(a))
        if x < 0 or x >= w or y < 0 or y >= h:
            continue
        v = index[y, x]
        seen += 1
        if v & colour:
            own += 1
        elif v & reject:
            rj += 1
        elif v & background:
            bg += 1
    if seen == 0:
        return 0.0, 0.0, 0.0
    return bg / seen, rj / seen, own / seen


#: The rules in the order they are tried; a candidate's ``rejected_by`` names the first it fails.
RULES = (
    "max_aspect",
    "max_overhang",
    "min_visible",
    "min_fill",
    "min_roundness",
    "min_background",
    "max_reject",
    "max_own_colour",
    "boundary_margin",
    "size_tolerance",
)
# Columns of the per-candidate measurements.
_CX, _CY, _R, _FILL, _VISIBLE, _OVERHANG, _ROUND, _BG, _RJ, _OWN, _FAILED = range(11)


@numba.njit(cache=True)
def _measure_all(index, stats, n, points, min_area, masks, limits, boundary, out, kept):
    """Measure every component of at least ``min_area`` pixels and try the rules on it.

    ``masks``: colour, field, background, reject. ``limits``: the thresholds in ``RULES``
    order (all but the size check, which needs the pose). ``out`` rows: the measurements, and
    the index of the first rule failed (-1: none). Returns the number of rows written; row
    ``k`` of ``out`` belongs to component ``kept[k]``.
    """
    colour, field, background, reject = masks[0], masks[1], masks[2], masks[3]
    m = 0
    for i in range(n):
        area = stats[i, _AREA]
        if area < min_area:
            continue
        x0, y0, x1, y1 = stats[i, _X0], stats[i, _Y0], stats[i, _X1], stats[i, _Y1]
        bw, bh = x1 - x0 + 1.0, y1 - y0 + 1.0
        size = max(bw, bh) / 2.0
        edge = points[int(stats[i, _P0]) : int(stats[i, _P1])]
        cx, cy, r = _robust_circle(edge, 1.5 * size, 8)
        if 0.3 * size <= r <= 1.5 * size:
            # Edge pixels are pixel centres; the ball's edge lies half a pixel beyond them.
            r += 0.5
        else:
            cx, cy, r = stats[i, _SX] / area, stats[i, _SY] / area, size
        fill = _fill(index, colour, field, cx, cy, r)
        visible = area / (math.pi * r * r)
        # How far the component's pixels (their centres) reach beyond the circle.
        overhang = max(max(cx - r - x0, x1 - cx - r), max(cy - r - y0, y1 - cy - r))
        roundness, _ = _roundness(edge, cx, cy, r)
        bg, rj, own = _ring(index, cx, cy, r + 1.0 + 0.15 * r, colour, background, reject)
        column = min(max(round(cx), 0), boundary.size - 1)
        failed = -1
        if max(bw / bh, bh / bw) > limits[0]:
            failed = 0
        elif overhang > 1.0 + limits[1] * r:
            failed = 1
        elif visible < limits[2]:
            failed = 2
        elif fill < limits[3]:
            failed = 3
        elif roundness < limits[4]:
            failed = 4
        elif bg < limits[5]:
            failed = 5
        elif rj > limits[6]:
            failed = 6
        elif own > limits[7]:
            failed = 7
        elif cy < boundary[column] - limits[8]:
            failed = 8
        row = out[m]
        row[_CX], row[_CY], row[_R] = cx, cy, r
        row[_FILL], row[_VISIBLE], row[_OVERHANG], row[_ROUND] = fill, visible, overhang, roundness
        row[_BG], row[_RJ], row[_OWN], row[_FAILED] = bg, rj, own, failed
        kept[m] = i
        m += 1
    return m


class BallCandidates(Sequence[BallCandidate]):
    """The candidates of one frame: measured in one compiled pass, made objects when read."""

    def __init__(self, measured: np.ndarray, boxes: np.ndarray, areas: np.ndarray) -> None:
        self._measured, self._boxes, self._areas = measured, boxes, areas

    def __len__(self) -> int:
        return len(self._measured)

    @overload
    def __getitem__(self, i: int) -> BallCandidate: ...
    @overload
    def __getitem__(self, i: slice) -> list[BallCandidate]: ...

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        row = self._measured[i]
        failed = int(row[_FAILED])
        return BallCandidate(
            (float(row[_CX]), float(row[_CY])),
            float(row[_R]),
            int(self._areas[i]),
            tuple(int(v) for v in self._boxes[i]),  # type: ignore[arg-type]
            round(float(row[_FILL]), 3),
            round(float(row[_VISIBLE]), 3),
            round(float(row[_OVERHANG]), 3),
            round(float(row[_ROUND]), 3),
            round(float(row[_BG]), 3),
            round(float(row[_RJ]), 3),
            round(float(row[_OWN]), 3),
            failed < 0,
            RULES[failed] if failed >= 0 else "",
        )

    def __repr__(self) -> str:
        return f"BallCandidates({list(self)!r})"


class BallDetector:
    """Finds the ball in index images of one size (buffers are kept between frames).

    Parameters
    ----------
    rules : BallRules
        The thresholds (``vision.profile``).
    colour, background, reject, field : int
        Index-image masks of the ball's colour, of what it lies on, of what it never touches,
        and of the carpet.
    """

    def __init__(self, rules, colour: int, background: int, reject: int, field: int) -> None:
        self.rules = rules
        self._masks = np.array([colour, field, background, reject], dtype=np.int64)
        self._limits = np.array(
            [
                rules.max_aspect,
                rules.max_overhang,
                rules.min_visible,
                rules.min_fill,
                rules.min_roundness,
                rules.min_background,
                rules.max_reject,
                rules.max_own_colour,
                rules.boundary_margin,
            ],
            dtype=np.float64,
        )
        self._shape: tuple[int, int] | None = None

    def _buffers(self, shape: tuple[int, int]) -> None:
        if self._shape != shape:
            h, w = shape
            self._visited = np.empty(shape, dtype=np.uint8)
            self._stack = np.empty(h * w, dtype=np.int32)
            self._points = np.empty((h * w, 3), dtype=np.float64)
            self._stats = np.empty((MAX_COMPONENTS, 9), dtype=np.float64)
            self._measured = np.empty((MAX_COMPONENTS, 11), dtype=np.float64)
            self._kept = np.empty(MAX_COMPONENTS, dtype=np.intp)
            self._shape = shape

    def detect(
        self,
        index: np.ndarray,
        boundary: np.ndarray,
        pose: CameraPose | None = None,
        intrinsics: Intrinsics | None = None,
        ball_radius_m: float = 0.0325,
    ) -> tuple[BallCandidate | None, BallCandidates]:
        """The ball and every candidate measured, in index-image pixels.

        Parameters
        ----------
        index : numpy.ndarray
            ``(h, w)`` uint8 colour masks.
        boundary : numpy.ndarray
            ``(w,)`` field boundary row per column.
        pose : CameraPose, optional
            The camera's pose; with ``intrinsics`` (the full-resolution camera), enables the
            size check.
        intrinsics : Intrinsics, optional
        ball_radius_m : float
            The ball's radius, metres.
        """
        rules = self.rules
        self._buffers(index.shape)
        n, _ = _components(
            index,
            _words(index),
            self._masks[0],
            self._masks[1],
            max(int(rules.seed_step), 1),
            max(int(rules.reach), 1),
            boundary,
            float(rules.boundary_margin),
            self._visited,
            self._stack,
            self._stats,
            self._points,
        )
        boxes = self._stats[:n, _X0 : _Y1 + 1].astype(np.int32)
        areas = self._stats[:n, _AREA].astype(np.int32)
        m = _measure_all(
            index,
            self._stats,
            n,
            self._points,
            float(rules.min_area),
            self._masks,
            self._limits,
            boundary,
            self._measured,
            self._kept,
        )
        kept = self._kept[:m]
        measured = self._measured[:m].copy()
        h, w = index.shape
        best, best_d = None, math.inf
        for k in range(m):
            row = measured[k]
            if row[_FAILED] >= 0:
                continue
            cx, cy, r = row[_CX], row[_CY], row[_R]
            if pose is not None and intrinsics is not None and rules.size_tolerance > 0:
                low, high = expected_radius_range(
                    cx, cy, w, pose, intrinsics, ball_radius_m, rules.pose_pitch_error_deg
                )
                # (high is 0 above the horizon: no ball there)
                if not low / rules.size_tolerance <= r <= high * rules.size_tolerance:
                    row[_FAILED] = RULES.index("size_tolerance")
                    continue
            d = math.hypot(cx - w / 2.0, cy - h)  # nearest the robot: the image's bottom middle
            if d < best_d:
                best, best_d = k, d
        candidates = BallCandidates(measured, boxes[kept], areas[kept])
        return (None if best is None else candidates[best]), candidates


def _words(index: np.ndarray) -> np.ndarray:
    """The index image's rows as uint64 words (a view when its width is a multiple of 8)."""
    h, w = index.shape
    if w % 8 == 0 and index.flags.c_contiguous:
        return index.view(np.uint64)
    padded = np.zeros((h, -(-w // 8) * 8), dtype=np.uint8)
    padded[:, :w] = index
    return padded.view(np.uint64)


def expected_radius_range(
    x: float,
    y: float,
    index_width: int,
    pose: CameraPose,
    intrinsics: Intrinsics,
    ball_radius_m: float,
    pitch_error_deg: float,
) -> tuple[float, float]:
    """Smallest and largest radius (index-image px) a ball seen at ``(x, y)`` can have when
    the pose's pitch may be off by ``pitch_error_deg``: the radii a ball has one error's worth
    of rows higher and lower in the image. ``(0, 0)`` when even the lower one is above the
    horizon; the smallest is 0 when the higher one is.

    Near the horizon a small pitch error is a large error in distance, so a far ball's size is
    checked loosely and a near one's tightly.
    """
    scale = index_width / intrinsics.width
    rows = intrinsics.focal_px * scale * math.tan(math.radians(pitch_error_deg))
    high = expected_radius(x, y + rows, index_width, pose, intrinsics, ball_radius_m)
    low = expected_radius(x, y - rows, index_width, pose, intrinsics, ball_radius_m)
    return (low or 0.0) if high else 0.0, high or 0.0


def expected_radius(
    x: float,
    y: float,
    index_width: int,
    pose: CameraPose,
    intrinsics: Intrinsics,
    ball_radius_m: float,
) -> float | None:
    """Radius in index-image pixels of a ball whose centre is seen at index pixel ``(x, y)``,
    from the camera's pose; None when that ray does not reach the ball's centre height.

    The ray through the pixel meets the plane of the ball's centre at the ball; its distance
    from the camera gives the apparent radius (pinhole: ``focal * R / distance``).
    """
    scale = index_width / intrinsics.width
    points, hit = ground_intersections(
        pose, np.array([[x / scale, y / scale]]), intrinsics, ball_radius_m
    )
    if not hit[0]:
        return None
    distance = math.dist((*points[0, :2], ball_radius_m), pose.position)
    return intrinsics.focal_px * scale * ball_radius_m / max(distance, 1e-6)
