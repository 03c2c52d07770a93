"""The arena localiser (filterpy EKF) on synthetic tracks whose truth is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bioloid.localise import Localiser, wrap

#: The Micro-Rato corner posts of the simulated arena (4 m x 3 m, posts 0.1 m outside).
POSTS = {
    "pink-blue": (2.1, 1.6),
    "blue-pink": (-2.1, 1.6),
    "pink-yellow": (-2.1, -1.6),
    "yellow-pink": (2.1, -1.6),
}


def drive(localiser, steps, *, seed=0, sight_every=6, ranges=True, length_bias=1.1):
    """Walk a gentle curve from (-1.5, -1.0, 0.3); the odometry is 10 % long and noisy; every
    ``sight_every`` steps the head's sweep sees the posts in front (bearing noise 2 degrees,
    range 10 %). Yields the pose error (m, rad) after each sweep."""
    rng = np.random.default_rng(seed)
    x, y, heading = -1.5, -1.0, 0.3
    for step in range(1, steps + 1):
        forward, turn = 0.03, 0.015
        middle = heading + turn / 2
        x, y, heading = (
            x + forward * math.cos(middle),
            y + forward * math.sin(middle),
            heading + turn,
        )
        localiser.predict(
            forward * length_bias * (1 + 0.05 * rng.standard_normal()),
            turn * (1 + 0.1 * rng.standard_normal()),
        )
        if step % sight_every:
            continue
        # The head sweeps -90..90 degrees and the webcam sees 18 degrees either side: every
        # post within 108 degrees of the heading is seen.
        for name, (px, py) in POSTS.items():
            true_bearing = wrap(math.atan2(py - y, px - x) - heading)
            if abs(true_bearing) > math.radians(108):
                continue
            bearing = true_bearing + math.radians(2.0) * rng.standard_normal()
            distance = math.hypot(px - x, py - y) * (1 + 0.1 * rng.standard_normal())
            localiser.observe(name, bearing, distance if ranges else None)
        ex, ey, eh = localiser.pose
        yield math.hypot(ex - x, ey - y), abs(wrap(eh - heading))


def test_the_filter_converges_from_a_wrong_start_within_a_few_sightings():
    start = (-1.0, -0.6, 0.0)  # the truth is (-1.5, -1.0, 0.3): 0.64 m and 17 degrees off
    localiser = Localiser(POSTS, start=start, start_sigma=(0.5, 0.5, 0.6))
    errors = list(drive(localiser, 120))
    position, heading = errors[1]  # after two sweeps of the head
    assert position < 0.2 and heading < math.radians(5)
    # And it stays there, though the odometry is 10 % long: every later sweep pulls it back.
    assert all(p < 0.2 and h < math.radians(8) for p, h in errors[1:])
    assert np.sqrt(localiser.covariance[0, 0]) < 0.15


def test_bearings_alone_triangulate_once_the_robot_has_turned_between_posts():
    localiser = Localiser(POSTS, start=(-1.2, -0.8, 0.2), start_sigma=(0.4, 0.4, 0.4))
    errors = list(drive(localiser, 240, ranges=False, sight_every=4))
    assert errors[-1][0] < 0.25 and errors[-1][1] < math.radians(8)


def test_odometry_alone_drifts_and_its_uncertainty_says_so():
    localiser = Localiser(POSTS, start=(-1.5, -1.0, 0.3), start_sigma=(0.01, 0.01, 0.01))
    list(drive(localiser, 120, sight_every=10**6))
    x, y, heading = -1.5, -1.0, 0.3  # the true walk: 120 steps of 3 cm, turning 0.015 rad
    for _ in range(120):
        x, y = x + 0.03 * math.cos(heading + 0.0075), y + 0.03 * math.sin(heading + 0.0075)
        heading += 0.015
    error = math.hypot(localiser.pose[0] - x, localiser.pose[1] - y)
    sigma = math.sqrt(localiser.covariance[0, 0] + localiser.covariance[1, 1])
    assert error > 0.2  # 3.6 m walked on odometry 10 % long
    assert error < 3.0 * sigma  # and the filter knows it is that unsure
    assert localiser.refused == 0


def test_a_sighting_far_from_where_the_post_should_be_is_refused():
    localiser = Localiser(POSTS, start=(0.0, 0.0, 0.0), start_sigma=(0.05, 0.05, 0.05))
    before = localiser.pose
    expected_bearing, expected_range = localiser.expected("pink-blue")
    # The post reported behind the robot (another post taken for it): refused.
    assert not localiser.observe("pink-blue", wrap(expected_bearing + math.pi), expected_range)
    assert localiser.pose == before and localiser.refused == 1
    # Where it should be: taken, and the pose hardly moves.
    assert localiser.observe("pink-blue", expected_bearing, expected_range)
    assert math.hypot(localiser.pose[0] - before[0], localiser.pose[1] - before[1]) < 0.01


def test_unknown_landmarks_are_refused_clearly():
    localiser = Localiser(POSTS, start=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="no landmark 'green-pink'; the localiser knows"):
        localiser.observe("green-pink", 0.0, 1.0)
    with pytest.raises(ValueError, match="at least one landmark"):
        Localiser({}, start=(0.0, 0.0, 0.0))


def test_the_filter_learns_a_gait_that_drifts_and_falls_short():
    """A robot whose steps cover 88 % of their length and drift 4 degrees to the left each,
    walking straight by its own commands: without learning both, its believed heading would
    leave the truth by 4 degrees a step."""
    rng = np.random.default_rng(3)
    truth = [-1.5, -1.0, 0.2]
    localiser = Localiser(POSTS, start=tuple(truth), start_sigma=(0.05, 0.05, 0.05))
    step, share, drift = 0.045, 0.88, math.radians(4.0)
    errors = []
    for k in range(1, 161):
        # It steers back toward heading 0.2 by its belief, as the behaviour does.
        turn = max(-0.3, min(0.3, 0.2 - localiser.pose[2]))
        walked, turned = step * share, turn + drift
        middle = truth[2] + turned / 2
        truth = [
            truth[0] + walked * math.cos(middle),
            truth[1] + walked * math.sin(middle),
            truth[2] + turned,
        ]
        if truth[0] > 1.5:  # back to the west side, as a robot walking rounds would
            truth[0] -= 3.0
            localiser._filter.x[0, 0] -= 3.0
        localiser.predict(step, turn)
        if k % 3 == 0:
            for name, (px, py) in POSTS.items():
                bearing = wrap(math.atan2(py - truth[1], px - truth[0]) - truth[2])
                if abs(bearing) < math.radians(100):
                    noisy = bearing + math.radians(2.0) * rng.standard_normal()
                    distance = math.hypot(px - truth[0], py - truth[1])
                    localiser.observe(name, noisy, distance * (1 + 0.1 * rng.standard_normal()))
        errors.append(math.hypot(localiser.pose[0] - truth[0], localiser.pose[1] - truth[1]))
    assert max(errors[60:]) < 0.15
    assert localiser.drift_rad_per_m * step == pytest.approx(drift, abs=math.radians(1.0))
    assert localiser.stride == pytest.approx(share, abs=0.06)


def test_a_filter_that_lost_its_heading_widens_and_takes_the_posts_again():
    # It believes it faces east; it faces north. Every sighting is refused at first.
    localiser = Localiser(POSTS, start=(0.0, 0.0, 0.0), start_sigma=(0.02, 0.02, 0.02))
    true_heading = math.pi / 2
    for _ in range(12):
        for name, (px, py) in POSTS.items():
            bearing = wrap(math.atan2(py, px) - true_heading)
            if abs(bearing) < math.radians(100):
                localiser.observe(name, bearing, math.hypot(px, py))
    assert localiser.lost >= 1 and localiser.refused >= 6
    assert abs(wrap(localiser.pose[2] - true_heading)) < math.radians(5)
    assert math.hypot(*localiser.pose[:2]) < 0.15
