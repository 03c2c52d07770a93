"""Clusters of scan lines into blobs (thesis section 4.7, Algorithm 3).

Scan lines of one colour are taken in order; each joins the first blob whose mass centre lies
closer than ``distance`` to the line's centre (all lines of one scan direction are parallel),
or starts a new blob; the blob's mass centre, weighted by line length, is updated at once.

A tall goal post seen from close by spans more than ``distance`` from its own mass centre, so
the thesis's rule alone splits it into stacked blobs. With ``join_touching`` a line also joins a
blob whose last line is on the neighbouring scanned row (or column) and overlaps it: the blob is
then the connected set of lines the eye sees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from vision.scanlines import HORIZONTAL

# Columns of the blob statistics array.
_W, _WX, _WY, _X0, _Y0, _X1, _Y1, _N, _LAST, _LS, _LE = range(11)


@numba.njit(cache=True, boundscheck=False)
def _cluster(rows, direction, step, distance, join_touching, labels, stats):
    blobs = 0
    limit2 = distance * distance
    for i in range(rows.shape[0]):
        line, start, end, count = rows[i, 0], rows[i, 1], rows[i, 2], rows[i, 3]
        mid = 0.5 * (start + end)
        cx = mid if direction == 0 else float(line)
        cy = float(line) if direction == 0 else mid
        found = -1
        for b in range(blobs):
            mx = stats[b, _WX] / stats[b, _W]
            my = stats[b, _WY] / stats[b, _W]
            if (cx - mx) ** 2 + (cy - my) ** 2 < limit2:
                found = b
                break
            if (
                join_touching
                and 0 < line - stats[b, _LAST] <= step
                and (start <= stats[b, _LE] and end >= stats[b, _LS])
            ):
                found = b
                break
        if found < 0:
            found = blobs
            blobs += 1
            stats[found, _W] = 0.0
            stats[found, _WX] = 0.0
            stats[found, _WY] = 0.0
            stats[found, _X0] = 1e9
            stats[found, _Y0] = 1e9
            stats[found, _X1] = -1e9
            stats[found, _Y1] = -1e9
            stats[found, _N] = 0.0
        weight = float(count)
        stats[found, _W] += weight
        stats[found, _WX] += weight * cx
        stats[found, _WY] += weight * cy
        x0, x1 = (start, end) if direction == 0 else (line, line)
        y0, y1 = (line, line) if direction == 0 else (start, end)
        stats[found, _X0] = min(stats[found, _X0], x0)
        stats[found, _Y0] = min(stats[found, _Y0], y0)
        stats[found, _X1] = max(stats[found, _X1], x1)
        stats[found, _Y1] = max(stats[found, _Y1], y1)
        stats[found, _N] += 1.0
        stats[found, _LAST] = line
        stats[found, _LS] = start
        stats[found, _LE] = end
        labels[i] = found
    return blobs


@dataclass(frozen=True, slots=True)
class Blob:
    """A cluster of parallel scan lines of one colour, in index-image pixels.

    Attributes
    ----------
    colour : str
    centre : tuple of float
        Mass centre ``(x, y)``, lines weighted by their colour pixel count.
    bbox : tuple of int
        ``(x0, y0, x1, y1)``, inclusive.
    area : int
        Colour pixels of its lines times the scan step (the rows or columns skipped count too).
    lines : int
        Number of scan lines.
    """

    colour: str
    centre: tuple[float, float]
    bbox: tuple[int, int, int, int]
    area: int
    lines: int

    @property
    def width(self) -> int:
        return self.bbox[2] - self.bbox[0] + 1

    @property
    def height(self) -> int:
        return self.bbox[3] - self.bbox[1] + 1


def cluster(
    rows: np.ndarray,
    direction: int = HORIZONTAL,
    *,
    step: int = 2,
    distance: float = 15.0,
    join_touching: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Cluster scan lines (rows ``line, start, end, count`` in scan order).

    Returns
    -------
    labels : numpy.ndarray
        Blob number of each line.
    stats : numpy.ndarray
        Per blob: weight, weighted x and y sums, x0, y0, x1, y1, line count (and the last
        line's position and extent, used while clustering).
    """
    rows = np.ascontiguousarray(rows, dtype=np.int32).reshape(-1, 4)
    labels = np.empty(rows.shape[0], dtype=np.int32)
    stats = np.empty((max(rows.shape[0], 1), 11), dtype=np.float64)
    n = _cluster(rows, direction, step, float(distance), join_touching, labels, stats)
    return labels, stats[:n]


def make_blobs(colour: str, stats: np.ndarray, step: int = 2) -> list[Blob]:
    """``Blob`` objects from the statistics ``cluster`` returns."""
    return [
        Blob(
            colour,
            (s[_WX] / s[_W], s[_WY] / s[_W]),
            (int(s[_X0]), int(s[_Y0]), int(s[_X1]), int(s[_Y1])),
            int(s[_W]) * step,
            int(s[_N]),
        )
        for s in stats
    ]


def blobs_from(
    colour: str,
    rows: np.ndarray,
    direction: int = HORIZONTAL,
    *,
    step: int = 2,
    distance: float = 15.0,
    join_touching: bool = True,
) -> list[Blob]:
    """The blobs of one colour's scan lines, as ``Blob`` objects."""
    _, stats = cluster(rows, direction, step=step, distance=distance, join_touching=join_touching)
    return make_blobs(colour, stats, step)
