"""The ``vision`` command.

``vision capture``          frames from a camera to PNG, with ground truth as JSON
``vision config show``      print a configuration file
``vision config convert``   convert a configuration between TOML and binary

Errors are reported as one line on stderr with a non-zero exit status, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import hal
from vision.config import Config, default_config, encode, encoding_for, load_config, to_toml
from vision.errors import VisionError

DEFAULT_CAMERA = "sim://spl"
DEFAULT_CAPTURES = "captures"


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def _load(path: str | None) -> Config:
    return default_config() if path is None else load_config(path)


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
            camera.apply(config.camera)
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


# --- config ----------------------------------------------------------------------------------


def _config_show(args: argparse.Namespace) -> int:
    config = load_config(args.file)
    print(f"# {args.file}")
    sys.stdout.write(to_toml(config))
    return 0


def _config_convert(args: argparse.Namespace) -> int:
    from vision.config import save_config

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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vision",
        description="Vision system for humanoid "
        "robots (NAO, Bioloid); runs without hardware on sim://.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    capture = commands.add_parser("capture", help="save frames as PNG with ground truth JSON")
    capture.add_argument(
        "--camera",
        default=DEFAULT_CAMERA,
        help=f"camera URI (default {DEFAULT_CAMERA}); schemes: "
        + ", ".join(f"{k}://" for k in hal.schemes()),
    )
    capture.add_argument(
        "--frames", type=_positive_int, default=10, help="number of frames (default 10)"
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
    capture.set_defaults(run=_capture)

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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (hal.HalError, VisionError) as exc:
        print(f"vision: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"vision: error: {exc.filename or ''}: {exc.strerror}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("vision: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
