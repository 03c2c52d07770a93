"""The ``rtdb`` command.

``rtdb show [--config FILE] [--agent N]``   every record of every agent with its age, and the
                                            processes attached
``rtdb comm --agent N --key-file FILE``     the comm process: this agent's records to the team in
                                            its TDMA slot, the team-mates' into their areas

Errors are one line on stderr and exit status 1.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from common.commandline import run
from rtdb.db import RtDB
from rtdb.errors import RtdbError
from rtdb.schema import load_schema, team_schema_path


def _show(args: argparse.Namespace) -> int:
    schema = load_schema(args.config or team_schema_path())
    with RtDB.open(schema, args.agent, create=False, directory=args.directory) as db:
        others = len(db.processes) - 1  # this one aside
        print(f"database {schema.name!r}: {schema.agents} agents, {others} processes attached")
        for agent, record, value in db.items():
            where = "private" if agent == 0 else f"agent {agent}"
            if value is None:
                print(f"{record.name:<14} {where:<8} never written")
                continue
            print(f"{record.name:<14} {where:<8} {value.age_ms:10.1f} ms  {_text(value.value)}")
    return 0


def _comm(args: argparse.Namespace) -> int:
    from rtdb.comm import Comm, Loopback, Multicast

    schema = load_schema(args.config or team_schema_path())
    try:
        key = Path(args.key_file).read_bytes().strip()
    except OSError as exc:
        raise RtdbError(f"cannot read the team key {args.key_file}: {exc.strerror}") from None
    with RtDB.open(schema, args.agent, directory=args.directory) as db:
        transport: Multicast | Loopback
        if args.loopback is not None:
            transport = Loopback(args.agent, schema.agents, args.loopback)
        else:
            transport = Multicast(args.group, args.port, args.interface)
        try:
            comm = Comm(
                db,
                transport,
                team=args.team,
                key=key,
                period_ms=args.period_ms,
                silent_rounds=args.silent_rounds,
                budget_kbit=args.budget_kbit,
            )
            print(
                f"rtdb comm: agent {args.agent} of team {args.team}, rounds of "
                f"{args.period_ms} ms; Ctrl-C stops",
                file=sys.stderr,
                flush=True,
            )
            try:
                stats = comm.run(args.duration)
            except KeyboardInterrupt:
                stats = comm.stats
        finally:
            transport.close()
    dropped = ", ".join(f"{n} {why}" for why, n in sorted(stats.dropped.items())) or "none"
    print(
        f"sent {stats.sent} frames ({stats.rate_kbit():.1f} kbit/s of a "
        f"{args.budget_kbit:.0f} kbit/s team budget, {stats.deferred} records deferred), heard "
        f"{stats.heard}, dropped: {dropped}; slots re-formed {comm.round.reforms} times; "
        f"sent up to {stats.late_ms_max:.1f} ms after a slot began"
    )
    return 0


def _positive(kind: Callable[[str], float]) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            value = 0
        if not value > 0:
            raise argparse.ArgumentTypeError(f"expected a positive number; got {text!r}")
        return value

    return parse


def _text(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 100 else text[:97] + "..."


def _directory_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--directory",
        help="where the database block lives (default $HUMANOID_RTDB_DIR, else /dev/shm); "
        "several simulated robots on one machine each need their own",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rtdb", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    show = commands.add_parser("show", help="every record of every agent, with its age")
    show.add_argument("--config", help="the record declaration (default: the SPL team's)")
    show.add_argument("--agent", type=int, default=1, help="this robot's agent number")
    _directory_option(show)
    show.set_defaults(run=_show)

    comm = commands.add_parser("comm", help="replicate the shared records across the team")
    comm.add_argument("--agent", type=int, required=True, help="this robot's agent number")
    comm.add_argument("--key-file", required=True, help="the team's shared key (16+ bytes)")
    comm.add_argument("--config", help="the record declaration (default: the SPL team's)")
    comm.add_argument("--team", type=int, default=1, help="team id, 0..255 (default 1)")
    comm.add_argument("--group", default="239.255.42.99", help="multicast group")
    comm.add_argument("--port", type=int, default=5099, help="multicast port")
    comm.add_argument("--interface", default="0.0.0.0", help="address of the interface")
    comm.add_argument(
        "--loopback",
        type=int,
        metavar="BASE_PORT",
        help="instead of multicast: agents on this machine, agent N on 127.0.0.1:BASE_PORT+N",
    )
    comm.add_argument("--period-ms", type=_positive(int), default=100, help="Ttup (100)")
    comm.add_argument("--silent-rounds", type=_positive(int), default=10, help="(10)")
    comm.add_argument("--budget-kbit", type=_positive(float), default=500.0, help="(500)")
    comm.add_argument("--duration", type=_positive(float), help="seconds, then stop")
    _directory_option(comm)
    comm.set_defaults(run=_comm)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return run(build_parser(), argv)


if __name__ == "__main__":
    raise SystemExit(main())
