"""The shape every camera control algorithm has, and the one step that runs them.

As libcamera's IPA algorithms (AGC, AWB): an algorithm is ``configure``d once per session with
the camera's control ranges, the tuning and the settings it starts from (``Session``); then, for
each frame, ``process`` reads this frame's statistics from the per-frame context
(``FrameContext``) and updates the algorithm's state, and ``prepare`` writes the controls it
wants next into the same context. What one algorithm learns of a frame that another needs is
passed through the context, not through the caller: the exposure loop records how far the
MSV is from its target (``msv_error``), and the white balance waits for it to be small.

``run_step`` is the step the one-shot calibration (``camera_ctl.calibrate``) and the daemon
(``camera_ctl.daemon``) share: every algorithm's ``process``, then every ``prepare``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import hal
from camera_ctl.stats import FrameStatistics
from camera_ctl.tuning import Tuning


@dataclass(frozen=True, slots=True)
class Session:
    """What an algorithm is configured with.

    Attributes
    ----------
    infos : mapping of str to hal.ControlInfo
        The camera's control ranges (``camera.control_info()``).
    tuning : Tuning
    start : hal.CameraSettings
        The settings in effect when the loops start.
    reference_exposure : int
        The exposure the exposure loop keeps while gain does the work (gain first, the thesis's
        order): the configuration's exposure.
    """

    infos: Mapping[str, hal.ControlInfo]
    tuning: Tuning
    start: hal.CameraSettings
    reference_exposure: int


@dataclass(slots=True)
class FrameContext:
    """One frame's data, shared by the algorithms of one step (libcamera's frame context).

    Attributes
    ----------
    stats : FrameStatistics
        This frame's statistics.
    exposed_with : hal.CameraSettings
        The settings the frame reports; a controller adds what it wrote since.
    msv_error : float or None
        Written by the exposure loop: the soft MSV minus its target.
    writes : dict
        The controls to write next, filled by the algorithms' ``prepare``.
    """

    stats: FrameStatistics
    exposed_with: hal.CameraSettings
    msv_error: float | None = None
    writes: dict[str, int] = field(default_factory=dict)


class Algorithm(Protocol):
    """A camera control algorithm (see the module docstring)."""

    def configure(self, session: Session) -> None: ...

    def process(self, frame: FrameContext) -> None: ...

    def prepare(self, frame: FrameContext) -> None: ...


def run_step(
    algorithms: Sequence[Algorithm], stats: FrameStatistics, exposed_with: hal.CameraSettings
) -> FrameContext:
    """One control step: every algorithm processes the frame, then each prepares its writes."""
    frame = FrameContext(stats, exposed_with)
    for algorithm in algorithms:
        algorithm.process(frame)
    for algorithm in algorithms:
        algorithm.prepare(frame)
    return frame
