"""``vision config show`` and ``convert``: a configuration file printed, or converted between
TOML and binary."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from vision.config import (
    encode,
    encoding_for,
    load_config,
    save_config,
    to_toml,
)
from vision.errors import VisionError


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


def add_command(commands: Any) -> None:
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
