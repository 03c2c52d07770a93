"""The real-time database: one block of shared memory per robot (thesis section 3.4).

The block holds a private area (the ``shared = false`` records: this robot's only) and one area
per team agent (the ``shared = true`` records: the robot's own area is written here, the
team-mates' areas by the comm process from what they send). Processes open the block by its
declaration (``rtdb.schema``); the first creates it, later ones attach, and the last to close
removes it (the thesis's ``DB_init`` and ``DB_free``).

**Never torn, never blocked.** Every record slot has two buffers, each behind a sequence
counter, and a generation counter that says which buffer holds the newest value. A put writes
the other buffer (its counter odd while it writes, even after) and then advances the
generation; a get reads the newest buffer and takes it only if its counter was even and
unchanged across the copy, the generation still names that buffer after it (else a value
could be followed by the one before it), and, on machines that may reorder stores (ARM;
``CHECK_CRC``), the value's CRC-32 matches: there the counters alone would not hold the rule.
A writer killed in the middle of a put leaves the buffer it was writing odd, but the
generation still names the complete one, so readers keep the previous value, and the next put
repairs it. One writer per record and area: the agent whose area it is (the thesis's rule);
the comm process writes the others.

**Processes that die.** The block's header lists the processes attached (pid and start time,
so a reused pid is not mistaken for the one that died). Opening and closing take an exclusive
``flock`` on the block and drop the entries of processes no longer alive, so a ``kill -9``
leaves the count wrong only until the next open or close, and the last live process still
removes the block.

Ages are milliseconds on ``CLOCK_MONOTONIC`` (``time.monotonic_ns``), which every process on a
machine shares. The block is a file in ``/dev/shm``, or in the directory ``HUMANOID_RTDB_DIR``
names (several simulated robots on one machine), or one given to ``RtDB.open``.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import mmap
import os
import platform
import stat
import struct
import time
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

from rtdb.errors import RtdbError
from rtdb.schema import Record, Schema

MAGIC = b"HVRTDB\x00\x01"
VERSION = 1
HEADER_SIZE = 8192
MAX_PROCESSES = 64
_HEAD = struct.Struct("<8sII32sIIQ")  # magic, version, header size, digest, agents, records, size
#: pid, start time (clock ticks since boot; 0 if unknown), and a token for the handle (one
#: process may hold several).
_PROC = struct.Struct("<qqQ")
_PROCS_AT = 64
_SCHEMA_AT = _PROCS_AT + MAX_PROCESSES * _PROC.size
_U64 = struct.Struct("<Q")
_BUFFER = struct.Struct("<QqI")  # sequence, stamp ns (0: never written), CRC-32 of the value
_STAMP = struct.Struct("<qI")
_BUFFER_HEAD = 24  # the above and 4 bytes of padding: values start 8-aligned
#: A get tries this often while the writer laps it before giving up with an error.
READ_TRIES = 1000
#: How long opening or closing waits for the block's lock before it says who holds it (s):
#: the lock is held only while a process attaches or detaches, a few microseconds.
LOCK_TIMEOUT_S = 5.0
#: x86 keeps one core's stores in order for the others (TSO), so the sequence counters alone
#: guarantee a whole value there, and a get skips the CRC (0.3 us of its 2); a machine that
#: may reorder stores (ARM) checks it.
CHECK_CRC = platform.machine().lower() not in ("x86_64", "amd64", "i386", "i686")


#: Where the blocks live when a process does not say: this variable, else /dev/shm. Several
#: simulated robots on one machine each set their own.
DIRECTORY_VARIABLE = "HUMANOID_RTDB_DIR"


def default_directory() -> Path:
    if os.environ.get(DIRECTORY_VARIABLE):
        return Path(os.environ[DIRECTORY_VARIABLE])
    shm = Path("/dev/shm")
    return shm if shm.is_dir() else Path(os.environ.get("TMPDIR", "/tmp"))


class _Slot:
    """Where one record of one area lives: its generation counter, then two buffers of
    (sequence, stamp, CRC, padding, value)."""

    __slots__ = ("buffers", "offset", "size", "total")

    def __init__(self, offset: int, size: int) -> None:
        stride = _BUFFER_HEAD + (size + 7) // 8 * 8
        self.offset, self.size = offset, size
        self.buffers = (offset + 8, offset + 8 + stride)
        self.total = 8 + 2 * stride


def _layout(schema: Schema) -> tuple[dict[tuple[int, str], _Slot], int]:
    """Every slot's place: area 0 the private one, areas 1..agents the agents'."""
    slots: dict[tuple[int, str], _Slot] = {}
    at = HEADER_SIZE
    for area in range(schema.agents + 1):
        for record in schema.records:
            if record.shared != (area > 0):
                continue
            slot = _Slot(at, record.size)
            slots[(area, record.name)] = slot
            at += slot.total
    return slots, at


#: Linux's largest pid (``/proc/sys/kernel/pid_max`` is at most 2**22).
_MAX_PID = 1 << 22


def _lock(fd: int, path: Path) -> None:
    """Take the block's exclusive lock, or ``RtdbError`` after ``LOCK_TIMEOUT_S``."""
    deadline = time.monotonic() + LOCK_TIMEOUT_S
    pause = 1e-4
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return
        except BlockingIOError:
            if time.monotonic() > deadline:
                raise RtdbError(
                    f"{path} has been locked by another process for {LOCK_TIMEOUT_S:.0f} s "
                    "(stuck while opening or closing it?): `fuser` names it"
                ) from None
            time.sleep(pause)
            pause = min(pause * 2, 0.01)


