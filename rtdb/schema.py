"""The records of a real-time database, declared in a TOML file.

::

    [rtdb]
    name = "team"          # the shared memory block's name (one per robot)
    agents = 4             # team size: 4 for SPL, at most 8

    [[record]]
    id = 1
    name = "ball"
    format = "<fff?"       # a struct format ...
    period_ms = 100
    shared = true          # one area per agent, replicated across the team

    [[record]]
    id = 2
    name = "walls"
    dtype = [["x", "f4", 64], ["y", "f4", 64], ["n", "u2"]]   # ... or a numpy dtype
    period_ms = 200
    shared = false         # this robot's private area only

A record's value is a tuple (``format``) or a numpy structured scalar (``dtype``). Two processes
that open one block with different declarations are refused: the block keeps the declaration
it was created with (``Schema.canonical``) and compares.
"""

from __future__ import annotations

import hashlib
import json
import struct
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from rtdb.errors import RtdbError

MAX_AGENTS = 8
MAX_RECORD_BYTES = 1024  # a record rides in one datagram with the others due


@dataclass(frozen=True)
class Record:
    """One declared record. ``size`` is its packed size in bytes."""

    id: int
    name: str
    layout: str | list[Any]  # a struct format, or a dtype as [[field, type(, shape)], ...]
    period_ms: int
    shared: bool

    @property
    def size(self) -> int:
        if isinstance(self.layout, str):
            return struct.calcsize(self.layout)
        return int(self.dtype.itemsize)

    @property
    def dtype(self) -> np.dtype:
        if isinstance(self.layout, str):
            raise RtdbError(f"record {self.name!r} is a struct format, not a numpy dtype")
        return np.dtype([tuple(field) for field in self.layout])

    def pack(self, value: Any) -> bytes:
        """The value's bytes; a clear error when it does not fit the layout."""
        try:
            if isinstance(self.layout, str):
                values = value if isinstance(value, (tuple, list)) else (value,)
                return struct.pack(self.layout, *values)
            # A finite float past float32's range would become inf with only a warning.
            with np.errstate(over="raise", invalid="raise"):
                data = np.asarray(value, dtype=self.dtype).tobytes()
        except (struct.error, TypeError, ValueError, OverflowError, FloatingPointError) as exc:
            # OverflowError: a float beyond float32's range, 300 in a u1 field
            raise RtdbError(
                f"record {self.name!r} ({self.layout}): {_short(value)} does not fit: {exc}"
            ) from None
        if len(data) != self.size:  # an array of another shape: more or fewer values
            raise RtdbError(
                f"record {self.name!r} ({self.layout}): {_short(value)} does not fit: "
                f"{len(data)} bytes where the record has {self.size}"
            )
        return data

    def unpack(self, data: bytes) -> Any:
        if isinstance(self.layout, str):
            return struct.unpack(self.layout, data)
        return np.frombuffer(data, dtype=self.dtype)[0].copy()


def _short(value: Any) -> str:
    """A value as an error message shows it: at most 80 characters."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


@dataclass(frozen=True)
class Schema:
    """A database's declaration: its name, team size and records."""

    name: str
    agents: int
    records: tuple[Record, ...]

    def record(self, name: str) -> Record:
        for record in self.records:
            if record.name == name:
                return record
        raise RtdbError(
            f"no record {name!r}; this database has {', '.join(r.name for r in self.records)}"
        )

    @property
    def canonical(self) -> str:
        """The declaration as canonical JSON (what a block keeps and compares)."""
        return json.dumps(
            {
                "agents": self.agents,
                "records": [[r.id, r.name, r.layout, r.period_ms, r.shared] for r in self.records],
            },
            sort_keys=True,
            separators=(",", ":"),
        )

    @property
    def digest(self) -> bytes:
        return hashlib.sha256(self.canonical.encode()).digest()


def team_schema_path() -> Path:
    """The SPL team's record declaration that ships with the package (``rtdb/data/team.toml``),
    which the vision process and the calibration daemon publish to."""
    return Path(str(resources.files("rtdb").joinpath("data/team.toml")))


def load_schema(path: str | Path) -> Schema:
    """Read and check a record declaration file (module docstring)."""
    source = Path(path)
    try:
        data = tomllib.loads(source.read_text())
    except OSError as exc:
        raise RtdbError(f"cannot read {source}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise RtdbError(f"{source}: not TOML: {exc}") from None
    return parse_schema(data, str(source))


def parse_schema(data: Mapping[str, Any], source: str = "the declaration") -> Schema:
    head = data.get("rtdb")
    if not isinstance(head, Mapping):
        raise RtdbError(f"{source}: no [rtdb] table with the block's name and team size")
    name, agents = head.get("name"), head.get("agents")
    if not isinstance(name, str) or not name.replace("-", "").replace("_", "").isalnum():
        raise RtdbError(f"{source}: [rtdb] name must be letters, digits, - and _; got {name!r}")
    if not isinstance(agents, int) or not 1 <= agents <= MAX_AGENTS:
        raise RtdbError(f"{source}: [rtdb] agents must be 1..{MAX_AGENTS}; got {agents!r}")
    records, seen_ids, seen_names = [], set(), set()
    for i, entry in enumerate(data.get("record", [])):
        where = f"{source}: record {i + 1}"
        if not isinstance(entry, Mapping):
            raise RtdbError(f"{where}: expected a [[record]] table")
        unknown = set(entry) - {"id", "name", "format", "dtype", "period_ms", "shared"}
        if unknown:
            raise RtdbError(f"{where}: unknown key {', '.join(sorted(unknown))}")
        rid, rname = entry.get("id"), entry.get("name")
        if not isinstance(rid, int) or not 0 <= rid <= 255 or rid in seen_ids:
            raise RtdbError(f"{where}: id must be a distinct integer 0..255; got {rid!r}")
        if not isinstance(rname, str) or not rname or rname in seen_names:
            raise RtdbError(f"{where}: name must be a distinct non-empty string; got {rname!r}")
        if ("format" in entry) == ("dtype" in entry):
            raise RtdbError(f"{where} ({rname}): give a struct 'format' or a numpy 'dtype'")
        layout = entry.get("format", entry.get("dtype"))
        period, shared = entry.get("period_ms"), entry.get("shared", True)
        if not isinstance(period, int) or period <= 0:
            raise RtdbError(f"{where} ({rname}): period_ms must be a positive integer")
        if not isinstance(shared, bool):
            raise RtdbError(f"{where} ({rname}): shared must be true or false")
        record = Record(rid, rname, layout, period, shared)
        try:
            size = record.size
        except (struct.error, TypeError, ValueError) as exc:
            raise RtdbError(f"{where} ({rname}): bad layout {layout!r}: {exc}") from None
        if not 0 < size <= MAX_RECORD_BYTES:
            raise RtdbError(f"{where} ({rname}): {size} bytes; records are 1..{MAX_RECORD_BYTES}")
        records.append(record)
        seen_ids.add(rid)
        seen_names.add(rname)
    if not records:
        raise RtdbError(f"{source}: no [[record]] declared")
    return Schema(name, agents, tuple(records))
