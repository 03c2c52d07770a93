"""A ``hal.Camera`` on a V4L2 device: what the NAO and UVC backends share.

``V4l2Camera`` opens the device (``hal.v4l2.V4l2Device``), sets YUYV at the size and frame rate
asked for, starts a ring of mapped buffers and maps the HAL's control names onto the driver's
controls through a table of ``ControlBinding`` (each backend has its own: the NAO's exposure is
``V4L2_CID_EXPOSURE``, a webcam's ``V4L2_CID_EXPOSURE_ABSOLUTE``). Controls the device lacks are
left out of ``control_info()`` and listed by ``missing_controls()``.

Frames: by default each frame's bytes are copied out of the driver's buffer and the buffer goes
straight back to the driver. With ``zero_copy=True`` the frame is a view of the mapped buffer,
valid until the next ``capture`` (which gives that buffer back): no copy, which is how the
thesis's acquisition works. Keep a frame longer with ``frame.yuyv.copy()``.

``frame.settings`` holds the controls as last written when the frame was dequeued: a V4L2
driver does not say which frame a control write first reached.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from hal.camera import CameraInfo
from hal.errors import CameraClosedError, CameraSelectError, ControlError, DeviceError
from hal.frame import Frame
from hal.settings import (
    BOOLEAN_CONTROLS,
    CONTROL_NAMES,
    CameraSettings,
    ControlInfo,
    check_settings,
    coerce_settings,
)
from hal.syscalls import Syscalls
from hal.v4l2 import QueriedControl, V4l2Device


@dataclass(frozen=True, slots=True)
class ControlBinding:
    """How one HAL control lives on a V4L2 driver.

    ``to_device`` / ``from_device`` convert values when the driver's encoding differs (a UVC
    camera's auto exposure is a menu: 1 manual, 3 automatic).
    """

    name: str
    cid: int
    unit: str = ""
    to_device: Callable[[Any], int] = int
    from_device: Callable[[int], Any] | None = None

    def decode(self, value: int) -> int | bool:
        if self.from_device is not None:
            return self.from_device(value)
        return bool(value) if self.name in BOOLEAN_CONTROLS else value

    def info(self, queried: QueriedControl) -> ControlInfo:
        if self.name in BOOLEAN_CONTROLS:
            return ControlInfo(self.name, 0, 1, 1, int(self.decode(queried.default)), self.unit)
        return ControlInfo(
            self.name, queried.minimum, queried.maximum, queried.step, queried.default, self.unit
        )


def switch_order(update: CameraSettings) -> list[tuple[str, Any]]:
    """The order to write controls in: auto modes being switched off, then values, then auto
    modes being switched on, so no value is written while its auto mode still holds it."""
    items = list(update.as_dict().items())
    off = [(n, v) for n, v in items if n.startswith("auto_") and v is False]
    on = [(n, v) for n, v in items if n.startswith("auto_") and v is True]
    values = [(n, v) for n, v in items if not n.startswith("auto_")]
    return off + values + on


class V4l2Camera:
    """A camera on one or more V4L2 devices (see the module docstring).

    Parameters
    ----------
    uri : str
        The URI it was opened with.
    driver : str
        Backend name for ``info``.
    devices : mapping of str to str
        Camera name -> device path. One entry for a webcam; two (which may share a path) for
        a NAO.
    bindings : sequence of ControlBinding
        The backend's control table.
    width, height, fps, buffers, zero_copy
        Format, rate, ring size and frame lending (see the module docstring).
    syscalls : Syscalls
        The system-call layer.
    camera : str
        The camera to start with.
    before_format : callable, optional
        Called with each device right after it is opened, before its format is set (the NAO
        V3 driver wants its sensor initialised and its standard chosen first).
    """

    def __init__(
        self,
        uri: str,
        driver: str,
        devices: Mapping[str, str],
        bindings: tuple[ControlBinding, ...],
        *,
        width: int,
        height: int,
        fps: float,
        buffers: int,
        zero_copy: bool,
        syscalls: Syscalls,
        camera: str,
        before_format: Callable[[V4l2Device], None] | None = None,
    ) -> None:
        self._bindings = {b.name: b for b in bindings}
        self._zero_copy = zero_copy
        self._buffers = buffers
        self._lent: int | None = None
        self._closed = False
        self._paths = dict(devices)
        self._camera = camera
        self._devices: dict[str, V4l2Device] = {}
        self._dropped_before = 0  # by devices already closed
        self.sys = syscalls
        try:
            for path in dict.fromkeys(self._paths.values()):
                device = V4l2Device(path, syscalls)
                self._devices[path] = device
                if before_format is not None:
                    before_format(device)
                device.set_format(width, height)
                rate = device.set_frame_rate(fps)
            self._infos, self._values = {}, {}
            for path, device in self._devices.items():
                self._infos[path], self._values[path] = self._read_controls(device)
            first = next(iter(self._devices.values())).capability
            self.info = CameraInfo(
                uri,
                driver,
                width,
                height,
                rate,
                tuple(self._paths),
                card=first.card,
                kernel_driver=first.driver,
            )
        except BaseException:
            self._release()
            raise

    # --- Camera protocol ------------------------------------------------------------------

    def __enter__(self) -> V4l2Camera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop streaming, unmap the buffers and close the devices (idempotent)."""
        if not self._closed:
            self._closed = True
            self._release()

    @property
    def device(self) -> V4l2Device:
        """The device of the selected camera."""
        return self._devices[self._paths[self._camera]]

    @property
    def selected(self) -> str:
        return self._camera

    @property
    def dropped_frames(self) -> int:
        """Frames the driver dropped because they were not read in time."""
        return self._dropped_before + sum(d.dropped for d in self._devices.values())

    def control_info(self) -> dict[str, ControlInfo]:
        return dict(self._infos[self.device.path])

    def missing_controls(self) -> tuple[str, ...]:
        """The HAL controls this camera does not have, in ``CONTROL_NAMES`` order.

        Calibration falls back to the camera's auto mode for what it cannot set (a webcam
        without red/blue balance keeps its auto white balance).
        """
        have = self._infos[self.device.path]
        return tuple(name for name in CONTROL_NAMES if name not in have)

    @property
    def settings(self) -> CameraSettings:
        return CameraSettings(**self._values[self.device.path])

    def apply(self, settings: CameraSettings | Mapping[str, Any]) -> None:
        """Write controls (checked first: nothing is written when any value is refused).

        Raises
        ------
        ControlError
            A control is unknown to this device or out of its range, or the driver failed
            the write (the message names the control and the errno; the controls written
            before it stay written, and ``settings`` says so).
        """
        self._check_open()
        device = self.device
        update = check_settings(
            coerce_settings(settings), self._infos[device.path], self._describe(device)
        )
        self._write(device, update)

    def select(self, name: str) -> None:
        self._check_open()
        if name not in self._paths:
            raise CameraSelectError(
                f"unknown camera {name!r}; this device has {', '.join(self._paths)}"
            )
        self._camera = name

    def capture(self, timeout: float = 1.0) -> Frame:
        """The next frame from the driver (see the module docstring for copies and views).

        Raises
        ------
        CaptureTimeoutError
            No frame within ``timeout`` seconds.
        DeviceGoneError
            The device disappeared; close the camera and open it again.
        """
        self._check_open()
        device = self.device
        if not device.streaming:
            device.start(self._buffers)
        if self._lent is not None:
            lent, self._lent = self._lent, None
            device.requeue(lent)
        buf = device.dequeue(timeout)
        if self._zero_copy:
            yuyv, self._lent = buf.yuyv, buf.index
        else:
            yuyv = buf.yuyv.copy()
            device.requeue(buf.index)
        return Frame(
            yuyv,
            self.info.width,
            self.info.height,
            buf.timestamp_ns,
            buf.sequence,
            self._camera,
            self.settings,
        )

    # --- for subclasses -------------------------------------------------------------------

    def _pause(self) -> None:
        """Stop the selected device's stream, keeping its buffers (frames lent stay valid)."""
        self._lent = None
        self.device.pause()

    def _write(self, device: V4l2Device, update: CameraSettings) -> None:
        values = self._values[device.path]
        for name, value in switch_order(update):
            binding = self._bindings[name]
            try:
                kept = device.set_control(binding.cid, binding.to_device(value))
            except DeviceError as exc:
                raise ControlError(f"writing {name}={value!r} failed: {exc}") from exc
            values[name] = binding.decode(kept)

    # --- internals ------------------------------------------------------------------------

    def _read_controls(self, device: V4l2Device) -> tuple[dict[str, ControlInfo], dict[str, Any]]:
        queried = device.query_controls()
        infos: dict[str, ControlInfo] = {}
        values: dict[str, Any] = {}
        for name in CONTROL_NAMES:
            binding = self._bindings.get(name)
            if binding is not None and binding.cid in queried:
                infos[name] = binding.info(queried[binding.cid])
                values[name] = binding.decode(device.get_control(binding.cid))
        return infos, values

    def _describe(self, device: V4l2Device) -> str:
        return f"{device.capability.card} at {device.path}"

    def _check_open(self) -> None:
        if self._closed:
            raise CameraClosedError(f"camera {self.info.uri} is closed")

    def _release(self) -> None:
        self._lent = None
        devices, self._devices = list(self._devices.values()), {}
        self._dropped_before += sum(d.dropped for d in devices)
        failure: BaseException | None = None
        for device in devices:
            try:
                device.close()
            except DeviceError as exc:
                failure = failure or exc
        if failure is not None:
            raise failure
