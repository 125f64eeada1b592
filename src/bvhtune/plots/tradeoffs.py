"""Figures of the four speed–accuracy studies (:mod:`bvhtune.evaluate.tradeoff`).

Each figure reads one summary table only (written by ``bvhtune tradeoff ...``), so it is
redrawn without measuring anything:

* :func:`draw_frontier` — ``frontier_summary.csv``: fraction of the roofline reached
  against the overhead beyond the roofline, per objective, pooled and per scene;
* :func:`draw_hybrid_run` — ``hybrid_run_summary.csv``: the real ε-greedy tuner's time over
  the camera path, relative to pure search, against ε, beside the paper's extrapolation and
  the recommended configuration;
* :func:`draw_model_size` — ``model_size_summary.csv``: prediction quality and query time
  against the model's bytes;
* :func:`draw_repeats` — ``repeats_summary.csv``: ranking stability and cost against the
  repeats per measurement.

Colours follow :mod:`bvhtune.plots.style`: the recommended configuration blue, the search
black, the nearest-neighbour table orange and the RBF model green (Fig. 5).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import pandas as pd

from bvhtune.plots.style import (
    OBJECTIVE_COLOURS,
    OBJECTIVE_LABELS,
    PREDICTOR_COLOURS,
    PREDICTOR_LABELS,
    RECOMMENDED_COLOUR,
    SEARCH_COLOUR,
    require_rows,
    scene_order,
)

__all__ = [
    "FRONTIER_SUMMARY_COLUMNS",
    "HYBRID_SUMMARY_COLUMNS",
    "MODEL_SIZE_SUMMARY_COLUMNS",
    "REPEATS_SUMMARY_COLUMNS",
    "draw_frontier",
    "draw_hybrid_run",
    "draw_model_size",
    "draw_repeats",
]

FRONTIER_SUMMARY_COLUMNS = ("strategy", "predictor", "start", "epsilon", "iterations",
                            "objective", "scene", "n", "geomean_roofline_fraction",
                            "geomean_overhead")
HYBRID_SUMMARY_COLUMNS = ("objective", "scene", "start", "predictor", "epsilon", "runs",
                          "hybrid_over_search", "recommended_over_search",
                          "extrapolated_over_search", "hybrid_time_min", "hybrid_time_max",
                          "search_time")
MODEL_SIZE_SUMMARY_COLUMNS = ("objective", "scene", "predictor", "n_features",
                              "table_fraction", "memory_bytes", "query_s",
                              "geomean_roofline_fraction", "geomean_speedup_over_search")
REPEATS_SUMMARY_COLUMNS = ("objective", "scene", "repeats", "best_stays_best",
                           "kendall_tau_vs_search", "retest_tau", "retest_same_best",
                           "median_cost_per_measurement_s")

#: how the real tuner's models start: marker and line brightness
_START_STYLE = {"warm": {"marker": "D", "alpha": 1.0}, "empty": {"marker": "v", "alpha": 0.55}}


def _check_columns(table: pd.DataFrame, columns, what: str) -> None:
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ValueError(f"the {what} table lacks the column(s) {missing}")


def _grid(n_panels_per_row_group: int, n_groups: int, ncols: int = 4,
          panel: tuple[float, float] = (3.2, 2.8)):
    """Axes for ``n_groups`` groups (one per objective) of panels, wrapped at ``ncols``."""
    import matplotlib.pyplot as plt

    cols = min(ncols, n_panels_per_row_group)
    rows_per_group = math.ceil(n_panels_per_row_group / cols)
    rows = rows_per_group * n_groups
    fig, axes = plt.subplots(rows, cols, figsize=(panel[0] * cols, panel[1] * rows),
                             layout="constrained", squeeze=False)
    groups = []
    for g in range(n_groups):
        block = axes[g * rows_per_group:(g + 1) * rows_per_group].ravel()
        for ax in block[n_panels_per_row_group:]:
            ax.set_visible(False)
        groups.append(list(block[:n_panels_per_row_group]))
    return fig, groups


def _panel_scenes(table: pd.DataFrame, scenes: Sequence[str] | None) -> list[str]:
    present = [s for s in table["scene"].astype(str).unique() if s != "all"]
    order = scene_order(present, scenes)
    return (["all"] if (table["scene"] == "all").any() else []) + order


def _objectives(table: pd.DataFrame) -> list[str]:
    known = [o for o in OBJECTIVE_LABELS if (table["objective"] == o).any()]
    return known + sorted(set(table["objective"]) - set(known))


# -- study 1 -------------------------------------------------------------------------------
def draw_frontier(summary: pd.DataFrame, scenes: Sequence[str] | None = None):
    """Fraction of the roofline against the overhead beyond it, one panel per objective and
    scene (the scenes pooled first).  The search stopped after k iterations is the black
    line (labelled k), the paper's extrapolation of the hybrid tuner the dashed lines through
    ε, the real hybrid run the solid lines (◆ warm-started, ▼ from empty models)."""
    fig, first, cells = _scene_panels(summary, FRONTIER_SUMMARY_COLUMNS, "frontier summary",
                                      scenes)
    for objective, scene, ax, rows in cells:
        _frontier_panel(ax, rows)
        _label_panel(ax, f"{scene} — {OBJECTIVE_LABELS.get(objective, objective)}",
                     "Overhead beyond the roofline [%]", "Fraction of the roofline")
    return _finish(fig, first, 4,
                   "Tuning frontier: performance reached against time spent beyond the roofline")



def _scene_panels(summary: pd.DataFrame, columns, what: str, scenes):
    """Check a study's summary table and lay out one panel per objective (row) and scene.

    Returns the figure, its first axes (whose artists make the legend) and a list of
    ``(objective, scene, axes, rows of the summary)``, one per panel.
    """
    _check_columns(summary, columns, what)
    summary = require_rows(summary, f"the {what}").copy()
    summary["scene"] = summary["scene"].astype(str)
    panels = _panel_scenes(summary, scenes)
    objectives = _objectives(summary)
    fig, groups = _grid(len(panels), len(objectives))
    cells = [(objective, scene, ax,
              summary[(summary["objective"] == objective) & (summary["scene"] == scene)])
             for objective, axes in zip(objectives, groups) for scene, ax in zip(panels, axes)]
    return fig, groups[0][0], cells


def _label_panel(ax, title: str, xlabel: str, ylabel: str) -> None:
    """Title, axis labels, small ticks and a light grid: one panel of a study's grid."""
    ax.set_title(title, fontsize="small")
    ax.set_xlabel(xlabel, fontsize="small")
    ax.set_ylabel(ylabel, fontsize="small")
    ax.tick_params(labelsize="x-small")
    ax.grid(alpha=0.3)


