"""The simulated world: an SPL 2011 field in a hall, its objects and their materials.

Goals have nets: a white mesh (5 cm squares of 3 mm string) over the back, sides and top, on a
green base frame, seen through as a real net is (``Net``: drawn over whatever lies behind it,
the ball included, in proportion to the string's share of each pixel).

Dimensions follow the 2010-2011 SPL rules: a 6 x 4 m field of
50 mm white lines on green carpet with a 0.7 m border, a centre circle of 1250 mm outer
diameter, 600 x 2200 mm penalty areas, penalty marks 1.8 m from the goal lines, a yellow and a
sky-blue goal of 100 mm posts and crossbar 800 mm high with 1400 mm between the posts, a 65 mm
orange ball and white robots with red or blue team markers. Around the carpet a concrete floor
and the walls of a hall, with posters and boxes of distracting colours (orange, blue, yellow,
red): the things a ball or goal detector must learn to reject.

Materials carry linear-RGB reflectances under the sensor's own channel responses; the
illuminant's colour and intensity are applied by the sensor model, so a render does not depend
on the lighting and can be cached.

A hall's light is not one colour (``Lighting``): the lamps overhead are cooler than the light
bounced off its walls and floor, so floor the lamps do not reach (a robot's shadow, the ball's
contact shadow on its white tee) is yellowish once the camera is white-balanced on the lit
carpet; and line paint, glossier than carpet, mirrors the hall's cool upper walls and windows
where it is seen at a grazing angle, so a far line turns bluish.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from hal.sim import raycast
from hal.spl import BALL_RADIUS_M, GOAL_HEIGHT_M, GOAL_INNER_WIDTH_M, GOAL_POST_DIAMETER_M


class Material(enum.IntEnum):
    """What a pixel shows. Stored per pixel in the ground truth's ``material`` map."""

    CEILING = 0
    LAMP = 1
    WALL = 2
    FLOOR = 3
    CARPET = 4
    LINE = 5
    BALL = 6
    YELLOW_GOAL = 7
    SKY_BLUE_GOAL = 8
    ROBOT = 9
    ROBOT_JOINT = 10
    RED_MARKER = 11
    BLUE_MARKER = 12
    ORANGE_DISTRACTOR = 13
    BLUE_DISTRACTOR = 14
    YELLOW_DISTRACTOR = 15
    RED_DISTRACTOR = 16
    WOOD = 17
    WHITE_CARD = 18
    MAZE_WALL = 19
    PINK = 20
    POST_BLUE = 21
    POST_YELLOW = 22
    BEACON_ORANGE = 23
    NET = 24
    GOAL_BASE = 25
    ROBOT_RED = 26
    RED_HOOP = 27
    TEE = 28
    JEANS = 29
    SHIRT = 30
    SKIN = 31
    CABLE_RED = 32
    BOARD = 33
    LAPTOP = 34
    LAPTOP_CASE = 35


