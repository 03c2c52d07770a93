"""TOML tables into frozen dataclasses, with the checks every data file of the project needs.

The dataclass's defaults are the schema: a key is allowed when it names a field, and its value
must have the default's type (whole numbers for ints, numbers for floats, text, a list of
names for a tuple of strings, a list of so many numbers for a tuple of numbers). Errors name
the file, the field and what is accepted.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from vision.errors import ConfigError


def _value(value: Any, default: Any, where: str, source: str, non_negative: bool) -> Any:
    if isinstance(default, tuple):
        if default and not isinstance(default[0], str):
            if not (
                isinstance(value, list)
                and len(value) == len(default)
                and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            ):
                raise ConfigError(
                    f"{source}: {where}: expected a list of {len(default)} numbers, got {value!r}"
                )
            return tuple(type(default[0])(v) for v in value)
        if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
            raise ConfigError(f"{source}: {where}: expected a list of names, got {value!r}")
        return tuple(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{source}: {where}: expected text, got {value!r}")
        return value
    if isinstance(value, bool) or isinstance(default, bool):
        raise ConfigError(f"{source}: {where}: expected a number, got {value!r}")
    if isinstance(default, int) and not isinstance(value, int):
        raise ConfigError(f"{source}: {where}: expected a whole number, got {value!r}")
    if not isinstance(value, int | float):
        raise ConfigError(f"{source}: {where}: expected a number, got {value!r}")
    if non_negative and value < 0:
        raise ConfigError(f"{source}: {where}: {value} is negative; it must be >= 0")
    return type(default)(value)


def from_table(
    cls,
    data: Any,
    where: str,
    source: str,
    *,
    non_negative: bool = False,
    sections: Mapping[str, type] | None = None,
):
    """Build dataclass ``cls`` from TOML table ``data`` (keys not given keep their default).

    ``sections`` maps keys whose values are nested tables to their dataclasses; ``where`` is
    the table's name in messages (``"top level"`` for the file itself).
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: {where}: expected a table [{where}]")
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = [k for k in data if k not in names]
    if unknown:
        raise ConfigError(
            f"{source}: {where}: unknown key {unknown[0]!r}; the keys allowed "
            f"here are {', '.join(names)}"
        )
    defaults = cls()
    values = {}
    for key, value in data.items():
        label = key if where == "top level" else f"{where}.{key}"
        if sections and key in sections:
            values[key] = from_table(sections[key], value, key, source, non_negative=non_negative)
        else:
            values[key] = _value(value, getattr(defaults, key), label, source, non_negative)
    return cls(**values)
