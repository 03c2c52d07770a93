"""The camera as the loops see it: a model identified from its frames (``camctl identify``).

A camera turns scene light into luma through its controls and its ISP. What the loops need of
that chain, and what ``camera_ctl.identify`` measures, is:

* **delays**: frames from a write to the first frame that shows it, per control (an imx219-class
  sensor takes gain a frame before exposure);
* **tone curve**: luma ``Y = 255 (b + (1 - b) s) ** (1 / gamma)`` of the linear signal ``s``
  (0..1 of full scale), with ``b`` the black level the ISP leaves in front of the curve. A
  camera that leaves its pedestal in (``b`` > 0) lifts every black and answers a change of
  light with a smaller change of luma; ratios of luma are meaningless there, ratios of
  ``linear(Y)`` are not;
* **gain response**: the analogue gain of each gain code, as measured points (``gain_codes``,
  ``gain_factors``), and the quantum the gain is rounded to, if any;
* **red/blue response**: a channel gain proportional to ``code + offset`` (0 for the NAO's
  ``code / 64``; 36.4 for a ``0.25 + 1.75 code / 255`` law);
* **flicker**: the frequency and depth of the light's modulation seen in the rows, and the
  exposure time of one exposure code, which the modulation's fading with exposure gives (rows
  exposed for whole periods of the light show none: ``camera_ctl.exposure`` exposes so);
* **mismatch**: the range of the ratio between the MSV change the frame's histogram predicts and
  the one the camera shows; the design must hold over it.

Exposure time is taken to be proportional to its code (every sensor counts it in lines).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, overload

import numpy as np

from camera_ctl.errors import ModelFileError
from common.atomic import atomic_write
from common.datafile import from_table, parse_toml, toml_document

FORMAT_NAME = "humanoid-vision-plant"
#: Points of the measured gain response.
GAIN_POINTS = 9
BALANCE_CONTROLS = ("red_balance", "blue_balance")

_DEFAULT_GAIN_CODES = tuple(float(c) for c in np.linspace(0.0, 255.0, GAIN_POINTS))


@dataclass(frozen=True, slots=True)
class Plant:
    """A camera's model (see the module docstring). The defaults are the simulated NAO camera
    before identification: one frame of delay, gamma 2.2, no black level, gain ``1 + code/16``.

    Attributes
    ----------
    exposure_delay, gain_delay, balance_delay : int
        Frames from a write to the first frame exposed with it.
    gamma : float
        Exponent of the tone curve.
    black_level : float
        ``b``: the linear level (0..1 of full scale) the ISP leaves at black.
    gain_codes, gain_factors : tuple of float
        The gain response: analogue gain (1 at the lowest code) at each of ``GAIN_POINTS``
        codes; linear in between, and extrapolated from the end segments.
    gain_quantum : float
        The analogue gain steps seen (0: none found).
    red_offset, blue_offset : float
        Channel gain proportional to ``code + offset``.
    flicker_hz, flicker_depth : float
        The light's modulation (0: none seen): its frequency, twice the mains', and its depth,
        peak over mean, as a row exposed for an instant sees it.
    exposure_unit_s : float
        Seconds of exposure per exposure code (0: not known). With ``flicker_hz``, the exposure
        loop prefers whole periods of the light (``flicker_free``).
    mismatch : tuple of float
        Range of measured over predicted MSV change.
    """

    exposure_delay: int = 1
    gain_delay: int = 1
    balance_delay: int = 1
    gamma: float = 2.2
    black_level: float = 0.0
    gain_codes: tuple[float, ...] = _DEFAULT_GAIN_CODES
    gain_factors: tuple[float, ...] = tuple((c + 16.0) / 16.0 for c in _DEFAULT_GAIN_CODES)
    gain_quantum: float = 0.0
    red_offset: float = 0.0
    blue_offset: float = 0.0
    flicker_hz: float = 0.0
    flicker_depth: float = 0.0
    exposure_unit_s: float = 0.0
    mismatch: tuple[float, float] = (0.6, 1.6)

    @property
    def flicker_period_codes(self) -> float:
        """Exposure codes per period of the light's flicker (0: no flicker known, or no
        exposure unit to count it in)."""
        return period_codes(self.flicker_hz, self.exposure_unit_s)

    @property
    def delay_frames(self) -> int:
        """The exposure loop's delay: the later of exposure's and gain's."""
        return max(self.exposure_delay, self.gain_delay)

    # --- tone curve ------------------------------------------------------------------------

    @overload
    def linear(self, luma: float) -> float: ...

    @overload
    def linear(self, luma: np.ndarray) -> np.ndarray: ...

    def linear(self, luma: float | np.ndarray) -> float | np.ndarray:
        """The linear signal ``s`` (0..1, black removed) of luma values (float or array)."""
        s = linear_signal(luma, self.gamma, self.black_level)
        return float(s) if np.ndim(s) == 0 else s

    @overload
    def luma(self, signal: float) -> float: ...

    @overload
    def luma(self, signal: np.ndarray) -> np.ndarray: ...

    def luma(self, signal: float | np.ndarray) -> float | np.ndarray:
        """Luma of linear signal ``s`` (``linear``'s inverse, clipped to 0..255)."""
        s = np.clip(np.asarray(signal, dtype=np.float64), 0.0, 1.0)
        y = 255.0 * (self.black_level + (1.0 - self.black_level) * s) ** (1.0 / self.gamma)
        return float(y) if np.ndim(y) == 0 else y

    # --- control responses -----------------------------------------------------------------

    def gain_factor(self, code: float) -> float:
        """Analogue gain of a gain code (relative to the lowest measured code)."""
        codes, factors = self.gain_codes, self.gain_factors
        if code <= codes[0]:
            i = 0
        elif code >= codes[-1]:
            i = len(codes) - 2
        else:
            return float(np.interp(code, codes, factors))
        slope = (factors[i + 1] - factors[i]) / max(codes[i + 1] - codes[i], 1e-9)
        return max(factors[i] + slope * (code - codes[i]), 1e-3)

    def log_total_exposure(self, exposure: float, gain: float) -> float:
        """ln of exposure code (at least 1) times analogue gain."""
        return math.log(max(exposure, 1.0) * self.gain_factor(gain))

    def balance_offset(self, control: str) -> float:
        return self.red_offset if control == "red_balance" else self.blue_offset

    def log_balance(self, control: str, code: float) -> float:
        """ln of the channel gain a red or blue code stands for (up to a constant)."""
        return math.log(max(code + self.balance_offset(control), 1e-3))

    def balance_code(self, control: str, log_gain: float) -> float:
        """``log_balance``'s inverse."""
        return math.exp(log_gain) - self.balance_offset(control)