#: Linear reflectance per material (for LAMP: emitted radiance relative to the illuminance).
ALBEDO = np.zeros((len(Material), 3), dtype=np.float32)
ALBEDO[Material.CEILING] = (0.30, 0.30, 0.30)
ALBEDO[Material.LAMP] = (6.0, 6.0, 6.0)
ALBEDO[Material.WALL] = (0.52, 0.48, 0.40)
ALBEDO[Material.FLOOR] = (0.20, 0.19, 0.18)
ALBEDO[Material.CARPET] = (0.045, 0.20, 0.055)
ALBEDO[Material.LINE] = (0.80, 0.80, 0.78)
ALBEDO[Material.BALL] = (0.85, 0.17, 0.025)
ALBEDO[Material.YELLOW_GOAL] = (0.80, 0.62, 0.045)
ALBEDO[Material.SKY_BLUE_GOAL] = (0.05, 0.33, 0.72)
ALBEDO[Material.ROBOT] = (0.72, 0.72, 0.72)
ALBEDO[Material.ROBOT_JOINT] = (0.25, 0.25, 0.27)
ALBEDO[Material.RED_MARKER] = (0.62, 0.05, 0.05)
ALBEDO[Material.BLUE_MARKER] = (0.03, 0.06, 0.45)
ALBEDO[Material.ORANGE_DISTRACTOR] = (0.80, 0.24, 0.03)
ALBEDO[Material.BLUE_DISTRACTOR] = (0.05, 0.16, 0.60)
ALBEDO[Material.YELLOW_DISTRACTOR] = (0.75, 0.60, 0.08)
ALBEDO[Material.RED_DISTRACTOR] = (0.55, 0.06, 0.08)
ALBEDO[Material.WOOD] = (0.42, 0.26, 0.12)
ALBEDO[Material.WHITE_CARD] = (0.80, 0.80, 0.80)  # a sheet of matt white card, spectrally flat
# Micro-Rato (hal.sim.maze): white walls, and the posts' and beacon's paints.
ALBEDO[Material.MAZE_WALL] = (0.78, 0.78, 0.76)
ALBEDO[Material.PINK] = (0.80, 0.16, 0.42)
ALBEDO[Material.POST_BLUE] = (0.04, 0.20, 0.62)
ALBEDO[Material.POST_YELLOW] = (0.78, 0.62, 0.05)
ALBEDO[Material.BEACON_ORANGE] = (0.85, 0.22, 0.03)
# Distractors of real SPL fields: a goal's white net on a green-painted base frame, the dark red
# parts of a red NAO's shell, and a red plastic hoop lying on the carpet.
ALBEDO[Material.NET] = (0.75, 0.75, 0.72)
ALBEDO[Material.GOAL_BASE] = (0.05, 0.21, 0.06)
ALBEDO[Material.ROBOT_RED] = (0.30, 0.035, 0.04)
ALBEDO[Material.RED_HOOP] = (0.70, 0.08, 0.04)
ALBEDO[Material.TEE] = (0.80, 0.80, 0.78)  # the white plastic ring a still ball sits on
# A competition's crowd (``crowd_objects``): people's jeans (navy: through a teal cast, the
# sky-blue posts' colour), dark shirts, skin (the ball's hue, less saturated) and red cables.
ALBEDO[Material.JEANS] = (0.05, 0.08, 0.16)
ALBEDO[Material.SHIRT] = (0.035, 0.035, 0.04)
ALBEDO[Material.SKIN] = (0.55, 0.30, 0.20)
ALBEDO[Material.CABLE_RED] = (0.42, 0.04, 0.04)
# Advertising boards around a competition's field (``board_objects``): white printed panels.
ALBEDO[Material.BOARD] = (0.78, 0.78, 0.76)
# A team's laptop left open on the carpet (``laptop_objects``): a dark screen in a silver case.
ALBEDO[Material.LAPTOP] = (0.03, 0.035, 0.05)
ALBEDO[Material.LAPTOP_CASE] = (0.55, 0.55, 0.55)

#: Materials that lie on the ground plane, and the ball's tee: they receive the ball's shadow.
#: Halls ``sim://spl?hall=NAME`` shows: materials whose reflectance differs from ``ALBEDO``.
#: ``curtains`` is the hall of real frames of RoboCup 2009: dark curtains and stands around the
#: field and a dark floor, which a teal cast (``tint=teal``) paints near the carpet's own hue,
#: greyer; a field class spanning the carpet's hue alone holds them too. How much greyer is
#: the real frames': above their carpet's far edge the hall's saturation was 0.53 of the
#: carpet's (median 77-85 against 150-157, its 90th percentile below the carpet's 10th) and
#: its hue 35 degrees bluer, so that the field class the page's steps made held 0.2-0.8 % of
#: it; the curtains' paint through the cast sits at 0.63 of the carpet's saturation and 24
#: degrees bluer, and that class holds 0-0.2 % of them (4.7-13 % when they were as
#: saturated as 0.8 of the carpet).
HALLS: dict[str, dict[Material, tuple[float, float, float]]] = {
    "plain": {},
    "curtains": {
        Material.WALL: (0.32, 0.28, 0.14),
        Material.CEILING: (0.10, 0.12, 0.08),
        Material.FLOOR: (0.12, 0.14, 0.09),
    },
}


