"""Calibration on the simulated camera: converges, keeps the order asked for, fails clearly."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import hal
from camera_ctl.calibrate import CalibrationError, calibrate
from camera_ctl.cli import main
from camera_ctl.design import stable_range
from camera_ctl.errors import ModelFileError
from camera_ctl.tuning import load_tuning, parse_tuning, to_toml
from vision.config import default_config, load_config, save_config

CARD = "sim://spl?scenario=white-card"
ZEROS = hal.CameraSettings(exposure=0, gain=0, red_balance=0, blue_balance=0)


@pytest.mark.parametrize("light", ["dim", "bright"])
def test_converges_from_all_zero_under_warm_and_cool_light(light):
    for temperature in (3000, 6500):
        with hal.open_camera(f"{CARD}&light={light}&temperature={temperature}") as camera:
            result = calibrate(camera, default_config(), load_tuning(), start=ZEROS, hold=5)
            frame = camera.capture()
        last = result.trace[-1]
        assert abs(last["soft_msv"] - 2.5) <= 0.2
        assert 125 <= last["u"] <= 129 and 125 <= last["v"] <= 129
        assert result.converged_at <= 20
        assert frame.settings.exposure == result.settings.exposure  # it stopped writing


def test_gain_goes_first_unless_told_otherwise():
    config = default_config()
    tuning = load_tuning()
    # (With the flicker the packaged model knows, the exposure would keep to whole periods of
    # the light: tests/camera_ctl/test_flicker.py.)
    tuning = dataclasses.replace(
        tuning, exposure=dataclasses.replace(tuning.exposure, flicker_min_depth=1.0)
    )
    with hal.open_camera(f"{CARD}&light=dim") as camera:
        gain_first = calibrate(camera, config, tuning).settings
    exposure_first_tuning = dataclasses.replace(
        tuning, exposure=dataclasses.replace(tuning.exposure, priority="exposure")
    )
    with hal.open_camera(f"{CARD}&light=dim") as camera:
        exposure_first = calibrate(camera, config, exposure_first_tuning).settings
    assert gain_first.exposure == config.camera.exposure and gain_first.gain > 16
    assert exposure_first.exposure > config.camera.exposure
    assert exposure_first.gain < gain_first.gain


def test_too_dark_at_maximum_exposure_and_gain_is_an_error():
    with (
        hal.open_camera(f"{CARD}&light=0.0005") as camera,
        pytest.raises(CalibrationError, match=r"too dark: MSV .* at maximum exposure and gain"),
    ):
        calibrate(camera, default_config(), load_tuning())


def test_no_white_object_in_the_reference_rectangle_is_an_error():
    # Looking down at a ball 0.4 m away, the rectangle shows green carpet.
    with (
        hal.open_camera("sim://spl?scenario=static-ball") as camera,
        pytest.raises(
            CalibrationError, match="no white reference visible in the rectangle x=280 y=20"
        ),
    ):
        calibrate(camera, default_config(), load_tuning())


def test_camctl_writes_the_settings_and_leaves_the_rest_of_the_config(tmp_path, capsys):
    path = tmp_path / "nao.toml"
    save_config(default_config(), path)
    trace = tmp_path / "trace.jsonl"
    assert (
        main(
            [
                "calibrate",
                "--config",
                str(path),
                "--camera",
                f"{CARD}&light=bright",
                "--trace",
                str(trace),
            ]
        )
        == 0
    )
    assert "calibrated in" in capsys.readouterr().out
    after = load_config(path)
    assert after.colours == default_config().colours
    assert after.camera.exposure != default_config().camera.exposure or (
        after.camera.gain != default_config().camera.gain
    )
    assert len(trace.read_text().splitlines()) >= 5


@pytest.mark.parametrize(
    ("camera", "message"),
    [
        (f"{CARD}&light=0.0005", "too dark"),
        ("sim://spl?scenario=static-ball", "no white reference visible"),
        ("sim://nowhere", "unknown simulated world"),
    ],
)
def test_a_failed_calibration_leaves_the_config_byte_for_byte(tmp_path, capsys, camera, message):
    path = tmp_path / "nao.toml"
    save_config(default_config(), path)
    before = path.read_bytes()
    assert main(["calibrate", "--config", str(path), "--camera", camera]) == 1
    err = capsys.readouterr().err
    assert err.startswith("camctl: error: ") and message in err and err.count("\n") == 1
    assert path.read_bytes() == before


def test_camctl_identify_then_tune_makes_a_camera_unlike_the_model_fast(tmp_path, capsys):
    """The imx219-class module (pedestal left in, reciprocal gain, offset chroma, exposure a
    frame late) reporting only what was written: identified from its frames and tuned, it
    calibrates from every control at zero within the issue's target."""
    camera = f"{CARD}&sensor=imx219&report=written&light=dim&temperature=6500"
    plant, tuned, plot = tmp_path / "plant.toml", tmp_path / "tuned.toml", tmp_path / "step.png"
    assert main(["identify", "--camera", camera, "--out", str(plant)]) == 0
    said = capsys.readouterr()
    assert "delays exposure 2, gain 1, red/blue 1" in said.out and "exposure (frame" in said.err
    assert main(["tune", "--plant", str(plant), "--out", str(tuned), "--plot", str(plot)]) == 0
    assert "predicted settling" in capsys.readouterr().out and plot.stat().st_size > 1000
    tuning = load_tuning(tuned)
    assert tuning.plant.exposure_delay == 2 and tuning.plant.black_level > 0.03
    rhos = np.linspace(*tuning.plant.mismatch, 5)
    assert (stable_range(tuning.exposure.kp, tuning.exposure.ki, 2, rhos) < 0.96).all()
    with hal.open_camera(camera) as cam:
        fast = calibrate(cam, default_config(), tuning, start=ZEROS, hold=5)
    assert fast.converged_at <= 8


