"""The ``bioloid`` command.

``bioloid run``        Micro-Rato rounds one and two: in simulation by default (closed loop:
                       simulated webcam, emulated servos, walking model), or on a robot with
                       ``--camera URI --servos PORT``; exits 0 when the runs ran, whatever
                       their outcome, 1 when one could not (a dead bus, a missing camera)
``bioloid eval``       detection scores of posts, beacon and false posts on simulated mazes
``bioloid emulate``    an emulated AX-12A bus on a pseudo-terminal, for any Dynamixel tool

Errors are one line on stderr and a non-zero exit status.
"""

from __future__ import annotations

import argparse
import json
import signal
import statistics
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from common.commandline import positive_int, run
from hal.servo import ServoError
from vision.camera_fit import add_force_option

if TYPE_CHECKING:
    from bioloid.run import RunResult


def _ids(text: str) -> list[int]:
    try:
        ids = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        ids = []
    if not ids or any(not 0 <= i <= 253 for i in ids) or len(set(ids)) != len(ids):
        raise argparse.ArgumentTypeError(
            f"expected distinct servo ids 0..253 separated by commas, e.g. 1,2,3; got {text!r}"
        )
    return ids


def _seeds(text: str) -> list[int]:
    """``1-20`` or ``3,5,8``."""
    try:
        if "-" in text:
            lo, hi = (int(p) for p in text.split("-", 1))
            seeds = list(range(lo, hi + 1))
        else:
            seeds = [int(p) for p in text.split(",")]
    except ValueError:
        seeds = []
    if not seeds or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"expected seeds like 1-20 or 3,5,8; got {text!r}")
    return seeds


def _emulate(args: argparse.Namespace) -> int:
    from hal.emulated.dynamixel import EmulatedServoBus
    from hal.robot_description import load_robot_description

    ids = args.ids
    if ids is None:
        from bioloid.run import robot_description_path

        ids = load_robot_description(args.robot or robot_description_path()).ids
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    # Its own process, serving other programs: poll while busy so a flushing host loses nothing.
    with EmulatedServoBus(ids, spin_s=0.05) as bus:
        print(
            f"emulated AX-12A servos {', '.join(map(str, ids))} on {bus.port} "
            "(Protocol 1.0, 1 Mbps); Ctrl-C stops",
            flush=True,
        )
        try:
            while not stop.wait(0.2):
                pass
        except KeyboardInterrupt:
            pass
    return 0


def _run(args: argparse.Namespace) -> int:
    from bioloid.run import run_robot
    from bioloid.simulated_run import run_maze

    if (args.camera is None) != (args.servos is None):
        raise ServoError(
            "give both --camera and --servos to run a robot, or neither to run in simulation"
        )
    if args.camera is not None:
        result = run_robot(
            args.camera,
            args.servos,
            record=args.record,
            force=args.force,
            max_steps=args.max_steps,
            rtdb=args.rtdb,
        )
        print(json.dumps(result.as_dict()) if args.json else result.summary())
        if args.plot is not None:
            _plot(result, args.plot)
        return 0
    seeds = args.seeds or [args.seed]
    if args.record and len(seeds) > 1:
        raise ServoError("--record keeps the frames of one run: give one --seed")
    results, failed = [], []
    for seed in seeds:
        try:
            result = run_maze(seed, record=args.record, max_steps=args.max_steps, rtdb=args.rtdb)
        except ServoError as exc:  # one maze's bus failure does not end the others
            failed.append(seed)
            print(f"maze {seed}: could not run: {exc}", file=sys.stderr, flush=True)
            continue
        results.append(result)
        print(json.dumps(result.as_dict()) if args.json else result.summary(), flush=True)
        if args.plot is not None:
            _plot(result, _plot_path(args.plot, seed, len(seeds) > 1))
    if len(results) + len(failed) > 1:
        print(batch_summary(results, failed), file=sys.stderr if args.json else sys.stdout)
    # Completed runs are a success whatever their outcome; one that could not run is not.
    return 1 if failed else 0


def _plot_file(text: str) -> str:
    """A plot file that can be written, refused before any run spends minutes on it."""
    target = Path(text)
    if target.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise argparse.ArgumentTypeError(f"expected a .png, .svg or .pdf file; got {text!r}")
    if not target.parent.is_dir():
        raise argparse.ArgumentTypeError(f"no directory {str(target.parent)!r} for {text!r}")
    return text