def hall_albedo(hall: str) -> np.ndarray:
    """``ALBEDO`` with the materials of hall ``hall`` (``HALLS``) changed."""
    albedo = ALBEDO.copy()
    for material, rgb in HALLS[hall].items():
        albedo[material] = rgb
    return albedo


GROUND_MATERIALS = (Material.FLOOR, Material.CARPET, Material.LINE, Material.TEE)


@dataclass(frozen=True, slots=True)
class SplField:
    """SPL 2011 field dimensions in metres (line centres unless said otherwise)."""

    length: float = 6.0
    width: float = 4.0
    line_width: float = 0.05
    border: float = 0.7
    centre_circle_outer_diameter: float = 1.25
    penalty_depth: float = 0.6
    penalty_width: float = 2.2
    penalty_mark_distance: float = 1.8
    mark_size: float = 0.1
    post_diameter: float = GOAL_POST_DIAMETER_M
    goal_height: float = GOAL_HEIGHT_M
    goal_inner_width: float = GOAL_INNER_WIDTH_M
    goal_depth: float = 0.5
    ball_diameter: float = 2 * BALL_RADIUS_M

    @property
    def half_length(self) -> float:
        return self.length / 2.0

    @property
    def half_width(self) -> float:
        return self.width / 2.0

    @property
    def ball_radius(self) -> float:
        return self.ball_diameter / 2.0

    @property
    def post_radius(self) -> float:
        return self.post_diameter / 2.0

    @property
    def post_offset_y(self) -> float:
        """|y| of each post's axis: half the inner width plus a post radius."""
        return self.goal_inner_width / 2.0 + self.post_radius

    @property
    def goal_line_to_post_axis(self) -> float:
        """The posts stand just behind the goal line."""
        return self.line_width / 2.0 + self.post_radius

    @property
    def carpet_half_extent(self) -> tuple[float, float]:
        return self.half_length + self.border, self.half_width + self.border

    def line_segments(self) -> np.ndarray:
        """Straight line centre segments ``(x0, y0, x1, y1)``, each parallel to an axis."""
        hl, hw = self.half_length, self.half_width
        px = hl - self.penalty_depth
        pw = self.penalty_width / 2.0
        mx = hl - self.penalty_mark_distance
        m = self.mark_size / 2.0
        segments = [
            (-hl, -hw, hl, -hw),
            (-hl, hw, hl, hw),
            (-hl, -hw, -hl, hw),
            (hl, -hw, hl, hw),
            (0.0, -hw, 0.0, hw),
            (-m, 0.0, m, 0.0),  # centre mark (crosses the centre line)
        ]
        for s in (-1.0, 1.0):
            segments += [
                (s * px, -pw, s * px, pw),
                (min(s * px, s * hl), -pw, max(s * px, s * hl), -pw),
                (min(s * px, s * hl), pw, max(s * px, s * hl), pw),
                (s * mx - m, 0.0, s * mx + m, 0.0),
                (s * mx, -m, s * mx, m),
            ]
        return np.array(segments, dtype=np.float32)

    @property
    def centre_circle_radius(self) -> float:
        """Radius of the centre circle's line centre."""
        return self.centre_circle_outer_diameter / 2.0 - self.line_width / 2.0


# --- objects -----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Cylinder:
    """A capless cylinder parallel to ``axis``; ``bands`` recolour slices along the axis."""

    axis: int
    centre: tuple[float, float]
    radius: float
    extent: tuple[float, float]
    material: Material
    bands: tuple[tuple[float, float, Material], ...] = ()
    name: str = ""

    def intersect(self, o: np.ndarray, d: np.ndarray):
        t, n = raycast.intersect_cylinder(o, d, self.axis, self.centre, self.radius, self.extent)
        return t, n

    def material_at(self, points: np.ndarray) -> np.ndarray:
        mat = np.full(points.shape[:-1], self.material, dtype=np.uint8)
        along = points[..., self.axis]
        for lo, hi, band_material in self.bands:
            mat[(along >= lo) & (along < hi)] = band_material
        return mat

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.empty(3)
        hi = np.empty(3)
        others = [i for i in range(3) if i != self.axis]
        for k, i in enumerate(others):
            lo[i], hi[i] = self.centre[k] - self.radius, self.centre[k] + self.radius
        lo[self.axis], hi[self.axis] = self.extent
        return lo, hi


