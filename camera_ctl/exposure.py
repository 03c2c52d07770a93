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
* it is a Smith predictor that keeps its own history of writes (``WriteHistory``): with the
  delays of the camera's model it knows which of its writes a frame does not show yet, and adds
  their modelled effect to the measured MSV, so a two-frame control delay costs little more
  than one, on any camera (none has to say which settings exposed a frame);
* it works in the camera model's terms (``camera_ctl.plant``): the sensitivity is predicted
  with the black level removed, and the total exposure is exposure code times the measured
  analogue gain of the gain code;
* the band is the calibration's and the daemon's stopping rule, not the controller's: the PI
  runs on every frame it is given, as designed, also while a transient passes through the band
  (a PI reset each time it comes back in band is another, more overshooting loop).

Its output splits into exposure and gain in the configured order (the thesis: gain first,
exposure when gain saturates); the split follows the controller's total, so the hand-over is
bumpless. Under a flickering light (the camera model's ``flicker_hz``, on the camera the model
was identified on; or the tuning's ``mains_hz``) the exposure is then moved to the nearest
whole number of the light's periods the gain can make up for (``flicker_free``): each row then
integrates whole periods, and neither bands nor a frame-to-frame beat of the mean are left. A
light too bright for one period at the lowest gain keeps its shorter exposure, and its flicker
(as libcamera's AGC does).
"""

from __future__ import annotations

import math

import numpy as np

from camera_ctl.algorithm import FrameContext, Session, WriteHistory
from camera_ctl.pi import PI
from camera_ctl.plant import period_codes
from camera_ctl.stats import FrameStatistics

#: Smallest change of log exposure between frames whose answer corrects the model (about 20 %).
ANSWER_MIN_STEP = 0.2
#: Below this share of the predicted MSV change, the picture is taken not to answer.
DEAD_ANSWER = 0.3
MIN_SHARE = 0.1
#: Steps whose predicted MSV change is at least this are compared with what the picture did...
MIN_PREDICTED_ANSWER = 0.1
#: ...between frames whose soft MSV both lie in this range...
ANSWER_MSV = (1.5, 4.0)
#: ...and one outside the model's mismatch range widened by this factor says the tuning's model
#: is not this camera's (``ExposureControl.disagreement``).
MODEL_DISAGREES = 1.5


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
        self.plant = plant = session.tuning.plant
        self.exposure_range = (max(infos["exposure"].minimum, 1), infos["exposure"].maximum)
        self.gain_range = (infos["gain"].minimum, infos["gain"].maximum)
        self._full_exposure, self._full_gain = self.exposure_range, self.gain_range
        # The analogue gain of every code of the full range, for picking the code of a gain.
        self._gain_factors = np.array(
            [plant.gain_factor(float(c)) for c in range(self.gain_range[0], self.gain_range[1] + 1)]
        )
        self.reference_exposure = min(
            max(reference_exposure, self.exposure_range[0]), self.exposure_range[1]
        )
        self.pi = PI(t.kp, t.ki, 0.0, 0.0)
        start = {"exposure": settings.exposure or 0, "gain": settings.gain or 0}
        self.history = WriteHistory(
            start, {"exposure": plant.exposure_delay, "gain": plant.gain_delay}
        )
        self.log_exposure = self.plant.log_total_exposure(start["exposure"], start["gain"])
        # The model's flicker and exposure unit are that camera's: kept to only on it.
        identified = session.tuning.identified_on
        self._own_model = identified is not None and identified == session.camera
        self._last_seen: tuple[float, float, float] | None = None
        self._share = 1.0
        #: Measured over predicted MSV change of each exposure step big enough to tell.
        self.answers: list[float] = []
        self._side, self.swings = 0, 0  # hunting (``_damp_hunting``)
        self._set_limits()

    def _set_limits(self) -> None:
        """The PI's output range: log total exposure from both controls' ranges."""
        self.pi.minimum = self.plant.log_total_exposure(self.exposure_range[0], self.gain_range[0])
        self.pi.maximum = self.plant.log_total_exposure(self.exposure_range[1], self.gain_range[1])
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

    @property
    def at_maximum(self) -> bool:
        return self.log_exposure >= self.pi.maximum - 1e-9

    def in_band(self, stats: FrameStatistics) -> bool:
        return abs(stats.soft_msv - self.tuning.target) <= self.tuning.band

    def seen_log_exposure(self, sequence: int) -> float:
        """The log total exposure that exposed frame ``sequence``, from the write history."""
        h = self.history
        return self.plant.log_total_exposure(
            h.in_effect("exposure", sequence), h.in_effect("gain", sequence)
        )

    def process(self, frame: FrameContext) -> None:
        """Move the log total exposure toward the target; record the MSV's error."""
        t = self.tuning
        stats = frame.stats
        frame.msv_error = stats.soft_msv - t.target
        self._damp_hunting(frame.msv_error)
        h = self.history
        seen = self.seen_log_exposure(frame.sequence)
        sensitivity = stats.sensitivity * self._answer(stats, seen)
        # Smith predictor: add what the writes this frame does not show yet will do.
        written = self.plant.log_total_exposure(h.last("exposure"), h.last("gain"))
        predicted = stats.soft_msv + sensitivity * (written - seen)
        error = (t.target - predicted) / max(sensitivity, t.min_sensitivity)
        target = self.pi.compensate(self.log_exposure, error)
        step = min(max(target - self.log_exposure, -t.max_step), t.max_step)
        self.log_exposure += step

    def _damp_hunting(self, error: float) -> None:
        """Cut the PI's gains when the MSV keeps swinging across its target.

        The design holds for the model's delay. A camera that shows a write later (three frames
        where the packaged model says one: the simulator's ``late`` module) makes the loop
        swing across the target in a slow limit cycle, the Smith predictor expecting answers
        that have not come yet. A swing (more than half the band on one side, then as far on
        the other) after the first scales both gains by ``hunt_damping``, down to
        ``hunt_floor`` of the design: slower, but it settles. A loop that converges as designed
        crosses once at most and is never touched.
        """
        t = self.tuning
        side = 0 if abs(error) <= 0.5 * t.band else (1 if error > 0 else -1)
        if side == 0:
            return
        if self._side and side != self._side:
            self.swings += 1
            self.pi.kp, self.pi.ki = t.kp * self.damping, t.ki * self.damping
        self._side = side

    @property
    def damping(self) -> float:
        """The share of the designed PI gains in use: ``hunt_damping`` for each swing after
        the first, at least ``hunt_floor`` (``_damp_hunting``)."""
        t = self.tuning
        return max(t.hunt_damping ** max(self.swings - 1, 0), t.hunt_floor)

    def _answer(self, stats: FrameStatistics, seen: float) -> float:
        """The share of the predicted sensitivity to use: 1, unless the picture has stopped
        answering the exposure.

        The sensitivity comes from the model's tone curve. On a camera unlike the model (a
        black level it does not know lifts the picture's floor, and there the MSV answers a
        tenth of the prediction) the loop would creep up from dark in small steps. So when the
        last exposure change of more than ``ANSWER_MIN_STEP`` in log exposure moved a dark
        picture (MSV more than two bands below its target) by less than ``DEAD_ANSWER`` of the
        prediction, the measured share is used (at least ``MIN_SHARE``) until the picture
        answers again. A moderate mismatch is left to the design's robustness: a share
        estimated through an unknown delay only adds noise (measured: used everywhere, it made
        the NAO camera's loop limit-cycle).
        """
        last = self._last_seen
        self._last_seen = (seen, stats.soft_msv, stats.sensitivity)
        if last is None or abs(seen - last[0]) < ANSWER_MIN_STEP:
            return self._share
        predicted = 0.5 * (stats.sensitivity + last[2]) * (seen - last[0])
        measured = (stats.soft_msv - last[1]) / predicted if abs(predicted) > 1e-3 else 1.0
        # (neither frame near black or white, where the picture cannot answer as predicted)
        unclipped = all(ANSWER_MSV[0] <= m <= ANSWER_MSV[1] for m in (stats.soft_msv, last[1]))
        if abs(predicted) >= MIN_PREDICTED_ANSWER and unclipped:
            self.answers.append(measured)
        dark = stats.soft_msv < self.tuning.target - 2.0 * self.tuning.band
        self._share = max(measured, MIN_SHARE) if dark and measured < DEAD_ANSWER else 1.0
        return self._share

    @property
    def disagreement(self) -> float | None:
        """The median, over the steps so far (two at least), of the measured over predicted
        MSV change, when it lies outside what the model allows (``Plant.mismatch`` widened by
        ``MODEL_DISAGREES``); None otherwise. The median: a step during which the white balance
        moved too (it changes the luma) can answer anything, even backwards."""
        if len(self.answers) < 2:
            return None
        answer = float(np.median(self.answers))
        low, high = self.plant.mismatch
        if low / MODEL_DISAGREES <= answer <= high * MODEL_DISAGREES:
            return None
        return answer

    def prepare(self, frame: FrameContext) -> None:
        controls = self.controls()
        self.history.write(frame.sequence, controls)
        frame.writes.update(controls)

    def controls(self) -> dict[str, int]:
        """The exposure and gain the loop's total stands for, split in the configured order."""
        total = math.exp(self.log_exposure)
        lo, hi = self.gain_range
        first = self._full_gain[0]
        usable = self._gain_factors[lo - first : hi - first + 1]
        lo_f, hi_f = float(usable[0]), float(usable[-1])
        if self.tuning.priority == "gain":
            factor = min(max(total / self.reference_exposure, lo_f), hi_f)
            exposure = min(max(total / factor, self.exposure_range[0]), self.exposure_range[1])
        else:
            exposure = min(max(total / lo_f, self.exposure_range[0]), self.exposure_range[1])
        # (No slack at the lowest gain for a light just too bright for one period: the loop,
        # asking for a little less than the period gives, hopped between the two, which
        # rippled more than the flicker.)
        exposure = round(
            flicker_free(exposure, total, self._period, self.exposure_range, lo_f, hi_f)
        )
        factor = total / exposure
        gain = lo + int(np.argmin(np.abs(usable - factor)))
        return {"exposure": int(exposure), "gain": int(gain)}

    @property
    def _period(self) -> float:
        """Exposure codes per period of the light to keep to (0: none)."""
        t, plant = self.tuning, self.plant
        if t.mains_hz:  # named for this hall: counted in the model's exposure codes
            return period_codes(2.0 * t.mains_hz, plant.exposure_unit_s)
        if not self._own_model or plant.flicker_depth < t.flicker_min_depth:
            return 0.0
        return plant.flicker_period_codes


def flicker_free(
    exposure: float,
    total: float,
    period: float,
    exposure_range: tuple[int, int],
    gain_low: float,
    gain_high: float,
) -> float:
    """The exposure code nearest ``exposure`` (in ratio) that is a whole number of ``period``
    codes and leaves the gain that makes up the ``total`` (exposure code times analogue gain)
    within ``gain_low..gain_high``; ``exposure`` itself when ``period`` is 0 or no whole
    number fits (too bright for one period at the lowest gain, or the range holds none).

    Parameters
    ----------
    exposure : float
        The exposure code the loop's priority chose.
    total : float
        The total exposure it stands for, in exposure codes at unit gain.
    period : float
        Exposure codes per period of the light.
    exposure_range : tuple of int
        The codes allowed.
    gain_low, gain_high : float
        The analogue gains allowed.
    """
    if period <= 0.0:
        return exposure
    lo, hi = exposure_range
    # Whole periods whose code is allowed and whose gain the range holds: total / gain_high <=
    # k * period <= total / gain_low.
    k_min = max(math.ceil(max(lo, total / gain_high) / period - 1e-9), 1)
    k_max = math.floor(min(hi, total / gain_low) / period + 1e-9)
    if k_max < k_min:
        return exposure
    k = min(max(exposure / period, k_min), k_max)
    below, above = max(math.floor(k), k_min), min(math.ceil(k), k_max)
    return float(
        (below if exposure * exposure <= below * above * period * period else above) * period
    )
