"""The Micro-Rato maze (thesis section 5.2) and the Bioloid's webcam in it: ``sim://maze``.

The world, in metres, origin at the arena's centre, x east, y north (the arena's own figures,
which the robot's navigation knows too, are in ``hal.micro_rato``):

- a 4 x 3 m arena of white walls (0.15 m high, 0.05 m thick) on green carpet, with 2 to 4
  interior wall segments placed by the seed (always leaving a path from the start area to
  the beacon area);
- four two-coloured corner posts just outside the arena's corners, 0.65 m high: white to
  0.25 m, then two 0.2 m bands. A post is named top colour first: ``pink-blue`` (north-east),
  ``blue-pink`` (north-west), ``pink-yellow`` (south-west), ``yellow-pink`` (south-east), so its
  colour order says which corner it marks;
- the beacon near the centre: 0.28 m high, orange above pink (``orange-pink``), in a beacon area
  of radius ``BEACON_AREA_RADIUS``;
- the start area, a circle in one of the corners (chosen by the seed); the robot is put down
  within 0.25 m of its centre, facing any way.

The camera is a webcam (640x480, 60 degrees diagonal) on the Bioloid's head, 0.38 m above the
floor, turned by the head's pan and tilt servos, with the NAO camera's sensor model behind it.

``sim://maze?seed=1&view=tour`` shows the maze from a new random pose every frame (for
detection statistics); ``view=look-around`` stands at the start and pans the head;
``view=start`` stands there looking toward the beacon; the maze
runner (``bioloid.run``) sets ``camera.robot`` itself every frame (``view=external``). Every frame
carries ``MazeTruth``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from hal.geometry import CameraPose
from hal.micro_rato import (
    BEACON,
    BEACON_AREA_RADIUS,
    BEACON_HEIGHT,
    BEACON_RADIUS,
    BEACON_SPREAD,
    CORNER_SIGNS,
    HALF_X,
    HALF_Y,
    POST_BANDS,
    POST_HEIGHT,
    POST_RADIUS,
    START_AREA_RADIUS,
    WALL_HEIGHT,
    WALL_THICKNESS,
    post_places,
    start_place,
)
from hal.robots import RobotState
from hal.robots.bioloid import FOOTPRINT_RADIUS, WEBCAM, camera_pose
from hal.sim.camera import SimCamera, View, parse_light
from hal.sim.illumination import Flicker
from hal.sim.scene import Box, Cylinder, Hall, Lighting, Material, Scene
from hal.uri import CameraUri, check_params
from hal.uri_params import UriParams

ROBOT_RADIUS = FOOTPRINT_RADIUS  # the Bioloid's, for collisions and path checks

_COLOURS = {
    "pink": Material.PINK,
    "blue": Material.POST_BLUE,
    "yellow": Material.POST_YELLOW,
    "orange": Material.BEACON_ORANGE,
}
#: Corner posts: name (top-bottom), corner signs (x, y).
POSTS = tuple(CORNER_SIGNS.items())


@dataclass(frozen=True, slots=True)
class Wall:
    """A wall segment along x or y: its centre line from (x0, y0) to (x1, y1)."""

    x0: float
    y0: float
    x1: float
    y1: float

    def footprint(self) -> tuple[float, float, float, float]:
        """``(x_lo, y_lo, x_hi, y_hi)`` of the wall on the floor, thickness included."""
        h = WALL_THICKNESS / 2
        return (
            min(self.x0, self.x1) - h,
            min(self.y0, self.y1) - h,
            max(self.x0, self.x1) + h,
            max(self.y0, self.y1) + h,
        )

    def box(self) -> Box:
        x_lo, y_lo, x_hi, y_hi = self.footprint()
        return Box((x_lo, y_lo, 0.0), (x_hi, y_hi, WALL_HEIGHT), Material.MAZE_WALL, name="wall")

    def distance(self, x: float, y: float) -> float:
        """From a point to the wall's surface on the floor (0 inside it)."""
        x_lo, y_lo, x_hi, y_hi = self.footprint()
        return math.hypot(max(x_lo - x, 0.0, x - x_hi), max(y_lo - y, 0.0, y - y_hi))


