"""Team frames on the wire: what one agent sends in its TDMA slot, authenticated.

One datagram per agent per round carries every record due (piggybacked, thesis section 3.5),
at most ``MAX_DATAGRAM`` bytes. Little-endian:

==========  =====  ===========================================================================
field       bytes
==========  =====  ===========================================================================
magic       4      ``b"HVT1"`` (format version 1)
team        1      the team's id: the other team on the channel sends another
agent       1      the sender, 1..8
count       1      records that follow
flags       1      0
counter     8      strictly rising per sender (its clock's nanoseconds at sending, or one more
                   than its last): a frame heard again is a replay
records     ...    per record: id (1), age in ms when sent (2, at most 65 535), length (2),
                   the record's packed bytes
tag         16     HMAC-SHA256 of everything before it under the team's key, first 16 bytes
==========  =====  ===========================================================================

``FrameReader.read`` returns a ``TeamFrame`` or None, and counts why it dropped each datagram
that was not one (``dropped``): short, not ours (magic), another team, a bad tag (forged or
damaged), a replay, malformed (lengths that do not add up), unknown record ids or sizes that do
not match the declaration, and our own frames heard back. Nothing in a dropped datagram ever
reaches the database, and no datagram raises.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

from rtdb.errors import RtdbError
from rtdb.schema import Record, Schema

MAGIC = b"HVT1"
MAX_DATAGRAM = 1400
TAG_BYTES = 16
MIN_KEY_BYTES = 16
MAX_AGE_MS = 0xFFFF
_HEADER = struct.Struct("<4sBBBBQ")
_RECORD = struct.Struct("<BHH")
HEADER_BYTES = _HEADER.size
RECORD_HEADER_BYTES = _RECORD.size


@dataclass(frozen=True)
class TeamFrame:
    """A frame that passed every check: its sender, counter and records (name, packed
    bytes, age in ms when sent)."""

    agent: int
    counter: int
    records: tuple[tuple[str, bytes, int], ...]


def check_key(key: bytes) -> bytes:
    if len(key) < MIN_KEY_BYTES:
        raise RtdbError(f"a team key has at least {MIN_KEY_BYTES} bytes; this one has {len(key)}")
    return key


def _tag(key: bytes, body: bytes) -> bytes:
    return hmac.new(key, body, hashlib.sha256).digest()[:TAG_BYTES]


class FrameWriter:
    """Builds one agent's frames (module docstring)."""

    def __init__(self, team: int, agent: int, key: bytes) -> None:
        if not 0 <= team <= 255 or not 1 <= agent <= 8:
            raise RtdbError(f"team {team}, agent {agent}: a team is 0..255, an agent 1..8")
        self.team, self.agent, self.key = team, agent, check_key(key)
        self._counter = 0

    def encode(self, records: Sequence[tuple[Record, bytes, float]]) -> bytes:
        """A frame of ``records`` (each: declaration, packed bytes, age in ms).

        Raises
        ------
        RtdbError
            A record's bytes do not match its declaration, or the frame would pass
            ``MAX_DATAGRAM`` (the schedule must not put that much in one slot).
        """
        self._counter = max(self._counter + 1, time.time_ns())
        parts = [_HEADER.pack(MAGIC, self.team, self.agent, len(records), 0, self._counter)]
        for record, data, age_ms in records:
            if len(data) != record.size:
                raise RtdbError(f"record {record.name!r} is {record.size} bytes; got {len(data)}")
            age = min(max(round(age_ms), 0), MAX_AGE_MS)
            parts.append(_RECORD.pack(record.id, age, len(data)))
            parts.append(data)
        body = b"".join(parts)
        if len(body) + TAG_BYTES > MAX_DATAGRAM:
            raise RtdbError(
                f"a frame of {len(records)} records is {len(body) + TAG_BYTES} bytes; a "
                f"datagram carries at most {MAX_DATAGRAM}"
            )
        return body + _tag(self.key, body)


class FrameReader:
    """Checks and decodes the team's frames for agent ``agent`` (module docstring)."""

    def __init__(self, schema: Schema, team: int, agent: int, key: bytes) -> None:
        self.schema, self.team, self.agent, self.key = schema, team, agent, check_key(key)
        self._by_id = {r.id: r for r in schema.records if r.shared}
        self._last: dict[int, int] = {}  # the highest counter taken from each agent
        self.dropped: Counter[str] = Counter()
        self.taken = 0

    def read(self, datagram: bytes) -> TeamFrame | None:
        frame = self._check(datagram)
        if frame is not None:
            self.taken += 1
        return frame

    def _drop(self, reason: str) -> None:
        self.dropped[reason] += 1

    def _check(self, datagram: bytes) -> TeamFrame | None:
        if len(datagram) < _HEADER.size + TAG_BYTES or len(datagram) > MAX_DATAGRAM:
            self._drop("short" if len(datagram) < _HEADER.size + TAG_BYTES else "oversized")
            return None
        magic, team, agent, count, _, counter = _HEADER.unpack_from(datagram)
        if magic != MAGIC:
            self._drop("not ours")
            return None
        if team != self.team:
            self._drop("another team")
            return None
        body, tag = datagram[:-TAG_BYTES], datagram[-TAG_BYTES:]
        if not hmac.compare_digest(tag, _tag(self.key, body)):
            self._drop("bad tag")
            return None
        # Authentic from here on: what follows is a team-mate's mistake, not an attack.
        if agent == self.agent:
            self._drop("own")
            return None
        if not 1 <= agent <= self.schema.agents:
            self._drop("malformed")
            return None
        if counter <= self._last.get(agent, 0):
            self._drop("replay")
            return None
        records, at = [], _HEADER.size
        for _ in range(count):
            if at + _RECORD.size > len(body):
                self._drop("malformed")
                return None
            rid, age, length = _RECORD.unpack_from(body, at)
            at += _RECORD.size
            record = self._by_id.get(rid)
            if record is None or length != record.size:
                self._drop("unknown record" if record is None else "size mismatch")
                return None
            if at + length > len(body):
                self._drop("malformed")
                return None
            records.append((record.name, bytes(body[at : at + length]), age))
            at += length
        if at != len(body):
            self._drop("malformed")
            return None
        self._last[agent] = counter
        return TeamFrame(agent, counter, tuple(records))
