"""Fig. 4: speedups of the converged configurations over the recommended one (§5.1).

"Figure 4 shows speedups of converged autotuning runs on the seven scenes. ... Since the
search algorithm starts on the recommended configuration, the converged configuration
never falls below a speedup of 1."  One box per scene and objective over the cameras;
the speedup is ``t_rec / t_roof`` (:func:`bvhtune.evaluate.metrics.converged_speedups`).

Reads ``converged_speedups.csv`` of ``bvhtune metrics``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from bvhtune.plots.style import OBJECTIVE_COLOURS, OBJECTIVE_LABELS, legend_below, \
    new_figure, require_rows, scene_order

__all__ = ["CONVERGED_COLUMNS", "draw_converged_speedups", "grouped_boxes"]

CONVERGED_COLUMNS = ("scene", "camera", "objective", "speedup")

#: Fig. 4 compares the two objectives of the paper (render_cost: the deterministic twin)
_OBJECTIVES = ("render_time", "total_time", "render_cost")


def grouped_boxes(ax, groups: Sequence[str], series: dict[str, list[np.ndarray]],
                  colours: dict[str, str], labels: dict[str, str], width: float = 0.8):
    """Box plots of several series per group, side by side (one colour per series).

    ``series[name][i]`` holds the values of group ``i``; medians are drawn black, outliers
    as small points, boxes from the quartiles, whiskers at 1.5 IQR (matplotlib's default).
    Returns {name: (group indices drawn, matplotlib's boxplot artists)}.
    """
    names = list(series)
    drawn = {}
    step = width / len(names)
    for j, name in enumerate(names):
        positions = np.arange(len(groups)) - width / 2 + step * (j + 0.5)
        data = [np.asarray(v, dtype=np.float64) for v in series[name]]
        data = [v[np.isfinite(v)] for v in data]
        keep = [i for i, v in enumerate(data) if v.size]
        if not keep:
            continue
        parts = ax.boxplot([data[i] for i in keep], positions=positions[keep],
                           widths=step * 0.85, patch_artist=True, manage_ticks=False,
                           medianprops={"color": "black"},
                           flierprops={"marker": ".", "markersize": 3,
                                       "markeredgecolor": colours[name]})
        for box in parts["boxes"]:
            box.set_facecolor(colours[name])
            box.set_alpha(0.6)
        ax.plot([], [], color=colours[name], lw=6, alpha=0.6, label=labels[name])
        drawn[name] = (keep, parts)
    ax.set_xticks(np.arange(len(groups)), groups, rotation=25, ha="right")
    ax.set_xlim(-0.6, len(groups) - 0.4)
    return drawn


def _draw_median_intervals(ax, intervals: pd.DataFrame, order, objectives, drawn) -> None:
    """Each box's median with its 95% bootstrap interval (``converged_intervals.csv``, the
    confirmed values where there are), as an error bar on the box."""
    from bvhtune.plots.intervals import draw_interval

    values = "confirmed" if (intervals["values"] == "confirmed").any() else "single"
    part = intervals[(intervals["statistic"] == "median_speedup")
                     & (intervals["values"] == values)]
    width = 0.8
    step = width / len(objectives)
    for j, o in enumerate(objectives):
        if o not in drawn:
            continue
        xs, est, low, high = [], [], [], []
        for i, scene in enumerate(order):
            row = part[(part["objective"] == o) & (part["scene"] == scene)]
            if len(row):
                xs.append(i - width / 2 + step * (j + 0.5))
                est.append(float(row["estimate"].iloc[0]))
                low.append(float(row["low"].iloc[0]))
                high.append(float(row["high"].iloc[0]))
        if xs:
            draw_interval(ax, xs, est, low, high, color="black", markersize=3, lw=1.2,
                          label=f"median, {int(100 * part['confidence'].iloc[0])}% interval"
                          f" ({values})" if j == 0 else None)


def draw_converged_speedups(speedups: pd.DataFrame, scenes: Sequence[str] | None = None,
                            intervals: pd.DataFrame | None = None):
    """Box plots of the converged speedup per scene, both objectives side by side; with
    ``intervals`` (``converged_intervals.csv``) each median's 95% bootstrap interval."""
    require_rows(speedups, "the converged speedups")
    order = scene_order(speedups["scene"], scenes)
    objectives = [o for o in _OBJECTIVES if (speedups["objective"] == o).any()]
    if not objectives:
        raise ValueError(f"the converged speedups hold neither of the objectives {_OBJECTIVES}")
    series = {o: [speedups.loc[(speedups["scene"] == s) & (speedups["objective"] == o),
                               "speedup"].to_numpy() for s in order] for o in objectives}
    fig, (ax,) = new_figure(height=4.3)
    fig.boxes = grouped_boxes(ax, order, series, OBJECTIVE_COLOURS,
                              {o: f"minimising {OBJECTIVE_LABELS[o]}" for o in objectives})
    if intervals is not None and len(intervals):
        _draw_median_intervals(ax, intervals, order, objectives, fig.boxes)
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_ylabel("Speedup over recommended")
    ax.grid(axis="y", alpha=0.3)
    legend_below(ax, ncols=2)
    ax.set_title("Fig. 4: converged configuration vs. recommended (§5.1)", fontsize="medium")
    return fig
