"""The NAO's head cameras: ``nao://`` URIs.

``nao:///dev/video0?i2c=/dev/i2c-0&camera=lower`` opens a NAO V3's cameras (thesis section 4.1
and its ``NaoCamera`` class): both share ``/dev/video0``, and
the camera board at I2C address 8 on ``/dev/i2c-0`` says which one feeds it. At open the board's
version register (170) must read 2 or more (a V3 or later); an SMBus block write of one byte
to register 220 selects the upper camera (1) or the lower (2), as B-Human's V3 code does. Before
the format, the V3 driver's own start-up runs: ``V4L2_CID_CAM_INIT`` = 0, then ``VIDIOC_S_STD``
for the frame size (Aldebaran extensions: a driver without them gets a logged warning). The upper
camera is mounted upside down, so it gets ``hflip`` and ``vflip``.

Switching (``select``) is what the thesis does: stream off, select over I2C, write that
camera's settings (each camera keeps its own), stream on; ``last_switch_s`` says how long it
took (29 ms on the thesis's robot). The auto modes are switched off at start.

``layout=v4`` is the NAO V4 and later: one device per camera, ``top`` (default
``/dev/video0``, the upper camera) and ``bottom`` (``/dev/video1``), no I2C; switching stops
one stream and starts the other.

============  ==========================================================  ====================
parameter     meaning                                                     default
============  ==========================================================  ====================
i2c           the I2C adapter of the camera board (V3)                    ``/dev/i2c-0``
camera        ``lower`` or ``upper``                                      ``lower``
layout        ``v3`` or ``v4``                                            ``v3``
top, bottom   the V4 layout's devices                                     ``/dev/video0``,
                                                                          ``/dev/video1``
width,        image size (a size the driver lacks is refused, naming      ``640``, ``480``
height        the one it offered)
fps           frame rate                                                  ``30``
buffers       driver buffers in the ring                                  ``4``
zero_copy     1: frames are views of the driver's buffers, valid until   ``0``
              the next capture (see ``hal.v4l2_camera``)
emulate       1: the emulated NAO (``hal.emulated.devices``) instead of   ``0``
              the kernel's devices, showing ``scenario`` (``seed``,
              ``sensor``) of ``sim://spl``
============  ==========================================================  ====================
"""

from __future__ import annotations

import logging
import time

import v4l2

from hal.errors import CameraSelectError, DeviceError
from hal.settings import CameraSettings
from hal.syscalls import Syscalls, current
from hal.uri import CameraUri, check_params
from hal.uri_params import EMULATED_VIEW, UriParams
from hal.v4l2 import V4l2Device
from hal.v4l2_camera import ControlBinding, V4l2Camera

_log = logging.getLogger(__name__)

#: The camera board (see the module docstring).
BOARD_ADDRESS = 8
VERSION_REGISTER = 170
SELECT_REGISTER = 220
#: One byte, as B-Human's V3 code (which ran on robots) writes it: the block's length is 1.
SELECT_VALUES = {"upper": [1], "lower": [2]}
#: Aldebaran's V3 driver extensions, set before the format (B-Human's start-up).
CID_CAM_INIT = v4l2.V4L2_CID_BASE + 33
V3_STANDARDS = {(640, 480): 0x08000000, (320, 240): 0x04000000}
CAMERAS = ("lower", "upper")

#: The NAO V3 driver's auto exposure switch (the thesis's and B-Human's V4L2_CID_AUTOEXPOSURE;
#: today's headers name this id V4L2_CID_AUTOBRIGHTNESS).
CID_AUTOEXPOSURE = v4l2.V4L2_CID_BASE + 32

