"""An emulated I2C adapter with the NAO's camera-select chip, used through smbus2's ``SMBus``.

``EmulatedI2cAdapter`` is a device node for ``hal.emulated.kernel.EmulatedKernel`` answering the
i2c-dev ioctls: I2C_FUNCS, I2C_SLAVE / I2C_SLAVE_FORCE and I2C_SMBUS transfers (byte, byte data,
word data, block data). A transfer to an address where no chip answers fails with ENXIO, as
the kernel reports a missing acknowledge.

``NaoCameraBoard`` is the chip at address 8 on a NAO V3's ``/dev/i2c-0`` (as B-Human's and the
thesis's NAO code use it): byte
register 170 holds the board version (2 or more means V3 or later) and an SMBus block write of
``(1, 0)`` to register 220 selects the upper camera, ``(2, 0)`` the lower one.

``EmulatedSMBus`` is smbus2's own ``SMBus`` class with its system calls routed to an emulated
kernel: its methods are smbus2's code (rebound to this module's ``ioctl``), so the structures
reaching the emulator are the ones smbus2 builds for the kernel.
"""

from __future__ import annotations

import errno
import os
import types
from collections.abc import Callable
from typing import Any

import smbus2
import smbus2.smbus2 as _impl

from hal.emulated.node import kernel_of, oserror

#: The NAO V3 camera board (see the module docstring).
NAO_BOARD_ADDRESS = 8
NAO_VERSION_REGISTER = 170
NAO_SELECT_REGISTER = 220
#: The first byte of the block selects (B-Human's V3 code sends one byte; a second is ignored).
NAO_SELECT_VALUES = {1: "upper", 2: "lower"}


class NaoCameraBoard:
    """The chip at address 8 that routes one of the two cameras to ``/dev/video0``.

    Parameters
    ----------
    select : callable
        Called with ``"upper"`` or ``"lower"`` when register 220 is written.
    version : int
        The byte register 170 returns (2 for a V3).
    """

    def __init__(self, select: Callable[[str], None], version: int = 2) -> None:
        self.select = select
        self.registers = {NAO_VERSION_REGISTER: version}
        self.selected: str | None = None
        self.writes: list[tuple[int, tuple[int, ...]]] = []

    def read_byte(self, register: int) -> int:
        return self.registers.get(register, 0)

    def write_block(self, register: int, data: tuple[int, ...]) -> None:
        self.writes.append((register, data))
        if register == NAO_SELECT_REGISTER:
            name = NAO_SELECT_VALUES.get(data[0]) if data else None
            if name is None:
                raise oserror(errno.EIO, f"camera select {data}: the first byte is neither 1 nor 2")
            self.selected = name
            self.select(name)
        else:
            self.registers[register] = data[0] if data else 0


class EmulatedI2cAdapter:
    """An i2c-dev adapter node (see the module docstring); ``chips`` maps address -> chip."""

    def __init__(self, chips: dict[int, Any] | None = None) -> None:
        self.chips: dict[int, Any] = dict(chips or {})
        self.vanished = False

    def open_handle(self, flags: int) -> dict[str, int | None]:
        return {"address": None}

    def release(self, handle: Any) -> None:
        pass

    def mmap(self, handle: Any, length: int, offset: int):
        raise oserror(errno.ENODEV, "i2c-dev cannot be mapped")

    def wait(self, handle: Any, timeout: float) -> bool:
        return True

    def ioctl(self, handle: dict[str, int | None], request: int, arg: Any) -> None:
        if self.vanished:
            raise oserror(errno.ENODEV)
        if request == _impl.I2C_FUNCS:
            arg.value = int(
                _impl.I2cFunc.SMBUS_BYTE_DATA
                | _impl.I2cFunc.SMBUS_WORD_DATA
                | _impl.I2cFunc.SMBUS_BLOCK_DATA
            )
        elif request in (_impl.I2C_SLAVE, _impl.I2C_SLAVE_FORCE):
            address = int(arg)
            if not 0x03 <= address <= 0x77:
                raise oserror(errno.EINVAL, f"address {address:#x}")
            handle["address"] = address
        elif request == _impl.I2C_SMBUS:
            self._transfer(handle, arg)
        else:
            raise oserror(errno.ENOTTY, f"i2c ioctl {request:#x}")

    def _transfer(self, handle: dict[str, int | None], msg: Any) -> None:
        address = handle["address"]
        if address is None:
            raise oserror(errno.EINVAL, "no slave address set (I2C_SLAVE)")
        chip = self.chips.get(address)
        if chip is None:
            raise oserror(errno.ENXIO, f"no acknowledge from address {address:#x}")
        data = msg.data.contents
        reading = msg.read_write == _impl.I2C_SMBUS_READ
        if msg.size == _impl.I2C_SMBUS_BYTE_DATA and reading:
            data.byte = chip.read_byte(msg.command)
        elif msg.size == _impl.I2C_SMBUS_BYTE_DATA:
            chip.write_block(msg.command, (data.byte,))
        elif msg.size == _impl.I2C_SMBUS_WORD_DATA and reading:
            data.word = chip.read_byte(msg.command) | chip.read_byte(msg.command + 1) << 8
        elif msg.size == _impl.I2C_SMBUS_BLOCK_DATA and not reading:
            length = data.block[0]
            chip.write_block(msg.command, tuple(data.block[1 : length + 1]))
        else:
            raise oserror(errno.EOPNOTSUPP, f"SMBus transfer size {msg.size}")


def _ioctl(fd: int, request: int, arg: Any) -> None:
    """smbus2's module-level ``ioctl``, routed to the emulated kernel owning ``fd``."""
    kernel_of(fd).ioctl(fd, request, arg)


def _rebound(function: types.FunctionType) -> types.FunctionType:
    namespace = dict(function.__globals__, ioctl=_ioctl)
    return types.FunctionType(
        function.__code__, namespace, function.__name__, function.__defaults__, function.__closure__
    )


class EmulatedSMBus(smbus2.SMBus):
    """smbus2's ``SMBus`` on an emulated kernel's I2C adapter node.

    Parameters
    ----------
    bus : str
        The adapter's path in the emulated kernel, for example ``/dev/i2c-0``.
    kernel : hal.emulated.kernel.EmulatedKernel
        The kernel holding that node.
    """

    def __init__(self, bus: str, *, kernel: Any, force: bool = False) -> None:
        self._kernel = kernel
        super().__init__(bus, force)

    def open(self, bus: str | int) -> None:
        path = bus if isinstance(bus, str) else f"/dev/i2c-{bus}"
        self.fd = self._kernel.open(path, os.O_RDWR)
        self.funcs = self._get_funcs()

    def close(self) -> None:
        if self.fd:
            self._kernel.close(self.fd)
            self.fd = None
            self._pec = 0
            self.address = None
            self._force_last = None


for _name, _function in vars(smbus2.SMBus).items():
    if (
        isinstance(_function, types.FunctionType)
        and "ioctl" in _function.__code__.co_names
        and _name not in vars(EmulatedSMBus)
    ):
        setattr(EmulatedSMBus, _name, _rebound(_function))
