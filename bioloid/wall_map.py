"""A map of the arena's walls: the wall feet the robot has seen, in an occupancy grid.

Each view adds evidence in log-odds (the usual occupancy-grid bookkeeping): a cell where a wall
foot was seen gains ``HIT``; every cell the camera saw floor through on the way to it loses
``MISS``, so a wall the robot once thought it saw fades where later views look through it
(a stray white pixel, a post's base taken for a wall). Values are clamped to
``[-LIMIT, LIMIT]`` so a cell can always change its mind within a few views. A bump marks the
cells just ahead of the robot as wall with ``BUMP`` (a touch is surer than a sight).

Cells are ``cell_m`` squares over the arena's rectangle, in its frame (x east, y north,
metres); ``room`` is each cell's distance to the nearest wall, and ``blocked`` the cells nearer
a wall than the robot's clearance, which is what a planner needs.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import distance_transform_edt

HIT = 0.9  # log-odds a cell gains when a wall foot is seen in it
MISS = 0.4  # log-odds a cell loses when the floor is seen through it
BUMP = 3.0  # log-odds a bump gives the cells ahead
LIMIT = 4.0
OCCUPIED = 0.5  # log-odds above which a cell is taken for wall (p > 0.62)


def arena_points(pose: tuple[float, float, float], points: np.ndarray) -> np.ndarray:
    """Points ``(n, 2)`` in the robot's frame (x ahead, y left, metres) of a robot at ``pose``
    (arena x, y, heading) in the arena's frame."""
    x, y, heading = pose
    c, s = math.cos(heading), math.sin(heading)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.column_stack((x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]))


class WallMap:
    """An occupancy grid of walls (see the module docstring).

    Parameters
    ----------
    half_x, half_y : float
        The arena spans ``[-half_x, half_x] x [-half_y, half_y]`` metres.
    cell_m : float
        Cell size, metres.
    edge_inset_m : float
        How far inside the rectangle the arena's own walls stand (their half thickness when the
        rectangle is their centre lines), metres.
    """

    def __init__(
        self, half_x: float, half_y: float, cell_m: float = 0.05, edge_inset_m: float = 0.0
    ) -> None:
        if cell_m <= 0 or half_x <= 0 or half_y <= 0 or edge_inset_m < 0:
            raise ValueError("an arena and its cells have positive sizes")
        self.half_x, self.half_y, self.cell_m = half_x, half_y, cell_m
        self.edge_inset_m = edge_inset_m
        self.shape = (math.ceil(2 * half_y / cell_m), math.ceil(2 * half_x / cell_m))
        self.log_odds = np.zeros(self.shape)

    def cell(self, x: float, y: float) -> tuple[int, int] | None:
        """The (row, column) of arena point ``(x, y)``, None outside the arena."""
        col = int((x + self.half_x) // self.cell_m)
        row = int((y + self.half_y) // self.cell_m)
        if 0 <= row < self.shape[0] and 0 <= col < self.shape[1]:
            return row, col
        return None

    def centre(self, row: int, col: int) -> tuple[float, float]:
        """The arena point at the middle of a cell."""
        return (
            -self.half_x + (col + 0.5) * self.cell_m,
            -self.half_y + (row + 0.5) * self.cell_m,
        )

    def add_view(self, pose: tuple[float, float, float], wall_feet: np.ndarray) -> None:
        """One view's wall feet, ``(n, 2)`` in the robot's frame (x ahead, y left, metres),
        seen from ``pose`` (arena x, y, heading): hits where they are, misses on the way."""
        feet = np.asarray(wall_feet, dtype=float).reshape(-1, 2)
        if not len(feet):
            return
        x, y, _ = pose
        points = arena_points(pose, feet)
        hits = {c for c in (self.cell(px, py) for px, py in points) if c is not None}
        passed: set[tuple[int, int]] = set()
        for px, py in points:
            distance = math.hypot(px - x, py - y)
            # The floor seen on the way: every cell the ray crosses short of the hit's own.
            for t in np.arange(0.0, max(distance - self.cell_m, 0.0), self.cell_m / 2):
                here = self.cell(x + (px - x) * t / distance, y + (py - y) * t / distance)
                if here is not None:
                    passed.add(here)
        for row, col in passed - hits:
            self.log_odds[row, col] -= MISS
        for row, col in hits:
            self.log_odds[row, col] += HIT
        np.clip(self.log_odds, -LIMIT, LIMIT, out=self.log_odds)

    def add_bump(self, pose: tuple[float, float, float], reach_m: float) -> None:
        """The robot touched a wall walking from ``pose``: the cells ``reach_m`` ahead of it,
        a robot's width wide, are wall."""
        x, y, heading = pose
        c, s = math.cos(heading), math.sin(heading)
        for side in np.arange(-reach_m, reach_m + 1e-9, self.cell_m / 2):
            here = self.cell(x + c * reach_m - s * side, y + s * reach_m + c * side)
            if here is not None:
                self.log_odds[here] = min(self.log_odds[here] + BUMP, LIMIT)

    def forget(self, below: float) -> int:
        """Clear the wall cells with less evidence than ``below`` (log-odds); returns how many
        were cleared. A bump's cells (``BUMP``) outlast a forgetting below ``BUMP``."""
        weak = self.occupied() & (self.log_odds < below)
        self.log_odds[weak] = 0.0
        return int(weak.sum())

    def occupied(self) -> np.ndarray:
        """bool grid: the cells taken for wall."""
        return self.log_odds > OCCUPIED

    def room(self) -> np.ndarray:
        """float grid: metres from each cell's centre to the nearest wall cell's centre or to
        the arena's edge (less ``edge_inset_m``), whichever is nearer."""
        occupied = self.occupied()
        if occupied.any():
            walls = distance_transform_edt(~occupied) * self.cell_m
        else:
            walls = np.full(self.shape, np.inf)
        rows, cols = np.indices(self.shape)
        to_edge = (
            np.minimum.reduce(
                [rows + 0.5, self.shape[0] - rows - 0.5, cols + 0.5, self.shape[1] - cols - 0.5]
            )
            * self.cell_m
            - self.edge_inset_m
        )
        out: np.ndarray = np.minimum(walls, to_edge)
        return out

    def blocked(self, clearance_m: float) -> np.ndarray:
        """bool grid: cells whose centre is nearer than ``clearance_m`` to a wall cell or to the
        arena's edge (where the robot's centre may not go)."""
        out: np.ndarray = self.room() < clearance_m
        return out
