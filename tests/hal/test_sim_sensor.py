"""The sensor model acts as a real sensor does. Measured on the output bytes, through noise."""

from __future__ import annotations

import numpy as np
import pytest

import hal
from hal.sim.illumination import Flicker, illuminant_rgb
from hal.sim.scene import Material
from hal.sim.sensor import REAL_LENS_SHADING, SensorModel, SensorParameters, default_settings

W, H = 64, 48
NEUTRAL = default_settings().replace(
    auto_exposure=False,
    auto_gain=False,
    auto_white_balance=False,
    exposure=150,
    gain=0,
    red_balance=64,
    blue_balance=64,
)
WHITE_LIGHT = np.ones(3, dtype=np.float32)


def grey(level: float) -> np.ndarray:
    return np.full((3, H, W), level, dtype=np.float32)


def expose(model: SensorModel, settings, radiance, index=0, light=WHITE_LIGHT):
    yuyv, _ = model.expose(radiance, settings, light, frame_index=index)
    return yuyv[:, 0::2].astype(float), yuyv[:, 1::4].astype(float), yuyv[:, 3::4].astype(float)


@pytest.fixture
def linear_model():
    """A sensor whose tone curve is the identity, so output luma is proportional to signal."""
    return SensorModel(W, H, seed=1, params=SensorParameters(gamma=1.0))


def test_doubling_exposure_doubles_the_unclipped_signal(linear_model):
    y1, _, _ = expose(linear_model, NEUTRAL.replace(exposure=75), grey(0.5))
    y2, _, _ = expose(linear_model, NEUTRAL.replace(exposure=150), grey(0.5))
    assert 20 < y1.mean() < 100  # far from black and from clipping
    assert y2.mean() / y1.mean() == pytest.approx(2.0, rel=0.03)


def test_more_gain_at_the_same_brightness_means_more_noise(linear_model):
    low = NEUTRAL.replace(exposure=160, gain=0)  # 1x gain
    high = NEUTRAL.replace(exposure=20, gain=112)  # 8x gain, 1/8 the light
    y_low, _, _ = expose(linear_model, low, grey(0.4))
    y_high, _, _ = expose(linear_model, high, grey(0.4))
    assert y_high.mean() == pytest.approx(y_low.mean(), rel=0.05)
    assert y_high.var() > 3.0 * y_low.var()


def test_shot_noise_variance_grows_with_the_signal(linear_model):
    dark, _, _ = expose(linear_model, NEUTRAL, grey(0.05))
    bright, _, _ = expose(linear_model, NEUTRAL, grey(0.4))
    assert bright.var() > 2.0 * dark.var()


def test_red_balance_moves_v_and_hardly_y():
    model = SensorModel(W, H, seed=2)
    y0, u0, v0 = expose(model, NEUTRAL, grey(0.3))
    y1, u1, v1 = expose(model, NEUTRAL.replace(red_balance=128), grey(0.3))
    dv, dy, du = v1.mean() - v0.mean(), y1.mean() - y0.mean(), u1.mean() - u0.mean()
    assert dv > 15
    # BT.601: a change of R' alone moves Y by 0.299 dR' and V by 0.713 * 0.701 dR'.
    assert dy / dv == pytest.approx(0.299 / (0.713 * 0.701), abs=0.08)
    assert abs(du) < 0.5 * dv


def test_blue_balance_moves_u():
    model = SensorModel(W, H, seed=2)
    _, u0, _ = expose(model, NEUTRAL, grey(0.3))
    _, u1, _ = expose(model, NEUTRAL.replace(blue_balance=128), grey(0.3))
    assert u1.mean() - u0.mean() > 15


def test_bright_light_clips_at_full_scale():
    model = SensorModel(W, H, seed=3)
    at_max = NEUTRAL.replace(exposure=255, gain=255)
    y, _, _ = expose(model, at_max, grey(0.8))
    assert y.min() == 255


def test_zero_exposure_is_black():
    model = SensorModel(W, H, seed=3)
    y, _, _ = expose(model, NEUTRAL.replace(exposure=0), grey(0.8))
    assert y.mean() < 3


