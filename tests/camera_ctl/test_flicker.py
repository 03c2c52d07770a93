"""Flicker: what identify finds of a flickering light, and exposures of whole periods of it.

The simulator's lamps flicker at twice the mains frequency (``flicker=`` of ``sim://spl``, 10 %
by default); each row integrates the light over its own exposure window, so an exposure of a
whole number of the light's periods shows neither bands nor a beat from frame to frame.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import hal
from camera_ctl.continuous import ContinuousCalibration
from camera_ctl.errors import ModelFileError
from camera_ctl.exposure import flicker_free
from camera_ctl.identify import excite, identify
from camera_ctl.plant import Plant, camera_identity, check_plant
from camera_ctl.tuning import load_tuning, parse_tuning, to_toml
from hal.sim.sensor import SENSORS
from vision.config import default_config


def code_seconds(sensor: str) -> float:
    """The simulated sensor's exposure time of one exposure code (its documented law)."""
    p = SENSORS[sensor]
    return p.max_exposure_fraction * p.frame_period_s / 255.0


@pytest.mark.parametrize(("sensor", "depth"), [("default", 0.1), ("imx219", 0.3)])
def test_identify_finds_the_lights_frequency_depth_and_the_exposure_code(sensor, depth):
    uri = f"sim://spl?scenario=white-card&report=written&sensor={sensor}&flicker={depth}"
    with hal.open_camera(uri) as camera:
        observations, delays = excite(camera, default_config())
        plant = identify(observations, delays, camera.control_info(), camera.info.fps).plant
    assert plant.flicker_hz == pytest.approx(100.0, rel=0.1)  # 50 Hz mains
    assert plant.flicker_depth == pytest.approx(depth, rel=0.1)
    assert plant.exposure_unit_s == pytest.approx(code_seconds(sensor), rel=0.05)


def test_steady_light_has_no_flicker_and_no_exposure_unit():
    uri = "sim://spl?scenario=white-card&report=written&flicker=0"
    with hal.open_camera(uri) as camera:
        observations, delays = excite(camera, default_config())
        plant = identify(observations, delays, camera.control_info(), camera.info.fps).plant
    assert plant.flicker_depth == 0.0 and plant.flicker_period_codes == 0.0


def test_flicker_free_keeps_to_whole_periods_the_gain_can_make_up():
    period = 79.2  # codes: 10 ms of 100 Hz light at 126 us a code
    # The priority's choice moves to the nearest whole number of periods (in ratio)...
    assert flicker_free(50, 50 * 4.0, period, (1, 255), 1.0, 16.0) == pytest.approx(period)
    assert flicker_free(130, 130 * 2.0, period, (1, 255), 1.0, 16.0) == pytest.approx(2 * period)
    assert flicker_free(230, 230 * 1.5, period, (1, 255), 1.0, 16.0) == pytest.approx(3 * period)
    # ...that the gain can make up: a total of 100 at gain >= 1 allows one period only.
    assert flicker_free(100, 100.0, period, (1, 255), 1.0, 16.0) == pytest.approx(period)
    # Too bright for one period at the lowest gain, or no flicker: the exposure as chosen.
    assert flicker_free(50, 60.0, period, (1, 255), 1.0, 16.0) == 50
    assert flicker_free(50, 200.0, 0.0, (1, 255), 1.0, 16.0) == 50
    # No whole period within the exposure range.
    assert flicker_free(50, 200.0, period, (1, 60), 1.0, 16.0) == 50


def run_daemon(tuning, exposure, frames=90, sensor="default"):
    """The daemon on the white card under 10 % flicker, from a start exposure off the period:
    the frame-to-frame change of the 5-region MSV once it has settled, and the last settings."""
    config = default_config()
    config = dataclasses.replace(
        config, camera=dataclasses.replace(config.camera, exposure=exposure)
    )
    uri = f"sim://spl?scenario=white-card&report=written&flicker=0.1&sensor={sensor}"
    with hal.open_camera(uri) as camera:
        camera.apply(config.camera)
        identity = camera_identity(camera.info)
        daemon = ContinuousCalibration(
            camera.control_info(), config, tuning, white="rect", camera=identity
        )
        msv = []
        for _ in range(frames):
            frame = camera.capture()
            writes = daemon.step(frame)
            if writes:
                camera.apply(writes)
            msv.append(daemon.last_stats.msv)
    return float(np.abs(np.diff(msv[frames // 2 :])).mean()), frame.settings


def test_whole_periods_take_the_flicker_out_of_the_daemons_frames():
    tuning = load_tuning()
    assert tuning.plant.flicker_period_codes == pytest.approx(1.0 / (100 * 126.3e-6), rel=1e-3)
    ignored = dataclasses.replace(
        tuning, exposure=dataclasses.replace(tuning.exposure, flicker_min_depth=1.0)
    )
    rippled, settings_ignored = run_daemon(ignored, exposure=50)
    steady, settings = run_daemon(tuning, exposure=50)
    assert settings_ignored.exposure == 50  # gain first: the start exposure stays
    periods = settings.exposure / tuning.plant.flicker_period_codes
    assert abs(periods - round(periods)) < 0.02 and round(periods) >= 1
    assert steady < rippled / 5, (steady, rippled)


def test_a_tuning_may_name_the_mains_for_a_camera_identified_under_steady_light():
    tuning = load_tuning()
    steady_plant = dataclasses.replace(tuning.plant, flicker_hz=0.0, flicker_depth=0.0)
    named = dataclasses.replace(
        tuning,
        plant=steady_plant,
        exposure=dataclasses.replace(tuning.exposure, mains_hz=50.0),
    )
    _, settings = run_daemon(named, exposure=50, frames=40)
    periods = settings.exposure * tuning.plant.exposure_unit_s * 100.0
    assert abs(periods - round(periods)) < 0.02
    _, settings = run_daemon(dataclasses.replace(named, exposure=tuning.exposure), 50, 40)
    assert settings.exposure == 50  # no flicker known: as chosen
    text = to_toml(named).replace("mains_hz = 50", "mains_hz = 55")
    with pytest.raises(ModelFileError, match="mains_hz"):
        parse_tuning(text)


def test_a_camera_model_with_a_negative_exposure_unit_is_refused():
    with pytest.raises(ModelFileError, match="exposure_unit_s"):
        check_plant(Plant(exposure_unit_s=-1e-4), "test")


def test_a_model_made_on_another_camera_keeps_no_periods():
    """The packaged model's flicker and exposure code are the simulated NAO camera's: on the
    imx219 module (another card) its code is not known, nor whether its gain law holds, so the
    exposure stays as chosen."""
    _, settings = run_daemon(load_tuning(), exposure=50, frames=40, sensor="imx219")
    assert settings.exposure == 50
