"""V4L2 capture with memory-mapped streaming, on v4l2-python3's structures and ioctl codes.

One ``V4l2Device`` is one open video node. The sequence is the one every V4L2 program follows
(and the thesis's ``NaoCamera``, section 4.1)::

    open -> VIDIOC_QUERYCAP -> VIDIOC_S_FMT (YUYV, w x h) -> VIDIOC_S_PARM (frame rate)
         -> VIDIOC_REQBUFS -> VIDIOC_QUERYBUF + mmap + VIDIOC_QBUF per buffer -> VIDIOC_STREAMON
         -> (select, VIDIOC_DQBUF, use the buffer, VIDIOC_QBUF) per frame
         -> VIDIOC_STREAMOFF -> munmap -> VIDIOC_REQBUFS(0) -> close

Every system call goes through a ``hal.syscalls.Syscalls`` object, so the same code runs
against the kernel and against ``hal.emulated.kernel.EmulatedKernel``. Failures become
``DeviceError`` naming the device, the call and the errno (``DeviceGoneError`` for ENODEV);
``stop`` and ``close`` release the mappings and the descriptor on every path, errors included.

The buffers' bytes are lent, not copied: ``dequeue`` returns a numpy view of the mapped buffer,
valid until the buffer is given back with ``requeue``.
"""

from __future__ import annotations

import ctypes
import errno
import os
import time
from dataclasses import dataclass

import numpy as np
import v4l2

from hal.errors import CaptureTimeoutError, DeviceError, DeviceGoneError
from hal.syscalls import Syscalls, current, errno_name

#: VIDIOC_* request code -> name, for error messages.
_REQUEST_NAMES = {
    getattr(v4l2, name): name
    for name in dir(v4l2)
    if name.startswith("VIDIOC_") and not name.endswith("_OLD")
}

#: The buffer flag a driver sets on a frame it knows is damaged (videodev2.h; v4l2-python3 lacks
#: the name).
BUF_FLAG_ERROR = 0x00000040
_CAPTURE = v4l2.V4L2_BUF_TYPE_VIDEO_CAPTURE
_MMAP = v4l2.V4L2_MEMORY_MMAP


@dataclass(frozen=True, slots=True)
class Capability:
    """What VIDIOC_QUERYCAP reported."""

    driver: str
    card: str
    bus_info: str
    capabilities: int

    @property
    def can_capture(self) -> bool:
        return bool(self.capabilities & v4l2.V4L2_CAP_VIDEO_CAPTURE)

    @property
    def can_stream(self) -> bool:
        return bool(self.capabilities & v4l2.V4L2_CAP_STREAMING)


@dataclass(frozen=True, slots=True)
class PixelFormat:
    """The format the driver settled on (VIDIOC_S_FMT's answer)."""

    width: int
    height: int
    fourcc: str
    bytes_per_line: int
    size_image: int


@dataclass(frozen=True, slots=True)
class QueriedControl:
    """One control as VIDIOC_QUERYCTRL describes it."""

    id: int
    type: int
    name: str
    minimum: int
    maximum: int
    step: int
    default: int
    flags: int


@dataclass(frozen=True, slots=True)
class DequeuedBuffer:
    """A filled buffer lent to the caller until ``V4l2Device.requeue(index)``.

    Attributes
    ----------
    index : int
        The buffer's index in the ring.
    yuyv : numpy.ndarray
        Shape ``(height, 2 * width)``, uint8: a view of the mapped buffer (no copy).
    timestamp_ns : int
        The driver's timestamp (CLOCK_MONOTONIC on current drivers), nanoseconds.
    sequence : int
        The driver's frame counter; a gap means the driver dropped frames.
    """

    index: int
    yuyv: np.ndarray
    timestamp_ns: int
    sequence: int


def fourcc_text(code: int) -> str:
    """``0x56595559`` -> ``"YUYV"``."""
    return "".join(chr((code >> (8 * i)) & 0xFF) for i in range(4))


