"""One-shot self-calibration of exposure, gain and white balance (thesis section 4.4).

Two algorithms in libcamera's shape (``camera_ctl.algorithm``): ``ExposureControl``
(``camera_ctl.exposure``) holds the MSV at 2.5 +/- 0.2, ``WhiteBalanceControl``
(``camera_ctl.white_balance``) the white reference's U and V at 127 +/- 2. ``calibrate`` runs
them, one ``run_step`` a frame, until both hold for ``hold`` frames, and fails explicitly
(``CalibrationError``) when the scene is too dark at maximum exposure and gain, when no white
object is in the reference rectangle, or when it does not converge.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import hal
from camera_ctl.algorithm import Algorithm, FrameClock, Session, run_step
from camera_ctl.errors import CalibrationError, CameraControlError
from camera_ctl.exposure import ExposureControl
from camera_ctl.loops import MANUAL, choose_loops
from camera_ctl.plant import camera_identity
from camera_ctl.stats import FrameStatistics, measure, tone_of
from camera_ctl.tuning import Tuning
from camera_ctl.white_balance import TemperatureWhiteBalance, WhiteBalanceControl
from vision.config import Config, Rect

#: Either white-balance loop: red and blue gains, or a colour temperature.
WhiteLoop = WhiteBalanceControl | TemperatureWhiteBalance

__all__ = ["MANUAL", "CalibrationError", "CalibrationResult", "calibrate"]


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
    model_disagreement : float or None
        How the picture answered the exposure step that strayed farthest from the tuning's
        model (measured over predicted MSV change; ``ExposureControl.disagreement``), None when
        every step answered within the model's mismatch.
    """

    settings: hal.CameraSettings
    frames: int
    converged_at: int
    trace: list[dict[str, Any]] = field(default_factory=list)
    model_disagreement: float | None = None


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
    exposure, white = _configure(camera, config, tuning, start)
    rect = config.white_reference if white is not None else None
    algorithms: list[Algorithm] = [exposure] if white is None else [exposure, white]
    rect_tuple = None if rect is None else (rect.x, rect.y, rect.width, rect.height)
    failures = _Failures(tuning, exposure, white, rect)
    trace: list[dict[str, Any]] = []
    run_start = first_index = None
    clock = FrameClock()
    for count in range(1, max_frames + 1):
        frame = camera.capture()
        index = clock.tick(frame.sequence)
        first_index = index if first_index is None else first_index
        stats = measure(frame.yuyv, rect_tuple, **tone_of(tuning.plant))
        in_band = exposure.in_band(stats) and (white is None or white.in_band(stats))
        run_start = (run_start if run_start is not None else index) if in_band else None
        writes = run_step(algorithms, stats, index).writes
        record = _trace_record(frame, stats, writes)
        trace.append(record)
        if on_frame is not None:
            on_frame(record)
        if run_start is not None and index - run_start + 1 >= hold:
            return CalibrationResult(
                frame.settings, count, run_start - first_index, trace, exposure.disagreement
            )
        failures.check(stats)
        camera.apply(writes)
    last = trace[-1]
    raise CalibrationError(
        f"no convergence within {max_frames} frames (last MSV "
        f"{last['soft_msv']:.2f}, U {last['u']}, V {last['v']}); model this camera with "
        "camctl identify and design its loops with camctl tune"
    )


def _configure(
    camera: hal.Camera, config: Config, tuning: Tuning, start: hal.CameraSettings | None
) -> tuple[ExposureControl, WhiteLoop | None]:
    """The loops this camera can run, configured, and their first settings written: auto
    modes off, the config's settings or ``start``."""
    infos = camera.control_info()
    try:
        # The same choice as the daemon's (camera_ctl.loops): which loops, which settings.
        choice = choose_loops(infos, white_reference=config.white_reference is not None)
    except CameraControlError as exc:
        raise CalibrationError(f"{camera.info.uri}: {exc}") from None
    first = choice.start_settings(infos, start or config.camera, config.calibrated_on, camera.info)
    camera.apply(first)
    session = Session(
        infos,
        tuning,
        first.merged_over(camera.settings),
        config.camera.exposure or infos["exposure"].default,
        camera_identity(camera.info),
    )
    exposure = ExposureControl()
    exposure.configure(session)
    white = choice.white_loop()
    if white is not None:
        white.configure(session)
    return exposure, white


def _trace_record(
    frame: hal.Frame, stats: FrameStatistics, writes: dict[str, Any]
) -> dict[str, Any]:
    """One frame of the trace: its sequence, the settings it was exposed with, its statistics
    and the controls written after it."""
    return {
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


class _Failures:
    """Watches the frames for a calibration that cannot finish, and says why: too dark at the
    maximum for 3 frames, or no usable white reference for 5."""

    def __init__(
        self,
        tuning: Tuning,
        exposure: ExposureControl,
        white: WhiteLoop | None,
        rect: Rect | None,
    ) -> None:
        self.tuning, self.exposure, self.white, self.rect = tuning, exposure, white, rect
        self.dark_frames = self.no_white_frames = 0

    def check(self, stats: FrameStatistics) -> None:
        """Count this frame; ``CalibrationError`` once a count runs out."""
        exposure, target = self.exposure, self.tuning.exposure
        dark = exposure.at_maximum and stats.soft_msv < target.target - target.band
        self.dark_frames = self.dark_frames + 1 if dark else 0
        if self.dark_frames >= 3:
            raise CalibrationError(
                f"the scene is too dark: MSV {stats.soft_msv:.2f} at maximum exposure and gain; "
                "add light or widen the exposure range"
            )
        # No white there: the patch is dark, uneven or clipped once the exposure is right, or
        # its colour cannot be balanced to neutral (a green carpet pins a channel gain).
        white = self.white
        unusable = (
            white is not None
            and exposure.in_band(stats)
            and (not white.reference_valid(stats) or (white.at_limit and not white.in_band(stats)))
        )
        self.no_white_frames = self.no_white_frames + 1 if unusable else 0
        if self.no_white_frames >= 5 and white is not None and self.rect is not None:
            raise self._no_white(white, self.rect, stats)

    @staticmethod
    def _no_white(white: WhiteLoop, rect: Rect, stats: FrameStatistics) -> CalibrationError:
        where = (
            f"no white reference visible in the rectangle x={rect.x} y={rect.y} "
            f"width={rect.width} height={rect.height}"
        )
        if not white.reference_valid(stats):
            return CalibrationError(
                f"{where} (mean luma {stats.white_y:.0f}, spread {stats.white_y_std:.0f}, "
                f"U {stats.u:.0f}, V {stats.v:.0f}); hold a white card there and run again"
            )
        pinned = (
            ", ".join(f"{k} {v}" for k, v in white.controls().items())
            if isinstance(white, WhiteBalanceControl)
            else "the white-balance temperature"
        )
        return CalibrationError(
            f"{where}: what is there cannot be made neutral (U {stats.u:.0f}, V "
            f"{stats.v:.0f}) with {pinned} at the end of a range; hold a white card there, "
            "or the light is too far from white for this camera"
        )