def _finish(fig, legend_source, ncols: int, title: str):
    """One legend below the grid (from ``legend_source``'s artists) and the figure title."""
    handles, labels = legend_source.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=ncols, fontsize="x-small")
    fig.suptitle(title, fontsize="medium")
    return fig

def _pct(values) -> np.ndarray:
    return 100.0 * np.asarray(values, dtype=np.float64)


def _frontier_panel(ax, rows: pd.DataFrame) -> None:
    x, y = "geomean_overhead", "geomean_roofline_fraction"
    rec = rows[rows["strategy"] == "recommended"]
    if len(rec):
        ax.plot(_pct(rec[x]), rec[y], "s", color=RECOMMENDED_COLOUR, ms=6,
                label="recommended (Table 1)")
    search = rows[rows["strategy"] == "search"].sort_values("iterations")
    if len(search):
        ax.plot(_pct(search[x]), search[y], "-o", color=SEARCH_COLOUR, ms=3.5, lw=1,
                label="Nelder–Mead stopped after k")
        for r in search.itertuples(index=False):
            ax.annotate(f"{int(r.iterations)}", (100 * r.geomean_overhead,
                                                  r.geomean_roofline_fraction),
                        textcoords="offset points", xytext=(3, -8), fontsize=6)
    for predictor, colour in PREDICTOR_COLOURS.items():
        label = PREDICTOR_LABELS.get(predictor, predictor)
        pred = rows[(rows["strategy"] == "prediction") & (rows["predictor"] == predictor)]
        if len(pred):
            ax.plot(_pct(pred[x]), pred[y], "o", color=colour, ms=6, mec="black", mew=0.5,
                    label=f"prediction, {label}")
        ext = rows[(rows["strategy"] == "hybrid_extrapolated")
                   & (rows["predictor"] == predictor)].sort_values("epsilon")
        if len(ext):
            ax.plot(_pct(ext[x]), ext[y], "--^", color=colour, ms=3, lw=0.9,
                    label=f"hybrid extrapolated (ε), {predictor}")
            for r in ext.itertuples(index=False):
                ax.annotate(f"{r.epsilon:g}", (100 * r.geomean_overhead,
                                               r.geomean_roofline_fraction),
                            textcoords="offset points", xytext=(3, 3), fontsize=5.5,
                            color=colour)
        for start, style in _START_STYLE.items():
            run = rows[(rows["strategy"] == "hybrid_run") & (rows["predictor"] == predictor)
                       & (rows["start"] == start)].sort_values("epsilon")
            if len(run):
                ax.plot(_pct(run[x]), run[y], "-", marker=style["marker"], color=colour,
                        alpha=style["alpha"], ms=3.5, lw=1.2,
                        label=f"hybrid run (ε), {predictor}, {start} start")
    _reduced_points(ax, rows, x, y)
    ax.axhline(1.0, color="grey", lw=0.6, ls=":")
    ax.axvline(0.0, color="grey", lw=0.6, ls=":")


