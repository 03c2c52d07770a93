"""Team frames: authenticated, never replayed, and no datagram crashes the reader."""

from __future__ import annotations

import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rtdb import RtdbError, parse_schema
from rtdb.wire import FRESH_FRAMES, MAX_DATAGRAM, FrameReader, FrameWriter, frame_bytes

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


def agent(n: int, **options) -> tuple[FrameWriter, FrameReader]:
    """Agent ``n`` of team 7: its writer and its reader."""
    writer = FrameWriter(team=7, agent=n, key=KEY, **options)
    return writer, FrameReader(SCHEMA, 7, writer)


def meet(*agents: tuple[FrameWriter, FrameReader]) -> None:
    """Two rounds of empty frames among ``agents``: each hears and echoes the others."""
    for _ in range(2):
        for writer, _reader in agents:
            datagram = writer.encode([], [e for w, r in agents if w is writer for e in r.echoes()])
            for other_writer, other_reader in agents:
                if other_writer is not writer:
                    other_reader.read(datagram)


def send(sender: tuple[FrameWriter, FrameReader], records=()) -> bytes:
    writer, reader = sender
    return writer.encode(list(records), reader.echoes())


def ball(x: float = 1.0):
    return (BALL, BALL.pack((True, x, 2.0)), 120.4)


def test_a_frame_round_trips_with_its_records_and_their_ages():
    one, two = agent(1), agent(2)
    meet(one, two)
    frame = one[1].read(send(two, [ball(), (STATE, STATE.pack((0, 3)), 0.0)]))
    assert frame is not None and frame.agent == 2 and frame.epoch == two[0].epoch
    assert frame.records == (("ball", BALL.pack((True, 1.0, 2.0)), 120), ("state", b"\x00\x03", 0))


def test_two_agents_that_start_take_each_others_frames_once_each_has_heard_the_other():
    one, two = agent(1), agent(2)
    first = send(two, [ball()])
    assert one[1].read(first) is None  # agent 2 has not heard agent 1 yet: not proved fresh
    assert one[1].dropped == {"stale": 1}
    assert two[1].read(send(one)) is not None  # agent 1 echoes what it heard of 2 ...
    assert one[1].read(send(two, [ball()])) is not None  # ... and 2 what it heard of 1


def test_forged_replayed_foreign_and_truncated_frames_are_dropped_and_counted():
    one, two = agent(1), agent(2)
    meet(one, two)
    reader = one[1]
    reader.dropped.clear()
    good = send(two, [ball()])
    assert reader.read(good) is not None
    assert reader.read(good) is None  # heard again: a replay
    forged = bytearray(send(two, [ball()]))
    forged[-20] ^= 0x01  # one bit of the ball changed on the way
    assert reader.read(bytes(forged)) is None
    other_key = FrameWriter(team=7, agent=3, key=b"x" * 32).encode([])
    assert reader.read(other_key) is None
    other_team = FrameWriter(team=8, agent=3, key=KEY).encode([])
    assert reader.read(other_team) is None
    assert reader.read(good[:10]) is None
    own = FrameWriter(team=7, agent=1, key=KEY).encode([])
    assert reader.read(own) is None
    assert reader.dropped == {"replay": 1, "bad tag": 2, "another team": 1, "short": 1, "own": 1}


def test_frames_recorded_before_the_receiver_restarts_are_not_taken_after():
    # Issue 29, item 2: frames of agent 2 captured, replayed once agent 1's comm restarted
    # and agent 2 is gone, were taken: a dead team-mate could be faked indefinitely.
    one, two = agent(1), agent(2)
    meet(one, two)
    captured = []
    for _ in range(14):
        captured.append(send(two, [ball()]))
        assert one[1].read(captured[-1]) is not None
        assert two[1].read(send(one)) is not None  # and agent 2 hears agent 1's
    restarted = agent(1)  # the same agent, a new comm process: a new epoch, nothing kept
    for _ in range(3):
        restarted[0].encode([], restarted[1].echoes())
    assert [restarted[1].read(d) for d in captured] == [None] * 14
    assert restarted[1].dropped == {"stale": 14}


