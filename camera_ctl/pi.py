"""The thesis's PI controller (Appendix A: ``PI(P, I, min, max)``, ``compensate(value, err)``).

Written in incremental ("velocity") form: each call moves the actuator from its current value by

    du = kp * (e[k] - e[k-1]) + ki * e[k]

which is a PI controller whose integral lives in the actuator itself. That gives, with no extra
state, what a position-form PI needs bolted on:

* **output limits and anti-windup**: the output is clamped to ``[minimum, maximum]``; there is
  no separate integrator to wind up while it is, so the loop comes off a limit at once;
* **bumpless hand-over**: the controller starts from whatever value it is handed (the camera's
  current setting, or the other actuator's share when gain saturates and exposure takes over);
* **reset**: the loop starts again from rest: the error before its next step is taken as 0,
  so that step is ``(kp + ki) e``, exactly what ``C(z) = kp + ki / (1 - z^-1)`` gives for a
  step from rest. (Taking the next error itself as the previous one, as this module once did,
  drops the proportional term from the first step: the loop as coded is then not the loop as
  designed, and overshoots more than the design says.)
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PI:
    """Incremental PI controller with output limits.

    Parameters
    ----------
    kp : float
        Proportional gain (output units per unit of error).
    ki : float
        Integral gain (output units per unit of error, per frame).
    minimum, maximum : float
        Output limits.
    """

    kp: float
    ki: float
    minimum: float
    maximum: float
    _previous_error: float = 0.0

    def __post_init__(self) -> None:
        if self.minimum > self.maximum:
            raise ValueError(
                f"PI limits are reversed: minimum {self.minimum} > maximum {self.maximum}"
            )

    def compensate(self, value: float, error: float) -> float:
        """The next output, from the current ``value`` and this frame's ``error``."""
        previous, self._previous_error = self._previous_error, error
        output = value + self.kp * (error - previous) + self.ki * error
        return min(max(output, self.minimum), self.maximum)

    def reset(self) -> None:
        """Start again from rest (see the module docstring)."""
        self._previous_error = 0.0

    def clamp(self, value: float) -> float:
        return min(max(value, self.minimum), self.maximum)
