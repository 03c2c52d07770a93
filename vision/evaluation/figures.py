"""How the evaluations report a figure: rounded to 4 places, None when it was not measured (no
frame counted, no value seen), so a report never shows a 0 that means "nothing". Shared by the
simulator's scoring (``vision.evaluation.evaluate``) and the scoring of a user's own labelled frames
(``vision.evaluation.labelled``), which is robot-side and must not reach the simulator."""

from __future__ import annotations

import statistics


def median(values: list[float]) -> float | None:
    """The median rounded to 4 places, None for no values (a figure that was not measured)."""
    return round(statistics.median(values), 4) if values else None


def rate(n: int, d: int) -> float | None:
    """``n / d`` rounded to 4 places, None when nothing was counted (``d == 0``)."""
    return round(n / d, 4) if d else None
