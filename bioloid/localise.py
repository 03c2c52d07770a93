"""Where the robot is in the arena: an extended Kalman filter over its pose (x, y, heading).

The Micro-Rato arena's corner posts stand at known places, each named by its colours (the
thesis's Bioloid knew them), so a post seen at a bearing (from the image column and the head's
pan) and a range (from its band height) says where the robot is. Between sightings the pose
moves with the gait's odometry, which drifts: a step's length and turn are known only to about
a tenth.

The filter is filterpy's ``ExtendedKalmanFilter``:

* **state** ``(x, y, heading, stride, drift)``: metres in the arena's frame, radians from its
  +x axis, and two facts of this robot's gait that odometry gets wrong the same way every
  step: the share of the commanded length a step really covers (feet slide back on carpet)
  and the turn per metre walked it drifts by (one leg pushes harder). A biped's odometry is
  off mostly by these, not by noise; left out, a robot that drifts 5 degrees a step turns
  its believed heading away from the truth faster than the posts can pull it back, and then
  the gate refuses the posts. The sightings make both observable, so the filter learns them
  as it walks;
* **motion** (``predict``): a step turns half its turn, walks ``stride`` times its length,
  turns the other half; the turn adds ``drift`` times the length; the remaining noise grows
  with the step (``OdometryNoise``); the covariance moves through the motion's Jacobian
  (filterpy's ``predict``), the mean through the motion itself;
* **measurement** (``observe``): the bearing and range of a known landmark,
  ``bearing = atan2(ly - y, lx - x) - heading``, ``range = hypot(lx - x, ly - y)``, bearing
  residuals wrapped to (-pi, pi]; a range is optional (a post cut by the image's edge gives
  only a bearing). A sighting whose Mahalanobis distance exceeds ``GATE`` is refused (a post
  taken for another, a reflection), so one bad detection cannot throw the pose across the
  arena. ``LOST_AFTER`` refusals in a row mean the filter, not the posts, is wrong: its pose
  uncertainty is widened (``LOST_SIGMA``) so the next sightings are taken again.

Angles are radians, lengths metres.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

#: Mahalanobis distance beyond which a sighting is refused (chi-square with 2 degrees of
#: freedom at 99.9 %: sqrt(13.8)).
GATE = 3.7
#: Refused sightings in a row after which the pose is taken to be lost.
LOST_AFTER = 6
#: How far a lost pose's uncertainty is widened: metres (x and y), radians (heading).
LOST_SIGMA = (0.3, 0.3, math.radians(30.0))


@dataclass(frozen=True, slots=True)
class OdometryNoise:
    """How far a step's odometry is trusted (standard deviations).

    Attributes
    ----------
    forward_share : float
        Of the step's length.
    turn_share : float
        Of the step's turn.
    turn_floor_rad : float
        Turn noise of any step, even a straight one (the gait sways).
    """

    forward_share: float = 0.15
    turn_share: float = 0.15
    turn_floor_rad: float = math.radians(1.5)


@dataclass(frozen=True, slots=True)
class GaitPrior:
    """What is known of the robot's gait before it walks (standard deviations, and the
    random walk each allows per step, so a gait that changes as the battery runs down is
    followed).

    Attributes
    ----------
    stride : float
        Share of the commanded step length a step covers.
    stride_sigma : float
    drift_sigma_rad_per_m : float
        Turn per metre walked, radians per metre (mean zero: either side).
    walk_per_step : float
        Random walk of both, per step (in their own units).
    """

    stride: float = 1.0
    stride_sigma: float = 0.1
    drift_sigma_rad_per_m: float = 0.6
    walk_per_step: float = 0.002


@dataclass(frozen=True, slots=True)
class SightingNoise:
    """How far a sighting is trusted: bearing in radians, range as a share of the range."""

    bearing_rad: float = math.radians(3.0)
    range_share: float = 0.15


def wrap(angle: float) -> float:
    """``angle`` in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


