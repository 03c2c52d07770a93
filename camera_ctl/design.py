"""Plant identification from a calibration trace, and PI design with python-control.

**Plant.** The exposure loop sees, after ``d`` frames of delay, a change of the interpolated
MSV of ``rho * s * dx`` for a change ``dx`` of log total exposure, where ``s`` is the
sensitivity the frame's histogram predicts (``camera_ctl.stats``) and ``rho`` the mismatch
between prediction and camera (1 for a perfect model). The controller divides its error by
``s``, so what it must be robust to is the normalised plant ``P(z) = rho z^-d`` over the range
of ``rho`` the trace shows. The white-balance loops measure their error in log channel gain
through the tone curve (``WhiteBalanceControl.gain_errors``), where the plant gain is about 1;
identification still reports how the reference's V (U) moves per unit of log red (blue) gain
near neutral (``v_per_log_red``, ``u_per_log_blue``), as a check on the camera.

``identify`` reads all of that off a trace written by ``camctl calibrate --trace``: the delay
from when written controls show up in the frames, the tone curve's ``gamma`` from luma against
exposure, ``rho`` from measured over predicted MSV changes, the chroma slopes by regression.

**Design.** For the identified delay, ``design`` searches the PI gains ``(kp, ki)`` of the
incremental controller ``C(z) = kp + ki / (1 - z^-1)`` for the fastest step response of
``C P / (1 + C P)`` whose closed-loop poles stay inside a circle of radius ``max_pole`` and
whose overshoot stays under ``max_overshoot`` for every ``rho`` in the range: stability is
judged on the poles over the whole range, never on a single gain margin (python-control can
report an infinite margin for this one-frame-delay loop where the true one is finite).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import control as ct
import numpy as np

from camera_ctl.tuning import Plant, Tuning, log_total_exposure
from vision.errors import ConfigError


@dataclass(frozen=True, slots=True)
class Design:
    """A designed controller and how it behaves.

    Attributes
    ----------
    kp, ki : float
        Gains of the normalised loop.
    settling_frames : int
        Frames until the nominal step response stays within 5 %.
    overshoot : float
        Largest overshoot over the mismatch range (fraction of the step).
    max_pole : float
        Largest closed-loop pole magnitude over the mismatch range.
    """

    kp: float
    ki: float
    settling_frames: int
    overshoot: float
    max_pole: float


def _delay(frames: int, gain: float = 1.0) -> ct.TransferFunction:
    return ct.tf([gain], [1.0] + [0.0] * frames, dt=1)


def closed_loop(
    kp: float, ki: float, rho: float, delay: int, predictor: bool = True
) -> ct.TransferFunction:
    """From the target to the measured (normalised) MSV, for the incremental PI
    ``C(z) = kp + ki / (1 - z^-1)`` and the plant ``rho z^-delay`` (dt = 1 frame).

    With ``predictor`` (a Smith predictor, as ``ExposureControl`` runs) the controller adds to
    each measurement the modelled effect of the writes it has made that the frame does not show
    yet, so it closes its loop through ``z^-1 + (rho - 1) z^-delay``: a one-frame loop when the
    model is right, the full delay only in the part the model gets wrong.
    """
    controller = ct.tf([kp + ki, -kp], [1.0, -1.0], dt=1)
    plant = _delay(delay, rho)
    if not predictor or delay == 1:
        return ct.feedback(controller * plant, 1)
    seen = _delay(1) + _delay(delay, rho - 1.0)
    return plant * ct.feedback(controller, seen)


def step_metrics(system: ct.TransferFunction, frames: int = 80) -> tuple[int, float]:
    """Settling frames (within 5 %) and overshoot of a unit step response."""
    response = ct.step_response(system, T=np.arange(frames))
    y = np.squeeze(response.outputs)
    outside = np.nonzero(np.abs(y - 1.0) > 0.05)[0]
    settling = int(outside[-1] + 1) if outside.size else 0
    return settling, float(max(y.max() - 1.0, 0.0))


def design(
    delay: int,
    mismatch: tuple[float, float],
    *,
    max_pole: float = 0.95,
    max_overshoot: float = 0.10,
) -> Design:
    """The fastest PI for ``rho z^-delay`` that meets the pole and overshoot bounds for every
    ``rho`` in ``mismatch`` (checked at both ends and the nominal 1)."""
    rhos = sorted({mismatch[0], 1.0, mismatch[1]})
    best: Design | None = None
    for ki in np.arange(0.05, 1.501, 0.025):
        for kp in np.arange(-0.3, 0.601, 0.05):
            if kp + ki < 0.02:  # no action on the current error: not a useful controller
                continue
            poles = [np.abs(closed_loop(kp, ki, r, delay).poles()).max() for r in rhos]
            if max(poles) > max_pole:
                continue
            overshoot = max(step_metrics(closed_loop(kp, ki, r, delay))[1] for r in rhos)
            if overshoot > max_overshoot:
                continue
            settling = step_metrics(closed_loop(kp, ki, 1.0, delay))[0]
            candidate = Design(float(kp), float(ki), settling, overshoot, float(max(poles)))
            if best is None or (settling, -ki) < (best.settling_frames, -best.ki):
                best = candidate
    if best is None:
        raise ValueError(
            f"no PI gains meet the bounds for delay {delay} and mismatch "
            f"{mismatch}; widen max_pole or max_overshoot"
        )
    return best


def stable_range(
    kp: float, ki: float, delay: int, rhos: np.ndarray, predictor: bool = True
) -> np.ndarray:
    """Largest closed-loop pole magnitude for each plant gain in ``rhos`` (stable where < 1)."""
    return np.array([np.abs(closed_loop(kp, ki, r, delay, predictor).poles()).max() for r in rhos])


# --- identification ---------------------------------------------------------------------------


def read_trace(path: str | Path) -> list[dict]:
    """Records of a JSON-lines trace (``camctl calibrate --trace``)."""
    records = []
    try:
        with open(path) as handle:
            for number, line in enumerate(handle, 1):
                if line.strip():
                    try:
                        records.append(json.loads(line))
                    except json.JSONDecodeError as exc:
                        raise ConfigError(
                            f"{path}:{number}: not a JSON record ({exc.msg})"
                        ) from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    if len(records) < 6:
        raise ConfigError(
            f"{path}: {len(records)} records; identification needs a trace of "
            "at least 6 frames that moves the controls"
        )
    return records


def _log_exposure(settings: dict, gain_offset: float) -> float:
    return log_total_exposure(settings["exposure"], settings["gain"], gain_offset)


def identify(records: list[dict], gain_offset: float = 16.0) -> Plant:
    """The plant seen in a trace (see the module docstring)."""
    # Delay: after how many frames written values are the ones in effect.
    votes = {}
    for lag in (1, 2, 3):
        votes[lag] = sum(
            records[i + lag]["settings"]["exposure"] == records[i]["written"]["exposure"]
            and records[i + lag]["settings"]["gain"] == records[i]["written"]["gain"]
            for i in range(len(records) - lag)
            if records[i]["written"]["exposure"] != records[i]["settings"]["exposure"]
            or records[i]["written"]["gain"] != records[i]["settings"]["gain"]
        )
    delay = max(votes, key=lambda lag: (votes[lag], -lag))
    x = np.array([_log_exposure(r["settings"], gain_offset) for r in records])
    y = np.array([r["mean_y"] for r in records])
    linear = (y > 15) & (y < 170)
    gamma = 2.2
    if linear.sum() >= 3 and np.ptp(x[linear]) > 0.3:
        slope = np.polyfit(x[linear], np.log(y[linear]), 1)[0]
        gamma = float(min(max(1.0 / slope, 1.0), 4.0)) if slope > 0 else gamma
    soft = np.array([r["soft_msv"] for r in records])
    sens = np.array([r["sensitivity"] for r in records])
    dx, ds = np.diff(x), np.diff(soft)
    moved = (np.abs(dx) > 0.05) & (sens[:-1] > 0.05)
    ratios = ds[moved] / (sens[:-1][moved] * dx[moved])
    ratios = ratios[np.isfinite(ratios) & (ratios > 0)]
    mismatch = (0.6, 1.6)
    if ratios.size >= 3:
        lo, hi = np.percentile(ratios, [10, 90])
        mismatch = (float(min(lo, 1.0)), float(max(hi, 1.0)))
    chroma = {}
    for control, channel, default in (("red_balance", "v", 28.0), ("blue_balance", "u", 26.0)):
        g = np.log(np.maximum([r["settings"][control] for r in records], 1))
        c = np.array([np.nan if r[channel] is None else r[channel] for r in records])
        # Only frames where the white is well exposed and its chroma in the linear range:
        # a dark or clipped white reads grey whatever the channel gains.
        ok = (
            np.isfinite(c)
            & (np.abs(c - 128.0) <= 30.0)
            & np.array([r["white_y"] is not None and 60 <= r["white_y"] <= 240 for r in records])
        )
        chroma[control] = default
        if ok.sum() >= 4 and np.ptp(g[ok]) > 0.1:
            slope = float(np.polyfit(g[ok], c[ok], 1)[0])
            chroma[control] = slope if slope > 1 else default
    return Plant(delay, gamma, mismatch, chroma["red_balance"], chroma["blue_balance"])


def tune(records: list[dict], base: Tuning) -> tuple[Tuning, Design, Design]:
    """Identify the plant in a trace and design both loops for it."""
    plant = identify(records, base.exposure.gain_offset)
    exposure = design(plant.delay_frames, plant.mismatch)
    # The chroma loops: their slopes are fitted per camera, so plan for +/- 30 % error.
    white = design(plant.delay_frames, (0.7, 1.3))
    tuning = dataclasses.replace(
        base,
        plant=plant,
        exposure=dataclasses.replace(base.exposure, kp=exposure.kp, ki=exposure.ki),
        white_balance=dataclasses.replace(base.white_balance, kp=white.kp, ki=white.ki),
    )
    return tuning, exposure, white


def plot_steps(path: str | Path, tuning: Tuning) -> None:
    """Save the exposure loop's step responses over the mismatch range as a picture."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plant, t = tuning.plant, tuning.exposure
    frames = np.arange(30)
    figure, axes = plt.subplots(figsize=(6, 3.5))
    for rho in sorted({plant.mismatch[0], 1.0, plant.mismatch[1]}):
        response = ct.step_response(closed_loop(t.kp, t.ki, rho, plant.delay_frames), T=frames)
        axes.step(frames, np.squeeze(response.outputs), where="post", label=f"plant gain {rho:.2f}")
    axes.axhline(1.0, color="grey", lw=0.5)
    axes.set_xlabel("frame")
    axes.set_ylabel("normalised MSV step")
    axes.set_title(f"exposure loop, delay {plant.delay_frames}: kp {t.kp:.2f}, ki {t.ki:.2f}")
    axes.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
