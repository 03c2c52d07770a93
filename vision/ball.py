"""Ball detection: orange components, a robust circle fit and a colour check around the ball.

The thesis finds the ball from horizontal scan lines that want green on both sides of enough
orange. On real NAO frames that rule loses the two cases that matter most (measured on 160 real
NAO V3 frames, and reproduced by the ``far-ball``, ``ball-in-goal`` and ``ball-at-feet``
scenarios): a far ball of 2 to 5 px radius, two or three scan lines of a few orange pixels,
often in front of a goal's white net and green base; and a ball at the robot's feet, lying on a
line with the robot's own white toes and red shell below it. So here:

1. **Candidates** are the components of the ball's colour in the index image (pixels up to
   ``reach`` apart connected: across a net's string or a noisy pixel), seeded from every
   ``seed_step``-th row at or below the field boundary (a ball whose centre is on the field
   has pixels there), each flooded whole. The boundary read here and in step 5 is its convex
   minorant (``vision.scanlines.convex_boundary``): a robot's feet, a laptop or a person on
   the carpet bring the boundary down to where they stand, and a ball lying before them, the
   carpet's far edge hidden behind, would be above it. Where such a thing stands out to the
   image's side edge, no carpet beyond it is in view to bridge to: there the boundary follows
   on the line of the edge just inside, in the columns that show the carpet near that line
   (``side_notch_min_rise``: on real frames of RoboCup 2009 a laptop at the image's edge, a
   far ball on the carpet beyond it). (The goals keep the boundary as it is: whether a post's
   foot is on the carpet is read beside the post.)
2. **Circle**: the circle most of the component's edge pixels agree with (circles through
   three edge pixels spread round the component, scored by the edge pixels near them), refitted
   by least squares (Kasa) to those, so that a ball partly hidden by a robot's foot, a post or a
   line in front of it is fitted by its visible round edge, not by the straight one. Edge pixels
   on the image border are not edges of the ball, nor those that border only the ``reject``
   colour: a near ball's lit top, brighter than its class, falls in the robots' red, and that
   border lies inside the ball.
3. **Shape**: the component's box is not too elongated and lies within its circle (an orange
   strip is wider than the circle fitted to its round end), unless the component holds its
   whole circle and at most ``touched_max_visible`` times its area: the ball and something
   of its colour touching it (a hand on it, on real frames of RoboCup 2009); it covers enough
   of its circle (a ball mostly hidden is not looked for, an arc fitted by a circle far larger
   than it is not a ball); the ball's colour fills the circle where it is not hidden (orange
   against carpet showing through it: a hoop's thin arc does not fill its circle); and where
   its edge meets the carpet, the edge is round (a box or a mat seen between a robot and a
   post is straight there; where a blurred edge touches the carpet at a pixel or two only,
   nothing is asked).
4. **Colour check around**: on a ring just outside the circle, enough of what a ball lies on or
   in front of (carpet, line: the ``background`` colours), little of what no ball touches (the
   ``reject`` colours: a red robot's shell, a red hoop), and little of its own colour (the
   circle would then be a piece of something larger and orange). A ball at the carpet's far
   edge lies on the carpet, and the ring's part above that edge shows what stands beyond it
   (the boards, a robot's feet, a person's legs): there the background's share is the better
   of the whole ring's and that of its part below the edge. A whole disc, at least
   ``bare_min_radius`` px and ``bare_min_shape`` filled, in view and round, lying
   ``bare_min_radii_below_edge`` radii or more below that edge, needs no background: its own
   shape says it is a ball (one resting against a robot's feet has their clutter all round).
5. **On the field**: the centre lies no more than ``boundary_margin`` above the field boundary,
   and no more than ``max_radii_below_edge`` of its radii below it. Seen from a camera ``H``
   above the ground, a ball of radius ``R`` lies at most about ``(H - R) / R`` of its radii
   below the horizon, whatever the camera's tilt (the horizon out of view, the image's top row
   is nearer still), and the horizon lies above the carpet's far edge: no pose is needed to
   know that a 2 px speck on the carpet just before the robot is no ball (not asked where
   the carpet reaches the image's top row: the horizon may then be in view behind something
   green, a wall or a banner, that the boundary took for the carpet). And when the
   camera's pose is known, the radius is at most ``size_tolerance`` times the largest a
   ball can have at that point of the image and at least ``min_size_share`` of the smallest,
   given a pose whose pitch may be off by ``pose_pitch_error_deg`` (a ball far away is
   small; an orange box behind the goal is too big for a ball that far; a blurred ball's rim
   falls out of its class, the more of it the smaller the ball, so a ball may look much
   smaller than it is, never much bigger).
6. **Its own hue**: at least ``min_core`` of its pixels have a hue within ``core_hue_span``
   degrees of the ball class's upper (yellow-ward) hue bound, read from the frame itself.
   The class reaches far to the red side for the ball's shaded half, its blurred rim and the
   chroma it shares with the carpet, and there a red robot's pads and a red shirt lie too;
   but a ball, however small, shows its own hue on its lit part, and they seldom do.

Of the balls left, the nearest to the robot (the bottom middle of the image) is the ball, as in
the thesis, among those with at least ``rival_share`` of the evidence the best one has
(``evidence``: its size, how much of its circle it fills, the carpet around it): on real frames
a small speck on a robot's hand or a person's shirt passes the rules too, often nearer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from common.lazy import LazySequence
from hal.geometry import CameraPose, Intrinsics, world_ray
from vision import _ball_kernels as kernels
from vision.index_image import as_words
from vision.profile import BallRules
from vision.stages import StageSpec

#: The ball stage (``vision.stages``): the ball and every candidate measured.
BALL_STAGE = StageSpec(
    "ball", ("index", "yuyv", "boundary", "pose"), ("ball_detected", "ball_candidates")
)

#: Most components one frame is searched for (the rest are ignored, never overrun).
MAX_COMPONENTS = 256


@dataclass(frozen=True, slots=True)
class BallCandidate:
    """A component of the ball's colour and what the rules measured on it (index-image px).

    ``accepted`` is true when it passed every rule; ``rejected_by`` names the first rule it
    failed otherwise.
    """

    centre: tuple[float, float]
    radius: float
    area: int
    bbox: tuple[int, int, int, int]
    fill: float
    visible: float
    overhang: float
    roundness: float
    background: float
    reject: float
    own_colour: float
    accepted: bool
    rejected_by: str = ""
    #: How many of its radii its centre lies below the field boundary (its convex minorant;
    #: negative: above it).
    below_edge: float = 0.0
    #: Share of its pixels in the ball's own hue (``min_core``); None where not measured (it
    #: failed an earlier rule, or the frame was not given).
    core: float | None = None


#: The rules in the order they are tried; a candidate's ``rejected_by`` names the first it fails.
RULES = (
    "max_aspect",
    "max_overhang",
    "min_visible",
    "min_fill",
    "min_roundness",
    "min_background",
    "max_reject",
    "max_own_colour",
    "boundary_margin",
    "max_radii_below_edge",
    "min_core",
    "size_tolerance",
)


class BallCandidates(LazySequence[BallCandidate]):
    """The candidates of one frame: measured in one compiled pass, made objects when read."""

    def __init__(self, measured: np.ndarray) -> None:
        self._measured = measured  # one row a candidate (``kernels.MEASURED`` columns)

    def __len__(self) -> int:
        return len(self._measured)

    def circle(self, i: int) -> tuple[tuple[float, float], float, int]:
        """Candidate ``i``'s centre ``(x, y)``, radius and area, as its record has them."""
        row = self._measured[i]
        return (
            (float(row[kernels.CX]), float(row[kernels.CY])),
            float(row[kernels.R]),
            int(row[kernels.PIXELS]),
        )

    def _make(self, i: int) -> BallCandidate:
        row = self._measured[i]
        failed = int(row[kernels.FAILED])
        box = row[kernels.BOX_X0 : kernels.BOX_Y1 + 1]
        return BallCandidate(
            *self.circle(i),
            (int(box[0]), int(box[1]), int(box[2]), int(box[3])),
            round(float(row[kernels.FILL]), 3),
            round(float(row[kernels.VISIBLE]), 3),
            round(float(row[kernels.OVERHANG]), 3),
            round(float(row[kernels.ROUND]), 3),
            round(float(row[kernels.BG]), 3),
            round(float(row[kernels.RJ]), 3),
            round(float(row[kernels.OWN]), 3),
            failed < 0,
            RULES[failed] if failed >= 0 else "",
            round(float(row[kernels.BELOW]), 2),
            None if math.isnan(row[kernels.CORE]) else round(float(row[kernels.CORE]), 3),
        )

    def __repr__(self) -> str:
        return f"BallCandidates({list(self)!r})"