class Localiser:
    """The robot's pose from odometry and sightings of known landmarks (module docstring).

    Parameters
    ----------
    landmarks : mapping of str to (float, float)
        Each landmark's name and place in the arena, metres.
    start : (float, float, float)
        The pose believed at the start: x, y (metres), heading (radians).
    start_sigma : (float, float, float)
        How uncertain that is (standard deviations).
    odometry, sighting : OdometryNoise, SightingNoise
    gait : GaitPrior
    """

    def __init__(
        self,
        landmarks: Mapping[str, tuple[float, float]],
        start: tuple[float, float, float],
        start_sigma: tuple[float, float, float] = (0.3, 0.3, math.radians(30.0)),
        *,
        odometry: OdometryNoise | None = None,
        sighting: SightingNoise | None = None,
        gait: GaitPrior | None = None,
    ) -> None:
        if not landmarks:
            raise ValueError("a localiser needs at least one landmark at a known place")
        self.landmarks = {name: (float(x), float(y)) for name, (x, y) in landmarks.items()}
        self.odometry = odometry or OdometryNoise()
        self.sighting = sighting or SightingNoise()
        self.gait = gait or GaitPrior()
        g = self.gait
        self._filter = ExtendedKalmanFilter(dim_x=5, dim_z=2)
        self._filter.x = np.array(
            [[start[0]], [start[1]], [wrap(start[2])], [g.stride], [0.0]], dtype=float
        )
        sigmas = (*start_sigma, g.stride_sigma, g.drift_sigma_rad_per_m)
        self._filter.P = np.diag(np.square(sigmas)).astype(float)
        self.refused = 0
        self.lost = 0  # times the pose was taken to be lost
        self._refused_in_row = 0

    @property
    def pose(self) -> tuple[float, float, float]:
        """x, y (metres), heading (radians)."""
        x, y, heading = self._filter.x[:3, 0]
        return float(x), float(y), float(heading)

    @property
    def covariance(self) -> np.ndarray:
        """The pose's 3x3 covariance (m^2, m rad, rad^2)."""
        return np.array(self._filter.P[:3, :3], dtype=float)

    @property
    def stride(self) -> float:
        """The share of the commanded step length a step covers, as learned so far."""
        return float(self._filter.x[3, 0])

    @property
    def drift_rad_per_m(self) -> float:
        """The turn per metre walked the gait drifts by (positive: left), as learned so far."""
        return float(self._filter.x[4, 0])

    def predict(self, forward_m: float, turn_rad: float) -> None:
        """One step of the gait as commanded: ``forward_m`` walked (negative: backwards),
        ``turn_rad`` turned (positive: left)."""
        f = self._filter
        x, y, heading, stride, drift = f.x[:, 0]
        length = abs(forward_m)
        walked = stride * forward_m
        turned = turn_rad + drift * length
        middle = heading + turned / 2.0
        c, s = math.cos(middle), math.sin(middle)
        # Jacobian of the motion with respect to the state, and the noise of this step.
        f.F = np.array(
            [
                [1.0, 0.0, -walked * s, forward_m * c, -walked * s * length / 2.0],
                [0.0, 1.0, walked * c, forward_m * s, walked * c * length / 2.0],
                [0.0, 0.0, 1.0, 0.0, length],
                [0.0, 0.0, 0.0, 1.0, 0.0],
                [0.0, 0.0, 0.0, 0.0, 1.0],
            ]
        )
        n = self.odometry
        along = n.forward_share * length
        turn = n.turn_share * abs(turn_rad) + n.turn_floor_rad
        direction = np.array([c, s])
        q = np.zeros((5, 5))
        q[:2, :2] = along**2 * np.outer(direction, direction)
        # A turn error swings the step sideways and turns the heading.
        side = np.array([-s, c]) * walked / 2.0
        q[:2, :2] += turn**2 * np.outer(side, side)
        q[2, 2] = turn**2
        q[:2, 2] = q[2, :2] = turn**2 * side
        walk = self.gait.walk_per_step
        q[3, 3] = walk**2
        q[4, 4] = (walk / 0.05) ** 2  # per metre: a step is about 5 cm
        f.Q = q
        f.predict()  # P <- F P F^T + Q, with F the motion's Jacobian at the pose
        # The mean moves by the motion itself, not by its linearisation.
        f.x = np.array(
            [[x + walked * c], [y + walked * s], [wrap(heading + turned)], [stride], [drift]]
        )
        f.x_prior = f.x.copy()

    def expected(self, name: str) -> tuple[float, float]:
        """Bearing (radians, from the heading) and range (metres) of landmark ``name`` from the
        believed pose."""
        lx, ly = self._landmark(name)
        x, y, heading = self.pose
        return wrap(math.atan2(ly - y, lx - x) - heading), math.hypot(lx - x, ly - y)

    def observe(self, name: str, bearing_rad: float, range_m: float | None = None) -> bool:
        """A sighting of landmark ``name``; returns whether it was taken (False: refused by the
        gate, ``refused`` counts it)."""
        lx, ly = self._landmark(name)
        f = self._filter
        s = self.sighting

        def jacobian(state: np.ndarray) -> np.ndarray:
            dx, dy = lx - state[0, 0], ly - state[1, 0]
            q = max(dx * dx + dy * dy, 1e-6)
            r = math.sqrt(q)
            rows = [[dy / q, -dx / q, -1.0, 0.0, 0.0], [-dx / r, -dy / r, 0.0, 0.0, 0.0]]
            return np.array(rows if range_m is not None else rows[:1])

        def measure(state: np.ndarray) -> np.ndarray:
            dx, dy = lx - state[0, 0], ly - state[1, 0]
            values = [wrap(math.atan2(dy, dx) - state[2, 0]), math.hypot(dx, dy)]
            return np.array([values if range_m is not None else values[:1]]).T

        def residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            out: np.ndarray = a - b
            out[0, 0] = wrap(out[0, 0])
            return out

        if range_m is not None:
            z = np.array([[bearing_rad], [range_m]])
            r = np.diag([s.bearing_rad**2, (s.range_share * max(range_m, 0.1)) ** 2])
        else:
            z = np.array([[bearing_rad]])
            r = np.array([[s.bearing_rad**2]])
        h = jacobian(f.x)
        innovation = residual(z, measure(f.x))
        spread = h @ f.P @ h.T + r
        distance = math.sqrt(float((innovation.T @ np.linalg.solve(spread, innovation))[0, 0]))
        if distance > GATE:
            self.refused += 1
            self._refused_in_row += 1
            if self._refused_in_row >= LOST_AFTER:
                self._widen()
            return False
        self._refused_in_row = 0
        f.dim_z = z.shape[0]
        f.update(z, jacobian, measure, R=r, residual=residual)
        f.x[2, 0] = wrap(f.x[2, 0])
        return True

    def _widen(self) -> None:
        """Lost: the pose's uncertainty grows by ``LOST_SIGMA`` so sightings count again."""
        self._filter.P[:3, :3] += np.diag(np.square(LOST_SIGMA))
        self._refused_in_row = 0
        self.lost += 1

    def _landmark(self, name: str) -> tuple[float, float]:
        try:
            return self.landmarks[name]
        except KeyError:
            raise ValueError(
                f"no landmark {name!r}; the localiser knows {', '.join(self.landmarks)}"
            ) from None