@dataclass(frozen=True, slots=True)
class Sphere:
    centre: tuple[float, float, float]
    radius: float
    material: Material
    name: str = ""

    def intersect(self, o: np.ndarray, d: np.ndarray):
        return raycast.intersect_sphere(o, d, np.asarray(self.centre), self.radius)

    def material_at(self, points: np.ndarray) -> np.ndarray:
        return np.full(points.shape[:-1], self.material, dtype=np.uint8)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        c = np.asarray(self.centre)
        return c - self.radius, c + self.radius


@dataclass(frozen=True, slots=True)
class Box:
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    material: Material
    name: str = ""

    def intersect(self, o: np.ndarray, d: np.ndarray):
        return raycast.intersect_box(o, d, np.asarray(self.lo), np.asarray(self.hi))

    def material_at(self, points: np.ndarray) -> np.ndarray:
        return np.full(points.shape[:-1], self.material, dtype=np.uint8)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.lo, dtype=float), np.asarray(self.hi, dtype=float)


SceneObject = Cylinder | Sphere | Box


@dataclass(frozen=True, slots=True)
class RobotPlacement:
    """A standing robot on the field: position of its feet, team marker colour."""

    x: float
    y: float
    team: str  # "red" or "blue"


def hoop_objects(centre: tuple[float, float], radius: float = 0.4) -> list[SceneObject]:
    """A red plastic hoop lying on the floor, as a ring of touching spheres (no torus in the
    ray caster): a thin red-orange ellipse in the image, the round shape a ball rule fears."""
    tube = 0.015
    count = max(12, round(2 * np.pi * radius / (1.6 * tube)))
    return [
        Sphere(
            (centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a), tube),
            tube,
            Material.RED_HOOP,
            name="red-hoop",
        )
        for a in np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    ]


#: The tee: a ring a little wider than the ball, which shows as a white rim around its base.
TEE_RADIUS = 0.036
TEE_HEIGHT = 0.012


def tee_objects(ball: tuple[float, float]) -> list[SceneObject]:
    """The white tee under a ball lying still at ``ball`` (a kick-off's or a test's)."""
    return [Cylinder(2, ball, TEE_RADIUS, (0.0, TEE_HEIGHT), Material.TEE, name="tee")]


def feet_objects(x: float, y: float, material: Material, name: str) -> list[SceneObject]:
    """The two foot shells of a NAO standing at ``(x, y)`` facing +x (axis-aligned boxes of a
    foot's size: 16 x 9 x 4.5 cm, toes 11 cm ahead of the ankles)."""
    return [
        Box(
            (x - 0.05, y + side * 0.055 - 0.045, 0.0),
            (x + 0.11, y + side * 0.055 + 0.045, 0.045),
            material,
            name=name,
        )
        for side in (1.0, -1.0)
    ]


def robot_objects(robot: RobotPlacement) -> list[SceneObject]:
    """A NAO as primitives: white legs and torso (57 cm tall), grey joints, a team band."""
    marker = Material.RED_MARKER if robot.team == "red" else Material.BLUE_MARKER
    body = Cylinder(
        2,
        (robot.x, robot.y),
        0.10,
        (0.0, 0.46),
        Material.ROBOT,
        bands=(
            (0.0, 0.03, Material.ROBOT_JOINT),
            (0.17, 0.2, Material.ROBOT_JOINT),
            (0.26, 0.33, marker),
        ),
        name=f"robot-{robot.team}",
    )
    head = Sphere((robot.x, robot.y, 0.50), 0.07, Material.ROBOT, name=f"robot-{robot.team}")
    return [body, head]


