"""Dynamixel AX-12A servos on Protocol 1.0, through dynamixel-sdk.

Layered as pypot does it:

1. packets: dynamixel-sdk's ``PacketHandler`` (Protocol 1.0) and ``PortHandler`` (pyserial);
2. ``DynamixelBus``, the IO object: one lock around the port (the SDK has none, only an
   ``is_using`` flag that makes a second thread's call fail), named registers of the AX-12A
   control table in physical units, errors turned into exceptions;
3. controller loops and robots on top (``hal.robot_description``: a robot described by a file).

Units: positions in degrees, 0 at the centre of the 300 degree range (raw 512), positive
counter-clockwise; speeds in degrees per second; load and torque in percent of the maximum;
voltage in volts; temperature in degrees Celsius; return delay in microseconds.

What dynamixel-sdk 4.1 cannot do on Protocol 1.0: there is no sync read (``GroupSyncRead`` is
Protocol 2.0 only) and ``GroupBulkRead`` fails with a TypeError (a wrong number of arguments in
its Protocol 1.0 path); AX servos have neither instruction anyway. ``read_many`` therefore reads
servo by servo, one round trip each. SYNC_WRITE works and writes a whole pose in one packet.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from hal.errors import HalError

#: AX-12A model number (control table address 0).
AX12A_MODEL = 12
BROADCAST_ID = 0xFE
DEGREES_PER_STEP = 300.0 / 1024.0
DEG_PER_S_PER_SPEED_UNIT = 0.111 * 360.0 / 60.0  # 0.111 rpm per unit

#: Status packet error bits (Robotis e-manual).
ERROR_BITS = {
    0: "input voltage out of range",
    1: "angle limit (goal outside the CW/CCW limits)",
    2: "overheating",
    3: "command out of range",
    4: "checksum error in the instruction",
    5: "overload (the load exceeds the torque limit)",
    6: "undefined instruction",
}


class ServoError(HalError):
    """A servo did not answer, answered garbage, or reported an alarm."""


class ServoTimeoutError(ServoError, TimeoutError):
    """No status packet: the servo is off the bus, has another id, or another baud rate."""


class ServoCommError(ServoError):
    """The status packet was corrupt (bad checksum, truncated), or the port failed."""


class ServoArgumentError(ServoError, ValueError):
    """A call with an id, address, size or value no AX-12A bus can carry; nothing was sent."""


class ServoAlarmError(ServoError):
    """The servo's status packet reported errors; ``flags`` names them."""

    def __init__(self, message: str, servo_id: int, error: int) -> None:
        super().__init__(message)
        self.servo_id = servo_id
        self.error = error
        self.flags = tuple(text for bit, text in ERROR_BITS.items() if error & (1 << bit))


def _signed_10bit(raw: int) -> int:
    """Load and speed: bits 0-9 magnitude, bit 10 direction (set = clockwise)."""
    magnitude = raw & 0x3FF
    return -magnitude if raw & 0x400 else magnitude


@dataclass(frozen=True, slots=True)
class Register:
    """One entry of the control table: address, size, scale to physical units, access."""

    address: int
    size: int
    unit: str = ""
    scale: float = 1.0
    offset: float = 0.0
    writable: bool = True
    signed_10bit: bool = False
    minimum: int = 0
    maximum: int | None = None

    def to_raw(self, value: float) -> int:
        raw = round(value / self.scale + self.offset)
        top = self.maximum if self.maximum is not None else (1 << (8 * self.size)) - 1
        if not self.minimum <= raw <= top:
            lo = (self.minimum - self.offset) * self.scale
            hi = (top - self.offset) * self.scale
            raise ValueError(f"{value} is outside {lo:g}..{hi:g} {self.unit}".rstrip())
        return raw

    def from_raw(self, raw: int) -> float:
        if self.signed_10bit:
            return _signed_10bit(raw) * self.scale
        return (raw - self.offset) * self.scale


AX12A_TABLE_SIZE = 50  # addresses 0..49

