"""The detectors on real frames: each field calibrated as a user would, then scored.

Takes a folder of labelled frames (``labels.json``, the format of ``vision eval --frames``)
whose files lie in one subfolder per field (``A/...``, ``B/...``), and optionally a
``calibration.json`` naming, per field and goal colour, rectangles inside a goal post::

    {"fields": {"A": {"yellow": [{"file": "A/x.NBFRM", "rect": [x0, y0, x1, y1]}], ...}}}

Per field, the README's calibration steps 4 to 7 are scripted on that field's own frames
(``vision.evaluation.scripted_calibration``: auto field and auto white on the frame that shows the
carpet most plainly, auto ball with a click on the first fully visible ball, shift-clicks on
the ball pixels still missed there and in the frames with the ball in the deepest shadow and
furthest away, a rectangle dragged inside one post of each colour), starting from the
packaged configuration, and every labelled frame of the field is scored (``vision eval
--frames``, no tracking: the frames are unrelated). Then the venue calibration: the one made
on the first field, scored on every other field as it is, and with that field's carpet and
lines read again (*auto: field* and *auto: white* on the plainest of the frames its own
calibration froze, no click: ``reread_carpet``). Then *auto: all*
(``vision.serve.auto_calibration``) per field: every class from the field's first frame that
shows a fully visible ball and a goal, with no click and no rectangle (``--auto-frames``:
pressed on each such frame too, the median and range of what each press gets). And the packaged
configuration with no calibration.
Printed per row: balls found (fully visible ones), frames with a false ball, frames with a
goal in which one was seen, frames with a false goal, and the ``--why`` counts per rule of
each miss and false detection.

The frames of RoboCup 2009 in Graz this was developed on are public (the BURST team's
repository) but not redistributed: point it at your own labelled frames.

Then what each stage costs at the frames' own resolution and at half of it (``index_width``
of the profile), frame by frame alternately on the same frames, with the machine's cores and
CPU (a shared machine's figures drift: compare the two of one run).

Run: python benchmarks/real_frames.py DIR [--ball-frames N] [--timing-passes N] [--save DIR]
[--auto-frames N] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from hal.host import describe
from vision.config import Config, default_config, save_config
from vision.errors import VisionError
from vision.evaluation.labelled import (
    LabelledEvaluation,
    LabelledFrame,
    evaluate_frames,
    iter_frames,
    load_labels,
)
from vision.evaluation.miss_reasons import rule_counts
from vision.evaluation.scripted_calibration import (
    BallFrame,
    PostRegion,
    calibrate,
    choose_ball_frames,
    reread_carpet,
)
from vision.pipeline import Pipeline
from vision.profile import load_profile
from vision.serve.auto_calibration import propose_all
from vision.serve.live_calibration import LiveCalibration

#: What issue 27 asks of every field.
TARGETS = {"balls": 0.95, "false_balls": 0.02, "goals": 0.95, "false_goals": 0.02}


def field_of(frame: LabelledFrame) -> str:
    """A frame's field: the first folder of its path (``"."`` for one at the top)."""
    parts = Path(frame.file).parts
    return parts[0] if len(parts) > 1 else "."


def _calibration_file(directory: Path) -> dict[str, Any]:
    path = directory / "calibration.json"
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
        fields = data["fields"]
        assert isinstance(fields, dict)
        return fields
    except (json.JSONDecodeError, KeyError, TypeError, AssertionError):
        raise VisionError(f'{path}: expected {{"fields": {{FIELD: {{COLOUR: [...]}}}}}}') from None


def frozen_frames(
    directory: Path,
    frames: Sequence[LabelledFrame],
    regions: dict[str, Any],
    ball_frames: int,
) -> tuple[list[BallFrame], list[PostRegion]]:
    """The frames a user freezes on one field: those with a fully visible ball the clicks go
    to (``choose_ball_frames``) and each goal colour's first rectangle in its frame."""
    with_ball = [f for f in frames if any(b.full for b in f.balls)]
    if not with_ball:
        raise VisionError("a field needs a frame with a fully visible ball to calibrate on")
    every = [
        BallFrame(yuyv, tuple((b.x, b.y, b.r) for b in f.balls if b.full))
        for f, yuyv in iter_frames(directory, with_ball)
    ]
    shots = choose_ball_frames(every, ball_frames)
    posts = []
    for colour, rects in regions.items():
        if not rects:
            continue
        first = rects[0]
        ((_, yuyv),) = iter_frames(directory, [LabelledFrame(first["file"], None, ())])
        posts.append(PostRegion(colour, yuyv, tuple(first["rect"])))
    return shots, posts


