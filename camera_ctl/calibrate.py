"""One-shot self-calibration of exposure, gain and white balance (thesis section 4.4).

Two small algorithms, each in libcamera's shape: ``configure`` (limits and start values from
the camera), ``process`` (this frame's statistics in), ``prepare`` (the next control values
out).

``ExposureControl`` drives the thesis's target MSV 2.5 +/- 0.2 with a PI controller on the log
of the total exposure (exposure time times analogue gain). Two changes from the thesis make it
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

``WhiteBalanceControl`` drives the white reference's mean U and V to 127 (within [125, 129])
with one PI each on the log of the blue and red channel gains, once the exposure is near its
target and the reference is a bright, even, unclipped patch. Its error is the gain change the
tone curve says each channel needs (``gain_errors``), so the loop is as fast far from neutral
as near it.

``calibrate`` runs both on a camera until both hold for ``hold`` frames, and fails explicitly
(``CalibrationError``) when the scene is too dark at maximum exposure and gain, when no white
object is in the reference rectangle, or when it does not converge.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import hal
from camera_ctl.pi import PI
from camera_ctl.stats import FrameStatistics, measure
from camera_ctl.tuning import Tuning
from vision.config import Config


class CalibrationError(hal.HalError):
    """Calibration could not finish; the message says why and what to do."""


MANUAL = {"auto_exposure": False, "auto_gain": False, "auto_white_balance": False}


class ExposureControl:
    """The exposure/gain loop (see the module docstring)."""

    def configure(
        self,
        infos: dict[str, hal.ControlInfo],
        tuning: Tuning,
        settings: hal.CameraSettings,
        reference_exposure: int,
    ) -> None:
        """``reference_exposure``: what the exposure stays at while gain does the work, when
        gain goes first (the configuration's exposure)."""
        t = tuning.exposure
        self.tuning = t
        self.exposure_range = (max(infos["exposure"].minimum, 1), infos["exposure"].maximum)
        self.gain_range = (infos["gain"].minimum, infos["gain"].maximum)
        self._full_exposure, self._full_gain = self.exposure_range, self.gain_range
        self.reference_exposure = min(
            max(reference_exposure, self.exposure_range[0]), self.exposure_range[1]
        )
        self.pi = PI(t.kp, t.ki, 0.0, 0.0)
        start = max(settings.exposure or 0, 1) * self._factor(settings.gain or 0)
        self.log_exposure = math.log(start)
        self._set_limits()

    def _set_limits(self) -> None:
        """The PI's output range: log total exposure from both controls' ranges."""
        self.pi.minimum = math.log(self.exposure_range[0] * self._factor(self.gain_range[0]))
        self.pi.maximum = math.log(self.exposure_range[1] * self._factor(self.gain_range[1]))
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
        return (gain + self.tuning.gain_offset) / self.tuning.gain_offset

    @property
    def at_maximum(self) -> bool:
        return self.log_exposure >= self.pi.maximum - 1e-9

    def in_band(self, stats: FrameStatistics) -> bool:
        return abs(stats.soft_msv - self.tuning.target) <= self.tuning.band

    def log_exposure_of(self, settings: hal.CameraSettings) -> float:
        return math.log(max(settings.exposure, 1) * self._factor(settings.gain))

    def process(self, stats: FrameStatistics, exposed_with: hal.CameraSettings) -> None:
        """``exposed_with``: the settings the measured frame was exposed with."""
        t = self.tuning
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

    def prepare(self) -> dict[str, int]:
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


class WhiteBalanceControl:
    """The red/blue chroma loop (see the module docstring)."""

    def configure(
        self, infos: dict[str, hal.ControlInfo], tuning: Tuning, settings: hal.CameraSettings
    ) -> None:
        t = tuning.white_balance
        self.tuning = t
        self.plant = tuning.plant
        self.ranges = {
            name: (max(infos[name].minimum, 1), infos[name].maximum)
            for name in ("red_balance", "blue_balance")
        }
        self.pis = {
            name: PI(t.kp, t.ki, math.log(lo), math.log(hi))
            for name, (lo, hi) in self.ranges.items()
        }
        self.log_gain = {
            name: self.pis[name].clamp(math.log(max(getattr(settings, name) or 1, 1)))
            for name in self.ranges
        }

    def reference_valid(self, stats: FrameStatistics) -> bool:
        t = self.tuning
        return (
            stats.white_y is not None
            and t.min_white_y <= stats.white_y <= t.max_white_y
            and stats.white_y_std <= t.max_white_std
        )

    def in_band(self, stats: FrameStatistics) -> bool:
        t = self.tuning
        return (
            stats.u is not None
            and abs(stats.u - t.target) <= t.band
            and abs(stats.v - t.target) <= t.band
        )

    def process(
        self, stats: FrameStatistics, exposure_near: bool, exposed_with: hal.CameraSettings
    ) -> None:
        """``exposed_with``: the settings the measured frame was exposed with."""
        if not (exposure_near and self.reference_valid(stats)) or self.in_band(stats):
            for pi in self.pis.values():
                pi.reset()
            return
        errors = self.gain_errors(stats)
        for name, needed in errors.items():
            current = self.log_gain[name]
            # Smith predictor, as for the exposure: the writes not yet seen are on their way.
            pending = current - math.log(max(getattr(exposed_with, name), 1))
            target = self.pis[name].compensate(current, needed - pending)
            step = min(max(target - current, -self.tuning.max_step), self.tuning.max_step)
            self.log_gain[name] = current + step

    def gain_errors(self, stats: FrameStatistics) -> dict[str, float]:
        """How far, in ln gain, each channel is from making the white reference neutral.

        The reference's mean Y, U, V give its gamma-encoded R', G', B' (the thesis's YUV->RGB);
        under the tone curve ``R' ~ (gain * R) ** (1 / gamma)`` the red gain must change by
        ``gamma * ln(G' / R')`` (blue likewise). In these units the loop's plant gain is about
        1 however far from neutral the reference starts, where a fixed U/V-per-gain slope
        badly underestimates a strongly tinted white.
        """
        y, u, v = stats.white_y, stats.u - 128.0, stats.v - 128.0
        r = min(max(y + 1.403 * v, 1.0), 254.0)
        g = min(max(y - 0.344 * u - 0.714 * v, 1.0), 254.0)
        b = min(max(y + 1.773 * u, 1.0), 254.0)
        gamma = self.plant.gamma
        return {"red_balance": gamma * math.log(g / r), "blue_balance": gamma * math.log(g / b)}

    def hold(self, control: str, value: int | None) -> None:
        """Keep ``control`` ("red_balance" or "blue_balance") at ``value`` (a manual override);
        ``None`` hands it back to the loop."""
        lo, hi = self.ranges[control]
        pi = self.pis[control]
        if value is None:
            pi.minimum, pi.maximum = math.log(lo), math.log(hi)
        else:
            pi.minimum = pi.maximum = math.log(min(max(value, lo), hi))
        self.log_gain[control] = pi.clamp(self.log_gain[control])

    @property
    def at_limit(self) -> bool:
        """A channel gain the loop moves is pinned at its range's end: the reference cannot be
        balanced (a channel held by an override does not count)."""
        return any(
            pi.minimum < pi.maximum
            and not (pi.minimum + 1e-9 < self.log_gain[name] < pi.maximum - 1e-9)
            for name, pi in self.pis.items()
        )

    def prepare(self) -> dict[str, int]:
        return {
            name: int(min(max(round(math.exp(x)), self.ranges[name][0]), self.ranges[name][1]))
            for name, x in self.log_gain.items()
        }


@dataclass
class CalibrationResult:
    """The outcome of a calibration.

    Attributes
    ----------
    settings : hal.CameraSettings
        The calibrated controls (auto modes off).
    frames : int
        Frames captured.
    converged_at : int
        Index of the first frame of the final run of in-band frames.
    trace : list of dict
        One record per frame (see ``calibrate``).
    """

    settings: hal.CameraSettings
    frames: int
    converged_at: int
    trace: list[dict[str, Any]] = field(default_factory=list)


def calibrate(
    camera: hal.Camera,
    config: Config,
    tuning: Tuning,
    *,
    hold: int = 5,
    max_frames: int = 60,
    start: hal.CameraSettings | None = None,
    on_frame: Callable[[dict[str, Any]], None] | None = None,
) -> CalibrationResult:
    """Calibrate ``camera``: auto modes off, the config's settings (or ``start``), then both
    loops until they hold in band for ``hold`` frames.

    Each trace record holds the frame's sequence, the settings it was exposed with, its
    statistics, and the controls written after it.

    Raises
    ------
    CalibrationError
        Too dark at maximum exposure and gain, no white reference visible, or no
        convergence within ``max_frames``.
    """
    infos = camera.control_info()
    missing = [n for n in ("exposure", "gain") if n not in infos]
    if missing:
        raise CalibrationError(
            f"{camera.info.uri} has no {' or '.join(missing)} control: leave it in auto mode"
        )
    # A camera without red/blue balance (most webcams) keeps its own white balance: the thesis
    # ran the Bioloid's webcam in auto mode. Only the exposure loop runs then.
    balance = "red_balance" in infos and "blue_balance" in infos
    manual = {k: v for k, v in MANUAL.items() if k in infos}
    if not balance and "auto_white_balance" in infos:
        manual["auto_white_balance"] = True
    wanted = (start or config.camera).as_dict()
    first = hal.CameraSettings(**{k: v for k, v in wanted.items() if k in infos}).replace(**manual)
    camera.apply(first)
    exposure, white = ExposureControl(), WhiteBalanceControl()
    exposure.configure(
        infos,
        tuning,
        first.merged_over(camera.settings),
        config.camera.exposure or infos["exposure"].default,
    )
    rect = config.white_reference if balance else None
    if balance:
        white.configure(infos, tuning, first.merged_over(camera.settings))
    rect_tuple = None if rect is None else (rect.x, rect.y, rect.width, rect.height)
    trace: list[dict[str, Any]] = []
    run_start, dark_frames, no_white_frames = None, 0, 0
    for count in range(1, max_frames + 1):
        frame = camera.capture()
        stats = measure(frame.yuyv, rect_tuple, gamma=tuning.plant.gamma)
        in_band = exposure.in_band(stats) and (rect is None or white.in_band(stats))
        run_start = (run_start if run_start is not None else frame.sequence) if in_band else None
        near = abs(stats.soft_msv - tuning.exposure.target) <= tuning.white_balance.start_within
        exposure.process(stats, frame.settings)
        if rect is not None:
            white.process(stats, near, frame.settings)
        writes = {**exposure.prepare(), **(white.prepare() if rect is not None else {})}
        record = {
            "sequence": frame.sequence,
            "settings": frame.settings.as_dict(),
            "msv": stats.msv,
            "soft_msv": stats.soft_msv,
            "sensitivity": stats.sensitivity,
            "mean_y": stats.mean_y,
            "u": stats.u,
            "v": stats.v,
            "white_y": stats.white_y,
            "written": writes,
        }
        trace.append(record)
        if on_frame is not None:
            on_frame(record)
        if run_start is not None and frame.sequence - run_start + 1 >= hold:
            return CalibrationResult(frame.settings, count, run_start - trace[0]["sequence"], trace)
        dark_frames = (
            dark_frames + 1
            if exposure.at_maximum
            and (stats.soft_msv < tuning.exposure.target - tuning.exposure.band)
            else 0
        )
        if dark_frames >= 3:
            raise CalibrationError(
                f"the scene is too dark: MSV {stats.soft_msv:.2f} at maximum exposure and gain; "
                "add light or widen the exposure range"
            )
        # No white there: the patch is dark, uneven or clipped once the exposure is right, or
        # its colour cannot be balanced to neutral (a green carpet pins a channel gain).
        unusable = (
            rect is not None
            and exposure.in_band(stats)
            and (not white.reference_valid(stats) or (white.at_limit and not white.in_band(stats)))
        )
        no_white_frames = no_white_frames + 1 if unusable else 0
        if no_white_frames >= 5:
            raise CalibrationError(
                f"no white reference visible in the rectangle x={rect.x} y={rect.y} "
                f"width={rect.width} height={rect.height} (mean luma {stats.white_y:.0f}, "
                f"spread {stats.white_y_std:.0f}, U {stats.u:.0f}, V {stats.v:.0f}); hold a "
                "white card there and run again"
            )
        camera.apply(writes)
    last = trace[-1]
    raise CalibrationError(
        f"no convergence within {max_frames} frames (last MSV "
        f"{last['soft_msv']:.2f}, U {last['u']}, V {last['v']}); record "
        "a trace with --trace and retune with camctl tune"
    )