@dataclass(frozen=True)
class Maze:
    """One Micro-Rato arena (see the module docstring)."""

    seed: int
    walls: tuple[Wall, ...]
    beacon: tuple[float, float]
    start: tuple[float, float]
    start_heading: float
    posts: tuple[tuple[str, tuple[float, float]], ...] = field(
        default_factory=lambda: tuple(post_places().items())
    )
    #: Where in the start area the robot is put down (a person places it, not at the area's
    #: exact centre); the centre when not given.
    robot_start: tuple[float, float] | None = None

    @property
    def robot_start_place(self) -> tuple[float, float]:
        return self.robot_start if self.robot_start is not None else self.start

    @property
    def interior_walls(self) -> tuple[Wall, ...]:
        return self.walls[4:]

    def clearance(self, x: float, y: float) -> float:
        """Distance from a point to the nearest wall surface."""
        return min(w.distance(x, y) for w in self.walls)

    def in_beacon_area(self, x: float, y: float) -> bool:
        return math.hypot(x - self.beacon[0], y - self.beacon[1]) <= BEACON_AREA_RADIUS

    def in_start_area(self, x: float, y: float) -> bool:
        return math.hypot(x - self.start[0], y - self.start[1]) <= START_AREA_RADIUS

    def path_exists(self, clearance: float = ROBOT_RADIUS, cell: float = 0.05) -> bool:
        """Whether a robot of radius ``clearance`` can go from the start to the beacon area."""
        nx, ny = int(2 * HALF_X / cell), int(2 * HALF_Y / cell)
        xs = -HALF_X + (np.arange(nx) + 0.5) * cell
        ys = -HALF_Y + (np.arange(ny) + 0.5) * cell
        free = np.array([[self.clearance(x, y) > clearance for y in ys] for x in xs])

        def cell_of(p: tuple[float, float]) -> tuple[int, int]:
            return (
                min(nx - 1, max(0, int((p[0] + HALF_X) / cell))),
                min(ny - 1, max(0, int((p[1] + HALF_Y) / cell))),
            )

        start = cell_of(self.start)
        todo, seen = deque([start]), {start}
        while todo:
            i, j = todo.popleft()
            if self.in_beacon_area(xs[i], ys[j]):
                return True
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                n = (i + di, j + dj)
                if 0 <= n[0] < nx and 0 <= n[1] < ny and n not in seen and free[n]:
                    seen.add(n)
                    todo.append(n)
        return False

    def objects(self) -> list:
        objects: list = [w.box() for w in self.walls]
        for name, (x, y) in self.posts:
            top, bottom = name.split("-")
            objects.append(
                Cylinder(
                    2,
                    (x, y),
                    POST_RADIUS,
                    (0.0, POST_HEIGHT),
                    Material.MAZE_WALL,
                    bands=(
                        (*POST_BANDS[0], _COLOURS[bottom]),
                        (*POST_BANDS[1], _COLOURS[top]),
                    ),
                    name=name,
                )
            )
        half = BEACON_HEIGHT / 2
        objects.append(
            Cylinder(
                2,
                self.beacon,
                BEACON_RADIUS,
                (0.0, BEACON_HEIGHT),
                Material.PINK,
                bands=((half, BEACON_HEIGHT, Material.BEACON_ORANGE),),
                name=BEACON,
            )
        )
        return objects

    def scene(self) -> Scene:
        return Scene(
            hall=Hall(half_x=4.0, half_y=3.5),
            distractors=False,
            spl_markings=False,
            carpet=(HALF_X + 0.4, HALF_Y + 0.4),
            extra=tuple(self.objects()),
            # Evenly lit, as the Micro-Rato detectors and runs were measured; the SPL hall's
            # shade and tints have not been measured in the maze.
            lighting=Lighting(),
        )


