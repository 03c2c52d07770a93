"""Hardware abstraction layer: cameras and servos behind one interface each.

Open a camera by URI::

    import hal
    with hal.open_camera("sim://spl?scenario=static-ball&seed=1") as camera:
        frame = camera.capture()

Of this project ``hal`` imports only the ground floor, ``common``; nothing in it imports the
simulator (``hal.sim``) or the emulated devices (``hal.emulated``): those register themselves
through entry points (see ``hal.uri``).
"""

from hal.camera import Camera, CameraInfo
from hal.errors import (
    CameraClosedError,
    CameraSelectError,
    CameraUriError,
    CaptureTimeoutError,
    ControlError,
    DeviceError,
    DeviceGoneError,
    EndOfRecording,
    FrameFileError,
    HalError,
    RecordingError,
)
from hal.frame import Frame, HeadJoints
from hal.geometry import CameraPose, Intrinsics
from hal.settings import (
    BOOLEAN_CONTROLS,
    CONTROL_NAMES,
    CameraSettings,
    ControlInfo,
    check_settings,
)
from hal.uri import CameraUri, open_camera, parse_uri, register_scheme, schemes

register_scheme(
    "nao",
    "hal.nao_camera:open_nao_camera",
    "NAO head cameras over V4L2 + I2C camera select, e.g. nao:///dev/video0?camera=lower",
)
register_scheme("uvc", "hal.uvc:open_uvc_camera", "any V4L2 webcam, e.g. uvc:///dev/video0")
register_scheme(
    "file",
    "hal.replay:open_replay",
    "replay of an MCAP recording or of raw YUYV frame dumps, e.g. file://run.mcap, "
    "file://logs/*.NBFRM, file://frame.yuv?size=320x240",
)

__all__ = [
    "BOOLEAN_CONTROLS",
    "CONTROL_NAMES",
    "Camera",
    "CameraClosedError",
    "CameraInfo",
    "CameraPose",
    "CameraSelectError",
    "CameraSettings",
    "CameraUri",
    "CameraUriError",
    "CaptureTimeoutError",
    "ControlError",
    "ControlInfo",
    "DeviceError",
    "DeviceGoneError",
    "EndOfRecording",
    "Frame",
    "FrameFileError",
    "HalError",
    "HeadJoints",
    "Intrinsics",
    "RecordingError",
    "check_settings",
    "open_camera",
    "parse_uri",
    "register_scheme",
    "schemes",
]
