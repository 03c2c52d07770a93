"""Controller design and plant identification."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from camera_ctl.design import closed_loop, design, identify, stable_range, step_metrics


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


def synthetic_trace(delay: int, gamma: float, v_slope: float, frames: int = 40):
    """A camera with known delay, tone curve and red-channel slope, driven by a sweep."""
    rng = np.random.default_rng(0)
    written = [
        {"exposure": int(e), "gain": 0, "red_balance": int(r), "blue_balance": 64}
        for e, r in zip(np.geomspace(4, 200, frames), rng.integers(40, 120, frames), strict=True)
    ]
    records = []
    for i in range(frames):
        s = written[max(i - delay, 0)]
        mean_y = 255 * (s["exposure"] / 255) ** (1 / gamma)
        v = 128 + v_slope * math.log(s["red_balance"] / 64)
        records.append(
            {
                "settings": s,
                "written": written[i],
                "mean_y": mean_y,
                "soft_msv": 1 + mean_y / 64,
                "sensitivity": mean_y / gamma / 51.2,
                "u": 128.0,
                "v": v,
                "white_y": 150.0,
            }
        )
    return records


@pytest.mark.parametrize("delay", [1, 2])
def test_identification_recovers_a_known_plant(delay):
    plant = identify(synthetic_trace(delay, gamma=2.0, v_slope=30.0))
    assert plant.delay_frames == delay
    assert plant.gamma == pytest.approx(2.0, rel=0.05)
    assert plant.v_per_log_red == pytest.approx(30.0, rel=0.05)
