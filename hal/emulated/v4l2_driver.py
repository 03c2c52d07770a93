"""An emulated V4L2 capture driver, fed by the simulated camera.

``EmulatedVideoDevice`` answers the ioctls ``hal.v4l2`` issues with the state machine of a
videobuf2 driver, so the real backend code meets the same answers it meets on a robot:

- QUERYCAP with the capture / streaming / read-write capabilities of its ``DriverProfile``;
- S_FMT adjusts (never refuses) to the nearest size it has and to YUYV, and is EBUSY once
  buffers are allocated; S_PARM picks the nearest frame rate it has;
- REQBUFS grants 2 to 32 MMAP buffers to one file handle (another handle gets EBUSY; freeing
  buffers that are still mapped is EBUSY); QUERYBUF gives each buffer's offset and length;
- QBUF of a buffer already queued, or out of range, is EINVAL; DQBUF while not streaming is
  EINVAL, and EAGAIN on a non-blocking handle while no frame is ready; STREAMOFF takes every
  buffer back from the driver;
- QUERYCTRL enumeration (``V4L2_CTRL_FLAG_NEXT_CTRL``), G_CTRL and S_CTRL with the profile's
  ranges (integers are clamped to the range and step, as the kernel's control framework does;
  an unknown id is EINVAL).

Frames: when a filled buffer is wanted, the next frame of the simulated camera is written into
it, stamped with ``CLOCK_MONOTONIC`` and the stream's sequence number. S_FMT switches the
simulated module to the size chosen (its scaled modes: a NAO V3's QVGA averages 2x2 blocks of
its array, as the real module does), or, for a source without them, whole macropixels of every
n-th row and column are taken. With ``paced=True`` frames arrive at the frame rate on the wall
clock and a late reader gets the newest one (the sequence shows the dropped ones); otherwise a
frame is ready whenever a buffer is queued. The driver's control values are translated into the
simulated camera's controls by the profile, so the pictures respond to exposure, gain and white
balance.

Faults a test can inject: ``vanish()`` (every call then fails with ENODEV, as after an unplug),
``stall()`` (no more frames: captures time out), ``fail_control(cid, errno)``.
"""

from __future__ import annotations

import errno
import math
import mmap
import os
import time
import weakref
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import v4l2

from hal.camera import Camera
from hal.emulated.node import oserror

_CAPTURE = v4l2.V4L2_BUF_TYPE_VIDEO_CAPTURE
_MMAP = v4l2.V4L2_MEMORY_MMAP
_TIMESTAMP_MONOTONIC = 0x2000  # V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC (not in v4l2-python3)
_MAX_BUFFERS = 32


@dataclass(frozen=True, slots=True)
class EmulatedControl:
    """One control of an emulated driver, as QUERYCTRL reports it."""

    cid: int
    name: str
    type: int
    minimum: int
    maximum: int
    step: int = 1
    default: int = 0
    menu: tuple[int, ...] = ()  # valid items of a menu control

    def clamp(self, value: int) -> int:
        if self.type == v4l2.V4L2_CTRL_TYPE_BOOLEAN:
            return int(bool(value))
        if self.type == v4l2.V4L2_CTRL_TYPE_MENU:
            if value not in self.menu:
                raise oserror(errno.EINVAL, f"{self.name}: {value} is not a menu item")
            return value
        value = min(max(value, self.minimum), self.maximum)
        return self.minimum + round((value - self.minimum) / self.step) * self.step


@dataclass(frozen=True)
class DriverProfile:
    """What one kind of camera driver offers.

    ``to_source`` turns the driver's control values (by id) into the simulated camera's
    controls (a mapping for ``SimCamera.apply``).
    """

    driver: str
    card: str
    bus_info: str
    sizes: tuple[tuple[int, int], ...]
    frame_rates: tuple[float, ...]
    controls: tuple[EmulatedControl, ...]
    to_source: Callable[[dict[int, int]], dict[str, Any]]
    streaming: bool = True
    #: VIDIOC_S_STD ids the driver takes (the NAO V3's resolution switch); none: ENOTTY.
    standards: tuple[int, ...] = ()


