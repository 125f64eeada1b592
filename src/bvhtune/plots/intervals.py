"""The headline numbers' intervals beside the paper's values, for ``summary.md`` and the figures.

:func:`headline_verdicts` maps every summary number of §5.1–5.2 with an interval
(:data:`bvhtune.plots.paper.PAPER_NUMBERS`) to its bootstrap interval
(:mod:`bvhtune.evaluate.intervals`) and gives the mark and the one-sentence verdict
(:func:`bvhtune.evaluate.intervals.paper_verdict`):

* Fig. 4 (``converged_median_speedup``): the median speedup per scene, for each objective
  present (the paper does not say which objective its 11% and 2–4% are); "others" is each
  scene other than sponza against the 2–4% range;
* ``geomean_speedup_over_search``, ``geomean_roofline_fraction``, ``mean_break_even``: all
  scenes pooled (``scene = "all"``);
* ``best_overhead_reduction``: on the scene the paper names when the run has it, else on
  our best scene (the paper's "up to ...", §5.2.2);
* ``break_even_excluded`` is a count, without an interval: not listed.

:func:`interval_text` formats "1.05 [1.02–1.08]" for legends, :func:`draw_interval` draws
an estimate with its interval as an error bar.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import pandas as pd

from bvhtune.evaluate.intervals import paper_verdict
from bvhtune.plots.paper import PAPER_NUMBERS, PaperNumber

__all__ = ["VERDICT_COLUMNS", "draw_interval", "headline_verdicts", "interval_text",
           "verdict_markdown"]

VERDICT_COLUMNS = ("key", "section", "objective", "predictor", "scene", "statistic", "paper",
                   "estimate", "low", "high", "outside", "direction", "mark", "sentence")

_PREDICTORS = {"nearest": "nearest neighbour", "rbf": "RBF"}
_OBJECTIVES = {"render_time": "render time", "total_time": "total time",
               "render_cost": "render cost"}
_STATISTIC = {"geomean_speedup_over_search": "geomean_speedup_over_search",
              "geomean_roofline_fraction": "geomean_roofline_fraction",
              "best_overhead_reduction": "geomean_overhead_reduction",
              "mean_break_even": "break_even_mean"}
_WHAT = {"geomean_speedup_over_search": "Geo-mean speedup over the search",
         "geomean_roofline_fraction": "Geo-mean fraction of the roofline",
         "best_overhead_reduction": "Geo-mean overhead reduction",
         "mean_break_even": "Mean break-even iteration"}
_PERCENT = ("geomean_roofline_fraction", "best_overhead_reduction")


def _pick(table: pd.DataFrame, **where) -> pd.Series | None:
    mask = np.ones(len(table), dtype=bool)
    for k, v in where.items():
        mask &= (table[k] == v).to_numpy()
    rows = table[mask]
    return None if rows.empty else rows.iloc[0]


def _verdict_row(number: PaperNumber, row: pd.Series, what: str, objective, predictor,
                 percent: bool) -> dict:
    v = paper_verdict(row["estimate"], row["low"], row["high"], number.value,
                      bound=number.bound, what=what, percent=percent,
                      confidence=float(row.get("confidence", 0.95)))
    return {"key": number.key, "section": number.section, "objective": objective,
            "predictor": predictor, "scene": row["scene"], "statistic": row["statistic"],
            "paper": number.text(percent=percent), "estimate": row["estimate"],
            "low": row["low"], "high": row["high"], **v}


def headline_verdicts(predictor_intervals: pd.DataFrame, converged_intervals: pd.DataFrame,
                      numbers: Sequence[PaperNumber] = PAPER_NUMBERS) -> pd.DataFrame:
    """One row per paper number and our matching interval (module docstring);
    :data:`VERDICT_COLUMNS`.  The inputs are the tables of
    :func:`bvhtune.evaluate.intervals.predictor_intervals` and
    :func:`~bvhtune.evaluate.intervals.converged_intervals`."""
    rows = []
    fig4 = converged_intervals[converged_intervals["statistic"] == "median_speedup"]
    scenes = [s for s in fig4["scene"].unique() if s != "all"]
    objectives = [o for o in ("render_time", "total_time") if (fig4["objective"] == o).any()]
    for number in numbers:
        if number.key == "converged_median_speedup":
            targets = [number.scene] if number.scene != "others" else \
                [s for s in scenes if s != "sponza"]
            for scene in targets:
                for objective in objectives:
                    row = _pick(fig4, scene=scene, objective=objective)
                    if row is not None:
                        rows.append(_verdict_row(
                            number, row, f"Fig. 4 median speedup, {scene}, "
                            f"{_OBJECTIVES[objective]}", objective, "", False))
            continue
        if number.key not in _STATISTIC:
            continue  # a count (break_even_excluded): no interval
        statistic = _STATISTIC[number.key]
        part = predictor_intervals[(predictor_intervals["statistic"] == statistic)
                                   & (predictor_intervals["objective"] == number.objective)
                                   & (predictor_intervals["predictor"] == number.predictor)]
        if part.empty:
            continue
        if number.key == "best_overhead_reduction":
            row = _pick(part, scene=number.scene)
            if row is None:  # the paper's scene is not in this run: our best scene
                per_scene = part[(part["scene"] != "all") & np.isfinite(part["estimate"])]
                row = None if per_scene.empty else per_scene.loc[per_scene["estimate"].idxmax()]
        else:
            row = _pick(part, scene="all")
        if row is None:
            continue
        what = (f"{_WHAT[number.key]}, {_PREDICTORS.get(number.predictor, number.predictor)}, "
                f"{_OBJECTIVES.get(number.objective, number.objective)}")
        if number.key == "best_overhead_reduction":
            what += f", {row['scene']}"
        rows.append(_verdict_row(number, row, what, number.objective, number.predictor,
                                 number.key in _PERCENT))
    return pd.DataFrame(rows, columns=list(VERDICT_COLUMNS))


def interval_text(estimate: float, low: float, high: float, percent: bool = False) -> str:
    """"1.05 [1.02–1.08]" (or "95.1% [93.0%–97.2%]"); "n/a" for a non-finite estimate."""
    def f(v):
        if not math.isfinite(v):
            return "n/a"
        return f"{100 * v:.1f}%" if percent else f"{v:.3g}"
    if not math.isfinite(estimate):
        return "n/a"
    return f"{f(estimate)} [{f(low)}–{f(high)}]"


def draw_interval(ax, x, estimate, low, high, *, color="black", label=None, **kwargs):
    """An estimate with its interval as an error bar at ``x`` (scalars or arrays)."""
    estimate, low, high = (np.asarray(v, dtype=np.float64) for v in (estimate, low, high))
    err = np.vstack([np.atleast_1d(estimate - low), np.atleast_1d(high - estimate)])
    return ax.errorbar(np.atleast_1d(x), np.atleast_1d(estimate), yerr=err, fmt="o",
                       color=color, capsize=3, label=label, **kwargs)


def verdict_markdown(verdicts: pd.DataFrame) -> str:
    """The verdicts as a markdown list, one sentence per headline number, the numbers whose
    interval leaves out the paper's value marked (:data:`~bvhtune.evaluate.intervals.
    OUTSIDE_MARK`) at the start."""
    lines = []
    for r in verdicts.to_dict("records"):
        lines.append(f"- {r['mark'] + ' ' if r['mark'] else ''}{r['sentence']} ({r['section']})")
    return "\n".join(lines)
