"""The red/blue chroma loop (thesis section 4.4), in libcamera's algorithm shape.

``WhiteBalanceControl`` drives the white reference's mean U and V to 127 (within [125, 129])
with one PI each on the log of the blue and red channel gains, once the exposure is near its
target (the exposure loop's ``msv_error`` in the frame context, within ``start_within``) and
the reference is a bright, even, unclipped patch. Its error is the gain change the camera model
says each channel needs (``gain_errors``: ratios of linear light, the black level removed), so
the loop is as fast far from neutral as near it. The channel gain of a code is the model's
(``code + offset``), and, as the exposure loop, it keeps its own history of writes for its
predictor and runs as designed while in band; only its gating (exposure not near, no valid
reference) restarts it from rest.
"""

from __future__ import annotations

import math

from camera_ctl.algorithm import FrameContext, Session, WriteHistory
from camera_ctl.pi import PI
from camera_ctl.stats import FrameStatistics
from camera_ctl.tuning import WhiteBalanceTuning
from vision.colorspace import rgb_of_yuv


class _WhiteReference:
    """What both white-balance loops judge the white reference by (``tuning.white_balance``)."""

    tuning: WhiteBalanceTuning

    def reference_valid(self, stats: FrameStatistics) -> bool:
        t = self.tuning
        return (
            stats.white_y is not None
            and stats.white_y_std is not None
            and t.min_white_y <= stats.white_y <= t.max_white_y
            and stats.white_y_std <= t.max_white_std
        )

    def in_band(self, stats: FrameStatistics) -> bool:
        return self.within(stats, self.tuning.band)

    def within(self, stats: FrameStatistics, width: float) -> bool:
        """The white reference's U and V each within ``width`` of neutral (the daemon's wider
        band, to leave convergence, asks this too)."""
        t = self.tuning
        return (
            stats.u is not None
            and stats.v is not None
            and abs(stats.u - t.target) <= width
            and abs(stats.v - t.target) <= width
        )

    def exposure_near(self, frame: FrameContext) -> bool:
        """The exposure loop is close enough to its target for the white to be judged."""
        return frame.msv_error is not None and abs(frame.msv_error) <= self.tuning.start_within


class WhiteBalanceControl(_WhiteReference):
    """The red/blue chroma loop (see the module docstring)."""

    def configure(self, session: Session) -> None:
        """Ranges from the camera's red/blue controls, the start from ``session.start``."""
        infos, settings = session.infos, session.start
        t = session.tuning.white_balance
        self.tuning = t
        # The loop works in ln(code + offset): codes whose channel gain is under one code's
        # worth are left out (on a camera whose gain is proportional to the code, code 0 is no
        # light at all, and the loop could never climb out of it by ratios).
        self.plant = session.tuning.plant
        self.ranges = {
            name: (
                max(infos[name].minimum, math.ceil(1.0 - self.plant.balance_offset(name))),
                infos[name].maximum,
            )
            for name in ("red_balance", "blue_balance")
        }
        plant = self.plant
        self.pis = {
            name: PI(t.kp, t.ki, plant.log_balance(name, lo), plant.log_balance(name, hi))
            for name, (lo, hi) in self.ranges.items()
        }
        start = {name: getattr(settings, name) or lo for name, (lo, _) in self.ranges.items()}
        self.history = WriteHistory(start, dict.fromkeys(self.ranges, plant.balance_delay))
        self.log_gain = {
            name: self.pis[name].clamp(plant.log_balance(name, start[name])) for name in self.ranges
        }

    def process(self, frame: FrameContext) -> None:
        """Move each channel gain toward a neutral white reference, once the exposure is near."""
        stats = frame.stats
        if not (self.exposure_near(frame) and self.reference_valid(stats)):
            for pi in self.pis.values():
                pi.reset()
            return
        errors = self.gain_errors(stats)
        for name, needed in errors.items():
            current = self.log_gain[name]
            # Smith predictor, as for the exposure: the writes not yet seen are on their way.
            h = self.history
            pending = self.plant.log_balance(name, h.last(name)) - self.plant.log_balance(
                name, h.in_effect(name, frame.sequence)
            )
            target = self.pis[name].compensate(current, needed - pending)
            step = min(max(target - current, -self.tuning.max_step), self.tuning.max_step)
            self.log_gain[name] = current + step

    def gain_errors(self, stats: FrameStatistics) -> dict[str, float]:
        """How far, in ln gain, each channel is from making the white reference neutral.

        The reference's mean Y, U, V give its gamma-encoded R', G', B' (the thesis's YUV->RGB);
        the camera model turns each into linear light above black (``Plant.linear``), and the
        red gain must change by ``ln(G / R)`` (blue likewise). (With no black level this is
        ``gamma ln(G' / R')``; with one, the ratio of the encoded values understates the tint.)
        In these units the loop's plant gain is about 1 however far from neutral the reference
        starts, where a fixed U/V-per-gain slope badly underestimates a strongly tinted white.
        """
        if stats.white_y is None or stats.u is None or stats.v is None:
            raise ValueError("gain_errors needs a white reference's statistics")
        rgb = rgb_of_yuv(stats.white_y, stats.u, stats.v)
        lr, lg, lb = (max(self.plant.linear(min(max(c, 1.0), 254.0)), 1e-4) for c in rgb)
        return {"red_balance": math.log(lg / lr), "blue_balance": math.log(lg / lb)}

    def hold(self, control: str, value: int | None) -> None:
        """Keep ``control`` ("red_balance" or "blue_balance") at ``value`` (a manual override);
        ``None`` hands it back to the loop."""
        lo, hi = self.ranges[control]
        pi = self.pis[control]
        log = self.plant.log_balance
        if value is None:
            pi.minimum, pi.maximum = log(control, lo), log(control, hi)
        else:
            pi.minimum = pi.maximum = log(control, min(max(value, lo), hi))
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

    def prepare(self, frame: FrameContext) -> None:
        controls = self.controls()
        self.history.write(frame.sequence, controls)
        frame.writes.update(controls)

    def controls(self) -> dict[str, int]:
        """The red and blue balance the loop's log gains stand for, within their ranges."""
        code = self.plant.balance_code
        return {
            name: int(min(max(round(code(name, x)), self.ranges[name][0]), self.ranges[name][1]))
            for name, x in self.log_gain.items()
        }