def test_frames_recorded_earlier_are_stale_once_their_sender_is_gone():
    # The receiver kept running; agent 2 died. Its frames held back by someone and played
    # once it is gone are taken at most within the freshness window, never after it.
    one, two = agent(1), agent(2)
    meet(one, two)
    held = [send(two, [ball(x)]) for x in range(5)]  # captured, never delivered
    for _ in range(FRESH_FRAMES + 1):  # agent 2 is gone; agent 1 goes on sending
        one[0].encode([], one[1].echoes())
    assert [one[1].read(d) for d in held] == [None] * 5
    assert one[1].dropped["stale"] == 5


def test_a_team_mate_whose_clock_stepped_back_is_heard_after_its_restart(monkeypatch):
    # Issue 29, item 3: agent 2 ran an hour fast, restarted with the right time, and agent 1
    # dropped all its frames as replays. No clock is read now: the epoch is what restarts.
    import time

    one = agent(1)
    hour_ns = 3600 * 10**9
    real = time.time_ns
    monkeypatch.setattr(time, "time_ns", lambda: real() + hour_ns)
    fast = agent(2)
    meet(one, fast)
    assert one[1].read(send(fast, [ball()])) is not None
    monkeypatch.setattr(time, "time_ns", real)
    right = agent(2)
    meet(one, right)
    assert one[1].read(send(right, [ball(3.0)])) is not None
    assert one[1].dropped["replay"] == 0


def test_replayed_frames_of_an_old_epoch_do_not_turn_the_echo_away_from_the_live_one():
    one, two = agent(1), agent(2)
    meet(one, two)
    old = [send(two) for _ in range(3)]
    two = agent(2)  # agent 2 restarts; its old frames are played to agent 1 as it comes back
    meet(one, two)
    one[1].read(send(two))
    for datagram in old:
        one[1].read(datagram)
    assert [e for e in one[1].echoes() if e[0] == 2] == [(2, two[0].epoch, two[0].counter)]
    assert one[1].dropped["old epoch"] == 3


def test_a_frame_too_big_for_a_datagram_is_refused_when_built():
    writer = FrameWriter(team=7, agent=2, key=KEY)
    one = writer.encode([(BIG, bytes(BIG.size), 0)])
    assert len(one) <= MAX_DATAGRAM
    with pytest.raises(RtdbError, match="at most 1400"):
        writer.encode([(BIG, bytes(BIG.size), 0)] * 2)
    with pytest.raises(RtdbError, match="at least 16 bytes"):
        FrameWriter(team=7, agent=2, key=b"short")
    assert len(one) == frame_bytes(0, [BIG])


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=1600))
def test_no_datagram_crashes_the_reader(datagram):
    _, reader = agent(1)
    assert reader.read(datagram) is None  # without the key nothing passes
    assert sum(reader.dropped.values()) == 1


ONE, TWO = agent(1), agent(2)
meet(ONE, TWO)
GOOD = send(TWO, [ball()])


@settings(max_examples=300, deadline=None)
@given(st.integers(min_value=0, max_value=80), st.integers(min_value=0, max_value=255))
def test_any_byte_changed_in_a_frame_drops_it(position, value):
    datagram = bytearray(GOOD)
    position %= len(datagram)
    if datagram[position] == value:
        return
    datagram[position] = value
    reader = FrameReader(SCHEMA, 7, ONE[0])
    reader._echo, reader._heard_at = dict(ONE[1]._echo), dict(ONE[1]._heard_at)
    assert reader.read(bytes(datagram)) is None
    assert FrameReader(SCHEMA, 7, ONE[0]).read(GOOD) is not None  # unchanged, it passes


def test_a_team_mate_frame_with_lengths_that_do_not_add_up_is_malformed_not_a_crash():
    # Authentic (the key is right) but built wrong: a record longer than the frame.
    import hashlib
    import hmac

    body = struct.pack("<4sBBBBQI", b"HVT2", 7, 2, 1, 0, 5, 1) + struct.pack("<BHH", 1, 0, 9)
    datagram = body + hmac.new(KEY, body, hashlib.sha256).digest()[:16]
    _, reader = agent(1)
    assert reader.read(datagram) is None and reader.dropped == {"malformed": 1}
