"""PI design with python-control for an identified camera model (``camctl tune``).

**Plant.** The exposure loop sees, after ``d`` frames of delay, a change of the interpolated
MSV of ``rho * s * dx`` for a change ``dx`` of log total exposure, where ``s`` is the
sensitivity the frame's histogram predicts (``camera_ctl.stats``, through the model's tone
curve and black level) and ``rho`` the mismatch between prediction and camera (1 for a perfect
model). The controller divides its error by ``s``, so what it must be robust to is the
normalised plant ``P(z) = rho z^-d`` over the range of ``rho`` the model carries
(``Plant.mismatch``, measured by ``camctl identify``). The white-balance loops measure their
error in log channel gain through the model (``WhiteBalanceControl.gain_errors``), where the
plant gain is about 1; they are designed for +/- 30 % around it.

**Design.** For the model's delay, ``design`` searches the PI gains ``(kp, ki)`` of the
incremental controller ``C(z) = kp + ki / (1 - z^-1)`` for the fastest step response of
``C P / (1 + C P)`` whose closed-loop poles stay inside a circle of radius ``max_pole`` and
whose overshoot stays under ``max_overshoot`` for every ``rho`` in the range: stability is
judged on the poles over the whole range, never on a single gain margin (python-control can
report an infinite margin for this one-frame-delay loop where the true one is finite). When no
gains meet both bounds, ``DesignError`` says which bound the best stable design misses, by how
much, and carries that design, for the user to accept or to widen the bounds.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import control as ct
import numpy as np
from scipy.signal import lfilter

from camera_ctl.errors import CameraControlError
from camera_ctl.plant import Plant
from camera_ctl.tuning import Tuning

#: The chroma loops' plant-gain range: the model's linearisation is good to about this.
WHITE_MISMATCH = (0.7, 1.3)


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
    kp: float,
    ki: float,
    rho: float,
    delay: int,
    predictor: bool = True,
    model_delay: int | None = None,
) -> ct.TransferFunction:
    """From the target to the measured (normalised) MSV, for the incremental PI
    ``C(z) = kp + ki / (1 - z^-1)`` and the plant ``rho z^-delay`` (dt = 1 frame).

    With ``predictor`` (a Smith predictor, as ``ExposureControl`` runs) the controller adds to
    each measurement the modelled effect of the writes it has made that the frame does not show
    yet, for a camera it believes has ``model_delay`` frames of delay (default: ``delay``, the
    model is right). It closes its loop through ``z^-1 + rho z^-delay - z^-model_delay``: a
    one-frame loop when the model is right, the full delay only in the part it gets wrong.
    """
    model_delay = delay if model_delay is None else model_delay
    controller = ct.tf([kp + ki, -kp], [1.0, -1.0], dt=1)
    plant = _delay(delay, rho)
    if not predictor or (delay == 1 and model_delay == 1):
        return ct.feedback(controller * plant, 1)
    seen = _delay(1) + _delay(delay, rho) - _delay(model_delay)
    return plant * ct.feedback(controller, seen)


def loop_polynomials(
    kp: float,
    ki: float,
    rho: float,
    delay: int,
    predictor: bool = True,
    model_delay: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of ``closed_loop`` in powers of ``q = z^-1``, written out by
    hand.

    With ``Cn = (kp + ki) - kp q`` the loop is ``rho q^delay Cn / ((1 - q) + Cn F)``, where
    ``F`` is the feedback path: ``q + rho q^delay - q^model_delay`` with the predictor,
    ``rho q^delay`` without. The design's search runs on these (thousands of candidates at a
    few microseconds each); ``closed_loop``, built by python-control, checks and reports the
    design found. The two are the same loop (``tests/camera_ctl/test_design.py``).
    """
    model_delay = delay if model_delay is None else model_delay
    controller = np.array([kp + ki, -kp])
    feedback = np.zeros(max(delay, model_delay) + 1)
    feedback[delay] += rho
    if predictor:
        feedback[1] += 1.0
        feedback[model_delay] -= 1.0
    denominator = np.convolve(controller, feedback)
    denominator[:2] += [1.0, -1.0]
    numerator = rho * np.concatenate((np.zeros(delay), controller))
    return numerator, denominator


