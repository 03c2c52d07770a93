"""The servo HAL: real dynamixel-sdk and pyserial against the emulated AX-12A bus on a pty."""

from __future__ import annotations

import threading

import pytest
import serial

from hal.emulated.dynamixel import EmulatedServoBus, packet
from hal.robot_description import (
    JointLimitError,
    Robot,
    RobotDescriptionError,
    load_robot_description,
    parse_robot_description,
)
from hal.servo import (
    DynamixelBus,
    ServoAlarmError,
    ServoCommError,
    ServoError,
    ServoTimeoutError,
)

ROBOT_FILE = "bioloid/data/bioloid-humanoid.toml"


@pytest.fixture
def emulated():
    """Three servos with time frozen: only ``advance`` moves their physics."""
    with EmulatedServoBus([1, 2, 3], clock=lambda: 0.0) as bus:
        yield bus


@pytest.fixture
def bus(emulated):
    with DynamixelBus(emulated.port) as b:
        yield b


def exchange(port: str, request: bytes, reply_length: int) -> bytes:
    with serial.Serial(port, 1_000_000, timeout=0.2) as s:
        s.write(request)
        return s.read(reply_length)


def test_the_e_manuals_example_packets_get_the_e_manuals_answers(emulated):
    assert exchange(emulated.port, bytes.fromhex("FFFF010201FB"), 6) == bytes.fromhex(
        "FFFF010200FC"
    )
    # Read the present temperature (address 43, 1 byte): 32 C.
    assert exchange(emulated.port, bytes.fromhex("FFFF0104022B01CC"), 7) == bytes.fromhex(
        "FFFF01030020DB"
    )


def test_bad_checksum_unknown_instruction_and_broadcast(emulated):
    bad = bytearray(packet(1, 1))
    bad[-1] ^= 0xFF
    assert exchange(emulated.port, bytes(bad), 6) == packet(1, 1 << 4)  # checksum error bit
    assert exchange(emulated.port, packet(1, 0x42), 6) == packet(1, 1 << 6)  # instruction bit
    assert exchange(emulated.port, packet(0xFE, 1), 6) == b""  # broadcast: no reply


def test_reg_write_waits_for_action_and_reset_restores_the_factory_table(emulated):
    emulated.servos[2].table[24] = 1  # torque on
    assert exchange(emulated.port, packet(2, 4, [30, 0x00, 0x03]), 6) == packet(2, 0)
    assert emulated.servos[2].table[44] == 1 and emulated.servos[2].table[30:32] == b"\x00\x02"
    assert exchange(emulated.port, packet(0xFE, 5), 6) == b""  # ACTION, broadcast
    assert emulated.servos[2].table[30:32] == (768).to_bytes(2, "little")
    # RESET answers from the id it was sent to (as the e-manual's example does), then is id 1.
    assert exchange(emulated.port, packet(2, 6), 6) == packet(2, 0)
    assert emulated.servos[1].table.get("goal_position") == 512


def test_status_return_level_one_answers_only_reads(emulated, bus):
    with pytest.raises(ServoTimeoutError):  # the new level already holds for this write
        bus.write(3, "status_return_level", 1)
    assert bus.read(3, "present_voltage") == pytest.approx(12.0)
    with pytest.raises(ServoTimeoutError, match=r"servo 3 .* did not answer"):
        bus.write(3, "led", 1)
    assert emulated.servos[3].table[25] == 1  # written all the same


def test_ping_scan_and_registers_in_physical_units(bus):
    assert bus.ping(1) == 12
    assert bus.scan(range(1, 6)) == [1, 2, 3]
    assert bus.read(1, "present_temperature") == 32
    assert bus.read(1, "return_delay") == 500  # us, factory default
    bus.write(1, "return_delay", 0)
    assert bus.read(1, "return_delay") == 0
    assert bus.read(1, "ccw_angle_limit") == pytest.approx(149.7, abs=0.01)
    with pytest.raises(ValueError, match=r"goal_position: 200 is outside -150\.\.149\.7"):
        bus.write(1, "goal_position", 200)
    with pytest.raises(ValueError, match="read-only"):
        bus.write(1, "present_position", 0)
    with pytest.raises(ValueError, match="unknown AX-12A register 'goal'"):
        bus.read(1, "goal")


def test_a_pose_in_one_sync_write_moves_each_servo_at_its_speed(emulated, bus):
    bus.sync_write("torque_enable", {1: 1, 2: 1, 3: 1})
    bus.sync_write("moving_speed", {1: 60.0, 2: 60.0, 3: 60.0})
    assert emulated.wait_for_packets(2)
    seen = emulated.packets_seen
    bus.sync_write("goal_position", {1: 30.0, 2: -30.0, 3: 0.0})
    assert emulated.wait_for_packets(seen + 1)  # one packet for the whole pose
    assert not emulated.wait_for_packets(seen + 2, timeout=0.05)
    emulated.advance(0.25)  # 60 deg/s for 0.25 s: 15 deg of the way
    halfway = bus.read_many([1, 2], "present_position")
    assert halfway[1] == pytest.approx(15, abs=1.5) and halfway[2] == pytest.approx(-15, abs=1.5)
    assert bus.read(1, "moving") == 1
    assert bus.read(1, "present_speed") == pytest.approx(60, rel=0.15)
    emulated.advance(1.0)
    assert bus.read(1, "present_position") == pytest.approx(30, abs=0.3)
    assert bus.read(1, "moving") == 0