#: shades of the sensitivity study's reduced searches, by the number k of searched parameters
_REDUCED_MARKERS = ("<", ">", "P", "X", "*")


def _reduced_points(ax, rows: pd.DataFrame, x: str, y: str) -> None:
    """The sensitivity study's points (issue 18): Nelder–Mead over a scene's top-k
    parameters stopped after each cap (one dotted line per k), and the RBF trained and
    queried on that reduced action space (one marker per k).  The frontier table holds
    them with ``split = -1``: measured on the study's own cameras, not a validation split."""
    if "k" not in rows.columns:
        return
    reduced = rows[rows["strategy"].isin(["reduced_search", "reduced_prediction"])]
    for i, k in enumerate(sorted(reduced["k"].dropna().unique())):
        marker = _REDUCED_MARKERS[i % len(_REDUCED_MARKERS)]
        search = reduced[(reduced["strategy"] == "reduced_search")
                         & (reduced["k"] == k)].sort_values("iterations")
        if len(search):
            ax.plot(_pct(search[x]), search[y], ":", marker=marker, color=SEARCH_COLOUR,
                    ms=3.5, lw=0.9, alpha=0.8, label=f"Nelder–Mead over the top {int(k)}")
        pred = reduced[(reduced["strategy"] == "reduced_prediction") & (reduced["k"] == k)]
        if len(pred):
            ax.plot(_pct(pred[x]), pred[y], marker, color=PREDICTOR_COLOURS.get("rbf", "C1"),
                    ms=6, mec="black", mew=0.5, label=f"RBF over the top {int(k)}")