def make_maze(seed: int) -> Maze:
    """The arena of ``seed``: interior walls, beacon offset and start corner."""
    rng = np.random.default_rng(seed)
    outer = (
        Wall(-HALF_X, HALF_Y, HALF_X, HALF_Y),
        Wall(-HALF_X, -HALF_Y, HALF_X, -HALF_Y),
        Wall(HALF_X, -HALF_Y, HALF_X, HALF_Y),
        Wall(-HALF_X, -HALF_Y, -HALF_X, HALF_Y),
    )
    spread = BEACON_SPREAD
    beacon = (float(rng.uniform(-spread, spread)), float(rng.uniform(-spread, spread)))
    start = start_place(POSTS[int(rng.integers(4))][0])
    heading = float(rng.uniform(-math.pi, math.pi))
    for _ in range(200):
        walls = list(outer)
        for _ in range(int(rng.integers(2, 5))):
            length = float(rng.uniform(0.6, 1.2))
            horizontal = bool(rng.integers(2))
            cx = float(rng.uniform(-HALF_X + 0.3, HALF_X - 0.3))
            cy = float(rng.uniform(-HALF_Y + 0.3, HALF_Y - 0.3))
            if horizontal:
                wall = Wall(cx - length / 2, cy, cx + length / 2, cy)
            else:
                wall = Wall(cx, cy - length / 2, cx, cy + length / 2)
            walls.append(wall)
        maze = Maze(seed, tuple(walls), beacon, start, heading)
        inner = maze.interior_walls
        if min(w.distance(*beacon) for w in inner) < BEACON_AREA_RADIUS + 0.15:
            continue
        if min(w.distance(*start) for w in inner) < START_AREA_RADIUS + 0.2:
            continue
        if maze.path_exists(ROBOT_RADIUS + 0.05):
            # Put down anywhere within 0.25 m of the start area's centre (its own stream of
            # numbers, so the mazes stay those of earlier versions).
            put = np.random.default_rng((seed, 1))
            r, a = 0.25 * math.sqrt(float(put.uniform())), float(put.uniform(-math.pi, math.pi))
            robot = (start[0] + r * math.cos(a), start[1] + r * math.sin(a))
            return replace(maze, robot_start=robot)
    raise RuntimeError(f"no passable maze for seed {seed}")  # not seen for seeds 0..999


@dataclass(frozen=True, slots=True)
class ObjectTruth:
    """One post or the beacon in a frame: its name, the fraction of its two colour bands in
    view and unoccluded, the midpoint of the two bands in pixels (None when behind the
    camera; it may lie outside the image while part of the object is in it), its ground
    distance from the robot, and the two bands' height in pixels."""

    name: str
    visible_fraction: float
    centre_px: tuple[float, float] | None
    distance_m: float
    height_px: float = 0.0  # of the two bands together, at the object's distance


@dataclass(frozen=True)
class MazeTruth:
    """Ground truth of a maze frame (pixels of the delivered 640x480 image)."""

    robot: RobotState
    posts: tuple[ObjectTruth, ...]
    beacon: ObjectTruth
    material: np.ndarray
    camera_pose: CameraPose
    maze_seed: int

    def post(self, name: str) -> ObjectTruth:
        return next(p for p in self.posts if p.name == name)

    def to_json(self) -> dict:
        def one(o: ObjectTruth) -> dict:
            return {
                "name": o.name,
                "visible_fraction": round(o.visible_fraction, 3),
                "centre_px": None if o.centre_px is None else [round(c, 1) for c in o.centre_px],
                "distance_m": round(o.distance_m, 3),
            }

        r = self.robot
        return {
            "robot": {
                "x": r.x,
                "y": r.y,
                "heading": r.heading,
                "pan": r.head_yaw,
                "tilt": r.head_pitch,
            },
            "posts": [one(p) for p in self.posts],
            "beacon": one(self.beacon),
            "maze_seed": self.maze_seed,
        }


def _object_truth(
    name: str,
    centre_xy: tuple[float, float],
    radius: float,
    bands: tuple[float, float],
    pose: CameraPose,
    depth: np.ndarray,
    robot: RobotState,
) -> ObjectTruth:
    """Sample the object's colour bands on the side facing the camera and test each sample
    against the render's depth: in the image, and nothing nearer in front of it."""
    cam = np.asarray(pose.position)
    towards = cam[:2] - np.asarray(centre_xy)
    towards /= max(np.linalg.norm(towards), 1e-9)
    side = np.array([-towards[1], towards[0]])
    zs = np.linspace(bands[0] + 0.01, bands[1] - 0.01, 12)
    offsets = (-0.5, 0.0, 0.5)
    points = np.array(
        [
            [*(np.asarray(centre_xy) + 0.9 * radius * (towards + k * side)), z]
            for z in zs
            for k in offsets
        ]
    )
    px, along = pose.project(points, WEBCAM)
    h, w = depth.shape
    visible = 0
    for (u, v), a, p in zip(px, along, points, strict=True):
        if a <= 0.05 or not (0 <= u < w and 0 <= v < h):
            continue
        if depth[int(v), int(u)] >= np.linalg.norm(p - cam) - 0.03:
            visible += 1
    mid = np.array([*centre_xy, (bands[0] + bands[1]) / 2])
    centre_px, mid_depth = pose.project(mid, WEBCAM)
    in_front = mid_depth > 0.05
    height_px = WEBCAM.focal_px * (bands[1] - bands[0]) / max(float(mid_depth), 1e-3)
    return ObjectTruth(
        name,
        visible / len(points),
        (float(centre_px[0]), float(centre_px[1])) if in_front else None,
        math.hypot(centre_xy[0] - robot.x, centre_xy[1] - robot.y),
        height_px if in_front else 0.0,
    )


