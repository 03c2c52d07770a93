"""Identification from frames alone (``camctl identify``) on the simulator's sensors, whose true
chains are known: the NAO's clean one, an imx219-class module unlike it, and a late module unlike
both (exposure three frames after its write, gain two)."""

from __future__ import annotations

import numpy as np
import pytest

import hal
from camera_ctl.identify import IdentificationError, excite, identify
from camera_ctl.plant import load_plant, save_plant
from hal.sim.sensor import SENSORS, SensorModel
from vision.config import default_config

CARD = "sim://spl?scenario=white-card&report=written"


@pytest.fixture(scope="module", params=["default", "imx219", "late"])
def identified(request):
    with hal.open_camera(f"{CARD}&sensor={request.param}") as camera:
        observations, delays = excite(camera, default_config())
        found = identify(observations, delays, camera.control_info(), camera.info.fps)
    return request.param, found


def true_luma(sensor: str, signal: np.ndarray) -> np.ndarray:
    """The sensor's own tone curve: luma of a linear signal (0..1 of full scale above black)."""
    p = SENSORS[sensor]
    removed = p.black_level_dn if p.isp_black_level_dn is None else p.isp_black_level_dn
    code = p.black_level_dn + signal * (p.adc_max - p.black_level_dn)
    return 255.0 * ((code - removed) / (p.adc_max - removed)) ** (1.0 / p.gamma)


def test_the_delays_are_read_off_the_frames(identified):
    sensor, found = identified
    expected = {"default": (1, 1, 1), "imx219": (2, 1, 1), "late": (3, 2, 1)}[sensor]
    p = found.plant
    assert (p.exposure_delay, p.gain_delay, p.balance_delay) == expected
    assert found.frames <= 200 and not found.notes  # of the 240 allowed


def test_the_tone_curve_linearises_the_camera(identified):
    """What the loops need of the tone curve and black level: ratios of ``linear(Y)`` that are
    ratios of light. (Gamma and black level trade against each other over the range a scene
    spans; the fit is judged on what it is used for.)"""
    sensor, found = identified
    signal = np.geomspace(0.03, 0.6, 12)
    ratio = found.plant.linear(true_luma(sensor, signal)) / signal
    assert np.ptp(np.log(ratio)) < 0.12  # proportional to the light within about 6 %
    if sensor in ("imx219", "late"):
        assert found.plant.black_level > 0.03  # the pedestal left in front of the curve
    else:
        assert found.plant.black_level < 0.005
    assert found.tone_residual < 1.5


def test_each_control_s_response_is_measured(identified):
    sensor, found = identified
    model = SensorModel(8, 8, 0, SENSORS[sensor])
    p = found.plant
    for code in (32, 96, 160, 224, 255):
        assert p.gain_factor(code) == pytest.approx(model.analogue_gain(code), rel=0.05)
    # 1/16 steps, or none. (The late module's 1/16 steps are 2-3 codes wide, narrower than
    # the probe's codes apart: none is seen, and none matters at that width.)
    assert p.gain_quantum == (0.0 if sensor == "late" else model.params.gain_quantum)
    # Channel gain proportional to code + offset: 0 for the NAO's code / 64, 36.4 for
    # 0.25 + 1.75 code / 255.
    truth = model.params.balance_offset / model.params.balance_per_code
    for offset in (p.red_offset, p.blue_offset):
        assert offset == pytest.approx(truth, abs=8.0)
    assert p.flicker_hz == 100.0 and p.flicker_depth > 0.02  # the hall's 50 Hz mains
    assert p.mismatch[0] <= 1.0 <= p.mismatch[1]


def test_the_model_file_round_trips(identified, tmp_path):
    _, found = identified
    save_plant(found.plant, tmp_path / "plant.toml")
    assert load_plant(tmp_path / "plant.toml") == found.plant


def test_a_scene_too_dark_to_measure_is_refused():
    with (
        hal.open_camera(f"{CARD}&light=0.0003") as camera,
        pytest.raises(IdentificationError, match="too dark to identify"),
    ):
        excite(camera, default_config())


def test_the_frame_budget_is_kept():
    with (
        hal.open_camera(CARD) as camera,
        pytest.raises(IdentificationError, match="more than 40 frames"),
    ):
        excite(camera, default_config(), max_frames=40)


def test_a_model_file_that_is_not_one_is_refused(tmp_path):
    from camera_ctl.errors import ModelFileError

    bad = tmp_path / "plant.toml"
    bad.write_text('format = "humanoid-vision-plant"\n[plant]\ngamma = 9\n')
    with pytest.raises(ModelFileError, match=r"gamma 9\.0 is outside 1\.\.4"):
        load_plant(bad)
    bad.write_text('format = "humanoid-vision-tuning"\n')
    with pytest.raises(ModelFileError, match="not a camera model file"):
        load_plant(bad)


def test_without_a_white_card_the_red_blue_response_is_not_guessed():
    with hal.open_camera("sim://spl?scenario=static-ball&report=written") as camera:
        observations, delays = excite(camera, default_config())
        found = identify(observations, delays, camera.control_info())
    assert not any(o.phase == "balance" for o in observations)
    assert any("red/blue not measured" in note for note in found.notes)
    assert (found.plant.red_offset, found.plant.blue_offset) == (0.0, 0.0)
    assert found.plant.exposure_delay == 1  # the rest is still measured


def test_a_new_camera_s_first_run_is_one_command_and_calibrate_says_when_it_is_needed(
    tmp_path, capsys
):
    """``camctl calibrate`` on a camera the tuning was not identified on says so, in one line,
    with the command that models it; ``camctl identify --then-tune`` makes the model and the
    tuning in one go, and with that tuning calibrate says nothing more."""
    from camera_ctl.cli import main as camctl
    from camera_ctl.plant import read_plant_file
    from camera_ctl.tuning import load_tuning

    camera = "nao:///dev/video0?emulate=1&scenario=white-card"
    config = str(tmp_path / "nao.toml")
    assert camctl(["calibrate", "--camera", camera, "--config", config]) == 0
    hint = [line for line in capsys.readouterr().err.splitlines() if "models" in line]
    assert len(hint) == 1
    assert "the packaged tuning models simulated NAO V3 camera (sim)" in hint[0]
    assert f'camctl identify --camera "{camera}" --then-tune tuning.toml' in hint[0]
    plant, tuning = tmp_path / "plant.toml", tmp_path / "tuning.toml"
    args = ["identify", "--camera", camera, "--out", str(plant), "--then-tune", str(tuning)]
    assert camctl(args) == 0
    nao = ("nao", "NAO V3 camera (OV7670)", "nao-v3")
    assert read_plant_file(plant)[1] == nao
    made = load_tuning(tuning)
    assert made.identified_on == nao
    assert made.plant == read_plant_file(plant)[0]
    capsys.readouterr()
    assert (
        camctl(["calibrate", "--camera", camera, "--config", config, "--tuning", str(tuning)]) == 0
    )
    assert "models" not in capsys.readouterr().err
    # camctl tune carries the plant file's camera, never the base tuning's
    again = tmp_path / "again.toml"
    assert camctl(["tune", "--plant", str(plant), "--out", str(again)]) == 0
    assert load_tuning(again).identified_on == nao