# -- study 2 -------------------------------------------------------------------------------
def draw_hybrid_run(summary: pd.DataFrame, scenes: Sequence[str] | None = None):
    """The real tuner's cumulative time over the camera path relative to pure search,
    against ε (solid; the bars span the runs), the paper's extrapolation from the two
    modes (dashed) and the recommended configuration (dotted), per objective and scene."""
    fig, first, cells = _scene_panels(summary, HYBRID_SUMMARY_COLUMNS, "hybrid-run summary",
                                      scenes)
    for objective, scene, ax, rows in cells:
        rec = rows["recommended_over_search"]
        if len(rec):
            ax.axhline(float(rec.iloc[0]), color=RECOMMENDED_COLOUR, ls=":", lw=1.2,
                       label="recommended (Table 1)")
        ax.axhline(1.0, color=SEARCH_COLOUR, lw=0.9, label="pure search (baseline)")
        for predictor, colour in PREDICTOR_COLOURS.items():
            for start, style in _START_STYLE.items():
                r = rows[(rows["predictor"] == predictor) & (rows["start"] == start)] \
                    .sort_values("epsilon")
                if r.empty:
                    continue
                eps = r["epsilon"].to_numpy(dtype=np.float64)
                mid = r["hybrid_over_search"].to_numpy(dtype=np.float64)
                low = r["hybrid_time_min"].to_numpy(dtype=np.float64) / r["search_time"].to_numpy()
                high = r["hybrid_time_max"].to_numpy(dtype=np.float64) / r["search_time"].to_numpy()
                ax.errorbar(eps, mid, yerr=[mid - low, high - mid], color=colour,
                            marker=style["marker"], alpha=style["alpha"], ms=3.5, lw=1.2,
                            capsize=2, label=f"real run, {predictor}, {start} start")
                ax.plot(eps, r["extrapolated_over_search"], "--", color=colour,
                        alpha=style["alpha"], lw=0.9,
                        label=f"extrapolated, {predictor}, {start} start")
        _label_panel(ax, f"{scene} — {OBJECTIVE_LABELS.get(objective, objective)}",
                     "ε (probability of exploring)", "Path time / pure search")
    return _finish(fig, first, 3,
                   "The ε-greedy hybrid tuner run along the camera paths (§4, §5)")


# -- study 3 -------------------------------------------------------------------------------
def draw_model_size(summary: pd.DataFrame):
    """Per objective: fraction of the roofline, speedup over search and query time against
    the model's bytes (pooled over the scenes).  RBF feature counts (solid, labelled by
    count), nearest-neighbour table sizes (solid, labelled by fraction of the training
    cameras) and the RBF model trained on those smaller training sets (dotted)."""
    _check_columns(summary, MODEL_SIZE_SUMMARY_COLUMNS, "model-size summary")
    summary = require_rows(summary[summary["scene"].astype(str) == "all"],
                           "all scenes in the model-size summary")
    objectives = _objectives(summary)
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    fig, axes = plt.subplots(len(objectives), 3, figsize=(11, 3.2 * len(objectives)),
                             layout="constrained", squeeze=False)
    panels = (("geomean_roofline_fraction", "Fraction of the roofline (geo-mean)"),
              ("geomean_speedup_over_search", "Speedup over search (geo-mean)"),
              ("query_s", "Query time [µs] (median)"))
    for objective, row_axes in zip(objectives, axes):
        rows = summary[summary["objective"] == objective]
        full = rows["table_fraction"] == 1.0
        rbf_features = rows[(rows["predictor"] == "rbf") & full].sort_values("n_features")
        configured = rows[(rows["predictor"] == "rbf") & ~full]["n_features"].dropna().unique()
        rbf_training = rows[(rows["predictor"] == "rbf")
                            & rows["n_features"].isin(configured)].sort_values("table_fraction")
        table = rows[rows["predictor"] == "nearest"].sort_values("table_fraction")
        series = (
            (rbf_features, PREDICTOR_COLOURS["rbf"], "-", "o",
             "RBF model: features", lambda r: f"{int(r.n_features)}"),
            (table, PREDICTOR_COLOURS["nearest"], "-", "s",
             "NN table: fraction of the training cameras", lambda r: f"{r.table_fraction:g}"),
            (rbf_training, PREDICTOR_COLOURS["rbf"], ":", "x",
             "RBF model: fraction of the training cameras", lambda r: f"{r.table_fraction:g}"),
        )
        for ax, (column, ylabel) in zip(row_axes, panels):
            for frame, colour, ls, marker, label, text in series:
                if frame.empty or (frame is rbf_training and len(frame) < 2):
                    continue
                y = frame[column].to_numpy(dtype=np.float64)
                if column == "query_s":
                    y = 1e6 * y
                ax.plot(frame["memory_bytes"], y, ls=ls, marker=marker, color=colour, ms=4,
                        label=label)
                for r, yy in zip(frame.itertuples(index=False), y):
                    ax.annotate(text(r), (r.memory_bytes, yy), textcoords="offset points",
                                xytext=(3, 3), fontsize=6, color=colour)
            ax.set_xscale("log")
            if column == "query_s":
                ax.set_yscale("log")
            ax.set_xlabel("Learned state [bytes]", fontsize="small")
            ax.set_ylabel(ylabel, fontsize="small")
            ax.set_title(OBJECTIVE_LABELS.get(objective, objective), fontsize="small")
            # log axes spanning less than a decade label their minor ticks, in the default
            # size unless told; they overlap at this width
            ax.tick_params(which="both", labelsize="x-small")
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.grid(alpha=0.3, which="both")
    handles, labels = axes[0][0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize="x-small")
    fig.suptitle("Model size against prediction quality and query time (§4.1, §4.2)",
                 fontsize="medium")
    return fig


