"""Figures of the sensitivity study (issue 18): which parameters matter, where, and with whom.

* :func:`draw_morris_heatmap` — per objective, parameters × scenes: left μ* (importance),
  right σ (interaction or non-linearity), both divided by the scene's largest μ* so that
  scenes whose times differ by orders of magnitude share one colour scale.  Values are the
  means over the cameras studied (``morris_analysis.csv`` of the sensitivity stage,
  :data:`bvhtune.tune.sensitivity.ANALYSIS_COLUMNS`).
* :func:`draw_importance_path` — per scene, the rank of every parameter at the start,
  middle and end of the camera path (viewpoint sensitivity), from the Sobol total-order
  indices (:data:`bvhtune.evaluate.sensitivity.INDEX_COLUMNS`) or Morris μ*.
* :func:`draw_interactions` — per scene, the pairs with the largest second-order Sobol
  index on the surrogate (:data:`bvhtune.evaluate.sensitivity.PAIR_COLUMNS`), with their
  bootstrap confidence; hatched when the surrogate's R² is poor.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from bvhtune.bvh.config import PARAMETER_NAMES
from bvhtune.plots.style import COLUMN_WIDTH, OBJECTIVE_COLOURS, OBJECTIVE_LABELS, \
    new_figure, panel_grid, require_rows, scene_order

__all__ = ["draw_importance_path", "draw_interactions", "draw_morris_heatmap"]

#: the order of the positions along the path
POSITIONS = ("start", "middle", "end")


def _check(table: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ValueError(f"the {what} table lacks the column(s) {missing}")


def _objective_rows(table: pd.DataFrame, objective: str, what: str) -> pd.DataFrame:
    if objective not in OBJECTIVE_LABELS:
        raise ValueError(f"unknown objective {objective!r}; the objectives are "
                         f"{sorted(OBJECTIVE_LABELS)}")
    return require_rows(table[table["objective"] == objective], f"{what}, objective {objective!r}")


def draw_morris_heatmap(analysis: pd.DataFrame, objective: str,
                        scenes: Sequence[str] | None = None):
    """Heatmaps of μ* and σ (relative to the scene's largest μ*), parameters × scenes."""
    _check(analysis, ["scene", "camera", "objective", "parameter", "mu_star", "sigma"],
           "Morris analysis")
    rows = _objective_rows(analysis, objective, "the Morris analysis")
    order = scene_order(rows["scene"], scenes)
    mean = rows.groupby(["scene", "parameter"])[["mu_star", "sigma"]].mean()
    mu = np.full((len(PARAMETER_NAMES), len(order)), np.nan)
    sigma = mu.copy()
    for j, scene in enumerate(order):
        if scene not in mean.index.get_level_values(0):
            continue
        part = mean.loc[scene]
        scale = float(part["mu_star"].max())
        for i, name in enumerate(PARAMETER_NAMES):
            if name in part.index and scale > 0:
                mu[i, j] = part.loc[name, "mu_star"] / scale
                sigma[i, j] = part.loc[name, "sigma"] / scale
    width = max(COLUMN_WIDTH, 1.6 + 1.1 * len(order))
    fig, axes = new_figure(width=width, height=4.2, ncols=2, sharey=True)
    fig.matrices = {"mu_star": mu, "sigma": sigma}
    vmax = max(1.0, float(np.nanmax(sigma)) if np.isfinite(sigma).any() else 1.0)
    for ax, matrix, title, cmap, top in ((axes[0], mu, "μ* (importance)", "viridis", 1.0),
                                         (axes[1], sigma, "σ (interaction, non-linearity)",
                                          "magma", vmax)):
        image = ax.imshow(np.ma.masked_invalid(matrix), aspect="auto", cmap=cmap, vmin=0,
                          vmax=top)
        for (i, j), v in np.ndenumerate(matrix):
            if np.isfinite(v):
                ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=6,
                        color="white" if v < 0.6 * top else "black")
        ax.set_xticks(range(len(order)), order, rotation=30, ha="right", fontsize="small")
        ax.set_title(title, fontsize="small")
        fig.colorbar(image, ax=ax, shrink=0.8, label="relative to the scene's largest μ*")
    axes[0].set_yticks(range(len(PARAMETER_NAMES)), PARAMETER_NAMES, fontsize="small")
    fig.suptitle(f"Morris elementary effects, {OBJECTIVE_LABELS[objective]}",
                 fontsize="medium")
    return fig