def _roles() -> dict[str, str]:
    profile = load_profile("nao-soccer")
    return {
        "field": profile.field_colour,
        "white": profile.lines.colour,
        "ball": profile.ball.colour,
    }


def _all_frozen(shots: Sequence[BallFrame], posts: Sequence[PostRegion]) -> list[BallFrame]:
    """Every frame of a field's calibration: the ball's and the posts' (``frozen_frames``)."""
    return [*shots, *(BallFrame(p.yuyv, ()) for p in posts)]


def calibrate_field(
    shots: Sequence[BallFrame], posts: Sequence[PostRegion]
) -> tuple[Config, int, list[str]]:
    """The scripted calibration on one field's frozen frames (``frozen_frames``): the config,
    the frames it used and its steps."""
    # The field on the plainest of the frames the user has frozen anyway: at most five in all
    done = calibrate(
        default_config(), shots, posts, _roles(), field_frames=_all_frozen(shots, posts)
    )
    return done.config, done.frames_used, done.steps


def carpet_reread(venue: Config, shots: Sequence[BallFrame], posts: Sequence[PostRegion]) -> Config:
    """The venue's calibration on another field, its carpet and lines read again there
    (*auto: field*, *auto: white*) on the plainest of the frames its own calibration froze."""
    return reread_carpet(venue, _all_frozen(shots, posts), _roles()).config


def auto_all_frames(frames: Sequence[LabelledFrame]) -> list[LabelledFrame]:
    """A field's frames *auto: all* may be pressed on: those that show a fully visible ball
    and a goal, in order."""
    return [f for f in frames if f.goals and any(b.full for b in f.balls)]


def auto_all_on(directory: Path, frame: LabelledFrame) -> tuple[Config, str, dict[str, str]]:
    """*auto: all* (no click, no rectangle) pressed on one frozen ``frame``: the config, the
    frame's file and what was found for each class."""
    ((frame, yuyv),) = iter_frames(directory, [frame])
    proposal = propose_all(default_config(), load_profile("nao-soccer"), yuyv)
    cal = LiveCalibration(default_config(), None)
    for colour in proposal.classes:
        cal.change(colour)
    return cal.config, frame.file, proposal.found


def auto_all_field(
    directory: Path, frames: Sequence[LabelledFrame]
) -> tuple[Config, str, dict[str, str]] | None:
    """``auto_all_on`` the field's first frame that shows a fully visible ball and a goal, as
    a user freezes one such frame; None when the field has no such frame."""
    shown = auto_all_frames(frames)
    return auto_all_on(directory, shown[0]) if shown else None


def auto_all_spread(
    directory: Path, frames: list[LabelledFrame], most: int
) -> list[dict[str, Any]]:
    """*auto: all* on each of the field's first ``most`` frames it may be pressed on (0: on
    every one), each proposal scored on every frame of the field: one row per frame pressed
    on (how far one press gets depends on the frame the user froze)."""
    shown = auto_all_frames(frames)
    rows = []
    for frame in shown if most == 0 else shown[:most]:
        config, file, _ = auto_all_on(directory, frame)
        rows.append(row(file, score(directory, config, frames)))
    return rows


def _spread(values: list[float | None]) -> str:
    known = sorted(v for v in values if v is not None)
    if not known:
        return "n/a"
    return f"{100 * statistics.median(known):.1f} % ({100 * known[0]:.1f}-{100 * known[-1]:.1f})"


def score(directory: Path, config: Config, frames: list[LabelledFrame]) -> LabelledEvaluation:
    pipeline = Pipeline(config, "nao-soccer", track=False)
    return evaluate_frames(pipeline, directory, labels=frames, why=True)


