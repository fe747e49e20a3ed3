# SPDX-License-Identifier: MIT
"""Plots of runs (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

from .scenario import Obstacle, ObstacleInterval  # noqa: E402
from .trace import Trace  # noqa: E402


def draw_obstacles(ax: Axes, obstacles: Iterable[Obstacle | ObstacleInterval]) -> None:
    """Obstacles present the whole run: grey, solid edge; obstacles of the
    timeline (added or removed during the run): dashed edge, time span noted."""
    for item in obstacles:
        ob = item.obstacle if isinstance(item, ObstacleInterval) else item
        timed = isinstance(item, ObstacleInterval) and not item.always
        style = {"facecolor": "0.93" if timed else "0.85", "edgecolor": "black", "lw": 1.2, "zorder": 1,
                 "linestyle": "--" if timed else "-"}
        if ob.shape == "box":
            ax.add_patch(Rectangle((ob.x - ob.half_x, ob.y - ob.half_y), 2 * ob.half_x, 2 * ob.half_y, **style))
        elif ob.half_x > 0:
            ax.add_patch(Circle((ob.x, ob.y), ob.half_x, **style))
        else:
            ax.plot([ob.x], [ob.y], "kx", zorder=1)
        model = ob.model()
        if model is not ob:  # the robot's table holds another shape: outline it
            ax.add_patch(Circle((model.x, model.y), model.half_x, fill=False, edgecolor="0.45",
                                lw=0.9, linestyle=":", zorder=1))
            ax.annotate("planner model", (model.x, model.y + model.half_x), fontsize=7,
                        ha="center", va="bottom", color="0.35")
        if timed:
            assert isinstance(item, ObstacleInterval)
            end = "end" if item.t_to == float("inf") else f"{item.t_to:g} s"
            ax.annotate(f"{item.t_from:g} s - {end}", (ob.x, ob.y), fontsize=7, ha="center", va="center")


def draw_path(ax: Axes, trace: Trace, label: str, style: str = "-", color: str | None = None) -> None:
    ax.plot(trace.col("x_true_m"), trace.col("y_true_m"), style, label=label, color=color, lw=1.6, zorder=3)


def plot_run(path: Path, runs: Sequence[tuple[str, Trace, str]], obstacles: Sequence[Obstacle | ObstacleInterval],
             start: tuple[float, float], goal: tuple[float, float], title: str) -> None:
    """One figure: paths (left) and w_o over time (right)."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [1.6, 1]})
    draw_obstacles(ax, obstacles)
    for label, tr, style in runs:
        draw_path(ax, tr, label, style)
        bx.plot(tr.col("t_s"), tr.col("w_o"), style, label=label)
    ax.plot(*start, "ko", ms=5)
    ax.plot(*goal, "k*", ms=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title)
    bx.set_xlabel("t [s]")
    bx.set_ylabel("w_o")
    bx.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
