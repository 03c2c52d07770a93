"""``vision capture``: frames from a camera to PNG, with the simulator's ground truth as JSON."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import hal
from common.commandline import positive_int
from vision.camera_fit import add_force_option
from vision.cli.options import (
    DEFAULT_CAMERA,
    DEFAULT_CAPTURES,
    apply_config,
    load_config_or_default,
)
from vision.errors import VisionError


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
    config = load_config_or_default(args.config)
    written = 0
    with hal.open_camera(args.camera) as camera:
        if not args.auto:
            apply_config(camera, config, args)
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


def add_command(commands: Any) -> None:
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