def test_camctl_tune_says_which_bound_fails_and_can_accept_the_best(tmp_path, capsys):
    from camera_ctl.plant import Plant, save_plant

    plant = tmp_path / "plant.toml"
    save_plant(Plant(exposure_delay=3, gain_delay=3, mismatch=(0.5, 2.0)), plant)
    out = tmp_path / "t.toml"
    assert main(["tune", "--plant", str(plant), "--max-pole", "0.3", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "largest pole" in err and "against --max-pole 0.3" in err and "--accept-best" in err
    assert not out.exists()
    args = ["tune", "--plant", str(plant), "--max-pole", "0.3", "--accept-best", "--out", str(out)]
    assert main(args) == 0
    assert "misses a bound: exposure: largest pole" in capsys.readouterr().err
    assert load_tuning(out).plant.exposure_delay == 3


def test_old_tuning_files_still_load():
    old = (
        'format = "humanoid-vision-tuning"\nversion = 1\n[plant]\ndelay_frames = 2\n'
        "gamma = 1.8\nv_per_log_red = 25.0\n[exposure]\ngain_offset = 32\n"
    )
    tuning = parse_tuning(old)
    p = tuning.plant
    assert (p.exposure_delay, p.gain_delay, p.balance_delay) == (2, 2, 2)
    assert p.gain_factor(32) == pytest.approx(2.0)


def test_tuning_files_round_trip_and_refuse_bad_input():
    tuning = load_tuning()
    assert parse_tuning(to_toml(tuning)) == tuning
    with pytest.raises(ModelFileError, match="exposure: unknown key 'speed'"):
        parse_tuning(to_toml(tuning).replace("[exposure]", "[exposure]\nspeed = 2"))
    with pytest.raises(ModelFileError, match=r'priority: .*use "gain"'):
        parse_tuning(to_toml(tuning).replace('priority = "gain"', 'priority = "shutter"'))
    with pytest.raises(ModelFileError, match="not a tuning file"):
        parse_tuning("format = 'other'\n")


@pytest.mark.parametrize("start_k", [2800, 4000, 6500])
def test_a_webcam_balances_white_by_its_colour_temperature(start_k):
    """The Bioloid's webcam (the real UVC backend on the emulated driver) has no channel gains
    but a white-balance temperature: the white card comes neutral by that, from either end."""
    with hal.open_camera("uvc:///dev/video0?emulate=1&scenario=white-card") as camera:
        assert {"red_balance", "blue_balance"} <= set(camera.missing_controls())
        start = hal.CameraSettings(white_balance_temperature=start_k)
        result = calibrate(camera, default_config(), load_tuning(), start=start)
        s = result.settings
        assert (s.auto_white_balance, s.auto_exposure) == (False, False)
        last = result.trace[-1]
        assert abs(last["soft_msv"] - load_tuning().exposure.target) <= 0.2
        assert abs(last["v"] - last["u"]) <= load_tuning().white_balance.band
        assert 4100 <= s.white_balance_temperature <= 4900  # the scene's light is 4500 K
        assert result.converged_at <= 10
        assert all(
            set(r["written"]) <= {"exposure", "gain", "white_balance_temperature"}
            for r in result.trace
        )


def test_a_camera_with_no_manual_white_balance_keeps_its_own():
    from tests.camera_ctl.test_loops import webcam_without_white_balance

    with webcam_without_white_balance() as camera:
        result = calibrate(camera, default_config(), load_tuning())
    assert result.settings.auto_white_balance is True
    assert all(set(r["written"]) <= {"exposure", "gain"} for r in result.trace)


def test_a_camera_without_exposure_control_is_refused_clearly(tmp_path):
    with hal.open_camera("uvc:///dev/video0?emulate=1&opencv=1") as camera:
        with pytest.raises(CalibrationError, match="has no exposure or gain control"):
            calibrate(camera, default_config(), load_tuning())


def test_a_backend_that_numbers_no_frames_calibrates_all_the_same():
    """Some backends leave every frame's sequence at 0: the loops count frames themselves."""

    class Unnumbered:
        def __init__(self, camera):
            self.camera = camera

        def __getattr__(self, name):
            return getattr(self.camera, name)

        def capture(self, timeout: float = 1.0):
            return dataclasses.replace(self.camera.capture(timeout), sequence=0)

    uri = f"{CARD}&sensor=imx219&report=written&light=dim"
    with hal.open_camera(uri) as numbered:
        expected = calibrate(numbered, default_config(), load_tuning(), start=ZEROS, hold=5)
    with hal.open_camera(uri) as camera:
        result = calibrate(Unnumbered(camera), default_config(), load_tuning(), start=ZEROS, hold=5)
    assert {r["sequence"] for r in result.trace} == {0}
    assert result.converged_at == expected.converged_at


def test_calibrate_says_once_when_the_picture_answers_unlike_the_tunings_model(tmp_path, capsys):
    """A camera the tuning's model does not describe (the imx219 module's pedestal and gain
    law, against the NAO camera's model) answers the exposure's steps with a fraction of the
    predicted change: calibrate still converges, and says in one line that identify would
    help. On the camera the model was made on, it says nothing."""
    tuning = load_tuning()
    with hal.open_camera("sim://spl?scenario=white-card&report=written&sensor=imx219") as camera:
        foreign = calibrate(camera, default_config(), tuning, start=ZEROS)
    with hal.open_camera("sim://spl?scenario=white-card&report=written") as camera:
        own = calibrate(camera, default_config(), tuning, start=ZEROS)
    assert foreign.model_disagreement is not None
    assert foreign.model_disagreement < tuning.plant.mismatch[0] / 1.5
    assert own.model_disagreement is None
    # A tuning that does not say which camera it models: only the answers can tell.
    anonymous = tmp_path / "tuning.toml"
    anonymous.write_text(to_toml(dataclasses.replace(tuning, identified_on=None)))
    camera = "sim://spl?scenario=white-card&report=written&sensor=imx219"
    config = str(tmp_path / "cam.toml")
    args = ["calibrate", "--camera", camera, "--config", config, "--tuning", str(anonymous)]
    assert main([*args, "--start", "zeros"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "camctl identify" in line]
    assert len(lines) == 1 and "answered an exposure step" in lines[0]
    assert f'camctl identify --camera "{camera}" --then-tune tuning.toml' in lines[0]


@pytest.mark.parametrize("start", ["zeros", "max"])
def test_a_camera_slower_than_the_model_settles_instead_of_hunting(start):
    """The late module shows exposure three frames after the write, where the packaged model
    says one: in bright light (exposure alone at work) the designed loop swung across its band
    for 25 to 46 frames. Damped after its second swing, it settles within 20."""
    tuning = load_tuning()
    first = ZEROS if start == "zeros" else hal.CameraSettings(exposure=255, gain=255)
    uri = "sim://spl?scenario=white-card&report=written&sensor=late&light=bright"
    with hal.open_camera(uri) as camera:
        result = calibrate(camera, default_config(), tuning, start=first, hold=10, max_frames=60)
    assert result.converged_at <= 20
    with hal.open_camera(f"{CARD}&light=bright&report=written") as camera:
        own = calibrate(camera, default_config(), tuning, start=first, hold=10)
    assert own.converged_at <= 9  # the camera the model is: as designed, never damped
