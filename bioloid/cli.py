"""The ``bioloid`` command.

``bioloid run``        Micro-Rato rounds one and two: in simulation by default (closed loop:
                       simulated webcam, emulated servos, walking model), or on a robot with
                       ``--camera URI --servos PORT``
``bioloid eval``       detection scores of posts, beacon and false posts on simulated mazes
``bioloid emulate``    an emulated AX-12A bus on a pseudo-terminal, for any Dynamixel tool

Errors are one line on stderr and a non-zero exit status.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from collections.abc import Sequence

from hal.servo import ServoError
from vision.commandline import add_force_option, positive_int, run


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
    from hal.robot import load_robot_description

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
        result = run_robot(args.camera, args.servos, record=args.record, force=args.force)
        print(json.dumps(vars(result)) if args.json else result.summary())
        return 0 if result.returned else 1
    seeds = args.seeds or [args.seed]
    if args.record and len(seeds) > 1:
        raise ServoError("--record keeps the frames of one run: give one --seed")
    results, failed = [], []
    for seed in seeds:
        try:
            result = run_maze(seed, record=args.record)
        except ServoError as exc:  # one maze's bus failure does not end the others
            failed.append(seed)
            print(f"maze {seed}: could not run: {exc}", file=sys.stderr, flush=True)
            continue
        results.append(result)
        print(json.dumps(vars(result)) if args.json else result.summary(), flush=True)
    if len(results) + len(failed) > 1:
        reached = [r for r in results if r.reached_beacon]
        times = sorted(r.beacon_time_s for r in reached)
        median = f", median time to the beacon {times[len(times) // 2]:.0f} s" if times else ""
        summary = (
            f"{len(results)} mazes: beacon reached in {len(reached)}, back in the start "
            f"area in {sum(r.returned for r in results)}{median}"
        )
        if failed:
            summary += f"; {len(failed)} could not run ({', '.join(map(str, failed))})"
        print(summary, file=sys.stderr if args.json else sys.stdout)
    return 0 if results and not failed and all(r.returned for r in results) else 1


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
    run_command.add_argument("--record", help="keep the frames in an MCAP file")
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
