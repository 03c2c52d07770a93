"""Accuracy of the ball and goal detectors on a user's own labelled frames (``vision eval
--frames DIR``).

The simulator shows what it was made to show; a team's own field shows what matters. A frames
directory holds images or recordings and one ``labels.json`` naming the balls in them, and
optionally the goals:

.. code-block:: json

    {
      "format": "humanoid-vision-labels",
      "version": 1,
      "frames": [
        {"file": "0001.png", "balls": [{"x": 212.5, "y": 301.0, "r": 9.5}], "goals": []},
        {"file": "0002.png", "balls": [], "goals": ["sky_blue"]},
        {"file": "run.mcap", "index": 40, "balls": [{"x": 80, "y": 400, "r": 31, "full": false}]}
      ]
    }

``file`` is a PNG (RGB, or grey; any size with an even width), an MCAP recording of
``vision record`` (``index``: the frame's place in it, from 0) or a raw YUYV frame dump
(``hal.raw_frames``: an NBFRM file, or a ``.yuv``/``.raw`` dump whose ``"size": [W, H]`` is
given or read off its byte count), relative to the directory.
Each ball is its centre ``x, y`` and radius ``r`` in that image's own pixels; ``full`` (default
true) says it is fully in view: a partly hidden ball is neither required nor counted false. A
PNG becomes the YUYV bytes a camera would deliver (BT.601 as ``vision.colorspace``, chroma of
each pixel pair averaged). ``goals``, when given, lists the colours (the config's class names)
of the goals the frame shows, at least one post of each; a frame without the key is not scored
for goals.

Scored as ``vision.evaluation.evaluate`` scores the simulator, in index-image pixels (half a 640x480
image's size, a 320x240 image's own: ``vision.index_image.subsampling``): a reported ball is
**right** when its centre lies in a labelled ball's disc (radius at least 2 px); the **detection
rate** is the share of frames with a fully visible labelled ball whose reported ball is right
(per frame: the pipeline reports one ball, a field has one); a reported ball that is not right
is a **false ball**. A goal is **found** in a frame labelled with it when a goal of that colour
is reported; a reported goal of a colour the frame's ``goals`` lack is a **false goal**. Frames
are unrelated, so no tracking, and no camera pose: the size checks are off.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from common.datafile import loads_json
from hal.errors import HalError
from hal.raw_frames import (
    FRAME_SUFFIXES,
    PLAIN_SUFFIXES,
    check_size,
    is_frame_file,
    read_frame_file,
)
from vision.colorspace import rgb_to_yuyv
from vision.errors import VisionError
from vision.evaluation.figures import median, rate
from vision.evaluation.miss_reasons import explain_frame, rule_counts
from vision.index_image import subsampling
from vision.pipeline import Pipeline

LABELS_FILE = "labels.json"
LABELS_FORMAT = "humanoid-vision-labels"


@dataclass(frozen=True, slots=True)
class LabelledBall:
    x: float
    y: float
    r: float
    full: bool = True


@dataclass(frozen=True, slots=True)
class LabelledFrame:
    file: str
    index: int | None
    balls: tuple[LabelledBall, ...]
    #: The goal colours the frame shows; None: not labelled for goals.
    goals: tuple[str, ...] | None = None
    #: A plain dump's (width, height), when the labels give it.
    size: tuple[int, int] | None = None


def _fail(where: str, what: str) -> VisionError:
    return VisionError(f"{where}: {what}")


def load_labels(directory: str | Path) -> list[LabelledFrame]:
    """The frames of ``directory/labels.json``, checked: a ``VisionError`` names the file, the
    frame and what is wrong."""
    directory = Path(directory)
    path = directory / LABELS_FILE
    if not directory.is_dir():
        raise VisionError(f"{directory}: no such directory of labelled frames")
    try:
        data = loads_json(path.read_bytes())
    except FileNotFoundError:
        raise VisionError(
            f"{path}: not found; a frames directory needs a {LABELS_FILE} "
            "(the format is in vision/evaluation/labelled.py and the README)"
        ) from None
    except ValueError as exc:
        raise VisionError(f"{path}: not JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != LABELS_FORMAT:
        raise _fail(str(path), f'expected an object with "format": "{LABELS_FORMAT}"')
    if data.get("version") != 1:
        raise _fail(str(path), f"version {data.get('version')!r} is not one this reads (1)")
    frames = data.get("frames")
    if not isinstance(frames, list) or not frames:
        raise _fail(str(path), '"frames" must be a non-empty list')
    out = []
    for k, item in enumerate(frames):
        where = f"{path}, frame {k}"
        if not isinstance(item, dict) or not isinstance(item.get("file"), str):
            raise _fail(where, 'each frame needs a "file" (a string)')
        unknown = set(item) - {"file", "index", "balls", "goals", "size"}
        if unknown:
            raise _fail(
                where, f"unknown key {sorted(unknown)[0]!r} (file, index, balls, goals, size)"
            )
        file = item["file"]
        if not (directory / file).is_file():
            raise _fail(where, f"{file!r} is not a file in {directory}")
        index = item.get("index")
        is_recording = file.endswith(".mcap")
        if is_recording and (not isinstance(index, int) or isinstance(index, bool) or index < 0):
            raise _fail(where, f'{file!r} is a recording: give the frame as "index" (>= 0)')
        if not is_recording and index is not None:
            raise _fail(where, f'"index" is for recordings; {file!r} is an image')
        is_dump = is_frame_file(file)
        if not is_recording and not is_dump and not file.lower().endswith(".png"):
            raise _fail(
                where,
                f"{file!r}: frames are .png images, .mcap recordings or frame dumps "
                f"({', '.join(FRAME_SUFFIXES)})",
            )
        size = item.get("size")
        if size is not None:
            if not file.lower().endswith(PLAIN_SUFFIXES):
                raise _fail(where, f'"size" is for plain .yuv/.raw dumps; {file!r} is not one')
            try:
                size = check_size(tuple(size) if isinstance(size, list) else size)
            except (TypeError, ValueError) as exc:
                raise _fail(where, f'"size": {exc}') from None
        balls = item.get("balls", [])
        if not isinstance(balls, list):
            raise _fail(where, '"balls" must be a list')
        goals = item.get("goals")
        if goals is not None and (
            not isinstance(goals, list) or not all(isinstance(g, str) for g in goals)
        ):
            raise _fail(where, '"goals" must be a list of colour names, like ["sky_blue"]')
        out.append(
            LabelledFrame(
                file,
                index,
                tuple(labelled_ball(where, b) for b in balls),
                None if goals is None else tuple(goals),
                size,
            )
        )
    return out


def labelled_ball(where: str, item: Any) -> LabelledBall:
    """One ball of a label (``{x, y, r, full}``), checked; a ``VisionError`` names ``where``."""
    if not isinstance(item, dict) or set(item) - {"x", "y", "r", "full"}:
        raise _fail(where, 'each ball is {"x": .., "y": .., "r": .., "full": true/false}')
    try:
        x, y, r = (float(item[k]) for k in ("x", "y", "r"))
    except (KeyError, TypeError, ValueError):
        raise _fail(where, "a ball needs numbers x, y and r") from None
    if not all(math.isfinite(v) for v in (x, y, r)) or r <= 0:
        raise _fail(where, f"a ball needs finite x, y and a radius > 0, not {x}, {y}, {r}")
    full = item.get("full", True)
    if not isinstance(full, bool):
        raise _fail(where, '"full" is true or false')
    return LabelledBall(x, y, r, full)


def _png_yuyv(path: Path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            rgb = np.asarray(image.convert("RGB"))
    except (UnidentifiedImageError, OSError) as exc:
        raise VisionError(f"{path}: not a readable PNG ({exc})") from None
    if rgb.shape[1] % 4 or rgb.shape[0] % 2:
        raise VisionError(
            f"{path}: {rgb.shape[1]}x{rgb.shape[0]}: the width must be a multiple of 4 and "
            "the height even (YUYV pairs pixels; the index image halves both)"
        )
    return rgb_to_yuyv(rgb)


def _dump_yuyv(path: Path, size: tuple[int, int] | None) -> np.ndarray:
    try:
        return read_frame_file(path, size).yuyv
    except HalError as exc:
        raise VisionError(str(exc)) from None


def _recorded_yuyv(path: Path, wanted: set[int]) -> dict[int, np.ndarray]:
    """The frames ``wanted`` (their places in the recording) of one recording, in one read."""
    from hal.recording import RecordingReader

    found: dict[int, np.ndarray] = {}
    count = 0
    try:
        for count, recorded in enumerate(RecordingReader(path).scan().frames(None), start=1):
            if count - 1 in wanted:
                found[count - 1] = recorded.yuyv
                if len(found) == len(wanted):
                    return found
    except HalError as exc:
        raise VisionError(f"{path}: {exc}") from None
    missing = min(wanted - set(found))
    raise VisionError(f"{path}: has no frame {missing} (it has {count})")


def iter_frames(
    directory: Path, labels: list[LabelledFrame]
) -> Iterator[tuple[LabelledFrame, np.ndarray]]:
    """Each labelled frame with its YUYV bytes, in the labels' order; each recording is read
    once, however many of its frames are labelled."""
    recordings: dict[str, dict[int, np.ndarray]] = {}
    for frame in labels:
        path = directory / frame.file
        if frame.index is None:
            dump = is_frame_file(path)
            yield frame, _dump_yuyv(path, frame.size) if dump else _png_yuyv(path)
            continue
        if frame.file not in recordings:
            wanted = {f.index for f in labels if f.file == frame.file and f.index is not None}
            recordings[frame.file] = _recorded_yuyv(path, wanted)
        yield frame, recordings[frame.file][frame.index]


@dataclass
class LabelledEvaluation:
    directory: str
    frames: int = 0
    #: Frames with a fully visible ball, and those of them whose reported ball is right.
    balls_full: int = 0
    balls_found: int = 0
    frames_without_ball: int = 0
    false_balls: int = 0
    false_in_frames_without_ball: int = 0
    centre_errors: list[float] = field(default_factory=list)
    frames_with_goal: int = 0
    goals_found: int = 0
    frames_without_goal: int = 0
    false_goal_frames: int = 0
    false_goal_in_frames_without_goal: int = 0
    pipeline_ms: list[float] = field(default_factory=list)
    #: Per frame: file, index, labelled balls, what was reported, right or not (and with
    #: ``why``, the reasons: ``vision.evaluation.miss_reasons``).
    records: list[dict[str, Any]] = field(default_factory=list)
    why: bool = False

    def reasons(self) -> list[dict[str, Any]]:
        """Every frame's reasons, each with its file (and index)."""
        return [
            {"file": r["file"], "index": r["index"], **item}
            for r in self.records
            for item in r.get("why", ())
        ]

    def figures(self) -> dict[str, Any]:
        extra: dict[str, Any] = {}
        if self.why:
            extra = {"why_counts": rule_counts(self.reasons()), "why": self.reasons()}
        return {
            "frames_dir": self.directory,
            "frames": self.frames,
            "balls_fully_visible": self.balls_full,  # frames with one, that is
            "ball_detection_rate": rate(self.balls_found, self.balls_full),
            "false_balls": self.false_balls,
            "false_balls_per_frame": rate(self.false_balls, self.frames),
            "frames_without_ball": self.frames_without_ball,
            "false_ball_rate_without_ball": rate(
                self.false_in_frames_without_ball, self.frames_without_ball
            ),
            "ball_centre_error_px_median": median(self.centre_errors),
            "frames_with_goal": self.frames_with_goal,
            "goal_detection_rate": rate(self.goals_found, self.frames_with_goal),
            "frames_without_goal": self.frames_without_goal,
            "false_goal_frames": self.false_goal_frames,
            "false_goal_rate_without_goal": rate(
                self.false_goal_in_frames_without_goal, self.frames_without_goal
            ),
            "pipeline_ms_median": median(self.pipeline_ms),
            **extra,
        }

    def report(self) -> str:
        f = self.figures()

        def pct(x: float | None) -> str:
            return "n/a" if x is None else f"{100 * x:.1f} %"

        lines = [
            f"{self.directory}: {self.frames} labelled frames",
            f"ball: {self.balls_full} fully visible, found {self.balls_found} "
            f"({pct(f['ball_detection_rate'])}); false balls {self.false_balls} "
            f"({pct(f['false_balls_per_frame'])} of frames); in the "
            f"{self.frames_without_ball} frames without a ball: "
            f"{pct(f['false_ball_rate_without_ball'])}",
            f"  centre error median {f['ball_centre_error_px_median']} px (index image)",
            f"goal: in {self.frames_with_goal} frames, found in {self.goals_found} "
            f"({pct(f['goal_detection_rate'])}); a false goal in {self.false_goal_frames} "
            f"frames, {self.false_goal_in_frames_without_goal} of them among the "
            f"{self.frames_without_goal} without a goal "
            f"({pct(f['false_goal_rate_without_goal'])})",
        ]
        if self.why:
            lines.append("why (index-image pixels; vision/evaluation/miss_reasons.py):")
            for item in self.reasons():
                where = item["file"] + ("" if item["index"] is None else f"#{item['index']}")
                what = item["kind"].replace("_", " ")
                if "colour" in item:
                    what += f" {item['colour']}"
                if "label" in item:
                    what += f" at {item['label']}"
                lines.append(f"  {where}: {what}: {item['rule']} {item.get('measures', '')}")
            for kind, counts in rule_counts(self.reasons()).items():
                listed = ", ".join(f"{rule} {n}" for rule, n in counts.items())
                lines.append(f"  {kind.replace('_', ' ')}s by rule: {listed}")
        return "\n".join(lines)


