"""What the project's commands share: argument types, and turning errors into one line.

A command-line tool turns the library's exceptions into one clear line on stderr and a
non-zero exit status, never a traceback (docs/architecture.md).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from common.errors import Error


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

    The project's errors (``common.errors.Error``: ``HalError``, ``VisionError``, ``RtdbError``
    and the rest), ``OSError`` and the extra ``errors`` become one line ``PROG: error: ...`` and
    exit status 1; Ctrl-C exits 130 with ``interrupted``.
    """
    args = parser.parse_args(argv)
    prog = parser.prog
    command: Callable[[argparse.Namespace], int] = args.run
    caught: tuple[type[BaseException], ...] = (Error, *errors)
    try:
        return command(args)
    except caught as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"{prog}: error: {exc.filename or ''}: {exc.strerror}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: {interrupted}", file=sys.stderr)
        return 130