def _metrics(num: np.ndarray, den: np.ndarray, frames: int = 80) -> tuple[int, float]:
    return _settling_and_overshoot(lfilter(num, den, np.ones(frames)))


def _settling_and_overshoot(y: np.ndarray) -> tuple[int, float]:
    """Frames until a unit step response stays within 5 %, and its overshoot."""
    outside = np.nonzero(np.abs(y - 1.0) > 0.05)[0]
    settling = int(outside[-1] + 1) if outside.size else 0
    return settling, float(max(y.max() - 1.0, 0.0))


def step_metrics(system: ct.TransferFunction, frames: int = 80) -> tuple[int, float]:
    """Settling frames (within 5 %) and overshoot of a unit step response."""
    response = ct.step_response(system, T=np.arange(frames))
    return _settling_and_overshoot(np.squeeze(response.outputs))


class DesignError(CameraControlError):
    """No PI gains meet the bounds. ``best`` is the best stable design (None when no gains on
    the grid are stable over the whole range), ``missed`` says which bound it misses by how
    much."""

    def __init__(self, message: str, best: Design | None, missed: list[str]) -> None:
        super().__init__(message)
        self.best = best
        self.missed = missed


def design(
    delay: int,
    mismatch: tuple[float, float],
    *,
    max_pole: float = 0.95,
    max_overshoot: float = 0.10,
    also_delays: tuple[int, ...] = (),
) -> Design:
    """The fastest PI for ``rho z^-delay`` that meets the pole and overshoot bounds for every
    ``rho`` in ``mismatch`` (checked at both ends and the nominal 1), with a predictor for
    ``delay`` frames; and, when ``also_delays`` are given, on cameras with those delays too (a
    tuning for cameras not yet identified, whose delay is not known).

    Raises
    ------
    DesignError
        No gains meet both bounds (see there).
    """
    rhos = sorted({mismatch[0], 1.0, mismatch[1]})
    cases = [(r, d) for d in sorted({delay, *also_delays}) for r in rhos]
    best: Design | None = None
    closest: tuple[float, Design] | None = None  # (worst relative excess, design)
    for ki in np.arange(0.05, 1.501, 0.025):
        for kp in np.arange(-0.3, 0.601, 0.05):
            if kp + ki < 0.02:  # no action on the current error: not a useful controller
                continue
            loops = {(r, d): loop_polynomials(kp, ki, r, d, model_delay=delay) for r, d in cases}
            poles = max(np.abs(np.roots(den)).max() for _, den in loops.values())
            if poles >= 1.0:
                continue
            metrics = {case: _metrics(*loop) for case, loop in loops.items()}
            overshoot = max(m[1] for m in metrics.values())
            settling = metrics[(1.0, delay)][0]
            candidate = Design(
                round(float(kp), 4), round(float(ki), 4), settling, overshoot, float(poles)
            )
            if poles <= max_pole and overshoot <= max_overshoot:
                if best is None or (settling, -ki) < (best.settling_frames, -best.ki):
                    best = candidate
                continue
            excess = max(
                (poles - max_pole) / max(1.0 - max_pole, 1e-6),
                (overshoot - max_overshoot) / max(max_overshoot, 1e-6),
            )
            if closest is None or (excess, settling) < (closest[0], closest[1].settling_frames):
                closest = (excess, candidate)
    if best is not None:
        return _checked(best, cases, delay)
    where = f"delay {delay} and mismatch {mismatch[0]:.2f}..{mismatch[1]:.2f}"
    if also_delays:
        where += f" (and cameras of delay {', '.join(map(str, sorted(set(also_delays))))})"
    if closest is None:
        raise DesignError(f"no PI gains are stable for {where}", None, [])
    found = _checked(closest[1], cases, delay)
    missed = []
    if found.max_pole > max_pole:
        missed.append(
            f"largest pole {found.max_pole:.3f} against --max-pole {max_pole:g} "
            f"({found.max_pole - max_pole:.3f} over)"
        )
    if found.overshoot > max_overshoot:
        missed.append(
            f"overshoot {100 * found.overshoot:.1f} % against --max-overshoot "
            f"{max_overshoot:g} ({100 * (found.overshoot - max_overshoot):.1f} points over)"
        )
    raise DesignError(
        f"no PI gains meet the bounds for {where}: the best stable design (kp {found.kp:.3f}, "
        f"ki {found.ki:.3f}, settling {found.settling_frames} frames) misses "
        f"{' and '.join(missed)}; accept it with --accept-best, or widen the bound",
        found,
        missed,
    )