def row(name: str, ev: LabelledEvaluation) -> dict[str, Any]:
    f = ev.figures()
    return {
        "row": name,
        "frames": ev.frames,
        "balls": f["ball_detection_rate"],
        "balls_found": ev.balls_found,
        "balls_full": ev.balls_full,
        "false_balls": f["false_balls_per_frame"],
        "goals": f["goal_detection_rate"],
        "frames_with_goal": ev.frames_with_goal,
        "false_goals": None if not ev.frames else ev.false_goal_frames / ev.frames,
        "why": rule_counts(ev.reasons()),
        "pipeline_ms_median": f["pipeline_ms_median"],
    }


def _pct(x: float | None) -> str:
    return "  n/a " if x is None else f"{100 * x:5.1f}%"


def _meets(r: dict[str, Any]) -> str:
    ok = (
        (r["balls"] is None or r["balls"] >= TARGETS["balls"])
        and r["false_balls"] <= TARGETS["false_balls"]
        and (r["goals"] is None or r["goals"] >= TARGETS["goals"])
        and r["false_goals"] <= TARGETS["false_goals"]
    )
    return "yes" if ok else "no"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory", type=Path, help="labelled frames, one subfolder per field")
    parser.add_argument(
        "--ball-frames",
        type=int,
        default=3,
        help="frames with a fully visible ball the calibration clicks on (default 3)",
    )
    parser.add_argument(
        "--timing-passes",
        type=int,
        default=3,
        help="passes over the frames timing each stage at both index resolutions (0: none)",
    )
    parser.add_argument(
        "--save",
        type=Path,
        metavar="DIR",
        help="write each field's calibration to DIR/FIELD.toml, its auto: all proposal to "
        "DIR/FIELD-auto.toml and the venue's with its carpet read again to "
        "DIR/FIELD-from-FIRST.toml (for vision eval --config)",
    )
    parser.add_argument(
        "--auto-frames",
        type=int,
        default=1,
        metavar="N",
        help="also press auto: all on each of a field's first N frames that show a ball and a "
        "goal (0: every one) and print the median and range of the figures (default 1: only "
        "the first, as the table's row)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.auto_frames < 0:
        parser.error("--auto-frames: give 0 (every frame) or more")
    try:
        labels = load_labels(args.directory)
        regions = _calibration_file(args.directory)
        fields: dict[str, list[LabelledFrame]] = {}
        for frame in labels:
            fields.setdefault(field_of(frame), []).append(frame)
        rows, venue = [], None
        frozen = {}
        for name, frames in fields.items():
            frozen[name] = frozen_frames(
                args.directory, frames, regions.get(name, {}), args.ball_frames
            )
            config, used, steps = calibrate_field(*frozen[name])
            if args.save is not None:
                args.save.mkdir(parents=True, exist_ok=True)
                save_config(config, args.save / f"{name}.toml")
            venue = venue or (name, config)
            r = row(
                f"field {name}, its own calibration ({used} frames)",
                score(args.directory, config, frames),
            )
            r["steps"] = steps
            rows.append(r)
        assert venue is not None
        found_by_auto = {}
        for name, frames in fields.items():
            auto = auto_all_field(args.directory, frames)
            if auto is not None:
                config, file, found = auto
                found_by_auto[name] = {"frame": file, **found}
                if args.save is not None:
                    save_config(config, args.save / f"{name}-auto.toml")
                rows.append(
                    row(
                        f"field {name}, auto: all on one frame",
                        score(args.directory, config, frames),
                    )
                )
        for name, frames in fields.items():
            if name == venue[0]:
                continue
            reread = carpet_reread(venue[1], *frozen[name])
            if args.save is not None:
                save_config(reread, args.save / f"{name}-from-{venue[0]}.toml")
            for label, config in (
                (f"field {venue[0]}'s calibration", venue[1]),
                (f"{venue[0]}'s, carpet read on {name}", reread),
            ):
                rows.append(row(f"field {name}, {label}", score(args.directory, config, frames)))
        rows.append(
            row("all fields, packaged config", score(args.directory, default_config(), labels))
        )
        spread = {}
        if args.auto_frames != 1:
            for name, frames in fields.items():
                spread[name] = auto_all_spread(args.directory, frames, args.auto_frames)
        assert venue is not None
        timing = stage_times(args.directory, venue[1], labels, args.timing_passes)
    except VisionError as exc:
        print(f"real_frames: {exc}", file=sys.stderr)
        return 1
    if args.json:
        out = {"directory": str(args.directory), "targets": TARGETS, "rows": rows}
        out["auto_all"] = found_by_auto
        if spread:
            out["auto_all_each_frame"] = spread
        print(json.dumps({**out, "stage_ms_median": timing, "machine": describe()}))
        return 0
    print(f"{args.directory}: {len(labels)} labelled frames, fields {', '.join(fields)}")
    print(
        "targets: balls >= 95 %, false balls <= 2 % of frames, goals >= 95 %, "
        "false goals <= 2 % of frames"
    )
    print(
        f"{'':48s} {'balls found':>16s} {'false ball':>10s} {'goals seen':>16s} "
        f"{'false goal':>10s}  met"
    )
    for r in rows:
        print(
            f"{r['row']:48s} {_pct(r['balls'])} ({r['balls_found']:2d}/{r['balls_full']:2d})"
            f" {_pct(r['false_balls']):>10s} {_pct(r['goals'])} (of {r['frames_with_goal']:3d})"
            f" {_pct(r['false_goals']):>10s}  {_meets(r)}"
        )
    print("auto: all, one frame a field, no click (what it found for each class):")
    for name, found in found_by_auto.items():
        print(
            f"  field {name}, {found['frame']}: "
            + "; ".join(f"{k} {v}" for k, v in found.items() if k != "frame")
        )
    if spread:
        print("auto: all on each frame it may be pressed on, median (range) over those frames:")
        for name, each in spread.items():
            figures = ", ".join(
                f"{label} {_spread([r[key] for r in each])}"
                for label, key in (
                    ("balls found", "balls"),
                    ("false ball", "false_balls"),
                    ("goals seen", "goals"),
                    ("false goal", "false_goals"),
                )
            )
            print(f"  field {name}, {len(each)} frames: {figures}")
    print("why, per rule (vision eval --frames DIR --why lists each):")
    for r in rows:
        listed = "; ".join(
            f"{kind.replace('_', ' ')}: " + ", ".join(f"{k} {n}" for k, n in counts.items())
            for kind, counts in r["why"].items()
        )
        print(f"  {r['row']}: {listed or 'nothing missed'}")
    if timing:
        print(
            f"cost per frame, median ms ({describe()}; field {venue[0]}'s calibration, the two "
            "resolutions frame by frame alternately, each frame its own buffer):"
        )
        for width, stages in timing.items():
            listed = ", ".join(f"{k} {v:.3f}" for k, v in stages.items())
            print(f"  index {width}: {listed}")
    return 0


def stage_times(
    directory: Path, config: Config, labels: list[LabelledFrame], passes: int
) -> dict[str, dict[str, float]]:
    """Median milliseconds per stage and in all, for each index resolution the profile can
    be asked for on these frames: their own size (``index_width`` their width) and half of
    it (subsampled, as the pipeline did before it classified narrow frames at every pixel)."""
    if passes <= 0:
        return {}
    frames = [yuyv.copy() for _, yuyv in iter_frames(directory, labels)]
    width = frames[0].shape[1] // 2
    base = load_profile("nao-soccer")
    pipelines = {
        f"{w}x{w * 3 // 4}": Pipeline(config, replace(base, index_width=w), track=False)
        for w in (width, width // 2)
    }
    times: dict[str, dict[str, list[float]]] = {name: {} for name in pipelines}
    for pipeline in pipelines.values():
        for frame in frames[:5]:
            pipeline.process(frame)  # compiled and warm
    for _ in range(passes):
        for frame in frames:
            for name, pipeline in pipelines.items():
                found = pipeline.process(frame)
                per = times[name]
                for stage, ms in found.timings_ms.items():
                    per.setdefault(stage, []).append(ms)
                per.setdefault("total", []).append(sum(found.timings_ms.values()))
    return {
        name: {stage: round(statistics.median(v), 4) for stage, v in per.items()}
        for name, per in times.items()
    }


if __name__ == "__main__":
    sys.exit(main())
