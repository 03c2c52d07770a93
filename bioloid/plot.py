"""A maze run at a glance: ``bioloid run --plot FILE``.

Left, the arena from above: the corner posts, the walls the robot mapped (red cells), the path
it believed it walked (blue, with its 2-sigma ellipses now and then) and, in simulation, the
true walls (grey), the true path (black), the start and beacon areas and where walls stopped
it (red crosses). Right, the pose error over time in simulation (the distance between the
believed and the true place) beside the 2-sigma the robot claimed; on a robot, the 2-sigma
alone.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure  # a figure of its own: no display, no pyplot state
from matplotlib.patches import Circle, Ellipse, Rectangle

from hal.micro_rato import BEACON_AREA_RADIUS, HALF_X, HALF_Y, START_AREA_RADIUS, post_places

if TYPE_CHECKING:
    from bioloid.run import RunResult

_POST_COLOURS = {"pink": "#e75480", "blue": "#1f4fbf", "yellow": "#e0c000"}
ELLIPSE_EVERY = 15  # steps between the drawn uncertainty ellipses


def plot_run(result: RunResult, path: str | Path) -> Path:
    """Draw ``result`` to ``path`` (the format from its suffix: .png, .svg, .pdf); the file is
    written whole or not at all. Returns the path."""
    target = Path(path)
    figure = Figure(figsize=(13, 5.2))
    arena, errors = figure.subplots(1, 2, gridspec_kw={"width_ratios": [1.45, 1]})
    _draw_arena(arena, result)
    _draw_errors(errors, result)
    figure.suptitle(result.summary(), fontsize=9)
    figure.tight_layout()
    partial = target.with_name(f".{target.name}.partial")
    try:
        figure.savefig(partial, dpi=110, format=target.suffix.lstrip(".") or "png")
        os.replace(partial, target)
    finally:
        partial.unlink(missing_ok=True)
    return target


def _draw_arena(ax: Axes, result: RunResult) -> None:
    ax.add_patch(Rectangle((-HALF_X, -HALF_Y), 2 * HALF_X, 2 * HALF_Y, fill=False, lw=2, ec="0.3"))
    truth = result.truth
    if truth is not None:
        for x0, y0, x1, y1 in truth["walls"]:
            ax.plot([x0, x1], [y0, y1], color="0.55", lw=4, solid_capstyle="butt", zorder=1)
        ax.add_patch(
            Circle(truth["start"], START_AREA_RADIUS, fc="#c8f0c8", ec="green", ls="--", zorder=0)
        )
        ax.add_patch(
            Circle(truth["beacon"], BEACON_AREA_RADIUS, fc="#ffe2c0", ec="#ff8c00", zorder=0)
        )
        ax.plot(*truth["beacon"], "o", color="#ff8c00", ms=7, zorder=3)
    if result.wall_cells is not None and len(result.wall_cells):
        cells = np.asarray(result.wall_cells)
        ax.scatter(
            cells[:, 0],
            cells[:, 1],
            s=6,
            marker="s",
            color="red",
            alpha=0.5,
            lw=0,
            label="walls mapped",
            zorder=2,
        )
    for name, (x, y) in post_places().items():
        top, bottom = name.split("-")
        ax.add_patch(Circle((x, y), 0.07, fc=_POST_COLOURS[bottom], ec="k", zorder=4))
        ax.add_patch(Circle((x, y), 0.035, fc=_POST_COLOURS[top], ec="none", zorder=5))
        ax.annotate(
            name,
            (x, y),
            textcoords="offset points",
            xytext=(0, -14 if y < 0 else 9),
            ha="center",
            fontsize=7,
        )
    believed = [(r.pose, r.covariance) for r in result.track if r.pose is not None]
    if believed:
        xy = np.array([pose[:2] for pose, _ in believed])
        ax.plot(xy[:, 0], xy[:, 1], "--", color="tab:blue", lw=1.3, label="believed path", zorder=6)
        for pose, covariance in believed[::ELLIPSE_EVERY]:
            _ellipse(ax, pose, np.asarray(covariance)[:2, :2])
    true = [(r.true_pose, r.bumped) for r in result.track if r.true_pose is not None]
    if true:
        xy = np.array([pose[:2] for pose, _ in true])
        ax.plot(xy[:, 0], xy[:, 1], color="k", lw=1.1, label="true path", zorder=5)
        bumps = np.array([pose[:2] for pose, bumped in true if bumped])
        if len(bumps):
            ax.plot(
                bumps[:, 0], bumps[:, 1], "x", color="red", ms=8, mew=2, label="bumps", zorder=7
            )
    if result.beacon_believed is not None:
        ax.plot(
            *result.beacon_believed,
            "+",
            color="tab:blue",
            ms=12,
            mew=2,
            label="beacon believed",
            zorder=7,
        )
    ax.set_xlim(-HALF_X - 0.35, HALF_X + 0.35)
    ax.set_ylim(-HALF_Y - 0.35, HALF_Y + 0.35)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.legend(loc="upper center", fontsize=7, ncol=3, bbox_to_anchor=(0.5, -0.12))


def _ellipse(ax: Axes, pose: tuple[float, float, float], covariance: np.ndarray) -> None:
    values, vectors = np.linalg.eigh(covariance)
    angle = math.degrees(math.atan2(vectors[1, -1], vectors[0, -1]))
    width, height = 2 * 2 * np.sqrt(np.maximum(values[::-1], 0.0))  # 2 sigma, both ways
    ax.add_patch(
        Ellipse(
            pose[:2],
            width,
            height,
            angle=angle,
            fill=False,
            ec="tab:blue",
            lw=0.8,
            alpha=0.7,
            zorder=6,
        )
    )


def _draw_errors(ax: Axes, result: RunResult) -> None:
    believed = [r for r in result.track if r.covariance is not None]
    if not believed:
        ax.text(0.5, 0.5, "the robot never knew where it was", ha="center", transform=ax.transAxes)
        return
    t = np.array([r.time_s for r in believed])
    sigma = np.array(
        [
            2 * math.sqrt(float(np.linalg.eigvalsh(np.asarray(r.covariance)[:2, :2]).max()))
            for r in believed
        ]
    )
    ax.plot(t, sigma, color="tab:blue", lw=1, label="believed 2 sigma")
    errors = [r.pose_error_m for r in believed]
    if all(e is not None for e in errors):
        ax.plot(t, np.array(errors, dtype=float), color="k", lw=1.2, label="true error")
    two = [r.time_s for r in believed if r.round == 2]
    if two:
        ax.axvline(two[0], color="0.5", ls=":", lw=1)
        ax.text(two[0], ax.get_ylim()[1] * 0.95, " round two", fontsize=7, va="top")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position error (m)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
