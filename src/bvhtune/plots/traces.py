"""Fig. 2: one camera's tuning traces under each objective (§3.3, §5.1).

"Changing the feedback function drastically affects the tuning results.  Red optimizes the
rendering time only, whereas green targets the total time of rendering and building the
acceleration structure.  Blue is the configuration recommended by the literature"
(Fig. 2).  §5.1: "When tuning rendering time, the tuning result outperforms the default
configuration ... as shown in the left hand plot.  Considering the total time on the other
hand, the same tuning result shown in the right hand plot degrades performance."

So the left panel shows the *render time* of every iteration of both searches and the
right panel their *total time* (build + render); each panel has the recommended
configuration's own measurement (iteration -1 of the trace files) as a horizontal line.

Reads the tidy trace tables of docs/ARCHITECTURE.md (``traces.csv``, ``recommended.csv``
from ``bvhtune collect-traces``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from bvhtune.plots.style import (
    OBJECTIVE_COLOURS,
    OBJECTIVE_LABELS,
    RECOMMENDED_COLOUR,
    legend_below,
    new_figure,
    require_rows,
)

__all__ = ["TRACE_COLUMNS", "draw_tuning_traces", "measured_times"]

#: columns of the trace tables this figure reads
TRACE_COLUMNS = ("scene", "camera", "objective", "iteration", "feasible", "build_s", "render_s")

#: the panels: what is measured, and its axis label
_PANELS = (
    ("render", "Render time [ms]"),
    ("total", "Total time (build + render) [ms]"),
)

#: the two searches of Fig. 2, in drawing order
_SEARCHES = ("render_time", "total_time")


def measured_times(rows: pd.DataFrame) -> pd.DataFrame:
    """``iteration``, ``render`` and ``total`` (seconds) of trace rows; NaN where the
    configuration could not be built (an infeasible iteration renders nothing)."""
    feasible = rows["feasible"].astype(bool).to_numpy()
    render = rows["render_s"].to_numpy(dtype=np.float64)
    build = rows["build_s"].to_numpy(dtype=np.float64)
    return pd.DataFrame({
        "iteration": rows["iteration"].to_numpy(dtype=np.int64),
        "render": np.where(feasible, render, np.nan),
        "total": np.where(feasible, build + render, np.nan),
    })


def draw_tuning_traces(traces: pd.DataFrame, recommended: pd.DataFrame, scene: str,
                       camera: int):
    """The figure for ``scene``'s camera ``camera``: two panels (render time, total time),
    each with the render-time search (red), the total-time search (green) and the
    recommended configuration (blue)."""
    one = traces[(traces["scene"].astype(str) == scene) & (traces["camera"] == int(camera))]
    require_rows(one, f"scene {scene!r}, camera {camera} in the trace table")
    searches = {}
    # the deterministic twin (config/cost.yaml) searched render_cost alone: draw that
    present = [o for o in (*_SEARCHES, "render_cost") if (one["objective"] == o).any()]
    for objective in present or _SEARCHES:
        rows = one[one["objective"] == objective].sort_values("iteration")
        searches[objective] = measured_times(require_rows(
            rows, f"the {objective} search of scene {scene!r}, camera {camera}"))
    rec = recommended[(recommended["scene"].astype(str) == scene)
                      & (recommended["camera"] == int(camera))]
    require_rows(rec, f"scene {scene!r}, camera {camera} in the recommended table")
    # one measurement serves both objectives (the cache); take the render-time row's
    rec = rec.sort_values("objective")
    rec_times = measured_times(rec.head(1)).iloc[0]

    fig, axes = new_figure(width=9.0, height=3.9, ncols=2)
    for ax, (panel, label) in zip(axes, _PANELS):
        # both searches start from the same simplex, so their first iterations coincide:
        # the render-time search is drawn wider, underneath
        for row, (objective, width) in enumerate(zip(searches, (2.4, 1.0))):
            times = searches[objective]
            ax.plot(times["iteration"], 1e3 * times[panel], color=OBJECTIVE_COLOURS[objective],
                    lw=width, marker=".", ms=3,
                    label=f"search minimising {OBJECTIVE_LABELS[objective]}")
            # an iteration whose configuration Embree could not build renders nothing: a
            # gap in the curve, marked on the axis, one row of marks per search (the two
            # searches' first iterations coincide, and one mark would hide the other)
            failed = times["iteration"][~np.isfinite(times[panel])]
            if len(failed):
                ax.plot(failed, np.full(len(failed), 0.04 * row), ls="none", marker="x", ms=5,
                        color=OBJECTIVE_COLOURS[objective], transform=ax.get_xaxis_transform(),
                        clip_on=False)
        if np.isfinite(rec_times[panel]):
            ax.axhline(1e3 * rec_times[panel], color=RECOMMENDED_COLOUR, lw=1.2,
                       label="recommended configuration (Table 1)")
        ax.set_xlabel("Iteration")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_title("Render time", fontsize="medium")
    axes[1].set_title("Total time", fontsize="medium")
    axes[1].plot([], [], ls="none", marker="x", color="grey", label="configuration not buildable")
    legend_below(axes[1], ncols=2)
    fig.suptitle(f"Fig. 2: tuning traces, {scene}, camera {camera}", fontsize="medium")
    return fig
