"""The project's data files (TOML): one way to check them and one way to write them.

Every data file of the project — the vision config, detection profiles, camera-control tuning,
robot descriptions — is TOML read into plain Python values, checked, and turned into frozen
dataclasses; the ones the tools write are written by ``toml_document``. This module holds that
shared part and imports nothing of the project's, so ``hal``, ``vision``, ``camera_ctl`` and
``bioloid`` all use it. Each caller names the exception class it raises (``error=``), so a
config problem stays a ``vision.ConfigError`` and a robot description's a
``hal.RobotDescriptionError``; every message names the file, the field, the problem and the fix.

``Checker`` checks one value at a time (a table's keys, a whole number in a range, a
``[min, max]`` pair). ``from_table`` builds a dataclass from a table, its defaults being the
schema: a key is allowed when it names a field, and its value must have the default's type
(whole numbers for ints, numbers for floats, text, a list of names for a tuple of strings, a
list of so many numbers for a tuple of numbers).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import tomllib
from collections.abc import Iterable, Mapping
from typing import Any

from common.errors import Error


class DataFileError(Error, ValueError):
    """A data file is malformed (the default ``error`` class)."""


def parse_toml(text: str, source: str, error: type[Exception] = DataFileError) -> dict[str, Any]:
    """TOML text into plain data, or ``error`` naming ``source`` and the parser's complaint."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML ({exc})") from None
    except RecursionError:
        raise error(f"{source}: nested too deeply to be a data file") from None
    except ValueError:  # Python's limit on digits in a number read from text
        raise error(f"{source}: {TOO_LONG}") from None


TOO_LONG = f"holds a number of more than {sys.get_int_max_str_digits()} digits"


def loads_json(text: str | bytes) -> Any:
    """JSON text into plain data; any text that is not JSON a program can use is one
    ``ValueError`` (``json.JSONDecodeError``, bytes not UTF-8, nesting deep enough to exhaust
    the parser's recursion, a number of more digits than Python reads)."""
    try:
        return json.loads(text)
    except RecursionError:
        raise ValueError("nested too deeply") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"not UTF-8 ({exc.reason})") from None
    except json.JSONDecodeError:
        raise
    except ValueError:
        raise ValueError(TOO_LONG) from None


class Checker:
    """Checks of one file's values; every failure is ``error("SOURCE: WHERE: PROBLEM; FIX")``."""

    def __init__(self, source: str, error: type[Exception] = DataFileError) -> None:
        self.source = source
        self.error = error

    def fail(self, where: str, problem: str, fix: str) -> Exception:
        return self.error(f"{self.source}: {where}: {problem}; {fix}")

    def table(self, value: Any, where: str, allowed: Iterable[str]) -> Mapping[str, Any]:
        """``value`` as a table whose keys are all in ``allowed``."""
        allowed = tuple(allowed)
        if not isinstance(value, Mapping):
            raise self.fail(
                where,
                f"expected a table, found {type(value).__name__}",
                f"write it as [{where}] with keys {', '.join(allowed)}",
            )
        unknown = [k for k in value if k not in allowed]
        if unknown:
            raise self.fail(
                where,
                f"unknown key {unknown[0]!r}",
                f"the keys allowed here are {', '.join(allowed)}",
            )
        return value

    def integer(self, value: Any, where: str, lo: int, hi: int, meaning: str = "") -> int:
        """A whole number in ``lo..hi`` (``meaning`` is added to the fix, e.g. a unit)."""
        whole = not isinstance(value, bool) and isinstance(value, int)
        return int(
            self._in_range(value, whole, where, lo, hi, ("an integer", "a whole number"), meaning)
        )

    def number(self, value: Any, where: str, lo: float, hi: float, meaning: str = "") -> float:
        """A finite number in ``lo..hi``."""
        real = (
            not isinstance(value, bool) and isinstance(value, int | float) and math.isfinite(value)
        )
        return float(self._in_range(value, real, where, lo, hi, ("a number", "a number"), meaning))

    def _in_range(
        self,
        value: Any,
        right_type: bool,
        where: str,
        lo: float,
        hi: float,
        kind: tuple[str, str],
        meaning: str,
    ) -> Any:
        """``kind``: what the value is not (the problem) and what to give (the fix)."""
        span = f"{_show(lo)}..{_show(hi)}"
        fix = f"give {kind[1]} in {span}{meaning}"
        if not right_type:
            raise self.fail(where, f"{value!r} is not {kind[0]}", fix)
        if not lo <= value <= hi:
            raise self.fail(where, f"{value} is out of range {span}", fix)
        return value

    def pair(self, value: Any, where: str, lo: int, hi: int, meaning: str) -> tuple[int, int]:
        """A ``[minimum, maximum]`` pair of whole numbers in ``lo..hi``."""
        if not (isinstance(value, list | tuple) and len(value) == 2):
            raise self.fail(
                where,
                f"{value!r} is not a [minimum, maximum] pair",
                f"write it as [min, max] with both in {lo}..{hi}{meaning}",
            )
        return (
            self.integer(value[0], f"{where}[0]", lo, hi, meaning),
            self.integer(value[1], f"{where}[1]", lo, hi, meaning),
        )


