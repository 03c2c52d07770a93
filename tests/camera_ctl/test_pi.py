from __future__ import annotations

import pytest

from camera_ctl.pi import PI


def test_integral_action_removes_a_constant_error_on_a_static_plant():
    pi = PI(kp=0.2, ki=0.5, minimum=-10, maximum=10)
    u, target, gain = 0.0, 3.0, 1.5
    for _ in range(40):
        u = pi.compensate(u, target - gain * u)  # plant y = gain * u, one frame of delay
    assert gain * u == pytest.approx(target, abs=1e-6)


def test_output_is_clamped_and_does_not_wind_up():
    pi = PI(kp=0.0, ki=1.0, minimum=0.0, maximum=5.0)
    u = 0.0
    for _ in range(100):  # an unreachable target pushes against the limit for 100 frames
        u = pi.compensate(u, 100.0)
    assert u == 5.0
    u = pi.compensate(u, -1.0)  # the first error the other way moves it off the limit at once
    assert u == pytest.approx(4.0)


def test_proportional_part_acts_on_the_change_of_error_from_rest():
    pi = PI(kp=2.0, ki=0.0, minimum=-100, maximum=100)
    assert pi.compensate(0.0, 1.0) == pytest.approx(2.0)  # from rest: the error rose from 0
    assert pi.compensate(2.0, 3.0) == pytest.approx(6.0)
    pi.reset()
    assert pi.compensate(10.0, 7.0) == pytest.approx(24.0)  # rest again: e went 0 -> 7


def test_hand_over_is_bumpless():
    pi = PI(kp=0.5, ki=0.5, minimum=-10, maximum=10)
    pi.compensate(1.0, 0.2)
    assert pi.compensate(7.5, 0.2) == pytest.approx(7.6)  # continues from the value it is given


def test_reversed_limits_are_refused():
    with pytest.raises(ValueError, match="reversed"):
        PI(1, 1, 5, 0)