def draw_importance_path(table: pd.DataFrame, objective: str, value: str = "ST",
                         scenes: Sequence[str] | None = None):
    """The rank of each parameter (1 = most important) at the positions along each
    scene's path: one panel per scene, one line per parameter.

    ``table`` has ``scene, objective, parameter`` and ``value`` and either ``position``
    (the Sobol index table) or ``camera`` (the Morris analysis: its cameras in order are
    the positions)."""
    _check(table, ["scene", "objective", "parameter", value], "importance")
    rows = _objective_rows(table, objective, "the importance table")
    rows = rows[rows["parameter"].isin(PARAMETER_NAMES)]
    if "position" in rows.columns:
        rows = rows[rows["position"].isin(POSITIONS)]
        rows = rows.assign(_x=rows["position"].map({p: i for i, p in enumerate(POSITIONS)}))
        labels = list(POSITIONS)
    else:
        rows = rows.assign(_x=rows.groupby("scene")["camera"].rank(method="dense") - 1)
        labels = None
    require_rows(rows, f"positions along the path, objective {objective!r}")
    order = scene_order(rows["scene"], scenes)
    import matplotlib.pyplot as plt

    fig, axes = panel_grid(len(order), 4, COLUMN_WIDTH * 1.4, 2.6, 0.8, sharey=True)
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, len(PARAMETER_NAMES), endpoint=False))
    fig.ranks = {}
    for ax, scene in zip(axes, order):
        g = rows[rows["scene"] == scene]
        ranks = g.assign(_rank=g.groupby("_x")[value].rank(ascending=False, method="first"))
        fig.ranks[scene] = ranks
        for c, name in zip(colours, PARAMETER_NAMES):
            p = ranks[ranks["parameter"] == name].sort_values("_x")
            ax.plot(p["_x"], p["_rank"], marker="o", ms=3, lw=1.2, color=c, label=name)
        xs = sorted(ranks["_x"].unique())
        ax.set_xticks(xs, labels if labels else [f"cam {int(c)}" for c in
                                                   sorted(g["camera"].unique())],
                      fontsize="small")
        ax.set_title(scene, fontsize="small")
        ax.grid(alpha=0.3)
    axes[0].set_ylim(len(PARAMETER_NAMES) + 0.5, 0.5)
    axes[0].set_ylabel("rank (1 = most important)")
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncols=6, fontsize="x-small")
    fig.suptitle(f"Importance ranking along the camera path ({value}), "
                 f"{OBJECTIVE_LABELS[objective]}", fontsize="medium")
    return fig


def draw_interactions(pairs: pd.DataFrame, objective: str, top: int = 5,
                      position: str = "path", scenes: Sequence[str] | None = None):
    """Horizontal bars of the ``top`` pairs by S2 per scene (error bars: S2_conf)."""
    _check(pairs, ["scene", "objective", "position", "parameter_1", "parameter_2", "S2",
                   "S2_conf", "reliable"], "Sobol pairs")
    rows = _objective_rows(pairs, objective, "the Sobol pairs")
    rows = require_rows(rows[rows["position"] == position],
                        f"Sobol pairs at position {position!r}")
    order = scene_order(rows["scene"], scenes)
    # a grid of at most three panels per row: the pair names take half a panel's width
    from matplotlib.ticker import MaxNLocator

    ncols = min(3, len(order))
    fig, axes = panel_grid(len(order), ncols, max(COLUMN_WIDTH, 3.8 * ncols),
                           0.32 * top + 1.0, 0.5)
    colour = OBJECTIVE_COLOURS[objective]
    for ax, scene in zip(axes, order):
        g = rows[rows["scene"] == scene].nlargest(top, "S2")[::-1]
        labels = [f"{a} × {b}" for a, b in zip(g["parameter_1"], g["parameter_2"])]
        reliable = bool(g["reliable"].all())
        ax.barh(range(len(g)), g["S2"], xerr=g["S2_conf"], color=colour, alpha=0.7,
                hatch=None if reliable else "//", error_kw={"lw": 0.8})
        ax.set_yticks(range(len(g)), labels, fontsize="x-small")
        ax.axvline(0, color="grey", lw=0.6)
        ax.set_title(scene + ("" if reliable else " (R² poor)"), fontsize="small")
        ax.set_xlabel("S2", fontsize="small")
        ax.tick_params(axis="x", labelsize="x-small")
        ax.xaxis.set_major_locator(MaxNLocator(4))
    fig.suptitle(f"Most interacting pairs (second-order Sobol on the surrogate), "
                 f"{OBJECTIVE_LABELS[objective]}", fontsize="medium")
    return fig


