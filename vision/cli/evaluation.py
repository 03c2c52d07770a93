"""``vision eval``: the pipeline scored on a simulated scenario against its ground truth, or on
a team's own labelled frames (``--frames DIR``)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from common.commandline import positive_int
from vision.cli.options import image_size, load_config_or_default
from vision.errors import VisionError


def frames_or_directory(text: str) -> int | Path:
    """``--frames`` of ``vision eval``: a count of simulated frames, or a directory of labelled
    frames (anything that is not a whole number; write ``./30`` for a directory named 30)."""
    if text.strip().isdigit():
        return positive_int(text)
    return Path(text)


def _eval_frames(args: argparse.Namespace, directory: Path) -> int:
    from tqdm import tqdm

    from vision.evaluation.labelled import evaluate_frames, load_labels
    from vision.pipeline import Pipeline

    labels = load_labels(directory)  # checked before the slow part: the pipeline's build
    pipeline = Pipeline(load_config_or_default(args.config), args.profile, track=False)
    with tqdm(total=len(labels), unit="frame", disable=not sys.stderr.isatty()) as progress:
        result = evaluate_frames(pipeline, directory, progress, labels, why=args.why)
    print(json.dumps(result.figures()) if args.json else result.report())
    return 0


def _eval(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from hal.sim.scenarios import SCENARIO_NAMES, make_scenario
    from vision.evaluation.evaluate import evaluate
    from vision.pipeline import Pipeline

    if isinstance(args.frames, Path):
        if args.scenario or args.plot or args.sensor or args.size:
            raise VisionError(
                "--frames DIR scores labelled frames: --scenario, --sensor, --size and "
                "--plot are for the simulator"
            )
        return _eval_frames(args, args.frames)
    if args.why:
        raise VisionError("--why explains misses on labelled frames: give --frames DIR")
    if args.scenario is None:
        raise VisionError("give --scenario NAME (the simulator) or --frames DIR (labelled frames)")
    if args.scenario not in SCENARIO_NAMES:
        raise VisionError(f"unknown scenario {args.scenario!r}; known: {', '.join(SCENARIO_NAMES)}")
    frames = args.frames or make_scenario(args.scenario, args.seed).length
    pipeline = Pipeline(
        load_config_or_default(args.config), args.profile, track=not args.no_tracking
    )
    uri = f"sim://spl?scenario={args.scenario}&seed={args.seed}"
    if args.sensor:
        uri += f"&sensor={args.sensor}"
    if args.size:
        uri += "&width={}&height={}".format(*args.size)
    with tqdm(
        total=frames, unit="frame", disable=not sys.stderr.isatty(), desc=args.scenario
    ) as progress:
        result = evaluate(pipeline, uri, frames, progress)
    print(json.dumps(result.figures()) if args.json else result.report())
    if args.plot:
        from vision.plots import plot_evaluation

        plot_evaluation(result.scenario, result.by_distance, args.plot)
        print(f"plotted detection against distance to {args.plot}", file=sys.stderr)
    return 0


def add_command(commands: Any) -> None:
    """``vision eval``: the pipeline scored on a scenario or on labelled frames."""
    evaluation = commands.add_parser("eval", help="score the pipeline on a simulated scenario")
    evaluation.add_argument("--scenario", help="static-ball, ball-toward, ... (the simulator)")
    evaluation.add_argument("--seed", type=int, default=1, help="scenario seed (default 1)")
    evaluation.add_argument(
        "--frames",
        type=frames_or_directory,
        metavar="N|DIR",
        help="N: simulated frames (default: the scenario's length); DIR: score your own "
        "labelled frames instead (DIR/labels.json, see the README)",
    )
    evaluation.add_argument(
        "--sensor", help="sensor model: default or nao-v3 (default: the scenario's own)"
    )
    evaluation.add_argument(
        "--size",
        type=image_size,
        metavar="WxH",
        help="simulated frames' size: 640x480 (default), 320x240 (the NAO V3's QVGA mode, "
        "classified at every pixel) or 160x120",
    )
    evaluation.add_argument("--config", help="config file (default: the packaged one)")
    evaluation.add_argument("--profile", default="nao-soccer", help="detection profile")
    evaluation.add_argument(
        "--no-tracking", action="store_true", help="score raw detections, without the ball tracker"
    )
    evaluation.add_argument("--json", action="store_true", help="print one JSON object")
    evaluation.add_argument(
        "--why",
        action="store_true",
        help="with --frames DIR: for each missed and false ball and goal, the nearest "
        "candidate, the rule that decided it and what it measured",
    )
    evaluation.add_argument(
        "--plot", metavar="FILE", help="draw detection rate and error against ball distance"
    )
    evaluation.set_defaults(run=_eval)