@dataclass(frozen=True, slots=True)
class Net:
    """A flat rectangle of net: the plane ``axis = at``, spanning ``lo`` to ``hi`` along the two
    other axes (in axis order); square mesh of ``period`` with strings ``string`` thick (m)."""

    axis: int
    at: float
    lo: tuple[float, float]
    hi: tuple[float, float]
    period: float = 0.05
    string: float = 0.003
    material: Material = Material.NET

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.empty(3), np.empty(3)
        others = [i for i in range(3) if i != self.axis]
        lo[self.axis] = hi[self.axis] = self.at
        for k, i in enumerate(others):
            lo[i], hi[i] = self.lo[k], self.hi[k]
        return lo, hi

    def cover(self, o: np.ndarray, d: np.ndarray, focal_px: float) -> tuple[np.ndarray, np.ndarray]:
        """Distance along each ray ``d`` (..., 3) to the net and the share of the pixel the
        strings cover there (0 where the ray misses it).

        A pixel's footprint on the net is ``t / focal_px`` across; a string covers the share
        of it that the string's width overlaps, so a far net fades to an even veil instead of
        aliasing into stripes.
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self.at - o[self.axis]) / d[..., self.axis]
        others = [i for i in range(3) if i != self.axis]
        inside = t > 1e-6
        hit = o + np.where(inside, t, 0.0)[..., None] * d
        alpha_miss = np.ones(t.shape, dtype=np.float32)
        footprint = np.maximum(np.abs(np.where(inside, t, 0.0)) / focal_px, 1e-4)
        # Obliquity stretches the footprint along the plane.
        footprint = footprint / np.maximum(np.abs(d[..., self.axis]), 0.2)
        for k, i in enumerate(others):
            inside &= (hit[..., i] >= self.lo[k]) & (hit[..., i] <= self.hi[k])
            phase = hit[..., i] / self.period
            gap = np.abs(phase - np.round(phase)) * self.period  # to the nearest string's axis
            overlap = np.clip((self.string / 2 + footprint / 2 - gap) / footprint, 0.0, 1.0)
            alpha_miss *= 1.0 - np.minimum(overlap, self.string / footprint)
        alpha = np.where(inside, 1.0 - alpha_miss, 0.0).astype(np.float32)
        return np.where(inside, t, np.inf).astype(np.float32), alpha


def goal_nets(spl: SplField) -> list[Net]:
    """Each goal's net: back, two sides and top, between the posts' axes and ``goal_depth``
    behind them."""
    nets = []
    h, w = spl.goal_height, spl.post_offset_y
    for side in (1.0, -1.0):
        front = side * (spl.half_length + spl.goal_line_to_post_axis)
        back = side * (spl.half_length + spl.goal_line_to_post_axis + spl.goal_depth)
        x0, x1 = min(front, back), max(front, back)
        nets += [
            Net(0, back, (-w, 0.0), (w, h)),
            Net(1, w, (x0, 0.0), (x1, h)),
            Net(1, -w, (x0, 0.0), (x1, h)),
            Net(2, h, (x0, -w), (x1, w)),
        ]
    return nets


def goal_objects(spl: SplField) -> list[SceneObject]:
    objects: list[SceneObject] = []
    h = spl.goal_height
    for side, material, name in (
        (1.0, Material.YELLOW_GOAL, "yellow"),
        (-1.0, Material.SKY_BLUE_GOAL, "sky-blue"),
    ):
        x = side * (spl.half_length + spl.goal_line_to_post_axis)
        back = side * (spl.half_length + spl.goal_line_to_post_axis + spl.goal_depth)
        x0, x1 = min(x, back), max(x, back)
        w, board, t = spl.post_offset_y, 0.08, 0.02
        # The net's base frame on the floor: a low green board along the back and both sides.
        objects += [
            Box(
                (min(back, back + side * t), -w, 0.0),
                (max(back, back + side * t), w, board),
                Material.GOAL_BASE,
                name=f"{name}-base",
            ),
            Box((x0, w - t, 0.0), (x1, w, board), Material.GOAL_BASE, name=f"{name}-base"),
            Box((x0, -w, 0.0), (x1, -w + t, board), Material.GOAL_BASE, name=f"{name}-base"),
        ]
        for y in (spl.post_offset_y, -spl.post_offset_y):
            objects.append(
                Cylinder(
                    2,
                    (x, y),
                    spl.post_radius,
                    (0.0, h + spl.post_radius),
                    material,
                    name=f"{name}-post",
                )
            )
        objects.append(
            Cylinder(
                1,
                (x, h),
                spl.post_radius,
                (-spl.post_offset_y, spl.post_offset_y),
                material,
                name=f"{name}-crossbar",
            )
        )
    return objects


def goal_posts(spl: SplField) -> list[tuple[str, str, float, float]]:
    """Each post as ``(goal colour, side, x, y)``; side is "left" or "right" seen from the
    field's centre looking at that goal."""
    posts = []
    for side, colour in ((1.0, "yellow"), (-1.0, "sky-blue")):
        x = side * (spl.half_length + spl.goal_line_to_post_axis)
        for y in (spl.post_offset_y, -spl.post_offset_y):
            left = (y > 0) == (side > 0)
            posts.append((colour, "left" if left else "right", x, y))
    return posts


