"""Fig. 7 and Fig. 10: the predictors against the roofline per scene and camera (§5.2.2,
§5.2.3).

"In Figure 7 we compare our predictors against the roofline for every scene and camera
position. ... The geo-mean for both is above 95%. ... the RBF model outperforms the
roofline in several cases" (§5.2.2); Fig. 10 is the same with total time (§5.2.3).  The
roofline is the best configuration the search found for that camera, and the fraction is
``t_roof / t_p`` (1: as good as the roofline; above 1: better than anything the search
tried).  Every point is one prediction (one validation camera of one split), spread
sideways by camera so that each camera has its own column; the boxes summarise each scene.

Reads ``predictor_metrics.csv`` of ``bvhtune metrics``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from bvhtune.plots.converged import grouped_boxes
from bvhtune.plots.speedup import finish_predictor_axes, predictor_series
from bvhtune.plots.style import OBJECTIVE_LABELS, PREDICTOR_COLOURS, PREDICTOR_LABELS, \
    new_figure

__all__ = ["FIGURE_NUMBERS", "draw_roofline_fraction"]

FIGURE_NUMBERS = {"render_time": "Fig. 7 (§5.2.2)", "total_time": "Fig. 10 (§5.2.3)"}


def draw_roofline_fraction(metrics: pd.DataFrame, objective: str,
                           scenes: Sequence[str] | None = None,
                           intervals: pd.DataFrame | None = None):
    """Points per scene and camera (and boxes per scene) of the fraction of the roofline;
    the legend's geo-means with their 95% intervals (``intervals``: metrics/intervals.csv)."""
    from bvhtune.plots.intervals import legend_interval

    order, series, means = predictor_series(metrics, objective, "roofline_fraction", scenes)
    rows = metrics[metrics["objective"] == objective]
    fig, (ax,) = new_figure(height=4.3)
    grouped_boxes(ax, order, series, PREDICTOR_COLOURS,
                  {p: f"{PREDICTOR_LABELS.get(p, p)}, geo-mean {means[p]:.3f}"
                      f"{legend_interval(intervals, objective, p, 'geomean_roofline_fraction')}"
                   for p in series})
    width = 0.8 / len(series)
    for j, predictor in enumerate(series):
        for i, scene in enumerate(order):
            part = rows[(rows["scene"] == scene) & (rows["predictor"] == predictor)]
            cameras = np.sort(part["camera"].unique())
            if not len(cameras):
                continue
            # each camera at its own offset inside the predictor's box
            column = {c: k for k, c in enumerate(cameras)}
            offsets = np.array([column[c] for c in part["camera"]], dtype=np.float64)
            offsets = (offsets + 0.5) / len(cameras) - 0.5
            x = i - 0.4 + width * (j + 0.5) + 0.7 * width * offsets
            ax.scatter(x, part["roofline_fraction"], s=6, color="black", alpha=0.5, lw=0,
                       zorder=3)
    finish_predictor_axes(ax, "Fraction of the roofline (t_roof / t_pred)",
                          f"{FIGURE_NUMBERS.get(objective, '')}: predictors vs. roofline, "
                          f"minimising {OBJECTIVE_LABELS[objective]}")
    return fig
