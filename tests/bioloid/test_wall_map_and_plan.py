"""The wall map (occupancy grid) and the planner on it."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from bioloid.plan import NoPath, plan
from bioloid.wall_map import WallMap

CLEARANCE = 0.12


def wall_feet_of(pose, x0, y0, x1, y1, spacing=0.02):
    """The feet of the wall segment (x0, y0)-(x1, y1) as a robot at ``pose`` sees them, in its
    frame (x ahead, y left). (The tests' walls run along cell middles, x = 0.025 m and so on:
    a wall on a cell boundary falls either side of it by rounding.)"""
    x, y, heading = pose
    n = max(int(math.hypot(x1 - x0, y1 - y0) / spacing), 2)
    points = np.column_stack((np.linspace(x0, x1, n), np.linspace(y0, y1, n)))
    c, s = math.cos(heading), math.sin(heading)
    dx, dy = points[:, 0] - x, points[:, 1] - y
    return np.column_stack((c * dx + s * dy, -s * dx + c * dy))


def test_a_seen_wall_is_mapped_where_it_stands_and_the_floor_before_it_is_free():
    walls = WallMap(2.0, 1.5)
    pose = (-1.0, 0.0, 0.0)
    for _ in range(2):
        walls.add_view(pose, wall_feet_of(pose, 0.025, -0.5, 0.025, 0.5))
    occupied = walls.occupied()
    assert occupied[walls.cell(0.025, 0.0)] and occupied[walls.cell(0.03, 0.4)]
    assert not occupied[walls.cell(-0.5, 0.0)]
    assert walls.log_odds[walls.cell(-0.5, 0.0)] < 0  # seen through: free
    assert occupied.sum() < 30  # the wall, not a smear


def test_a_wall_seen_through_later_fades():
    walls = WallMap(2.0, 1.5)
    walls.add_view((-1.0, 0.0, 0.0), wall_feet_of((-1.0, 0.0, 0.0), 0.025, -0.2, 0.025, 0.2))
    assert walls.occupied()[walls.cell(0.025, 0.0)]
    # Later views see a wall further on, through where the first one was.
    for _ in range(4):
        walls.add_view((-1.0, 0.0, 0.0), wall_feet_of((-1.0, 0.0, 0.0), 1.025, -0.2, 1.025, 0.2))
    assert not walls.occupied()[walls.cell(0.025, 0.0)]
    assert walls.occupied()[walls.cell(1.025, 0.0)]


def test_the_planner_goes_round_a_wall_and_keeps_its_clearance():
    walls = WallMap(2.0, 1.5)
    pose = (-1.5, 0.0, 0.0)
    for _ in range(2):
        walls.add_view(pose, wall_feet_of(pose, 0.025, -1.5, 0.025, 0.8))  # a wall with a gap north
    path = plan(walls, (-1.5, 0.0), (1.5, 0.0), CLEARANCE)
    assert path[-1] == (1.5, 0.0)
    # The path passes the wall through the gap, and no point of it comes near the wall.
    dense = np.array([(-1.5, 0.0), *path])
    crossing = [
        p for a, b in itertools.pairwise(dense) for p in np.linspace(a, b, 50) if abs(p[0]) < 0.03
    ]
    assert crossing and min(p[1] for p in crossing) > 0.8 + CLEARANCE - 0.05
    blocked = walls.blocked(CLEARANCE)
    for a, b in itertools.pairwise(dense[1:]):
        for p in np.linspace(a, b, 50):
            assert not blocked[walls.cell(*p)]


def test_the_planner_says_so_when_the_walls_close_every_way():
    walls = WallMap(2.0, 1.5)
    pose = (-1.5, 0.0, 0.0)
    for _ in range(2):
        walls.add_view(pose, wall_feet_of(pose, 0.025, -1.5, 0.025, 1.5))
    with pytest.raises(NoPath, match="close every way"):
        plan(walls, (-1.5, 0.0), (1.5, 0.0), CLEARANCE)
    with pytest.raises(NoPath, match=r"within 0\.12 m of a wall"):
        plan(walls, (-1.5, 0.0), (0.05, 0.0), CLEARANCE)
    with pytest.raises(NoPath, match="outside the arena"):
        plan(walls, (-1.5, 0.0), (3.0, 0.0), CLEARANCE)


def test_a_bump_marks_the_wall_ahead_and_the_next_plan_avoids_it():
    walls = WallMap(2.0, 1.5)
    straight = plan(walls, (-1.0, 0.0), (1.0, 0.0), CLEARANCE)
    assert len(straight) == 1  # nothing in the way: straight to the goal
    walls.add_bump((-0.2, 0.0, 0.0), reach_m=0.12)
    assert walls.occupied()[walls.cell(-0.08, 0.0)]
    around = plan(walls, (-1.0, 0.0), (1.0, 0.0), CLEARANCE)
    assert len(around) > 1  # it turns to pass the bumped wall: the bump does not repeat there
    for a, b in zip([(-1.0, 0.0), *around], around, strict=False):
        for p in np.linspace(a, b, 50):
            assert math.hypot(p[0] + 0.08, p[1]) > 0.1


def test_bad_arenas_are_refused():
    with pytest.raises(ValueError, match="positive sizes"):
        WallMap(2.0, 1.5, cell_m=0)


def test_a_robot_inside_a_walls_clearance_is_led_out_of_it_not_along_it():
    walls = WallMap(2.0, 1.5)
    pose = (-1.0, 0.0, 0.0)
    for _ in range(2):
        walls.add_view(pose, wall_feet_of(pose, 0.025, -0.6, 0.025, 0.6))
    # Just bumped: 0.1 m from the wall, well inside a 0.25 m clearance.
    path = plan(walls, (-0.075, 0.0), (-1.0, 1.0), 0.25)
    room = walls.room()
    here = room[walls.cell(-0.075, 0.0)]
    dense = np.array([(-0.075, 0.0), *path])
    along = [p for a, b in itertools.pairwise(dense) for p in np.linspace(a, b, 20)]
    rooms = [room[walls.cell(*p)] for p in along]
    # It never comes nearer the wall than it started, and it ends outside the clearance.
    assert min(rooms) >= here - 1e-9
    assert rooms[-1] >= 0.25


def test_a_path_keeps_to_the_middle_of_a_passage_wider_than_its_clearance():
    walls = WallMap(2.0, 1.5)
    for pose, y in (((0.0, 0.0, math.pi / 2), 0.525), ((0.0, 0.0, -math.pi / 2), -0.525)):
        for _ in range(2):
            walls.add_view(pose, wall_feet_of(pose, -1.0, y, 1.0, y))
    path = plan(walls, (-1.5, 0.3), (1.5, -0.3), 0.15)
    dense = np.array([(-1.5, 0.3), *path])
    inside = [
        p for a, b in itertools.pairwise(dense) for p in np.linspace(a, b, 40) if -0.8 < p[0] < 0.8
    ]
    # Half a metre either side: the path stays near the middle, not at 0.15 m from a wall.
    assert inside and max(abs(p[1]) for p in inside) < 0.25


def test_forgetting_clears_walls_seen_once_and_keeps_those_seen_often_and_bumped():
    walls = WallMap(2.0, 1.5)
    pose = (-1.0, 0.0, 0.0)
    walls.add_view(pose, wall_feet_of(pose, 0.025, -0.5, 0.025, 0.5))  # once
    east = (1.8, 0.0, math.pi)  # from the other side: its rays do not cross the first wall
    for _ in range(4):
        walls.add_view(east, wall_feet_of(east, 1.025, -0.5, 1.025, 0.5))  # four times
    walls.add_bump((-1.0, 1.0, 0.0), reach_m=0.12)
    assert walls.occupied()[walls.cell(0.025, 0.0)]
    cleared = walls.forget(below=2.5)
    assert cleared > 0
    occupied = walls.occupied()
    assert not occupied[walls.cell(0.025, 0.0)]
    assert occupied[walls.cell(1.025, 0.0)] and occupied[walls.cell(-0.88, 1.0)]
