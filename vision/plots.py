"""Pictures of a run, for people: an evaluation against ball distance, a calibration's course.

matplotlib draws to a file (PNG, SVG or PDF by the name's suffix) with the non-interactive Agg
backend, so these work on a robot or in CI with no display.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vision.errors import VisionError


def _figure(rows: int) -> tuple[Any, Any, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, *plt.subplots(rows, 1, figsize=(7.0, 2.6 * rows), sharex=True, squeeze=False)


def _save(plt: Any, figure: Any, path: str | Path) -> None:
    figure.tight_layout()
    try:
        figure.savefig(path, dpi=110)
    except (OSError, ValueError) as exc:
        raise VisionError(f"cannot write the plot {path}: {exc}") from None
    finally:
        plt.close(figure)


def plot_evaluation(
    scenario: str,
    samples: Sequence[tuple[float, bool, float | None]],
    path: str | Path,
    *,
    bin_m: float = 0.25,
) -> None:
    """Detection rate and centre error against the ball's ground distance.

    Parameters
    ----------
    scenario : str
        For the title.
    samples : sequence of (float, bool, float or None)
        Per frame where the ball should be seen: its distance (m), whether it was found, the
        centre error (index-image px) when it was.
    path : str or Path
        The picture to write.
    bin_m : float
        Width of the distance bins (m).
    """
    if not samples:
        raise VisionError(f"{scenario}: no frame should show the ball; nothing to plot")
    distance = np.array([s[0] for s in samples])
    found = np.array([s[1] for s in samples])
    errors = [(d, e) for d, f, e in samples if f and e is not None]
    edges = np.arange(distance.min() // bin_m * bin_m, distance.max() + bin_m, bin_m)
    which = np.clip(np.digitize(distance, edges) - 1, 0, len(edges) - 2)
    centres = (edges[:-1] + edges[1:]) / 2
    rate = [found[which == k].mean() if (which == k).any() else np.nan for k in range(len(centres))]
    plt, figure, axes = _figure(2)
    top, bottom = axes[0][0], axes[1][0]
    top.bar(centres, np.array(rate) * 100, width=bin_m * 0.9, color="tab:orange")
    top.set_ylabel("ball found, %")
    top.set_ylim(0, 105)
    top.set_title(f"vision eval: {scenario} ({len(samples)} frames with the ball in view)")
    if errors:
        bottom.scatter([d for d, _ in errors], [e for _, e in errors], s=8, color="tab:blue")
    bottom.set_ylabel("centre error, px")
    bottom.set_xlabel("ball distance on the ground, m")
    _save(plt, figure, path)


def plot_calibration(
    trace: Sequence[Mapping[str, Any]],
    path: str | Path,
    *,
    msv_target: float,
    msv_band: float,
    uv_target: float,
    uv_band: float,
) -> None:
    """A calibration's course: MSV and U/V against frames with their bands, and each control's
    writes."""
    if not trace:
        raise VisionError("the calibration left no trace to plot")
    frames = np.arange(len(trace))
    plt, figure, axes = _figure(3)
    msv_ax, uv_ax, controls_ax = axes[0][0], axes[1][0], axes[2][0]
    msv_ax.plot(frames, [r["soft_msv"] for r in trace], "o-", label="MSV (interpolated)")
    msv_ax.plot(frames, [r["msv"] for r in trace], ".", alpha=0.5, label="MSV (5 regions)")
    msv_ax.axhspan(msv_target - msv_band, msv_target + msv_band, color="tab:green", alpha=0.15)
    msv_ax.set_ylabel("MSV")
    msv_ax.legend(loc="lower right", fontsize=8)
    msv_ax.set_title("camctl calibrate")
    for key, colour in (("u", "tab:blue"), ("v", "tab:red")):
        values = [np.nan if r.get(key) is None else r[key] for r in trace]
        uv_ax.plot(frames, values, "o-", color=colour, label=key.upper())
    uv_ax.axhspan(uv_target - uv_band, uv_target + uv_band, color="tab:green", alpha=0.15)
    uv_ax.set_ylabel("white reference")
    uv_ax.legend(loc="lower right", fontsize=8)
    names = sorted({name for r in trace for name in r.get("written", {})})
    for name in names:
        values = [r.get("written", {}).get(name, np.nan) for r in trace]
        controls_ax.step(frames, values, where="post", label=name)
    controls_ax.set_yscale("symlog")
    controls_ax.set_ylabel("written")
    controls_ax.set_xlabel("frame")
    controls_ax.legend(loc="upper right", fontsize=8)
    _save(plt, figure, path)
