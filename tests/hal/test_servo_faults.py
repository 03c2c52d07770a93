"""The servo bus under bad input and faults: the emulator resynchronises after garbage and never
goes mute, a host that flushes before each packet loses nothing, bad arguments are one clear
error and leave the bus usable, a vanished port is an error and not a stuck port, and lost
status packets are tried again and counted."""

from __future__ import annotations

import math

import pytest
import serial
from hypothesis import given, settings
from hypothesis import strategies as st

from hal.emulated.dynamixel import EmulatedServoBus, packet, split_packets
from hal.servo import (
    DynamixelBus,
    ServoArgumentError,
    ServoCommError,
    ServoError,
    ServoTimeoutError,
)

PING_1 = packet(1, 1)
PONG_1 = packet(1, 0)


@pytest.fixture
def emulated():
    with EmulatedServoBus([1, 2, 3], clock=lambda: 0.0) as bus:
        yield bus


def ping_after(port: str, garbage: bytes, timeout: float = 0.2) -> tuple[bytes, int]:
    """Send ``garbage``, then a PING of servo 1 (trying twice, as a host does after a timeout);
    return what came back and how many tries it took."""
    with serial.Serial(port, 1_000_000, timeout=timeout) as s:
        s.write(garbage)
        tries, reply = 0, b""
        while tries < 2 and not reply:
            tries += 1
            s.write(PING_1)
            reply = s.read(6)
        return reply, tries


@pytest.mark.parametrize(
    "garbage",
    [
        bytes.fromhex("FFFF0100"),  # length 0: killed the serving thread before
        bytes.fromhex("FFFF01"),  # a truncated header
        bytes.fromhex("FFFF01FA03"),  # a length byte promising 250 more bytes
        bytes.fromhex("FFFFFFFF"),
        b"\x00\x55\xaa",
    ],
    ids=["length-0", "truncated-header", "big-length", "all-ff", "noise"],
)
def test_after_garbage_a_ping_is_answered_at_once(emulated, garbage):
    reply, tries = ping_after(emulated.port, garbage)
    assert reply == PONG_1
    assert tries == 1  # answered at the first ping, not after ~40 swallowed ones


def test_a_whole_packet_with_a_bad_checksum_gets_its_error_and_the_bus_goes_on(emulated):
    with serial.Serial(emulated.port, 1_000_000, timeout=0.2) as s:
        s.write(bytes.fromhex("FFFF01020000"))  # length 2, checksum wrong
        assert s.read(6) == packet(1, 1 << 4)
        s.write(PING_1)
        assert s.read(6) == PONG_1


def test_a_servo_whose_id_is_written_answers_to_the_new_id(emulated):
    with DynamixelBus(emulated.port) as bus:
        bus.write(1, "id", 7)
        assert bus.ping(7) == 12
        with pytest.raises(ServoTimeoutError):
            bus.ping(1)
        assert sorted(emulated.servos) == [2, 3, 7]


def test_a_host_that_flushes_before_each_packet_loses_no_write(emulated):
    # pypot resets the output buffer before every packet; on a pty that discards what the
    # emulator has not read yet. With the factory return delay (500 us) 56 of 200 were lost.
    assert emulated.register(1, "return_delay") == 250
    lost = 0
    with serial.Serial(emulated.port, 1_000_000, timeout=0.05) as s:
        for k in range(200):
            s.reset_output_buffer()
            s.write(packet(1, 3, [25, k % 2]))  # WRITE led
            if s.read(6) != packet(1, 0):
                lost += 1
    assert lost == 0
    assert emulated.register(1, "led") == 1


@given(st.binary(max_size=64))
@settings(max_examples=150, deadline=None)
def test_split_packets_never_fails_and_keeps_what_follows_garbage(garbage):
    buffer = bytearray(garbage + PING_1)
    packets = split_packets(buffer, stale=False)
    packets += split_packets(buffer, stale=True)
    assert all(p[:2] == b"\xff\xff" and p[3] >= 2 and len(p) == 4 + p[3] for p in packets)
    # The PING after the garbage comes out whole unless the garbage's own packet swallowed it.
    if b"\xff" not in garbage:
        assert packets[-1] == PING_1


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda bus: bus.ping(-1), "servo id -1"),
        (lambda bus: bus.ping(True), "servo id True"),
        (lambda bus: bus.read_raw(1, 300, 1), "address 300"),
        (lambda bus: bus.read_raw(1, 3, 4), "size 4"),
        (lambda bus: bus.write_raw(1, 25, 1, 300), "raw value 300"),
        (lambda bus: bus.sync_write("goal_position", {300: 0.0}), "servo id 300"),
        (lambda bus: bus.write(1, "goal_position", math.inf), "not a finite number"),
        (lambda bus: bus.write(1, "goal_position", "0"), "not a finite number"),
        (lambda bus: bus.write(1, "goal_position", 400.0), "goal_position: 400"),
        (lambda bus: bus.write(1, "present_load", 1), "read-only"),
    ],
)
def test_a_bad_argument_is_one_clear_error_and_the_bus_goes_on(emulated, call, message):
    # The ping after it may be tried again: on a CI machine with both cores taken, the
    # emulator's thread once missed the SDK's 34 ms status timeout. A bus the bad argument
    # broke still fails every try.
    with DynamixelBus(emulated.port, retries=2) as bus:
        with pytest.raises(ServoArgumentError, match=message):
            call(bus)
        assert bus.ping(1) == 12


def test_a_vanished_port_is_an_error_each_time_not_a_stuck_port():
    emulated = EmulatedServoBus([1])
    bus = DynamixelBus(emulated.port)
    assert bus.ping(1) == 12
    emulated.close()  # the adapter is unplugged
    for _ in range(3):
        with pytest.raises(ServoCommError, match=r"ping on .* failed: the port said"):
            bus.ping(1)
    bus.close()
    with pytest.raises(ServoError, match="is closed"):
        bus.ping(1)


def test_a_lost_status_packet_is_tried_again_and_counted(emulated):
    with DynamixelBus(emulated.port, retries=2) as bus:
        emulated.corrupt_replies(1)
        assert bus.read(1, "present_position") == pytest.approx(0.0)
        # One retry for the lost reply; on a busy machine the retry's own reply can come too
        # late for the timeout and be tried once more (seen in CI), each counted.
        assert bus.retried in (1, 2)
        before = bus.retried
        emulated.corrupt_replies(5)
        with pytest.raises(ServoCommError):
            bus.ping(1)
        assert bus.retried == before + 2  # both retries used, then the error
    with DynamixelBus(emulated.port) as strict:  # no retries: the first loss is the error
        emulated.corrupt_replies(1)
        with pytest.raises(ServoCommError):
            strict.ping(1)


@given(garbage=st.binary(max_size=300))
@settings(max_examples=60, deadline=None)
def test_after_any_bytes_the_running_emulator_answers_a_ping(garbage):
    with EmulatedServoBus([1], clock=lambda: 0.0) as bus:
        reply, _ = ping_after(bus.port, garbage, timeout=0.05)
        # The garbage may itself hold a whole packet for servo 1: its answer comes first.
        with serial.Serial(bus.port, 1_000_000, timeout=0.05) as s:
            for _ in range(3):
                if reply == PONG_1:
                    break
                s.reset_input_buffer()
                s.write(PING_1)
                reply = s.read(6)
        assert reply == PONG_1
        assert bus._thread.is_alive()
