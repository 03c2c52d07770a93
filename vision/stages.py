"""Pipeline stages that state what they require and what they provide, and hold to it.

As in B-Human's module framework, each stage names the data it reads (``requires``) and the data
it writes (``provides``), so the data flow of a pipeline reads off its stage table. The names are
enforced, not just documented:

* when a pipeline is built, ``check_data_flow`` refuses a stage that requires something no
  earlier stage (or the input) provides, and a datum that two stages provide: a refinement of a
  datum gets a name of its own (``ball_detected``, then ``ball_located``, then ``ball_tracked``);
* when a stage runs, it sees only what it requires (``StageInputs``): reading anything else
  raises ``VisionError`` on the first frame, and it must return exactly what it provides.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from vision.errors import VisionError


@dataclass(frozen=True, slots=True)
class StageSpec:
    """What a stage reads and writes, declared beside the code that does the work (each
    detector module has its own: ``vision.ball.BALL_STAGE``, ...), so the data flow reads off
    the modules; ``bind`` makes it a ``Stage`` with the function that runs it."""

    name: str
    requires: tuple[str, ...]
    provides: tuple[str, ...]

    def bind(self, run: Callable[[Mapping[str, Any]], dict[str, Any]]) -> Stage:
        return Stage(self.name, self.requires, self.provides, run)


@dataclass(frozen=True, slots=True)
class Stage:
    """One step of a pipeline: ``run(inputs) -> {datum: value}`` for each of ``provides``."""

    name: str
    requires: tuple[str, ...]
    provides: tuple[str, ...]
    run: Callable[[Mapping[str, Any]], dict[str, Any]]
    # ``provides`` as a set, to check a stage's result against once a frame at little cost
    provided: frozenset[str] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "provided", frozenset(self.provides))


class StageInputs(Mapping[str, Any]):
    """What one stage may read of a frame's data: its ``requires``, nothing else."""

    __slots__ = ("_data", "_stage")

    def __init__(self, stage: Stage, data: Mapping[str, Any]) -> None:
        self._stage = stage
        self._data = data

    def __getitem__(self, key: str) -> Any:
        if key not in self._stage.requires:  # a few names: a tuple scan is as quick as a set
            raise VisionError(
                f"pipeline stage {self._stage.name!r} read {key!r}, which it does not "
                f"require (it requires {', '.join(self._stage.requires) or 'nothing'})"
            )
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._stage.requires)

    def __len__(self) -> int:
        return len(self._stage.requires)


def check_data_flow(stages: Sequence[Stage], given: tuple[str, ...]) -> None:
    """Refuse a stage list in which a stage requires data no earlier stage (or the input)
    provides, or in which a datum has more than one provider."""
    provider = dict.fromkeys(given, "the input")
    for stage in stages:
        missing = [r for r in stage.requires if r not in provider]
        if missing:
            raise VisionError(
                f"pipeline stage {stage.name!r} requires {', '.join(missing)}, "
                "which no earlier stage provides"
            )
        for datum in stage.provides:
            if datum in provider:
                raise VisionError(
                    f"pipeline stages {provider[datum]!r} and {stage.name!r} both provide "
                    f"{datum!r}; give the refinement a name of its own"
                )
            provider[datum] = stage.name


def run_stages(stages: Sequence[Stage], data: dict[str, Any]) -> dict[str, float]:
    """Run ``stages`` in order on ``data`` (each adds what it provides); returns each stage's
    time in milliseconds."""
    timings: dict[str, float] = {}
    clock = time.perf_counter_ns
    for stage in stages:
        start = clock()
        result = stage.run(StageInputs(stage, data))
        if result.keys() != stage.provided:
            raise VisionError(
                f"pipeline stage {stage.name!r} returned {', '.join(sorted(result)) or 'nothing'}"
                f" but provides {', '.join(stage.provides)}"
            )
        data.update(result)
        timings[stage.name] = (clock() - start) / 1e6
    return timings
