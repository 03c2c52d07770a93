"""Emulated AX-12A servos answering Dynamixel Protocol 1.0 on a pseudo-terminal.

``EmulatedServoBus(ids)`` opens a pty (``os.openpty``) and answers on its master side from a
thread; ``bus.port`` is the slave's path, which dynamixel-sdk, pyserial or any Dynamixel tool
opens as if it were a USB2Dynamixel. Per the Robotis e-manual:

- instruction ``FF FF ID LEN INST PARAMS CHK``, status ``FF FF ID LEN ERR PARAMS CHK``,
  ``CHK = ~(ID + LEN + ... ) & 0xFF``; nothing is echoed back (a real half-duplex adapter does
  not either, and dynamixel-sdk would read its own packet);
- PING, READ, WRITE, REG_WRITE / ACTION, SYNC_WRITE, RESET; broadcast (0xFE) gets no reply;
- an instruction with a bad checksum is answered with error bit 4 (the servo heard its id);
  an unknown instruction with bit 6; a write outside a register's range with bit 3, a goal
  outside the angle limits with bit 1;
- the control table with its EEPROM (addresses 0-23) and RAM areas and the factory defaults;
  the status return level (0: answer only PING, 1: only READ, 2: everything) and the return
  delay (2 us per unit);
- present position moving toward the goal at the moving speed (0 = as fast as it goes,
  about 114 rpm) once torque is on; present speed and moving flag; load rising while the servo
  holds against an external torque (``apply_torque``), and temperature rising under sustained
  load and cooling back to ambient; overheating and overload alarms from the shutdown mask.

Faults: ``silence(id)`` (the servo stops answering), ``corrupt_replies(n)`` (the next n status
packets get a flipped byte).
"""

from __future__ import annotations

import math
import os
import select
import sys
import threading
import time
import tty
from collections.abc import Callable, Iterable
from types import SimpleNamespace

from hal.servo import AX12A_MODEL, AX12A_REGISTERS, AX12A_TABLE_SIZE, BROADCAST_ID

PING, READ, WRITE, REG_WRITE, ACTION, RESET, SYNC_WRITE = 1, 2, 3, 4, 5, 6, 0x83
ERR_VOLTAGE, ERR_ANGLE, ERR_HEAT, ERR_RANGE, ERR_CHECKSUM, ERR_LOAD, ERR_INSTRUCTION = (
    1 << bit for bit in range(7)
)
TABLE_SIZE = AX12A_TABLE_SIZE
EEPROM_END = 24
MAX_SPEED_DEG_S = 114 * 6.0  # no-load speed at 12 V: 114 rpm
AMBIENT_C = 32.0
#: A packet whose next byte does not come within this is dropped (the bus resynchronises on the
#: next header); at 1 Mbps a byte takes 10 us, at 57600 bps under 0.2 ms.
INTER_BYTE_TIMEOUT_S = 0.005


def checksum(body: Iterable[int]) -> int:
    """Protocol 1.0 checksum of ID, LENGTH, INSTRUCTION/ERROR and the parameters."""
    return ~sum(body) & 0xFF


def packet(servo_id: int, code: int, params: bytes | list[int] = b"") -> bytes:
    """An instruction (``code`` = instruction) or status (``code`` = error) packet."""
    body = [servo_id, len(params) + 2, code, *params]
    return bytes([0xFF, 0xFF, *body, checksum(body)])


class ControlTable(bytearray):
    """An AX-12A control table: the raw bytes (what READ returns and WRITE changes), with each
    register also readable and writable by its name in ``hal.servo.AX12A_REGISTERS`` (raw
    values, little-endian words), so no address is written out twice."""

    def get(self, name: str) -> int:
        address, size = _LAYOUT[name]
        if size == 1:
            return self[address]
        return self[address] | self[address + 1] << 8

    def put(self, name: str, raw: int) -> None:
        address, size = _LAYOUT[name]
        if size == 1:
            self[address] = raw
        else:
            self[address] = raw & 0xFF
            self[address + 1] = raw >> 8


#: name -> (address, size), looked up on every physics step: a plain tuple is quickest.
_LAYOUT = {name: (reg.address, reg.size) for name, reg in AX12A_REGISTERS.items()}

POSITION = AX12A_REGISTERS["goal_position"]  # its scale: degrees per step
SPEED = AX12A_REGISTERS["moving_speed"]  # its scale: degrees/s per unit


