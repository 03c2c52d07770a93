"""``vision run``: the pipeline on a camera, a line (or JSON object) per frame, and the frame
rate."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import hal
from common.commandline import positive_int
from vision.camera_fit import add_force_option
from vision.cli.options import (
    DEFAULT_CAMERA,
    add_foxglove_options,
    add_head_option,
    add_profile_option,
    apply_config,
    camera_pose,
    load_config_or_default,
)
from vision.errors import VisionError

if TYPE_CHECKING:  # the pipeline is imported when a command runs, not to build the parser
    from vision.config import Config
    from vision.pipeline import Detections


def _describe(sequence: int, detections: Detections) -> str:
    parts = [f"frame {sequence:4d}:"]
    ball = detections.ball
    if ball is None:
        parts.append("no ball")
    else:
        how = "tracked" if ball.tracked else "ball"
        where = f"{how} ({ball.centre[0]:.1f}, {ball.centre[1]:.1f}) r {ball.radius:.1f}"
        if ball.position_m is not None:
            where += f" at ({ball.position_m[0]:.2f}, {ball.position_m[1]:.2f}) m"
        elif ball.distance_m is not None:
            where += f" {ball.distance_m:.2f} m away"
        parts.append(where)
    for goal in detections.goals:
        where = (
            f"| {goal.colour} goal, {len(goal.posts)} post"
            f"{'s' if len(goal.posts) > 1 else ''} at ({goal.centre[0]:.1f}, "
            f"{goal.centre[1]:.1f})"
        )
        if goal.distance_m is not None and goal.bearing_rad is not None:
            where += (
                f" {goal.distance_m:.2f} m away, bearing {math.degrees(goal.bearing_rad):.1f} deg"
            )
        parts.append(where)
    parts.append(
        f"| {len(detections.line_points)} line points "
        f"| {sum(detections.timings_ms.values()):.3f} ms"
    )
    return " ".join(parts)


def _save_painted(path: Path, detections: Detections, config: Config) -> None:
    from PIL import Image

    from vision.painting import paint_detections

    assert detections.index is not None, "the pipeline keeps each frame's index image"
    Image.fromarray(paint_detections(detections.index, detections, config)).save(path)


def _run(args: argparse.Namespace) -> int:
    import statistics

    from vision.pipeline import Pipeline

    config = load_config_or_default(args.config)
    pipeline = Pipeline(config, args.profile)
    out = Path(args.save_painted) if args.save_painted else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    pipeline_ms, seen = [], 0
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        camera = stack.enter_context(hal.open_camera(args.camera))
        board = None
        if args.rtdb is not None:
            from vision.rtdb_board import TeamBoard

            board = TeamBoard(args.rtdb)
            stack.callback(board.close)
        apply_config(camera, config, args)
        live = None
        if args.foxglove is not None:
            from vision.serve.foxglove_live import FoxgloveLive

            live = stack.enter_context(
                FoxgloveLive(
                    config, pipeline.profile.index_width, args.foxglove_host, args.foxglove
                )
            )
            print(f"vision run: Foxglove on {live.url}", file=sys.stderr, flush=True)
        for _ in range(args.frames):
            try:
                frame = camera.capture()
            except hal.EndOfRecording:
                break  # a replayed recording shorter than --frames
            pose = camera_pose(frame, args.head)
            keep = out is not None or live is not None
            detections = pipeline.process(frame.yuyv, pose, keep_index=keep)
            if live is not None:
                assert detections.index is not None
                if not frame.yuyv.flags.owndata:  # a driver buffer the next capture reuses
                    frame = replace(frame, yuyv=frame.yuyv.copy())
                live.offer(frame, detections, detections.index.copy())
            pipeline_ms.append(sum(detections.timings_ms.values()))
            seen += detections.ball is not None
            mate = None
            if board is not None:
                board.publish(detections, pose, pipeline.intrinsics)
                mate = board.team_ball() if detections.ball is None else None
            if args.json:
                record = {"sequence": frame.sequence, **detections.to_json()}
                if mate is not None:
                    record["team_ball"] = {
                        "agent": mate.agent,
                        "age_ms": round(mate.age_ms, 1),
                        "position_m": [round(c, 3) for c in mate.position_m],
                    }
                print(json.dumps(record))
            else:
                line = _describe(frame.sequence, detections)
                if mate is not None:
                    line += (
                        f"; agent {mate.agent} sees the ball {mate.age_ms:.0f} ms ago at "
                        f"{mate.position_m[0]:.2f}, {mate.position_m[1]:.2f} m from its feet"
                    )
                print(line)
            if out is not None:
                _save_painted(out / f"painted_{frame.sequence:04d}.png", detections, config)
    elapsed = time.perf_counter() - start
    if not pipeline_ms:
        raise VisionError(f"{args.camera} gave no frames")
    median = statistics.median(pipeline_ms)
    frames = len(pipeline_ms)
    summary = (
        f"{frames} frames from {args.camera}: ball in {seen}; pipeline "
        f"{median:.3f} ms median per frame ({1e3 / median:.0f} frames/s); "
        f"{frames / elapsed:.1f} frames/s with capture"
    )
    print(summary, file=sys.stderr if args.json else sys.stdout)
    return 0


def add_command(commands: Any) -> None:
    """``vision run``: the pipeline on a camera, a line (or JSON object) per frame."""
    run_command = commands.add_parser("run", help="run the vision pipeline: detections, frame rate")
    run_command.add_argument(
        "--camera", default=DEFAULT_CAMERA, help=f"camera URI (default {DEFAULT_CAMERA})"
    )
    run_command.add_argument("--config", help="config file (default: the packaged one)")
    add_profile_option(run_command)
    run_command.add_argument(
        "--frames", type=positive_int, default=30, help="number of frames (default 30)"
    )
    run_command.add_argument(
        "--save-painted",
        metavar="DIR",
        help="save each frame's painted index image with markers here",
    )
    add_head_option(
        run_command,
        "the NAO's head joints in degrees (yaw left, pitch down positive), for ground "
        "positions relative to the robot (default: the joints a simulated robot reports)",
    )
    run_command.add_argument("--json", action="store_true", help="one JSON object per frame")
    run_command.add_argument(
        "--rtdb",
        type=positive_int,
        metavar="AGENT",
        help="publish the detections to the robot's real-time database as agent AGENT, and "
        "report a team-mate's ball while this robot's is lost",
    )
    add_foxglove_options(run_command)
    add_force_option(run_command)
    run_command.set_defaults(run=_run)
