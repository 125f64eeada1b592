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


# -- summary.md sections (bvhtune.plots.summary calls them) ---------------------------------
def _interval_cell(row, percent: bool) -> str:
    if row is None or not isinstance(row, dict):
        return "n/a"
    text = interval_text(float(row["estimate"]), float(row["low"]), float(row["high"]), percent)
    return f"{text} {row['mark']}".rstrip()


def interval_section(intervals: pd.DataFrame, converged: pd.DataFrame) -> list[str]:
    """The summary's "Intervals" section: every headline number with its 95% bootstrap
    interval, confirmed and single (the ``values`` column of ``metrics/intervals.csv`` and
    ``metrics/converged_intervals.csv``), the mark where the paper's value lies outside,
    and one sentence per headline number (from the confirmed values when there are)."""
    from bvhtune.evaluate.intervals import OUTSIDE_MARK

    kinds = [v for v in ("confirmed", "single") if (intervals["values"] == v).any()]
    verdicts = {v: headline_verdicts(intervals[intervals["values"] == v],
                                     converged[converged["values"] == v]) for v in kinds}
    if not kinds or verdicts[kinds[0]].empty:
        return []
    key = ["key", "objective", "predictor", "statistic"]
    first = verdicts[kinds[0]]
    rows = []
    for r in first.to_dict("records"):
        percent = r["key"] in _PERCENT
        row = {"result": r["sentence"].split(":")[0] if ":" in r["sentence"] else r["key"],
               "paper": r["paper"]}
        for kind in kinds:
            t = verdicts[kind]
            mask = np.ones(len(t), dtype=bool)
            for k in key:
                mask &= (t[k] == r[k]).to_numpy()
            if r["key"] != "best_overhead_reduction":  # there: each its own best scene
                mask &= (t["scene"] == r["scene"]).to_numpy()
            match = t[mask]
            cell = match.iloc[0].to_dict() if len(match) else None
            row[kind] = _interval_cell(cell, percent)
            if cell is not None and r["key"] == "best_overhead_reduction":
                row[kind] += f" ({cell['scene']})"
        rows.append(row)
    confidence = float(intervals["confidence"].iloc[0]) if len(intervals) else 0.95
    n = int(intervals["n_resamples"].iloc[0]) if len(intervals) else 0
    columns = [("result", "Headline number"), ("paper", "Paper")]
    columns += [(k, f"Ours, {k} [{100 * confidence:.0f}% interval]") for k in kinds]
    lines = ["| " + " | ".join(c[1] for c in columns) + " |",
             "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(str(r[c[0]]) for c in columns) + " |" for r in rows]
    intro = (f"Percentile bootstrap intervals ({n} replicates; cameras resampled within "
             "scenes, crossed with the 80/20 splits; bvhtune.evaluate.intervals). "
             + ("`confirmed`: from the confirmation's medians (docs/confirmation.md); "
                "`single`: from single frames, the paper's method (§5.2.1). "
                if "confirmed" in kinds else
                "The confirmation is off (confirm.repeats 0): single frames only. ")
             + f"{OUTSIDE_MARK} marks a paper value outside our interval.")
    out = ["## Intervals and the paper", "", intro, "", *lines, ""]
    out += [f"Against the paper ({kinds[0]} values), one sentence per headline number:", "",
            verdict_markdown(first), ""]
    return out


def drift_section(drift: pd.DataFrame) -> list[str]:
    """The summary's drift table: per timing job and objective the ratio of its first
    camera's recommended configuration at the end to the start, and whether it exceeds
    the confirmed spread (``confirm/drift.csv``; without a confirmation, unflagged)."""
    if drift is None or drift.empty:
        return ["## Drift", "", "No timing job measured a drift (every measurement was "
                "replayed from the cache, or the jobs ran without probes).", ""]
    flagged = "exceeds_spread" in drift.columns
    lines = ["| job | objective | start | end | end / start | relative spread | flagged |",
             "|---|---|---|---|---|---|---|"]
    for r in drift.to_dict("records"):
        spread = r.get("relative_spread", float("nan"))
        spread = "n/a" if spread is None or not np.isfinite(float(spread)) else \
            f"{100 * float(spread):.1f}%"
        mark = "**yes**" if flagged and bool(r["exceeds_spread"]) else ("no" if flagged else "-")
        lines.append(f"| {r['job']} | {r['objective']} | {float(r['start_value']):.4g} | "
                     f"{float(r['end_value']):.4g} | {float(r['ratio']):.3f} | {spread} | "
                     f"{mark} |")
    n = int(drift["exceeds_spread"].sum()) if flagged else 0
    text = ("Every timing job measures the recommended configuration of its first camera at "
            "its start and at its end, outside the measurement cache (bvhtune.tune.drift). "
            "A job is flagged when |end/start − 1| exceeds the relative spread (IQR over "
            "median) of that configuration's confirmed repeats: its measurements are not "
            "comparable across the job.")
    text += (f" {n} of {len(drift)} rows are flagged." if flagged else
             " Without the confirmation there is no spread to compare with.")
    return ["## Drift", "", text, "", *_drift_direction(drift), *lines, ""]


def _drift_direction(drift: pd.DataFrame) -> list[str]:
    """Per timed objective: how many jobs ended faster than they started, and the geometric
    mean of end / start.  A machine's drift has no preferred sign; a one-sided pattern over
    many jobs points at the process instead (as glibc's malloc growing its mmap threshold
    did: docs/benchmarks/allocator-2026-12-25)."""
    out = []
    for objective, g in drift.groupby("objective", sort=True):
        ratio = g["ratio"].to_numpy(dtype=np.float64)
        ratio = ratio[np.isfinite(ratio) & (ratio > 0)]
        if not len(ratio) or np.all(ratio == 1.0):
            continue  # a deterministic objective: no direction to report
        out.append(f"- {objective}: {int((ratio < 1).sum())} of {len(ratio)} jobs ended faster "
                   f"than they started; geometric mean of end / start "
                   f"{float(np.exp(np.log(ratio).mean())):.3f}.")
    return [*out, ""] if out else []


def confirmation_section(meta: Sequence[dict], trade: pd.DataFrame | None = None,
                         frame_size: pd.DataFrame | None = None) -> list[str]:
    """The summary's lines on what the confirmation measured and cost, and the trade
    (repeats against interval width, frame size against ranking agreement)."""
    if not meta:
        return []
    measurements = sum(int(m.get("measurements", 0)) for m in meta)
    units = sum(int(m.get("units", 0)) for m in meta)
    seconds = sum(float(m.get("measure_s", 0.0)) for m in meta)
    repeats = sorted({int(m.get("repeats", 0)) for m in meta})
    out = ["## Confirmation", "",
           f"{units} distinct configurations (recommended, search best, every predictor's, "
           f"per camera; identical ones measured once) × R = "
           f"{', '.join(map(str, repeats))} interleaved repeats = {measurements} "
           f"measurements in {seconds:.1f} s of measuring, in {len(meta)} timing job(s).", ""]
    if trade is not None and len(trade):
        out += ["What a repeat is worth (the confirmation's rounds re-used as R-repeat "
                "confirmations; bvhtune.evaluate.tradeoff.confirm_repeats):", "",
                "| objective | R | measurements | cost | relative cost | median relative "
                "width of a confirmed value (2·z standard errors) |", "|---|---|---|---|---|---|"]
        for r in trade.to_dict("records"):
            out.append(f"| {r['objective']} | {int(r['repeats'])} | {int(r['measurements'])} | "
                       f"{float(r['cost_s']):.2f} s | {float(r['relative_cost']):.2f} | "
                       f"{100 * float(r['median_relative_width']):.1f}% |")
        out.append("")
    if frame_size is not None and len(frame_size):
        g = frame_size.groupby(["objective", "size_a", "size_b"])
        out += ["Frame size: Kendall τ of a search's top configurations, ranked at two frame "
                "sizes (confirmed medians):", "",
                "| objective | sizes | cameras | median τ | same best |", "|---|---|---|---|---|"]
        for (objective, a, b), h in g:
            out.append(f"| {objective} | {a} vs {b} | {len(h)} | "
                       f"{float(np.nanmedian(h['kendall_tau'])) if h['kendall_tau'].notna().any() else float('nan'):.2f} | "
                       f"{int(h['same_best'].sum())} of {len(h)} |")
        out.append("")
    return out


def legend_interval(intervals: pd.DataFrame | None, objective: str, predictor: str,
                    statistic: str) -> str:
    """" [low–high]": the pooled 95% interval of a figure's summary for its legend (the
    confirmed values where ``metrics/intervals.csv`` has them, as the figure draws); "" when
    there is none."""
    if intervals is None or intervals.empty:
        return ""
    values = "confirmed" if (intervals["values"] == "confirmed").any() else "single"
    row = _pick(intervals, objective=objective, predictor=predictor, statistic=statistic,
                scene="all", values=values)
    if row is None or not (math.isfinite(row["low"]) and math.isfinite(row["high"])):
        return ""
    return f" [{row['low']:.3g}–{row['high']:.3g}]"
