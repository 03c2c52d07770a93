"""The map-driven maze behaviour against a body whose truth the test keeps.

The robot here is blind (its detections show nothing) and the test moves it exactly as it
commands, unless a wall holds it, which it then feels: what is left to test is what it does
with a bump.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bioloid.behaviour import BACK_OFF_STEPS, MazeBehaviour
from bioloid.detect import MazeDetections, WallPoints
from bioloid.localise import Localiser
from hal.micro_rato import post_places
from hal.robots.bioloid import WEBCAM
from hal.sim.maze import Maze, Wall, make_maze

BLOCKED_NEARER_M = 0.10  # as the simulated body: a wall stops it this near


def nothing_seen() -> MazeDetections:
    return MazeDetections((), None, WallPoints(np.empty((0, 2)), np.empty((0, 2))), {})


def blind_walk(behaviour: MazeBehaviour, maze: Maze, pose, steps: int):
    """Run ``steps`` decisions; returns the true poses of the steps a wall held the body and
    the true track."""
    x, y, heading = pose
    bumps, track = [], []
    bumped = False
    for _ in range(steps):
        command, _, _ = behaviour.decide(nothing_seen(), 0.0, 0.0, bumped)
        forward, turn = command.metres_per_step(), command.radians_per_step()
        middle = heading + turn / 2
        nx, ny = x + forward * math.cos(middle), y + forward * math.sin(middle)
        bumped = maze.clearance(nx, ny) < BLOCKED_NEARER_M
        if bumped:
            bumps.append((x, y))
        else:
            x, y = nx, ny
        heading += turn
        track.append((x, y))
    return bumps, track


def test_a_bump_makes_the_robot_back_off_mark_the_wall_and_never_bump_there_again():
    # A wall across the way to the beacon that the robot never sees: it finds it by walking
    # into it.
    outer = make_maze(1).walls[:4]
    maze = Maze(0, (*outer, Wall(-0.4, -0.5, -0.4, 0.5)), (0.3, 0.0), (-1.55, 0.0), 0.0)
    behaviour = MazeBehaviour(WEBCAM)
    start = (-1.2, 0.1, 0.0)
    behaviour.localiser = Localiser(post_places(), start, (0.01, 0.01, 0.01))
    behaviour.home_post = "pink-yellow"
    behaviour.beacon_at = maze.beacon
    behaviour.phase = "go"
    bumps, track = blind_walk(behaviour, maze, start, 160)
    assert bumps, "the robot walked into the wall it could not see"
    # After a bump it steps back, the wall goes into the map, and no later bump is where an
    # earlier one was.
    first = behaviour.log.index(next(line for line in behaviour.log if "bumped" in line))
    assert behaviour.log[first].endswith("backing off")
    assert behaviour.walls.occupied()[behaviour.walls.cell(-0.42, 0.12)]
    for i, here in enumerate(bumps):
        for earlier in bumps[:i]:
            assert math.dist(here, earlier) > 0.1, bumps
    assert len(bumps) <= 5
    # And it went round the wall: past it, on the beacon's side.
    assert max(x for x, _ in track) > -0.2


def test_backing_off_after_a_bump_walks_backwards_for_a_few_steps():
    behaviour = MazeBehaviour(WEBCAM)
    behaviour.localiser = Localiser(post_places(), (0.0, 0.0, 0.0), (0.01, 0.01, 0.01))
    behaviour.home_post, behaviour.beacon_at, behaviour.phase = "pink-blue", (0.3, 0.0), "go"
    command, _, _ = behaviour.decide(nothing_seen(), 0.0, 0.0)
    assert command.forward > 0
    commands = [behaviour.decide(nothing_seen(), 0.0, 0.0, i == 0)[0] for i in range(4)]
    assert [c.forward < 0 for c in commands[:BACK_OFF_STEPS]] == [True] * BACK_OFF_STEPS
    assert behaviour.phase == "go" and commands[BACK_OFF_STEPS].forward >= 0
    assert behaviour.bumps_felt == 1


def test_a_felt_load_while_standing_or_turning_is_not_a_bump():
    behaviour = MazeBehaviour(WEBCAM)
    behaviour.localiser = Localiser(post_places(), (0.0, 0.0, 0.0), (0.01, 0.01, 0.01))
    behaviour.home_post, behaviour.beacon_at, behaviour.phase = "pink-blue", (0.0, 1.0), "go"
    command, _, _ = behaviour.decide(nothing_seen(), 0.0, 0.0)
    assert command.forward == 0  # the beacon is to the left: it turns first
    behaviour.decide(nothing_seen(), 0.0, 0.0, True)
    assert behaviour.bumps_felt == 0 and not behaviour.walls.occupied().any()


@pytest.mark.parametrize(
    ("seed", "how"),
    [(2, "seen near"), (5, "from the far posts")],  # maze 5: the start's post is behind it
)
def test_the_first_look_around_gives_the_pose(seed, how):
    from bioloid.simulated_run import run_maze

    result = run_maze(seed, max_steps=12)
    assert any(f"({how})" in line for line in result.believed), result.believed
    assert not any("turning round" in line for line in result.believed)
    believed = [r for r in result.track if r.pose is not None]
    assert believed and believed[0].step <= 6  # within one look-around: five head angles
    for record in believed:
        assert record.true_pose is not None
        assert math.dist(record.pose[:2], record.true_pose[:2]) < 0.2
        error = abs(math.remainder(record.pose[2] - record.true_pose[2], 2 * math.pi))
        assert error < math.radians(12)
        assert np.asarray(record.covariance).shape == (3, 3)
