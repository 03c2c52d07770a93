"""Team frames: authenticated, never replayed, and no datagram crashes the reader."""

from __future__ import annotations

import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rtdb import RtdbError, parse_schema
from rtdb.wire import MAX_DATAGRAM, FrameReader, FrameWriter

KEY = b"the team's shared key, 32 bytes!"
SCHEMA = parse_schema(
    {
        "rtdb": {"name": "wire", "agents": 4},
        "record": [
            {"id": 1, "name": "ball", "format": "<?ff", "period_ms": 100},
            {"id": 2, "name": "state", "format": "<BB", "period_ms": 500},
            {"id": 9, "name": "big", "format": "<100Q", "period_ms": 1000},
        ],
    }
)
BALL, STATE, BIG = SCHEMA.records


def frame_from_agent_2() -> bytes:
    writer = FrameWriter(team=7, agent=2, key=KEY)
    return writer.encode([(BALL, BALL.pack((True, 1.0, 2.0)), 120.4)])


def test_a_frame_round_trips_with_its_records_and_their_ages():
    writer = FrameWriter(team=7, agent=2, key=KEY)
    reader = FrameReader(SCHEMA, team=7, agent=1, key=KEY)
    datagram = writer.encode(
        [(BALL, BALL.pack((True, 1.0, 2.0)), 120.4), (STATE, STATE.pack((0, 3)), 0.0)]
    )
    frame = reader.read(datagram)
    assert frame is not None and frame.agent == 2
    assert frame.records == (("ball", BALL.pack((True, 1.0, 2.0)), 120), ("state", b"\x00\x03", 0))
    assert reader.taken == 1 and not reader.dropped


def test_forged_replayed_foreign_and_truncated_frames_are_dropped_and_counted():
    writer = FrameWriter(team=7, agent=2, key=KEY)
    reader = FrameReader(SCHEMA, team=7, agent=1, key=KEY)
    good = writer.encode([(BALL, BALL.pack((True, 1.0, 2.0)), 5)])
    assert reader.read(good) is not None
    assert reader.read(good) is None  # heard again: a replay
    forged = bytearray(writer.encode([(BALL, BALL.pack((True, 1.0, 2.0)), 5)]))
    forged[-20] ^= 0x01  # one bit of the ball changed on the way
    assert reader.read(bytes(forged)) is None
    other_key = FrameWriter(team=7, agent=3, key=b"x" * 32).encode([])
    assert reader.read(other_key) is None
    other_team = FrameWriter(team=8, agent=3, key=KEY).encode([])
    assert reader.read(other_team) is None
    assert reader.read(good[:10]) is None
    own = FrameWriter(team=7, agent=1, key=KEY).encode([])
    assert reader.read(own) is None
    assert reader.dropped == {
        "replay": 1,
        "bad tag": 2,
        "another team": 1,
        "short": 1,
        "own": 1,
    }
    assert reader.taken == 1


def test_a_frame_too_big_for_a_datagram_is_refused_when_built():
    writer = FrameWriter(team=7, agent=2, key=KEY)
    one = writer.encode([(BIG, bytes(BIG.size), 0)])
    assert len(one) <= MAX_DATAGRAM
    with pytest.raises(RtdbError, match="at most 1400"):
        writer.encode([(BIG, bytes(BIG.size), 0)] * 2)
    with pytest.raises(RtdbError, match="at least 16 bytes"):
        FrameWriter(team=7, agent=2, key=b"short")


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=1600))
def test_no_datagram_crashes_the_reader(datagram):
    reader = FrameReader(SCHEMA, team=7, agent=1, key=KEY)
    assert reader.read(datagram) is None  # without the key nothing passes
    assert sum(reader.dropped.values()) == 1


@settings(max_examples=300, deadline=None)
@given(st.integers(min_value=0, max_value=60), st.integers(min_value=0, max_value=255))
def test_any_byte_changed_in_a_frame_drops_it(position, value):
    datagram = bytearray(frame_from_agent_2())
    position %= len(datagram)
    if datagram[position] == value:
        return
    datagram[position] = value
    reader = FrameReader(SCHEMA, team=7, agent=1, key=KEY)
    assert reader.read(bytes(datagram)) is None


def test_a_team_mate_frame_with_lengths_that_do_not_add_up_is_malformed_not_a_crash():
    # Authentic (the key is right) but built wrong: a record longer than the frame.
    import hashlib
    import hmac

    body = struct.pack("<4sBBBBQ", b"HVT1", 7, 2, 1, 0, 10**18) + struct.pack("<BHH", 1, 0, 9)
    datagram = body + hmac.new(KEY, body, hashlib.sha256).digest()[:16]
    reader = FrameReader(SCHEMA, team=7, agent=1, key=KEY)
    assert reader.read(datagram) is None and reader.dropped == {"malformed": 1}
