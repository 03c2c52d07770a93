"""The NAO soccer vision pipeline: from a YUYV frame to validated objects.

Each stage states the data it requires and the data it provides (as B-Human's modules do),
declared in its own module beside the code that does the work (``vision.index_image.INDEX_STAGE``,
``vision.ball.BALL_STAGE``, ``vision.goals.GOALS_STAGE``, ...) and bound here to it, so the data
flow reads off the modules and the table below (which ``tests/vision/test_stages.py`` keeps the
same as the declarations), and a pipeline whose stage needs something no earlier stage provides
is refused when it is built, not when a frame arrives:

=================  ===========================  ======================================
stage              requires                     provides
=================  ===========================  ======================================
index_image        yuyv                         index
column_bits        index                        column_bits
field_boundary     column_bits                  boundary
scan_horizontal    index, boundary              horizontal
scan_vertical      column_bits, boundary        vertical
ball               index, yuyv, boundary, pose  ball_detected, ball_candidates
goals              index, boundary, pose        goals, post_candidates
line_points        horizontal, vertical,        line_points
                   boundary
ball_position      ball_detected, index, pose   ball_located
ball_tracking      ball_located                 ball_tracked
=================  ===========================  ======================================

``pose`` (the camera's ``hal.CameraPose``, or None) is given with the frame, like ``yuyv``.
The reported ball is the last refinement the pipeline has (``ball_tracked``, or
``ball_located`` without tracking). A stage sees only what it requires and each datum has one
provider (``vision.stages``). The scan lines are found for the named spec ``lines`` (white
paint), horizontal and vertical; the vertical ones and the field boundary read the columns
once, as a bitset per class bit (``column_bits``). The ball and the goals are found from the
index image itself (``vision.ball``, ``vision.goals``), not from scan lines.
Every run returns the detections and how long each stage took.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hal.geometry import CameraPose, Intrinsics
from hal.spl import BALL_RADIUS_M
from vision.ball import BALL_STAGE, BallDetector
from vision.ball_position import BALL_POSITION_STAGE, Ball, distance_from_size, ground_position
from vision.config import Config
from vision.errors import VisionError
from vision.goals import GOALS_STAGE, Goal, GoalDetector
from vision.index_image import INDEX_STAGE, classify, index_shape
from vision.lut import cached_lut, give_way
from vision.profile import Profile, load_profile
from vision.scanlines import (
    BOUNDARY_STEP,
    COLUMN_BITS_STAGE,
    FIELD_BOUNDARY_STAGE,
    HORIZONTAL,
    LINE_POINTS_STAGE,
    SCAN_HORIZONTAL_STAGE,
    SCAN_VERTICAL_STAGE,
    ColumnBits,
    LinePoints,
    ScanSpec,
    boundary_from_bits,
    column_bits,
    first_row_below,
    line_points,
    scan,
    scan_columns,
    spec_bits,
    specs_array,
)
from vision.stages import check_data_flow, run_stages
from vision.tracking import BALL_TRACKING_STAGE, BallTracker


@dataclass(frozen=True, slots=True)
class Detections:
    """What the pipeline saw in one frame (index-image pixels, 320x240 for a NAO frame)."""

    ball: Ball | None
    ball_candidates: Sequence[Any] = ()
    goals: tuple[Goal, ...] = ()
    post_candidates: Sequence[Any] = ()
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
                    "position_m": None
                    if g.position_m is None
                    else [round(c, 3) for c in g.position_m],
                    "distance_m": None if g.distance_m is None else round(g.distance_m, 3),
                    "bearing_deg": None
                    if g.bearing_rad is None
                    else round(math.degrees(g.bearing_rad), 2),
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
        A ready table, full or coarse, used as it is (skips the build or cache look-up and
        ``prepare_lut``; by default the profile's ``lut_bits`` choose the table).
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
        self._index_buffer: np.ndarray | None = None
        p = self.profile
        self._yielding = self._mask(p.field_colour) | self._mask(p.lines.colour)
        self._winning = self._mask(p.ball.colour) | self._masks(
            tuple(c for c in p.goal.colours if c in config.names)
        )
        if lut is None:
            lut = self.prepare_lut(cached_lut(config, bits=p.lut_bits))
        self.lut = lut
        self._field = self._mask(p.field_colour)
        self._ball = BallDetector(
            p.ball,
            self._mask(p.ball.colour),
            self._masks(p.ball.background),
            self._masks(p.ball.reject),
            self._field,
            config.colour(p.ball.colour).hue,
        )
        self._goal = GoalDetector(
            p.goal,
            {c: self._mask(c) for c in p.goal.colours if c in config.names},
            self._field,
            self._masks(p.goal.base_colours),
            self._mask(p.ball.colour),
        )
        horizontal = {"lines": self._spec(p.lines, p.lines.colour)}
        vertical = {"lines": self._spec(p.lines, p.lines.colour)}
        self._horizontal_names, self._vertical_names = tuple(horizontal), tuple(vertical)
        self._horizontal_table = specs_array(horizontal.values())
        self._vertical_table = specs_array(vertical.values())
        # The columns both the vertical scans and the field boundary read, with the bits
        # either reads, as bitsets made once a frame into an array kept from frame to frame.
        self._column_step = math.gcd(p.scan_step, BOUNDARY_STEP)
        self._column_relevant = self._field | int(spec_bits(self._vertical_table))
        self._columns: ColumnBits | None = None
        self.tracker = BallTracker(p.tracking) if track else None
        self._last_radius = 0.0  # of the last detection the tracker accepted
        self._scaled: tuple[Intrinsics, int, float, Intrinsics] | None = None  # _index_camera
        # Each stage as its module declares it (``*_STAGE``), bound to the work done here.
        self.stages = (
            INDEX_STAGE.bind(self._index_image),
            COLUMN_BITS_STAGE.bind(self._bits_of_columns),
            FIELD_BOUNDARY_STAGE.bind(self._field_boundary),
            SCAN_HORIZONTAL_STAGE.bind(self._scan_horizontal),
            SCAN_VERTICAL_STAGE.bind(self._scan_vertical),
            BALL_STAGE.bind(self._find_ball),
            GOALS_STAGE.bind(self._goals),
            LINE_POINTS_STAGE.bind(self._line_points),
            BALL_POSITION_STAGE.bind(self._ball_position),
            *([BALL_TRACKING_STAGE.bind(self._ball_tracking)] if track else []),
        )
        self._ball_output = "ball_tracked" if track else "ball_located"
        check_data_flow(self.stages, given=("yuyv", "pose"))
        self._compiling, self._fast_frames = True, 0  # see _first_stages

    # --- building -------------------------------------------------------------------------

    def _mask(self, name: str) -> int:
        return colour_mask(self.config, name, f"profile {self.profile.name!r}")

    def _masks(self, names: tuple[str, ...]) -> int:
        mask = 0
        for name in names:
            mask |= self._mask(name)
        return mask

    def _spec(self, rules: Any, colour: str) -> ScanSpec:
        return ScanSpec(
            self._mask(colour),
            self._masks(rules.background),
            rules.before,
            rules.colour_min,
            rules.after,
            rules.window,
            getattr(rules, "colour_max", 0),
        )

    def prepare_lut(self, lut: np.ndarray) -> np.ndarray:
        """The config's table as this pipeline classifies with it (a copy): the carpet's and
        the lines' classes give way where the ball's or a goal's class holds the same colour
        (``vision.lut.give_way``)."""
        return give_way(lut, self._yielding, self._winning)

    # --- running --------------------------------------------------------------------------

    def process(
        self, yuyv: np.ndarray, pose: CameraPose | None = None, keep_index: bool = False
    ) -> Detections:
        """Run every stage on one frame's YUYV bytes (``pose``: the camera's, if known).

        ``keep_index``: the detections carry the frame's index image, a copy of their own (the
        pipeline classifies each frame into one buffer it reuses, which the next frame
        overwrites)."""
        data: dict[str, Any] = {"yuyv": yuyv, "pose": pose}
        if self._compiling:
            timings = self._first_stages(data)
        else:
            timings = run_stages(self.stages, data)
        return Detections(
            ball=data[self._ball_output],
            ball_candidates=data["ball_candidates"],
            goals=tuple(data["goals"]),
            post_candidates=data["post_candidates"],
            line_points=data["line_points"],
            boundary=data["boundary"],
            timings_ms=timings,
            index=data["index"].copy() if keep_index else None,
        )

    def _first_stages(self, data: dict[str, Any]) -> dict[str, float]:
        """``run_stages``, saying so when it is slow: until a frame has gone through quickly,
        the stages' compiled kernels may be compiling (numba builds each at its first call, and
        some only once a ball or a post is in view), which on a fresh install keeps the first
        frames 20-60 s. Logged once a process, ``COMPILE_NOTICE_S`` into such a frame."""
        timer = threading.Timer(COMPILE_NOTICE_S, _say_compiling)
        timer.daemon = True
        timer.start()
        start = time.perf_counter()
        try:
            return run_stages(self.stages, data)
        finally:
            timer.cancel()
            self._fast_frames += time.perf_counter() - start < COMPILE_NOTICE_S / 10
            self._compiling = self._fast_frames < 30

    def find_goals(
        self, index: np.ndarray, boundary: np.ndarray, pose: CameraPose | None = None
    ) -> tuple[list[Goal], Sequence[Any]]:
        """The goal stage alone on an index image and field boundary of the caller's (the
        goals, and every post candidate measured): *auto: all* tries index images it masked
        itself."""
        return self._goal.detect(index, boundary, pose, self.intrinsics)

    def _index_image(self, d: Mapping[str, Any]) -> dict[str, Any]:
        yuyv = d["yuyv"]
        shape = index_shape(yuyv.shape, self.profile.index_width)
        if self._index_buffer is None or self._index_buffer.shape != shape:
            self._index_buffer = np.empty(shape, dtype=np.uint8)
        width = self.profile.index_width
        return {"index": classify(yuyv, self.lut, width, out=self._index_buffer)}

    def _bits_of_columns(self, d: Mapping[str, Any]) -> dict[str, Any]:
        relevant, step = self._column_relevant, self._column_step
        bits = column_bits(d["index"], relevant, step=step, out=self._columns)
        self._columns = bits
        return {"column_bits": bits}

    def _field_boundary(self, d: Mapping[str, Any]) -> dict[str, Any]:
        return {"boundary": boundary_from_bits(d["column_bits"], self._field)}

    def _scan_horizontal(self, d: Mapping[str, Any]) -> dict[str, Any]:
        step, names = self.profile.scan_step, self._horizontal_names
        first = first_row_below(d["boundary"], step)
        table = self._horizontal_table
        return {"horizontal": scan(d["index"], HORIZONTAL, table, step, first, names)}

    def _scan_vertical(self, d: Mapping[str, Any]) -> dict[str, Any]:
        step, names = self.profile.scan_step, self._vertical_names
        first = first_row_below(d["boundary"], 1)
        table = self._vertical_table
        return {"vertical": scan_columns(d["column_bits"], table, step, names, first)}

    def _find_ball(self, d: Mapping[str, Any]) -> dict[str, Any]:
        best, candidates = self._ball.find(
            d["index"], d["boundary"], d["pose"], self.intrinsics, BALL_RADIUS_M, d["yuyv"]
        )
        ball = None if best is None else Ball(*candidates.circle(best))
        return {"ball_detected": ball, "ball_candidates": candidates}

    def _goals(self, d: Mapping[str, Any]) -> dict[str, Any]:
        goals, candidates = self._goal.detect(d["index"], d["boundary"], d["pose"], self.intrinsics)
        return {"goals": goals, "post_candidates": candidates}

    def _line_points(self, d: Mapping[str, Any]) -> dict[str, Any]:
        points = line_points(d["horizontal"].of("lines"), d["vertical"].of("lines"), d["boundary"])
        return {"line_points": LinePoints(points)}

    def _ball_position(self, d: Mapping[str, Any]) -> dict[str, Any]:
        ball = d["ball_detected"]
        if ball is None:
            return {"ball_located": None}
        scale, small = self._index_camera(d["index"].shape[1])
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
        # (made directly: dataclasses.replace took three times as long, 3 us a frame)
        located = Ball(ball.centre, ball.radius, ball.area, distance, position, ball.tracked)
        return {"ball_located": located}

    def _index_camera(self, width: int) -> tuple[float, Intrinsics]:
        """Index-image pixels per frame pixel, and the camera as the index image of
        ``width`` columns sees it (``Intrinsics.scaled``; kept while neither changes)."""
        kept = self._scaled
        if kept is None or kept[0] is not self.intrinsics or kept[1] != width:
            scale = width / self.intrinsics.width
            kept = self._scaled = (self.intrinsics, width, scale, self.intrinsics.scaled(scale))
        return kept[2], kept[3]

    def _ball_tracking(self, d: Mapping[str, Any]) -> dict[str, Any]:
        ball = d["ball_located"]
        assert self.tracker is not None  # the stage exists only when tracking
        result = self.tracker.update(None if ball is None else ball.centre)
        if result is None:
            return {"ball_tracked": None}
        (x, y), predicted = result
        if not predicted:
            self._last_radius = ball.radius
            return {"ball_tracked": ball}
        # No detection, or one the gate rejected as an outlier: report the track's prediction.
        return {"ball_tracked": Ball((x, y), self._last_radius, 0, tracked=True)}


#: Seconds into a frame before the pipeline says that it is compiling its kernels.
COMPILE_NOTICE_S = 2.0
_said_compiling = threading.Event()


def _say_compiling() -> None:
    if not _said_compiling.is_set():
        _said_compiling.set()
        logging.getLogger("vision").warning(
            "compiling the detectors' kernels (numba, once per install: 20-60 s; cached after)"
        )


def colour_mask(config: Config, name: str, needed_by: str) -> int:
    """The index-image bit of colour class ``name``, or a ``VisionError`` saying who needs it."""
    try:
        return config.colour(name).mask
    except KeyError:
        raise VisionError(
            f"{needed_by} needs colour class {name!r}, which the config lacks "
            f"(it has {', '.join(config.names)})"
        ) from None
