"""Identify a camera from its frames alone: ``camctl identify``.

A V4L2 camera reports the settings last written, not the ones that exposed a frame, and says
nothing of its tone curve, its black level or what its gain codes mean. So identification
drives the camera itself through a short excitation, bounded in frames and in how dark and
bright it lets the picture get, and reads everything off the pictures (``camera_ctl.plant``
says what is identified):

1. **start**: auto modes off, the config's exposure (halved or doubled until the median luma
   is between ``DARKEST`` and ``BRIGHTEST``), the lowest gain;
2. **exposure**: a step to half the exposure and back (its delay: the first frame whose luma
   moves by half the step), then a sweep over seven levels from twice to a sixteenth of it;
3. **gain**: a step to the middle gain code at an eighth of the exposure (its delay), then a
   sweep of ``GAIN_POINTS`` codes and a few just above the lowest, each at an exposure that
   keeps the picture mid-grey;
4. **red, blue**: with the white reference well exposed, a step of red (the chroma delay),
   then five codes of each.

Each level is held for the control's delay and then ``AVERAGE`` frames, whose statistics are
averaged: 100 Hz flicker seen at 30 frames a second moves a third of a cycle a frame, so three
frames cancel it.

From the frames: luma quantiles follow the same pixels through a monotone tone curve, so at
quantile ``q`` and exposure ``E``, ``(Y / 255) ** gamma = b + k_q E``. For each ``gamma`` on a
grid this is linear least squares in ``b`` and the ``k_q``; the ``gamma`` with the smallest luma
residual wins. The gain of a code is then ``(L_q - b) / (k_q E)`` (the median over quantiles),
whatever exposure it was measured at; a channel's gain is the white reference's linear red (blue)
over its linear green, fitted as ``beta (code + offset)``; flicker is the strongest row
frequency of each frame over the mean of its level's frames.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import hal
from camera_ctl.calibrate import MANUAL
from camera_ctl.errors import CalibrationError
from camera_ctl.plant import BALANCE_CONTROLS, GAIN_POINTS, Plant, check_plant
from camera_ctl.stats import luma_histogram, reference_patch, soft_msv, soft_msv_sensitivity
from vision.colorspace import rgb_of_yuv
from vision.config import Config

#: Luma percentiles followed through the sweeps; the top ones reach the bright objects (the
#: white card) that fix the upper part of the tone curve, which a carpet's percentiles never do.
Rect = tuple[int, int, int, int]  # x, y, width, height of the white reference

QUANTILES = np.array([10, 20, 30, 40, 50, 60, 70, 80, 90, 95, 98, 99.5])
DARKEST, BRIGHTEST = 40.0, 160.0  # median luma the start and the gain sweep aim between
MEDIAN = 4  # index of the 50th percentile in QUANTILES
CLIPPED = 240.0  # a quantile above this (or below CLIP_LOW) carries no tone information
CLIP_LOW = 6.0
AVERAGE = 3
PROBE_FRAMES = 5  # frames watched after a step for its delay (delays of up to 4 frames)
MAX_FRAMES = 240  # 8 s at 30 fps: enough for delays of up to 3 frames
#: A white reference stands at least this much further above the picture's darkest tenth than
#: its median does.
WHITER_THAN = 1.5
SAME_GAIN = 0.006  # two gains within this share of each other are one gain step
POOR_TONE_FIT = 3.0  # grey levels of RMS residual
GAMMAS = np.arange(1.2, 3.6, 0.01)
FINE_GAIN_CODES = (3, 6, 12, 24)  # codes above the lowest, measured for the gain's steps
PAD = 8  # zero padding of the row spectrum: a finer frequency than whole cycles per frame


class IdentificationError(CalibrationError):
    """The camera could not be identified (too dark, no white reference, out of frames)."""


@dataclass
class Observation:
    """What identification keeps of one frame."""

    sequence: int
    phase: str
    settings: dict[str, int]  # as written before this frame
    quantiles: np.ndarray
    soft_msv: float
    histogram: np.ndarray
    white_rgb: tuple[float, float, float] | None
    rows: np.ndarray  # mean luma of each row


@dataclass
class Identification:
    """The plant found, and how well it fits.

    Attributes
    ----------
    plant : Plant
    tone_residual : float
        RMS luma error of the tone-curve fit (grey levels).
    frames : int
        Frames the excitation took.
    notes : list of str
        What could not be measured and was assumed.
    """

    plant: Plant
    tone_residual: float
    frames: int
    notes: list[str] = field(default_factory=list)


def _observe(
    frame: hal.Frame, phase: str, settings: dict[str, int], white: Rect | None
) -> Observation:
    y = frame.yuyv[::2, 0::4]
    quantiles = np.percentile(y, QUANTILES)
    hist = luma_histogram(frame.yuyv, 2)
    rgb = None
    if white is not None:
        u, v, luma, _ = reference_patch(frame.yuyv, white)
        rgb = rgb_of_yuv(luma, u, v)
    rows = frame.yuyv[:, 0::8].mean(axis=1)
    return Observation(
        frame.sequence, phase, dict(settings), quantiles, soft_msv(hist), hist, rgb, rows
    )


class _Driver:
    """Writes settings, captures frames, counts them against the budget."""

    def __init__(
        self,
        camera: hal.Camera,
        settings: dict[str, int],
        white: Rect | None,
        max_frames: int,
        on_phase: Callable[[str, int], None] | None,
    ) -> None:
        self.camera, self.settings, self.white = camera, dict(settings), white
        self.max_frames, self.on_phase = max_frames, on_phase
        self.observations: list[Observation] = []
        self.phase = "start"

    def set(self, **values: int) -> None:
        self.settings.update(values)
        self.camera.apply(values)

    def hold(self, frames: int) -> list[Observation]:
        out = []
        for _ in range(frames):
            if len(self.observations) >= self.max_frames:
                raise IdentificationError(
                    f"identification needs more than {self.max_frames} frames (in its "
                    f"{self.phase} phase); give --max-frames more"
                )
            obs = _observe(self.camera.capture(), self.phase, self.settings, self.white)
            self.observations.append(obs)
            out.append(obs)
        return out

    def begin(self, phase: str) -> None:
        self.phase = phase
        if self.on_phase is not None:
            self.on_phase(phase, len(self.observations))


def _median_luma(obs: Observation) -> float:
    return float(obs.quantiles[MEDIAN])


def _delay(
    before: Observation, after: list[Observation], measure: Callable[[Observation], float]
) -> int | None:
    """Frames from a write to the first frame that moved by half of the whole step."""
    base, final = measure(before), measure(after[-1])
    if abs(final - base) < 2.0:
        return None
    for n, obs in enumerate(after, 1):
        if abs(measure(obs) - base) >= 0.5 * abs(final - base):
            return n
    return None


def excite(
    camera: hal.Camera,
    config: Config,
    *,
    max_frames: int = MAX_FRAMES,
    on_phase: Callable[[str, int], None] | None = None,
) -> tuple[list[Observation], dict[str, int]]:
    """Drive ``camera`` through the excitation (see the module docstring): a start that finds
    a mid-grey exposure, then the exposure, gain and (with a white card) balance phases, each a
    step that shows the control's delay and then a sweep.

    Returns
    -------
    observations : list of Observation
    delays : dict
        The delay found for each control (``exposure``, ``gain``, ``balance``; missing when the
        step did not show).

    Raises
    ------
    IdentificationError
        The scene is too dark or too bright to measure, or the budget ran out.
    """
    infos = camera.control_info()
    missing = [n for n in ("exposure", "gain") if n not in infos]
    if missing:
        raise IdentificationError(
            f"{camera.info.uri} has no {' or '.join(missing)} control: nothing to identify"
        )
    d, exposure = _start(camera, config, infos, max_frames, on_phase)
    exposure, last = _mid_grey(d, exposure, infos["exposure"])
    delays: dict[str, int] = {}
    hold_e = _exposure_phase(d, exposure, last, infos["exposure"], delays)
    hold_g = _gain_phase(d, exposure, last, infos, hold_e, delays)
    d.set(gain=infos["gain"].minimum, exposure=exposure)
    d.hold(hold_g)
    if d.white is not None:
        _balance_phase(d, exposure, infos, hold_e, delays)
    return d.observations, delays


def _exposure_range(info: hal.ControlInfo) -> tuple[int, int]:
    return max(info.minimum, 1), info.maximum


def _start(
    camera: hal.Camera,
    config: Config,
    infos: dict[str, hal.ControlInfo],
    max_frames: int,
    on_phase: Callable[[str, int], None] | None,
) -> tuple[_Driver, int]:
    """Every automatic mode off, the config's exposure (or the default) at the lowest gain;
    the driver, with the white card's rectangle when the balance can be identified."""
    e_lo, e_hi = _exposure_range(infos["exposure"])
    balance = all(n in infos for n in BALANCE_CONTROLS) and config.white_reference is not None
    rect = config.white_reference
    white = (rect.x, rect.y, rect.width, rect.height) if balance and rect is not None else None
    start: dict[str, int | bool] = {k: v for k, v in MANUAL.items() if k in infos}
    exposure = int(min(max(config.camera.exposure or infos["exposure"].default, e_lo), e_hi))
    start.update(exposure=exposure, gain=infos["gain"].minimum)
    if balance:
        for name in BALANCE_CONTROLS:
            start[name] = getattr(config.camera, name) or infos[name].default
    camera.apply(start)
    d = _Driver(
        camera,
        {k: v for k, v in start.items() if not k.startswith("auto")},
        white,
        max_frames,
        on_phase,
    )
    return d, exposure