def evaluate_frames(
    pipeline: Pipeline,
    directory: str | Path,
    progress: Any = None,
    labels: list[LabelledFrame] | None = None,
    why: bool = False,
) -> LabelledEvaluation:
    """Run ``pipeline`` on every labelled frame of ``directory`` and score the ball
    (``labels``: the directory's, or some of them, when the caller has read them already;
    ``why``: keep the reasons for each miss and false detection)."""
    directory = Path(directory)
    labels = load_labels(directory) if labels is None else labels
    known = set(pipeline.config.names)
    for frame in labels:
        unknown = sorted(set(frame.goals or ()) - known)
        if unknown:
            raise VisionError(
                f"{directory / LABELS_FILE}, {frame.file}: goal colour {unknown[0]!r} is not a "
                f"colour class of the config ({', '.join(sorted(known))})"
            )
    ev = LabelledEvaluation(str(directory), why=why)
    ball_mask = pipeline.config.colour(pipeline.profile.ball.colour).mask
    for frame, yuyv in iter_frames(directory, labels):
        detections = pipeline.process(yuyv, keep_index=why)
        # index pixels per frame pixel: 1/2 for a subsampled frame, 1 at native resolution
        scale = 1.0 / subsampling(yuyv.shape[1] // 2, pipeline.profile.index_width)
        ev.frames += 1
        ev.pipeline_ms.append(sum(detections.timings_ms.values()))
        balls = [(b.x * scale, b.y * scale, max(b.r * scale, 2.0), b.full) for b in frame.balls]
        # Per frame, not per ball: the pipeline reports one ball (a field has one), so a
        # frame showing two counts once, found when the ball reported is either.
        ev.balls_full += any(b[3] for b in balls)
        if not balls:
            ev.frames_without_ball += 1
        ball = detections.ball
        right = None
        if ball is not None:
            hit = [b for b in balls if math.dist(ball.centre, b[:2]) <= b[2]]
            right = bool(hit)
            if hit:
                if any(b[3] for b in hit):
                    ev.balls_found += 1
                ev.centre_errors.append(math.dist(ball.centre, hit[0][:2]))
            else:
                ev.false_balls += 1
                ev.false_in_frames_without_ball += not balls
        reported_goals = sorted({g.colour for g in detections.goals})
        if frame.goals is not None:
            shown = set(frame.goals)
            if shown:
                ev.frames_with_goal += 1
                ev.goals_found += bool(shown & set(reported_goals))
            else:
                ev.frames_without_goal += 1
            # A goal of a colour not shown is false, in any labelled frame; counted per frame.
            false = bool(set(reported_goals) - shown)
            ev.false_goal_frames += false
            ev.false_goal_in_frames_without_goal += false and not shown
        ev.records.append(
            {
                "file": frame.file,
                "index": frame.index,
                "balls": [[round(v, 2) for v in b[:3]] for b in balls],
                "reported": None if ball is None else [round(c, 2) for c in ball.centre],
                "right": right,
                "goals": None if frame.goals is None else list(frame.goals),
                "reported_goals": reported_goals,
            }
        )
        if why:
            assert detections.index is not None
            ev.records[-1]["why"] = explain_frame(
                detections, detections.index, balls, frame.goals, ball_mask
            )
        if progress is not None:
            progress.update()
    return ev