def test_brightness_offsets_and_contrast_scales_luma(linear_model):
    y0, _, _ = expose(linear_model, NEUTRAL, grey(0.2))
    y_up, _, _ = expose(linear_model, NEUTRAL.replace(brightness=148), grey(0.2))
    assert y_up.mean() - y0.mean() == pytest.approx(20, abs=0.6)
    y_c, _, _ = expose(linear_model, NEUTRAL.replace(contrast=32), grey(0.2))
    assert y_c.mean() - 128 == pytest.approx(0.5 * (y0.mean() - 128), abs=0.6)


def test_saturation_zero_makes_grey():
    model = SensorModel(W, H, seed=4)
    colourful = np.zeros((3, H, W), dtype=np.float32)
    colourful[0] = 0.5
    _, u, v = expose(model, NEUTRAL.replace(saturation=0), colourful)
    assert abs(u.mean() - 128) < 1 and abs(v.mean() - 128) < 1


def test_warm_light_is_red_and_cool_light_blue():
    warm, cool = illuminant_rgb(3000), illuminant_rgb(6500)
    assert warm[0] > cool[0] and warm[2] < cool[2]
    assert warm[1] == cool[1] == 1.0


def test_frames_are_deterministic_per_seed_and_index():
    a = SensorModel(W, H, seed=5)
    b = SensorModel(W, H, seed=5)
    c = SensorModel(W, H, seed=6)
    fa, _ = a.expose(grey(0.2), NEUTRAL, WHITE_LIGHT, frame_index=3)
    fb, _ = b.expose(grey(0.2), NEUTRAL, WHITE_LIGHT, frame_index=3)
    fc, _ = c.expose(grey(0.2), NEUTRAL, WHITE_LIGHT, frame_index=3)
    fd, _ = a.expose(grey(0.2), NEUTRAL, WHITE_LIGHT, frame_index=4)
    assert np.array_equal(fa, fb)
    assert not np.array_equal(fa, fc)
    assert not np.array_equal(fa, fd)


def test_flicker_makes_bands_unless_exposure_is_whole_flicker_periods():
    flicker = Flicker(depth=0.5, mains_hz=50.0)
    banded = flicker.row_factors(0.0, 0.004, 480, 1 / 30 / 500)
    steady = flicker.row_factors(0.0, 0.010, 480, 1 / 30 / 500)  # one 100 Hz period
    assert banded.max() - banded.min() > 0.3
    assert np.allclose(steady, 1.0, atol=1e-5)


_MANUAL = {
    "gain": 0,
    "red_balance": 64,
    "blue_balance": 64,
    "brightness": 128,
    "contrast": 64,
    "saturation": 128,
    "hue": 0,
    "sharpness": 0,
    "hflip": False,
    "vflip": False,
}