def _mid_grey(d: _Driver, exposure: int, info: hal.ControlInfo) -> tuple[int, Observation]:
    """The start phase: halve or double the exposure until the median luma lies between
    DARKEST and BRIGHTEST; the exposure and its last frame. ``IdentificationError`` when the
    scene stays too dark or too bright."""
    e_lo, e_hi = _exposure_range(info)
    d.begin("start")
    last = d.hold(PROBE_FRAMES)[-1]
    for _ in range(8):
        m = _median_luma(last)
        if m > BRIGHTEST and exposure > e_lo:
            exposure = max(exposure // 2, e_lo)
        elif m < DARKEST and exposure < e_hi:
            exposure = min(exposure * 2, e_hi)
        else:
            break
        d.set(exposure=exposure)
        last = d.hold(PROBE_FRAMES)[-1]
    m = _median_luma(last)
    if m < DARKEST / 2:
        raise IdentificationError(
            f"the scene is too dark to identify the camera: median luma {m:.0f} at the longest "
            "exposure; add light"
        )
    if m > BRIGHTEST + 60:
        raise IdentificationError(
            f"the scene is too bright to identify the camera: median luma {m:.0f} at the "
            "shortest exposure"
        )
    return exposure, last


def _exposure_phase(
    d: _Driver, exposure: int, last: Observation, info: hal.ControlInfo, delays: dict[str, int]
) -> int:
    """A step down and back (its delay into ``delays``), then the sweep; the frames each
    exposure is held before it shows."""
    e_lo, e_hi = _exposure_range(info)
    d.begin("exposure")
    half = max(exposure // 2, e_lo)
    d.set(exposure=half)
    found = _delay(last, d.hold(PROBE_FRAMES), _median_luma)
    d.set(exposure=exposure)
    after = d.hold(PROBE_FRAMES)
    back = _delay(d.observations[-PROBE_FRAMES - 1], after, _median_luma)
    votes = [v for v in (found, back) if v is not None]
    if votes:
        delays["exposure"] = max(votes)
    hold_e = delays.get("exposure", PROBE_FRAMES - 1)
    levels = sorted(
        {min(max(round(exposure * 2.0**k), e_lo), e_hi) for k in (1, 0.5, 0, -1, -2, -3, -4)},
        reverse=True,
    )
    for level in levels:
        d.set(exposure=level)
        d.hold(hold_e + AVERAGE)
    return hold_e


def _gain_phase(
    d: _Driver,
    exposure: int,
    last: Observation,
    infos: dict[str, hal.ControlInfo],
    hold_e: int,
    delays: dict[str, int],
) -> int:
    """A step to the middle code (its delay into ``delays``), then the sweep; the frames each
    gain code is held before it shows."""
    e_lo, e_hi = _exposure_range(infos["exposure"])
    g_lo, g_hi = infos["gain"].minimum, infos["gain"].maximum
    # The step starts from an eighth of the start's exposure: it shows on any gain law, and
    # even the NAO's 9x there stays about as bright as the start.
    d.begin("gain")
    d.set(exposure=max(exposure // 8, e_lo))
    before = d.hold(hold_e + 1)[-1]
    d.set(gain=(g_lo + g_hi) // 2)
    gain_delay = _delay(before, d.hold(PROBE_FRAMES), _median_luma)
    if gain_delay is not None:
        delays["gain"] = gain_delay
    hold_g = max(delays.get("gain", PROBE_FRAMES - 1), hold_e)
    # Each code at an exposure that keeps the median mid-grey: the start's exposure over the
    # gain the previous code showed (the fit divides the exposure out).
    # The sweep's points, and a few codes just above the lowest, where a quantised gain shows
    # as codes that do nothing (an imx219-class register's first 1/16 step is 17 codes wide).
    fine = [g_lo + k for k in FINE_GAIN_CODES if g_lo + k < g_hi]
    codes = np.unique(
        np.concatenate((np.round(np.linspace(g_lo, g_hi, GAIN_POINTS)), fine)).astype(int)
    )
    measured_gain = 1.0
    for code in codes[1:]:
        level = min(max(round(exposure / measured_gain), e_lo), e_hi)
        d.set(gain=int(code), exposure=level)
        got = d.hold(hold_g + AVERAGE)[-AVERAGE:]
        median = float(np.mean([_median_luma(o) for o in got]))
        if median > BRIGHTEST + 40 and level > e_lo:  # the guess was short: once more, darker
            level = max(round(level * BRIGHTEST / median / 2), e_lo)
            d.set(exposure=level)
            got = d.hold(hold_g + AVERAGE)[-AVERAGE:]
            median = float(np.mean([_median_luma(o) for o in got]))
        scale = (median / max(_median_luma(last), 1.0)) ** 2.2  # a rough gamma for the guess
        measured_gain = max(scale * exposure / level, measured_gain)
    return hold_g


def _balance_phase(
    d: _Driver,
    exposure: int,
    infos: dict[str, hal.ControlInfo],
    hold_e: int,
    delays: dict[str, int],
) -> None:
    """With a white card in the rectangle: a step of the red balance (its delay into
    ``delays``), then a sweep of each balance around its start. Skipped when the rectangle
    shows the scene, not a card (``identify`` finds that in the frames and says so)."""
    e_lo, e_hi = _exposure_range(infos["exposure"])
    before = d.observations[-1]
    white_y = float(np.mean(before.white_rgb)) if before.white_rgb else 0.0
    floor = float(before.quantiles[0])  # a rough black: the darkest tenth of the picture
    if white_y - floor < WHITER_THAN * (_median_luma(before) - floor):
        return
    d.begin("balance")
    if not 60.0 <= white_y <= 220.0:
        level = min(max(round(exposure * (150.0 / max(white_y, 1.0)) ** 2.2), e_lo), e_hi)
        d.set(exposure=level)
        before = d.hold(hold_e + 1)[-1]
    red0 = d.settings["red_balance"]
    r_lo, r_hi = infos["red_balance"].minimum, infos["red_balance"].maximum
    step = round(red0 * 1.5) if red0 * 1.5 <= r_hi else round(red0 / 1.5)
    d.set(red_balance=min(max(step, r_lo), r_hi))

    def redness(obs: Observation) -> float:
        return 0.0 if obs.white_rgb is None else obs.white_rgb[0] - obs.white_rgb[1]

    chroma_delay = _delay(before, d.hold(PROBE_FRAMES), redness)
    if chroma_delay is not None:
        delays["balance"] = chroma_delay
    hold_b = delays.get("balance", PROBE_FRAMES - 1)
    for name in BALANCE_CONTROLS:
        centre = d.settings[name] if name == "blue_balance" else red0
        lo, hi = infos[name].minimum, infos[name].maximum
        for factor in (0.5, 0.75, 1.0, 1.25, 1.5):
            d.set(**{name: int(min(max(round(centre * factor), lo), hi))})
            d.hold(hold_b + AVERAGE)
        d.set(**{name: int(centre)})
    d.hold(hold_b)


# --- fitting -----------------------------------------------------------------------------------


def _levels(observations: list[Observation], phase: str) -> list[list[Observation]]:
    """The averaged frames of each held level of a phase: the last ``AVERAGE`` frames of each
    run of frames with the same settings, when the run was long enough to have settled."""
    runs: list[list[Observation]] = []
    for obs in observations:
        if obs.phase != phase:
            continue
        if runs and runs[-1][0].settings == obs.settings:
            runs[-1].append(obs)
        else:
            runs.append([obs])
    return [run[-AVERAGE:] for run in runs if len(run) >= AVERAGE + 1]


def fit_tone(points: list[tuple[float, np.ndarray]]) -> tuple[float, float, np.ndarray, float]:
    """``gamma``, black level, per-quantile slopes and the RMS luma residual of
    ``(Y / 255) ** gamma = b + k_q E`` over ``(E, quantiles)`` points (module docstring)."""
    exposures = np.array([e for e, _ in points], dtype=float)
    y = np.array([q for _, q in points], dtype=float)  # (levels, quantiles)
    usable = (y > CLIP_LOW) & (y < CLIPPED)
    if usable.sum(axis=0).max() < 3:
        raise IdentificationError(
            "too few unclipped exposure levels to fit the tone curve; is the view lit evenly?"
        )
    best = None
    nq = y.shape[1]
    rows, cols = np.nonzero(usable)
    for gamma in GAMMAS:
        light = (y / 255.0) ** gamma
        # Unknowns: b, then k_0..k_{nq-1}; one equation per usable point, relative weights.
        a = np.zeros((rows.size, nq + 1))
        a[:, 0] = 1.0
        a[np.arange(rows.size), cols + 1] = exposures[rows]
        target = light[rows, cols]
        # Weights that make the residual one of luma: dY = Y / (gamma L) dL.
        w = y[rows, cols] / (gamma * np.maximum(target, 1e-6))
        solution = np.linalg.lstsq(a * w[:, None], target * w, rcond=None)[0]
        if solution[0] < 0:  # no negative black: refit with b = 0
            solution = np.concatenate(
                ([0.0], np.linalg.lstsq(a[:, 1:] * w[:, None], target * w, rcond=None)[0])
            )
        predicted = np.clip(a @ solution, 1e-9, 1.0) ** (1.0 / gamma) * 255.0
        residual = float(np.sqrt(np.mean((predicted - y[rows, cols]) ** 2)))
        if best is None or residual < best[3]:
            best = (float(gamma), float(solution[0]), solution[1:], residual)
    assert best is not None
    return best


def _flicker(
    observations: list[Observation], frame_rate: float, plant: Plant
) -> tuple[float, float, float]:
    """Frequency (Hz) and depth of the light's modulation, and the exposure unit (seconds per
    exposure code) its fading gives; zeros for what the frames do not show.

    The frequency is the strongest row frequency over every held level. A row exposed for
    ``t`` seconds integrates the light ``1 + D cos(2 pi f t')``, so it shows the modulation
    ``D |sinc(f t)|`` (``np.sinc``): less the longer the exposure, none at whole periods. The
    levels, each at its own exposure code ``e`` (``t = u e``), fit ``D`` and ``u``: the lamp's
    depth, as an instant's exposure would see it, and the exposure code's length. (Averaged
    over the levels as they come, the depth reads low: 0.06 for the simulator's 0.1.)
    """
    levels = []  # (exposure code, mean spectrum, rows used)
    for phase in ("exposure", "gain"):
        for level in _levels(observations, phase):
            rows = np.array([plant.linear(o.rows) for o in level])
            mean = rows.mean(axis=0)
            ok = mean > 0.02
            if ok.sum() < 32:
                continue
            ripple = np.where(ok, rows / np.maximum(mean, 1e-6) - 1.0, 0.0)
            spectra = np.abs(np.fft.rfft(ripple, n=PAD * rows.shape[1], axis=1)) * 2.0 / ok.sum()
            levels.append((float(level[0].settings["exposure"]), spectra.mean(axis=0), ok.sum()))
    if not levels:
        return 0.0, 0.0, 0.0
    power = np.mean([spectrum for _, spectrum, _ in levels], axis=0)
    cycles = np.arange(power.size) / PAD  # cycles over the frame's rows
    power[cycles < 1.5] = 0.0  # the scene's own slow shading
    peak = int(np.argmax(power))
    if power[peak] < 0.01:
        return 0.0, 0.0, 0.0
    # The rows are read out over about one frame period (the blanking is not known here, and
    # makes this up to a tenth low): cycles over the rows are cycles per frame.
    hz = cycles[peak] * frame_rate
    for mains_light in (100.0, 120.0):
        if abs(hz - mains_light) < 0.15 * mains_light:
            hz = mains_light
    near = slice(max(peak - PAD // 2, 0), peak + PAD // 2 + 1)  # the peak, within half a cycle
    codes = np.array([e for e, _, _ in levels])
    seen = np.array([spectrum[near].max() for _, spectrum, _ in levels])
    weights = np.array([n for _, _, n in levels], dtype=np.float64)
    depth, unit = _fading_fit(codes, seen, weights, hz)
    return float(hz), depth, unit


#: Exposure units (seconds per code) the flicker's fading is fitted over: 1 us to 10 ms.
UNIT_GRID_S = np.geomspace(1e-6, 1e-2, 4000)
#: The fading must explain this much more of the levels' modulation than a constant depth
#: does, or the exposure unit is not taken as known (exposures all far shorter than a period).
FADING_EXPLAINS = 4.0


def _fading_fit(
    codes: np.ndarray, seen: np.ndarray, weights: np.ndarray, hz: float
) -> tuple[float, float]:
    """``D`` and ``u`` of ``seen = D |sinc(hz u codes)|``, weighted least squares over
    ``UNIT_GRID_S`` (``D`` in closed form for each ``u``); ``u`` is 0 when the levels do not
    show the fading (``FADING_EXPLAINS``), and ``D`` is then their weighted mean."""
    fade = np.abs(np.sinc(hz * UNIT_GRID_S[:, None] * codes[None, :]))  # (units, levels)
    depths = (fade * seen * weights).sum(axis=1) / np.maximum(
        (fade**2 * weights).sum(axis=1), 1e-12
    )
    residuals = (weights * (seen - depths[:, None] * fade) ** 2).sum(axis=1)
    best = int(np.argmin(residuals))
    flat_depth = float((seen * weights).sum() / weights.sum())
    flat = float((weights * (seen - flat_depth) ** 2).sum())
    if residuals[best] * FADING_EXPLAINS > flat or depths[best] > 1.0:
        return round(flat_depth, 4), 0.0
    return round(float(depths[best]), 4), float(f"{UNIT_GRID_S[best]:.4g}")


def identify(
    observations: list[Observation],
    delays: dict[str, int],
    infos: dict[str, hal.ControlInfo],
    frame_rate: float = 30.0,
) -> Identification:
    """The camera model from an excitation's frames (see the module docstring)."""
    notes = []
    for name in ("exposure", "gain", "balance"):
        if name not in delays and (
            name != "balance" or any(o.phase == "balance" for o in observations)
        ):
            notes.append(f"the {name} step did not show; its delay is taken as 1 frame")
    exposure_levels = _levels(observations, "exposure")
    points = [
        (float(level[0].settings["exposure"]), np.mean([o.quantiles for o in level], axis=0))
        for level in exposure_levels
    ]
    gamma, black, slopes, residual = fit_tone(points)
    base = Plant(gamma=gamma, black_level=black)

    gain_codes, gain_factors, quantum = _fit_gain(
        observations, infos["gain"].minimum, base, slopes, notes
    )
    offsets = _fit_balance(observations, base, notes)
    if residual > POOR_TONE_FIT:
        notes.append(
            f"the tone curve fits the frames to {residual:.1f} grey levels only: identify on a "
            "view with bright and dark objects in it (a white card on the field)"
        )
    balanced = any(o.phase == "balance" for o in observations)
    if all(n in infos for n in BALANCE_CONTROLS) and not balanced:
        notes.append(
            "red/blue not measured: the white-reference rectangle shows no white card (hold "
            "one there and identify again); their offsets are taken as 0"
        )
    mismatch = _mismatch(exposure_levels, gamma, black)
    plant = Plant(
        exposure_delay=delays.get("exposure", 1),
        gain_delay=delays.get("gain", 1),
        balance_delay=delays.get("balance", 1),
        gamma=round(gamma, 3),
        black_level=round(black, 5),
        gain_codes=gain_codes,
        gain_factors=gain_factors,
        gain_quantum=quantum,
        red_offset=round(offsets["red_balance"], 2),
        blue_offset=round(offsets["blue_balance"], 2),
        mismatch=mismatch,
    )
    hz, depth, unit = _flicker(observations, frame_rate, plant)
    flicker = {"flicker_hz": hz, "flicker_depth": depth, "exposure_unit_s": unit}
    plant = check_plant(Plant(**{**_as_dict(plant), **flicker}), "identification")
    return Identification(plant, residual, len(observations), notes)


def _fit_gain(
    observations: list[Observation],
    g_lo: int,
    base: Plant,
    slopes: np.ndarray,
    notes: list[str],
) -> tuple[tuple[float, ...], tuple[float, ...], float]:
    """The gain law (codes and factors on a grid) and its quantum from the gain sweep: each
    level's linear quantiles over what its exposure alone gives. A note when the sweep gave
    too few points (the default law is kept)."""
    gamma, black = base.gamma, base.black_level
    gains: dict[int, list[float]] = {g_lo: [1.0]}
    for level in _levels(observations, "gain"):
        e, g = level[0].settings["exposure"], level[0].settings["gain"]
        if g == g_lo:
            # The lowest code's gain is 1 by definition, through the whole exposure sweep: the
            # gain probe's dark start (an eighth of the exposure, near the pedestal), held
            # long enough to count as a level on a camera with a 3-frame exposure delay, read
            # 0.87 there and raised every other code's gain by 15 %.
            continue
        q = np.mean([o.quantiles for o in level], axis=0)
        ok = (q > CLIP_LOW + 10) & (q < CLIPPED) & (slopes > 0)
        if ok.sum() < 2:
            continue
        light = np.maximum((q[ok] / 255.0) ** gamma - black, 0.0)
        gains.setdefault(int(g), []).append(float(np.median(light / (slopes[ok] * e))))
    measured = sorted((c, float(np.median(v))) for c, v in gains.items())
    codes = np.array([c for c, _ in measured], dtype=float)
    factors = np.maximum.accumulate(np.array([f for _, f in measured]))
    if codes.size < 3:
        notes.append("the gain sweep gave too few points; the default gain law is kept")
        gain_codes, gain_factors = base.gain_codes, base.gain_factors
    else:
        grid = np.linspace(codes[0], codes[-1], GAIN_POINTS)
        gain_codes = tuple(round(float(c), 3) for c in grid)
        gain_factors = tuple(
            round(float(f), 4) for f in np.interp(grid, codes, factors / factors[0])
        )
    # The lowest code's gain is 1 by definition (measured in the exposure sweep, not the gain
    # sweep): the steps are judged among the gain sweep's own measurements.
    quantum = _gain_quantum(factors[1:] / factors[0])

    return gain_codes, gain_factors, quantum


def _fit_balance(
    observations: list[Observation], base: Plant, notes: list[str]
) -> dict[str, float]:
    """The red and blue offsets: a channel's gain is proportional to code + offset. Notes when
    a balance did not move the white reference or too few of its levels were usable."""
    offsets = {}
    for name, channel in (("red_balance", 0), ("blue_balance", 2)):
        xs, ratios = [], []
        for level in _levels(observations, "balance"):
            rgb = [o.white_rgb for o in level if o.white_rgb is not None]
            if not rgb:
                continue
            mean = np.mean(rgb, axis=0)
            lin = base.linear(np.clip(mean, 0.0, 255.0))
            if max(mean) > CLIPPED or lin[1] <= 0:
                continue
            xs.append(level[0].settings[name])
            ratios.append(lin[channel] / lin[1])
        offsets[name] = 0.0
        if len(set(xs)) >= 3:
            slope, intercept = np.polyfit(xs, ratios, 1)
            if slope > 0:
                offsets[name] = float(max(intercept / slope, 0.0))
            else:
                notes.append(f"{name} did not move the white reference; offset taken as 0")
        elif any(o.phase == "balance" for o in observations):
            notes.append(f"too few {name} levels were usable; offset taken as 0")
    return offsets


def _as_dict(plant: Plant) -> dict[str, Any]:
    return {name: getattr(plant, name) for name in plant.__dataclass_fields__}


def _gain_quantum(factors: np.ndarray) -> float:
    """The analogue gain's step, when the gain is quantised (0 when it looks continuous).

    ``factors``: the gains measured, in the order of their codes. Quantised, neighbouring codes
    near the bottom give the same gain, then it jumps: two or more of the lowest measured codes
    showing one gain (within ``SAME_GAIN``) mark it, and the
    smallest jump between the distinct gains below 2x is the step, rounded to the nearest
    1/2^n. A gain that rises with every code (the NAO's 1 + code/16) shows no repeats.
    """
    low = factors[factors < 2.0]
    if low.size < 3:
        return 0.0
    repeats = np.abs(np.diff(low)) <= SAME_GAIN * low[:-1]
    if not repeats.any():
        return 0.0
    distinct = np.unique(np.round(low[np.concatenate(([True], ~repeats))], 3))
    jumps = np.diff(distinct)
    jumps = jumps[jumps > SAME_GAIN]
    if not jumps.size:
        return 0.0
    return float(2.0 ** np.round(np.log2(jumps.min())))


def _mismatch(levels: list[list[Observation]], gamma: float, black: float) -> tuple[float, float]:
    """The range of measured over predicted soft-MSV change between neighbouring exposure
    levels, widened by 15 % each way for what one sweep cannot show."""
    ratios = []
    for a, b in itertools.pairwise(levels):
        ea, eb = a[0].settings["exposure"], b[0].settings["exposure"]
        if ea == eb:
            continue
        ha = np.sum([o.histogram for o in a], axis=0)
        hb = np.sum([o.histogram for o in b], axis=0)
        sens = 0.5 * (
            soft_msv_sensitivity(ha, gamma, black) + soft_msv_sensitivity(hb, gamma, black)
        )
        moved = soft_msv(hb) - soft_msv(ha)
        predicted = sens * math.log(eb / ea)
        if abs(predicted) > 0.05:
            ratios.append(moved / predicted)
    if len(ratios) < 2:
        return (0.6, 1.6)
    lo, hi = min(ratios), max(ratios)
    return (round(min(lo * 0.85, 1.0), 3), round(max(hi * 1.15, 1.0), 3))