def period_codes(light_hz: float, exposure_unit_s: float) -> float:
    """Exposure codes per period of a light flickering at ``light_hz`` (twice the mains), for
    codes of ``exposure_unit_s`` seconds; 0 when either is not known (0)."""
    if light_hz <= 0.0 or exposure_unit_s <= 0.0:
        return 0.0
    return 1.0 / (light_hz * exposure_unit_s)


def linear_signal(luma: float | np.ndarray, gamma: float, black_level: float) -> np.ndarray:
    """The linear signal ``s`` (0..1 of full scale, black level removed) of luma values under
    the tone curve ``Y = 255 (b + (1 - b) s) ** (1 / gamma)``: the one place that inverts it
    (``Plant.linear``, ``camera_ctl.stats.linear_level``)."""
    level = (np.clip(np.asarray(luma, dtype=np.float64), 0.0, 255.0) / 255.0) ** gamma
    return np.maximum(level - black_level, 0.0) / (1.0 - black_level)


def check_plant(plant: Plant, source: str) -> Plant:
    """``plant`` if it describes a camera a loop can run on, else ``ModelFileError``."""
    problems = []
    if min(plant.exposure_delay, plant.gain_delay, plant.balance_delay) < 1:
        problems.append("delays are at least 1 frame")
    if not 1.0 <= plant.gamma <= 4.0:
        problems.append(f"gamma {plant.gamma} is outside 1..4")
    if not 0.0 <= plant.black_level < 0.5:
        problems.append(f"black_level {plant.black_level} is outside 0..0.5")
    if np.any(np.diff(plant.gain_codes) <= 0) or np.any(np.diff(plant.gain_factors) < 0):
        problems.append("gain_codes must rise and gain_factors must not fall")
    if min(plant.gain_factors) <= 0:
        problems.append("gain_factors are positive")
    if plant.flicker_hz < 0 or not 0.0 <= plant.flicker_depth <= 1.0:
        problems.append("flicker_hz is at least 0 and flicker_depth within 0..1")
    if not 0.0 <= plant.exposure_unit_s < 1.0:
        problems.append(f"exposure_unit_s {plant.exposure_unit_s} is outside 0..1 s")
    if not 0 < plant.mismatch[0] <= 1.0 <= plant.mismatch[1]:
        problems.append(f"mismatch {list(plant.mismatch)} must hold 1 and be positive")
    if problems:
        raise ModelFileError(f"{source}: not a camera model: {'; '.join(problems)}")
    return plant