# -- study 4 -------------------------------------------------------------------------------
def draw_repeats(summary: pd.DataFrame):
    """Against the repeats per measurement (pooled over the scenes): how often the search's
    best configuration stays best, how often two re-measurements agree on the best, the
    Kendall τ against the search's values and between re-measurements; and the cost of one
    measurement."""
    _check_columns(summary, REPEATS_SUMMARY_COLUMNS, "repeats summary")
    summary = require_rows(summary[summary["scene"].astype(str) == "all"],
                           "all scenes in the repeats summary")
    from bvhtune.plots.style import new_figure

    fig, (left, right) = new_figure(width=10.0, height=3.8, ncols=2)
    metrics = (("best_stays_best", "-o", "search's best stays best"),
               ("retest_same_best", "--s", "two re-measurements agree on the best"),
               ("kendall_tau_vs_search", "-.^", "Kendall τ vs. the search"),
               ("retest_tau", ":D", "Kendall τ between re-measurements"))
    for objective in _objectives(summary):
        rows = summary[summary["objective"] == objective].sort_values("repeats")
        colour = OBJECTIVE_COLOURS.get(objective, "grey")
        for column, style, label in metrics:
            left.plot(rows["repeats"], rows[column], style, color=colour, ms=4,
                      label=f"{label} ({objective})")
        # each objective's own top configurations: a total-time search's best build fast,
        # so measuring them costs less than measuring a render-time search's
        right.plot(rows["repeats"], 1e3 * rows["median_cost_per_measurement_s"], "-o",
                   color=colour,
                   label=f"top configurations of the {OBJECTIVE_LABELS.get(objective, objective)}"
                         " searches")
    for ax in (left, right):
        ax.set_xlabel("Repeats per measurement", fontsize="small")
        ax.set_xticks(sorted(summary["repeats"].unique()))
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize="x-small")
    left.set_ylabel("Fraction / Kendall τ", fontsize="small")
    left.set_ylim(-1.05, 1.05)
    left.set_title("Ranking stability of the search's top configurations", fontsize="small")
    left.legend(fontsize=6, loc="lower right")
    right.set_ylabel("Cost per measurement [ms] (median)", fontsize="small")
    right.set_title("What the repeats cost (build + render of every repeat)", fontsize="small")
    right.legend(fontsize="x-small")
    return fig
