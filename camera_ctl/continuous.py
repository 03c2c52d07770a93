"""Continuous calibration beside the vision process (the thesis's future work, section 6.1).

``ContinuousCalibration`` runs the one-shot loops (``camera_ctl.calibrate``) on every frame
it is given, with hysteresis: while the picture is in band it writes nothing; it starts
searching only when the MSV leaves a wider band, the linear light level moves by a fifth from
where it converged, or U/V leave theirs, for two frames running, and stops once both are back
in the narrow band for three. The light level is measured after the camera model's black level
and tone curve: on a camera that leaves its black level in, halving the light moves the MSV by
less than the wide band, never the light level. Statistics are the cheap per-frame ones
(a strided histogram and a rectangle's mean). The white reference is the configured rectangle,
or the pixels the colour table classifies as white (field lines, for a robot on the field with
no card in front of it), or none (exposure only).

What users of libcamera and picamera2 ask for is here: a state that says converged /
searching / failed, ``lock`` (keep everything as it is) and ``unlock``, and a manual override of
one control (``set gain=40``) while the others stay automatic.

Each frame is one ``camera_ctl.algorithm.run_step`` of the same two algorithms the one-shot
calibration runs; the hysteresis numbers are tuning (``[daemon]`` of the tuning file).
``camera_ctl.service`` runs it on a camera behind a local control socket.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

import hal
from camera_ctl.algorithm import Algorithm, FrameClock, Session, run_step
from camera_ctl.errors import CameraControlError
from camera_ctl.exposure import ExposureControl
from camera_ctl.loops import choose_loops
from camera_ctl.stats import FrameStatistics, WhitePixels, lut_white, measure, tone_of
from camera_ctl.tuning import Tuning
from camera_ctl.white_balance import WhiteBalanceControl
from vision.config import Config

WHITE_SOURCES = ("rect", "lut", "none")
#: The least share of its pixels at convergence the LUT's white class may keep (and the inverse
#: the most it may grow by) and still be taken for the same white reference.
WHITE_KEPT = 0.6
LOOP_CONTROLS = ("exposure", "gain", "red_balance", "blue_balance")


class ContinuousCalibration:
    """The calibration loops on every frame, with hysteresis, lock and overrides.

    Parameters
    ----------
    infos : dict
        The camera's ``control_info()``.
    config : Config
        Settings to start from, white-reference rectangle and colour classes.
    tuning : Tuning
    white : str
        ``"rect"`` (the config's white reference), ``"lut"`` (pixels classified white) or
        ``"none"``.
    lut : numpy.ndarray, optional
        Colour table for ``white="lut"`` (built from the config when not given).
    camera : tuple of str, optional
        The camera's identity (``camera_ctl.plant.camera_identity``; ``Session.camera``).
    """

    def __init__(
        self,
        infos,
        config: Config,
        tuning: Tuning,
        *,
        white: str = "rect",
        lut: np.ndarray | None = None,
        camera: tuple[str, str, str] | None = None,
    ) -> None:
        if white not in WHITE_SOURCES:
            raise ValueError(f"white reference {white!r}; use one of {', '.join(WHITE_SOURCES)}")
        # The one-shot calibration's choice (camera_ctl.loops): red/blue gains, a colour
        # temperature (a webcam), or the camera's own white balance.
        self.loops = choose_loops(infos, white_reference=white != "none")
        self.balance = self.loops.balances
        self.infos, self.tuning, self.camera = infos, tuning, camera
        self.white_source = white if self.balance else "none"
        self.exposure = ExposureControl()
        self.white = self.loops.white_loop()
        self.algorithms: list[Algorithm] = [self.exposure]
        if self.white is not None:
            self.algorithms.append(self.white)
        self.state = "searching"
        self.reason = ""
        self.locked = False
        self.overrides: dict[str, int] = {}
        self._out_frames = 0
        self._in_frames = 0
        self._last_written: dict[str, int] = {}
        self._converged_level = math.nan
        self._clock = FrameClock()
        self._last_white: WhitePixels | None = None
        self._white_reference: WhitePixels | None = None
        self.white_note = ""
        self.last_stats: FrameStatistics | None = None
        self.settings: hal.CameraSettings | None = None
        self.reloads = -1  # reload() counts itself, including this first load
        self.config_error = ""  # why the last reload was refused (the service sets it)
        self.reload(config, lut)

    def reload(self, config: Config, lut: np.ndarray | None = None) -> None:
        """Take a (new) configuration: settings to start from, white reference, classes.

        Raises
        ------
        CameraControlError
            The configuration does not fit the white reference in use (nothing changes then).
        """
        if self.white_source == "lut" and "white" not in config.names:
            raise CameraControlError(
                f"the white reference 'lut' needs a colour class 'white'; the config has "
                f"{', '.join(config.names) or 'none'}: add one, or use --white rect or none"
            )
        if self.white_source == "rect" and config.white_reference is None:
            raise CameraControlError(
                "the config has no white_reference rectangle; add one or use --white lut or none"
            )
        self.config = config
        self.reloads += 1
        session = Session(
            self.infos,
            self.tuning,
            self.start_settings(config),
            config.camera.exposure or 1,
            self.camera,
        )
        for algorithm in self.algorithms:
            algorithm.configure(session)
        for control, value in self.overrides.items():
            self._hold(control, value)
        self._white_mask = 0
        if self.white_source == "lut":
            from vision.lut import cached_lut

            self.lut = cached_lut(config) if lut is None else lut
            self._white_mask = config.colour("white").mask

    def start_settings(self, config: Config) -> hal.CameraSettings:
        """The config's settings this camera has, auto modes as the loops want them
        (``camera_ctl.loops``)."""
        return self.loops.start_settings(self.infos, config.camera, config.calibrated_on)

    # --- commands ---------------------------------------------------------------------------

    def lock(self) -> None:
        self.locked = True

    def unlock(self) -> None:
        self.locked = False

    def override(self, control: str, value: int | None) -> None:
        """Hold one loop control at ``value`` (``None``: back to automatic)."""
        if control not in LOOP_CONTROLS:
            raise hal.ControlError(
                f"{control!r} is not one the loops move; choose one of {', '.join(LOOP_CONTROLS)}"
            )
        if value is not None:
            if control not in self.infos:
                raise hal.ControlError(f"the camera has no control {control!r}")
            self.infos[control].check(value)
            self.overrides[control] = value
        else:
            self.overrides.pop(control, None)
        self._hold(control, value)
        self.state = "searching"

    def _hold(self, control: str, value: int | None) -> None:
        if control in ("exposure", "gain"):
            self.exposure.hold(control, value)
        elif isinstance(self.white, WhiteBalanceControl):
            self.white.hold(control, value)
        else:  # no loop moves red/blue here: the camera has none, or keeps its own balance
            raise hal.ControlError(
                f"{control} is not moved by the loops on this camera ({self.loops.describe()})"
            )

    # --- frames -----------------------------------------------------------------------------

    def statistics(self, frame: hal.Frame) -> FrameStatistics:
        tone = tone_of(self.tuning.plant)
        if self.white_source == "rect":
            r = self.config.white_reference
            return measure(frame.yuyv, (r.x, r.y, r.width, r.height), **tone)
        stats = measure(frame.yuyv, **tone)
        if self.white_source == "lut":
            from vision.index_image import index_image

            white = (index_image(frame.yuyv, self.lut) & self._white_mask) != 0
            self._last_white = lut_white(frame.yuyv, white)
            found = self._check_white(self._last_white)
            if found is not None:
                # The white class is many objects at many brightnesses: the spread that says
                # whether they are one colour is the chroma's (``WhitePixels``).
                stats = dataclasses.replace(
                    stats, u=found.u, v=found.v, white_y=found.y, white_y_std=found.chroma_std
                )
        return stats

    def _check_white(self, found: WhitePixels | None) -> WhitePixels | None:
        """The LUT's white pixels if they are still the reference they were at convergence.

        When the light changes, the table's white class first loses its dimmed pixels (or takes
        in others) until the exposure is back: the pixels left are other objects, of another
        colour, and balancing on them drives the white balance off. So the class is checked
        against its own statistics at the last convergence: at least ``WHITE_KEPT`` of as many
        pixels, and not more than 1 / ``WHITE_KEPT`` as many. Until it is again, the white
        balance holds (and ``status`` says why).
        """
        reference = self._white_reference
        if found is None or reference is None:
            self.white_note = "" if found is not None else "no pixels classified white"
            return found
        share = found.count / reference.count
        if WHITE_KEPT <= share <= 1.0 / WHITE_KEPT:
            self.white_note = ""
            return found
        self.white_note = (
            f"the white class holds {found.count} pixels, {reference.count} at the last "
            "convergence: holding the white balance until it is the same white again"
        )
        return None

    def _in(self, stats: FrameStatistics, msv_width: float, uv_width: float) -> bool:
        t = self.tuning
        msv_ok = abs(stats.soft_msv - t.exposure.target) <= msv_width
        if stats.u is None or self.white is None:
            return msv_ok
        return msv_ok and self.white.within(stats, uv_width)

    def step(self, frame: hal.Frame) -> dict[str, int]:
        """Process one frame; return the controls to write (empty while holding)."""
        index = self._clock.tick(frame.sequence)  # every frame, held or not: delays count them
        stats = self.statistics(frame)
        self.last_stats, self.settings = stats, frame.settings
        if self.locked:
            return {}
        t = self.tuning
        if self.state == "converged":
            outside = not self._in(stats, t.daemon.msv_leave, t.daemon.uv_leave) or (
                self._level_moved(stats)
            )
            self._out_frames = self._out_frames + 1 if outside else 0
            if self._out_frames < t.daemon.leave_frames:
                return {}
            self.state, self._in_frames = "searching", 0
        inside = self._in(stats, t.exposure.band, t.white_balance.band)
        self._in_frames = self._in_frames + 1 if inside else 0
        if self._in_frames >= t.daemon.enter_frames:
            self.state, self._out_frames, self.reason = "converged", 0, ""
            self._converged_level = stats.level
            if self.white_source == "lut" and self._last_white is not None:
                self._white_reference = self._last_white
            return {}
        writes = run_step(self.algorithms, stats, index).writes
        if self.exposure.at_maximum and stats.soft_msv < t.exposure.target - t.exposure.band:
            self.state, self.reason = "failed", "too dark at maximum exposure and gain"
        elif self.state == "failed":
            self.state, self.reason = "searching", ""
        changed = {
            k: v
            for k, v in writes.items()
            if getattr(frame.settings, k) != v and self._last_written.get(k) != v
        }
        self._last_written.update(changed)
        return changed

    def _level_moved(self, stats: FrameStatistics) -> bool:
        """The light has changed since convergence by more than ``daemon.level_leave`` (ln)."""
        then, now = self._converged_level, stats.level
        if not (then > 0 and now > 0):  # nan or black: nothing to compare
            return False
        return abs(math.log(now / then)) > self.tuning.daemon.level_leave

    def status(self) -> dict[str, Any]:
        s = self.last_stats
        return {
            "state": "locked" if self.locked else self.state,
            "reason": self.reason,
            "overrides": dict(self.overrides),
            "config_reloads": self.reloads,
            "config_error": self.config_error,
            "settings": None if self.settings is None else self.settings.as_dict(),
            "msv": None if s is None else round(s.soft_msv, 3),
            "msv_5_region": None if s is None else round(s.msv, 3),
            "u": None if s is None or s.u is None else round(s.u, 2),
            "v": None if s is None or s.v is None else round(s.v, 2),
            "white": self.white_note,
            "loops": self.loops.describe(),
        }
