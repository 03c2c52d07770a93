"""What the project's commands share: argument types, and turning errors into one line.

A command-line tool turns the library's exceptions into one clear line on stderr and a
non-zero exit status, never a traceback (docs/architecture.md).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import hal
from rtdb import RtdbError
from vision.errors import VisionError


def apply_config_settings(
    camera: hal.Camera,
    config,
    *,
    force: bool = False,
    prog: str = "vision",
    settings: hal.CameraSettings | None = None,
) -> None:
    """``vision.camera_fit.apply_config``, its notes one line each on stderr after ``prog``."""
    from vision.camera_fit import apply_config

    apply_config(
        camera,
        config,
        force=force,
        settings=settings,
        notes=lambda text: print(f"{prog}: {text}", file=sys.stderr),
    )


def add_force_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--force",
        action="store_true",
        help="use the config's camera settings on a camera they were not calibrated on, "
        "without saying so",
    )


def positive_int(text: str) -> int:
    """An ``argparse`` type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def run(
    parser: argparse.ArgumentParser,
    argv: Sequence[str] | None,
    *,
    errors: tuple[type[BaseException], ...] = (),
    interrupted: str = "interrupted",
) -> int:
    """Parse ``argv`` and run the chosen subcommand's ``run`` function.

    ``HalError``, ``VisionError``, ``RtdbError``, ``OSError`` and the extra ``errors`` become
    one line ``PROG: error: ...`` and exit status 1; Ctrl-C exits 130 with ``interrupted``.
    """
    args = parser.parse_args(argv)
    prog = parser.prog
    try:
        return args.run(args)
    except (hal.HalError, VisionError, RtdbError, *errors) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"{prog}: error: {exc.filename or ''}: {exc.strerror}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: {interrupted}", file=sys.stderr)
        return 130
