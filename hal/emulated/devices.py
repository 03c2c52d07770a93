"""Emulated camera hardware: driver profiles of the NAO V3, NAO V4 and a UVC webcam, and
functions that put them into an ``EmulatedKernel`` the way the robot's kernel lays them out.

============  ===================================================================================
``add_nao``   NAO V3: ``/dev/video0`` shared by both cameras, ``/dev/i2c-0`` with the camera
              board at address 8 (register 220 switches the camera); ``layout="v4"``: two
              devices, ``/dev/video0`` top (upper) and ``/dev/video1`` bottom (lower)
``add_uvc``   a USB webcam at ``/dev/video0`` (Logitech-like controls: no red/blue balance, no
              hue, no flips; exposure in 100 us units, auto exposure as a menu)
============  ===================================================================================

Each driver's control values are translated into the simulated camera's controls, so the
pictures respond to what the backend writes. The V3 ranges are the ones seen on V3 drivers
(the thesis's section 4.3 and teams' published code); the others are typical of their kind.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import v4l2

from hal.emulated.i2c import NAO_BOARD_ADDRESS, EmulatedI2cAdapter, NaoCameraBoard
from hal.emulated.kernel import EmulatedKernel
from hal.emulated.v4l2_driver import DriverProfile, EmulatedControl, EmulatedVideoDevice
from hal.sim.camera import SimCamera, open_spl_camera
from hal.sim.illumination import illuminant_rgb
from hal.sim.scenarios import SCENARIO_NAMES
from hal.sim.sensor import SENSORS
from hal.uri import CameraUri, parse_uri
from hal.uri_params import UriParams
from hal.uvc import EXPOSURE_APERTURE_PRIORITY

INTEGER, BOOLEAN, MENU = (
    v4l2.V4L2_CTRL_TYPE_INTEGER,
    v4l2.V4L2_CTRL_TYPE_BOOLEAN,
    v4l2.V4L2_CTRL_TYPE_MENU,
)
#: The NAO V3 driver's auto-exposure switch (B-Human's and the thesis's code define it so;
#: current kernel headers call this id V4L2_CID_AUTOBRIGHTNESS).
NAO_CID_AUTOEXPOSURE = v4l2.V4L2_CID_BASE + 32
NAO_CID_CAM_INIT = v4l2.V4L2_CID_BASE + 33
SIZES = ((640, 480), (320, 240), (160, 120))

C = v4l2  # short names below


def _governed(values: dict[str, Any]) -> dict[str, Any]:
    """Leave out what an auto mode that is on takes over (the simulated camera refuses it)."""
    drop = set()
    if values.get("auto_exposure"):
        drop.add("exposure")
    if values.get("auto_gain"):
        drop.add("gain")
    if values.get("auto_white_balance"):
        drop |= {"red_balance", "blue_balance"}
    return {k: v for k, v in values.items() if k not in drop}


def _balances_for(temperature_k: int) -> dict[str, int]:
    """Red/blue gains (64 = 1) that make a white surface grey under light of that temperature."""
    r, g, b = (float(x) for x in illuminant_rgb(float(temperature_k)))
    return {
        "red_balance": min(255, round(64 * g / r)),
        "blue_balance": min(255, round(64 * g / b)),
    }


_COMMON = (
    EmulatedControl(C.V4L2_CID_BRIGHTNESS, "Brightness", INTEGER, 0, 255, 1, 128),
    EmulatedControl(C.V4L2_CID_SATURATION, "Saturation", INTEGER, 0, 255, 1, 128),
    EmulatedControl(C.V4L2_CID_HUE, "Hue", INTEGER, -180, 180, 1, 0),
    EmulatedControl(C.V4L2_CID_AUTO_WHITE_BALANCE, "Auto White Balance", BOOLEAN, 0, 1, 1, 1),
    EmulatedControl(C.V4L2_CID_AUTOGAIN, "Auto Gain", BOOLEAN, 0, 1, 1, 1),
    EmulatedControl(C.V4L2_CID_HFLIP, "Horizontal Flip", BOOLEAN, 0, 1, 1, 0),
    EmulatedControl(C.V4L2_CID_VFLIP, "Vertical Flip", BOOLEAN, 0, 1, 1, 0),
    EmulatedControl(C.V4L2_CID_SHARPNESS, "Sharpness", INTEGER, 0, 31, 1, 0),
    EmulatedControl(NAO_CID_AUTOEXPOSURE, "Auto Exposure", BOOLEAN, 0, 1, 1, 1),
)


def _nao_common(v: dict[int, int]) -> dict[str, Any]:
    return {
        "brightness": v[C.V4L2_CID_BRIGHTNESS],
        "contrast": v[C.V4L2_CID_CONTRAST],
        "saturation": v[C.V4L2_CID_SATURATION],
        "hue": v[C.V4L2_CID_HUE],
        "sharpness": v[C.V4L2_CID_SHARPNESS],
        "auto_exposure": bool(v[NAO_CID_AUTOEXPOSURE]),
        "auto_gain": bool(v[C.V4L2_CID_AUTOGAIN]),
        "auto_white_balance": bool(v[C.V4L2_CID_AUTO_WHITE_BALANCE]),
        "hflip": bool(v[C.V4L2_CID_HFLIP]),
        "vflip": bool(v[C.V4L2_CID_VFLIP]),
    }


def _nao_v3_to_sim(v: dict[int, int]) -> dict[str, Any]:
    return _governed(
        {
            **_nao_common(v),
            "exposure": round(v[C.V4L2_CID_EXPOSURE] * 255 / 1023),
            "gain": min(255, 2 * v[C.V4L2_CID_GAIN]),
            "red_balance": v[C.V4L2_CID_RED_BALANCE],
            "blue_balance": v[C.V4L2_CID_BLUE_BALANCE],
        }
    )


NAO_V3 = DriverProfile(
    driver="nao-v3",
    card="NAO V3 camera (OV7670)",
    bus_info="i2c-0:0x30",
    sizes=SIZES,
    frame_rates=(30.0, 15.0, 10.0, 5.0),
    controls=(
        *_COMMON,
        EmulatedControl(C.V4L2_CID_CONTRAST, "Contrast", INTEGER, 0, 127, 1, 64),
        EmulatedControl(C.V4L2_CID_EXPOSURE, "Exposure", INTEGER, 0, 1023, 1, 400),
        EmulatedControl(C.V4L2_CID_GAIN, "Gain", INTEGER, 0, 127, 1, 8),
        EmulatedControl(C.V4L2_CID_RED_BALANCE, "Red Balance", INTEGER, 0, 255, 1, 64),
        EmulatedControl(C.V4L2_CID_BLUE_BALANCE, "Blue Balance", INTEGER, 0, 255, 1, 64),
        # Aldebaran's sensor initialisation switch, written 0 before the format.
        EmulatedControl(NAO_CID_CAM_INIT, "Camera Init", INTEGER, 0, 1, 1, 0),
    ),
    to_source=_nao_v3_to_sim,
    standards=(0x08000000, 0x04000000),  # 640x480, 320x240
)


def _nao_v4_to_sim(v: dict[int, int]) -> dict[str, Any]:
    return _governed(
        {
            **_nao_common(v),
            "exposure": round(v[C.V4L2_CID_EXPOSURE] * 255 / 512),
            "gain": v[C.V4L2_CID_GAIN],
            **_balances_for(v[C.V4L2_CID_WHITE_BALANCE_TEMPERATURE]),
        }
    )


NAO_V4 = DriverProfile(
    driver="uvcvideo",
    card="NAO V4 camera (MT9M114)",
    bus_info="usb-ehci-1",
    sizes=SIZES,
    frame_rates=(30.0, 15.0),
    controls=(
        *_COMMON,
        EmulatedControl(C.V4L2_CID_CONTRAST, "Contrast", INTEGER, 16, 64, 1, 32),
        EmulatedControl(C.V4L2_CID_EXPOSURE, "Exposure", INTEGER, 0, 512, 1, 200),
        EmulatedControl(C.V4L2_CID_GAIN, "Gain", INTEGER, 0, 255, 1, 32),
        EmulatedControl(
            C.V4L2_CID_WHITE_BALANCE_TEMPERATURE,
            "White Balance Temperature",
            INTEGER,
            2700,
            6500,
            1,
            4500,
        ),
    ),
    to_source=_nao_v4_to_sim,
)


def _uvc_to_sim(v: dict[int, int]) -> dict[str, Any]:
    auto = v[C.V4L2_CID_EXPOSURE_AUTO] == EXPOSURE_APERTURE_PRIORITY
    exposure_s = v[C.V4L2_CID_EXPOSURE_ABSOLUTE] * 1e-4
    return _governed(
        {
            "brightness": v[C.V4L2_CID_BRIGHTNESS],
            "contrast": min(127, 2 * v[C.V4L2_CID_CONTRAST]),
            "saturation": min(255, 4 * v[C.V4L2_CID_SATURATION]),
            "sharpness": v[C.V4L2_CID_SHARPNESS] * 31 // 255,
            "auto_exposure": auto,
            "auto_gain": auto,  # a UVC camera's gain belongs to its exposure program
            "auto_white_balance": bool(v[C.V4L2_CID_AUTO_WHITE_BALANCE]),
            "exposure": min(255, round(exposure_s * 30.0 * 255)),
            "gain": v[C.V4L2_CID_GAIN],
            **_balances_for(v[C.V4L2_CID_WHITE_BALANCE_TEMPERATURE]),
        }
    )


UVC_WEBCAM = DriverProfile(
    driver="uvcvideo",
    card="UVC Camera (046d:0825)",
    bus_info="usb-0000:00:14.0-1",
    sizes=SIZES,
    frame_rates=(30.0, 15.0, 5.0),
    controls=(
        EmulatedControl(C.V4L2_CID_BRIGHTNESS, "Brightness", INTEGER, 0, 255, 1, 128),
        EmulatedControl(C.V4L2_CID_CONTRAST, "Contrast", INTEGER, 0, 255, 1, 32),
        EmulatedControl(C.V4L2_CID_SATURATION, "Saturation", INTEGER, 0, 255, 1, 32),
        EmulatedControl(
            C.V4L2_CID_AUTO_WHITE_BALANCE, "White Balance Temperature, Auto", BOOLEAN, 0, 1, 1, 1
        ),
        EmulatedControl(C.V4L2_CID_GAIN, "Gain", INTEGER, 0, 255, 1, 0),
        EmulatedControl(
            C.V4L2_CID_WHITE_BALANCE_TEMPERATURE,
            "White Balance Temperature",
            INTEGER,
            2800,
            6500,
            10,
            4000,
        ),
        EmulatedControl(C.V4L2_CID_SHARPNESS, "Sharpness", INTEGER, 0, 255, 1, 24),
        EmulatedControl(C.V4L2_CID_EXPOSURE_AUTO, "Exposure, Auto", MENU, 0, 3, 1, 3, menu=(1, 3)),
        EmulatedControl(
            C.V4L2_CID_EXPOSURE_ABSOLUTE, "Exposure (Absolute)", INTEGER, 3, 2047, 1, 166
        ),
    ),
    to_source=_uvc_to_sim,
)


@dataclass
class EmulatedRobotCamera:
    """What ``add_nao`` / ``add_uvc`` put into a kernel: the video nodes by path, and the NAO
    camera board when there is one."""

    kernel: EmulatedKernel
    videos: dict[str, EmulatedVideoDevice] = field(default_factory=dict)
    board: NaoCameraBoard | None = None

    @property
    def video(self) -> EmulatedVideoDevice:
        """The first video node (the only one but on a NAO V4)."""
        return self.videos[min(self.videos)]


def _source(uri: str, camera: str | None = None) -> SimCamera:
    if camera is not None:
        uri += ("&" if "?" in uri else "?") + f"camera={camera}"
    return open_spl_camera(parse_uri(uri))


def add_nao(
    kernel: EmulatedKernel,
    *,
    layout: str = "v3",
    source: str = "sim://spl?scenario=static-ball",
    paced: bool = False,
    version: int = 2,
) -> EmulatedRobotCamera:
    """Add a NAO's camera devices to ``kernel`` (see the module docstring).

    Parameters
    ----------
    layout : {"v3", "v4"}
        One shared device switched over I2C, or one device per camera.
    source : str
        ``sim://spl`` URI of the scene (without ``camera=``).
    paced : bool
        Deliver frames at 30 fps on the wall clock.
    version : int
        What the V3 board's register 170 returns (below 2 is a board older than V3).
    """
    robot = EmulatedRobotCamera(kernel)
    if layout == "v3":
        video = EmulatedVideoDevice(NAO_V3, _source(source, "lower"), paced=paced)
        robot.videos["/dev/video0"] = kernel.add("/dev/video0", video)
        robot.board = NaoCameraBoard(video.select_camera, version)
        kernel.add("/dev/i2c-0", EmulatedI2cAdapter({NAO_BOARD_ADDRESS: robot.board}))
    elif layout == "v4":
        for path, camera in (("/dev/video0", "upper"), ("/dev/video1", "lower")):
            video = EmulatedVideoDevice(NAO_V4, _source(source, camera), paced=paced)
            robot.videos[path] = kernel.add(path, video)
    else:
        raise ValueError(f"NAO layout {layout!r}: expected v3 or v4")
    return robot


def add_uvc(
    kernel: EmulatedKernel,
    path: str = "/dev/video0",
    *,
    source: str = "sim://spl?scenario=static-ball",
    paced: bool = False,
    profile: DriverProfile = UVC_WEBCAM,
) -> EmulatedRobotCamera:
    """Add a USB webcam at ``path`` to ``kernel``."""
    robot = EmulatedRobotCamera(kernel)
    robot.videos[path] = kernel.add(
        path, EmulatedVideoDevice(profile, _source(source), paced=paced)
    )
    return robot


# --- the emulate=1 hooks (entry points in humanoid_vision.emulators) -------------------------

_SOURCE_PARAMETERS = {
    "scenario": f"with emulate=1: a sim://spl scenario ({', '.join(SCENARIO_NAMES)})",
    "seed": "with emulate=1: the sim://spl seed, a whole number >= 0",
    "sensor": f"with emulate=1: the sim://spl sensor ({', '.join(SENSORS)})",
}


def _sim_source(uri: CameraUri) -> str:
    """The ``sim://spl`` URI an emulated device shows (the URI's ``scenario``, ``seed`` and
    ``sensor``; without ``sensor``, the scenario's own)."""
    p = UriParams(uri, _SOURCE_PARAMETERS)
    scenario = p.choice("scenario", SCENARIO_NAMES, "static-ball")
    seed = p.integer("seed", 0, 0, 2**63 - 1)
    source = f"sim://spl?scenario={scenario}&seed={seed}"
    if "sensor" in uri.params:
        source += f"&sensor={p.choice('sensor', tuple(SENSORS), 'default')}"
    return source


def emulated_nao_kernel(uri: CameraUri) -> EmulatedKernel:
    """``nao://...?emulate=1``: a kernel with a NAO's camera devices (the URI's ``layout``)."""
    kernel = EmulatedKernel()
    layout = uri.params.get("layout", "v3")
    add_nao(kernel, layout=layout, source=_sim_source(uri))
    return kernel


def emulated_uvc_kernel(uri: CameraUri) -> EmulatedKernel:
    """``uvc:///dev/videoN?emulate=1``: a kernel with a webcam at the URI's path."""
    kernel = EmulatedKernel()
    add_uvc(kernel, uri.path or "/dev/video0", source=_sim_source(uri))
    return kernel
