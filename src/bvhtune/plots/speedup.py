"""Fig. 6 and Fig. 9: the predictors' speedups over the search, per scene (§5.2.2, §5.2.3).

"In Figure 6 we show the speedup achieved by the predictors over the search baseline. The
search baselines are the accumulated rendering times for 80 spp for the respective scenes
and camera positions" (§5.2.2, render time); Fig. 9 is the same with total time, where
"the BVH has to be rebuilt every frame" (§5.2.3).  One box per scene and predictor over
the validation cameras of every split; the speedup is ``T / (N t_p)``
(:func:`bvhtune.evaluate.metrics.predictor_metrics`); the legend gives the geometric mean
over all of them, as the paper quotes it ("using the geo-mean").

Reads ``predictor_metrics.csv`` of ``bvhtune metrics``.
"""

from __future__ import annotations

from typing import Sequence

import pandas as pd

from bvhtune.evaluate.metrics import geometric_mean
from bvhtune.plots.converged import grouped_boxes
from bvhtune.plots.style import OBJECTIVE_LABELS, PREDICTOR_COLOURS, PREDICTOR_LABELS, \
    legend_below, new_figure, require_rows, scene_order

__all__ = ["METRIC_COLUMNS", "FIGURE_NUMBERS", "draw_speedup_over_search", "finish_predictor_axes",
           "predictor_series"]

METRIC_COLUMNS = ("scene", "split", "camera", "predictor", "objective",
                  "speedup_over_search", "roofline_fraction")

#: which figure of the paper shows which objective
FIGURE_NUMBERS = {"render_time": "Fig. 6 (§5.2.2)", "total_time": "Fig. 9 (§5.2.3)"}

PREDICTORS = ("nearest", "rbf")


def predictor_series(metrics: pd.DataFrame, objective: str, column: str,
                     scenes: Sequence[str] | None = None):
    """(scene order, {predictor: [values per scene]}, {predictor: geo-mean}) of one
    metric column for one objective."""
    rows = require_rows(metrics[metrics["objective"] == objective],
                        f"objective {objective!r} in the predictor metrics")
    order = scene_order(rows["scene"], scenes)
    predictors = [p for p in PREDICTORS if (rows["predictor"] == p).any()]
    predictors += sorted(set(rows["predictor"]) - set(PREDICTORS))
    series = {p: [rows.loc[(rows["scene"] == s) & (rows["predictor"] == p), column].to_numpy()
                  for s in order] for p in predictors}
    means = {p: geometric_mean(rows.loc[rows["predictor"] == p, column]) for p in predictors}
    return order, series, means


def draw_speedup_over_search(metrics: pd.DataFrame, objective: str,
                             scenes: Sequence[str] | None = None,
                             intervals: pd.DataFrame | None = None):
    """Box plots of the speedup over the search per scene, both predictors side by side;
    the legend's geo-means with their 95% intervals (``intervals``: metrics/intervals.csv)."""
    from bvhtune.plots.intervals import legend_interval

    order, series, means = predictor_series(metrics, objective, "speedup_over_search", scenes)
    fig, (ax,) = new_figure(height=4.3)
    grouped_boxes(ax, order, series, PREDICTOR_COLOURS,
                  {p: f"{PREDICTOR_LABELS.get(p, p)}, geo-mean {means[p]:.3f}"
                      f"{legend_interval(intervals, objective, p, 'geomean_speedup_over_search')}"
                   for p in series})
    finish_predictor_axes(ax, "Speedup over the search",
                          f"{FIGURE_NUMBERS.get(objective, '')}: predictors vs. search, "
                          f"minimising {OBJECTIVE_LABELS[objective]}")
    return fig


def finish_predictor_axes(ax, ylabel: str, title: str) -> None:
    """The parity line at 1 (as fast as the reference), labels, grid and legend (under the
    plot) of the predictor figures (Fig. 6, 7, 9, 10)."""
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)
    legend_below(ax)
    ax.set_title(title, fontsize="medium")