@pytest.mark.parametrize("delay", [1, 2])
def test_a_control_write_shows_after_the_configured_delay(delay, open_manual):
    camera = open_manual(f"sim://spl?scenario=lighting-step&delay={delay}")
    for _ in range(delay + 1):
        before = camera.capture()
    camera.apply({"exposure": before.settings.exposure // 2})
    after = [camera.capture() for _ in range(delay + 1)]
    darker = [f.luma.mean() < 0.85 * before.luma.mean() for f in after]
    halved = [f.settings.exposure == before.settings.exposure // 2 for f in after]
    assert darker == halved == [False] * (delay - 1) + [True, True]


def test_the_imx219_module_takes_gain_a_frame_before_exposure(open_manual):
    camera = open_manual("sim://spl?scenario=lighting-step&sensor=imx219&flicker=0")
    for _ in range(3):
        before = camera.capture()
    camera.apply({"exposure": before.settings.exposure // 2})
    exposure_step = [camera.capture().luma.mean() for _ in range(3)]
    camera.apply({"gain": 200})
    gain_step = [camera.capture().luma.mean() for _ in range(3)]
    base = before.luma.mean()
    assert [y < base - 3 for y in exposure_step] == [False, True, True]
    assert [y > exposure_step[-1] + 3 for y in gain_step] == [True, True, True]


def test_a_v4l2_style_camera_reports_what_was_written_not_what_exposed(open_manual):
    camera = open_manual("sim://spl?scenario=white-card&sensor=imx219&report=written")
    camera.capture()
    camera.apply({"exposure": 40})
    shown = camera.capture()
    assert shown.settings.exposure == 40  # written: exposure takes two frames to show
    exposed = open_manual("sim://spl?scenario=white-card&sensor=imx219")
    exposed.capture()
    exposed.apply({"exposure": 40})
    assert exposed.capture().settings.exposure != 40
    with pytest.raises(hal.CameraUriError, match="report"):
        hal.open_camera("sim://spl?report=guessed")


def test_the_imx219_module_s_chain_is_unlike_the_nao_s():
    from hal.sim.sensor import SENSORS, SensorModel

    model = SensorModel(8, 8, 0, SENSORS["imx219"])
    assert model.analogue_gain(0) == 1.0 and model.analogue_gain(255) == pytest.approx(9.625)
    gains = {model.analogue_gain(c) for c in range(0, 18)}
    assert gains == {1.0, 1.0625}  # quantised to 1/16: the first step is 17 codes wide
    assert model.balance_gain(0) == 0.25 and model.balance_gain(255) == pytest.approx(2.0)
    # The pedestal stays in front of the tone curve: black is not 0.
    dark = np.zeros((3, 8, 8), np.float32)
    yuyv, _ = model.expose(
        dark, hal.CameraSettings(**{**_MANUAL, "exposure": 10}), np.ones(3), frame_index=0
    )
    assert yuyv[:, 0::2].mean() > 60


def test_auto_mode_loses_the_colours_of_interest(open_manual):
    """The thesis's Figs. 4.11 and 4.16: in the camera's own auto mode the whites blow out and
    the carpet changes colour, so the colour calibration no longer finds green or white."""
    from vision.colorspace import rgb_to_hsv, yuyv_to_rgb
    from vision.config import default_config

    config = default_config()
    manual = open_manual("sim://spl?scenario=goal-view")
    good = [manual.capture() for _ in range(3)][-1]
    with hal.open_camera("sim://spl?scenario=goal-view") as auto:
        for _ in range(20):
            bad = auto.capture()
    assert bad.settings.auto_exposure and bad.settings.auto_white_balance

    def classified(frame, material, name):
        hsv = rgb_to_hsv(yuyv_to_rgb(frame.yuyv))[frame.truth.material == material]
        return config.colour(name).contains(hsv).mean()

    def white_clipped(frame):
        return np.mean(frame.luma[frame.truth.material == Material.LINE] >= 250)

    assert white_clipped(good) < 0.05 < 0.5 < white_clipped(bad)
    for material, name in ((Material.CARPET, "green"), (Material.LINE, "white")):
        assert classified(good, material, name) > 0.95
        assert classified(bad, material, name) < 0.2


def test_nao_v3_colours_match_real_frames():
    """The nao-v3 sensor under the packaged settings gives the HSV ranges measured on real NAO
    V3 frames of an SPL field (H in degrees, S and V 0..255): medians inside those ranges."""
    from hal.sim.scene import Material
    from vision.colorspace import yuv_to_hsv, yuyv_to_yuv444
    from vision.config import default_config

    real = {  # material: (H, S, V) ranges measured on the real frames
        Material.CARPET: ((95, 130), (45, 130), (55, 130)),
        Material.BALL: ((12, 29), (140, 255), (155, 255)),
        Material.LINE: ((0, 360), (0, 45), (135, 255)),
    }
    hsv, material = [], []
    with hal.open_camera("sim://spl?scenario=static-ball&seed=1&sensor=nao-v3") as camera:
        camera.apply(default_config().camera)
        for i in range(90):
            frame = camera.capture()
            if i % 10 == 5:  # one frame of each ball distance
                hsv.append(yuv_to_hsv(yuyv_to_yuv444(frame.yuyv)))
                material.append(frame.truth.material)
    hsv, material = np.concatenate(hsv), np.concatenate(material)
    for mat, ranges in real.items():
        values = hsv[material == mat]
        for channel, (lo, hi) in enumerate(ranges):
            median = float(np.median(values[:, channel]))
            assert lo <= median <= hi, (mat.name, channel, median)
    # Pale, grey-yellow whites: the lines' hue is yellowish, not the clean sensor's grey.
    assert 35 <= np.median(hsv[material == Material.LINE][:, 0]) <= 90


def test_nao_v3_frames_hold_several_times_the_colours_of_clean_ones():
    from vision.config import default_config

    def distinct(sensor):
        with hal.open_camera(f"sim://spl?scenario=static-ball&seed=1&sensor={sensor}") as cam:
            cam.apply(default_config().camera)
            cam.capture()
            yuyv = cam.capture().yuyv[::2]
        words = yuyv.reshape(yuyv.shape[0], -1, 4).astype(np.uint32)
        return len(np.unique(words[..., 0] << 16 | words[..., 1] << 8 | words[..., 3]))

    assert distinct("nao-v3") > 2 * distinct("default")


def test_an_unknown_sensor_is_refused_with_the_known_ones():
    with pytest.raises(hal.CameraUriError, match="sensor"):
        hal.open_camera("sim://spl?sensor=nao-v9")


def test_the_half_size_mode_averages_each_2x2_block_of_the_pixel_array():
    # A NAO V3 run at 320x240 (as many teams ran it at RoboCup 2009): the module's scaler
    # averages its 640x480 array, so each frame pixel is the mean of a 2x2 block and a chroma
    # sample spans 4 pixels of the array (taking every other pixel would alias instead).
    rng = np.random.default_rng(3)
    radiance = np.repeat(np.repeat(rng.uniform(0.1, 0.9, (3, H // 4, W // 4)), 4, 1), 4, 2)
    radiance = radiance.astype(np.float32)
    radiance[:, :, 1::2] *= np.float32(0.5)  # stripes one array pixel wide
    full = SensorModel(W, H, seed=1, params=SensorParameters(gamma=1.0))
    half = SensorModel(W, H, seed=1, params=SensorParameters(gamma=1.0), scale=2)
    assert (half.frame_width, half.frame_height) == (W // 2, H // 2)
    y, u, v = expose(full, NEUTRAL, radiance)
    y2, u2, v2 = expose(half, NEUTRAL, radiance)
    assert y2.shape == (H // 2, W // 2) and u2.shape == (H // 2, W // 4)
    blocks = y.reshape(H // 2, 2, W // 2, 2).mean(axis=(1, 3))
    assert np.abs(y2 - blocks).max() <= 1.0
    assert np.abs(u2 - u.reshape(H // 2, 2, W // 4, 2).mean(axis=(1, 3))).max() <= 1.0
    assert np.abs(v2 - v.reshape(H // 2, 2, W // 4, 2).mean(axis=(1, 3))).max() <= 1.0
    # the stripes are averaged away, not sampled
    assert np.abs(y2 - y[::2, ::2]).max() > 10


def test_a_pixel_array_gives_no_other_frame_size():
    with pytest.raises(ValueError, match="1/3"):
        SensorModel(W, H, seed=1, scale=3)


def walk_carpet(look: str, frames: int, every: int):
    """Every ``every``-th of ``walk-to-ball``'s first ``frames`` 320x240 frames seen through
    ``look`` (URI parameters; the packaged config's camera settings): its YUYV bytes and where
    it shows the carpet (bool, the frame's own pixels)."""
    from vision.config import default_config

    uri = f"sim://spl?scenario=walk-to-ball&seed=1&width=320&height=240{look}"
    with hal.open_camera(uri) as camera:
        camera.apply(default_config().camera)
        for i in range(frames):
            frame = camera.capture()
            if i % every == 0:
                material = frame.truth.material
                step = material.shape[0] // frame.yuyv.shape[0]
                yield frame.yuyv, material[::step, ::step] == Material.CARPET


def carpet_chroma_noise(sensor: str) -> dict[str, float]:
    """The chroma noise on the carpet of ``walk-to-ball``'s 320x240 frames, per pixel pair:
    U's and V's RMS about their 9x9 mean, and U's correlation with the pair below, two rows
    below and beside (medians over three frames)."""
    import cv2

    figures: dict[str, list[float]] = {}
    for yuyv, on_carpet in walk_carpet(f"&sensor={sensor}", 9, 4):
        carpet = on_carpet.astype(np.uint8)
        inside = cv2.erode(carpet, np.ones((9, 9), np.uint8))[:, 0::2] > 0  # pairs
        keep = inside[:-2, :-1] & inside[2:, :-1] & inside[:-2, 1:]
        for name, offset in (("u", 1), ("v", 3)):
            c = yuyv[:, offset::4].astype(np.float32)
            d = c - cv2.blur(c, (9, 9))
            here = d[:-2, :-1][keep]
            figures.setdefault(f"{name}_rms", []).append(float(here.std()))
            if name == "u":
                near = {"below": d[1:-1, :-1], "two_below": d[2:, :-1], "beside": d[:-2, 1:]}
                for key, other in near.items():
                    figures.setdefault(key, []).append(np.corrcoef(here, other[keep])[0, 1])
    return {key: float(np.median(values)) for key, values in figures.items()}


def test_nao_v3_chroma_has_the_chroma_noise_of_real_qvga_frames():
    """Real NAO V3 frames of RoboCup 2009 (320x240, three fields), on the carpet: U's noise of
    RMS 2.2 codes and V's 1.6, each pixel pair's correlated with the pair below's (U 0.46),
    not with the pair two rows down (0.0), little with the next pair's (0.32). ``nao-v3``
    gave 1.0 and 1.2, 0.0 below and 0.6-0.7 beside: its chroma noise ran along the rows,
    where the real frames' runs down the columns."""
    real = carpet_chroma_noise("nao-v3-chroma")
    assert 1.8 <= real["u_rms"] <= 2.7 and 1.3 <= real["v_rms"] <= 2.0, real
    assert 0.35 <= real["below"] <= 0.6 and abs(real["two_below"]) < 0.15, real
    assert real["beside"] < 0.3, real
    before = carpet_chroma_noise("nao-v3")
    assert before["u_rms"] < 1.4 and before["below"] < 0.25 < before["beside"], before


def test_nao_v3_chroma_is_nao_v3_but_at_320x240():
    """Measured on 320x240 frames only, so made only there: at 640x480 the same frames."""
    frames = []
    for sensor in ("nao-v3", "nao-v3-chroma"):
        with hal.open_camera(f"sim://spl?scenario=static-ball&seed=1&sensor={sensor}") as camera:
            frames.append(camera.capture().yuyv)
    np.testing.assert_array_equal(*frames)


def carpet_across(look: str) -> tuple[np.ndarray, np.ndarray]:
    """Mean Y and V of the carpet in the lower half of ``walk-to-ball``'s 320x240 frames seen
    through ``look`` (URI parameters), in eighths of the image's width (ten frames)."""
    sums, counts = np.zeros((2, 8)), np.zeros(8)
    for yuyv, carpet in walk_carpet(look, 60, 6):
        carpet[: carpet.shape[0] // 2] = False
        eighth = np.nonzero(carpet)[1] * 8 // carpet.shape[1]
        v = yuyv[:, 3::4].repeat(2, axis=1)
        for k, plane in enumerate((yuyv[:, 0::2], v)):
            np.add.at(sums[k], eighth, plane[carpet])
        np.add.at(counts, eighth, 1)
    y, v = sums / counts
    return y, v


def test_the_real_frames_lens_shading_darkens_the_side_edges_as_theirs_did():
    """Real NAO V3 frames of RoboCup 2009 (320x240, three fields), on the carpet in their lower
    half: Y 59-61 in the outer eighths of the width against 67 in the middle (0.89 of it on
    each field) and V 2.6-2.9 codes higher there, alike on both sides: the lens's shading,
    which darkens a post or a ball at the image's side edge and, through the cast, shifts its
    colour. Without it the simulator's carpet is as bright at the edges as in the middle."""
    look = "&sensor=nao-v3-chroma&tint=teal"
    y, v = carpet_across(f"{look}&shading={REAL_LENS_SHADING}")
    edges, middle = (y[0] + y[7]) / 2, (y[3] + y[4]) / 2
    assert 0.85 <= edges / middle <= 0.92, y
    assert 1.5 <= (v[0] + v[7]) / 2 - (v[3] + v[4]) / 2 <= 4.0, v
    y, _ = carpet_across(look)
    assert (y[0] + y[7]) / (y[3] + y[4]) > 0.96, y


@pytest.mark.parametrize("value", ["abc", "0.95", "-0.1", "nan"])
def test_a_shading_out_of_its_range_is_refused(value):
    with pytest.raises(hal.CameraUriError, match=r"shading=.*0\.\.0\.9"):
        hal.open_camera(f"sim://spl?shading={value}")