#: The AX-12A control table (Robotis e-manual), by name. EEPROM below address 24, RAM after.
AX12A_REGISTERS: dict[str, Register] = {
    "model_number": Register(0, 2, writable=False),
    "firmware_version": Register(2, 1, writable=False),
    "id": Register(3, 1, maximum=253),
    "baud_rate": Register(4, 1, maximum=254),
    "return_delay": Register(5, 1, "us", 2.0, maximum=254),
    "cw_angle_limit": Register(6, 2, "deg", DEGREES_PER_STEP, 512, maximum=1023),
    "ccw_angle_limit": Register(8, 2, "deg", DEGREES_PER_STEP, 512, maximum=1023),
    "temperature_limit": Register(11, 1, "C", maximum=150),
    "min_voltage_limit": Register(12, 1, "V", 0.1, minimum=50, maximum=160),
    "max_voltage_limit": Register(13, 1, "V", 0.1, minimum=50, maximum=160),
    "max_torque": Register(14, 2, "%", 100 / 1023, maximum=1023),
    "status_return_level": Register(16, 1, maximum=2),
    "alarm_led": Register(17, 1, maximum=127),
    "shutdown": Register(18, 1, maximum=127),
    "torque_enable": Register(24, 1, maximum=1),
    "led": Register(25, 1, maximum=1),
    "cw_compliance_margin": Register(26, 1),
    "ccw_compliance_margin": Register(27, 1),
    "cw_compliance_slope": Register(28, 1),
    "ccw_compliance_slope": Register(29, 1),
    "goal_position": Register(30, 2, "deg", DEGREES_PER_STEP, 512, maximum=1023),
    "moving_speed": Register(32, 2, "deg/s", DEG_PER_S_PER_SPEED_UNIT, maximum=1023),
    "torque_limit": Register(34, 2, "%", 100 / 1023, maximum=1023),
    "present_position": Register(36, 2, "deg", DEGREES_PER_STEP, 512, writable=False),
    "present_speed": Register(
        38, 2, "deg/s", DEG_PER_S_PER_SPEED_UNIT, writable=False, signed_10bit=True
    ),
    "present_load": Register(40, 2, "%", 100 / 1023, writable=False, signed_10bit=True),
    "present_voltage": Register(42, 1, "V", 0.1, writable=False),
    "present_temperature": Register(43, 1, "C", writable=False),
    "registered": Register(44, 1, writable=False),
    "moving": Register(46, 1, writable=False),
    "lock": Register(47, 1, maximum=1),
    "punch": Register(48, 2, maximum=1023),
}


def register(name: str) -> Register:
    """The AX-12A register ``name``, or a ``ValueError`` listing the known ones."""
    try:
        return AX12A_REGISTERS[name]
    except KeyError:
        raise ValueError(
            f"unknown AX-12A register {name!r}; known: {', '.join(AX12A_REGISTERS)}"
        ) from None


class ServoBus(Protocol):
    """What controllers and robots need of a servo bus (``DynamixelBus`` implements it)."""

    def ping(self, servo_id: int) -> int: ...

    def scan(self, ids: Iterable[int] = range(254)) -> list[int]: ...

    def read(self, servo_id: int, name: str) -> float: ...

    def read_many(self, ids: Iterable[int], name: str) -> dict[int, float]: ...

    def write(self, servo_id: int, name: str, value: float) -> None: ...

    def sync_write(self, name: str, values: Mapping[int, float]) -> None: ...

    def close(self) -> None: ...