def plant_from_table(table: Mapping[str, Any], where: str, source: str) -> Plant:
    return check_plant(from_table(Plant, table, where, source, error=ModelFileError), source)


def plant_table(plant: Plant) -> dict[str, Any]:
    values = dataclasses.asdict(plant)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}


IDENTITY_KEYS = ("backend", "card", "driver")


def camera_identity(info: Any) -> tuple[str, str, str]:
    """A camera's ``(backend, card, kernel driver)`` from its ``hal.CameraInfo``: what a
    tuning's ``identified_on`` is compared with."""
    return (info.driver, info.card, info.kernel_driver)


def identity_table(identity: tuple[str, str, str]) -> tuple[str, dict[str, str], str]:
    """The ``[identified_on]`` table of a tuning or camera model file."""
    return ("identified_on", dict(zip(IDENTITY_KEYS, identity, strict=True)), "")


def identity_from_table(table: Any, source: str) -> tuple[str, str, str] | None:
    """An ``[identified_on]`` table read back (None when there is none)."""
    if table is None:
        return None
    if (
        not isinstance(table, dict)
        or set(table) - set(IDENTITY_KEYS)
        or not all(isinstance(table.get(k, ""), str) for k in IDENTITY_KEYS)
        or not table.get("backend")
    ):
        raise ModelFileError(
            f"{source}: identified_on: a table of strings backend (sim, nao, uvc), card, driver"
        )
    return (table["backend"], table.get("card", ""), table.get("driver", ""))


def save_plant(
    plant: Plant,
    path: str | Path,
    comment: str = "",
    identified_on: tuple[str, str, str] | None = None,
) -> None:
    """Write a plant file (``camctl identify``), atomically; ``identified_on`` is the camera's
    ``(backend, card, kernel driver)``, which ``camctl tune`` carries into the tuning."""
    tables = [] if identified_on is None else [identity_table(identified_on)]
    text = toml_document(
        {"format": FORMAT_NAME, "version": 1},
        [*tables, ("plant", plant_table(plant), "")],
        comments=["Camera model (written by camctl identify).", *comment.splitlines()],
    )
    atomic_write(path, text.encode())


def load_plant(path: str | Path) -> Plant:
    return read_plant_file(path)[0]


def read_plant_file(path: str | Path) -> tuple[Plant, tuple[str, str, str] | None]:
    """A plant file's model, and the camera it was identified on (None if it does not say)."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ModelFileError(f"{path}: cannot read ({exc.strerror})") from None
    data = parse_toml(text, str(path), ModelFileError)
    if data.pop("format", None) != FORMAT_NAME:
        raise ModelFileError(
            f'{path}: not a camera model file (expected format = "{FORMAT_NAME}"; '
            "camctl identify writes one)"
        )
    data.pop("version", None)
    identified_on = identity_from_table(data.pop("identified_on", None), str(path))
    if set(data) != {"plant"}:
        raise ModelFileError(
            f"{path}: a camera model file holds a [plant] table (and [identified_on])"
        )
    return plant_from_table(data["plant"], "plant", str(path)), identified_on
