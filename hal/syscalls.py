"""The one layer through which the real camera backends reach the kernel.

``hal.v4l2``, ``hal.nao_camera`` and ``hal.uvc`` never call ``os.open``, ``fcntl.ioctl``,
``mmap`` or ``select`` themselves: they call the methods of a ``Syscalls`` object. On a robot
that is ``LinuxSyscalls``, a thin pass-through; in tests (and with ``emulate=1`` in a camera
URI) it is ``hal.emulated.kernel.EmulatedKernel``, which keeps the state machines of the V4L2
and I2C drivers.
The backend code above this layer is the same in both cases.

``installed(layer)`` makes a layer the one ``current()`` returns, for code such as
``open_camera("nao:///dev/video0")`` that has no other way to be handed it::

    with hal.syscalls.installed(kernel):
        camera = hal.open_camera("nao:///dev/video0")
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import mmap
import os
import select
import threading
from collections.abc import Iterator
from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Syscalls(Protocol):
    """What the real backends need of the kernel. Errors are ``OSError`` with an errno."""

    def open(self, path: str, flags: int) -> int:
        """Open a device node; returns a file descriptor."""
        ...

    def close(self, fd: int) -> None: ...

    def ioctl(self, fd: int, request: int, arg: Any) -> None:
        """Issue ``request`` with ``arg`` (a ctypes structure, filled in place)."""
        ...

    def mmap(self, fd: int, length: int, offset: int) -> mmap.mmap:
        """Map ``length`` bytes of the device at ``offset`` (shared, read and write)."""
        ...

    def munmap(self, mapping: mmap.mmap) -> None: ...

    def wait_readable(self, fd: int, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds for ``fd`` to have a frame; False on timeout."""
        ...

    def smbus(self, path: str) -> Any:
        """An open ``smbus2.SMBus`` (or one with its interface) on the I2C adapter ``path``."""
        ...

    def video_capture(self, path: str) -> Any:
        """An OpenCV ``VideoCapture`` (or one with its interface) on the video device ``path``
        (the UVC backend's fallback for devices without mmap streaming)."""
        ...


class LinuxSyscalls:
    """The real kernel: each method is the system call of the same name."""

    def open(self, path: str, flags: int) -> int:
        return os.open(path, flags)

    def close(self, fd: int) -> None:
        os.close(fd)

    def ioctl(self, fd: int, request: int, arg: Any) -> None:
        fcntl.ioctl(fd, request, arg)

    def mmap(self, fd: int, length: int, offset: int) -> mmap.mmap:
        return mmap.mmap(
            fd, length, mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE, offset=offset
        )

    def munmap(self, mapping: mmap.mmap) -> None:
        mapping.close()

    def wait_readable(self, fd: int, timeout: float) -> bool:
        readable, _, _ = select.select([fd], [], [], max(0.0, timeout))
        return bool(readable)

    def smbus(self, path: str) -> Any:
        import smbus2  # only the NAO backend needs it

        return smbus2.SMBus(path)

    def video_capture(self, path: str) -> Any:
        try:
            import cv2
        except ImportError:
            from hal.errors import DeviceError

            raise DeviceError(
                f"{path} cannot stream through mmap and reading it through OpenCV needs "
                "opencv-python-headless: pip install opencv-python-headless"
            ) from None
        return cv2.VideoCapture(path, cv2.CAP_V4L2)


_local = threading.local()
_default = LinuxSyscalls()
_every_thread: list[Syscalls] = []  # installed for every thread (a test's emulated kernel)
_every_thread_lock = threading.Lock()


def current() -> Syscalls:
    """The layer in use on this thread: the innermost one ``installed`` on this thread, else the
    innermost installed for every thread, else ``LinuxSyscalls``."""
    stack = getattr(_local, "stack", None)
    if stack:
        return stack[-1]
    return _every_thread[-1] if _every_thread else _default


@contextlib.contextmanager
def installed(layer: Syscalls, *, every_thread: bool = False) -> Iterator[Syscalls]:
    """Make ``layer`` the one ``current()`` returns for the ``with`` block: on this thread, or
    with ``every_thread`` on every thread of the process (threads the code under test starts
    must not reach the real kernel either)."""
    if every_thread:
        with _every_thread_lock:
            _every_thread.append(layer)
        try:
            yield layer
        finally:
            with _every_thread_lock:
                _every_thread.remove(layer)
        return
    stack = _local.__dict__.setdefault("stack", [])
    stack.append(layer)
    try:
        yield layer
    finally:
        stack.pop()


def errno_name(error: OSError) -> str:
    """``"ENODEV"`` for an OSError with errno 19, the number itself if it has no name."""
    return errno.errorcode.get(error.errno or 0, str(error.errno))