#: The factory defaults the e-manual gives (raw values); registers not named are 0.
FACTORY_DEFAULTS = {
    "model_number": AX12A_MODEL,
    "firmware_version": 24,
    "baud_rate": 1,  # 1 Mbps
    "return_delay": 250,  # 500 us
    "cw_angle_limit": 0,
    "ccw_angle_limit": 1023,
    "temperature_limit": 70,  # C
    "min_voltage_limit": 60,  # 0.1 V
    "max_voltage_limit": 140,
    "max_torque": 1023,
    "status_return_level": 2,
    "alarm_led": ERR_HEAT | ERR_LOAD,  # overheating and overload
    "shutdown": ERR_HEAT | ERR_LOAD,
    "cw_compliance_margin": 1,
    "ccw_compliance_margin": 1,
    "cw_compliance_slope": 32,
    "ccw_compliance_slope": 32,
    "goal_position": 512,
    "torque_limit": 1023,  # starts at max torque
    "present_position": 512,
    "present_voltage": 120,  # 12.0 V
    "present_temperature": round(AMBIENT_C),
    "punch": 32,
}


def factory_table(servo_id: int = 1) -> ControlTable:
    """The AX-12A control table as it leaves the factory (e-manual), with ``servo_id``."""
    t = ControlTable(TABLE_SIZE)
    for name, raw in FACTORY_DEFAULTS.items():
        t.put(name, raw)
    t.put("id", servo_id)
    return t


#: Register addresses by name, as attributes (``_AT.goal_position``), for the physics' hot path.
_AT = SimpleNamespace(**{name: reg.address for name, reg in AX12A_REGISTERS.items()})
_PERCENT = AX12A_REGISTERS["torque_limit"].scale  # percent of max torque per unit


def split_packets(buffer: bytearray, stale: bool = False) -> list[bytes]:
    """Take the complete packets out of ``buffer`` (changed in place), resynchronising after
    garbage.

    A packet is ``FF FF ID LEN ... CHK`` with ``LEN >= 2``; what precedes a header is dropped,
    and so is a header with a length below 2. A packet whose checksum fails but which holds
    another header is taken to be cut off by that next packet: the scan goes on from there. With
    ``stale`` (no byte came for a while) an incomplete packet at the front is dropped too.
    """
    packets: list[bytes] = []
    while True:
        start = buffer.find(b"\xff\xff")
        if start < 0:
            keep = 1 if buffer.endswith(b"\xff") else 0  # maybe the first byte of a header
            del buffer[: len(buffer) - keep]
            if stale:
                buffer.clear()
            return packets
        del buffer[:start]
        if len(buffer) >= 3 and buffer[2] == 0xFF:  # FF FF FF: the header starts one later
            del buffer[:1]
            continue
        if len(buffer) < 4 or len(buffer) < 4 + buffer[3]:
            if stale:  # the rest of this packet never came
                del buffer[:2]
                stale = False
                continue
            return packets
        length = buffer[3]
        if length < 2:
            del buffer[:2]
            continue
        raw = bytes(buffer[: 4 + length])
        inner = raw.find(b"\xff\xff", 2)
        if checksum(raw[2:-1]) != raw[-1] and 0 < inner:
            del buffer[:inner]
            continue
        del buffer[: 4 + length]
        packets.append(raw)


