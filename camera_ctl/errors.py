"""The camera control service's errors: one root, so a caller catches them as one family.

They are not ``hal`` errors: the camera worked, the control did not (too dark, no white
reference, no convergence, no daemon listening). A command turns them into one line.
"""

from common.errors import Error


class CameraControlError(Error):
    """Root of the camera control service's errors; the message says why and what to do."""


class CalibrationError(CameraControlError):
    """Calibration could not finish; the message says why and what to do."""


class ServiceError(CameraControlError):
    """The calibration daemon's control socket: none listening, one already there, a bad path."""


class ModelFileError(CameraControlError, ValueError):
    """A camera model (``camctl identify``) or tuning file (``camctl tune``) is unreadable,
    malformed or out of bounds; the message names the file, the field and the fix."""


class UsageError(CameraControlError, ValueError):
    """A command's argument is malformed (``camctl set`` without ``CONTROL=VALUE``)."""
