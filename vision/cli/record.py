"""``vision record``: frames and their detections to an MCAP recording; ``vision recording
annotate`` and ``repair`` for recordings made before."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import hal
from common.commandline import positive_int
from vision.camera_fit import add_force_option
from vision.cli.options import (
    DEFAULT_CAMERA,
    add_head_option,
    add_profile_option,
    apply_config,
    camera_pose,
    load_config_or_default,
)


def _record(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from vision.detection_recording import DetectionRecorder
    from vision.pipeline import Pipeline

    pipeline = Pipeline(load_config_or_default(args.config), args.profile)
    with hal.open_camera(args.camera) as camera:
        if args.config:
            apply_config(camera, pipeline.config, args)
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
                    pose = camera_pose(frame, args.head)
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

    pipeline = Pipeline(load_config_or_default(args.config), args.profile)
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


def add_record_command(commands: Any) -> None:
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


def add_recording_command(commands: Any) -> None:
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