class EmulatedServo:
    """One AX-12A: its control table and its physics (see the module docstring)."""

    def __init__(self, servo_id: int) -> None:
        self.table = factory_table(servo_id)
        self.position = 512.0  # raw units, continuous
        self.temperature = AMBIENT_C
        self.external_torque = 0.0  # percent of max torque pushing against the servo
        self.registered: dict[int, bytes] | None = None
        self.alarm = 0
        self._last: float | None = None

    @property
    def id(self) -> int:
        return self.table.get("id")

    def step(self, now: float) -> None:
        """Advance the physics to ``now`` (monotonic seconds).

        Runs for every servo on every packet, so it reads the control table by the addresses
        ``_AT`` takes from ``hal.servo``'s register table, without a call per register."""
        dt = 0.0 if self._last is None else max(0.0, now - self._last)
        self._last = now
        t, at = self.table, _AT
        torque_on = t[at.torque_enable] == 1 and not self.alarm & t[at.shutdown]
        speed_raw = 0.0
        if torque_on:
            goal = t[at.goal_position] | t[at.goal_position + 1] << 8
            speed_setting = t[at.moving_speed] | t[at.moving_speed + 1] << 8
            limit = speed_setting * SPEED.scale or MAX_SPEED_DEG_S
            max_step = min(limit, MAX_SPEED_DEG_S) / POSITION.scale * dt
            delta = min(max(goal - self.position, -max_step), max_step)
            self.position += delta
            deg_per_s = abs(delta) * POSITION.scale / dt if dt else 0.0
            speed_raw = deg_per_s / SPEED.scale
            moving = abs(goal - self.position) > t[at.cw_compliance_margin]
            direction_cw = delta < 0
        else:
            moving, direction_cw = False, False
        # Load: what the servo must push against, capped by its torque limit.
        torque_limit = (t[at.torque_limit] | t[at.torque_limit + 1] << 8) * _PERCENT
        load = min(abs(self.external_torque), torque_limit) if torque_on else 0.0
        # Temperature: first-order rise with load (+50 C at sustained full load), tau 60 s.
        if dt:
            target = AMBIENT_C + 0.5 * load
            self.temperature += (target - self.temperature) * (1.0 - math.exp(-dt / 60.0))
        if self.temperature > t[at.temperature_limit]:
            self.alarm |= ERR_HEAT
        if torque_on and abs(self.external_torque) > torque_limit:
            self.alarm |= ERR_LOAD
        position = round(min(max(self.position, 0), 1023))
        t[at.present_position], t[at.present_position + 1] = position & 0xFF, position >> 8
        if dt > 0 or not torque_on:  # no time passed: the speed measured last still holds
            speed = min(1023, round(speed_raw))
            speed |= 0x400 if direction_cw and speed else 0
            t[at.present_speed], t[at.present_speed + 1] = speed & 0xFF, speed >> 8
        load_raw = min(1023, round(load * 1023 / 100))
        load_raw |= 0x400 if self.external_torque < 0 else 0
        t[at.present_load], t[at.present_load + 1] = load_raw & 0xFF, load_raw >> 8
        t[at.present_temperature] = min(255, round(self.temperature))
        t[at.moving] = int(moving)

    def write(self, address: int, data: bytes) -> int:
        """Write ``data`` at ``address``; returns the status error bits."""
        if address + len(data) > TABLE_SIZE or address < 0:
            return ERR_RANGE
        if address < EEPROM_END and self.table.get("lock"):  # lock set: EEPROM read-only
            return ERR_RANGE
        new = ControlTable(self.table)
        new[address : address + len(data)] = data
        for name, reg in AX12A_REGISTERS.items():
            inside = reg.address < address + len(data) and address < reg.address + reg.size
            if inside and not reg.writable:
                return ERR_RANGE
            if inside and reg.maximum is not None:
                if not reg.minimum <= new.get(name) <= reg.maximum:
                    return ERR_RANGE
            if inside and name == "goal_position":
                limits = new.get("cw_angle_limit"), new.get("ccw_angle_limit")
                if not limits[0] <= new.get("goal_position") <= limits[1]:
                    return ERR_ANGLE
        self.table[:] = new
        torque = AX12A_REGISTERS["torque_enable"].address
        if address <= torque < address + len(data) and self.table.get("torque_enable") == 1:
            self.alarm = 0  # torque back on clears the shutdown (as after a power cycle)
        return 0

    def reset(self) -> None:
        """RESET: factory defaults, id 1 (e-manual)."""
        self.table[:] = factory_table(1)
        self.position = 512.0


