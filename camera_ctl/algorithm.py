"""The shape every camera control algorithm has, and the one step that runs them.

As libcamera's IPA algorithms (AGC, AWB): an algorithm is ``configure``d once per session with
the camera's control ranges, the tuning and the settings it starts from (``Session``); then, for
each frame, ``process`` reads this frame's statistics from the per-frame context
(``FrameContext``) and updates the algorithm's state, and ``prepare`` writes the controls it
wants next into the same context. What one algorithm learns of a frame that another needs is
passed through the context, not through the caller: the exposure loop records how far the
MSV is from its target (``msv_error``), and the white balance waits for it to be small.

A controller cannot ask a camera which settings exposed a frame: a V4L2 driver reports only
what was last written. Each keeps its own ``WriteHistory`` and the delays of the camera's model
(``camera_ctl.plant``), and so knows what a frame was exposed with from its sequence number.

``run_step`` is the step the one-shot calibration (``camera_ctl.calibrate``) and the daemon
(``camera_ctl.continuous``) share: every algorithm's ``process``, then every ``prepare``.
"""

from __future__ import annotations

from collections import deque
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
    camera : tuple of str, optional
        The camera's ``(backend, card, kernel driver)`` (``camera_ctl.plant.camera_identity``):
        what holds only for the camera the tuning's model was identified on (keeping to whole
        periods of a flickering light, counted in that camera's exposure codes) is done only
        when it is that one.
    """

    infos: Mapping[str, hal.ControlInfo]
    tuning: Tuning
    start: hal.CameraSettings
    reference_exposure: int
    camera: tuple[str, str, str] | None = None


@dataclass(slots=True)
class FrameContext:
    """One frame's data, shared by the algorithms of one step (libcamera's frame context).

    Attributes
    ----------
    stats : FrameStatistics
        This frame's statistics.
    sequence : int
        The frame's sequence number (frames dropped in between count: delays are in frames of
        the sensor).
    msv_error : float or None
        Written by the exposure loop: the soft MSV minus its target.
    writes : dict
        The controls to write next, filled by the algorithms' ``prepare``.
    """

    stats: FrameStatistics
    sequence: int
    msv_error: float | None = None
    writes: dict[str, int] = field(default_factory=dict)


class WriteHistory:
    """The values a controller wrote, and the frame after which it wrote each.

    With the camera's delays it tells which value exposed a frame: a write made after frame
    ``k`` with a delay of ``d`` frames is first seen in frame ``k + d``.

    Parameters
    ----------
    start : mapping of str to float
        The values in effect before the first write.
    delays : mapping of str to int
        Frames of delay of each control.
    """

    KEEP = 16  # writes remembered per control: far more than any delay

    def __init__(self, start: Mapping[str, float], delays: Mapping[str, int]) -> None:
        self._delays = dict(delays)
        self._writes: dict[str, deque[tuple[int, float]]] = {
            name: deque([(-(2**62), value)], maxlen=self.KEEP) for name, value in start.items()
        }

    def write(self, sequence: int, values: Mapping[str, float]) -> None:
        """``values`` were written after frame ``sequence``."""
        for name, value in values.items():
            writes = self._writes[name]
            if writes[-1][1] != value:
                writes.append((sequence, value))

    def in_effect(self, name: str, sequence: int) -> float:
        """The value of ``name`` that exposed frame ``sequence``."""
        shown = sequence - self._delays[name]
        value = self._writes[name][0][1]
        for at, written in self._writes[name]:
            if at > shown:
                break
            value = written
        return value

    def last(self, name: str) -> float:
        return self._writes[name][-1][1]


class FrameClock:
    """Frame numbers the loops can count on: the camera's sequence number where it advances
    (it counts the frames dropped in between, and the delays are in frames of the sensor), one
    more than the last where it does not (a backend that leaves it at 0, or restarts it when
    the stream restarts)."""

    def __init__(self) -> None:
        self._last: int | None = None

    def tick(self, sequence: int) -> int:
        """The number of the frame that carries ``sequence``."""
        last = self._last
        self._last = sequence if last is None or sequence > last else last + 1
        return self._last


class Algorithm(Protocol):
    """A camera control algorithm (see the module docstring)."""

    def configure(self, session: Session) -> None: ...

    def process(self, frame: FrameContext) -> None: ...

    def prepare(self, frame: FrameContext) -> None: ...


def run_step(
    algorithms: Sequence[Algorithm], stats: FrameStatistics, sequence: int
) -> FrameContext:
    """One control step on frame ``sequence``: every algorithm processes the frame, then each
    prepares its writes."""
    frame = FrameContext(stats, sequence)
    for algorithm in algorithms:
        algorithm.process(frame)
    for algorithm in algorithms:
        algorithm.prepare(frame)
    return frame