# -- summary.md ------------------------------------------------------------------------------
def summary_section(files: Sequence) -> list[str]:
    """The "Which parameters matter" section of ``summary.md`` (markdown lines; none when
    ``files`` is empty), from the study's tables, told apart by their file names:
    ``top_sets.csv`` and ``surrogates.csv`` of each scene, ``reduced_summary.csv`` and
    ``reduced_rbf_summary.csv``.

    Per scene and objective: the parameters carrying 90% of the total-order variance over
    the path, how that set changes from start to end, unreliable surrogates marked
    (:func:`bvhtune.evaluate.sensitivity.summary_lines`); then the reduced searches per k
    (:func:`bvhtune.tune.reduced.reduced_summary_lines`) and whether they reach the full
    search's roofline in fewer iterations."""
    from pathlib import Path

    from bvhtune.contracts import read_table
    from bvhtune.evaluate.sensitivity import summary_lines
    from bvhtune.tune.reduced import reduced_summary_lines

    tables: dict[str, list[pd.DataFrame]] = {"top_sets": [], "surrogates": [],
                                             "reduced_summary": [], "reduced_rbf_summary": []}
    for file in files:
        name = Path(file).stem
        if name not in tables:
            raise ValueError(f"{file}: not a table of the sensitivity study (expected "
                             f"{', '.join(f'{n}.csv' for n in tables)})")
        tables[name].append(read_table(file, name))
    if not tables["top_sets"]:
        return []
    sets = pd.concat(tables["top_sets"], ignore_index=True)
    out = ["## Which parameters matter (issue 18)", "",
           "The parameters carrying 90% of the summed total-order Sobol indices over the "
           "camera path (a random forest fitted to every measured sample of the scene; "
           "docs/sensitivity.md), and how that set changes between the start, middle and end "
           "cameras. render_cost is the deterministic twin of the timed objectives.", "",
           *summary_lines(sets), ""]
    if tables["surrogates"]:
        s = pd.concat(tables["surrogates"], ignore_index=True)
        weak = s[~s["reliable"].astype(bool)]
        out += [f"Surrogates: held-out R² median {s['r2'].median():.2f} "
                f"(min {s['r2'].min():.2f}) over {len(s)} scene × objective models; "
                f"{len(weak)} below the threshold, their indices marked unreliable.", ""]
    if tables["reduced_summary"]:
        summary = pd.concat(tables["reduced_summary"], ignore_index=True)
        out += ["Reduced searches (Nelder–Mead over each scene's top-k parameters, the others "
                "at the recommended values, on cameras the ranking left out; k = 11 is the "
                "full search):", "", *reduced_summary_lines(summary), ""]
        pooled = summary[(summary["scene"] == "all") & (summary["k"] < len(PARAMETER_NAMES))]
        if len(pooled):
            faster = pooled[(pooled["reached_share"] > 0)
                            & (pooled["median_iterations_to_target"]
                               < pooled["median_full_iterations_to_target"])]
            full = pooled["geomean_final_roofline_fraction"]
            out += [("Reduced searches reach 95% of the full search's best in fewer "
                     "iterations (medians over the searches that reach it) for "
                     + ", ".join(f"{r.objective} top {r.k} ({r.reached_share:.0%} of "
                                 f"{r.cameras} reach it, median "
                                 f"{r.median_iterations_to_target:.0f} against "
                                 f"{r.median_full_iterations_to_target:.0f})"
                                 for r in faster.itertuples())
                     if len(faster) else
                     "No reduced search reaches 95% of the full search's best in fewer "
                     "iterations than the full search (median over the searches that reach "
                     "it)") + f"; their final fraction of the full roofline is "
                    f"{full.min():.0%} to {full.max():.0%} (geometric means per objective and k"
                    + ("; above 100% the reduced searches kept faster frames than the full "
                       "one, and frames of one sample per pixel are noisy timings)."
                       if full.max() > 1 else ")."),
                    ""]
    if tables["reduced_rbf_summary"]:
        rbf = pd.concat(tables["reduced_rbf_summary"], ignore_index=True)
        pooled = rbf[rbf["scene"] == "all"].sort_values(["objective", "k"])
        out += ["The RBF model (§4.2) trained and queried on each reduced action space (the "
                "other parameters held at the recommended values; k = 11 is the unmasked "
                "model), on the same cameras, as a fraction of the full search's roofline "
                "(geometric mean):", ""]
        out += [f"- {r.objective}, top {r.k}: {r.geomean_roofline_fraction:.1%} "
                f"({r.cameras} cameras)" for r in pooled.itertuples(index=False)]
        out.append("")
    return out