class EmulatedServoBus:
    """AX-12A servos answering on a pseudo-terminal (see the module docstring).

    Parameters
    ----------
    ids : iterable of int
        The servos on the bus.
    clock : callable, optional
        Seconds, for the servos' physics: ``time.monotonic`` by default; a constant freezes
        time, so that only ``advance`` moves it (deterministic tests).
    spin_s : float
        For this long after each byte, poll the wire instead of sleeping on it. A host that
        flushes its output before each packet (pypot does) discards, on a pty, whatever the
        kernel has not yet handed to the emulator (it does so from a worker thread, and a
        reader's poll hurries it); a packet with no reply (SYNC_WRITE) followed at once by such
        a flush can be lost. Polling costs a core while the bus is busy, so it is for an
        emulator in a process of its own (``bioloid emulate``); in-process users leave it 0.
    """

    def __init__(
        self,
        ids: Iterable[int],
        clock: Callable[[], float] = time.monotonic,
        *,
        spin_s: float = 0.0,
    ) -> None:
        self.servos = {i: EmulatedServo(i) for i in ids}
        self._spin_s = spin_s
        self._clock = clock
        self._offset = 0.0
        self._silent: set[int] = set()
        self._corrupt = 0
        self._lock = threading.Lock()
        self.packets_seen = 0
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        self._stop_r, self._stop_w = os.pipe()
        self._stopping = False
        if spin_s:
            os.set_blocking(self._master, False)
        self._thread = threading.Thread(target=self._serve, name="emulated-ax12-bus", daemon=True)
        self._thread.start()

    # --- faults and physics ---------------------------------------------------------------

    def silence(self, servo_id: int, silent: bool = True) -> None:
        """Make a servo stop (or resume) answering, as one with a loose cable."""
        (self._silent.add if silent else self._silent.discard)(servo_id)

    def corrupt_replies(self, count: int = 1) -> None:
        """Flip a byte in each of the next ``count`` status packets."""
        self._corrupt = count

    def apply_torque(self, servo_id: int, percent: float) -> None:
        """Push on a servo's horn with ``percent`` of its maximum torque (sign = direction)."""
        with self._lock:
            self.servos[servo_id].external_torque = percent

    def register(self, servo_id: int, name: str) -> int:
        """Servo ``servo_id``'s raw value of the register ``name`` (``hal.servo``'s names)."""
        return self.servos[servo_id].table.get(name)

    def wait_for_packets(self, count: int, timeout: float = 1.0) -> bool:
        """Wait until ``count`` packets have been handled in all (a SYNC_WRITE has no reply
        to wait for); False on timeout."""
        deadline = time.monotonic() + timeout
        while self.packets_seen < count:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.0005)
        return True

    def now(self) -> float:
        """The physics' time: the clock plus every ``advance``."""
        return self._clock() + self._offset

    def advance(self, seconds: float) -> None:
        """Move the physics ``seconds`` ahead (for slow effects, heating, or a frozen clock)."""
        with self._lock:
            self._offset += seconds
            for servo in self.servos.values():
                servo.step(self.now())

    def close(self) -> None:
        self._stopping = True
        if self._thread.is_alive():
            os.write(self._stop_w, b"x")
            self._thread.join(timeout=2)
        for fd in (self._master, self._slave, self._stop_r, self._stop_w):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> EmulatedServoBus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- the wire -------------------------------------------------------------------------

    def _serve(self) -> None:
        """Read the wire, answer each packet; never stop on bad input.

        The master side is drained continuously, also while a reply waits out the servo's
        return delay: a host that flushes its output before each packet (pypot does) discards
        whatever the emulator has not read yet, as a real bus never would.
        """
        buffer = bytearray()
        last_byte = time.monotonic()
        pending: list[tuple[float, bytes]] = []  # replies and when they are due
        while True:
            now = time.monotonic()
            timeouts = [due - now for due, _ in pending[:1]]
            if buffer:  # a partial packet waits for its next byte only so long
                timeouts.append(last_byte + INTER_BYTE_TIMEOUT_S - now)
            timeout = max(0.0, min(timeouts)) if timeouts else None
            spinning = self._spin_s and now - last_byte < self._spin_s
            if spinning:
                ready = [self._master]  # poll: see ``spin_s``
            else:
                ready, _, _ = select.select([self._master, self._stop_r], [], [], timeout)
                if self._stop_r in ready:
                    return
            if self._master in ready:
                try:
                    chunk = os.read(self._master, 4096)
                except BlockingIOError:
                    chunk = b""
                except OSError:
                    return
                if chunk:
                    buffer += chunk
                    last_byte = time.monotonic()
                elif self._stopping:
                    return
            now = time.monotonic()
            while pending and pending[0][0] <= now:
                try:
                    os.write(self._master, pending.pop(0)[1])
                except BlockingIOError:  # the host reads nothing: a real bus drops it too
                    pass
            stale = bool(buffer) and now - last_byte >= INTER_BYTE_TIMEOUT_S
            for raw in split_packets(buffer, stale):
                try:
                    reply, delay_s = self._handle(raw)
                except Exception as exc:  # a bug here must not silence the bus for good
                    print(
                        f"emulated AX-12A bus: dropped packet {raw.hex(' ')}: {exc!r}",
                        file=sys.stderr,
                    )
                    continue
                if reply:
                    due = max(time.monotonic() + delay_s, pending[-1][0] if pending else 0.0)
                    pending.append((due, reply))

    def _handle(self, raw: bytes) -> tuple[bytes, float]:
        """One complete packet (header, id, length >= 2, body); the reply and its delay."""
        try:
            return self._answer(raw)
        finally:
            # Counted once handled, which is what wait_for_packets promises: counted before,
            # a test could advance the clock between the count and the write it waited for.
            self.packets_seen += 1

    def _answer(self, raw: bytes) -> tuple[bytes, float]:
        servo_id, length, instruction = raw[2], raw[3], raw[4]
        params = raw[5 : 3 + length]
        with self._lock:
            now = self.now()
            for servo in self.servos.values():
                servo.step(now)
            if checksum(raw[2:-1]) != raw[-1]:
                return self._status(servo_id, instruction, ERR_CHECKSUM)
            if instruction == SYNC_WRITE and servo_id == BROADCAST_ID:
                self._sync_write(params)
                self._rekey()
                return b"", 0.0
            if servo_id == BROADCAST_ID:
                for servo in list(self.servos.values()):
                    self._execute(servo, instruction, params)
                self._rekey()
                return b"", 0.0
            servo = self.servos.get(servo_id)
            if servo is None or servo_id in self._silent:
                return b"", 0.0
            error, data = self._execute(servo, instruction, params)
            # The status carries the id the instruction was sent to, also when it changed the id
            # (the e-manual's RESET example answers from the old id), so the host gets its answer.
            reply = self._status(servo_id, instruction, error | servo.alarm, data, servo)
            self._rekey()
            return reply

    def _rekey(self) -> None:
        """A servo whose id register was written answers to its new id from now on."""
        if any(key != servo.id for key, servo in self.servos.items()):
            self.servos = {servo.id: servo for servo in self.servos.values()}

    def _execute(self, servo: EmulatedServo, instruction: int, params: bytes):
        if instruction == PING:
            return 0, b""
        if instruction == READ and len(params) == 2:
            address, count = params
            if address + count > TABLE_SIZE:
                return ERR_RANGE, b""
            return 0, bytes(servo.table[address : address + count])
        if instruction == WRITE and params:
            return servo.write(params[0], params[1:]), b""
        if instruction == REG_WRITE and params:
            servo.registered = {params[0]: params[1:]}
            servo.table.put("registered", 1)
            return 0, b""
        if instruction == ACTION:
            error = 0
            for address, data in (servo.registered or {}).items():
                error = servo.write(address, data)
            servo.registered = None
            servo.table.put("registered", 0)
            return error, b""
        if instruction == RESET:
            servo.reset()
            return 0, b""
        return ERR_INSTRUCTION, b""

    def _sync_write(self, params: bytes) -> None:
        if len(params) < 2:
            return
        address, size = params[0], params[1]
        body = params[2:]
        for k in range(0, len(body) - size, size + 1):
            servo = self.servos.get(body[k])
            if servo is not None:
                servo.write(address, body[k + 1 : k + 1 + size])

    def _status(
        self,
        servo_id: int,
        instruction: int,
        error: int,
        data: bytes = b"",
        servo: EmulatedServo | None = None,
    ) -> tuple[bytes, float]:
        """The status packet ``servo`` sends (if its status return level says so), and after
        how long (its return delay)."""
        servo = servo or self.servos.get(servo_id)
        if servo is None or servo_id in self._silent or servo.id in self._silent:
            return b"", 0.0
        level = servo.table.get("status_return_level")
        if (level == 0 and instruction != PING) or (level == 1 and instruction not in (PING, READ)):
            return b"", 0.0
        delay_s = AX12A_REGISTERS["return_delay"].from_raw(servo.table.get("return_delay")) * 1e-6
        reply = bytearray(packet(servo_id, error, data))
        if self._corrupt > 0:
            self._corrupt -= 1
            reply[-1] ^= 0x5A
        return bytes(reply), delay_s