def _plot_path(path: str, seed: int, several: bool) -> str:
    """``run.png`` for one maze, ``run-7.png`` and so on for several."""
    if not several:
        return path
    target = Path(path)
    return str(target.with_name(f"{target.stem}-{seed}{target.suffix}"))


def _plot(result: RunResult, path: str) -> None:
    from bioloid.plot import plot_run

    written = plot_run(result, path)
    print(f"plot of maze {result.seed}: {written}", file=sys.stderr, flush=True)


def batch_summary(results: list[RunResult], failed: list[int]) -> str:
    """One line over several runs: outcomes, median time to the beacon, bumps, pose error."""
    reached = [r for r in results if r.reached_beacon]
    times = [r.beacon_time_s for r in reached if r.beacon_time_s is not None]
    parts = [
        f"{len(results)} mazes: beacon reached in {len(reached)}, back in the start area in "
        f"{sum(r.returned for r in results)}"
    ]
    if times:
        parts.append(f"median time to the beacon {statistics.median(times):.0f} s")
    if results:
        bumps = [r.bumps for r in results]
        median = statistics.median(bumps)
        parts.append(f"wall bumps per run: median {median:.0f}, most {max(bumps)}")
        errors = [r.final_pose_error_m for r in results if r.final_pose_error_m is not None]
        if errors:
            parts.append(f"median final pose error {statistics.median(errors):.2f} m")
    summary = ", ".join(parts)
    if failed:
        summary += f"; {len(failed)} could not run ({', '.join(map(str, failed))})"
    return summary


def _eval(args: argparse.Namespace) -> int:
    from bioloid.evaluate import score_detection

    score = score_detection(args.seeds, args.frames)
    figures = score.as_dict()
    if args.json:
        print(json.dumps({k: round(v, 3) for k, v in figures.items()}))
        return 0
    print(
        f"{figures['frames']} frames of {len(args.seeds)} mazes: posts found and identified in "
        f"{figures['post_found_percent']:.1f} % of {figures['posts_visible']} half-visible "
        f"sightings (farthest {figures['farthest_post_found_m']:.1f} m); beacon "
        f"{figures['beacon_found_percent']:.1f} % of {figures['beacon_visible']}; frames with a "
        f"false post {figures['false_post_frames_percent']:.1f} %, with a false beacon "
        f"{figures['false_beacon_frames_percent']:.1f} %"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="bioloid", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run_command = commands.add_parser("run", help="Micro-Rato rounds one and two")
    run_command.add_argument("--camera", help="camera URI of a robot (with --servos)")
    run_command.add_argument("--servos", help="servo bus port of a robot, e.g. /dev/ttyUSB0")
    run_command.add_argument("--seed", type=int, default=1, help="simulated maze (default 1)")
    run_command.add_argument("--seeds", type=_seeds, help="several mazes, e.g. 1-20")
    run_command.add_argument(
        "--record", help="keep the frames and what the robot believed in an MCAP file"
    )
    run_command.add_argument(
        "--plot",
        type=_plot_file,
        help="draw the arena, the true and believed paths and the map (.png/.svg/.pdf)",
    )
    run_command.add_argument(
        "--max-steps",
        type=positive_int,
        default=500,
        help="steps a round may take before it counts as failed (default 500)",
    )
    run_command.add_argument(
        "--rtdb",
        action="store_true",
        help="publish the posts, beacon, wall feet and pose to the robot's real-time database",
    )
    add_force_option(run_command)
    run_command.add_argument("--json", action="store_true", help="one JSON object per run")
    run_command.set_defaults(run=_run)

    evaluation = commands.add_parser("eval", help="detection scores on simulated mazes")
    evaluation.add_argument("--seeds", type=_seeds, default=_seeds("1-20"), help="default 1-20")
    evaluation.add_argument(
        "--frames", type=positive_int, default=30, help="frames per maze (default 30)"
    )
    evaluation.add_argument("--json", action="store_true", help="print one JSON object")
    evaluation.set_defaults(run=_eval)

    emulate = commands.add_parser("emulate", help="an emulated AX-12A bus on a pty")
    group = emulate.add_mutually_exclusive_group()
    group.add_argument("--ids", type=_ids, help="servo ids, e.g. 1,2,3 (default: the robot's)")
    group.add_argument("--robot", help="robot description whose servos to emulate")
    emulate.set_defaults(run=_emulate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return run(build_parser(), argv)


if __name__ == "__main__":
    raise SystemExit(main())
