"""The §5.1–5.2 metrics from confirmed values, beside the single-measurement values.

:mod:`bvhtune.evaluate.metrics` computes every metric from single frames, the paper's
method (§5.2.1).  The confirmation stage (:mod:`bvhtune.evaluate.confirm`) re-measures the
configurations the metrics compare, R times each, interleaved; this module substitutes
their **confirmed medians** for the single measurements:

* ``t_rec`` — the ``recommended`` label's confirmed value (Fig. 4's baseline, and the
  fallback of an infeasible prediction);
* ``t_roof`` — the ``search_best`` label's confirmed value: the configuration the search
  found best, measured again (no longer the minimum of N noisy frames, so without the
  winner's curse);
* ``t_p`` — the predictor's label in that split.

What the search *paid*, ``T`` (the sum of its N frames, §5.2.2) and its cumulative curve
(the break-even read off it), is not measured again: a sum of N frames carries little of
one frame's noise and none of a minimum's bias.  But its frames were measured in the tune
job and the confirmed values minutes later in the confirmation job, and the machine's
speed between the two stages entered every ratio of the two (the recommended
configuration's confirmed value over the value measured in the tune job, geo-mean over
cameras, was 0.69 in one default run and 1.23 in the next).  So the search's frames are
put at the confirmation's speed: multiplied, per camera and objective, by
``search_scale = t_rec (confirmed) / t_rec (single)``, the recommended configuration
measured in the confirmation job over the same configuration measured in the tune job
just before that camera's search.  ``search_scale`` is a column of the table; with
``render_cost`` it is exactly 1.  The virtual baseline ``t*`` is the minimum of the
confirmed ``t_roof`` and the confirmed predictions (as in metrics).

The tables keep the column names of the metrics tables, holding the confirmed values, so
:func:`bvhtune.evaluate.metrics.summarise` and the figures read them unchanged; every
substituted or derived column is kept as ``<name>_single`` with the single-measurement
value (:func:`single_view` gives back the paper's table).  A candidate the metrics need
that the confirmation does not hold, or holds for another configuration (a stale
confirmation), is an error naming scene, camera, objective and label.  With
``render_cost`` the confirmed and single values are equal, and so is every metric.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from bvhtune import contracts
from bvhtune.evaluate.confirm import (
    MEDIAN_COLUMNS,
    NO_SPLIT,
    RECOMMENDED_LABEL,
    SEARCH_BEST_LABEL,
    candidates_from_evaluation,
    normalise_candidates,
)
from bvhtune.evaluate.metrics import (
    converged_speedups,
    derived_metrics,
    predictor_metrics,
    summarise,
    summarise_converged,
)

__all__ = [
    "CONVERGED_SUBSTITUTED",
    "PREDICTOR_SUBSTITUTED",
    "confirmed_converged_speedups",
    "confirmed_predictor_metrics",
    "converged_summary_both",
    "single_view",
    "summary_both",
]

_KEY = ["scene", "camera", "objective"]

#: the columns of ``converged_speedups`` that the confirmation replaces (``_single`` kept)
CONVERGED_SUBSTITUTED = ("recommended_value", "converged_value", "speedup")

#: the columns of ``predictor_metrics`` that the confirmation replaces (``_single`` kept;
#: ``search_time`` is scaled, not re-measured: module docstring)
PREDICTOR_SUBSTITUTED = ("search_time", "recommended_value", "roofline_value",
                         "predicted_value", "prediction_feasible", "predictor_time",
                         "speedup_over_search",
                         "roofline_fraction", "virtual_best_value", "search_overhead",
                         "predictor_overhead", "overhead_reduction", "break_even",
                         "break_even_method", "break_even_class")


def _lookup(medians: pd.DataFrame, searches: pd.DataFrame,
            predictions: pd.DataFrame | None) -> pd.DataFrame:
    """The medians of every candidate the metrics need, checked: one row per (scene, camera,
    objective, label, split) with ``confirmed_value``, ``feasible`` and the spreads."""
    contracts.require(medians, MEDIAN_COLUMNS, "confirmed medians")
    need = normalise_candidates(candidates_from_evaluation(searches, predictions))
    key = ["scene", "camera", "objective", "label", "split"]
    have = medians.copy()
    have["scene"] = have["scene"].astype(str)
    have["camera"] = have["camera"].astype(int)
    have["split"] = have["split"].astype(int)
    merged = need.loc[:, [*key, "config_key"]].merge(
        have.loc[:, [*key, "config_key", "feasible", "confirmed_value", "confirmed_mad",
                     "confirmed_iqr", "repeats"]],
        on=key, how="left", suffixes=("", "_confirmed"), validate="one_to_one")
    absent = merged["config_key_confirmed"].isna().to_numpy()
    stale = ~absent & (merged["config_key"] != merged["config_key_confirmed"]).to_numpy()
    for mask, what in ((absent, "is not in the confirmation"),
                       (stale, "was confirmed for another configuration (a stale confirmation? "
                               "run it again)")):
        if mask.any():
            r = merged[mask].iloc[0]
            split = "" if r["split"] == NO_SPLIT else f", split {r['split']}"
            raise ValueError(f"scene {r['scene']!r}, camera {r['camera']}, objective "
                             f"{r['objective']!r}: {r['label']}{split} {what} "
                             f"({int(mask.sum())} such row(s))")
    merged["feasible"] = merged["feasible"].astype(bool)
    return merged


def _label_values(lookup: pd.DataFrame, label: str, prefix: str) -> pd.DataFrame:
    part = lookup[lookup["label"] == label]
    out = part.loc[:, _KEY].copy()
    out[f"{prefix}_value"] = part["confirmed_value"].where(part["feasible"]).to_numpy()
    out[f"{prefix}_iqr"] = part["confirmed_iqr"].to_numpy()
    return out


def _keep_single(frame: pd.DataFrame, columns) -> pd.DataFrame:
    for c in columns:
        frame[f"{c}_single"] = frame[c]
    return frame


def confirmed_converged_speedups(searches: pd.DataFrame, recommended: pd.DataFrame,
                                 medians: pd.DataFrame) -> pd.DataFrame:
    """Fig. 4 from confirmed values: :func:`bvhtune.evaluate.metrics.converged_speedups`
    with ``recommended_value`` = the recommended configuration's confirmed median,
    ``converged_value`` = the search best's, ``speedup`` their ratio; the single values in
    ``<name>_single``, the confirmed IQRs in ``recommended_iqr`` and ``converged_iqr``."""
    single = converged_speedups(searches, recommended)
    lookup = _lookup(medians, searches, None)
    out = _keep_single(single.copy(), CONVERGED_SUBSTITUTED)
    rec = _label_values(lookup, RECOMMENDED_LABEL, "recommended")
    best = _label_values(lookup, SEARCH_BEST_LABEL, "converged")
    out = out.drop(columns=["recommended_value", "converged_value"]) \
        .merge(rec, on=_KEY, how="left", validate="one_to_one") \
        .merge(best, on=_KEY, how="left", validate="one_to_one")
    out["speedup"] = out["recommended_value"] / out["converged_value"]
    first = [c for c in single.columns]
    rest = [c for c in out.columns if c not in first]
    return out.loc[:, first + rest]


def confirmed_predictor_metrics(predictions: pd.DataFrame, searches: pd.DataFrame,
                                recommended: pd.DataFrame, medians: pd.DataFrame) -> pd.DataFrame:
    """Every §5.2 metric from confirmed values (module docstring): the columns of
    :func:`bvhtune.evaluate.metrics.predictor_metrics` with confirmed ``t_rec``, ``t_roof``
    and ``t_p`` and the metrics derived from them, :data:`PREDICTOR_SUBSTITUTED` also as
    ``<name>_single``, and the confirmed IQRs ``roofline_iqr`` and ``predicted_iqr``."""
    single = predictor_metrics(predictions, searches, recommended)
    lookup = _lookup(medians, searches, predictions)
    p = _keep_single(single.copy(), PREDICTOR_SUBSTITUTED)
    rec = _label_values(lookup, RECOMMENDED_LABEL, "rec")
    best = _label_values(lookup, SEARCH_BEST_LABEL, "roof")
    pred = lookup[~lookup["label"].isin([RECOMMENDED_LABEL, SEARCH_BEST_LABEL])]
    pred = pred.rename(columns={"label": "predictor"})
    pred = pred.assign(confirmed_feasible=pred["feasible"]) \
        .loc[:, ["scene", "split", "camera", "objective", "predictor", "confirmed_feasible",
                 "confirmed_value", "confirmed_iqr"]]
    p = p.merge(rec, on=_KEY, how="left", validate="many_to_one") \
        .merge(best, on=_KEY, how="left", validate="many_to_one") \
        .merge(pred, on=["scene", "split", "camera", "objective", "predictor"], how="left",
               validate="one_to_one")
    bad = p["roof_value"].isna() & p["roofline_value_single"].notna()
    if bad.any():
        r = p[bad].iloc[0]
        raise ValueError(f"scene {r['scene']!r}, camera {r['camera']}, objective "
                         f"{r['objective']!r}: the search's best configuration failed to build "
                         f"on confirmation")
    p["recommended_value"] = p["rec_value"]
    p["roofline_value"] = p["roof_value"]
    p["roofline_iqr"] = p["roof_iqr"]
    p["prediction_feasible"] = p["confirmed_feasible"].astype(bool)
    p["predicted_value"] = np.where(p["prediction_feasible"], p["confirmed_value"],
                                    p["recommended_value"])
    p["predicted_iqr"] = np.where(p["prediction_feasible"], p["confirmed_iqr"], p["rec_iqr"])

    # the search's frames at the confirmation's speed (module docstring)
    p["search_scale"] = p["recommended_value"] / p["recommended_value_single"]
    bad = ~(p["search_scale"] > 0) | ~np.isfinite(p["search_scale"])
    if bad.any():
        r = p[bad].iloc[0]
        raise ValueError(f"scene {r['scene']!r}, camera {r['camera']}, objective "
                         f"{r['objective']!r}: the recommended configuration has no positive "
                         f"confirmed and single value to scale the search's frames by")
    # the metrics derived from t_rec, t_roof and t_p, as for single measurements
    p = derived_metrics(p, searches, recommended, search_scale=p["search_scale"].to_numpy())
    columns = [*single.columns, *(f"{c}_single" for c in PREDICTOR_SUBSTITUTED),
               "roofline_iqr", "predicted_iqr", "search_scale"]
    return p.loc[:, columns].reset_index(drop=True)


def single_view(table: pd.DataFrame) -> pd.DataFrame:
    """The single-measurement table (the paper's method) of a confirmed table: every
    ``<name>_single`` column back under ``<name>``, the confirmed-only columns dropped."""
    singles = [c for c in table.columns if c.endswith("_single")]
    if not singles:
        raise ValueError("the table has no _single columns: it is not a confirmed table")
    out = table.drop(columns=[c[:-len("_single")] for c in singles])
    out = out.rename(columns={c: c[:-len("_single")] for c in singles})
    extra = [c for c in ("roofline_iqr", "predicted_iqr", "recommended_iqr", "converged_iqr",
                         "search_scale") if c in out.columns]
    order = [c for c in table.columns if c in out.columns and not c.endswith("_single")]
    return out.drop(columns=extra).loc[:, [c for c in order if c not in extra]]


def _both(confirmed: pd.DataFrame, single: pd.DataFrame, key: list[str]) -> pd.DataFrame:
    return confirmed.merge(single, on=key, how="outer", suffixes=("", "_single"),
                           validate="one_to_one")


def summary_both(confirmed_metrics: pd.DataFrame) -> pd.DataFrame:
    """:func:`bvhtune.evaluate.metrics.summarise` of the confirmed values, with the same
    summary of the single-measurement values as ``<column>_single``."""
    return _both(summarise(confirmed_metrics), summarise(single_view(confirmed_metrics)),
                 ["objective", "predictor", "scene"])


def converged_summary_both(confirmed_speedups: pd.DataFrame) -> pd.DataFrame:
    """:func:`bvhtune.evaluate.metrics.summarise_converged` of the confirmed Fig. 4 values,
    with the single-measurement summary as ``<column>_single``."""
    return _both(summarise_converged(confirmed_speedups),
                 summarise_converged(single_view(confirmed_speedups)), ["objective", "scene"])
