"""Ball tracking across frames: a constant-velocity Kalman filter (filterpy).

The state is position and velocity in index-image pixels. A detection whose innovation falls
outside the chi-square ``gate`` is an outlier: it does not update the track (a false ball
elsewhere in the image does not drag it). Without an accepted detection the track coasts on
its prediction for up to ``coast_frames`` frames, then ends; a detection while the track has
been coasting for a few frames restarts it there, so a ball that really moved is picked up.
"""

from __future__ import annotations

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from vision.stages import StageSpec

#: The tracking stage (``vision.stages``): the ball across frames, coasting through misses.
BALL_TRACKING_STAGE = StageSpec("ball_tracking", ("ball_located",), ("ball_tracked",))

RESTART_AFTER_MISSES = 3


class BallTracker:
    """Track one ball.

    Parameters
    ----------
    rules : TrackingRules
        ``coast_frames``, ``gate``, ``position_noise`` (px), ``acceleration_noise`` (px/s^2).
    dt : float
        Frame period, s.
    """

    def __init__(self, rules, dt: float = 1.0 / 30.0) -> None:
        self.rules = rules
        self.dt = dt
        self._kf: KalmanFilter | None = None
        self.misses = 0

    def _start(self, z: np.ndarray) -> None:
        kf = KalmanFilter(dim_x=4, dim_z=2)
        dt = self.dt
        kf.F = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
        kf.H = np.array([[1, 0, 0, 0], [0, 1, 0, 0]], dtype=float)
        kf.R *= self.rules.position_noise**2
        kf.Q = Q_discrete_white_noise(
            dim=2, dt=dt, var=self.rules.acceleration_noise**2, block_size=2, order_by_dim=False
        )
        kf.x = np.array([z[0], z[1], 0.0, 0.0])
        kf.P = np.diag([self.rules.position_noise**2] * 2 + [200.0**2] * 2)
        self._kf = kf
        self.misses = 0

    @property
    def active(self) -> bool:
        return self._kf is not None

    def update(
        self, detection: tuple[float, float] | None
    ) -> tuple[tuple[float, float], bool] | None:
        """Feed this frame's detection (or None); returns ``(position, predicted_only)`` or
        None when there is no track."""
        if self._kf is None:
            if detection is None:
                return None
            self._start(np.asarray(detection, dtype=float))
            return (float(detection[0]), float(detection[1])), False
        kf = self._kf
        kf.predict()
        accepted = False
        if detection is not None:
            z = np.asarray(detection, dtype=float)
            innovation = z - kf.H @ kf.x
            s = kf.H @ kf.P @ kf.H.T + kf.R
            if float(innovation @ np.linalg.solve(s, innovation)) <= self.rules.gate:
                kf.update(z)
                accepted = True
            elif self.misses >= RESTART_AFTER_MISSES:
                self._start(z)
                return (float(z[0]), float(z[1])), False
        if accepted:
            self.misses = 0
        else:
            self.misses += 1
            if self.misses > self.rules.coast_frames:
                self._kf = None
                return None
        return (float(kf.x[0]), float(kf.x[1])), not accepted

    def reset(self) -> None:
        self._kf = None
        self.misses = 0
