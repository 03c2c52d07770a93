"""Facts of the Micro-Rato arena (thesis section 5.2) that more than one package needs.

The robot's navigation knows where the corner posts stand and where the start and beacon areas
may be, and the simulator builds its mazes from the same figures. Metres, in the arena's frame:
origin at its centre, x east, y north.

Interior walls, the beacon's exact place and which corner the start is in change from maze to
maze; they are not facts of the arena but the maze's (the simulator's ``hal.sim.maze``).
"""

from __future__ import annotations

HALF_X, HALF_Y = 2.0, 1.5  # a 4 x 3 m arena of white walls on green carpet
WALL_HEIGHT, WALL_THICKNESS = 0.15, 0.05
POST_RADIUS, POST_HEIGHT = 0.05, 0.65
#: The two colour bands of a corner post, bottom and top, metres above the floor.
POST_BANDS = ((0.25, 0.45), (0.45, 0.65))
BEACON = "orange-pink"  # the beacon's name, top colour first like the posts'
BEACON_RADIUS, BEACON_HEIGHT = 0.06, 0.28
BEACON_AREA_RADIUS = 0.40
#: The beacon stands within this of the arena's centre, in x and in y.
BEACON_SPREAD = 0.2
START_AREA_RADIUS = 0.35
#: The start area's centre is this far in from each of its corner's two walls.
START_INSET = 0.45
#: A corner post stands this far outside the arena's corner, in x and in y.
POST_OUTSET = 0.1

#: Corner posts: name (top colour first, so the order of its colours says which corner it
#: marks) and the signs of the corner's x and y.
CORNER_SIGNS = {
    "pink-blue": (1, 1),  # north-east
    "blue-pink": (-1, 1),  # north-west
    "pink-yellow": (-1, -1),  # south-west
    "yellow-pink": (1, -1),  # south-east
}


def post_place(name: str) -> tuple[float, float]:
    """Where corner post ``name`` stands."""
    sx, sy = _signs(name)
    return sx * (HALF_X + POST_OUTSET), sy * (HALF_Y + POST_OUTSET)


def start_place(name: str) -> tuple[float, float]:
    """The centre of the start area in the corner of post ``name`` (if the start is there)."""
    sx, sy = _signs(name)
    return sx * (HALF_X - START_INSET), sy * (HALF_Y - START_INSET)


def post_places() -> dict[str, tuple[float, float]]:
    """Every corner post's place, by name."""
    return {name: post_place(name) for name in CORNER_SIGNS}


def _signs(name: str) -> tuple[int, int]:
    try:
        return CORNER_SIGNS[name]
    except KeyError:
        raise ValueError(
            f"no corner post {name!r}; the arena has {', '.join(CORNER_SIGNS)}"
        ) from None