def _checked(found: Design, cases: list[tuple[float, int]], delay: int) -> Design:
    """``found``'s figures as python-control computes them for the loop (``closed_loop``)."""
    loops = {(r, d): closed_loop(found.kp, found.ki, r, d, model_delay=delay) for r, d in cases}
    return dataclasses.replace(
        found,
        settling_frames=step_metrics(loops[(1.0, delay)])[0],
        overshoot=max(step_metrics(loop)[1] for loop in loops.values()),
        max_pole=float(max(np.abs(loop.poles()).max() for loop in loops.values())),
    )


def stable_range(
    kp: float, ki: float, delay: int, rhos: np.ndarray, predictor: bool = True
) -> np.ndarray:
    """Largest closed-loop pole magnitude for each plant gain in ``rhos`` (stable where < 1)."""
    return np.array([np.abs(closed_loop(kp, ki, r, delay, predictor).poles()).max() for r in rhos])


def _design_or_best(
    delay: int,
    mismatch: tuple[float, float],
    accept_best: bool,
    also_delays: tuple[int, ...],
    **bounds: float,
) -> tuple[Design, str]:
    try:
        return design(delay, mismatch, also_delays=also_delays, **bounds), ""
    except DesignError as exc:
        if not accept_best or exc.best is None:
            raise
        return exc.best, " and ".join(exc.missed)


def tune(
    plant: Plant,
    base: Tuning,
    *,
    max_pole: float = 0.95,
    max_overshoot: float = 0.10,
    accept_best: bool = False,
    delays: tuple[int, int] | None = None,
) -> tuple[Tuning, Design, Design, list[str]]:
    """Design both loops for a camera model (``camctl identify``).

    Parameters
    ----------
    plant : Plant
    base : Tuning
        The tuning whose other values are kept.
    max_pole, max_overshoot : float
        Bounds every design must meet over the model's uncertainty.
    accept_best : bool
        When no gains meet the bounds, take the best stable design (the notes say what it
        misses) rather than raise.
    delays : (int, int), optional
        The camera's control delay is not known, only that it lies in this range (a tuning
        for cameras not identified yet): the model takes the largest for every control, and
        each design must hold on cameras of every delay in the range.

    Returns
    -------
    tuning : Tuning
        ``base`` with the model and the designed gains.
    exposure, white : Design
    notes : list of str
        The bounds a design accepted with ``accept_best`` misses.

    Raises
    ------
    DesignError
        No gains meet the bounds, and ``accept_best`` is not given (or nothing is stable).
    """
    also: tuple[int, ...] = ()
    if delays is not None:
        low, high = delays
        if not 1 <= low <= high:
            raise ValueError(f"a delay range is 1 <= low <= high frames, not {low}..{high}")
        plant = dataclasses.replace(plant, exposure_delay=high, gain_delay=high, balance_delay=high)
        also = tuple(range(low, high + 1))
    bounds = {"max_pole": max_pole, "max_overshoot": max_overshoot}
    exposure, missed_e = _design_or_best(
        plant.delay_frames, plant.mismatch, accept_best, also, **bounds
    )
    white, missed_w = _design_or_best(
        plant.balance_delay, WHITE_MISMATCH, accept_best, also, **bounds
    )
    notes = [
        f"{loop}: {text}"
        for loop, text in (("exposure", missed_e), ("white balance", missed_w))
        if text
    ]
    tuning = dataclasses.replace(
        base,
        plant=plant,
        exposure=dataclasses.replace(base.exposure, kp=exposure.kp, ki=exposure.ki),
        white_balance=dataclasses.replace(base.white_balance, kp=white.kp, ki=white.ki),
    )
    return tuning, exposure, white, notes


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
