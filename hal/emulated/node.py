"""What every emulated device node shares: the node protocol, the descriptor registry and the
``OSError`` a system call raises.

Kept apart from ``hal.emulated.kernel`` so that the drivers (``i2c``, ``v4l2_driver``) and the
kernel that routes to them import it, and not each other.
"""

from __future__ import annotations

import errno
import itertools
import mmap
import os
import weakref
from typing import Any, Protocol

# Emulated descriptors are unique across kernels (so smbus2's module-level ioctl can be routed
# by descriptor alone) and far above real ones, so the two are never confused in a trace.
_fd_numbers = itertools.count(100_000)
_kernel_of_fd: weakref.WeakValueDictionary[int, Any] = weakref.WeakValueDictionary()


class DeviceNode(Protocol):
    """What a device node emulator implements. ``handle`` is its per-open state."""

    def open_handle(self, flags: int) -> Any: ...

    def release(self, handle: Any) -> None: ...

    def ioctl(self, handle: Any, request: int, arg: Any) -> None: ...

    def mmap(self, handle: Any, length: int, offset: int) -> mmap.mmap: ...

    def wait(self, handle: Any, timeout: float) -> bool: ...


def oserror(code: int, detail: str = "") -> OSError:
    """An ``OSError`` as a system call raises it (errno, its text, and a detail)."""
    text = os.strerror(code) + (f" ({detail})" if detail else "")
    return OSError(code, text)


def register_fd(fd: int, kernel: Any) -> None:
    """Remember that ``kernel`` handed out ``fd`` (for ``kernel_of``)."""
    _kernel_of_fd[fd] = kernel


def forget_fd(fd: int) -> None:
    _kernel_of_fd.pop(fd, None)


def next_fd() -> int:
    return next(_fd_numbers)


def kernel_of(fd: int) -> Any:
    """The emulated kernel that handed out ``fd`` (EBADF if none did)."""
    kernel = _kernel_of_fd.get(fd)
    if kernel is None:
        raise oserror(errno.EBADF, f"fd {fd} is not an emulated descriptor")
    return kernel