def test_a_silent_servo_times_out_and_a_corrupt_reply_is_reported(emulated, bus):
    emulated.silence(2)
    with pytest.raises(ServoTimeoutError, match=r"servo 2 .* did not answer"):
        bus.read(2, "present_position")
    emulated.silence(2, False)
    assert bus.ping(2) == 12
    emulated.corrupt_replies(1)
    with pytest.raises(ServoCommError, match="Incorrect status packet"):
        bus.read(1, "present_position")
    assert bus.read(1, "present_position") == 0


def test_overload_and_overheating_become_alarms_and_shut_torque_off(emulated, bus):
    bus.write(1, "torque_enable", 1)
    bus.write(1, "torque_limit", 50)
    emulated.apply_torque(1, 80)  # more than the torque limit
    with pytest.raises(ServoAlarmError, match="servo 1 reports overload") as err:
        bus.read(1, "present_load")
    assert err.value.flags == ("overload (the load exceeds the torque limit)",)
    emulated.apply_torque(1, 0)
    bus.write(2, "torque_enable", 1)
    emulated.apply_torque(2, 95)  # sustained, below the limit: the servo heats up
    assert bus.read(2, "present_load") == pytest.approx(95, abs=0.2)
    emulated.advance(300)
    with pytest.raises(ServoAlarmError, match="overheating"):
        bus.read(2, "present_temperature")


def test_a_goal_outside_the_angle_limits_is_refused_by_the_servo(bus):
    bus.write(3, "ccw_angle_limit", 60.0)
    with pytest.raises(ServoAlarmError, match="angle limit"):
        bus.write(3, "goal_position", 90.0)


def test_one_lock_lets_threads_share_the_bus(emulated):
    """Three threads reading through one bus: none is refused as the port's second user, nor
    garbles another's packets. The emulator shares this process, and on a loaded machine it
    may miss the SDK's 34 ms wait for a status now and then (1 run in 60 with both cores
    busy): such a read is tried again, as on a real bus, and at most two of the 120 are."""
    errors: list[Exception] = []
    with DynamixelBus(emulated.port, retries=1) as bus:

        def hammer(servo_id: int) -> None:
            for _ in range(40):
                try:
                    bus.read(servo_id, "present_position")
                except Exception as exc:  # a port-busy failure would land here
                    errors.append(exc)

        threads = [threading.Thread(target=hammer, args=(i,)) for i in (1, 2, 3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert errors == []
    assert bus.retried <= 2


def test_robot_poses_respect_directions_and_limits():
    description = load_robot_description(ROBOT_FILE)
    frozen = EmulatedServoBus(description.ids, clock=lambda: 0.0)
    with frozen as emulated, DynamixelBus(emulated.port) as bus:
        robot = Robot(bus, description)
        robot.start()  # returns once the bus has handled all of it (its last packet is a read)
        assert emulated.servos[19].table[5] == 0  # return delay 0 at start
        seen = emulated.packets_seen
        robot.set_pose({"r_hip_pitch": 20.0, "l_hip_pitch": 20.0, "head_pan": -45.0})
        assert emulated.wait_for_packets(seen + 1, timeout=10)  # slow under load, not lost
        emulated.advance(1.0)
        got = robot.positions(["r_hip_pitch", "l_hip_pitch", "head_pan"])
        assert got == pytest.approx(
            {"r_hip_pitch": 20, "l_hip_pitch": 20, "head_pan": -45}, abs=0.3
        )
        # Mirrored servo: the same joint angle is the opposite servo angle.
        right, left = bus.read(11, "present_position"), bus.read(12, "present_position")
        assert right == pytest.approx(-left)
        with pytest.raises(JointLimitError, match=r"'head_tilt': 45\.0 deg is outside"):
            robot.set_pose({"head_tilt": 45.0})
        with pytest.raises(KeyError, match="unknown joint tail"):
            robot.set_pose({"tail": 1.0})


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"format": "pypot"}, "format"),
        ({"servos": {"a": {"id": 1}, "b": {"id": 1}}}, "servos.b.id: id 1 is also 'a'"),
        ({"servos": {"a": {"id": 1, "direction": 2}}}, "servos.a.direction"),
        ({"servos": {"a": {"id": 1, "limits": [10, -10]}}}, "servos.a.limits"),
        ({"servos": {"a": {"id": 1, "speed": 3}}}, "servos.a: unknown key 'speed'"),
        ({"servos": {"a": {"id": "1"}}}, "servos.a.id: '1' is not an integer"),
        ({"servos": {"a": {"id": 1, "offset": float("inf")}}}, "servos.a.offset"),
        ({"servos": {"a": 5}}, "servos.a: expected a table"),
        ({"servos": []}, "servos: no servos"),
    ],
)
def test_bad_robot_descriptions_name_the_field(change, message):
    data = {"format": "humanoid-vision-robot", "version": 1, "servos": {"a": {"id": 1}}}
    data.update(change)
    with pytest.raises(RobotDescriptionError, match=message):
        parse_robot_description(data, "robot.toml")


def test_a_missing_port_is_one_clear_error():
    with pytest.raises(ServoError, match="cannot open servo bus /dev/ttyUSB9"):
        DynamixelBus("/dev/ttyUSB9")