class V4l2Device:
    """One open V4L2 capture device (see the module docstring).

    Parameters
    ----------
    path : str
        Device node, for example ``/dev/video0``.
    syscalls : Syscalls, optional
        The system-call layer; ``hal.syscalls.current()`` by default.

    Raises
    ------
    DeviceError
        The node cannot be opened, or is not a capture device with streaming I/O.
    """

    def __init__(self, path: str, syscalls: Syscalls | None = None) -> None:
        self.path = path
        self.sys = syscalls or current()
        self._mappings: list = []
        self._views: list[np.ndarray] = []
        self._queued: set[int] = set()
        self._streaming = False
        self._format: PixelFormat | None = None
        self._last_sequence: int | None = None
        #: Frames the driver dropped since ``start`` (gaps in its sequence numbers).
        self.dropped = 0
        #: Frames the driver delivered damaged (V4L2_BUF_FLAG_ERROR, or short of the format's
        #: size): given back to it unread, never handed to the caller.
        self.damaged = 0
        try:
            self.fd: int | None = self.sys.open(path, os.O_RDWR | os.O_NONBLOCK)
        except OSError as exc:
            raise DeviceError(
                f"cannot open camera device {path}: {exc.strerror or errno_name(exc)}"
                + (
                    " (is the camera connected? see `ls /dev/video*`)"
                    if exc.errno == errno.ENOENT
                    else ""
                )
            ) from None
        try:
            self.capability = self._query_capability()
        except BaseException:
            self.close()
            raise

    # --- set-up ---------------------------------------------------------------------------

    def _query_capability(self) -> Capability:
        cap = v4l2.v4l2_capability()
        self._ioctl(v4l2.VIDIOC_QUERYCAP, cap)
        caps = cap.capabilities
        if caps & v4l2.V4L2_CAP_DEVICE_CAPS:
            # This node's own capabilities; v4l2-python3 predates the field and calls it
            # reserved[0] (the kernel's struct has device_caps there).
            caps = cap.reserved[0]
        capability = Capability(
            cap.driver.decode(errors="replace"),
            cap.card.decode(errors="replace"),
            cap.bus_info.decode(errors="replace"),
            caps,
        )
        if not capability.can_capture:
            raise DeviceError(
                f"{self.path} ({capability.card}, driver {capability.driver}) is not a video "
                "capture device"
            )
        return capability

    def set_format(self, width: int, height: int) -> PixelFormat:
        """Ask for YUYV at ``width`` x ``height``.

        Raises
        ------
        DeviceError
            The driver answered with another size or pixel format (named in the message).
        """
        fmt = v4l2.v4l2_format()
        fmt.type = _CAPTURE
        fmt.fmt.pix.width = width
        fmt.fmt.pix.height = height
        fmt.fmt.pix.pixelformat = v4l2.V4L2_PIX_FMT_YUYV
        fmt.fmt.pix.field = v4l2.V4L2_FIELD_NONE
        self._ioctl(v4l2.VIDIOC_S_FMT, fmt)
        pix = fmt.fmt.pix
        offered = PixelFormat(
            pix.width,
            pix.height,
            fourcc_text(pix.pixelformat),
            pix.bytesperline or 2 * pix.width,
            pix.sizeimage or 2 * pix.width * pix.height,
        )
        if (offered.width, offered.height, offered.fourcc) != (width, height, "YUYV"):
            raise DeviceError(
                f"{self.path} refused YUYV {width}x{height}: the driver offered "
                f"{offered.fourcc} {offered.width}x{offered.height}; ask for that size instead"
            )
        if (
            offered.bytes_per_line < 2 * width
            or offered.size_image < offered.bytes_per_line * height
        ):
            raise DeviceError(
                f"{self.path}: the driver's YUYV {width}x{height} layout is inconsistent "
                f"({offered.bytes_per_line} bytes per line, {offered.size_image} per image)"
            )
        self._format = offered
        return offered

    def set_standard(self, std_id: int) -> None:
        """VIDIOC_S_STD: select a video standard (the NAO V3 driver uses it to pick the sensor's
        resolution)."""
        self._ioctl(v4l2.VIDIOC_S_STD, v4l2.v4l2_std_id(std_id))

    def set_frame_rate(self, fps: float) -> float:
        """Ask for ``fps`` frames per second; returns the rate the driver chose."""
        parm = v4l2.v4l2_streamparm()
        parm.type = _CAPTURE
        parm.parm.capture.timeperframe.numerator = 1000
        parm.parm.capture.timeperframe.denominator = round(fps * 1000)
        self._ioctl(v4l2.VIDIOC_S_PARM, parm)
        tpf = parm.parm.capture.timeperframe
        return tpf.denominator / tpf.numerator if tpf.numerator else fps

    @property
    def format(self) -> PixelFormat:
        if self._format is None:
            raise DeviceError(f"{self.path}: set_format must come before streaming")
        return self._format

    # --- controls -------------------------------------------------------------------------

    def query_controls(self) -> dict[int, QueriedControl]:
        """Every enabled control the driver has, by id (VIDIOC_QUERYCTRL enumeration)."""
        found: dict[int, QueriedControl] = {}
        query = v4l2.v4l2_queryctrl()
        query.id = v4l2.V4L2_CTRL_FLAG_NEXT_CTRL
        while True:
            try:
                self._ioctl(v4l2.VIDIOC_QUERYCTRL, query, quiet={errno.EINVAL})
            except _Quiet:
                break  # past the last control
            if not query.flags & v4l2.V4L2_CTRL_FLAG_DISABLED and query.type < 0x100:
                found[query.id] = QueriedControl(
                    query.id,
                    query.type,
                    query.name.decode(errors="replace"),
                    query.minimum,
                    query.maximum,
                    max(query.step, 1),
                    query.default_value,
                    query.flags,
                )
            query.id |= v4l2.V4L2_CTRL_FLAG_NEXT_CTRL
        return found

    def get_control(self, cid: int) -> int:
        control = v4l2.v4l2_control(cid, 0)
        self._ioctl(v4l2.VIDIOC_G_CTRL, control)
        return control.value

    def set_control(self, cid: int, value: int) -> int:
        """Write a control; returns the value the driver kept (it may clamp to its range)."""
        control = v4l2.v4l2_control(cid, value)
        self._ioctl(v4l2.VIDIOC_S_CTRL, control)
        return control.value

    # --- streaming ------------------------------------------------------------------------

    @property
    def streaming(self) -> bool:
        return self._streaming

    def start(self, buffers: int = 4) -> int:
        """Allocate and map a ring of ``buffers``, queue them all and start streaming.

        Returns the number of buffers the driver granted. On any failure everything mapped so
        far is unmapped before the error propagates.
        """
        if not self.capability.can_stream:
            raise DeviceError(
                f"{self.path} ({self.capability.card}) has no streaming I/O (mmap); "
                "its frames can only be read with read() (the uvc backend falls back to OpenCV)"
            )
        fmt = self.format
        try:
            if not self._mappings:
                self._map_buffers(buffers, fmt)
            for index in range(len(self._mappings)):
                if index not in self._queued:
                    self.requeue(index)
            self._ioctl(v4l2.VIDIOC_STREAMON, ctypes.c_int(_CAPTURE))
        except BaseException:
            self.stop()
            raise
        self._streaming = True
        self._last_sequence = None
        return len(self._mappings)

    def _map_buffers(self, buffers: int, fmt: PixelFormat) -> None:
        request = v4l2.v4l2_requestbuffers()
        request.count, request.type, request.memory = buffers, _CAPTURE, _MMAP
        self._ioctl(v4l2.VIDIOC_REQBUFS, request)
        if request.count < 2:
            raise DeviceError(
                f"{self.path} granted {request.count} buffer(s); streaming needs at least 2"
            )
        for index in range(request.count):
            buf = self._buffer(index)
            self._ioctl(v4l2.VIDIOC_QUERYBUF, buf)
            try:
                mapping = self.sys.mmap(self.fd, buf.length, buf.m.offset)
            except OSError as exc:
                raise self._error("mmap", exc) from None
            self._mappings.append(mapping)
            rows = np.frombuffer(mapping, np.uint8, fmt.bytes_per_line * fmt.height)
            self._views.append(rows.reshape(fmt.height, fmt.bytes_per_line)[:, : 2 * fmt.width])

    def requeue(self, index: int) -> None:
        """Give buffer ``index`` back to the driver (VIDIOC_QBUF)."""
        self._ioctl(v4l2.VIDIOC_QBUF, self._buffer(index))
        self._queued.add(index)

    def dequeue(self, timeout: float) -> DequeuedBuffer:
        """Wait up to ``timeout`` seconds for a filled buffer and take it (VIDIOC_DQBUF).

        Raises
        ------
        CaptureTimeoutError
            No frame within ``timeout``.
        DeviceGoneError
            The device disappeared.
        """
        if not self._streaming:
            raise DeviceError(f"{self.path} is not streaming; call start() first")
        deadline = time.monotonic() + timeout
        buf = self._buffer(0)
        expected = self.format.size_image
        while True:
            try:
                self._ioctl(v4l2.VIDIOC_DQBUF, buf, quiet={errno.EAGAIN})
                if buf.flags & BUF_FLAG_ERROR or buf.bytesused < expected:
                    # A frame the driver says is damaged, or shorter than the format: never
                    # to vision. Give the buffer back and wait for the next one.
                    self.damaged += 1
                    self._queued.discard(buf.index)
                    self.requeue(buf.index)
                    continue
                break
            except _Quiet:
                pass
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not self.sys.wait_readable(self.fd, remaining):
                raise CaptureTimeoutError(
                    f"{self.path}: no frame within {timeout:.3f} s "
                    f"({len(self._queued)} buffer(s) queued, {self.damaged} damaged so far)"
                ) from None
        self._queued.discard(buf.index)
        sequence = buf.sequence
        if self._last_sequence is not None and sequence > self._last_sequence + 1:
            self.dropped += sequence - self._last_sequence - 1
        self._last_sequence = sequence
        stamp = buf.timestamp.secs * 1_000_000_000 + buf.timestamp.usecs * 1000
        return DequeuedBuffer(buf.index, self._views[buf.index], stamp, sequence)

    def pause(self) -> None:
        """Stop streaming but keep the buffers mapped (VIDIOC_STREAMOFF): ``start`` resumes.

        Every buffer is the application's again, so frames lent out stay intact.
        """
        if self._streaming:
            self._streaming = False
            self._queued.clear()
            self._ioctl(v4l2.VIDIOC_STREAMOFF, ctypes.c_int(_CAPTURE))

    def stop(self) -> None:
        """Stop streaming and release the buffers: STREAMOFF, munmap, REQBUFS(0).

        Safe to call in any state; every step is attempted even if an earlier one fails (a
        vanished device fails them all), and the first failure is raised at the end.
        """
        failure: DeviceError | None = None
        if self._streaming:
            try:
                self._ioctl(v4l2.VIDIOC_STREAMOFF, ctypes.c_int(_CAPTURE))
            except DeviceError as exc:
                failure = failure or exc
            self._streaming = False
        self._queued.clear()
        self._views.clear()
        had_buffers, held = bool(self._mappings), False
        while self._mappings:
            mapping = self._mappings.pop()
            try:
                self.sys.munmap(mapping)
            except BufferError:
                # A caller still holds a zero-copy frame of this buffer: the mapping is
                # released when that last view is garbage-collected, and the driver frees
                # the buffers then (freeing them now would be EBUSY).
                held = True
        if had_buffers and not held and self.fd is not None:
            request = v4l2.v4l2_requestbuffers()
            request.count, request.type, request.memory = 0, _CAPTURE, _MMAP
            try:
                self._ioctl(v4l2.VIDIOC_REQBUFS, request)
            except DeviceError as exc:
                failure = failure or exc
        if failure is not None and not isinstance(failure, DeviceGoneError):
            raise failure

    def close(self) -> None:
        """Stop streaming, unmap and close the descriptor. Idempotent; never leaks either."""
        if self.fd is None:
            return
        try:
            self.stop()
        finally:
            fd, self.fd = self.fd, None
            try:
                self.sys.close(fd)
            except OSError:
                pass

    def __enter__(self) -> V4l2Device:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- internals ------------------------------------------------------------------------

    @staticmethod
    def _buffer(index: int) -> v4l2.v4l2_buffer:
        buf = v4l2.v4l2_buffer()
        buf.index, buf.type, buf.memory = index, _CAPTURE, _MMAP
        return buf

    def _ioctl(self, request: int, arg: object, quiet: frozenset[int] | set[int] = frozenset()):
        if self.fd is None:
            raise DeviceError(f"{self.path} is closed")
        try:
            self.sys.ioctl(self.fd, request, arg)
        except OSError as exc:
            if exc.errno in quiet:
                raise _Quiet from None
            raise self._error(_REQUEST_NAMES.get(request, hex(request)), exc) from None

    def _error(self, call: str, exc: OSError) -> DeviceError:
        reason = f"{errno_name(exc)} ({exc.strerror or os.strerror(exc.errno or 0)})"
        if exc.errno == errno.ENODEV:
            return DeviceGoneError(
                f"{self.path} is gone: {call} failed with {reason}; unplugged or driver "
                "unloaded? Close the camera and open it again when the device is back"
            )
        if exc.errno == errno.EBUSY:
            return DeviceError(
                f"{self.path}: {call} failed with {reason}: another program is using the "
                f"camera (see `fuser {self.path}`)"
            )
        return DeviceError(f"{self.path}: {call} failed with {reason}")


class _Quiet(Exception):
    """An errno the caller expects (EAGAIN from DQBUF, EINVAL past the last control)."""
