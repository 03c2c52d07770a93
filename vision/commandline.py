"""What the project's commands share: argument types, and turning errors into one line.

A command-line tool turns the library's exceptions into one clear line on stderr and a
non-zero exit status, never a traceback (docs/architecture.md).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import hal
from vision.errors import VisionError


def apply_config_settings(
    camera: hal.Camera,
    config,
    *,
    force: bool = False,
    prog: str = "vision",
    settings: hal.CameraSettings | None = None,
) -> None:
    """Write a config's camera settings (or ``settings``) as every command does: the controls
    the camera has, the others named once on one line; and one line when the settings were
    calibrated on another camera, unless ``force`` (``vision.camera_fit``). A camera without
    controls (a recording, a webcam read through OpenCV) is left alone."""
    from vision.camera_fit import fit_settings, mismatch

    infos = camera.control_info()
    if not infos:
        return
    fitted, left = fit_settings(
        infos,
        settings if settings is not None else config.camera,
        config.calibrated_on,
        camera.info,
    )
    if left:
        print(f"{prog}: not on this camera, left to the camera: {', '.join(left)}", file=sys.stderr)
    why = None if force else mismatch(config.calibrated_on, camera)
    if why:
        print(
            f"{prog}: these camera settings were {why}; calibrate them on this camera with "
            f'camctl calibrate --camera "{camera.info.uri}" (--force silences this)',
            file=sys.stderr,
        )
    camera.apply(fitted)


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

    ``HalError``, ``VisionError``, ``OSError`` and the extra ``errors`` become one line
    ``PROG: error: ...`` and exit status 1; Ctrl-C exits 130 with ``interrupted``.
    """
    args = parser.parse_args(argv)
    prog = parser.prog
    try:
        return args.run(args)
    except (hal.HalError, VisionError, *errors) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"{prog}: error: {exc.filename or ''}: {exc.strerror}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: {interrupted}", file=sys.stderr)
        return 130