@dataclass(frozen=True, slots=True)
class Lighting:
    """How the hall's light falls, relative to the illuminant's colour (the sensor's business).

    Attributes
    ----------
    ambient_tint : tuple of float
        Colour of the bounced (ambient) light relative to the illuminant; the lamps' direct
        light takes the complement, so a lit horizontal surface sees the illuminant itself.
    shadows : bool
        Objects (and the robot carrying the camera) shadow the floor from the lamps.
    line_gloss : float
        Share of the light line paint mirrors at a fully grazing angle, scaled down toward
        the vertical as ``(1 - cos)^sheen_exponent`` (Schlick's Fresnel term has 5; a rough
        paint's sheen rises later, only where it is seen very flat: far away).
    sheen_exponent : float
        How sharply the sheen rises toward grazing angles (see ``line_gloss``).
    sheen : tuple of float
        Radiance of what the paint mirrors at a grazing angle, relative to the illuminance.
    """

    ambient_tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    shadows: bool = False
    line_gloss: float = 0.0
    sheen_exponent: float = 5.0
    sheen: tuple[float, float, float] = (1.0, 1.0, 1.0)


#: An SPL hall: warm bounced light, cool lamps, glossy paint seen very flat bluish. Fitted to
#: the real NAO V3 frames' figures through the ``nao-v3`` sensor: white lines of hue 43-92 and
#: saturation 11-38 (of 255) near the robot, yellower in shade; lines 4 m and more away bluish.
SPL_HALL = Lighting(
    ambient_tint=(1.12, 1.0, 0.78),
    shadows=True,
    line_gloss=0.7,
    sheen_exponent=20.0,
    sheen=(0.2, 1.1, 3.2),
)


@dataclass(frozen=True, slots=True)
class Poster:
    """A coloured rectangle on a wall: wall index (0 +x, 1 -x, 2 +y, 3 -y), span along the
    wall, height range."""

    wall: int
    along: tuple[float, float]
    height: tuple[float, float]
    material: Material


@dataclass(frozen=True, slots=True)
class Hall:
    """The room around the carpet."""

    half_x: float = 5.2
    half_y: float = 4.2
    height: float = 3.2
    lamp_spacing: float = 1.6
    lamp_size: float = 0.5
    posters: tuple[Poster, ...] = (
        Poster(2, (-3.6, -2.4), (0.3, 1.5), Material.ORANGE_DISTRACTOR),
        Poster(2, (0.5, 2.3), (0.6, 1.6), Material.BLUE_DISTRACTOR),
        Poster(2, (2.8, 4.0), (0.0, 2.1), Material.WOOD),
        Poster(3, (-1.5, 0.2), (0.4, 1.4), Material.YELLOW_DISTRACTOR),
        Poster(3, (2.0, 3.4), (0.5, 1.3), Material.RED_DISTRACTOR),
        Poster(0, (-2.5, -1.3), (0.5, 1.7), Material.BLUE_DISTRACTOR),
        Poster(0, (1.4, 2.6), (0.2, 1.0), Material.ORANGE_DISTRACTOR),
        Poster(1, (-0.6, 0.6), (0.0, 2.1), Material.WOOD),
        Poster(1, (1.8, 3.0), (0.7, 1.5), Material.YELLOW_DISTRACTOR),
    )


