"""Camera control service: self-calibration of exposure, gain and white balance.

``camera_ctl.stats`` measures each frame (the thesis's Mean Sample Value, an interpolated MSV
and its sensitivity, the white reference's U and V); ``camera_ctl.pi`` is the thesis's PI
controller; ``camera_ctl.algorithm`` is the shape of a control algorithm (libcamera's
configure / process / prepare) and the step that runs them; ``camera_ctl.exposure`` and
``camera_ctl.white_balance`` are the two algorithms; ``camera_ctl.plant`` is the camera as the
loops see it (delays, tone curve, black level, control responses), ``camera_ctl.identify``
measures it from the camera's own frames, ``camera_ctl.design`` designs the gains for it with
python-control; ``camera_ctl.calibrate`` runs the loops
once, ``camera_ctl.continuous`` on every frame with hysteresis, and ``camera_ctl.service`` serves
the daemon's control socket; ``camctl`` is the command. Errors derive from
``CameraControlError`` (``camera_ctl.errors``).
"""

from camera_ctl.algorithm import Algorithm, FrameContext, Session, run_step
from camera_ctl.calibrate import CalibrationResult, calibrate
from camera_ctl.errors import CalibrationError, CameraControlError, ServiceError
from camera_ctl.pi import PI
from camera_ctl.plant import Plant, load_plant, save_plant
from camera_ctl.stats import FrameStatistics, luma_histogram, mean_sample_value, measure
from camera_ctl.tuning import Tuning, load_tuning

__all__ = [
    "PI",
    "Algorithm",
    "CalibrationError",
    "CalibrationResult",
    "CameraControlError",
    "FrameContext",
    "FrameStatistics",
    "Plant",
    "ServiceError",
    "Session",
    "Tuning",
    "calibrate",
    "load_plant",
    "load_tuning",
    "luma_histogram",
    "mean_sample_value",
    "measure",
    "run_step",
    "save_plant",
]
