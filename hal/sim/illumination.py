"""The hall's light: its colour (from the colour temperature) and its mains flicker.

Colour: Planck's law integrated against Gaussian approximations of a CMOS sensor's red, green
and blue channel responses, normalised to the green channel, so "intensity" means the light
the green channel sees (close to what a lux meter reads). The sensor's own response is folded
in: at the reference temperature the raw red and blue channels read ``RAW_RED_AT_REFERENCE`` and
``RAW_BLUE_AT_REFERENCE`` of green for a white surface, as uncorrected sensors do, so white
balance always has work to do.

Flicker: lamps on mains AC pulse at twice the mains frequency. A rolling-shutter sensor exposes
each row over a slightly later window, so flicker shows as horizontal bands unless the exposure
time is a whole number of flicker periods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

#: Colour temperature (K) at which the raw red/green and blue/green ratios below hold.
REFERENCE_TEMPERATURE_K = 5000.0
RAW_RED_AT_REFERENCE = 0.62
RAW_BLUE_AT_REFERENCE = 0.72

# Channel responses: centre wavelength and width (nm), typical of a Bayer CMOS sensor.
_CHANNELS_NM = ((600.0, 38.0), (535.0, 40.0), (460.0, 32.0))


def _planck(wavelength_nm: np.ndarray, temperature_k: float) -> np.ndarray:
    h, c, k = 6.62607015e-34, 2.99792458e8, 1.380649e-23
    lam = wavelength_nm * 1e-9
    return 1.0 / (lam**5 * (np.exp(h * c / (lam * k * temperature_k)) - 1.0))


@lru_cache(maxsize=64)
def _channel_response(temperature_k: float) -> tuple[float, float, float]:
    lam = np.linspace(380.0, 720.0, 341)
    spectrum = _planck(lam, temperature_k)
    return tuple(
        float(np.sum(spectrum * np.exp(-0.5 * ((lam - mu) / sigma) ** 2)))
        for mu, sigma in _CHANNELS_NM
    )


def illuminant_rgb(temperature_k: float) -> np.ndarray:
    """Raw sensor response to a white surface under a blackbody of ``temperature_k``.

    Returns
    -------
    numpy.ndarray
        ``(3,)`` float32, green = 1. Lower temperatures (warm, 3000 K) raise red and lower blue.
    """
    if not 1500.0 <= temperature_k <= 15000.0:
        raise ValueError(f"colour temperature {temperature_k} K is outside 1500..15000 K")
    r, g, b = _channel_response(float(temperature_k))
    r0, g0, b0 = _channel_response(REFERENCE_TEMPERATURE_K)
    red = RAW_RED_AT_REFERENCE * (r / g) / (r0 / g0)
    blue = RAW_BLUE_AT_REFERENCE * (b / g) / (b0 / g0)
    rgb = np.array([red, 1.0, blue])
    return rgb.astype(np.float32)


@dataclass(frozen=True, slots=True)
class Flicker:
    """Mains flicker of the lamps.

    Attributes
    ----------
    depth : float
        Modulation depth, 0 (steady light) to 1 (light goes dark at every zero crossing).
    mains_hz : float
        50 or 60; the light pulses at twice this.
    """

    depth: float = 0.0
    mains_hz: float = 50.0

    def row_factors(
        self, frame_start_s: float, exposure_s: float, rows: int, line_time_s: float
    ) -> np.ndarray:
        """Mean light over each row's exposure window, relative to the mean light.

        Light ``L(t) = 1 + depth * cos(2 pi * 2 f t)``; row ``r`` integrates it over
        ``[start + r * line_time, start + r * line_time + exposure]``.
        """
        if self.depth == 0.0:
            return np.ones(rows, dtype=np.float32)
        omega = 2.0 * math.pi * 2.0 * self.mains_hz
        start = frame_start_s + line_time_s * np.arange(rows)
        if exposure_s <= 0.0:
            mean = np.cos(omega * start)
        else:
            mean = (np.sin(omega * (start + exposure_s)) - np.sin(omega * start)) / (
                omega * exposure_s
            )
        return (1.0 + self.depth * mean).astype(np.float32)
