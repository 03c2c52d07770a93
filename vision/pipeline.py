"""The NAO soccer vision pipeline: from a YUYV frame to validated objects.

Each stage states the data it requires and the data it provides (as B-Human's modules do), so
the data flow reads off the table below and a pipeline whose stage needs something no earlier
stage provides is refused when it is built, not when a frame arrives:

=================  ===========================  ======================================
stage              requires                     provides
=================  ===========================  ======================================
index_image        yuyv                         index
field_boundary     index                        boundary
scan_horizontal    index                        horizontal
scan_vertical      index                        vertical
ball               horizontal, boundary         ball, ball_candidates
goals              horizontal, boundary         goals
line_points        horizontal, vertical,        line_points
                   boundary
ball_position      ball, pose                   ball
ball_tracking      ball                         ball
=================  ===========================  ======================================

``pose`` (the camera's ``hal.CameraPose``, or None) is given with the frame, like ``yuyv``.
Every run returns the detections and how long each stage took.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hal.geometry import CameraPose, Intrinsics
from hal.spl import BALL_RADIUS_M
from vision.clusters import cluster, make_blobs
from vision.config import Config
from vision.errors import VisionError
from vision.index import index_image
from vision.lut import cached_lut
from vision.objects import (
    Ball,
    Goal,
    LinePoints,
    distance_from_size,
    ground_position,
    validate_ball,
    validate_goal,
)
from vision.profile import Profile, load_profile
from vision.scanlines import HORIZONTAL, VERTICAL, ScanSpec, field_boundary, scan, specs_array
from vision.tracking import BallTracker


@dataclass(frozen=True, slots=True)
class Stage:
    name: str
    requires: tuple[str, ...]
    provides: tuple[str, ...]
    run: Callable[[dict[str, Any]], dict[str, Any]]


@dataclass(frozen=True, slots=True)
class Detections:
    """What the pipeline saw in one frame (index-image pixels, 320x240 for a NAO frame)."""

    ball: Ball | None
    ball_candidates: tuple = ()
    goals: tuple[Goal, ...] = ()
    line_points: LinePoints = field(default_factory=lambda: LinePoints(np.empty((0, 2))))
    boundary: np.ndarray | None = None
    timings_ms: dict[str, float] = field(default_factory=dict)
    index: np.ndarray | None = None

    def to_json(self) -> dict[str, Any]:
        ball = self.ball
        return {
            "ball": None
            if ball is None
            else {
                "centre": [round(ball.centre[0], 2), round(ball.centre[1], 2)],
                "radius": round(ball.radius, 2),
                "area": ball.area,
                "distance_m": None if ball.distance_m is None else round(ball.distance_m, 3),
                "position_m": None
                if ball.position_m is None
                else [round(c, 3) for c in ball.position_m],
                "tracked": ball.tracked,
            },
            "goals": [
                {
                    "colour": g.colour,
                    "centre": [round(c, 2) for c in g.centre],
                    "posts": [[round(c, 2) for c in p.base] for p in g.posts],
                }
                for g in self.goals
            ],
            "line_points": len(self.line_points),
            "timings_ms": {k: round(v, 4) for k, v in self.timings_ms.items()},
        }


class Pipeline:
    """The soccer pipeline for one configuration and profile.

    Parameters
    ----------
    config : Config
        Colour classes (the LUT is built from them, or read from the disk cache).
    profile : Profile or str
        Thresholds (default: the packaged ``nao-soccer``).
    intrinsics : Intrinsics
        The full-resolution camera model (default: the NAO's), for metric positions.
    track : bool
        Track the ball across frames (a pipeline is then stateful: one per camera).
    lut : numpy.ndarray, optional
        A ready table (skips the build or cache look-up).
    """

    def __init__(
        self,
        config: Config,
        profile: Profile | str = "nao-soccer",
        *,
        intrinsics: Intrinsics | None = None,
        track: bool = True,
        lut: np.ndarray | None = None,
    ) -> None:
        self.config = config
        self.profile = load_profile(profile) if isinstance(profile, str) else profile
        self.intrinsics = intrinsics or Intrinsics.nao()
        self.lut = cached_lut(config) if lut is None else lut
        self._index_buffer: np.ndarray | None = None
        p = self.profile
        self._field = self._mask(p.field_colour)
        self._ball_mask = self._mask(p.ball.colour)
        self._goal_colours = tuple(c for c in p.goal.colours if c in config.names)
        self._horizontal = [self._spec(p.ball, p.ball.colour)]
        self._horizontal += [self._spec(p.goal, c) for c in self._goal_colours]
        self._horizontal.append(self._spec(p.lines, p.lines.colour))
        self._vertical = [self._spec(p.lines, p.lines.colour)]
        self._horizontal_table = specs_array(self._horizontal)
        self._vertical_table = specs_array(self._vertical)
        self.tracker = BallTracker(p.tracking) if track else None
        self._last_radius = 0.0  # of the last detection the tracker accepted
        self.stages = (
            Stage("index_image", ("yuyv",), ("index",), self._index_image),
            Stage("field_boundary", ("index",), ("boundary",), self._field_boundary),
            Stage("scan_horizontal", ("index",), ("horizontal",), self._scan_horizontal),
            Stage("scan_vertical", ("index",), ("vertical",), self._scan_vertical),
            Stage("ball", ("horizontal", "boundary"), ("ball", "ball_candidates"), self._ball),
            Stage("goals", ("horizontal", "boundary"), ("goals",), self._goals),
            Stage(
                "line_points",
                ("horizontal", "vertical", "boundary"),
                ("line_points",),
                self._line_points,
            ),
            Stage("ball_position", ("ball", "pose"), ("ball",), self._ball_position),
            *([Stage("ball_tracking", ("ball",), ("ball",), self._ball_tracking)] if track else []),
        )
        check_data_flow(self.stages, given=("yuyv", "pose"))

    # --- building -------------------------------------------------------------------------

    def _mask(self, name: str) -> int:
        return colour_mask(self.config, name, f"profile {self.profile.name!r}")

    def _spec(self, rules, colour: str) -> ScanSpec:
        background = 0
        for name in rules.background:
            background |= self._mask(name)
        return ScanSpec(
            self._mask(colour),
            background,
            rules.before,
            rules.colour_min,
            rules.after,
            rules.window,
            getattr(rules, "colour_max", 0),
        )

    # --- running --------------------------------------------------------------------------

    def process(
        self, yuyv: np.ndarray, pose: CameraPose | None = None, keep_index: bool = False
    ) -> Detections:
        """Run every stage on one frame's YUYV bytes (``pose``: the camera's, if known)."""
        data: dict[str, Any] = {"yuyv": yuyv, "pose": pose}
        timings = run_stages(self.stages, data)
        return Detections(
            ball=data["ball"],
            ball_candidates=tuple(data["ball_candidates"]),
            goals=tuple(data["goals"]),
            line_points=data["line_points"],
            boundary=data["boundary"],
            timings_ms=timings,
            index=data["index"] if keep_index else None,
        )

    def _index_image(self, d):
        yuyv = d["yuyv"]
        shape = (yuyv.shape[0] // 2, yuyv.shape[1] // 4)
        if self._index_buffer is None or self._index_buffer.shape != shape:
            self._index_buffer = np.empty(shape, dtype=np.uint8)
        return {"index": index_image(yuyv, self.lut, out=self._index_buffer)}

    def _field_boundary(self, d):
        return {"boundary": field_boundary(d["index"], self._field)}

    def _scan_horizontal(self, d):
        return {
            "horizontal": scan(
                d["index"], HORIZONTAL, self._horizontal_table, self.profile.scan_step
            )
        }

    def _scan_vertical(self, d):
        return {
            "vertical": scan(d["index"], VERTICAL, self._vertical_table, self.profile.scan_step)
        }

    def _ball(self, d):
        rules = self.profile.ball
        rows = d["horizontal"].of(0)
        step = self.profile.scan_step
        labels, stats = cluster(rows, HORIZONTAL, step=step, distance=rules.cluster_distance)

        def ends(i: int) -> np.ndarray:
            member = rows[labels == i]
            return np.concatenate([member[:, [1, 0]], member[:, [2, 0]]]).astype(float)

        ball, candidates = validate_ball(
            make_blobs(rules.colour, stats, step), ends, d["boundary"], rules, d["index"].shape
        )
        return {"ball": ball, "ball_candidates": candidates}

    def _goals(self, d):
        rules = self.profile.goal
        goals = []
        for k, colour in enumerate(self._goal_colours, start=1):
            step = self.profile.scan_step
            _, stats = cluster(
                d["horizontal"].of(k), HORIZONTAL, step=step, distance=rules.cluster_distance
            )
            blobs = make_blobs(colour, stats, step)
            goal = validate_goal(colour, blobs, d["boundary"], rules)
            if goal is not None:
                goals.append(goal)
        return {"goals": goals}

    def _line_points(self, d):
        white_h = d["horizontal"].of(len(self._horizontal) - 1)
        white_v = d["vertical"].of(0)
        points = np.concatenate(
            [
                np.column_stack([(white_h[:, 1] + white_h[:, 2]) / 2.0, white_h[:, 0]]),
                np.column_stack([white_v[:, 0], (white_v[:, 1] + white_v[:, 2]) / 2.0]),
            ]
        ).astype(np.float32)
        boundary = d["boundary"]
        if len(points):
            cols = np.clip(np.rint(points[:, 0]).astype(int), 0, boundary.size - 1)
            points = points[points[:, 1] >= boundary[cols]]
        return {"line_points": LinePoints(points)}

    def _ball_position(self, d):
        ball = d["ball"]
        if ball is None:
            return {"ball": None}
        scale = d["index"].shape[1] / self.intrinsics.width
        small = self.intrinsics.scaled(scale)
        distance = distance_from_size(ball.radius, small, BALL_RADIUS_M)
        position = None
        if d["pose"] is not None:
            position = ground_position(
                ball.centre[0] / scale,
                ball.centre[1] / scale,
                d["pose"],
                self.intrinsics,
                BALL_RADIUS_M,
            )
        return {"ball": replace(ball, distance_m=distance, position_m=position)}

    def _ball_tracking(self, d):
        ball = d["ball"]
        result = self.tracker.update(None if ball is None else ball.centre)
        if result is None:
            return {"ball": None}
        (x, y), predicted = result
        if not predicted:
            self._last_radius = ball.radius
            return {"ball": ball}
        # No detection, or one the gate rejected as an outlier: report the track's prediction.
        return {"ball": Ball((x, y), self._last_radius, 0, tracked=True)}


def run_stages(stages, data: dict[str, Any]) -> dict[str, float]:
    """Run ``stages`` in order on ``data`` (each adds what it provides); returns each stage's
    time in milliseconds."""
    timings: dict[str, float] = {}
    for stage in stages:
        start = time.perf_counter_ns()
        data.update(stage.run(data))
        timings[stage.name] = (time.perf_counter_ns() - start) / 1e6
    return timings


def colour_mask(config: Config, name: str, needed_by: str) -> int:
    """The index-image bit of colour class ``name``, or a ``VisionError`` saying who needs it."""
    try:
        return config.colour(name).mask
    except KeyError:
        raise VisionError(
            f"{needed_by} needs colour class {name!r}, which the config lacks "
            f"(it has {', '.join(config.names)})"
        ) from None


def check_data_flow(stages, given: tuple[str, ...]) -> None:
    """Refuse a stage list in which a stage needs data no earlier stage (or the input)
    provides."""
    available = set(given)
    for stage in stages:
        missing = [r for r in stage.requires if r not in available]
        if missing:
            raise VisionError(
                f"pipeline stage {stage.name!r} requires {', '.join(missing)}, "
                "which no earlier stage provides"
            )
        available.update(stage.provides)
