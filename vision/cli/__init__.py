"""The ``vision`` command: one module per subcommand, its parser beside its handler.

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
from collections.abc import Sequence

from common import commandline
from vision.cli import capture, config_files, evaluation, record, serve
from vision.cli import run as run_command


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vision",
        description="Vision system for humanoid "
        "robots (NAO, Bioloid); runs without hardware on sim://.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run_command.add_command(commands)
    serve.add_command(commands)
    evaluation.add_command(commands)
    capture.add_command(commands)
    record.add_record_command(commands)
    record.add_recording_command(commands)
    config_files.add_command(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return commandline.run(build_parser(), argv)
