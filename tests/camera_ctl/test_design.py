"""Controller design with python-control, and the coded loop against the designed one."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from camera_ctl.design import closed_loop, design, stable_range, step_metrics


def test_closed_loop_poles_match_the_discrete_pi_theory():
    # Integral action only, one frame of delay: the pole is at 1 - K Ki.
    poles = stable_range(0.0, 1.0, 1, np.array([0.2, 0.5, 1.0, 1.5, 2.5]))
    assert poles[:4] == pytest.approx([0.8, 0.5, 0.0, 0.5], abs=1e-9)
    assert poles[4] > 1.0  # K Ki >= 2 is unstable
    # Two frames of delay, no predictor: K Ki = 0.25 is the fastest non-oscillating choice,
    # and 1 is unstable.
    two = stable_range(0.0, 1.0, 2, np.array([0.25, 1.0]), predictor=False)
    assert two[0] == pytest.approx(0.5, abs=1e-6) and two[1] >= 1.0 - 1e-9


def test_with_an_exact_model_the_predictor_turns_two_frames_of_delay_into_one():
    from camera_ctl.design import closed_loop

    frames = np.arange(30)
    one = np.squeeze(ct.step_response(closed_loop(0.1, 0.7, 1.0, 1), T=frames).outputs)
    two = np.squeeze(ct.step_response(closed_loop(0.1, 0.7, 1.0, 2), T=frames).outputs)
    assert two[1:] == pytest.approx(one[:-1], abs=1e-9)  # the same response, a frame later
    # Without it, the same gains oscillate with two frames of delay.
    plain = np.squeeze(
        ct.step_response(closed_loop(0.1, 0.7, 1.0, 2, predictor=False), T=frames).outputs
    )
    assert plain.max() > 1.2


@pytest.mark.parametrize("delay", [1, 2])
def test_the_design_holds_its_bounds_over_the_whole_mismatch_range(delay):
    mismatch = (0.6, 1.6)
    d = design(delay, mismatch)
    for rho in np.linspace(*mismatch, 7):
        system = closed_loop(d.kp, d.ki, rho, delay)
        assert np.abs(system.poles()).max() <= 0.95 + 1e-9
        assert step_metrics(system)[1] <= 0.10 + 1e-9
    assert d.settling_frames <= (4 if delay == 1 else 10)


@pytest.mark.parametrize(
    ("kp", "ki", "rho", "delay", "predictor", "model_delay"),
    [
        (0.05, 0.875, 1.2, 2, True, None),
        (-0.05, 0.65, 1.0, 2, True, 1),  # the model says 1 frame, the camera takes 2
        (0.0, 0.4, 1.3, 1, True, 2),
        (0.0, 0.3, 1.0, 2, False, None),
        (0.1, 0.5, 0.7, 2, True, 3),
    ],
)
def test_the_search_runs_on_the_same_loop_python_control_builds(
    kp, ki, rho, delay, predictor, model_delay
):
    from camera_ctl.design import _metrics, loop_polynomials

    system = closed_loop(kp, ki, rho, delay, predictor, model_delay)
    num, den = loop_polynomials(kp, ki, rho, delay, predictor, model_delay)
    assert _metrics(num, den) == pytest.approx(step_metrics(system), abs=1e-9)
    assert np.abs(np.roots(den)).max() == pytest.approx(np.abs(system.poles()).max(), abs=1e-6)


def test_a_model_one_frame_short_gives_the_overshoot_the_field_saw():
    # The gains once shipped, designed for one frame, on a camera that takes two: about 55 %
    # overshoot, which the design now checks when it is told the delay is not known.
    assert step_metrics(closed_loop(-0.05, 0.65, 1.0, 2, model_delay=1))[1] > 0.5
    d = design(2, (0.6, 1.6), also_delays=(1,))
    for delay in (1, 2):
        for rho in (0.6, 1.0, 1.6):
            system = closed_loop(d.kp, d.ki, rho, delay, model_delay=2)
            assert step_metrics(system)[1] <= 0.10 + 1e-9


def test_bounds_that_cannot_be_met_say_which_and_by_how_much():
    from camera_ctl.design import DesignError

    with pytest.raises(
        DesignError, match=r"misses largest pole .* against --max-pole 0\.3"
    ) as info:
        design(3, (0.5, 2.0), max_pole=0.3)
    best = info.value.best
    assert best is not None and best.max_pole < 1.0
    assert any("over" in text for text in info.value.missed)


def test_tune_accepts_the_best_stable_design_when_asked():
    from camera_ctl.design import DesignError, tune
    from camera_ctl.plant import Plant
    from camera_ctl.tuning import Tuning

    plant = Plant(exposure_delay=3, gain_delay=3, mismatch=(0.5, 2.0))
    with pytest.raises(DesignError):
        tune(plant, Tuning(), max_pole=0.3)
    tuning, exposure, _, notes = tune(plant, Tuning(), max_pole=0.3, accept_best=True)
    assert notes and notes[0].startswith("exposure: largest pole")
    assert (tuning.exposure.kp, tuning.exposure.ki) == (exposure.kp, exposure.ki)
    assert tuning.plant == plant


def _coded_exposure_response(kp, ki, rho, delay, frames=30):
    """The coded ExposureControl on a linear camera: the MSV moves by ``rho`` per unit of log
    exposure, ``delay`` frames after each write. Returns the normalised step response."""
    import hal
    from camera_ctl.algorithm import FrameContext, Session
    from camera_ctl.exposure import ExposureControl
    from camera_ctl.plant import Plant
    from camera_ctl.stats import FrameStatistics
    from camera_ctl.tuning import ExposureTuning, Tuning

    infos = {
        "exposure": hal.ControlInfo("exposure", 1, 10**7, 1, 1000),
        "gain": hal.ControlInfo("gain", 0, 0, 1, 0),
    }
    tuning = Tuning(
        plant=Plant(exposure_delay=delay, gain_delay=delay),
        exposure=ExposureTuning(kp=kp, ki=ki, priority="exposure", max_step=10.0),
    )
    loop = ExposureControl()
    loop.configure(Session(infos, tuning, hal.CameraSettings(exposure=10000, gain=0), 10000))
    step = 0.3  # MSV below target: inside the loop's linear range, no rate limit
    written, msvs = [], []
    for k in range(frames):
        shown = written[k - delay] if k >= delay else 10000
        msv = 2.5 - step + rho * math.log(shown / 10000)
        msvs.append(msv)
        stats = FrameStatistics(msv, msv, 1.0, 100.0)
        frame = FrameContext(stats, k)
        loop.process(frame)
        loop.prepare(frame)
        written.append(frame.writes["exposure"])
    return (np.array(msvs) - (2.5 - step)) / step


@pytest.mark.parametrize(("delay", "rho"), [(1, 1.0), (1, 1.5), (2, 0.7), (2, 1.3)])
def test_the_pi_as_coded_is_the_pi_as_designed(delay, rho):
    d = design(delay, (0.6, 1.6))
    coded = _coded_exposure_response(d.kp, d.ki, rho, delay)
    frames = np.arange(coded.size)
    designed = np.squeeze(ct.step_response(closed_loop(d.kp, d.ki, rho, delay), T=frames).outputs)
    assert coded == pytest.approx(designed, abs=2e-3)  # integer exposure codes
    settle = lambda y: int(np.nonzero(np.abs(y - 1.0) > 0.05)[0][-1] + 1)  # noqa: E731
    assert settle(coded) == settle(designed)
    assert max(coded.max() - 1.0, 0.0) == pytest.approx(max(designed.max() - 1.0, 0.0), abs=5e-3)
