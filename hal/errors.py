"""The HAL's exceptions: one hierarchy, so callers can catch ``HalError`` and report one line."""

from common.errors import Error


class HalError(Error):
    """Base of every error the hardware abstraction layer raises."""


class CameraUriError(HalError, ValueError):
    """A camera URI is malformed, names an unknown scheme or carries unknown parameters."""


class ControlError(HalError, ValueError):
    """A camera control is unknown to the device, or a value is outside its range."""


class CaptureTimeoutError(HalError, TimeoutError):
    """No frame arrived within the capture timeout."""


class CameraClosedError(HalError):
    """The camera was used after it was closed."""


class CameraSelectError(HalError, ValueError):
    """``select`` named a camera the device does not have."""


class DeviceError(HalError, OSError):
    """A device refused an operation or failed during one (the message names the call and
    the errno); also a device that lacks what the backend needs (capture, streaming, YUYV)."""


class DeviceGoneError(DeviceError):
    """The device disappeared (ENODEV): unplugged, or its driver unloaded. Close the camera
    and open it again once the device is back."""


class RecordingError(HalError, ValueError):
    """A recording cannot be written or read: not MCAP, no frames channel, a bad schema."""


class FrameFileError(HalError, ValueError):
    """A raw frame dump (NBFRM, ``.yuv``, ``.raw``) cannot be read: missing, short, of an
    unknown size, or a pattern that matches no frame."""


class EndOfRecording(HalError, EOFError):
    """A replayed recording has no more frames."""