#: How the white reference's V - U answers the temperature setting, in chroma units per mired
#: (1e6 / kelvin), before a camera's own answer is seen: measured on the emulated webcam
#: (-0.28 from 2800 K to 6500 K, nearly straight), of the order a sensor's Planckian
#: white balance gives.
MIRED_SLOPE = -0.28
MAX_MIRED_STEP = 60.0


class TemperatureWhiteBalance(_WhiteReference):
    """White balance on a camera that sets it by colour temperature, not red/blue gains (most
    webcams, the NAO V4).

    One control moves the white along the blue-amber axis: the error is the white reference's
    ``V - U`` (0 when neutral on that axis; positive when the picture is warmer than the light,
    the setting too high). The loop works in mired (1e6 / kelvin), where the answer is nearly
    linear, with secant steps: the slope is the one the last two frames it acted on show (or
    ``MIRED_SLOPE`` before that), and after each write it waits one frame for the write to
    show. It holds once ``|V - U|`` is within the band, which is as neutral as one control can
    make a white (a green or magenta tint is not on its axis).
    """

    def configure(self, session: Session) -> None:
        info = session.infos["white_balance_temperature"]
        self.tuning = session.tuning.white_balance
        self.kelvin_range = (max(info.minimum, 1000), info.maximum)
        self.kelvin_step = max(info.step, 1)
        # The same range in mired (the warm end is the high end).
        self.mired_range = (1e6 / self.kelvin_range[1], 1e6 / self.kelvin_range[0])
        start = session.start.white_balance_temperature or info.default
        self.mired = 1e6 / min(max(start, self.kelvin_range[0]), self.kelvin_range[1])
        self._acted: tuple[float, float] | None = None  # (mired, error) of the last step
        self._wait = 0

    def within(self, stats: FrameStatistics, width: float) -> bool:
        """``|V - U|`` within ``width``: as neutral as one control along the blue-amber axis
        makes a white."""
        return stats.u is not None and stats.v is not None and abs(stats.v - stats.u) <= width

    def process(self, frame: FrameContext) -> None:
        stats = frame.stats
        if not (self.exposure_near(frame) and self.reference_valid(stats)) or self.in_band(stats):
            self._acted, self._wait = None, 0
            return
        if self._wait:
            self._wait -= 1
            return
        if stats.u is None or stats.v is None:  # reference_valid holds, so this cannot be
            return
        error = stats.v - stats.u
        slope = MIRED_SLOPE
        if self._acted is not None and abs(self.mired - self._acted[0]) > 0.5:
            seen = (error - self._acted[1]) / (self.mired - self._acted[0])
            if seen < 0.1 * MIRED_SLOPE:  # the right sign and not flat: the camera's own answer
                slope = seen
        step = min(max(-error / slope, -MAX_MIRED_STEP), MAX_MIRED_STEP)
        self._acted = (self.mired, error)
        low, high = self.mired_range
        self.mired = min(max(self.mired + step, low), high)
        self._wait = 1

    @property
    def at_limit(self) -> bool:
        """The setting is pinned at an end of its range."""
        low, high = self.mired_range
        return not low + 1e-6 < self.mired < high - 1e-6

    def prepare(self, frame: FrameContext) -> None:
        kelvin = 1e6 / self.mired
        kelvin = round(kelvin / self.kelvin_step) * self.kelvin_step
        lo, hi = self.kelvin_range
        frame.writes["white_balance_temperature"] = int(min(max(kelvin, lo), hi))
