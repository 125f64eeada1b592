"""Fig. 5: one camera's search trace with the predictors' lines and the roofline (§5.2).

"The jagged black curve shows the measured runtime during every iteration of a
Nelder-Mead search. ... The purple bottom horizontal line represents the tuning curve
(Roofline) of an ideal predictive autotuner: Using the best configuration from the first
iteration. ... the green horizontal line exemplifies the result produced by our
predictor. ... The time required to complete the 80 iterations ... is the area under the
respective curves.  The area highlighted in orange in the figure shows the performance
gain achieved by using the predicted green configuration.  The gray-colored area in turn
shows the missed potential improvement" (§5.2, Fig. 5 on the car scene).

The camera is a validation camera of one split; the search curve values an infeasible
iteration at the recommended configuration (its fallback frame), as the metrics do
(:mod:`bvhtune.evaluate.metrics`).  Reads ``searches.csv`` of ``bvhtune evaluate`` and
``predictor_metrics.csv`` of ``bvhtune metrics``.

Every value of one figure comes from one kind of measurement, so that the areas are the
times its speedups compare and the roofline is what they are measured against:

* ``values="confirmed"`` (a confirmed metrics table, :mod:`bvhtune.evaluate.confirmed`):
  the predictors' lines and the roofline (the search's best configuration) are the
  confirmation's medians, and the search's frames are drawn at the confirmation's speed,
  times the camera's ``search_scale``, as the confirmed metrics count them;
* ``values="single"`` (the paper's method, and the only one a table without confirmation
  has): every value a single frame, the roofline the curve's lowest feasible frame.

A confirmed roofline may lie above the curve's lowest frame: that frame was the search's
luckiest measurement (the winner's curse that the confirmation removes).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from bvhtune.evaluate.confirmed import single_view
from bvhtune.plots.style import (
    MISSED_COLOUR,
    PREDICTOR_COLOURS,
    PREDICTOR_LABELS,
    ROOFLINE_COLOUR,
    SAVED_COLOUR,
    SEARCH_COLOUR,
    legend_below,
    new_figure,
    require_rows,
    value_scale,
)

__all__ = ["SEARCH_COLUMNS", "METRIC_COLUMNS", "VALUES", "draw_example_trace",
           "example_camera"]

#: the kinds of values a figure is drawn from (module docstring)
VALUES = ("confirmed", "single")

SEARCH_COLUMNS = ("scene", "camera", "objective", "iteration", "feasible", "value")
METRIC_COLUMNS = ("scene", "split", "camera", "predictor", "objective", "n_iterations",
                  "search_time", "recommended_value", "roofline_value", "predicted_value",
                  "speedup_over_search")


def example_camera(metrics: pd.DataFrame, scene: str, objective: str, split: int,
                   camera: int | None = None) -> tuple[int, pd.DataFrame]:
    """(camera, its metric rows): ``camera`` or the first validation camera of the split."""
    rows = metrics[(metrics["scene"].astype(str) == scene) & (metrics["objective"] == objective)
                   & (metrics["split"] == int(split))]
    require_rows(rows, f"scene {scene!r}, objective {objective!r}, split {split} in the "
                       f"predictor metrics")
    cameras = sorted(int(c) for c in rows["camera"].unique())
    if camera is None:
        camera = cameras[0]
    elif int(camera) not in cameras:
        raise ValueError(f"camera {camera} is not a validation camera of split {split} for "
                         f"scene {scene!r}; those are {cameras}")
    return int(camera), rows[rows["camera"] == int(camera)]


def draw_example_trace(searches: pd.DataFrame, metrics: pd.DataFrame, scene: str,
                       objective: str = "render_time", split: int = 0,
                       camera: int | None = None, shade: str = "rbf",
                       values: str | None = None):
    """The figure: search curve, each predictor's line, the roofline, and for predictor
    ``shade`` the time saved (orange) and the missed potential (grey).

    ``values``: ``"confirmed"``, ``"single"`` (module docstring) or None, confirmed when the
    table is a confirmed one and single otherwise.
    """
    confirmed_table = "search_scale" in metrics.columns
    if values is None:
        values = "confirmed" if confirmed_table else "single"
    if values not in VALUES:
        raise ValueError(f"values must be one of {list(VALUES)}, got {values!r}")
    if values == "confirmed" and not confirmed_table:
        raise ValueError("values 'confirmed' needs a confirmed predictor metrics table (with "
                         "search_scale and the _single columns); this one has single "
                         "measurements only: use values 'single'")
    if values == "single" and confirmed_table:
        metrics = single_view(metrics)
    camera, rows = example_camera(metrics, scene, objective, split, camera)
    by_predictor = {str(p): r.iloc[0] for p, r in rows.groupby("predictor")}
    if shade not in by_predictor:
        raise ValueError(f"no {shade!r} prediction for scene {scene!r}, camera {camera}; "
                         f"the predictors are {sorted(by_predictor)}")
    first = rows.iloc[0]
    search = searches[(searches["scene"].astype(str) == scene)
                      & (searches["camera"] == camera) & (searches["objective"] == objective)]
    search = require_rows(search, f"the {objective} search of scene {scene!r}, camera "
                                  f"{camera}").sort_values("iteration")
    # an infeasible iteration renders its frame with the recommended configuration
    frames = np.where(search["feasible"].astype(bool), search["value"].to_numpy(float),
                      float(first["recommended_value_single" if values == "confirmed"
                                  else "recommended_value"]))
    if values == "confirmed":
        frames = frames * float(first["search_scale"])  # at the confirmation's speed
    iterations = search["iteration"].to_numpy(dtype=np.float64)
    scale, label = value_scale(objective)
    y_search = scale * frames
    y_roof = scale * float(first["roofline_value"])
    y_pred = scale * float(by_predictor[shade]["predicted_value"])

    fig, (ax,) = new_figure(height=4.7)
    ax.fill_between(iterations, y_pred, y_search, where=y_search > y_pred, interpolate=True,
                    color=SAVED_COLOUR, alpha=0.8, lw=0, label="time saved by not searching")
    if y_pred > y_roof:
        ax.fill_between(iterations, y_roof, y_pred, color=MISSED_COLOUR, alpha=0.8, lw=0,
                        label="missed potential gain")
    ax.plot(iterations, y_search, color=SEARCH_COLOUR, lw=1.2,
            label="tuning (Nelder-Mead)" + (f", frames × {float(first['search_scale']):.3g} "
                                           "(the confirmation's speed)"
                                           if values == "confirmed" else ""))
    for predictor, row in sorted(by_predictor.items()):
        ax.axhline(scale * float(row["predicted_value"]), color=PREDICTOR_COLOURS.get(predictor),
                   lw=1.6, label=f"{PREDICTOR_LABELS.get(predictor, predictor)}: speedup "
                                 f"{float(row['speedup_over_search']):.3f} over the search")
    ax.axhline(y_roof, color=ROOFLINE_COLOUR, lw=1.6, ls="--",
               label="roofline (the search's best, confirmed)" if values == "confirmed"
               else "roofline (best found)")
    ax.set_xlim(iterations.min(), iterations.max())
    ax.set_xlabel("Iteration")
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    legend_below(ax, fontsize="x-small")
    ax.set_title(f"Fig. 5: {scene}, camera {camera} (validation, split {split})\n{values} "
                 f"values; shaded: {PREDICTOR_LABELS.get(shade, shade)}", fontsize="medium")
    return fig
