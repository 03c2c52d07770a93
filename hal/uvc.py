"""Any V4L2 webcam (USB Video Class): ``uvc://`` URIs.

``uvc:///dev/video0`` streams YUYV through ``hal.v4l2`` like the NAO backend, with a webcam's
control names: exposure is ``V4L2_CID_EXPOSURE_ABSOLUTE`` (100 us units) and auto exposure the
``V4L2_CID_EXPOSURE_AUTO`` menu (1 manual, 3 aperture priority). Most webcams have no red/blue
balance (only a colour temperature, which the HAL's vocabulary does not carry), some no hue or
flips: ``missing_controls()`` lists what the camera lacks, so calibration can leave those to the
camera's auto mode, as the thesis did with the Bioloid's webcam.

A device that cannot stream through mmap (no ``V4L2_CAP_STREAMING``) is read through OpenCV's
``VideoCapture`` instead (``OpenCvCamera``; needs ``opencv-python-headless``): frames converted
to YUYV, no controls (everything stays in auto mode). ``opencv=1`` forces that path.

Parameters: ``width``, ``height``, ``fps``, ``buffers``, ``zero_copy`` as for ``nao://``;
``opencv`` (0 or 1); ``emulate=1`` (with ``scenario``, ``seed``, ``sensor``) for the emulated
webcam of ``hal.emulated.devices``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import v4l2

from hal.camera import CameraInfo
from hal.errors import (
    CameraClosedError,
    CameraSelectError,
    CaptureTimeoutError,
    DeviceError,
)
from hal.frame import Frame
from hal.settings import CONTROL_NAMES, CameraSettings, ControlInfo, refuse_writes
from hal.syscalls import Syscalls, current
from hal.uri import CameraUri, check_params
from hal.uri_params import EMULATED_VIEW, UriParams
from hal.v4l2 import V4l2Device
from hal.v4l2_camera import ControlBinding, V4l2Camera

EXPOSURE_MANUAL, EXPOSURE_APERTURE_PRIORITY = 1, 3

BINDINGS = (
    ControlBinding("exposure", v4l2.V4L2_CID_EXPOSURE_ABSOLUTE, "100 us"),
    ControlBinding("gain", v4l2.V4L2_CID_GAIN, "device units"),
    ControlBinding("red_balance", v4l2.V4L2_CID_RED_BALANCE, "device units"),
    ControlBinding("blue_balance", v4l2.V4L2_CID_BLUE_BALANCE, "device units"),
    ControlBinding("brightness", v4l2.V4L2_CID_BRIGHTNESS, "device units"),
    ControlBinding("contrast", v4l2.V4L2_CID_CONTRAST, "device units"),
    ControlBinding("saturation", v4l2.V4L2_CID_SATURATION, "device units"),
    ControlBinding("hue", v4l2.V4L2_CID_HUE, "device units"),
    ControlBinding("sharpness", v4l2.V4L2_CID_SHARPNESS, "device units"),
    ControlBinding(
        "auto_exposure",
        v4l2.V4L2_CID_EXPOSURE_AUTO,
        to_device=lambda on: EXPOSURE_APERTURE_PRIORITY if on else EXPOSURE_MANUAL,
        from_device=lambda value: value != EXPOSURE_MANUAL,
    ),
    ControlBinding("auto_white_balance", v4l2.V4L2_CID_AUTO_WHITE_BALANCE),
    ControlBinding("white_balance_temperature", v4l2.V4L2_CID_WHITE_BALANCE_TEMPERATURE, "kelvin"),
    ControlBinding("auto_gain", v4l2.V4L2_CID_AUTOGAIN),
    ControlBinding("hflip", v4l2.V4L2_CID_HFLIP),
    ControlBinding("vflip", v4l2.V4L2_CID_VFLIP),
)

URI_PARAMETERS = {
    "width": "pixels",
    "height": "pixels",
    "fps": "frames per second",
    "buffers": "2..32",
    "zero_copy": "0 or 1",
    "opencv": "0 or 1",
    **EMULATED_VIEW,
}

CAMERA_NAME = "webcam"


class UvcCamera(V4l2Camera):
    """A webcam streaming through V4L2 (see the module docstring)."""

    def __init__(
        self, uri: str, path: str, *, syscalls: Syscalls | None = None, **stream: Any
    ) -> None:
        super().__init__(
            uri,
            "uvc",
            {CAMERA_NAME: path},
            BINDINGS,
            syscalls=syscalls or current(),
            camera=CAMERA_NAME,
            **stream,
        )
        self.device.start(self._buffers)


def bgr_to_yuyv(bgr: np.ndarray) -> np.ndarray:
    """BT.601 video-range YUYV (H, 2W) from an OpenCV BGR image (H, W, 3) of even width."""
    rgb = bgr[..., ::-1].astype(np.float32)
    y = 16.0 + rgb @ np.array([65.481, 128.553, 24.966], np.float32) / 255.0
    u = 128.0 + rgb @ np.array([-37.797, -74.203, 112.0], np.float32) / 255.0
    v = 128.0 + rgb @ np.array([112.0, -93.786, -18.214], np.float32) / 255.0
    h, w = y.shape
    out = np.empty((h, w // 2, 4), np.float32)
    out[..., 0], out[..., 2] = y[:, 0::2], y[:, 1::2]
    out[..., 1] = (u[:, 0::2] + u[:, 1::2]) / 2
    out[..., 3] = (v[:, 0::2] + v[:, 1::2]) / 2
    return np.clip(np.rint(out), 0, 255).astype(np.uint8).reshape(h, 2 * w)


class OpenCvCamera:
    """A webcam read through OpenCV's ``VideoCapture`` (the fallback; no controls).

    Parameters
    ----------
    uri, path : str
        The URI it was opened with and the device.
    width, height, fps : int, int, float
        Asked of OpenCV; frames of another size are refused at open, naming that size.
    syscalls : Syscalls
        Where ``video_capture(path)`` comes from.
    """

    def __init__(
        self,
        uri: str,
        path: str,
        *,
        width: int,
        height: int,
        fps: float,
        syscalls: Syscalls | None = None,
        **_: Any,
    ) -> None:
        import cv2

        self._cv2 = cv2
        self._capture = (syscalls or current()).video_capture(path)
        self._closed = False
        self._sequence = 0
        if not self._capture.isOpened():
            raise DeviceError(f"OpenCV cannot open {path}")
        self._capture.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        self._capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        self._capture.set(cv2.CAP_PROP_FPS, fps)
        got = (
            int(self._capture.get(cv2.CAP_PROP_FRAME_WIDTH)),
            int(self._capture.get(cv2.CAP_PROP_FRAME_HEIGHT)),
        )
        if got != (width, height):
            self._capture.release()
            raise DeviceError(
                f"{path} through OpenCV gives {got[0]}x{got[1]}, not {width}x{height}; "
                "ask for that size instead"
            )
        self.info = CameraInfo(uri, "uvc-opencv", width, height, fps, (CAMERA_NAME,))

    def __enter__(self) -> OpenCvCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._capture.release()

    @property
    def settings(self) -> CameraSettings:
        return CameraSettings()

    def control_info(self) -> dict[str, ControlInfo]:
        return {}

    def missing_controls(self) -> tuple[str, ...]:
        return CONTROL_NAMES

    def apply(self, settings: CameraSettings | Mapping[str, Any]) -> None:
        refuse_writes(settings, f"{self.info.uri} is read through OpenCV and has no controls")

    @property
    def selected(self) -> str:
        return CAMERA_NAME

    def select(self, name: str) -> None:
        if name != CAMERA_NAME:
            raise CameraSelectError(f"unknown camera {name!r}; this device has {CAMERA_NAME}")

    def capture(self, timeout: float = 1.0) -> Frame:
        if self._closed:
            raise CameraClosedError(f"camera {self.info.uri} is closed")
        ok, bgr = self._capture.read()
        stamp = time.monotonic_ns()
        if not ok or bgr is None:
            raise CaptureTimeoutError(f"{self.info.uri}: OpenCV returned no frame")
        sequence, self._sequence = self._sequence, self._sequence + 1
        return Frame(
            bgr_to_yuyv(bgr),
            self.info.width,
            self.info.height,
            stamp,
            sequence,
            CAMERA_NAME,
            CameraSettings(),
        )


def open_uvc_camera(uri: CameraUri) -> UvcCamera | OpenCvCamera:
    """Open a ``uvc://`` URI (see the module docstring for its parameters)."""
    check_params(uri, URI_PARAMETERS)
    p = UriParams(uri, URI_PARAMETERS)
    syscalls: Syscalls | None = p.emulated("uvc")
    path = uri.path or "/dev/video0"
    stream = p.stream()
    if p.flag("opencv") or not _can_stream(path, syscalls):
        return OpenCvCamera(uri.text, path, syscalls=syscalls, **stream)
    return UvcCamera(uri.text, path, syscalls=syscalls, **stream)


def _can_stream(path: str, syscalls: Syscalls | None) -> bool:
    with V4l2Device(path, syscalls) as device:
        return device.capability.can_stream
