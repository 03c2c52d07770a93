"""The exposure/gain loop (thesis section 4.4), in libcamera's algorithm shape.

``ExposureControl`` drives the thesis's target MSV 2.5 +/- 0.2 with a PI controller on the log
of the total exposure (exposure time times analogue gain). Three changes from the thesis make it
fast from any start and keep it stable:

* it controls, and tests the 2.5 +/- 0.2 band on, the *interpolated* MSV
  (``camera_ctl.stats.soft_msv``), which equals the 5-region MSV whenever the pixels sit at
  region centres but moves smoothly with exposure. The 5-region MSV of a carpet-dominated view
  does not: on the simulator's calibration view it jumps from 2.21 to 3.18 within a factor of
  two of exposure, so its [2.3, 2.7] band is about 0.02 wide in log exposure, narrower than
  one gain step. No loop can be held in that band; the trace still records the 5-region MSV;
* its gain is scheduled by the sensitivity that the frame's own histogram predicts, so the PI
  designed for the normalised plant (``camera_ctl.design``) holds over the whole range;
* it is a Smith predictor: each frame says which settings it was exposed with, so the
  controller adds to the measured MSV the modelled effect of the writes the frame does not show
  yet, and a two-frame control delay costs little more than one.

Its output splits into exposure and gain in the configured order (the thesis: gain first,
exposure when gain saturates); the split follows the controller's total, so the hand-over is
bumpless.
"""

from __future__ import annotations

import math

import hal
from camera_ctl.algorithm import FrameContext, Session
from camera_ctl.pi import PI
from camera_ctl.stats import FrameStatistics
from camera_ctl.tuning import analogue_gain, log_total_exposure


class ExposureControl:
    """The exposure/gain loop (see the module docstring)."""

    def configure(self, session: Session) -> None:
        """Limits from the camera's ranges, the start from ``session.start``."""
        infos, settings, reference_exposure = (
            session.infos,
            session.start,
            session.reference_exposure,
        )
        t = session.tuning.exposure
        self.tuning = t
        self.exposure_range = (max(infos["exposure"].minimum, 1), infos["exposure"].maximum)
        self.gain_range = (infos["gain"].minimum, infos["gain"].maximum)
        self._full_exposure, self._full_gain = self.exposure_range, self.gain_range
        self.reference_exposure = min(
            max(reference_exposure, self.exposure_range[0]), self.exposure_range[1]
        )
        self.pi = PI(t.kp, t.ki, 0.0, 0.0)
        self.log_exposure = log_total_exposure(
            settings.exposure or 0, settings.gain or 0, t.gain_offset
        )
        self._set_limits()

    def _set_limits(self) -> None:
        """The PI's output range: log total exposure from both controls' ranges."""
        offset = self.tuning.gain_offset
        self.pi.minimum = log_total_exposure(self.exposure_range[0], self.gain_range[0], offset)
        self.pi.maximum = log_total_exposure(self.exposure_range[1], self.gain_range[1], offset)
        self.log_exposure = self.pi.clamp(self.log_exposure)

    def hold(self, control: str, value: int | None) -> None:
        """Keep ``control`` ("exposure" or "gain") at ``value`` (a manual override) while the
        loop moves the other one; ``None`` hands it back to the loop."""
        ranges = {"exposure": self._full_exposure, "gain": self._full_gain}
        if value is None:
            chosen = ranges[control]
        else:
            lo = max(ranges[control][0], 1) if control == "exposure" else ranges[control][0]
            chosen = (min(max(value, lo), ranges[control][1]),) * 2
        if control == "exposure":
            self.exposure_range = chosen
        else:
            self.gain_range = chosen
        self._set_limits()

    def _factor(self, gain: float) -> float:
        return analogue_gain(gain, self.tuning.gain_offset)

    @property
    def at_maximum(self) -> bool:
        return self.log_exposure >= self.pi.maximum - 1e-9

    def in_band(self, stats: FrameStatistics) -> bool:
        return abs(stats.soft_msv - self.tuning.target) <= self.tuning.band

    def log_exposure_of(self, settings: hal.CameraSettings) -> float:
        return log_total_exposure(
            settings.exposure or 0, settings.gain or 0, self.tuning.gain_offset
        )

    def process(self, frame: FrameContext) -> None:
        """Move the log total exposure toward the target; record the MSV's error."""
        t = self.tuning
        stats, exposed_with = frame.stats, frame.exposed_with
        frame.msv_error = stats.soft_msv - t.target
        if self.in_band(stats):
            self.pi.reset()  # hold still while in band: no writes, no drift
            return
        # Smith predictor: add what the writes this frame does not show yet will do.
        pending = self.log_exposure - self.log_exposure_of(exposed_with)
        predicted = stats.soft_msv + stats.sensitivity * pending
        error = (t.target - predicted) / max(stats.sensitivity, t.min_sensitivity)
        target = self.pi.compensate(self.log_exposure, error)
        step = min(max(target - self.log_exposure, -t.max_step), t.max_step)
        self.log_exposure += step

    def prepare(self, frame: FrameContext) -> None:
        frame.writes.update(self.controls())

    def controls(self) -> dict[str, int]:
        """The exposure and gain the loop's total stands for, split in the configured order."""
        total = math.exp(self.log_exposure)
        lo_f, hi_f = self._factor(self.gain_range[0]), self._factor(self.gain_range[1])
        if self.tuning.priority == "gain":
            factor = min(max(total / self.reference_exposure, lo_f), hi_f)
            exposure = min(max(total / factor, self.exposure_range[0]), self.exposure_range[1])
        else:
            exposure = min(max(total / lo_f, self.exposure_range[0]), self.exposure_range[1])
        exposure = round(exposure)
        factor = min(max(total / exposure, lo_f), hi_f)
        gain = round(factor * self.tuning.gain_offset - self.tuning.gain_offset)
        gain = min(max(gain, self.gain_range[0]), self.gain_range[1])
        return {"exposure": int(exposure), "gain": int(gain)}