VIEWS = ("tour", "look-around", "start", "external")


class MazeCamera(SimCamera):
    """The Bioloid's webcam in a Micro-Rato maze (see the module docstring)."""

    CAMERAS = ("webcam",)
    CARD = "simulated webcam"
    UPSIDE_DOWN = ()  # a webcam is mounted upright

    def __init__(
        self, maze: Maze, *, view: str = "tour", seed: int = 0, uri: str = "sim://maze", **kw
    ) -> None:
        if view not in VIEWS:
            raise ValueError(f"maze view {view!r}: expected one of {', '.join(VIEWS)}")
        self.maze = maze
        self.view = view
        self.robot = RobotState(*maze.robot_start_place, maze.start_heading)
        self._tour_rng_seed = seed
        super().__init__(
            _MazeScenario(maze), seed=seed, camera="webcam", uri=uri, intrinsics=WEBCAM, **kw
        )

    def state_at(self, index: int) -> RobotState:
        """Where the robot and its head are in frame ``index`` of this view."""
        if self.view == "external":
            return self.robot
        if self.view == "start":
            bx, by = self.maze.beacon
            sx, sy = self.maze.start
            return RobotState(sx, sy, math.atan2(by - sy, bx - sx), head_pitch=0.1)
        if self.view == "look-around":
            pan = math.radians(100.0) * math.sin(2 * math.pi * index / 120.0)
            return RobotState(
                *self.maze.start, self.maze.start_heading, head_yaw=pan, head_pitch=0.05
            )
        rng = np.random.default_rng((self._tour_rng_seed, index))
        while True:
            x = float(rng.uniform(-HALF_X + 0.2, HALF_X - 0.2))
            y = float(rng.uniform(-HALF_Y + 0.2, HALF_Y - 0.2))
            if self.maze.clearance(x, y) > ROBOT_RADIUS and not self.maze.in_beacon_area(x, y):
                break
        heading = float(rng.uniform(-math.pi, math.pi))
        return RobotState(x, y, heading, head_pitch=float(rng.uniform(-0.1, 0.25)))

    def _view(self, index: int) -> View:
        state = self.state_at(index)
        pose = camera_pose(state)
        render = self._renderer.render(pose, None)
        return View(pose, render, 1.0, (0.0, 0.0), state)

    def _truth(self, view: View, settings) -> MazeTruth:
        depth = view.render.depth
        robot = view.state
        posts = tuple(
            _object_truth(
                name, xy, POST_RADIUS, (POST_BANDS[0][0], POST_BANDS[1][1]), view.pose, depth, robot
            )
            for name, xy in self.maze.posts
        )
        beacon = _object_truth(
            BEACON, self.maze.beacon, BEACON_RADIUS, (0.0, BEACON_HEIGHT), view.pose, depth, robot
        )
        return MazeTruth(robot, posts, beacon, view.render.material, view.pose, self.maze.seed)


@dataclass(frozen=True)
class _MazeScenario:
    """What ``SimCamera`` needs of a scenario, for the maze."""

    maze: Maze
    name: str = "maze"
    moving: bool = False

    @property
    def scene(self) -> Scene:
        return self.maze.scene()


URI_PARAMETERS = {
    "seed": "integer: the maze, and the sensor noise",
    "view": "tour, look-around, start or external",
    "light": "dim, normal, bright or a positive number",
    "temperature": "kelvin, 1500..15000",
    "flicker": "0..1",
    "delay": "frames >= 1",
}


def open_maze_camera(uri: CameraUri) -> MazeCamera:
    """Open a ``sim://maze`` URI (see the module docstring)."""
    check_params(uri, URI_PARAMETERS)
    p = UriParams(uri, URI_PARAMETERS)
    seed = p.integer("seed", 0, 0)
    light = p.parsed("light", parse_light, 1.0, lambda v: math.isfinite(v) and v > 0)
    return MazeCamera(
        make_maze(seed),
        view=p.choice("view", VIEWS, "tour"),
        seed=seed,
        uri=uri.text,
        light=light,
        temperature_k=p.number("temperature", 4500.0, lambda v: 1500 <= v <= 15000),
        flicker=Flicker(depth=p.number("flicker", 0.1, lambda v: 0 <= v <= 1)),
        delay=p.integer("delay", 1, 1),
    )
