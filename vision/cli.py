"""The ``vision`` command.

``vision run``              the vision pipeline on a camera: detections and frame rate
``vision eval``             accuracy of the pipeline on a simulated scenario
``vision capture``          frames from a camera to PNG, with ground truth as JSON
``vision record``           frames from a camera to an MCAP recording (replay: file://FILE)
``vision serve``            the vision loop with its viewer and colour calibration in a browser
``vision config show``      print a configuration file
``vision config convert``   convert a configuration between TOML and binary

Errors are reported as one line on stderr with a non-zero exit status, never a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import hal
from common.commandline import positive_int, run
from vision.camera_fit import add_force_option, apply_config_settings
from vision.config import (
    Config,
    default_config,
    encode,
    encoding_for,
    load_config,
    save_config,
    to_toml,
)
from vision.errors import VisionError

DEFAULT_CAMERA = "sim://spl"
DEFAULT_CAPTURES = "captures"


def _load(path: str | None) -> Config:
    return default_config() if path is None else load_config(path)


def _apply_config(camera: hal.Camera, config: Config, args: argparse.Namespace) -> None:
    """Write the config's camera settings the camera has (``apply_config_settings``)."""
    apply_config_settings(camera, config, force=getattr(args, "force", False))


# --- capture ---------------------------------------------------------------------------------


def _next_free(parent: Path) -> Path:
    """``parent/001``, ``parent/002``, ...: the first that does not exist yet."""
    taken = {p.name for p in parent.iterdir()} if parent.is_dir() else set()
    n = 1
    while f"{n:03d}" in taken:
        n += 1
    return parent / f"{n:03d}"


def _capture(args: argparse.Namespace) -> int:
    from PIL import Image
    from tqdm import tqdm

    from vision.colorspace import yuyv_to_rgb

    out = Path(args.out) if args.out else _next_free(Path(DEFAULT_CAPTURES))
    out.mkdir(parents=True, exist_ok=True)
    if any(out.glob("frame_*.png")):
        raise VisionError(
            f"{out} already holds a capture (frame_*.png); choose another --out or empty it first"
        )
    config = _load(args.config)
    written = 0
    with hal.open_camera(args.camera) as camera:
        if not args.auto:
            _apply_config(camera, config, args)
        progress = tqdm(
            total=args.frames, unit="frame", disable=not sys.stderr.isatty(), desc="capture"
        )
        try:
            for _ in range(args.frames):
                frame = camera.capture()
                stem = out / f"frame_{frame.sequence:04d}"
                Image.fromarray(yuyv_to_rgb(frame.yuyv)).save(f"{stem}.png")
                record = {
                    "sequence": frame.sequence,
                    "timestamp_ns": frame.timestamp_ns,
                    "camera": frame.camera,
                    "settings": frame.settings.as_dict(),
                    "image": f"{stem.name}.png",
                }
                if frame.truth is not None:
                    Image.fromarray(frame.truth.line_mask.astype("uint8") * 255).save(
                        f"{stem}_lines.png"
                    )
                    record["truth"] = frame.truth.to_json()
                    record["line_mask"] = f"{stem.name}_lines.png"
                Path(f"{stem}.json").write_text(json.dumps(record, indent=1) + "\n")
                written += 1
                progress.update()
        finally:
            progress.close()
    print(f"wrote {written} frames from {args.camera} to {out}/")
    return 0


# --- record ----------------------------------------------------------------------------------