@dataclass
class _Buffer:
    index: int
    offset: int
    length: int
    state: str = "dequeued"  # dequeued (the application's), queued, done (the driver's)
    sequence: int = 0
    timestamp_ns: int = 0
    damage: str = ""  # "short" or "error": how the driver marks this frame damaged


@dataclass(eq=False)
class _Handle:
    """One open file of the device (compared by identity, as the kernel's struct file)."""

    nonblocking: bool


class EmulatedVideoDevice:
    """A V4L2 capture device node (see the module docstring).

    Parameters
    ----------
    profile : DriverProfile
        The driver's formats, rates and controls.
    source : hal.Camera
        Where the pictures come from (640x480).
    paced : bool
        Deliver frames at the frame rate on the wall clock.
    """

    def __init__(self, profile: DriverProfile, source: Camera, *, paced: bool = False) -> None:
        self.profile = profile
        self.source = source
        self.paced = paced
        self.width, self.height = profile.sizes[0]
        self.fps = profile.frame_rates[0]
        self.controls = {c.cid: c for c in sorted(profile.controls, key=lambda c: c.cid)}
        self.values = {c.cid: c.default for c in self.controls.values()}
        self.vanished = False
        self.stalled = False
        self.failing_controls: dict[int, int] = {}
        self.standard: int | None = None
        self._damage: list[str] = []
        #: Frames written into buffers, and the simulated frame (with truth) of recent sequences.
        self.frames_served = 0
        self.recent: OrderedDict[int, Any] = OrderedDict()
        self._owner: _Handle | None = None
        self._buffers: list[_Buffer] = []
        self._queue: list[int] = []
        self._done: list[int] = []
        self._memfd: int | None = None
        self._memory: mmap.mmap | None = None
        self._user_maps: list[weakref.ref[mmap.mmap]] = []
        self._streaming = False
        self._stream_start = 0.0
        self._next_frame = 0
        self._sequence = 0
        self._push_controls()

    # --- faults ---------------------------------------------------------------------------

    def vanish(self) -> None:
        """The device is unplugged: every call fails with ENODEV from now on."""
        self.vanished = True

    def damage_frames(self, kinds: list[str]) -> None:
        """Deliver the next frames damaged, one per entry: ``"short"`` (``bytesused`` half the
        image) or ``"error"`` (V4L2_BUF_FLAG_ERROR), as a driver does after a bus glitch."""
        self._damage.extend(kinds)

    def _s_std(self, handle: _Handle, std: Any) -> None:
        if not self.profile.standards:
            raise oserror(errno.ENOTTY, "VIDIOC_S_STD")
        if std.value not in self.profile.standards:
            raise oserror(errno.EINVAL, f"standard {std.value:#x}")
        self.standard = std.value

    def stall(self, stalled: bool = True) -> None:
        """Stop (or resume) delivering frames, as a sensor that hangs."""
        self.stalled = stalled

    def fail_control(self, cid: int, code: int = errno.EIO) -> None:
        """Make S_CTRL of ``cid`` fail with ``code``."""
        self.failing_controls[cid] = code

    def select_camera(self, name: str) -> None:
        """Switch the source camera (the NAO board's I2C register 220 does this).

        The sensor's flips are the driver's HFLIP / VFLIP controls, whatever the camera: the
        backend must set them for the upside-down upper camera.
        """
        self.source.select(name)
        self._push_controls()

    # --- the node interface (hal.emulated.kernel.DeviceNode) ------------------------------------

    def open_handle(self, flags: int) -> _Handle:
        if self.vanished:
            raise oserror(errno.ENODEV)
        return _Handle(nonblocking=bool(flags & os.O_NONBLOCK))

    def release(self, handle: _Handle) -> None:
        if handle is self._owner:
            self._streaming = False
            self._free_buffers()
            # Pages still mapped stay alive with their mappings; the queue itself is free.
            self._user_maps = []
            self._owner = None

    def mmap(self, handle: _Handle, length: int, offset: int) -> mmap.mmap:
        self._alive()
        buf = next((b for b in self._buffers if b.offset == offset), None)
        if buf is None or length > buf.length or self._memfd is None:
            raise oserror(errno.EINVAL, f"no buffer at offset {offset} of length {length}")
        user = mmap.mmap(self._memfd, length, mmap.MAP_SHARED, offset=offset)
        self._user_maps.append(weakref.ref(user))
        return user

    def wait(self, handle: _Handle, timeout: float) -> bool:
        if self.vanished or not self._streaming:
            return True  # POLLERR: the following DQBUF reports why
        if self._done:
            return True
        due = self._seconds_to_frame()
        if due is None or due > timeout:
            time.sleep(max(0.0, timeout))
            return False
        time.sleep(due)
        return True

    def ioctl(self, handle: _Handle, request: int, arg: Any) -> None:
        self._alive()
        method = _IOCTLS.get(request)
        if method is None:
            raise oserror(errno.ENOTTY, f"ioctl {request & 0xFFFFFFFF:#x}")
        method(self, handle, arg)

    # --- ioctls ---------------------------------------------------------------------------

    def _querycap(self, handle: _Handle, cap: Any) -> None:
        p = self.profile
        device_caps = v4l2.V4L2_CAP_VIDEO_CAPTURE | v4l2.V4L2_CAP_READWRITE
        if p.streaming:
            device_caps |= v4l2.V4L2_CAP_STREAMING
        cap.driver, cap.card, cap.bus_info = p.driver.encode(), p.card.encode(), p.bus_info.encode()
        cap.version = 0x050A00
        cap.capabilities = device_caps | v4l2.V4L2_CAP_DEVICE_CAPS
        cap.reserved[0] = device_caps

    def _g_fmt(self, handle: _Handle, fmt: Any) -> None:
        if fmt.type != _CAPTURE:
            raise oserror(errno.EINVAL, "buffer type")
        pix = fmt.fmt.pix
        pix.width, pix.height = self.width, self.height
        pix.pixelformat, pix.field = v4l2.V4L2_PIX_FMT_YUYV, v4l2.V4L2_FIELD_NONE
        pix.bytesperline, pix.sizeimage = 2 * self.width, 2 * self.width * self.height
        pix.colorspace = v4l2.V4L2_COLORSPACE_SMPTE170M

    def _s_fmt(self, handle: _Handle, fmt: Any) -> None:
        if fmt.type != _CAPTURE:
            raise oserror(errno.EINVAL, "buffer type")
        if self._buffers:
            raise oserror(errno.EBUSY, "buffers are allocated")
        want = (fmt.fmt.pix.width, fmt.fmt.pix.height)
        self.switch_size(
            min(self.profile.sizes, key=lambda s: abs(s[0] * s[1] - want[0] * want[1]))
        )
        self._g_fmt(handle, fmt)

    def switch_size(self, size: tuple[int, int]) -> None:
        """Stream frames of ``size`` (one of the profile's): the source camera switched to its
        own mode for that size where it has one (``SimCamera.resize``), as the real driver
        sets the sensor's."""
        self.width, self.height = size
        resize = getattr(self.source, "resize", None)
        if resize is not None:
            resize(size)

    def _s_parm(self, handle: _Handle, parm: Any) -> None:
        if parm.type != _CAPTURE:
            raise oserror(errno.EINVAL, "buffer type")
        tpf = parm.parm.capture.timeperframe
        want = tpf.denominator / tpf.numerator if tpf.numerator else self.fps
        self.fps = min(self.profile.frame_rates, key=lambda r: abs(r - want))
        self._g_parm(handle, parm)

    def _g_parm(self, handle: _Handle, parm: Any) -> None:
        parm.parm.capture.capability = v4l2.V4L2_CAP_TIMEPERFRAME
        parm.parm.capture.timeperframe.numerator = 1000
        parm.parm.capture.timeperframe.denominator = round(self.fps * 1000)

    def _reqbufs(self, handle: _Handle, req: Any) -> None:
        if req.type != _CAPTURE or req.memory != _MMAP or not self.profile.streaming:
            raise oserror(errno.EINVAL, "only MMAP capture buffers")
        if self._owner is not None and handle is not self._owner:
            raise oserror(errno.EBUSY, "another file handle owns the buffers")
        if self._streaming:
            raise oserror(errno.EBUSY, "streaming")
        if self._buffers:
            if self._mapped_by_user():
                raise oserror(errno.EBUSY, "buffers are still mapped")
            self._free_buffers()
        if req.count == 0:
            self._owner = None
            return
        count = min(max(req.count, 2), _MAX_BUFFERS)
        page = mmap.PAGESIZE
        length = -(-2 * self.width * self.height // page) * page
        self._memfd = os.memfd_create("emulated-v4l2-buffers", os.MFD_CLOEXEC)
        os.ftruncate(self._memfd, count * length)
        self._memory = mmap.mmap(self._memfd, count * length, mmap.MAP_SHARED)
        self._buffers = [_Buffer(i, i * length, length) for i in range(count)]
        self._owner = handle
        req.count = count

    def _querybuf(self, handle: _Handle, buf: Any) -> None:
        b = self._buffer(buf)
        self._describe(b, buf)

    def _qbuf(self, handle: _Handle, buf: Any) -> None:
        self._check_owner(handle)
        b = self._buffer(buf)
        if b.state != "dequeued":
            raise oserror(errno.EINVAL, f"buffer {b.index} is already {b.state}")
        b.state = "queued"
        self._queue.append(b.index)
        self._describe(b, buf)

    def _dqbuf(self, handle: _Handle, buf: Any) -> None:
        self._check_owner(handle)
        if buf.type != _CAPTURE or buf.memory != _MMAP:
            raise oserror(errno.EINVAL, "buffer type or memory")
        if not self._streaming:
            raise oserror(errno.EINVAL, "not streaming")
        deadline = time.monotonic() + 10.0
        while not self._done:
            self._produce()
            if self._done:
                break
            if handle.nonblocking:
                raise oserror(errno.EAGAIN)
            if not self.wait(handle, deadline - time.monotonic()):
                raise oserror(errno.EIO, "emulator: a blocking DQBUF would wait forever")
        b = self._buffers[self._done.pop(0)]
        b.state = "dequeued"
        self._describe(b, buf)

    def _streamon(self, handle: _Handle, kind: Any) -> None:
        self._check_owner(handle)
        if kind.value != _CAPTURE:
            raise oserror(errno.EINVAL, "buffer type")
        if not self._buffers:
            raise oserror(errno.EINVAL, "no buffers allocated")
        if not self._streaming:
            self._streaming = True
            self._stream_start = time.monotonic()
            self._next_frame = 0

    def _streamoff(self, handle: _Handle, kind: Any) -> None:
        if self._owner is not None:
            self._check_owner(handle)
        if kind.value != _CAPTURE:
            raise oserror(errno.EINVAL, "buffer type")
        self._streaming = False
        for b in self._buffers:
            b.state = "dequeued"
        self._queue.clear()
        self._done.clear()

    def _queryctrl(self, handle: _Handle, query: Any) -> None:
        cid = query.id
        if cid & v4l2.V4L2_CTRL_FLAG_NEXT_CTRL:
            base = cid & ~(v4l2.V4L2_CTRL_FLAG_NEXT_CTRL | v4l2.V4L2_CTRL_FLAG_NEXT_COMPOUND)
            control = next((c for i, c in self.controls.items() if i > base), None)
        else:
            control = self.controls.get(cid)
        if control is None:
            raise oserror(errno.EINVAL, f"no control after {cid:#x}")
        query.id, query.type, query.name = control.cid, control.type, control.name.encode()
        query.minimum, query.maximum = control.minimum, control.maximum
        query.step, query.default_value, query.flags = control.step, control.default, 0

    def _g_ctrl(self, handle: _Handle, ctrl: Any) -> None:
        if ctrl.id not in self.controls:
            raise oserror(errno.EINVAL, f"no control {ctrl.id:#x}")
        ctrl.value = self.values[ctrl.id]

    def _s_ctrl(self, handle: _Handle, ctrl: Any) -> None:
        control = self.controls.get(ctrl.id)
        if control is None:
            raise oserror(errno.EINVAL, f"no control {ctrl.id:#x}")
        if ctrl.id in self.failing_controls:
            raise oserror(self.failing_controls[ctrl.id], f"writing {control.name}")
        self.values[ctrl.id] = ctrl.value = control.clamp(ctrl.value)
        self._push_controls()

    # --- internals ------------------------------------------------------------------------

    def _alive(self) -> None:
        if self.vanished:
            raise oserror(errno.ENODEV)

    def _check_owner(self, handle: _Handle) -> None:
        if self._owner is None:
            raise oserror(errno.EINVAL, "no buffers allocated")
        if handle is not self._owner:
            raise oserror(errno.EBUSY, "another file handle owns the buffers")

    def _buffer(self, buf: Any) -> _Buffer:
        if buf.type != _CAPTURE or buf.memory != _MMAP:
            raise oserror(errno.EINVAL, "buffer type or memory")
        if not 0 <= buf.index < len(self._buffers):
            raise oserror(errno.EINVAL, f"buffer index {buf.index} of {len(self._buffers)}")
        return self._buffers[buf.index]

    def _describe(self, b: _Buffer, buf: Any) -> None:
        flags = _TIMESTAMP_MONOTONIC
        flags |= {"queued": v4l2.V4L2_BUF_FLAG_QUEUED, "done": v4l2.V4L2_BUF_FLAG_DONE}.get(
            b.state, 0
        )
        if self._mapped_by_user():
            flags |= v4l2.V4L2_BUF_FLAG_MAPPED
        buf.index, buf.flags, buf.field = b.index, flags, v4l2.V4L2_FIELD_NONE
        buf.bytesused = 2 * self.width * self.height if b.state != "queued" else 0
        if b.state != "queued" and b.damage == "short":
            buf.bytesused //= 2
        if b.state != "queued" and b.damage == "error":
            buf.flags |= 0x40  # V4L2_BUF_FLAG_ERROR
        buf.length, buf.m.offset, buf.sequence = b.length, b.offset, b.sequence
        buf.timestamp.secs, rest = divmod(b.timestamp_ns, 1_000_000_000)
        buf.timestamp.usecs = rest // 1000

    def _mapped_by_user(self) -> bool:
        self._user_maps = [r for r in self._user_maps if (m := r()) is not None and not m.closed]
        return bool(self._user_maps)

    def _free_buffers(self) -> None:
        self._buffers, self._queue, self._done = [], [], []
        if self._memory is not None:
            self._memory.close()
            self._memory = None
        if self._memfd is not None:
            os.close(self._memfd)  # pages a reader still maps stay valid, as with a real driver
            self._memfd = None

    def _seconds_to_frame(self) -> float | None:
        """Seconds until a frame can be written into a queued buffer; None if never."""
        if self.stalled or not self._queue:
            return None
        if not self.paced:
            return 0.0
        ready_at = self._stream_start + (self._next_frame + 1) / self.fps
        return max(0.0, ready_at - time.monotonic())

    def _produce(self) -> None:
        due = self._seconds_to_frame()
        if due is None or due > 0:
            return
        if self.paced:
            newest = math.floor((time.monotonic() - self._stream_start) * self.fps) - 1
            self._next_frame = max(self._next_frame, newest)
        sequence = self._next_frame
        self._next_frame += 1
        b = self._buffers[self._queue.pop(0)]
        frame = self.source.capture()
        image = decimated(frame, self.width, self.height)
        assert self._memory is not None
        target = np.frombuffer(self._memory, np.uint8, image.size, b.offset)
        target[:] = image.reshape(-1)
        del target  # release the export so the driver's mapping can be closed
        b.state, b.sequence, b.timestamp_ns = "done", sequence, time.monotonic_ns()
        b.damage = self._damage.pop(0) if self._damage else ""
        self._done.append(b.index)
        self.frames_served += 1
        self.recent[sequence] = frame
        while len(self.recent) > 64:
            self.recent.popitem(last=False)

    def _push_controls(self) -> None:
        self.source.apply(self.profile.to_source(dict(self.values)))


def decimated(frame: Any, width: int, height: int) -> np.ndarray:
    """A source frame's YUYV at ``width`` x ``height``: the frame itself where the source gives
    that size, else whole macropixels from every n-th row and column (the driver's sizes
    divide the source's)."""
    factor = frame.width // width
    if factor == 1:
        return frame.yuyv
    image = frame.yuyv.reshape(frame.height, frame.width // 2, 4)[::factor, ::factor]
    return np.ascontiguousarray(image).reshape(height, 2 * width)


_IOCTLS: dict[int, Callable[[EmulatedVideoDevice, _Handle, Any], None]] = {
    v4l2.VIDIOC_QUERYCAP: EmulatedVideoDevice._querycap,
    v4l2.VIDIOC_G_FMT: EmulatedVideoDevice._g_fmt,
    v4l2.VIDIOC_S_FMT: EmulatedVideoDevice._s_fmt,
    v4l2.VIDIOC_G_PARM: EmulatedVideoDevice._g_parm,
    v4l2.VIDIOC_S_PARM: EmulatedVideoDevice._s_parm,
    v4l2.VIDIOC_REQBUFS: EmulatedVideoDevice._reqbufs,
    v4l2.VIDIOC_QUERYBUF: EmulatedVideoDevice._querybuf,
    v4l2.VIDIOC_QBUF: EmulatedVideoDevice._qbuf,
    v4l2.VIDIOC_DQBUF: EmulatedVideoDevice._dqbuf,
    v4l2.VIDIOC_STREAMON: EmulatedVideoDevice._streamon,
    v4l2.VIDIOC_STREAMOFF: EmulatedVideoDevice._streamoff,
    v4l2.VIDIOC_QUERYCTRL: EmulatedVideoDevice._queryctrl,
    v4l2.VIDIOC_G_CTRL: EmulatedVideoDevice._g_ctrl,
    v4l2.VIDIOC_S_CTRL: EmulatedVideoDevice._s_ctrl,
    v4l2.VIDIOC_S_STD: EmulatedVideoDevice._s_std,
}


class EmulatedVideoCapture:
    """OpenCV's ``VideoCapture`` interface on an emulated device, as OpenCV's V4L2 backend
    behaves: BGR frames of the size asked for (the nearest the driver has), ``read()`` returning
    ``(ok, image)``. Needs OpenCV (for the YUYV to BGR conversion)."""

    def __init__(self, device: EmulatedVideoDevice | None) -> None:
        import cv2

        self._cv2 = cv2
        self._device = device

    def isOpened(self) -> bool:
        return self._device is not None

    def set(self, prop: int, value: float) -> bool:
        device = self._device
        if device is None:
            return False
        cv2 = self._cv2
        if prop in (cv2.CAP_PROP_FRAME_WIDTH, cv2.CAP_PROP_FRAME_HEIGHT):
            want = dict(zip(("w", "h"), (device.width, device.height), strict=True))
            want["w" if prop == cv2.CAP_PROP_FRAME_WIDTH else "h"] = int(value)
            device.switch_size(
                min(
                    device.profile.sizes,
                    key=lambda s: abs(s[0] - want["w"]) + abs(s[1] - want["h"]),
                )
            )
            return True
        if prop == cv2.CAP_PROP_FPS:
            device.fps = min(device.profile.frame_rates, key=lambda r: abs(r - value))
            return True
        return False

    def get(self, prop: int) -> float:
        device, cv2 = self._device, self._cv2
        if device is None:
            return 0.0
        return float(
            {
                cv2.CAP_PROP_FRAME_WIDTH: device.width,
                cv2.CAP_PROP_FRAME_HEIGHT: device.height,
                cv2.CAP_PROP_FPS: device.fps,
            }.get(prop, 0.0)
        )

    def read(self) -> tuple[bool, np.ndarray | None]:
        device = self._device
        if device is None or device.vanished or device.stalled:
            return False, None
        frame = device.source.capture()
        yuyv = decimated(frame, device.width, device.height).reshape(device.height, device.width, 2)
        device.frames_served += 1
        return True, self._cv2.cvtColor(yuyv, self._cv2.COLOR_YUV2BGR_YUYV)

    def release(self) -> None:
        self._device = None