class DynamixelBus:
    """AX-12A servos on one serial port (see the module docstring).

    Parameters
    ----------
    port : str
        Serial device, for example ``/dev/ttyUSB0`` (USB2Dynamixel) or an emulated bus's pty.
    baudrate : int
        1 000 000 (the AX-12A's default, baud register 1).
    retries : int
        How often a transaction with no status packet, or a corrupt one, is tried again before
        it fails (a real bus loses the odd packet; ``retried`` counts the extra tries). Writes
        of register values are idempotent, so trying again is safe.

    Raises
    ------
    ServoError
        The port cannot be opened or does not take the baud rate.
    """

    def __init__(self, port: str, baudrate: int = 1_000_000, *, retries: int = 0) -> None:
        import dynamixel_sdk as sdk

        self._sdk = sdk
        self.port_name = port
        self.retries = retries
        self.retried = 0
        self._closed = False
        self._lock = threading.Lock()
        self._port = sdk.PortHandler(port)
        self._packets = sdk.PacketHandler(1.0)
        try:
            opened = self._port.openPort()
        except Exception as exc:  # pyserial's SerialException (an OSError subclass, mostly)
            raise ServoError(f"cannot open servo bus {port}: {exc}") from None
        if not opened:
            raise ServoError(f"cannot open servo bus {port}")
        if not self._port.setBaudRate(baudrate):
            self._port.closePort()
            raise ServoError(
                f"servo bus {port}: baud rate {baudrate} refused (dynamixel-sdk takes only the "
                "standard rates, for example 57600 or 1000000)"
            )

    # --- transactions ---------------------------------------------------------------------

    def ping(self, servo_id: int) -> int:
        """The servo's model number (12 for an AX-12A)."""
        _check_id(servo_id)
        model, _ = self._exchange(servo_id, "ping", self._packets.ping, self._port, servo_id)
        return int(model)

    def scan(self, ids: Iterable[int] = range(254)) -> list[int]:
        """The ids among ``ids`` that answer a ping (a silent id costs about 34 ms)."""
        found = []
        for servo_id in ids:
            try:
                self.ping(servo_id)
            except ServoTimeoutError:
                continue
            found.append(servo_id)
        return found

    def read_raw(self, servo_id: int, address: int, size: int) -> int:
        """Read ``size`` (1 or 2) bytes at ``address`` of servo ``servo_id``, as one integer."""
        _check_id(servo_id)
        _check_address(address, size)
        p = self._packets
        read = p.read1ByteTxRx if size == 1 else p.read2ByteTxRx
        what = f"read of address {address}"
        value, _ = self._exchange(servo_id, what, read, self._port, servo_id, address)
        return int(value)

    def write_raw(self, servo_id: int, address: int, size: int, raw: int) -> None:
        """Write ``raw`` as ``size`` (1 or 2) bytes at ``address`` and wait for the status."""
        _check_id(servo_id)
        _check_address(address, size)
        _check_raw(raw, size)
        p = self._packets
        write = p.write1ByteTxRx if size == 1 else p.write2ByteTxRx
        what = f"write of address {address}"
        self._exchange(
            servo_id, what, lambda *a: (None, *write(*a)), self._port, servo_id, address, raw
        )

    def read(self, servo_id: int, name: str) -> float:
        """Read register ``name`` in its physical unit."""
        reg = register(name)
        return reg.from_raw(self.read_raw(servo_id, reg.address, reg.size))

    def read_many(self, ids: Iterable[int], name: str) -> dict[int, float]:
        """Read ``name`` from each servo, one round trip each (no sync read on AX servos)."""
        return {servo_id: self.read(servo_id, name) for servo_id in ids}

    def write(self, servo_id: int, name: str, value: float) -> None:
        """Write register ``name`` (physical unit) and wait for the servo's status packet."""
        reg = self._writable(name)
        self.write_raw(servo_id, reg.address, reg.size, self._raw(reg, name, value))

    def sync_write(self, name: str, values: Mapping[int, float]) -> None:
        """Write ``name`` on several servos in one SYNC_WRITE packet (no status packets)."""
        reg = self._writable(name)
        group = self._sdk.GroupSyncWrite(self._port, self._packets, reg.address, reg.size)
        for servo_id, value in values.items():
            _check_id(servo_id)
            raw = self._raw(reg, name, value)
            group.addParam(servo_id, [raw & 0xFF, raw >> 8][: reg.size])
        what = f"SYNC_WRITE of {name}"
        result = self._transact(what, group.txPacket)
        self._check(BROADCAST_ID, what, result, 0)

    def close(self) -> None:
        with self._lock:
            if not self._closed:
                self._closed = True
                with contextlib.suppress(Exception):  # a vanished port closes as it can
                    self._port.closePort()

    def __enter__(self) -> DynamixelBus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- internals ------------------------------------------------------------------------

    def _exchange(
        self, servo_id: int, what: str, call: Callable[..., Any], *args: Any
    ) -> tuple[Any, int]:
        """An instruction and its status packet, tried again up to ``retries`` times when the
        status is lost or corrupt; returns ``(value, error)`` of the SDK call."""
        for attempt in range(self.retries + 1):
            value, result, error = self._transact(what, call, *args)
            try:
                self._check(servo_id, what, result, error)
            except (ServoTimeoutError, ServoCommError):
                if attempt == self.retries:
                    raise
                self.retried += 1
                continue
            return value, error
        raise AssertionError("unreachable")

    def _transact(self, what: str, call: Callable[..., Any], *args: Any) -> Any:
        """One SDK transaction under the port's lock. A failing port (unplugged, closed) is a
        ``ServoCommError``, and the SDK's "port in use" flag is released, so the next call
        works once the port does."""
        with self._lock:
            if self._closed:
                raise ServoError(f"servo bus {self.port_name} is closed")
            try:
                return call(*args)
            except Exception as exc:  # pyserial's SerialException, termios.error, OSError
                raise ServoCommError(
                    f"{what} on {self.port_name} failed: the port said {exc!r}"
                ) from None
            finally:
                self._port.is_using = False

    @staticmethod
    def _writable(name: str) -> Register:
        reg = register(name)
        if not reg.writable:
            raise ServoArgumentError(f"AX-12A register {name!r} is read-only")
        return reg

    @staticmethod
    def _raw(reg: Register, name: str, value: float) -> int:
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise ServoArgumentError(f"{name}: {value!r} is not a finite number")
        try:
            return reg.to_raw(value)
        except ValueError as exc:
            raise ServoArgumentError(f"{name}: {exc}") from None

    def _check(self, servo_id: int, what: str, result: int, error: int) -> None:
        sdk = self._sdk
        who = "broadcast" if servo_id == BROADCAST_ID else f"servo {servo_id}"
        if result == sdk.COMM_RX_TIMEOUT:
            raise ServoTimeoutError(
                f"{who} on {self.port_name} did not answer the {what} (check its id, its baud "
                "rate and the cable)"
            )
        if result != sdk.COMM_SUCCESS:
            raise ServoCommError(
                f"{what} with {who} on {self.port_name} failed: "
                f"{self._packets.getTxRxResult(result)}"
            )
        if error:
            flags = [text for bit, text in ERROR_BITS.items() if error & (1 << bit)]
            raise ServoAlarmError(
                f"{who} reports {', '.join(flags)} (status error {error:#04x}) after the {what}",
                servo_id,
                error,
            )


def _check_id(servo_id: object) -> None:
    if isinstance(servo_id, bool) or not isinstance(servo_id, int) or not 0 <= servo_id <= 253:
        raise ServoArgumentError(f"servo id {servo_id!r}: an AX-12A id is a whole number 0..253")


def _check_address(address: object, size: object) -> None:
    if size not in (1, 2) or isinstance(size, bool):
        raise ServoArgumentError(f"size {size!r}: AX-12A registers are 1 or 2 bytes")
    if (
        isinstance(address, bool)
        or not isinstance(address, int)
        or not 0 <= address <= AX12A_TABLE_SIZE - size
    ):
        raise ServoArgumentError(
            f"address {address!r}: the AX-12A control table has addresses 0..{AX12A_TABLE_SIZE - 1}"
        )


def _check_raw(raw: object, size: int) -> None:
    top = (1 << (8 * size)) - 1
    if isinstance(raw, bool) or not isinstance(raw, int) or not 0 <= raw <= top:
        raise ServoArgumentError(f"raw value {raw!r}: {size} byte(s) hold 0..{top}")
