"""Sensor model of the simulated NAO camera: scene light in, YUYV bytes out.

The chain is the one inside a CMOS camera module, in this order:

1. **Exposure**: each row integrates the light over its own window (rolling shutter, so mains
   flicker makes bands); motion during the window blurs the image. Exposure time is
   ``exposure / 255`` of the frame period, so ``exposure = 0`` gives a black frame.
2. **Analogue gains**: the global gain (``1 + gain / 16``, so 1x to about 17x) times the red
   and blue channel gains (``red_balance / 64``, ``blue_balance / 64``; 64 is unity).
3. **Noise**: photon shot noise (Poisson, in electrons, so its variance grows with the signal)
   and read noise before the gain, both amplified by it, plus ADC noise after it.
4. **ADC**: 10 bits with a black-level pedestal; light beyond full scale clips, which is how
   whites blow out.
5. **ISP**: black level removed, a gamma tone curve per channel, BT.601 full-range RGB->YUV,
   then contrast (``contrast / 64`` around mid grey), brightness (an offset of
   ``brightness - 128`` on Y), saturation (``saturation / 128``), hue rotation, optional
   sharpening, flips, 4:2:2 chroma subsampling and YUYV packing.

Sensors differ in what a real module adds to that chain, and ``SENSORS`` names the ones the
simulator has (``sim://spl?sensor=NAME``):

``default``
    A clean sensor: the chain above and nothing else. Smooth colours, so a colour table and
    run-length scans see few distinct values and few runs.
``nao-v3``
    What the NAO V3's camera module does to the same light, fitted to HSV statistics measured
    on real NAO V3 frames of an SPL field (carpet H 95-130 peaking near 105, S 45-130,
    V 55-130; ball H 12-29, S 140-255, V 155-255; white lines S below 45, V above 135, pale and
    grey-yellow): spectral crosstalk between the colour channels (low saturation, the carpet's
    hue pulled toward yellow), a weaker blue response (whites grey-yellow under a white balance
    made for the clean sensor), veiling glare from the lens (a share of the frame's mean light
    on every pixel: lifted blacks, low contrast), a soft lens (so a 4 px ball's edge blurs into
    the carpet), chroma filtered across neighbouring pixel pairs by the ISP, and the noise of a
    small pixel: a small full well, more read noise, fixed-pattern column offsets and row
    noise. The result has the distinct colours and short runs that make a full colour table
    miss the cache and scan lines cost more on real frames.
``nao-v3-chroma``
    ``nao-v3`` with, in its 320x240 mode, the chroma noise measured on real NAO V3 frames of
    RoboCup 2009 at that size: twice ``nao-v3``'s, and running down the columns (each row's
    chroma the mean of its own and the row above's) rather than along the rows.

Control ranges are the thesis's (section 4.3): exposure, gain, red and blue chroma, brightness
0-255, contrast 0-127. The sensor's own auto modes (``auto_exposure``, ``auto_gain``,
``auto_white_balance``) behave as the NAO's did in the thesis's Fig. 4.11: the exposure loop
meters the whole frame to a bright mean, and the white balance is grey-world. On a frame that is
mostly green carpet the grey-world gains push red and blue up until the carpet looks grey and
the whites and the yellow goal are blown out.

Noise is drawn as windows of a pool of Gaussian samples made once from the seed, which keeps the
model deterministic for a seed and fast enough for more than 100 frames per second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hal.settings import CameraSettings, ControlInfo

#: Camera controls of the simulated NAO camera: ranges from the thesis (section 4.3).
SIM_CONTROLS: dict[str, ControlInfo] = {
    info.name: info
    for info in (
        ControlInfo("exposure", 0, 255, 1, 100, "1/255 of the frame period"),
        ControlInfo("gain", 0, 255, 1, 16, "analogue gain 1 + gain/16"),
        ControlInfo("red_balance", 0, 255, 1, 64, "red channel gain red_balance/64"),
        ControlInfo("blue_balance", 0, 255, 1, 64, "blue channel gain blue_balance/64"),
        ControlInfo("brightness", 0, 255, 1, 128, "Y offset brightness-128"),
        ControlInfo("contrast", 0, 127, 1, 64, "Y gain contrast/64 around 128"),
        ControlInfo("saturation", 0, 255, 1, 128, "chroma gain saturation/128"),
        ControlInfo("hue", -180, 180, 1, 0, "degrees of chroma rotation"),
        ControlInfo("sharpness", 0, 31, 1, 0, "unsharp-mask strength"),
        ControlInfo("auto_exposure", 0, 1, 1, 1, ""),
        ControlInfo("auto_white_balance", 0, 1, 1, 1, ""),
        ControlInfo("auto_gain", 0, 1, 1, 1, ""),
        ControlInfo("hflip", 0, 1, 1, 0, ""),
        ControlInfo("vflip", 0, 1, 1, 0, ""),
    )
}


def default_settings() -> CameraSettings:
    """The settings the simulated camera powers up with (auto modes on, as a real one)."""
    values = {
        name: bool(info.default) if info.is_boolean else info.default
        for name, info in SIM_CONTROLS.items()
    }
    return CameraSettings(**values)


@dataclass(frozen=True, slots=True)
class SensorParameters:
    """Physical constants of the simulated sensor.

    Attributes
    ----------
    frame_period_s : float
        Time between frames (30 fps).
    max_exposure_fraction : float
        Exposure time at ``exposure = 255`` as a fraction of the frame period.
    sensitivity : float
        Raw DN per unit of scene radiance per second of exposure at unity gain. Chosen so that
        a typical SPL view under the default light is well exposed near exposure 100, gain 16.
    electrons_per_dn : float
        Conversion gain at unity analogue gain (full well = ``adc_max * electrons_per_dn``).
    read_noise_e : float
        Read noise before the amplifier, electrons RMS.
    adc_noise_dn : float
        Noise after the amplifier, DN RMS.
    black_level_dn : int
        Pedestal added before the ADC and removed by the ISP.
    adc_max : int
        Full-scale code of the 10-bit ADC.
    gamma : float
        Exponent of the ISP's tone curve (output = input ** (1 / gamma)).
    rows_blanking : int
        Extra line times per frame beyond the visible rows (sets the rolling-shutter line time).
    colour_matrix : tuple of tuple of float, optional
        Raw channel ``c`` sees ``sum(colour_matrix[c][k] * light[k])``: spectral crosstalk and
        the channels' own responses (None: the identity).
    veiling_glare : float
        Share of the frame's mean light that stray light in the lens adds to every pixel.
    lens_blur : float
        Weight of each neighbour in the optics' 3x3 point spread (0: a sharp lens; 0.25 is
        about a Gaussian of 0.7 px).
    chroma_filter : bool
        The ISP low-passes U and V across neighbouring macropixels (``[1 2 1] / 4``).
    qvga_chroma_noise : tuple of float
        In the 320x240 mode (``scale`` 2): RMS of the noise the ISP adds to U and V, codes
        per pixel pair, fresh per frame, after the horizontal chroma filter ((0, 0): none).
    qvga_chroma_rows : bool
        In the 320x240 mode: U and V of each row are the mean of its own and the row above's
        (as a scaler's line buffer makes them), so chroma noise runs down the columns.
    column_noise_dn : float
        RMS of a fixed offset per column (the column amplifiers' mismatch), DN after the gain.
    row_noise_dn : float
        RMS of a fresh offset per row and frame (supply noise), DN after the gain.
    isp_black_level_dn : int or None
        The pedestal the ISP subtracts before its tone curve (None: all of ``black_level_dn``).
        A module whose ISP leaves it in (0) lifts every black and compresses the picture's
        answer to light: the tone curve sees ``black + signal``.
    gain_law : str
        How the gain control maps to analogue gain: ``"linear"`` (``1 + gain / 16``, the
        NAO's) or ``"reciprocal"`` (``256 / (256 - 0.9 gain)``, the law of imx219-class
        sensors' gain register, 1x to 9.7x).
    gain_quantum : float
        The analogue gain is rounded down to a multiple of this (0: not quantised).
    balance_offset, balance_per_code : float
        A red or blue code ``c`` gives the channel gain ``balance_offset + balance_per_code c``
        (the NAO: ``c / 64``; an offset law such as ``0.25 + 1.75 c / 255`` elsewhere).
    control_delays : tuple of (str, int), optional
        Frames from a write to the first frame exposed with it, per control, for a module whose
        controls do not all take effect together (None: the camera's one delay for all).
    lens_shading : float
        How much of the light the lens brings to the pixel array is lost toward its corners:
        a pixel at ``r`` (its distance from the array's centre over a corner's) gets
        ``1 - lens_shading * r**2`` of it (0: none).
    tint : tuple of float
        Red, green and blue gains of a module whose own white balance is off, before
        everything the controls can change (``TINTS``; (1, 1, 1): none).
    card : str
        The card name the camera reports with this sensor ("": the camera's own, for a model
        of its own sensor): camera control tells cameras apart by it (``[identified_on]``).
    """

    frame_period_s: float = 1.0 / 30.0
    max_exposure_fraction: float = 0.96
    sensitivity: float = 33000.0
    electrons_per_dn: float = 10.0
    read_noise_e: float = 4.0
    adc_noise_dn: float = 0.6
    black_level_dn: int = 16
    adc_max: int = 1023
    gamma: float = 2.2
    rows_blanking: int = 20
    colour_matrix: tuple[tuple[float, float, float], ...] | None = None
    veiling_glare: float = 0.0
    lens_blur: float = 0.0
    chroma_filter: bool = False
    qvga_chroma_noise: tuple[float, float] = (0.0, 0.0)
    qvga_chroma_rows: bool = False
    column_noise_dn: float = 0.0
    row_noise_dn: float = 0.0
    isp_black_level_dn: int | None = None
    gain_law: str = "linear"
    gain_quantum: float = 0.0
    balance_offset: float = 0.0
    balance_per_code: float = 1.0 / 64.0
    control_delays: tuple[tuple[str, int], ...] | None = None
    card: str = ""
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0)
    lens_shading: float = 0.0


#: Named casts for ``sim://spl?tint=NAME`` (or give ``R,G,B`` gains). ``teal`` is the cast of
#: real NAO V3 frames of RoboCup 2009 in Graz: red starved, blue lifted, so the green carpet
#: turns teal (OpenCV hue 90-105), the hall's greys and beiges take the carpet's hue, greyer,
#: the orange ball turns a dull pinkish red and yellow posts olive. The balance controls still
#: act, but a calibration that takes the packaged settings keeps the cast, as those frames did.
TINTS: dict[str, tuple[float, float, float]] = {"none": (1.0, 1.0, 1.0), "teal": (0.5, 0.95, 1.9)}


#: The sensors ``sim://spl?sensor=NAME`` offers (see the module docstring).
SENSORS: dict[str, SensorParameters] = {
    "default": SensorParameters(),
    # Fitted with tests/hal/test_sim_sensor.py::test_nao_v3_colours_match_real_frames: the
    # packaged config's settings on the ``static-ball`` view give the real frames' HSV ranges.
    "nao-v3": SensorParameters(
        sensitivity=50000.0,
        electrons_per_dn=4.0,
        read_noise_e=20.0,
        adc_noise_dn=1.2,
        gamma=2.0,
        colour_matrix=(
            (0.68, 0.19, 0.02),
            (0.06, 0.88, 0.06),
            (0.03, 0.14, 0.624),
        ),
        veiling_glare=0.04,
        lens_blur=0.25,
        chroma_filter=True,
        column_noise_dn=2.0,
        row_noise_dn=1.0,
    ),
    # A camera module unlike the NAO's, for camera control to hold on (issue 12): the ISP
    # leaves the 64-code pedestal (16 in 8 bits) in front of its tone curve, the gain register
    # has the reciprocal law quantised to 1/16, red and blue have an offset law, and exposure
    # takes effect a frame after gain, as imx219-class sensors do.
    "imx219": SensorParameters(
        sensitivity=30000.0,
        black_level_dn=64,
        isp_black_level_dn=0,
        gain_law="reciprocal",
        gain_quantum=1.0 / 16.0,
        balance_offset=0.25,
        balance_per_code=1.75 / 255.0,
        control_delays=(("exposure", 2), ("gain", 1)),
        card="simulated imx219 camera module",
    ),
    # A third module, late where the other two are prompt (issue 31): exposure shows three
    # frames after its write and gain two (a pipelined ISP), the pedestal before the tone
    # curve, and a gain of x1..x8 in steps of 1/16 that is linear in its code.
    "late": SensorParameters(
        sensitivity=30000.0,
        black_level_dn=48,
        isp_black_level_dn=0,
        gain_law="linear8",
        gain_quantum=1.0 / 16.0,
        balance_offset=0.25,
        balance_per_code=1.75 / 255.0,
        control_delays=(("exposure", 3), ("gain", 2)),
        card="simulated late-pipeline camera module",
    ),
}

# ``nao-v3`` in its 320x240 mode with the chroma noise of real NAO V3 frames of RoboCup 2009
# (320x240), measured on the carpet: U and V noise of RMS 2.2 and 1.6 codes, each pixel pair's
# correlated with the row below's (0.46, 0.58), not with the row after that (0.0) and little
# with the next pair's (0.32). ``nao-v3`` gives 1.0 and 1.2, 0.0, 0.6-0.7; these parameters
# give 2.2 and 1.6, 0.47, 0.04-0.14 (tests/hal/test_sim_sensor.py). Not yet ``nao-v3``'s own:
# through it the tinted hall's crowd makes false goals that ``nao-v3`` did not show, even with
# a calibration on its own frames (README, "What the real frames taught the simulator").
SENSORS["nao-v3-chroma"] = replace(
    SENSORS["nao-v3"], qvga_chroma_noise=(2.9, 2.0), qvga_chroma_rows=True
)

#: The lens shading of real NAO V3 frames of RoboCup 2009 (``sim://spl?shading=``): on their
#: carpet (lower half, by eighths of the width) Y falls from 67 in the middle to 59-61 at the
#: side edges (0.89 of it on each of the three fields) and V rises by 2.6-2.9 codes; 0.4 gives
#: 0.87-0.90 and 2.3 on the simulator's carpet through the teal cast. Not yet any sensor's own:
#: through it the tinted hall shows false goals the detectors must first learn to refuse
#: (README, "What the real frames taught the simulator").
REAL_LENS_SHADING = 0.4


#: Gain laws (``SensorParameters.gain_law``): analogue gain of a gain code.
GAIN_LAWS = {
    "linear": lambda code: 1.0 + code / 16.0,
    "reciprocal": lambda code: 256.0 / (256.0 - 0.9 * code),
    "linear8": lambda code: 1.0 + 7.0 * code / 255.0,
}


@dataclass(frozen=True, slots=True)
class RawStatistics:
    """What the sensor's own auto modes meter on each frame.

    Attributes
    ----------
    mean_y : float
        Mean output luma (0-255) over the frame.
    raw_means : numpy.ndarray
        Mean raw linear signal per channel before the channel gains, ``(3,)``.
    """

    mean_y: float
    raw_means: np.ndarray


class SensorModel:
    """Turns a render's radiance into a YUYV frame under given settings.

    Parameters
    ----------
    width, height : int
        Size of the pixel array (what the radiance is rendered at).
    seed : int
        Seed of the noise pool (the model is deterministic for a seed and frame number).
    params : SensorParameters, optional
        Physical constants.
    scale : int, optional
        1: frames of the pixel array's size; 2: the module's half-size mode (a NAO V3's QVGA,
        320x240 of its 640x480 array, as many teams ran it at RoboCup 2009), whose image
        processor averages each 2x2 block of processed pixels before the 4:2:2 encoding (the
        OV7670's down-sampling block, ``SCALING_DCWCTR`` 0x72, averages as it halves), so a
        frame's chroma is shared by two of its own pixels, each two of the array wide; 4: its
        quarter-size mode (QQVGA), 4x4 blocks.
    """

    _POOL_SIZE = 1 << 22
    #: The frame sizes a module gives, as fractions of its pixel array (``scale``).
    SCALES = (1, 2, 4)

    def __init__(
        self,
        width: int,
        height: int,
        seed: int,
        params: SensorParameters | None = None,
        scale: int = 1,
    ) -> None:
        if scale not in self.SCALES or width % (2 * scale) or height % scale:
            raise ValueError(
                f"a {width}x{height} pixel array gives no frames 1/{scale} its size; "
                f"scales: {', '.join(map(str, self.SCALES))}"
            )
        self.width = width
        self.height = height
        self.scale = scale
        #: The delivered frames' size.
        self.frame_width, self.frame_height = width // scale, height // scale
        self.params = params or SensorParameters()
        self.seed = seed
        self._noise_pool = np.random.default_rng(seed).standard_normal(
            max(self._POOL_SIZE, 2 * width * height * 3), dtype=np.float32
        )
        p = self.params
        if p.gain_law not in GAIN_LAWS:
            raise ValueError(f"gain law {p.gain_law!r}; use one of {', '.join(GAIN_LAWS)}")
        codes = np.arange(p.adc_max + 1, dtype=np.float64)
        removed = p.black_level_dn if p.isp_black_level_dn is None else p.isp_black_level_dn
        linear = np.clip((codes - removed) / (p.adc_max - removed), 0.0, 1.0)
        self._tone_lut = (255.0 * linear ** (1.0 / p.gamma)).astype(np.float32)
        self._column_offsets = (
            (np.random.default_rng([seed, 7]).standard_normal(width) * p.column_noise_dn).astype(
                np.float32
            )
            if p.column_noise_dn
            else None
        )
        self._shading = lens_shading(width, height, p.lens_shading) if p.lens_shading else None
        shape = (3, height, width)  # channel-planar, see RenderResult
        self._signal = np.empty(shape, dtype=np.float32)
        self._work = np.empty(shape, dtype=np.float32)
        self._codes = np.empty(shape, dtype=np.uint16)
        self._rgb = np.empty(shape, dtype=np.float32)
        self._gain_table: np.ndarray | None = None

    # --- the controls' physical meaning ---------------------------------------------------

    def exposure_time_s(self, settings: CameraSettings) -> float:
        p = self.params
        return settings.exposure / 255.0 * p.max_exposure_fraction * p.frame_period_s

    def analogue_gain(self, gain: float) -> float:
        """The analogue gain a gain code stands for (``SensorParameters.gain_law``)."""
        p = self.params
        factor = GAIN_LAWS[p.gain_law](gain)
        if p.gain_quantum:
            factor = max(math.floor(factor / p.gain_quantum + 1e-9) * p.gain_quantum, 1.0)
        return factor

    def gain_code(self, factor: float) -> int:
        """The gain code (0..255) whose analogue gain is nearest ``factor``."""
        if self._gain_table is None:
            self._gain_table = np.array([self.analogue_gain(c) for c in range(256)])
        return int(np.argmin(np.abs(self._gain_table - factor)))

    def balance_code(self, gain: float) -> float:
        """The red or blue code of a channel gain (``balance_gain``'s inverse)."""
        return (gain - self.params.balance_offset) / self.params.balance_per_code

    def balance_gain(self, code: float) -> float:
        """The red or blue channel gain a balance code stands for."""
        return self.params.balance_offset + self.params.balance_per_code * code

    def channel_gains(self, settings: CameraSettings) -> np.ndarray:
        """Total analogue gain of the red, green and blue channels, ``(3,)``."""
        a = self.analogue_gain(settings.gain)
        return np.array(
            [
                a * self.balance_gain(settings.red_balance),
                a,
                a * self.balance_gain(settings.blue_balance),
            ],
            dtype=np.float32,
        )

    @property
    def line_time_s(self) -> float:
        return self.params.frame_period_s / (self.height + self.params.rows_blanking)

    # --- stages ---------------------------------------------------------------------------

    def expected_signal(
        self,
        radiance: np.ndarray,
        settings: CameraSettings,
        illuminant: np.ndarray,
        row_factors: np.ndarray | None = None,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """Noise-free linear signal above black level in DN, before clipping.

        ``radiance`` and the result are channel-planar, ``(3, H, W)``.
        """
        p = self.params
        gains = self.channel_gains(settings) * np.float32(
            p.sensitivity * self.exposure_time_s(settings)
        )
        out = np.empty(radiance.shape, dtype=np.float32) if out is None else out
        if p.colour_matrix is None:
            for c in range(3):
                np.multiply(radiance[c], np.float32(illuminant[c] * gains[c]), out=out[c])
        else:
            # Each raw channel sees a mix of the light's channels (crosstalk), then its gain.
            mix = np.asarray(p.colour_matrix, dtype=np.float32) * illuminant[None, :]
            for c in range(3):
                np.multiply(radiance[0], np.float32(mix[c, 0] * gains[c]), out=out[c])
                for k in (1, 2):
                    out[c] += radiance[k] * np.float32(mix[c, k] * gains[c])
        if self._shading is not None:
            out *= self._shading[None]
        if p.veiling_glare:
            # Stray light spreads a share of the whole frame's light evenly over the image.
            for c in range(3):
                out[c] += np.float32(p.veiling_glare * float(out[c, ::8, ::8].mean()))
        if row_factors is not None:
            out *= row_factors[None, :, None]
        return out

    def expose(
        self,
        radiance: np.ndarray,
        settings: CameraSettings,
        illuminant: np.ndarray,
        *,
        frame_index: int,
        frame_start_s: float = 0.0,
        flicker=None,
        blur_px: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[np.ndarray, RawStatistics]:
        """One frame: radiance ``(3, H, W)`` of the pixel array in, YUYV ``(H, 2W)`` uint8 out
        (``H, W``: ``frame_height``, ``frame_width``).

        Parameters
        ----------
        radiance : numpy.ndarray
            Channel-planar scene light relative to the illuminance (``RenderResult.radiance``).
        settings : CameraSettings
            Complete settings in effect for this frame.
        illuminant : numpy.ndarray
            ``(3,)`` light reaching the sensor from a white surface: intensity times colour.
        frame_index : int
            Selects this frame's noise (deterministic per seed and index).
        frame_start_s : float
            Start of the first row's exposure, seconds (phase of the flicker).
        flicker : Flicker, optional
            Mains flicker of the light.
        blur_px : tuple of float
            Image motion ``(du, dv)`` in pixels during one frame period; the blur length is
            that times the exposure time over the frame period.
        """
        p = self.params
        t_exp = self.exposure_time_s(settings)
        rows = (
            flicker.row_factors(frame_start_s, t_exp, self.height, self.line_time_s)
            if flicker is not None
            else None
        )
        if any(abs(b) >= 1.0 for b in blur_px):
            fraction = t_exp / p.frame_period_s
            radiance = motion_blur(radiance, blur_px[0] * fraction, blur_px[1] * fraction)
        signal = self.expected_signal(radiance, settings, illuminant, rows, out=self._signal)
        if p.tint != (1.0, 1.0, 1.0):
            signal *= np.asarray(p.tint, dtype=np.float32)[:, None, None]
        if p.lens_blur:
            _soften(signal, p.lens_blur, self._work)

        # Noise variance in DN^2: gain^2 * (shot + read^2) / e_per_dn^2 + adc^2, where the
        # shot term in electrons is signal / gain * e_per_dn. Computed in place in
        # preallocated planes: at this size fresh temporaries cost more than the arithmetic.
        gains = self.channel_gains(settings)
        e = p.electrons_per_dn
        noise = self._noise((3, self.height, self.width), frame_index)
        noisy = self._work
        for c in range(3):
            n = noisy[c]
            np.multiply(signal[c], np.float32(gains[c] / e), out=n)
            n += np.float32((gains[c] * p.read_noise_e / e) ** 2 + p.adc_noise_dn**2)
            np.sqrt(n, out=n)
            n *= noise[c]
            n += signal[c]
        noisy += np.float32(p.black_level_dn + 0.5)
        if self._column_offsets is not None:
            noisy += self._column_offsets
        if p.row_noise_dn:
            rng = np.random.default_rng([self.seed, frame_index, 11])  # a fresh draw per frame
            rows_noise = rng.standard_normal(self.height, dtype=np.float32)
            noisy += (rows_noise * np.float32(p.row_noise_dn))[None, :, None]
        np.clip(noisy, 0.0, p.adc_max, out=noisy)
        np.copyto(self._codes, noisy, casting="unsafe")  # truncation: the ADC's quantisation
        rgb = np.take(self._tone_lut, self._codes, out=self._rgb)  # (3, H, W), 0..255

        raw_means = signal[:, ::8, ::8].reshape(3, -1).mean(axis=1) / np.maximum(gains, 1e-6)
        yuyv, mean_y = self._isp(rgb, settings, frame_index)
        return yuyv, RawStatistics(mean_y, raw_means)

    def _noise(self, shape: tuple[int, ...], *key: int) -> np.ndarray:
        """Unit Gaussian noise of ``shape``: a window of the pool, placed by the seed and
        ``key`` (the frame's index; the chroma's noise adds a number of its own)."""
        n = math.prod(shape)
        rng = np.random.default_rng([self.seed, *key])
        offset = int(rng.integers(0, self._noise_pool.size - n))
        return self._noise_pool[offset : offset + n].reshape(shape)

    def _isp(
        self, rgb: np.ndarray, settings: CameraSettings, frame_index: int = 0
    ) -> tuple[np.ndarray, float]:
        if self.scale > 1:  # the scaler: each frame pixel the mean of a block of the array's
            k = self.scale
            rgb = rgb.reshape(3, self.frame_height, k, self.frame_width, k).mean(axis=(2, 4))
        r, g, b = rgb
        y = 0.299 * r + 0.587 * g + 0.114 * b
        # 4:2:2: chroma of each horizontal pixel pair from its mean (the conversion is linear).
        yp = 0.5 * (y[:, 0::2] + y[:, 1::2])
        u = 0.282 * (b[:, 0::2] + b[:, 1::2]) - 0.564 * yp
        v = 0.3565 * (r[:, 0::2] + r[:, 1::2]) - 0.713 * yp

        p = self.params
        if p.chroma_filter:
            u, v = _low_pass_rows(u), _low_pass_rows(v)
        if self.scale == 2 and p.qvga_chroma_noise != (0.0, 0.0):
            noise = self._noise((2, *u.shape), frame_index, 13)
            u = u + noise[0] * np.float32(p.qvga_chroma_noise[0])
            v = v + noise[1] * np.float32(p.qvga_chroma_noise[1])
        if self.scale == 2 and p.qvga_chroma_rows:
            u, v = _mean_with_row_above(u), _mean_with_row_above(v)
        sat = settings.saturation / 128.0
        if settings.hue:
            h = math.radians(settings.hue)
            c, s = math.cos(h), math.sin(h)
            u, v = sat * (c * u - s * v), sat * (s * u + c * v)
        elif sat != 1.0:
            u *= np.float32(sat)
            v *= np.float32(sat)
        contrast = settings.contrast / 64.0
        offset = 128.0 * (1.0 - contrast) + (settings.brightness - 128)
        y *= np.float32(contrast)
        y += np.float32(offset + 0.5)
        if settings.sharpness:
            y = _sharpen(y, settings.sharpness / 16.0)
        if settings.hflip or settings.vflip:
            flip = (
                slice(None, None, -1 if settings.vflip else 1),
                slice(None, None, -1 if settings.hflip else 1),
            )
            y, u, v = y[flip], u[flip], v[flip]

        out = np.empty((self.frame_height, 2 * self.frame_width), dtype=np.uint8)
        out[:, 0::2] = _to_byte(y)
        out[:, 1::4] = _to_byte(u + np.float32(128.5))
        out[:, 3::4] = _to_byte(v + np.float32(128.5))
        mean_y = float(out[::8, 0::16].mean())
        return out, mean_y


def lens_shading(width: int, height: int, loss: float) -> np.ndarray:
    """The share ``(height, width)`` float32 of the light a lens brings to each pixel of an
    array, losing ``loss`` of it at the corners (``SensorParameters.lens_shading``)."""
    y, x = np.ogrid[0:height, 0:width]
    r2 = ((x - (width - 1) / 2) ** 2 + (y - (height - 1) / 2) ** 2) / (
        (width / 2) ** 2 + (height / 2) ** 2
    )
    return (1.0 - loss * r2).astype(np.float32)


def _to_byte(a: np.ndarray) -> np.ndarray:
    """Round-half-up already added by the caller; clip and truncate to bytes."""
    return np.clip(a, 0.0, 255.0).astype(np.uint8)


def _low_pass_rows(a: np.ndarray) -> np.ndarray:
    """``[1 2 1] / 4`` along each row, the ends repeated."""
    out = a * np.float32(0.5)
    out[:, 1:] += a[:, :-1] * np.float32(0.25)
    out[:, :-1] += a[:, 1:] * np.float32(0.25)
    out[:, 0] += a[:, 0] * np.float32(0.25)
    out[:, -1] += a[:, -1] * np.float32(0.25)
    return out


def _mean_with_row_above(a: np.ndarray) -> np.ndarray:
    """Each row the mean of itself and the row above (the first row as it is)."""
    out = a.copy()
    out[1:] += a[:-1]
    out[1:] *= np.float32(0.5)
    return out


def _soften(planes: np.ndarray, weight: float, work: np.ndarray) -> None:
    """A lens's point spread on planar ``(3, H, W)`` light, in place: ``[w, 1 - 2w, w]``
    horizontally then vertically (``work``: a scratch array of the same shape)."""
    centre, side = np.float32(1.0 - 2.0 * weight), np.float32(weight)
    for axis in (2, 1):
        np.multiply(planes, centre, out=work)
        ahead = [slice(None)] * 3
        behind = [slice(None)] * 3
        ahead[axis], behind[axis] = slice(1, None), slice(None, -1)
        work[tuple(ahead)] += planes[tuple(behind)] * side
        work[tuple(behind)] += planes[tuple(ahead)] * side
        edge = [slice(None)] * 3
        for end in (0, -1):
            edge[axis] = end
            work[tuple(edge)] += planes[tuple(edge)] * side
        planes[:] = work


def _sharpen(y: np.ndarray, amount: float) -> np.ndarray:
    blurred = y.copy()
    blurred[1:-1, 1:-1] = (
        y[:-2, 1:-1] + y[2:, 1:-1] + y[1:-1, :-2] + y[1:-1, 2:] + 4.0 * y[1:-1, 1:-1]
    ) / 8.0
    return y + np.float32(amount) * (y - blurred)


def _box_blur(a: np.ndarray, length: float, axis: int) -> np.ndarray:
    n = round(abs(length))
    if n < 2:
        return a
    pad = [(0, 0)] * a.ndim
    pad[axis] = (n // 2 + 1, n - n // 2)
    c = np.cumsum(np.pad(a, pad, mode="edge"), axis=axis, dtype=np.float32)
    size = a.shape[axis]
    hi = np.take(c, np.arange(n + 1, n + 1 + size), axis=axis)
    lo = np.take(c, np.arange(1, 1 + size), axis=axis)
    return (hi - lo) / np.float32(n)


def motion_blur(radiance: np.ndarray, du: float, dv: float) -> np.ndarray:
    """Box blur of planar ``(3, H, W)`` radiance along the image motion: ``du`` pixels
    horizontally, ``dv`` vertically.

    Separable (horizontal then vertical), which is exact for motion along one axis and a fair
    approximation of a diagonal streak.
    """
    return _box_blur(_box_blur(radiance, du, axis=2), dv, axis=1)


# --- the camera's own auto modes ---------------------------------------------------------------

#: Mean luma the sensor's auto exposure aims for over the whole frame. Metering the whole frame
#: bright is what blows out the whites when most of the view is dark green carpet.
AUTO_EXPOSURE_TARGET_Y = 150.0
#: Fraction of the remaining error corrected per frame by the auto modes.
AUTO_SPEED = 0.6


def auto_update(
    model: SensorModel, settings: CameraSettings, stats: RawStatistics
) -> dict[str, int]:
    """The camera firmware's next control values after a frame, for the auto modes switched on.

    Returns only the controls an active auto mode changes.
    """
    changes: dict[str, int] = {}
    if settings.auto_exposure or settings.auto_gain:
        # Luma is gamma-encoded: the linear exposure ratio is the luma ratio to the gamma.
        error = AUTO_EXPOSURE_TARGET_Y / max(stats.mean_y, 1.0)
        ratio = error ** (model.params.gamma * AUTO_SPEED)
        ratio = min(max(ratio, 0.25), 4.0)
        exposure, gain = settings.exposure, settings.gain
        total = max(exposure, 1) * model.analogue_gain(gain) * ratio
        if settings.auto_exposure:
            # Exposure before gain (less noise); with auto gain too, gain only past 255.
            gain_now = 1.0 if settings.auto_gain else model.analogue_gain(gain)
            exposure = round(min(max(total / gain_now, 1.0), 255.0))
            changes["exposure"] = exposure
        if settings.auto_gain:
            needed = total / max(exposure, 1)
            changes["gain"] = model.gain_code(needed)
    if settings.auto_white_balance:
        r, g, b = (float(x) for x in stats.raw_means)
        for name, channel, current in (
            ("red_balance", r, settings.red_balance),
            ("blue_balance", b, settings.blue_balance),
        ):
            # Grey world: this channel's mean is made green's.
            target = model.balance_code(g / max(channel, 1e-6))
            value = current + AUTO_SPEED * (target - current)
            changes[name] = round(min(max(value, 0.0), 255.0))
    return changes