class BallDetector:
    """Finds the ball in index images of one size (buffers are kept between frames).

    Parameters
    ----------
    rules : BallRules
        The thresholds (``vision.profile``), read when the detector is made (the compiled
        kernels take them as arrays): a detector for other rules is a new detector.
    colour, background, reject, field : int
        Index-image masks of the ball's colour, of what it lies on, of what it never touches,
        and of the carpet.
    hue : tuple of int, optional
        The ball class's hue range ``(low, high)``, degrees (``low > high`` wraps through 0),
        for the ``min_core`` rule; without it, or with ``core_hue_span`` 0, no such rule.
    """

    def __init__(
        self,
        rules: BallRules,
        colour: int,
        background: int,
        reject: int,
        field: int,
        hue: tuple[int, int] | None = None,
    ) -> None:
        self._rules = rules
        window = None if hue is None else core_hue_window(hue, rules.core_hue_span)
        self._core = _NO_CORE if window is None else np.array(window, dtype=np.float64)
        self._masks = np.array([colour, field, background, reject], dtype=np.int64)
        self._limits = np.array(
            [
                rules.max_aspect,
                rules.max_overhang,
                rules.min_visible,
                rules.min_fill,
                rules.min_roundness,
                rules.min_background,
                rules.max_reject,
                rules.max_own_colour,
                rules.boundary_margin,
                rules.max_radii_below_edge,
                rules.min_core,
                rules.bare_min_radius,
                rules.bare_min_shape,
                rules.bare_min_radii_below_edge,
                rules.touched_max_visible,
                rules.side_notch_min_rise,
            ],
            dtype=np.float64,
        )
        self._seeds = np.array([max(int(rules.seed_step), 1), max(int(rules.reach), 1)])
        self._shape: tuple[int, int] | None = None

    @property
    def rules(self) -> BallRules:
        """The thresholds this detector was made with."""
        return self._rules

    def _buffers(self, shape: tuple[int, int]) -> None:
        if self._shape != shape:
            h, w = shape
            self._visited = np.empty(shape, dtype=np.uint8)
            self._stack = np.empty(h * w, dtype=np.int32)
            self._points = np.empty((h * w, 3), dtype=np.float64)
            self._stats = np.empty((MAX_COMPONENTS, 9), dtype=np.float64)
            self._measured = np.empty((MAX_COMPONENTS, kernels.MEASURED), dtype=np.float64)
            self._boundary = np.empty(w, dtype=np.float32)  # its convex minorant
            self._hull = np.empty((2, w + 1), dtype=np.float64)
            self._shape = shape

    def find(
        self,
        index: np.ndarray,
        boundary: np.ndarray,
        pose: CameraPose | None = None,
        intrinsics: Intrinsics | None = None,
        ball_radius_m: float = 0.0325,
        yuyv: np.ndarray | None = None,
    ) -> tuple[int | None, BallCandidates]:
        """Which candidate is the ball (None for none) and every candidate measured, in
        index-image pixels: ``candidates[best]`` is the ball's record, and
        ``candidates.circle(best)`` its place without making the record (some 7 us a frame).

        Parameters
        ----------
        index : numpy.ndarray
            ``(h, w)`` uint8 colour masks.
        boundary : numpy.ndarray
            ``(w,)`` field boundary row per column (its convex minorant is read).
        pose : CameraPose, optional
            The camera's pose; with ``intrinsics`` (the full-resolution camera), enables the
            size check.
        intrinsics : Intrinsics, optional
        ball_radius_m : float
            The ball's radius, metres.
        yuyv : numpy.ndarray, optional
            The frame ``index`` was made from (``(h, 2w)`` or ``(2h, 4w)`` bytes: every pixel
            or subsampled), whose hues the ``min_core`` rule reads; without it that rule is
            not asked.
        """
        rules = self.rules
        self._buffers(index.shape)
        core, step = self._core, 1
        if yuyv is None:
            core, yuyv = _NO_CORE, index
        else:
            h, w = index.shape
            step = yuyv.shape[0] // max(h, 1)
            if step not in (1, 2) or yuyv.ndim != 2 or yuyv.shape[1] // (2 * step) != w:
                raise ValueError(
                    f"a YUYV frame of shape {yuyv.shape} is not the frame of an index image of "
                    f"shape {index.shape}"
                )
        m = kernels.find_measured(
            index,
            as_words(index)[1],
            self._masks,
            self._seeds,
            float(rules.min_area),
            self._limits,
            boundary,
            self._hull,
            self._boundary,  # its convex minorant, made there
            yuyv,
            step,
            core,
            self._visited,
            self._stack,
            self._stats,
            self._points,
            self._measured,
        )
        measured = self._measured[:m].copy()  # the candidates' own (the buffer is the next frame's)
        h, w = index.shape
        # Python floats, in one call: numpy's scalars cost ten times as much each to read.
        rows = measured.tolist()
        passed = []
        for k, row in enumerate(rows):
            if row[kernels.FAILED] >= 0:
                continue
            if pose is not None and intrinsics is not None and rules.size_tolerance > 0:
                cx, cy, r = row[kernels.CX], row[kernels.CY], row[kernels.R]
                low, high = expected_radius_range(
                    cx, cy, w, pose, intrinsics, ball_radius_m, rules.pose_pitch_error_deg
                )
                # (high is 0 above the horizon: no ball there)
                if not low * rules.min_size_share <= r <= high * rules.size_tolerance:
                    measured[k, kernels.FAILED] = RULES.index("size_tolerance")
                    continue
            passed.append(k)
        best = self._choose(rows, passed, w, h)
        return best, BallCandidates(measured)

    def _choose(self, rows: list[list[float]], passed: list[int], w: int, h: int) -> int | None:
        """Of the candidates that passed every rule, the ball: the nearest the robot (the
        image's bottom middle) among those with at least ``rival_share`` of the best one's
        evidence (``evidence``). A field has one ball; on real frames a speck on a red
        robot's hand or a person passes the rules beside it, nearer, with far less."""
        if not passed:
            return None
        weights = [evidence(rows[k]) for k in passed]
        floor = self.rules.rival_share * max(weights)
        best, best_d = None, math.inf
        for k, weight in zip(passed, weights, strict=True):
            if weight < floor:
                continue
            row = rows[k]
            d = math.hypot(row[kernels.CX] - w / 2.0, row[kernels.CY] - h)
            if d < best_d:
                best, best_d = k, d
        return best


