"""Team frames on the wire: what one agent sends in its TDMA slot, authenticated.

One datagram per agent per round carries every record due (piggybacked, thesis section 3.5),
at most ``MAX_DATAGRAM`` bytes. Little-endian:

==========  =====  ===========================================================================
field       bytes
==========  =====  ===========================================================================
magic       4      ``b"HVT2"`` (format version 2)
team        1      the team's id: the other team on the channel sends another
agent       1      the sender, 1..8
count       1      records that follow
heard       1      echoes that follow
epoch       8      the sender's epoch: random, drawn once when its comm process starts
counter     4      the sender's frames in this epoch, from 1: a frame heard again is a replay
echoes      13     per team-mate heard lately: its agent (1), epoch (8) and the highest counter
                   heard from it (4)
records     ...    per record: id (1), age in ms when sent (2, at most 65 535), length (2),
                   the record's packed bytes
tag         16     HMAC-SHA256 of everything before it under the team's key, first 16 bytes
==========  =====  ===========================================================================

**Replay across restarts.** No clock is read: a counter rises within an epoch, and a new epoch
is proved fresh by the echoes, not by time. A reader takes a frame only when it echoes the
reader's own current epoch with a counter at most ``fresh_frames`` frames old: its sender heard
this reader within the last ``fresh_frames`` rounds. A frame recorded earlier, replayed after
either side restarts or after its sender died, echoes an epoch or a counter that is no longer
fresh and is dropped (``stale``); one heard again within the window is a replay by its counter.
A frame that fails only freshness is still heard (its sender is echoed back), so two agents
that start meet within two rounds. ``docs/rtdb.md`` says what someone who records the team's
traffic can and cannot do.

``FrameReader.read`` returns a ``TeamFrame`` or None, and counts why it dropped each datagram
that was not one (``dropped``): short, not ours (magic), another team, a bad tag (forged or
damaged), a replay, an old epoch (its sender has restarted since), stale (no fresh echo of this
reader), malformed (lengths that do not add up), unknown record ids or sizes that do not match
the declaration, and our own frames heard back. Nothing in a dropped datagram ever reaches the
database, and no datagram raises.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import struct
from collections import Counter, OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

from rtdb.errors import RtdbError
from rtdb.schema import Record, Schema

MAGIC = b"HVT2"
MAX_DATAGRAM = 1400
TAG_BYTES = 16
MIN_KEY_BYTES = 16
MAX_AGE_MS = 0xFFFF
MAX_COUNTER = 0xFFFF_FFFF
#: How many of its own frames old an echo may be and still prove a frame fresh (the comm
#: process passes its schedule's ``silent_rounds``: one frame a round).
FRESH_FRAMES = 10
#: Epochs per team-mate whose highest counter a reader keeps (replays within the window).
EPOCHS_KEPT = 8
_RETIRED = 1 << 33  # above any counter: the mark of a sender's epoch that is over
_HEADER = struct.Struct("<4sBBBBQI")
_ECHO = struct.Struct("<BQI")
_RECORD = struct.Struct("<BHH")
HEADER_BYTES = _HEADER.size
ECHO_BYTES = _ECHO.size
RECORD_HEADER_BYTES = _RECORD.size

#: An echo: a team-mate's agent number, its epoch and the highest counter heard from it.
Echo = tuple[int, int, int]


@dataclass(frozen=True)
class TeamFrame:
    """A frame that passed every check: its sender, epoch, counter and records (name, packed
    bytes, age in ms when sent)."""

    agent: int
    epoch: int
    counter: int
    records: tuple[tuple[str, bytes, int], ...]


def check_key(key: bytes) -> bytes:
    if len(key) < MIN_KEY_BYTES:
        raise RtdbError(f"a team key has at least {MIN_KEY_BYTES} bytes; this one has {len(key)}")
    return key


def _tag(key: bytes, body: bytes) -> bytes:
    return hmac.new(key, body, hashlib.sha256).digest()[:TAG_BYTES]


def frame_bytes(echoes: int, records: Sequence[Record] = ()) -> int:
    """The size of a frame with ``echoes`` echoes and ``records``, tag included (bytes)."""
    return (
        HEADER_BYTES
        + echoes * ECHO_BYTES
        + sum(RECORD_HEADER_BYTES + r.size for r in records)
        + TAG_BYTES
    )


class FrameWriter:
    """Builds one agent's frames (module docstring), under an epoch of its own.

    Parameters
    ----------
    team, agent : int
        The team's id (0..255) and this agent (1..8).
    key : bytes
        The team's key, at least ``MIN_KEY_BYTES``.
    epoch : int, optional
        Default: 64 random bits, so each start of a comm process is a new epoch.
    """

    def __init__(self, team: int, agent: int, key: bytes, *, epoch: int | None = None) -> None:
        if not 0 <= team <= 255 or not 1 <= agent <= 8:
            raise RtdbError(f"team {team}, agent {agent}: a team is 0..255, an agent 1..8")
        self.team, self.agent, self.key = team, agent, check_key(key)
        self.epoch = secrets.randbits(64) if epoch is None else epoch
        self.counter = 0  # the last frame's; the next is one more

    def encode(
        self, records: Sequence[tuple[Record, bytes, float]], heard: Sequence[Echo] = ()
    ) -> bytes:
        """A frame of ``records`` (each: declaration, packed bytes, age in ms) echoing
        ``heard`` (``FrameReader.echoes``).

        Raises
        ------
        RtdbError
            A record's bytes do not match its declaration, the frame would pass
            ``MAX_DATAGRAM`` (the schedule must not put that much in one slot), or this epoch
            has sent 2**32 - 1 frames (13 years at 10 a second: start the process again).
        """
        if self.counter >= MAX_COUNTER:
            raise RtdbError("this comm epoch has sent all its frames; restart the comm process")
        counter = self.counter + 1
        parts = [
            _HEADER.pack(
                MAGIC, self.team, self.agent, len(records), len(heard), self.epoch, counter
            )
        ]
        parts += [_ECHO.pack(*echo) for echo in heard]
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
        self.counter = counter
        return body + _tag(self.key, body)


class FrameReader:
    """Checks and decodes the team's frames for the agent whose frames ``own`` writes
    (module docstring).

    Parameters
    ----------
    schema : Schema
        The records a frame may carry.
    team : int
        The team's id.
    own : FrameWriter
        This agent's writer: its agent number, epoch and counter are what a fresh frame echoes.
    fresh_frames : int
        How many of this agent's frames old an echo may be (``FRESH_FRAMES``).
    """

    def __init__(
        self, schema: Schema, team: int, own: FrameWriter, *, fresh_frames: int = FRESH_FRAMES
    ) -> None:
        self.schema, self.team, self.own = schema, team, own
        self.agent, self.key = own.agent, own.key
        self.fresh_frames = fresh_frames
        self._by_id = {r.id: r for r in schema.records if r.shared}
        # (agent, epoch) -> the highest counter heard, newest epochs last, a few per agent
        self._last: OrderedDict[tuple[int, int], int] = OrderedDict()
        self._echo: dict[int, tuple[int, int]] = {}  # agent -> (epoch, counter) to echo
        self._taken: dict[int, tuple[int, int]] = {}  # agent -> (epoch, own counter then)
        self._heard_at: dict[int, int] = {}  # agent -> own counter when last echoed
        self.dropped: Counter[str] = Counter()
        self.taken = 0

    def read(self, datagram: bytes) -> TeamFrame | None:
        frame = self._check(datagram)
        if frame is not None:
            self.taken += 1
        return frame

    def echoes(self) -> list[Echo]:
        """What this agent's next frame echoes: each team-mate heard within the window."""
        oldest = self.own.counter - self.fresh_frames
        return [
            (agent, epoch, counter)
            for agent, (epoch, counter) in sorted(self._echo.items())
            if self._heard_at.get(agent, oldest - 1) >= oldest
        ]

    def _drop(self, reason: str) -> None:
        self.dropped[reason] += 1

    def _check(self, datagram: bytes) -> TeamFrame | None:
        if len(datagram) < _HEADER.size + TAG_BYTES or len(datagram) > MAX_DATAGRAM:
            self._drop("short" if len(datagram) < _HEADER.size + TAG_BYTES else "oversized")
            return None
        magic, team, agent, count, n_echoes, epoch, counter = _HEADER.unpack_from(datagram)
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
        # Authentic from here on: what follows is a team-mate's mistake or a replay, not a
        # forgery.
        if agent == self.agent:
            self._drop("own")
            return None
        if not 1 <= agent <= self.schema.agents:
            self._drop("malformed")
            return None
        last = self._last.get((agent, epoch), 0)
        if counter <= last:
            self._drop("old epoch" if last == _RETIRED else "replay")
            return None
        at = _HEADER.size + n_echoes * _ECHO.size
        if at > len(body):
            self._drop("malformed")
            return None
        echoed = [_ECHO.unpack_from(body, _HEADER.size + i * _ECHO.size) for i in range(n_echoes)]
        records = []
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
        self._remember(agent, epoch, counter)
        if not self._fresh(echoed):
            self._drop("stale")
            return None
        taken = self._taken.get(agent)
        if taken is not None and taken[0] != epoch:
            # Its sender restarted: whatever its old process sent, held back and played now,
            # is never taken again.
            self._last[(agent, taken[0])] = _RETIRED
        self._taken[agent] = (epoch, self.own.counter)
        self._echo[agent] = (epoch, counter)
        self._heard_at[agent] = self.own.counter
        return TeamFrame(agent, epoch, counter, tuple(records))

    def _fresh(self, echoed: list[tuple[int, int, int]]) -> bool:
        """Whether a frame's echoes show its sender heard this agent's current epoch within
        the last ``fresh_frames`` of its frames."""
        own = self.own
        return any(
            a == self.agent
            and e == own.epoch
            and own.counter - self.fresh_frames <= c <= own.counter
            for a, e, c in echoed
        )

    def _remember(self, agent: int, epoch: int, counter: int) -> None:
        """An authentic frame not heard before: its counter for the replay check, and its
        sender echoed back, unless that sender's frames of another epoch are being taken
        (so replayed frames of an old epoch cannot make this agent echo the wrong one)."""
        self._last[(agent, epoch)] = counter
        self._last.move_to_end((agent, epoch))
        kept = [key for key in self._last if key[0] == agent]
        for key in kept[:-EPOCHS_KEPT]:
            del self._last[key]
        taken = self._taken.get(agent)
        other_epoch_alive = (
            taken is not None
            and taken[0] != epoch
            and self.own.counter - taken[1] <= self.fresh_frames
        )
        if not other_epoch_alive:
            self._echo[agent] = (epoch, counter)
            self._heard_at[agent] = self.own.counter