def _start_time(pid: int) -> int:
    """A process's start time in clock ticks since boot (Linux), 0 where unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return 0
    return int(stat.rsplit(")", 1)[1].split()[19])


def _alive(pid: int, start: int) -> bool:
    if not 0 < pid <= _MAX_PID or start < 0:
        return False  # not an entry any process wrote: a damaged table
    try:
        with contextlib.suppress(PermissionError):  # someone else's process: alive
            os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return start == 0 or _start_time(pid) in (0, start)


_new_tuple = tuple.__new__
_u64_from, _buffer_from = _U64.unpack_from, _BUFFER.unpack_from
_crc32, _monotonic_ns = zlib.crc32, time.monotonic_ns
_TRIES = range(READ_TRIES)


class Value(NamedTuple):
    """A record read: its value and its age in milliseconds."""

    value: Any
    age_ms: float


class RtDB:
    """One process's handle on the robot's database (see the module docstring).

    Use ``RtDB.open``; ``agent`` is this robot's number in the team, 1..agents.
    """

    def __init__(self, schema: Schema, agent: int, path: Path, fd: int, block: mmap.mmap):
        self.schema, self.agent, self.path = schema, agent, path
        self._fd, self._map = fd, block
        self._view = memoryview(block)
        self._slots, _ = _layout(schema)
        self._records = {r.name: r for r in schema.records}
        # The fast path of get and put: (agent, name) to the slot and the record's decoder;
        # a local record is reached with this robot's own agent number.
        self._readers: dict[tuple[int, str], tuple[_Slot, Any]] = {}
        for (area, name), slot in self._slots.items():
            record = self._records[name]
            layout = record.layout
            decode = struct.Struct(layout).unpack if isinstance(layout, str) else record.unpack
            self._readers[(area if area else agent, name)] = (slot, decode)
        self._pid = os.getpid()
        self._token = int.from_bytes(os.urandom(8), "little") | 1
        self._closed = False

    # --- opening and closing ------------------------------------------------------------

    @classmethod
    def open(
        cls,
        schema: Schema,
        agent: int,
        *,
        directory: str | Path | None = None,
        create: bool = True,
    ) -> RtDB:
        """Attach to the block of ``schema.name``, creating it if this is the first process
        (unless ``create`` is false, for tools that only look).

        Raises
        ------
        RtdbError
            ``agent`` is not 1..agents; the block was created with another declaration; or
            (``create=False``) no block of that name exists.
        """
        if not 1 <= agent <= schema.agents:
            raise RtdbError(f"agent {agent}: this team has agents 1..{schema.agents}")
        path = Path(directory or default_directory()) / f"humanoid-rtdb-{schema.name}"
        _, size = _layout(schema)
        while True:
            try:
                # O_NONBLOCK: a FIFO at the path must not hang the open
                flags = os.O_RDWR | os.O_NONBLOCK | (os.O_CREAT if create else 0)
                fd = os.open(path, flags, 0o600)
            except FileNotFoundError:
                raise RtdbError(
                    f"no database {schema.name!r} is open on this machine ({path} does not "
                    "exist): start a process that opens it first"
                ) from None
            except OSError as exc:
                raise RtdbError(f"cannot open {path}: {exc.strerror}") from None
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                os.close(fd)
                raise RtdbError(
                    f"{path} is not a real-time database block (not a regular file): "
                    "remove it, or give another directory"
                )
            try:
                _lock(fd, path)
            except RtdbError:
                os.close(fd)
                raise
            # The last process may have removed the block between our open and our lock.
            try:
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        try:
            if os.fstat(fd).st_size == 0:
                os.ftruncate(fd, size)
                block = mmap.mmap(fd, size)
                _write_header(block, schema, size)
            else:
                block = mmap.mmap(fd, 0)
                if block[: len(MAGIC)] == bytes(len(MAGIC)) and len(block) == size:
                    # Its creator died between sizing it and writing its header (both under
                    # the lock we now hold): nobody has used it.
                    _write_header(block, schema, size)
                _check_header(block, schema, size, path)
            db = cls(schema, agent, path, fd, block)
            db._register()
        except OSError as exc:  # a block that cannot be sized or mapped
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
            raise RtdbError(f"cannot use {path} as a database block: {exc.strerror}") from None
        except BaseException:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
            raise
        fcntl.flock(fd, fcntl.LOCK_UN)
        return db

    def close(self) -> None:
        """Detach; the last live process removes the block (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._readers.clear()
        try:
            _lock(self._fd, self.path)
        except RtdbError:
            # Someone holds the lock and does not let go: leave the table as it is; this
            # entry is dropped by the next open or close after this process has ended.
            locked = False
        else:
            locked = True
        try:
            if locked and not self._processes(drop=self._token):
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(self.path)
        finally:
            if locked:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            self._view.release()
            self._map.close()
            os.close(self._fd)

    def __enter__(self) -> RtDB:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _register(self) -> None:
        live = self._processes()
        if len(live) >= MAX_PROCESSES:
            raise RtdbError(f"{MAX_PROCESSES} processes already have {self.schema.name!r} open")
        self._write_processes([*live, (self._pid, _start_time(self._pid), self._token)])

    def _processes(self, drop: int | None = None) -> list[tuple[int, int, int]]:
        """The live handles attached (those of dead processes, and the handle ``drop``,
        removed from the table)."""
        entries = [
            _PROC.unpack_from(self._map, _PROCS_AT + i * _PROC.size) for i in range(MAX_PROCESSES)
        ]
        live = [e for e in entries if e[0] > 0 and e[2] != drop and _alive(e[0], e[1])]
        self._write_processes(live)
        return live

    def _write_processes(self, entries: list[tuple[int, int, int]]) -> None:
        for i in range(MAX_PROCESSES):
            entry = entries[i] if i < len(entries) else (0, 0, 0)
            _PROC.pack_into(self._map, _PROCS_AT + i * _PROC.size, *entry)

    @property
    def processes(self) -> list[int]:
        """The pids of the live processes attached (the thesis's process count)."""
        _lock(self._fd, self.path)
        try:
            return [pid for pid, _, _ in self._processes()]
        finally:
            fcntl.flock(self._fd, fcntl.LOCK_UN)

    # --- records --------------------------------------------------------------------------

    def put(self, record: str, value: Any) -> None:
        """Write ``record`` to this robot's area (its private area for a local record)."""
        r = self._record(record)
        self._write(0 if not r.shared else self.agent, r, r.pack(value), time.monotonic_ns())

    def put_from(self, agent: int, record: str, data: bytes, age_ms: float) -> None:
        """Write a team-mate's record as received (the comm process): its packed bytes, with
        the age it had when sent carried over."""
        r = self._record(record)
        if not r.shared:
            raise RtdbError(f"record {record!r} is local: team-mates do not send it")
        if agent == self.agent or not 1 <= agent <= self.schema.agents:
            raise RtdbError(f"agent {agent}: not a team-mate of agent {self.agent}")
        if len(data) != r.size:
            raise RtdbError(f"record {record!r} is {r.size} bytes; got {len(data)}")
        stamp = time.monotonic_ns() - int(age_ms * 1e6)
        self._write(agent, r, bytes(data), max(stamp, 1))

    def get(self, agent: int, record: str) -> Value | None:
        """The newest value of ``record`` in ``agent``'s area and its age; None if it was never
        written. A local record is this robot's own: give its own agent number."""
        try:
            slot, decode = self._readers[(agent, record)]
        except KeyError:
            self._refuse(agent, record)  # a closed handle has no readers either
            raise
        # _read, written out with its lookups bound once (module-level names): a get is the
        # hottest call of every process on the robot.
        view, size, offset, buffers = self._view, slot.size, slot.offset, slot.buffers
        for _ in _TRIES:
            newest = _u64_from(view, offset)[0] & 1
            at = buffers[newest]
            before, stamp, crc = _buffer_from(view, at)
            data = bytes(view[at + _BUFFER_HEAD : at + _BUFFER_HEAD + size])
            if before & 1 or _u64_from(view, at)[0] != before:
                continue
            if _u64_from(view, offset)[0] & 1 != newest:
                continue  # see _read: the other buffer became the newest meanwhile
            if stamp == 0:
                return None
            if CHECK_CRC and _crc32(data) != crc:
                continue
            # tuple.__new__ makes the same Value without NamedTuple's Python-level __new__.
            return _new_tuple(Value, (decode(data), (_monotonic_ns() - stamp) / 1e6))
        raise RtdbError(f"a record of {self.path} changed under {READ_TRIES} reads in a row")

    def _refuse(self, agent: int, record: str) -> None:
        """The error for a get that names no slot."""
        r = self._record(record)
        if r.shared:
            raise RtdbError(f"agent {agent}: this team has agents 1..{self.schema.agents}")
        raise RtdbError(f"record {record!r} is local to this robot (agent {self.agent})")

    def get_raw(self, agent: int, record: str) -> tuple[bytes, int] | None:
        """The packed bytes and the stamp (monotonic ns) of a shared record (for comm)."""
        r = self._record(record)
        return self._read(self._slots[(agent if r.shared else 0, r.name)])

    def items(self) -> Iterator[tuple[int, Record, Value | None]]:
        """Every record of every area: (agent, record, value or None); agent 0 is private."""
        for record in self.schema.records:
            agents = range(1, self.schema.agents + 1) if record.shared else [self.agent]
            for agent in agents:
                yield (agent if record.shared else 0), record, self.get(agent, record.name)

    def _record(self, name: str) -> Record:
        if self._closed:
            raise RtdbError("this database handle is closed")
        try:
            return self._records[name]
        except KeyError:
            raise RtdbError(
                f"no record {name!r}; this database has {', '.join(self._records)}"
            ) from None

    def _write(self, area: int, record: Record, data: bytes, stamp: int) -> None:
        slot = self._slots[(area, record.name)]
        view = self._view
        generation = _U64.unpack_from(view, slot.offset)[0]
        at = slot.buffers[(generation + 1) & 1]
        writing = (_U64.unpack_from(view, at)[0] + 1) | 1  # odd (a dead writer's stays odd)
        _U64.pack_into(view, at, writing)
        view[at + _BUFFER_HEAD : at + _BUFFER_HEAD + slot.size] = data
        _STAMP.pack_into(view, at + 8, stamp, zlib.crc32(data))
        _U64.pack_into(view, at, writing + 1)  # even: whole
        _U64.pack_into(view, slot.offset, generation + 1)

    def _read(self, slot: _Slot) -> tuple[bytes, int] | None:
        view, size = self._view, slot.size
        for _ in range(READ_TRIES):
            newest = _U64.unpack_from(view, slot.offset)[0] & 1
            at = slot.buffers[newest]
            before, stamp, crc = _BUFFER.unpack_from(view, at)
            data = bytes(view[at + _BUFFER_HEAD : at + _BUFFER_HEAD + size])
            if before & 1 or _U64.unpack_from(view, at)[0] != before:
                continue  # the writer is (or was) in this buffer: read again
            if _U64.unpack_from(view, slot.offset)[0] & 1 != newest:
                # The writer finished a put into this buffer but had not yet advanced the
                # generation when the get began: taking it, the next get (led by the
                # generation to the other buffer) would return the value before it.
                continue
            if stamp == 0:
                return None  # never written (a first put writes the other buffer)
            if CHECK_CRC and zlib.crc32(data) != crc:
                continue
            return data, stamp
        raise RtdbError(f"a record of {self.path} changed under {READ_TRIES} reads in a row")


def _write_header(block: mmap.mmap, schema: Schema, size: int) -> None:
    text = schema.canonical.encode()
    if _SCHEMA_AT + 4 + len(text) > HEADER_SIZE:
        raise RtdbError(f"the declaration of {schema.name!r} is too long for the block's header")
    _HEAD.pack_into(
        block,
        0,
        MAGIC,
        VERSION,
        HEADER_SIZE,
        schema.digest,
        schema.agents,
        len(schema.records),
        size,
    )
    struct.pack_into("<I", block, _SCHEMA_AT, len(text))
    block[_SCHEMA_AT + 4 : _SCHEMA_AT + 4 + len(text)] = text


def _check_header(block: mmap.mmap, schema: Schema, size: int, path: Path) -> None:
    if len(block) < HEADER_SIZE:
        raise RtdbError(f"{path} is not a real-time database block (too short)")
    magic, version, _, digest, *_ = _HEAD.unpack_from(block, 0)
    if magic != MAGIC or version != VERSION:
        raise RtdbError(f"{path} is not a version-{VERSION} real-time database block")
    if digest == schema.digest and len(block) == size:
        return
    damaged = RtdbError(
        f"{path} is open with another declaration, and the one it holds is damaged: "
        "remove it once no process of the robot uses it"
    )
    try:
        differ, teams = _differences(block, schema)
    except (ValueError, KeyError, IndexError, TypeError, struct.error, RecursionError):
        # ValueError covers JSONDecodeError, UnicodeDecodeError and too many digits
        raise damaged from None
    if not differ and not teams:
        # The same declaration, yet another digest or size: the header or the file's length
        # was damaged, not declared otherwise.
        raise damaged
    what = f"records {', '.join(differ)} differ{teams}" if differ else teams.removeprefix("; ")
    raise RtdbError(
        f"database {schema.name!r} is open with another declaration: {what}. Every process "
        "of a robot must use the same record file"
    )


def _differences(block: mmap.mmap, schema: Schema) -> tuple[list[str], str]:
    """The records whose declarations differ between the block's and ``schema``, and a
    clause on the team sizes if they differ."""
    (length,) = struct.unpack_from("<I", block, _SCHEMA_AT)
    if length > HEADER_SIZE - _SCHEMA_AT - 4:
        raise ValueError("declaration longer than the header")
    theirs = json.loads(bytes(block[_SCHEMA_AT + 4 : _SCHEMA_AT + 4 + length]))
    ours = json.loads(schema.canonical)
    mine = {r[1]: r for r in ours["records"]}
    other = {str(r[1]): r for r in theirs["records"]}
    differ = sorted(n for n in mine.keys() | other.keys() if mine.get(n) != other.get(n))
    teams = (
        f"; {theirs['agents']} agents there, {ours['agents']} here"
        if theirs["agents"] != ours["agents"]
        else ""
    )
    return differ, teams
