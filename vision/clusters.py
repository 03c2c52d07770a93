"""Clusters of scan lines into blobs (thesis section 4.7, Algorithm 3).

Scan lines of one colour are taken in order; each joins the first blob whose mass centre lies
closer than ``distance`` to the line's centre (all lines of one scan direction are parallel),
or starts a new blob; the blob's mass centre, weighted by line length, is updated at once.

A tall goal post seen from close by spans more than ``distance`` from its own mass centre, so
the thesis's rule alone splits it into stacked blobs. With ``join_touching`` a line also joins a
blob whose last line is on the neighbouring scanned row (or column) and overlaps it: the blob is
then the connected set of lines the eye sees.

``chain_lines`` is the other clustering the project needs: side-by-side lines (a Bioloid post's
vertical colour-pair lines, column after column) chained while each next line is at most
``max_gap`` away and its value (the pair's A/B boundary) stays near the chain's mean.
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


def chain_lines(
    rows: np.ndarray,
    *,
    position: np.ndarray,
    value: np.ndarray,
    max_gap: float,
    max_offset: float,
    min_lines: int = 1,
) -> list[np.ndarray]:
    """Chains of side-by-side lines.

    Lines are taken in order of ``position`` (their column, say); each joins the first chain
    whose last line lies at most ``max_gap`` before it and whose mean ``value`` is within
    ``max_offset`` of its own, or starts a new chain.

    Parameters
    ----------
    rows : numpy.ndarray
        One row per line, any columns (returned as they are).
    position, value : numpy.ndarray
        Per line: where it stands across the lines' direction, and the quantity the lines of
        one chain share (both in index-image pixels).
    max_gap, max_offset : float
        Largest step in ``position`` within a chain, largest distance of ``value`` from the
        chain's mean.
    min_lines : int
        Chains with fewer lines are dropped.

    Returns
    -------
    list of numpy.ndarray
        Each chain's rows, in order of position.
    """
    order = np.argsort(position, kind="stable")
    chains: list[list[int]] = []
    sums: list[float] = []
    for i in order:
        for c, chain in enumerate(chains):
            if (
                position[i] - position[chain[-1]] <= max_gap
                and abs(value[i] - sums[c] / len(chain)) <= max_offset
            ):
                chain.append(int(i))
                sums[c] += float(value[i])
                break
        else:
            chains.append([int(i)])
            sums.append(float(value[i]))
    return [rows[chain] for chain in chains if len(chain) >= min_lines]