BINDINGS = (
    ControlBinding("exposure", v4l2.V4L2_CID_EXPOSURE, "sensor lines (1023 = about a frame)"),
    ControlBinding("gain", v4l2.V4L2_CID_GAIN, "analogue gain 1 + gain/16"),
    ControlBinding("red_balance", v4l2.V4L2_CID_RED_BALANCE, "red gain red_balance/64"),
    ControlBinding("blue_balance", v4l2.V4L2_CID_BLUE_BALANCE, "blue gain blue_balance/64"),
    ControlBinding("brightness", v4l2.V4L2_CID_BRIGHTNESS, "Y offset"),
    ControlBinding("contrast", v4l2.V4L2_CID_CONTRAST, "Y gain"),
    ControlBinding("saturation", v4l2.V4L2_CID_SATURATION, "chroma gain"),
    ControlBinding("hue", v4l2.V4L2_CID_HUE, "degrees"),
    ControlBinding("sharpness", v4l2.V4L2_CID_SHARPNESS, ""),
    ControlBinding("auto_exposure", CID_AUTOEXPOSURE),
    ControlBinding("auto_white_balance", v4l2.V4L2_CID_AUTO_WHITE_BALANCE),
    ControlBinding("white_balance_temperature", v4l2.V4L2_CID_WHITE_BALANCE_TEMPERATURE, "kelvin"),
    ControlBinding("auto_gain", v4l2.V4L2_CID_AUTOGAIN),
    ControlBinding("hflip", v4l2.V4L2_CID_HFLIP),
    ControlBinding("vflip", v4l2.V4L2_CID_VFLIP),
)

MANUAL_AT_START = {"auto_exposure": False, "auto_white_balance": False, "auto_gain": False}

URI_PARAMETERS = {
    "i2c": "path of the camera board's I2C adapter (V3)",
    "camera": "lower or upper",
    "layout": "v3 or v4",
    "top": "device of the upper camera (V4)",
    "bottom": "device of the lower camera (V4)",
    "width": "pixels",
    "height": "pixels",
    "fps": "frames per second",
    "buffers": "2..32",
    "zero_copy": "0 or 1",
    **EMULATED_VIEW,
}