#: The hue window of a detector with no ``min_core`` rule (no class hue, a span of 0, or asked
#: without the frame): a negative width, which the kernel reads as "not asked".
_NO_CORE = np.array([0.0, -1.0])


def core_hue_window(hue: tuple[int, int], span: float) -> tuple[float, float] | None:
    """The ball's own hue for ``min_core``: ``(lowest hue, width)`` in degrees, from ``span``
    degrees below the ball class's upper hue bound (``hue[1]``) to as far above it (a coarse
    table's cell may hold a pixel a little beyond); None for a span of 0 (no such rule)."""
    if span <= 0:
        return None
    return ((hue[1] - span) % 360.0, 2.0 * span)


def evidence(row: Sequence[float]) -> float:
    """How much a candidate that passed the rules looks like a ball: the square root of its
    area (a ball's size in pixels), times the share of its circle it fills (at most 1) and
    the share of carpet or line around it (``row``: its measurements, ``kernels.MEASURED``)."""
    area = float(row[kernels.PIXELS])
    return math.sqrt(area) * min(float(row[kernels.VISIBLE]), 1.0) * float(row[kernels.BG])


def expected_radius_range(
    x: float,
    y: float,
    index_width: int,
    pose: CameraPose,
    intrinsics: Intrinsics,
    ball_radius_m: float,
    pitch_error_deg: float,
) -> tuple[float, float]:
    """Smallest and largest radius (index-image px) a ball seen at ``(x, y)`` can have when
    the pose's pitch may be off by ``pitch_error_deg``: the radii a ball has one error's worth
    of rows higher and lower in the image. ``(0, 0)`` when even the lower one is above the
    horizon; the smallest is 0 when the higher one is.

    Near the horizon a small pitch error is a large error in distance, so a far ball's size is
    checked loosely and a near one's tightly.
    """
    scale = index_width / intrinsics.width
    rows = intrinsics.focal_px * scale * math.tan(math.radians(pitch_error_deg))
    high = expected_radius(x, y + rows, index_width, pose, intrinsics, ball_radius_m)
    low = expected_radius(x, y - rows, index_width, pose, intrinsics, ball_radius_m)
    return (low or 0.0) if high else 0.0, high or 0.0


def expected_radius(
    x: float,
    y: float,
    index_width: int,
    pose: CameraPose,
    intrinsics: Intrinsics,
    ball_radius_m: float,
) -> float | None:
    """Radius in index-image pixels of a ball whose centre is seen at index pixel ``(x, y)``,
    from the camera's pose; None when that ray does not reach the ball's centre height.

    The ray through the pixel meets the plane of the ball's centre at the ball; its distance
    from the camera gives the apparent radius (pinhole: ``focal * R / distance``).
    """
    # in scalars (hal.geometry.world_ray): numpy's per-call overhead for a single point is
    # most of the ball stage's cost with a pose
    scale = index_width / intrinsics.width
    ray = world_ray(pose, x / scale, y / scale, intrinsics)
    down = ray[2]
    height = pose.position[2] - ball_radius_m
    if down >= -1e-9 or height <= 0.0:
        return None  # at or above the horizon, or the camera below the ball's centre
    t = height / -down  # along the (unnormalised) ray to the centre's plane
    distance = t * math.sqrt(sum(c * c for c in ray))
    return intrinsics.focal_px * scale * ball_radius_m / max(distance, 1e-6)
