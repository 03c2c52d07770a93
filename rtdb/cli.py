"""The ``rtdb`` command.

``rtdb show [--config FILE] [--agent N]``   every record of every agent with its age, and the
                                            processes attached

Errors are one line on stderr and exit status 1.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

from rtdb.db import RtDB
from rtdb.errors import RtdbError
from rtdb.schema import load_schema


def default_config() -> Path:
    return Path(str(resources.files("rtdb").joinpath("data/team.toml")))


def _show(args: argparse.Namespace) -> int:
    schema = load_schema(args.config or default_config())
    with RtDB.open(schema, args.agent, create=False) as db:
        others = len(db.processes) - 1  # this one aside
        print(f"database {schema.name!r}: {schema.agents} agents, {others} processes attached")
        for agent, record, value in db.items():
            where = "private" if agent == 0 else f"agent {agent}"
            if value is None:
                print(f"{record.name:<14} {where:<8} never written")
                continue
            print(f"{record.name:<14} {where:<8} {value.age_ms:10.1f} ms  {_text(value.value)}")
    return 0


def _text(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 100 else text[:97] + "..."


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rtdb", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    show = commands.add_parser("show", help="every record of every agent, with its age")
    show.add_argument("--config", help="the record declaration (default: the SPL team's)")
    show.add_argument("--agent", type=int, default=1, help="this robot's agent number")
    show.set_defaults(run=_show)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except RtdbError as exc:
        print(f"rtdb: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("rtdb: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
