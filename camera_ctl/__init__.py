"""Camera control service: self-calibration of exposure, gain and white balance.

``camera_ctl.stats`` measures each frame (the thesis's Mean Sample Value, an interpolated MSV
and its sensitivity, the white reference's U and V); ``camera_ctl.pi`` is the thesis's PI
controller; ``camera_ctl.design`` identifies the plant in a trace and designs the gains with
python-control; ``camera_ctl.calibrate`` runs the loops; ``camctl`` is the command.
"""

from camera_ctl.calibrate import CalibrationError, CalibrationResult, calibrate
from camera_ctl.pi import PI
from camera_ctl.stats import FrameStatistics, luma_histogram, mean_sample_value, measure
from camera_ctl.tuning import Tuning, load_tuning

__all__ = [
    "PI",
    "CalibrationError",
    "CalibrationResult",
    "FrameStatistics",
    "Tuning",
    "calibrate",
    "load_tuning",
    "luma_histogram",
    "mean_sample_value",
    "measure",
]