def distractor_objects(spl: SplField) -> list[SceneObject]:
    """Things on the floor just off the carpet: a ball-coloured box, a blue bag, a wooden bench."""
    cx, cy = spl.carpet_half_extent
    return [
        Box(
            (-1.2, cy + 0.3, 0.0),
            (-0.8, cy + 0.6, 0.35),
            Material.ORANGE_DISTRACTOR,
            name="orange-box",
        ),
        Box(
            (1.6, -cy - 0.7, 0.0), (2.0, -cy - 0.35, 0.3), Material.BLUE_DISTRACTOR, name="blue-bag"
        ),
        Box((cx + 0.4, -1.5, 0.0), (cx + 0.8, 1.0, 0.45), Material.WOOD, name="bench"),
        Box(
            (-cx - 0.9, 0.8, 0.0),
            (-cx - 0.5, 1.2, 0.06),
            Material.ORANGE_DISTRACTOR,
            name="orange-mat",
        ),
    ]


def person_objects(x: float, y: float) -> list[SceneObject]:
    """A person standing at ``(x, y)``: jeans legs (two tall narrow columns standing on the
    floor, as a post does), a dark shirt, bare hands at hip height and a head."""
    legs = [
        Cylinder(2, (x, y + side * 0.1), 0.07, (0.0, 0.86), Material.JEANS, name="person")
        for side in (1.0, -1.0)
    ]
    torso = Box((x - 0.12, y - 0.2, 0.86), (x + 0.12, y + 0.2, 1.48), Material.SHIRT, name="person")
    skin = [
        Sphere((x + 0.05, y + side * 0.25, 0.80), 0.045, Material.SKIN, name="hand")
        for side in (1.0, -1.0)
    ]
    skin.append(Sphere((x, y, 1.60), 0.1, Material.SKIN, name="head"))
    return [*legs, torso, *skin]


def red_nao_objects(x: float, y: float, knees: bool = False) -> list[SceneObject]:
    """A red-team NAO as real ones look: beside the team band, round red pads on its shoulders
    and its head's red ear covers, the ball's size; with ``knees``, pads of the band's red on
    the outsides of its knees too. Through a teal cast the band's red lies 25-50 degrees of hue
    to the red side of the ball, as the red of real robots' knees and shoulders did, inside the
    class a click on a real ball proposes (it reaches that far for the ball's shaded half):
    against the white shell and the carpet, such parts were most of the false balls on real
    frames of RoboCup 2009."""
    pads = [
        Sphere((x, y + side * 0.11, 0.40), 0.035, Material.ROBOT_RED, name="red-pad")
        for side in (1.0, -1.0)
    ]
    pads += [
        Sphere((x, y + side * 0.07, 0.50), 0.025, Material.ROBOT_RED, name="red-pad")
        for side in (1.0, -1.0)
    ]
    if knees:  # on the outsides of its knees, seen against the carpet beside it
        pads += [
            Sphere((x, y + side * 0.11, 0.17), 0.03, Material.RED_MARKER, name="red-pad")
            for side in (1.0, -1.0)
        ]
    return [*robot_objects(RobotPlacement(x, y, "red")), *pads]


def crowd_objects(spl: SplField) -> list[SceneObject]:
    """What a competition puts around and on a field, as real frames of RoboCup 2009 show it
    (``sim://spl?crowd=1``): people standing at the carpet's edge and behind the yellow goal,
    red cables lying across the carpet, two red-team NAOs with their red pads (one with knee
    pads), and the neighbouring field's sky-blue goal standing on the hall's floor behind the
    yellow goal."""
    cx, cy = spl.carpet_half_extent
    cable = 0.006
    objects: list[SceneObject] = [
        *person_objects(2.3, -cy + 0.25),
        *person_objects(cx + 0.5, -1.4),
        Cylinder(0, (-1.25, cable), cable, (0.6, 2.6), Material.CABLE_RED, name="cable"),
        Cylinder(1, (1.35, cable), cable, (-cy + 0.2, -0.5), Material.CABLE_RED, name="cable"),
        *red_nao_objects(1.3, -0.35),
        *red_nao_objects(0.9, 1.1, knees=True),
    ]
    # The neighbour's goal: posts and crossbar as this field's, on the floor beyond the carpet.
    x, centre = cx + 0.8, 1.3
    for y in (centre - spl.post_offset_y, centre + spl.post_offset_y):
        objects.append(
            Cylinder(
                2,
                (x, y),
                spl.post_radius,
                (0.0, spl.goal_height + spl.post_radius),
                Material.SKY_BLUE_GOAL,
                name="neighbour-post",
            )
        )
    objects.append(
        Cylinder(
            1,
            (x, spl.goal_height),
            spl.post_radius,
            (centre - spl.post_offset_y, centre + spl.post_offset_y),
            Material.SKY_BLUE_GOAL,
            name="neighbour-crossbar",
        )
    )
    return objects


