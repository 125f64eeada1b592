"""Fig. 8: break-even points of the Nelder-Mead search against the predictors (§5.2.2).

"The plot shows the number of tuning iterations and thus rendering samples required for
the search to actually outperform the prediction.  The data points the plot is based on
represent the iteration number in which the curves of the cumulative times intersect.
... For visualization, we excluded 875 data points from the plot.  That set includes 30
points for which the break-even point is greater than 10000. ... For 845 points the break
even point is negative, which are cases where the predictor found a better configuration
than the search."

A histogram per predictor of the points classed ``break_even`` by
:func:`bvhtune.evaluate.metrics.break_even_class`; the excluded classes
(``predictor_better``: negative, ``parallel``: beyond
:data:`~bvhtune.evaluate.metrics.BREAK_EVEN_LIMIT`) are counted in the legend, with the
mean of the plotted points as the paper quotes it.

Reads ``predictor_metrics.csv`` of ``bvhtune metrics``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from bvhtune.evaluate.metrics import BREAK_EVEN_LIMIT
from bvhtune.plots.style import OBJECTIVE_LABELS, PREDICTOR_COLOURS, PREDICTOR_LABELS, \
    legend_below, new_figure, require_rows

__all__ = ["METRIC_COLUMNS", "break_even_counts", "draw_break_even"]

METRIC_COLUMNS = ("predictor", "objective", "break_even", "break_even_class")

PREDICTORS = ("nearest", "rbf")


def break_even_counts(metrics: pd.DataFrame, objective: str) -> pd.DataFrame:
    """Per predictor: plotted points, their mean, and the excluded counts by class."""
    rows = require_rows(metrics[metrics["objective"] == objective],
                        f"objective {objective!r} in the predictor metrics")
    out = []
    for predictor, g in rows.groupby("predictor", sort=True):
        classes = g["break_even_class"].astype(str)
        plotted = g.loc[classes == "break_even", "break_even"].to_numpy(dtype=np.float64)
        out.append({
            "predictor": predictor,
            "plotted": int(plotted.size),
            "mean": float(plotted.mean()) if plotted.size else float("nan"),
            "predictor_better": int((classes == "predictor_better").sum()),
            "parallel": int((classes == "parallel").sum()),
            "undefined": int((classes == "undefined").sum()),
        })
    return pd.DataFrame(out)


def draw_break_even(metrics: pd.DataFrame, objective: str = "render_time", bins: int = 20,
                    intervals: pd.DataFrame | None = None):
    """Histograms of the break-even iterations of both predictors, excluded counts stated;
    each mean with its 95% interval (``intervals``: metrics/intervals.csv)."""
    from bvhtune.plots.intervals import legend_interval

    counts = break_even_counts(metrics, objective).set_index("predictor")
    rows = metrics[(metrics["objective"] == objective)
                   & (metrics["break_even_class"].astype(str) == "break_even")]
    predictors = [p for p in PREDICTORS if p in counts.index]
    predictors += sorted(set(counts.index) - set(PREDICTORS))
    data = [rows.loc[rows["predictor"] == p, "break_even"].to_numpy(dtype=np.float64)
            for p in predictors]
    values = np.concatenate([d for d in data if d.size] or [np.array([1.0])])
    top = max(float(values.max()), 1.0)
    positive = values[values > 0]
    bottom = float(positive.min()) if positive.size else 1.0
    # break-even points spread over decades (the paper's means are 362 and 1771, its
    # limit 10000): logarithmic bins then, with a zero (a search that always ran at the
    # roofline) counted in the first bin
    log_scale = top / bottom > 100
    if log_scale:
        edges = np.geomspace(bottom, top, bins + 1)
        data = [np.clip(d, bottom, top) for d in data]
    else:
        edges = np.linspace(0.0, top, bins + 1)
    fig, (ax,) = new_figure(height=4.3)
    labels = []
    for p in predictors:
        c = counts.loc[p]
        plotted, better = int(c["plotted"]), int(c["predictor_better"])
        parallel, undefined = int(c["parallel"]), int(c["undefined"])
        mean = (f"mean {c['mean']:.0f}"
                f"{legend_interval(intervals, objective, p, 'break_even_mean')}"
                if plotted else "no points")
        excluded = (f"excluded: {better} negative (predictor better), "
                    f"{parallel} beyond {BREAK_EVEN_LIMIT:.0f} (parallel)")
        if undefined:
            excluded += f", {undefined} undefined"
        labels.append(f"{PREDICTOR_LABELS.get(p, p)}: {plotted} points, {mean}\n"
                      f"  {excluded}")
    ax.hist(data, bins=edges, color=[PREDICTOR_COLOURS.get(p) for p in predictors],
            label=labels, alpha=0.85)
    if log_scale:
        ax.set_xscale("log")
    ax.set_xlabel("Break-even iteration (search vs. prediction)"
                  + (", log scale" if log_scale else ""))
    ax.set_ylabel("Predictions")
    ax.grid(axis="y", alpha=0.3)
    legend_below(ax, fontsize="x-small")
    ax.set_title(f"Fig. 8: break-even points, minimising {OBJECTIVE_LABELS[objective]} "
                 f"(§5.2.2)", fontsize="medium")
    return fig