def _record(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from vision.detection_recording import DetectionRecorder
    from vision.pipeline import Pipeline

    pipeline = Pipeline(_load(args.config), args.profile)
    with hal.open_camera(args.camera) as camera:
        if args.config:
            _apply_config(camera, pipeline.config, args)
        # Ctrl-C or an error still closes the recorder: the file ends properly with what it has.
        with DetectionRecorder(
            args.out, camera.info, pipeline.config, pipeline.profile.index_width
        ) as recorder:
            progress = tqdm(
                total=args.frames, unit="frame", disable=not sys.stderr.isatty(), desc="record"
            )
            try:
                for _ in range(args.frames):
                    try:
                        frame = camera.capture()
                    except hal.EndOfRecording:
                        break
                    pose = _camera_pose(frame, args.head)
                    recorder.write(frame, pipeline.process(frame.yuyv, pose, keep_index=True))
                    progress.update()
            finally:
                progress.close()
    size_mb = Path(args.out).stat().st_size / 1e6
    print(f"wrote {recorder.frames} frames ({size_mb:.1f} MB) from {args.camera} to {args.out}")
    return 0


def _recording_annotate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from vision.detection_recording import annotate_recording
    from vision.pipeline import Pipeline

    pipeline = Pipeline(_load(args.config), args.profile)
    progress = tqdm(unit="frame", disable=not sys.stderr.isatty(), desc="annotate")
    try:
        written = annotate_recording(args.input, args.output, pipeline, progress)
    finally:
        progress.close()
    print(
        f"wrote {written} frames with their detections to {args.output} "
        f"(Foxglove: image /camera/<camera>/image, annotations /vision/<camera>/annotations)"
    )
    return 0


def _recording_repair(args: argparse.Namespace) -> int:
    from hal.recording import repair_recording

    written, reader = repair_recording(args.input, args.output)
    lost = []
    if reader.damaged_bytes:
        lost.append(f"{reader.damaged_bytes} damaged bytes skipped")
    if reader.skipped_bytes:
        lost.append(f"an unreadable end of {reader.skipped_bytes} bytes")
    print(
        f"wrote {written} frames to {args.output} (complete, indexed)"
        + (f"; {args.input} had {' and '.join(lost)}" if lost else "")
    )
    return 0


# --- serve -----------------------------------------------------------------------------------


def _config_to_edit(path: Path | None) -> Config:
    """The configuration ``vision serve`` starts from: ``path``'s, or the packaged one when
    ``path`` does not exist yet (saving creates it). A path that could never be saved is
    refused now, not after a calibration."""
    if path is None:
        return default_config()
    encoding_for(path)
    if path.exists():
        return load_config(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise VisionError(
            f"{path}: {parent} is not a directory, so a calibration could not be saved"
        )
    print(
        f"vision: {path} does not exist yet: starting from the packaged configuration; "
        "saving on the calibration page creates it",
        file=sys.stderr,
    )
    return default_config()


def _serve(args: argparse.Namespace) -> int:
    import asyncio
    import logging
    import socket

    from common.control_socket import camctl_socket_path
    from vision.pipeline import Pipeline
    from vision.serve.frame_server import FrameServer, make_server, serve_until_stopped
    from vision.serve.live_calibration import LiveCalibration

    logging.basicConfig(level=logging.WARNING, format="vision serve: %(message)s")
    path = Path(args.config) if args.config else None
    config = _config_to_edit(path)
    pipeline = Pipeline(config, args.profile)
    with contextlib.ExitStack() as stack:
        before_frame = None
        if args.rtdb is not None:
            from vision.rtdb_board import TeamBoard

            board = TeamBoard(args.rtdb)
            stack.callback(board.close)

            def before_frame(frame, found, pose) -> None:
                board.publish(found, pose, pipeline.intrinsics)

        also_publish = None
        if args.foxglove is not None:
            from vision.serve.foxglove_live import FoxgloveLive

            live = stack.enter_context(
                FoxgloveLive(
                    config, pipeline.profile.index_width, args.foxglove_host, args.foxglove
                )
            )

            def also_publish(snap) -> None:
                state = {"lut_version": snap.lut_version, "camctl": server.camctl}
                live.offer(snap.frame, snap.detections, snap.index, state)

        server = make_server(
            args.camera,
            pipeline,
            LiveCalibration(config, path),
            max_fps=args.max_fps,
            pose_of=lambda frame: _camera_pose(frame, args.head),
            before_frame=before_frame,
            also_publish=also_publish,
            host=args.host,
            port=args.port,
            record_dir=Path(args.record_dir),
            camctl_socket=None
            if args.no_camctl
            else Path(args.camctl_socket or camctl_socket_path()),
        )
        stack.callback(server.vision.stop)
        assert server.vision.camera is not None
        _apply_config(server.vision.camera, config, args)

        def announce(server: FrameServer) -> None:
            def shown(page: str) -> str:
                url = server.url(page)
                if args.host in ("0.0.0.0", "::"):  # every address: name this machine
                    url = url.replace("127.0.0.1", socket.gethostname(), 1)
                return url

            print(f"vision serve: {args.camera}: viewer on {shown('/')}", flush=True)
            print(f"vision serve: colour calibration on {shown('/calib')}", flush=True)
            if server.labels.source is not None:
                print(f"vision serve: labelling on {shown('/label')}", flush=True)
            if args.foxglove is not None:
                print(f"vision serve: Foxglove on {live.url}", flush=True)
            if server.require_token:
                print(
                    f"vision serve: every page and stream needs the token {server.token}",
                    flush=True,
                )
            print("vision serve: Ctrl-C stops", flush=True)

        asyncio.run(serve_until_stopped(server, announce))
    return 0


# --- run and eval ----------------------------------------------------------------------------


def _describe(sequence: int, detections) -> str:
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


def _save_painted(path: Path, detections, config) -> None:
    from PIL import Image

    from vision.painting import paint_detections

    Image.fromarray(paint_detections(detections.index, detections, config)).save(path)


def head_angles(text: str) -> tuple[float, float]:
    """An ``argparse`` type: ``YAW,PITCH`` in degrees (yaw left, pitch down positive) within
    the NAO's head joint limits; returned in radians."""
    from hal.robots.nao import HEAD_PITCH_LIMITS, HEAD_YAW_LIMIT

    try:
        yaw, pitch = (math.radians(float(v)) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected YAW,PITCH in degrees, for example 0,20; got {text!r}"
        ) from None
    if not (abs(yaw) <= HEAD_YAW_LIMIT and HEAD_PITCH_LIMITS[0] <= pitch <= HEAD_PITCH_LIMITS[1]):
        raise argparse.ArgumentTypeError(
            f"{text!r} is outside the NAO's head joints: yaw within "
            f"±{math.degrees(HEAD_YAW_LIMIT):.1f}, pitch "
            f"{math.degrees(HEAD_PITCH_LIMITS[0]):.1f}..{math.degrees(HEAD_PITCH_LIMITS[1]):.1f}"
        )
    return yaw, pitch


def _camera_pose(frame: hal.Frame, head: tuple[float, float] | None) -> hal.CameraPose | None:
    """The camera's pose in the robot's frame from the head joints, as a NAO computes it: the
    angles given with ``--head``, or else the joints a simulated robot reports with its frame
    (never the simulator's knowledge of where the robot stands). None when neither is known:
    the ball then gets a distance from its size but no ground position."""
    from hal.robots.nao import CAMERAS, head_camera_pose

    if head is None and frame.head is not None:
        head = (frame.head.yaw, frame.head.pitch)
    if head is None:
        return None
    return head_camera_pose(*head, frame.camera if frame.camera in CAMERAS else "lower")


def _run(args: argparse.Namespace) -> int:
    import statistics

    from vision.pipeline import Pipeline

    config = _load(args.config)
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
        _apply_config(camera, config, args)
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
            pose = _camera_pose(frame, args.head)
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


def port_number(text: str) -> int:
    """An ``argparse`` type: a TCP port, 0 (any free one) to 65535."""
    if not (text.isascii() and text.isdigit()) or int(text) > 65535:
        raise argparse.ArgumentTypeError(f"expected a port 0..65535, got {text!r}")
    return int(text)


def frame_rate(text: str) -> float:
    """An ``argparse`` type: frames a second, 0 (no limit) or more."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected frames a second >= 0, got {text!r}")
    return value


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
    pipeline = Pipeline(_load(args.config), args.profile, track=False)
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
        if args.scenario or args.plot or args.sensor:
            raise VisionError(
                "--frames DIR scores labelled frames: --scenario, --sensor and "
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
    pipeline = Pipeline(_load(args.config), args.profile, track=not args.no_tracking)
    uri = f"sim://spl?scenario={args.scenario}&seed={args.seed}"
    if args.sensor:
        uri += f"&sensor={args.sensor}"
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


# --- config ----------------------------------------------------------------------------------


def _config_show(args: argparse.Namespace) -> int:
    config = load_config(args.file)
    print(f"# {args.file}")
    sys.stdout.write(to_toml(config))
    return 0


def _config_convert(args: argparse.Namespace) -> int:
    config = load_config(args.input)
    encoding_for(args.output)  # refuse an unknown suffix before touching anything
    if Path(args.input).resolve() == Path(args.output).resolve():
        raise VisionError(f"{args.output}: input and output are the same file")
    save_config(config, args.output)
    size = len(encode(config, encoding_for(args.output)))
    print(
        f"wrote {args.output} ({encoding_for(args.output)}, {size} bytes, "
        f"{len(config.colours)} colour classes)"
    )
    return 0


# --- entry point -----------------------------------------------------------------------------


def add_profile_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--profile",
        default="nao-soccer",
        help="detection profile name or file (default nao-soccer)",
    )


def add_head_option(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--head", type=head_angles, metavar="YAW,PITCH", help=what)


def add_foxglove_options(parser: argparse.ArgumentParser) -> None:
    from vision.serve.foxglove_live import DEFAULT_PORT

    parser.add_argument(
        "--foxglove",
        nargs="?",
        const=DEFAULT_PORT,
        type=port_number,
        metavar="PORT",
        help=f"also serve the camera image, index image and detections to Foxglove on PORT "
        f"(default {DEFAULT_PORT}; needs foxglove-sdk)",
    )
    parser.add_argument(
        "--foxglove-host",
        default="127.0.0.1",
        help="address the Foxglove server listens on (default 127.0.0.1, this machine only: "
        "the Foxglove protocol has no token, so any other address shows the robot's view to "
        "everyone on that network)",
    )


def _add_run_command(commands: Any) -> None:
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


def _add_serve_command(commands: Any) -> None:
    """``vision serve``: the vision loop served to a browser (and to Foxglove)."""
    serve = commands.add_parser(
        "serve",
        help="serve the vision loop to a browser: viewer (/) and colour calibration (/calib)",
    )
    serve.add_argument(
        "--camera", default=DEFAULT_CAMERA, help=f"camera URI (default {DEFAULT_CAMERA})"
    )
    serve.add_argument(
        "--config",
        help="config file to use and to save the calibration to (created on the first save if "
        "it does not exist; default: the packaged one, which is never written)",
    )
    add_profile_option(serve)
    serve.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1, this machine only; any other needs the "
        "token printed at start)",
    )
    serve.add_argument(
        "--port", type=port_number, default=5000, help="port (default 5000; 0: any free one)"
    )
    serve.add_argument(
        "--max-fps",
        type=frame_rate,
        default=30.0,
        help="most frames a second (default 30; 0: no limit)",
    )
    add_head_option(serve, "the NAO's head joints (as vision run)")
    serve.add_argument(
        "--record-dir",
        default="recordings",
        help="where the viewer's record button writes (default ./recordings)",
    )
    serve.add_argument(
        "--camctl-socket",
        metavar="PATH",
        help="the calibration daemon whose state the viewer shows (default: camctl's own)",
    )
    serve.add_argument("--no-camctl", action="store_true", help="do not look for the daemon")
    serve.add_argument(
        "--rtdb",
        type=positive_int,
        metavar="AGENT",
        help="publish to the real-time database (as vision run)",
    )
    add_foxglove_options(serve)
    add_force_option(serve)
    serve.set_defaults(run=_serve)


def _add_eval_command(commands: Any) -> None:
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


def _add_capture_command(commands: Any) -> None:
    """``vision capture``: frames saved as PNG with their ground truth."""
    capture = commands.add_parser("capture", help="save frames as PNG with ground truth JSON")
    capture.add_argument(
        "--camera",
        default=DEFAULT_CAMERA,
        help=f"camera URI (default {DEFAULT_CAMERA}); schemes: "
        + ", ".join(f"{k}://" for k in hal.schemes()),
    )
    capture.add_argument(
        "--frames", type=positive_int, default=10, help="number of frames (default 10)"
    )
    capture.add_argument(
        "--out",
        help=f"output directory (default: the next free "
        f"{DEFAULT_CAPTURES}/NNN); an existing capture is never overwritten",
    )
    capture.add_argument(
        "--config", help="config file whose camera settings to apply (default: the packaged one)"
    )
    capture.add_argument(
        "--auto", action="store_true", help="leave the camera in its own auto mode instead"
    )
    add_force_option(capture)
    capture.set_defaults(run=_capture)


def _add_record_command(commands: Any) -> None:
    """``vision record``: frames and their detections to an MCAP recording."""
    record = commands.add_parser(
        "record", help="record frames and their settings to an MCAP file (Foxglove, ROS 2)"
    )
    record.add_argument(
        "--camera",
        default=DEFAULT_CAMERA,
        help=f"camera URI (default {DEFAULT_CAMERA}); schemes: "
        + ", ".join(f"{k}://" for k in hal.schemes()),
    )
    record.add_argument("--out", required=True, help="the .mcap file to write (never overwritten)")
    record.add_argument(
        "--frames", type=positive_int, default=100, help="number of frames (default 100)"
    )
    record.add_argument(
        "--config",
        help="config file whose camera settings to apply first and whose colour classes find "
        "the detections recorded beside the frames (default: no settings, the packaged classes)",
    )
    add_profile_option(record)
    add_head_option(record, "the NAO's head joints (as vision run)")
    add_force_option(record)
    record.set_defaults(run=_record)


def _add_recording_command(commands: Any) -> None:
    """``vision recording repair|annotate``: recordings copied, mended or annotated."""
    recording = commands.add_parser("recording", help="repair or annotate a recording")
    recording_commands = recording.add_subparsers(
        dest="recording_command", required=True, metavar="ACTION"
    )
    repair = recording_commands.add_parser(
        "repair",
        help="copy every readable frame of a damaged or cut-off recording to a new, indexed file",
    )
    repair.add_argument("input")
    repair.add_argument("output", help="the new file (never overwritten)")
    repair.set_defaults(run=_recording_repair)
    annotate = recording_commands.add_parser(
        "annotate",
        help="copy a recording with the detections of each frame added (the channels Foxglove "
        "draws over the image)",
    )
    annotate.add_argument("input")
    annotate.add_argument("output", help="the new file (never overwritten)")
    annotate.add_argument("--config", help="config file (default: the packaged one)")
    add_profile_option(annotate)
    annotate.set_defaults(run=_recording_annotate)


def _add_config_command(commands: Any) -> None:
    """``vision config show|convert``: configuration files shown or converted."""
    config = commands.add_parser("config", help="show or convert configuration files")
    config_commands = config.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    show = config_commands.add_parser("show", help="print a config file (TOML or binary)")
    show.add_argument("file")
    show.set_defaults(run=_config_show)
    convert = config_commands.add_parser(
        "convert", help="convert between TOML (.toml) and binary (.bin, .conf)"
    )
    convert.add_argument("input")
    convert.add_argument("output")
    convert.set_defaults(run=_config_convert)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vision",
        description="Vision system for humanoid "
        "robots (NAO, Bioloid); runs without hardware on sim://.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    _add_run_command(commands)
    _add_serve_command(commands)
    _add_eval_command(commands)
    _add_capture_command(commands)
    _add_record_command(commands)
    _add_recording_command(commands)
    _add_config_command(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return run(build_parser(), argv)


if __name__ == "__main__":
    raise SystemExit(main())
