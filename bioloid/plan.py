"""Paths on the wall map: A* over its free cells, 8-connected.

``plan`` finds the cheapest path for the robot's centre from one arena point to another through
the cells ``WallMap.blocked`` leaves free (walls inflated by the robot's clearance; cells near
a wall cost more), or says why there is none: the goal is in a wall's clearance, or the walls
seen so far close every way. The path comes back as arena points, thinned to the cells where
it turns.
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
    comfort_m: float | None = None,
) -> list[tuple[float, float]]:
    """The cheapest free path from ``start`` to ``goal`` (arena metres), as the points where it
    turns, ``goal`` last.

    A cell nearer a wall than ``comfort_m`` (default: ``clearance_m`` + 0.15 m) costs up to
    twice its length, so a path keeps to the middle of a passage where it can: the map's walls
    are only as good as the robot's pose when it saw them. A robot that starts within the
    clearance (it has just bumped, or a wall was newly seen beside it) may leave it by moves
    that do not bring it nearer a wall.

    Raises
    ------
    NoPath
        The start or goal is outside the arena, the goal is within ``clearance_m`` of a wall,
        or no free path joins them.
    """
    room = wall_map.room()
    blocked = room < clearance_m
    comfort = clearance_m + 0.15 if comfort_m is None else comfort_m
    extra = np.clip((comfort - room) / max(comfort - clearance_m, 1e-9), 0.0, 1.0)
    a, b = wall_map.cell(*start), wall_map.cell(*goal)
    if a is None or b is None:
        raise NoPath(
            f"{'start' if a is None else 'goal'} {start if a is None else goal} is "
            "outside the arena"
        )
    if blocked[b]:
        raise NoPath(f"the goal {goal} is within {clearance_m} m of a wall or the arena's edge")
    rows, cols = blocked.shape
    cost = {a: 0.0}
    came: dict[tuple[int, int], tuple[int, int]] = {}
    frontier = [(_distance(a, b), a)]
    done: set[tuple[int, int]] = set()
    while frontier:
        _, here = heapq.heappop(frontier)
        if here == b:
            return _points(wall_map, _walk_back(came, here), goal)
        if here in done:
            continue
        done.add(here)
        for dr, dc in _MOVES:
            there = (here[0] + dr, here[1] + dc)
            if not (0 <= there[0] < rows and 0 <= there[1] < cols):
                continue
            if blocked[there] and not (blocked[here] and 0 < room[here] <= room[there]):
                continue  # into a wall's clearance only to climb out of it
            if dr and dc and (blocked[here[0] + dr, here[1]] or blocked[here[0], here[1] + dc]):
                if not blocked[here]:
                    continue  # no corner cutting past a wall
            step = (math.sqrt(2.0) if dr and dc else 1.0) * (1.0 + extra[there])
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
