"""Paths on the wall map: A* over its free cells, 8-connected.

``plan`` finds the shortest path for the robot's centre from one arena point to another through
the cells ``WallMap.blocked`` leaves free (walls inflated by the robot's clearance), or says
why there is none: the start or the goal is in a wall's clearance, or the walls seen so far
close every way. The path comes back as arena points, thinned to the cells where it turns.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from bioloid.wall_map import WallMap


class NoPath(Exception):
    """No path: ``reason`` says which way it fails."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


_MOVES = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]


def plan(
    wall_map: WallMap,
    start: tuple[float, float],
    goal: tuple[float, float],
    clearance_m: float,
) -> list[tuple[float, float]]:
    """The shortest free path from ``start`` to ``goal`` (arena metres), as the points where it
    turns, ``goal`` last.

    Raises
    ------
    NoPath
        The start or goal is outside the arena or within ``clearance_m`` of a wall, or no
        free path joins them.
    """
    blocked = wall_map.blocked(clearance_m)
    a, b = wall_map.cell(*start), wall_map.cell(*goal)
    if a is None or b is None:
        raise NoPath(
            f"{'start' if a is None else 'goal'} {start if a is None else goal} is "
            "outside the arena"
        )
    if blocked[b]:
        raise NoPath(f"the goal {goal} is within {clearance_m} m of a wall or the arena's edge")
    # The robot's own cell may be in a wall's clearance (it has just bumped): it may leave it.
    cost = {a: 0.0}
    came: dict[tuple[int, int], tuple[int, int]] = {}
    frontier = [(_distance(a, b), a)]
    while frontier:
        _, here = heapq.heappop(frontier)
        if here == b:
            return _points(wall_map, _walk_back(came, here), goal)
        for dr, dc in _MOVES:
            there = (here[0] + dr, here[1] + dc)
            if not (0 <= there[0] < blocked.shape[0] and 0 <= there[1] < blocked.shape[1]):
                continue
            if blocked[there]:
                continue
            if dr and dc and (blocked[here[0] + dr, here[1]] or blocked[here[0], here[1] + dc]):
                continue  # no corner cutting past a wall
            step = math.sqrt(2.0) if dr and dc else 1.0
            new = cost[here] + step
            if new < cost.get(there, math.inf):
                cost[there] = new
                came[there] = here
                heapq.heappush(frontier, (new + _distance(there, b), there))
    raise NoPath(f"the walls seen so far close every way from {start} to {goal}")


def _distance(a: tuple[int, int], b: tuple[int, int]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def _walk_back(
    came: dict[tuple[int, int], tuple[int, int]], end: tuple[int, int]
) -> list[tuple[int, int]]:
    path = [end]
    while path[-1] in came:
        path.append(came[path[-1]])
    return path[::-1]


def _points(
    wall_map: WallMap, cells: list[tuple[int, int]], goal: tuple[float, float]
) -> list[tuple[float, float]]:
    """The cells where the path changes direction, as arena points, then the goal itself."""
    turns = []
    for before, here, after in zip(cells, cells[1:], cells[2:], strict=False):
        if np.subtract(here, before).tolist() != np.subtract(after, here).tolist():
            turns.append(wall_map.centre(*here))
    return [*turns, goal]