class NaoCamera(V4l2Camera):
    """A NAO's two head cameras (see the module docstring).

    Parameters
    ----------
    uri : str
        The URI it was opened with.
    layout : {"v3", "v4"}
        Camera select over I2C on one device, or one device per camera.
    video, i2c : str
        V3: the shared device and the I2C adapter.
    top, bottom : str
        V4: the upper and lower cameras' devices.
    camera : str
        Which camera to start with.
    syscalls : Syscalls
        The system-call layer.
    **stream
        ``width``, ``height``, ``fps``, ``buffers``, ``zero_copy`` of ``V4l2Camera``.
    """

    def __init__(
        self,
        uri: str,
        *,
        layout: str = "v3",
        video: str = "/dev/video0",
        i2c: str = "/dev/i2c-0",
        top: str = "/dev/video0",
        bottom: str = "/dev/video1",
        camera: str = "lower",
        syscalls: Syscalls | None = None,
        **stream,
    ) -> None:
        if camera not in CAMERAS:
            raise CameraSelectError(f"unknown camera {camera!r}; a NAO has lower and upper")
        syscalls = syscalls or current()
        self.layout = layout
        self._requested_size = (stream.get("width", 640), stream.get("height", 480))
        self.last_switch_s: float | None = None
        self._bus = None
        devices = (
            {"lower": video, "upper": video}
            if layout == "v3"
            else {
                "lower": bottom,
                "upper": top,
            }
        )
        if layout == "v3":
            self._bus = self._open_board(i2c, syscalls)
        try:
            super().__init__(
                uri,
                "nao",
                devices,
                BINDINGS,
                syscalls=syscalls,
                camera=camera,
                before_format=self._v3_start if layout == "v3" else None,
                **stream,
            )
            # V3: one device, but two sensors with their own settings.
            self._saved: dict[str, CameraSettings | None] = dict.fromkeys(CAMERAS)
            if layout == "v3":
                self._select_on_board(camera)
            for name in CAMERAS if layout == "v4" else (camera,):
                self._camera = name
                self._write(self.device, self._start_settings(name))
            self._camera = camera
            self.device.start(self._buffers)
        except BaseException:
            self._close_bus()
            raise

    def select(self, name: str) -> None:
        """Switch to the ``"lower"`` or ``"upper"`` camera (see the module docstring)."""
        self._check_open()
        if name not in CAMERAS:
            raise CameraSelectError(f"unknown camera {name!r}; a NAO has lower and upper")
        if name == self._camera:
            return
        start = time.perf_counter()
        self._pause()
        if self.layout == "v3":
            self._saved[self._camera] = self.settings
            self._select_on_board(name)
            self._camera = name
            saved = self._saved[name]
            self._write(self.device, saved if saved is not None else self._start_settings(name))
        else:
            self._camera = name
        self.device.start(self._buffers)
        self.last_switch_s = time.perf_counter() - start

    def close(self) -> None:
        try:
            super().close()
        finally:
            self._close_bus()

    # --- internals ------------------------------------------------------------------------

    def _start_settings(self, camera: str) -> CameraSettings:
        flipped = camera == "upper"
        values = {**MANUAL_AT_START, "hflip": flipped, "vflip": flipped}
        return CameraSettings(**{k: v for k, v in values.items() if k in self.control_info()})

    @staticmethod
    def _open_board(path: str, syscalls: Syscalls):
        try:
            bus = syscalls.smbus(path)
        except OSError as exc:
            raise DeviceError(
                f"cannot open the NAO camera board's I2C adapter {path}: "
                f"{exc.strerror or exc} (on a NAO V4 or later use layout=v4)"
            ) from None
        try:
            version = bus.read_byte_data(BOARD_ADDRESS, VERSION_REGISTER)
        except OSError as exc:
            bus.close()
            raise DeviceError(
                f"no NAO camera board at I2C address {BOARD_ADDRESS} on {path}: "
                f"{exc.strerror or exc}"
            ) from None
        if version < 2:
            bus.close()
            raise DeviceError(
                f"the NAO camera board on {path} reports version {version} (register "
                f"{VERSION_REGISTER}); camera select is known only for V3 (2) and later"
            )
        return bus

    def _v3_start(self, device: V4l2Device) -> None:
        """The V3 driver's own start-up before the format: initialise the sensor
        (V4L2_CID_CAM_INIT = 0), then the standard for the frame size (VIDIOC_S_STD). Both are
        Aldebaran extensions: a driver without them gets a warning, not an error."""
        width, height = self._requested_size
        steps = [("V4L2_CID_CAM_INIT", lambda: device.set_control(CID_CAM_INIT, 0))]
        if (width, height) in V3_STANDARDS:
            std = V3_STANDARDS[(width, height)]
            steps.append(("VIDIOC_S_STD", lambda: device.set_standard(std)))
        for name, step in steps:
            try:
                step()
            except DeviceError as exc:
                _log.warning("%s: %s failed (%s); going on without it", device.path, name, exc)
        self.v3_started = [name for name, _ in steps]

    def _select_on_board(self, camera: str) -> None:
        try:
            self._bus.write_block_data(BOARD_ADDRESS, SELECT_REGISTER, SELECT_VALUES[camera])
        except OSError as exc:
            raise DeviceError(
                f"selecting the {camera} camera over I2C failed: {exc.strerror or exc}"
            ) from None

    def _close_bus(self) -> None:
        bus, self._bus = self._bus, None
        if bus is not None:
            bus.close()


def open_nao_camera(uri: CameraUri) -> NaoCamera:
    """Open a ``nao://`` URI (see the module docstring for its parameters)."""
    check_params(uri, URI_PARAMETERS)
    p = UriParams(uri, URI_PARAMETERS)
    layout = p.choice("layout", ("v3", "v4"), "v3")
    syscalls = p.emulated("nao")
    return NaoCamera(
        uri.text,
        layout=layout,
        video=uri.path or "/dev/video0",
        i2c=p.text("i2c", "/dev/i2c-0"),
        top=p.text("top", "/dev/video0"),
        bottom=p.text("bottom", "/dev/video1"),
        camera=p.choice("camera", CAMERAS, "lower"),
        syscalls=syscalls,
        **p.stream(),
    )