def _show(bound: float) -> str:
    return str(bound) if isinstance(bound, int) else f"{bound:g}"


def _value(value: Any, default: Any, where: str, check: Checker, non_negative: bool) -> Any:
    if isinstance(default, tuple):
        if default and not isinstance(default[0], str):
            if not (
                isinstance(value, list)
                and len(value) == len(default)
                and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            ):
                raise check.error(
                    f"{check.source}: {where}: expected a list of {len(default)} numbers, "
                    f"got {value!r}"
                )
            return tuple(type(default[0])(v) for v in value)
        if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
            raise check.error(f"{check.source}: {where}: expected a list of names, got {value!r}")
        return tuple(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise check.error(f"{check.source}: {where}: expected text, got {value!r}")
        return value
    if isinstance(value, bool) or isinstance(default, bool):
        raise check.error(f"{check.source}: {where}: expected a number, got {value!r}")
    if isinstance(default, int) and not isinstance(value, int):
        raise check.error(f"{check.source}: {where}: expected a whole number, got {value!r}")
    if not isinstance(value, int | float):
        raise check.error(f"{check.source}: {where}: expected a number, got {value!r}")
    if non_negative and value < 0:
        raise check.error(f"{check.source}: {where}: {value} is negative; it must be >= 0")
    return type(default)(value)


def from_table(
    cls: type[Any],
    data: Any,
    where: str,
    source: str,
    *,
    non_negative: bool = False,
    sections: Mapping[str, type] | None = None,
    error: type[Exception] = DataFileError,
) -> Any:
    """Build dataclass ``cls`` from TOML table ``data`` (keys not given keep their default).

    ``sections`` maps keys whose values are nested tables to their dataclasses; ``where`` is
    the table's name in messages (``"top level"`` for the file itself).
    """
    if not isinstance(data, Mapping):
        raise error(f"{source}: {where}: expected a table [{where}]")
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = [k for k in data if k not in names]
    if unknown:
        raise error(
            f"{source}: {where}: unknown key {unknown[0]!r}; the keys allowed "
            f"here are {', '.join(names)}"
        )
    check = Checker(source, error)
    defaults = cls()
    values = {}
    for key, value in data.items():
        label = key if where == "top level" else f"{where}.{key}"
        if sections and key in sections:
            values[key] = from_table(
                sections[key], value, key, source, non_negative=non_negative, error=error
            )
        else:
            values[key] = _value(value, getattr(defaults, key), label, check, non_negative)
    return cls(**values)


# --- writing -----------------------------------------------------------------------------------


def toml_value(value: Any, float_format: str = ".6g") -> str:
    """One value as TOML: booleans, whole numbers, floats (``float_format``), strings (escaped),
    and lists of those."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{value} has no place in a data file")
        return format(value, float_format)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v, float_format) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} {value!r} as TOML")


def toml_document(
    top: Mapping[str, Any],
    tables: Iterable[tuple[str, Mapping[str, Any], str]] = (),
    *,
    comments: Iterable[str] = (),
    float_format: str = ".6g",
) -> str:
    """A TOML document: leading ``# comments``, the top-level keys, then each table.

    Parameters
    ----------
    top : mapping
        Keys written before any table.
    tables : iterable of (header, mapping, comment)
        ``header`` as written between the brackets (``"camera"``, ``"colours.ball"``, or
        ``"[ignore]"`` for an array-of-tables entry); ``comment`` (may be empty) goes on the
        line above it.
    """
    lines = [f"# {line}" if line else "#" for line in comments]
    lines += [f"{k} = {toml_value(v, float_format)}" for k, v in top.items()]
    for header, table, comment in tables:
        lines.append("")
        if comment:
            lines.append(f"# {comment}")
        lines.append(f"[{header}]")
        lines += [f"{k} = {toml_value(v, float_format)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"
