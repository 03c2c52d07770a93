"""An emulated kernel: the ``hal.syscalls.Syscalls`` layer with emulated device nodes behind it.

Device nodes (``hal.emulated.v4l2_driver.EmulatedVideoDevice``,
``hal.emulated.i2c.EmulatedI2cAdapter``)
are added under paths such as ``/dev/video0``; ``open`` hands out descriptors for them, and
``ioctl``, ``mmap`` and ``wait_readable`` go to the node the descriptor belongs to. The real
backends (``hal.v4l2``, ``hal.nao_camera``, ``hal.uvc``) run unchanged on top.

It also keeps the books a leak test needs: ``open_fds`` (descriptors not closed) and
``live_mappings`` (buffer mappings not unmapped). Buffer memory is a real ``memfd`` mapped into
the process, so the driver's writes and the reader's view share the same pages, as with a real
driver.
"""

from __future__ import annotations

import errno
import mmap
import weakref
from typing import Any

from hal.emulated.i2c import EmulatedSMBus
from hal.emulated.node import DeviceNode, forget_fd, next_fd, oserror, register_fd
from hal.emulated.v4l2_driver import EmulatedVideoCapture
from hal.syscalls import Syscalls


class EmulatedKernel(Syscalls):
    """System calls answered by emulated device nodes (see the module docstring)."""

    def __init__(self) -> None:
        self._nodes: dict[str, DeviceNode] = {}
        self._fds: dict[int, tuple[str, DeviceNode, Any]] = {}
        self._mappings: list[weakref.ref[mmap.mmap]] = []

    # --- the device tree ------------------------------------------------------------------

    def add(self, path: str, node: DeviceNode) -> DeviceNode:
        """Make ``node`` answer at ``path``; returns it."""
        if path in self._nodes:
            raise ValueError(f"{path} already exists in this emulated kernel")
        self._nodes[path] = node
        return node

    def node(self, path: str) -> DeviceNode:
        return self._nodes[path]

    @property
    def paths(self) -> list[str]:
        return sorted(self._nodes)

    # --- leak accounting ------------------------------------------------------------------

    @property
    def open_fds(self) -> int:
        """Descriptors opened and not yet closed."""
        return len(self._fds)

    @property
    def live_mappings(self) -> int:
        """Buffer mappings handed out and not yet unmapped."""
        self._mappings = [
            ref for ref in self._mappings if (m := ref()) is not None and not m.closed
        ]
        return len(self._mappings)

    # --- Syscalls -------------------------------------------------------------------------

    def open(self, path: str, flags: int) -> int:
        node = self._nodes.get(path)
        if node is None or getattr(node, "vanished", False):
            raise oserror(errno.ENOENT, path)
        handle = node.open_handle(flags)
        fd = next_fd()
        self._fds[fd] = (path, node, handle)
        register_fd(fd, self)
        return fd

    def close(self, fd: int) -> None:
        entry = self._fds.pop(fd, None)
        if entry is None:
            raise oserror(errno.EBADF, f"fd {fd}")
        forget_fd(fd)
        _, node, handle = entry
        node.release(handle)

    def ioctl(self, fd: int, request: int, arg: Any) -> None:
        _, node, handle = self._entry(fd)
        node.ioctl(handle, request, arg)

    def mmap(self, fd: int, length: int, offset: int) -> mmap.mmap:
        _, node, handle = self._entry(fd)
        mapping = node.mmap(handle, length, offset)
        self._mappings.append(weakref.ref(mapping))
        return mapping

    def munmap(self, mapping: mmap.mmap) -> None:
        mapping.close()

    def wait_readable(self, fd: int, timeout: float) -> bool:
        _, node, handle = self._entry(fd)
        return node.wait(handle, timeout)

    def smbus(self, path: str) -> Any:
        return EmulatedSMBus(path, kernel=self)

    def video_capture(self, path: str) -> Any:
        node = self._nodes.get(path)
        return EmulatedVideoCapture(node if not getattr(node, "vanished", True) else None)

    def _entry(self, fd: int) -> tuple[str, DeviceNode, Any]:
        entry = self._fds.get(fd)
        if entry is None:
            raise oserror(errno.EBADF, f"fd {fd}")
        return entry