def board_objects(spl: SplField) -> list[SceneObject]:
    """White advertising boards (``sim://spl?boards=1``) standing on the floor just beyond the
    carpet behind each goal, half a metre tall and wider than the goal, as real frames of
    RoboCup 2009 show them: seen from the field, a post's lower part stands before their
    white, with which a thin post shares its chroma (two pixels share it, the lens blurs
    it)."""
    cx, _ = spl.carpet_half_extent
    half, height, thick = 1.5, 0.5, 0.02
    return [
        Box((x, -half, 0.0), (x + thick, half, height), Material.BOARD, name="board")
        for x in (cx + 0.05, -cx - 0.05 - thick)
    ]


#: Half the width of ``laptop_objects``' laptop (m).
LAPTOP_HALF_WIDTH_M = 0.17


def laptop_objects(x: float, y: float, facing: float) -> list[SceneObject]:
    """A laptop open on the carpet, its screen upright at ``(x, y)`` facing along x toward
    ``facing`` (+1 or -1) with its keyboard before it, as a team's laptop stood on the carpet
    at a real frame's side edge at RoboCup 2009: its screen hid the carpet from its foot up to
    a thin band of the carpet's far part, so the field boundary came down to its foot there
    (``ball-beyond-laptop``)."""
    half, depth, lid = LAPTOP_HALF_WIDTH_M, 0.24, 0.02
    front = x + facing * depth
    return [
        Box(
            (x - lid / 2, y - half, 0.0),
            (x + lid / 2, y + half, 0.24),
            Material.LAPTOP,
            name="laptop",
        ),
        Box(
            (min(x, front), y - half, 0.0),
            (max(x, front), y + half, 0.02),
            Material.LAPTOP_CASE,
            name="laptop",
        ),
    ]


def handler_objects(spl: SplField) -> list[SceneObject]:
    """A robot's handler crouching on the carpet in front of the yellow goal's left post, back
    to the field (``sim://spl?crowd=2``), as real frames of RoboCup 2009 show people sitting
    and kneeling at a goal: seen from the field, their back hides the post's lower half, so
    the post's columns end in the air above the carpet's far edge."""
    x = spl.half_length + spl.goal_line_to_post_axis - 0.45
    return [Box((x - 0.12, 0.35, 0.0), (x + 0.12, 0.75, 0.42), Material.SHIRT, name="person")]


@dataclass(frozen=True)
class Scene:
    """Everything that does not move during a scenario (the ball is added per frame)."""

    spl: SplField = field(default_factory=SplField)
    hall: Hall = field(default_factory=Hall)
    robots: tuple[RobotPlacement, ...] = ()
    distractors: bool = True
    extra: tuple[SceneObject, ...] = ()
    #: An SPL field's goals and line markings; off for other worlds (the Micro-Rato maze).
    spl_markings: bool = True
    #: Half extent (x, y) of the green carpet, metres; the SPL field's carpet if None.
    carpet: tuple[float, float] | None = None
    lighting: Lighting = SPL_HALL

    def nets(self) -> list[Net]:
        """The see-through nets (drawn over everything else, the ball included)."""
        return goal_nets(self.spl) if self.spl_markings else []

    @property
    def carpet_half_extent(self) -> tuple[float, float]:
        return self.carpet if self.carpet is not None else self.spl.carpet_half_extent

    def objects(self) -> list[SceneObject]:
        objects = (goal_objects(self.spl) if self.spl_markings else []) + list(self.extra)
        for robot in self.robots:
            objects += robot_objects(robot)
        if self.distractors:
            objects += distractor_objects(self.spl)
        return objects
