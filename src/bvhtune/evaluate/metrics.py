"""The metrics of §5.1 and §5.2, as tidy tables.

Notation, per scene, camera and objective (render time, total time, or the deterministic
render cost; "time" below means the objective's value of one frame):

* ``t_i``, i = 0 .. N-1 — the search's iterations (N = 80 in the paper, §5.2.1);
* ``T = Σ t_i`` — the search's accumulated time over its N iterations;
* ``t_roof = min t_i`` — the **roofline**, the best configuration the search found
  (§5.2: "We consider as roofline here the best configuration we found using the search");
* ``t_rec`` — Embree's recommended configuration on that camera (the §5.1 baseline);
* ``t_p`` — one frame with the predicted configuration.

With ``render_time`` a frame is rendering only: the search's rebuilds are not charged
(§5.2.2: "we exclude this in our comparison here for fairness").  With ``total_time``
every frame, the predictor's included, is build + render (§5.2.3: "the BVH has to be
rebuilt every frame").

Metrics (one row per scene, split, camera, predictor and objective unless noted):

* **Converged speedup** (Fig. 4, one row per scene, camera, objective):
  ``t_rec / t_roof``.
* **Speedup over search** (Fig. 6, 9): ``T / (N · t_p)`` — "the accumulated rendering
  times for 80 spp" of the search against N frames of the prediction.
* **Fraction of the roofline** (Fig. 7, 10): ``t_roof / t_p`` (1 = as good as the
  roofline; above 1 the prediction beat every configuration the search tried).
* **Overhead** against the **virtual baseline** ``t* = min(t_roof, every prediction for
  that camera and objective)`` — "the best known configuration for a camera and scene ...
  the best among both the search and the predictions to make sure the overhead is
  non-negative" (§5.2.2); the predictions are those of both predictors (nearest, rbf) in
  every split.  A further model evaluated beside them (an RBF variant such as
  ``rbf_bounded``) does not move their baseline; its own rows also count its prediction.  The
  search's overhead is ``o_s = T / (N t*) - 1`` and the predictor's ``o_p = t_p / t* - 1``
  (time beyond the virtual baseline as a fraction of it; both ≥ 0).  Per row the
  **overhead reduction** is ``1 - o_p / o_s`` (1: the predictor removes all of the
  search's overhead; negative: it adds overhead).  The paper's "geo-mean overhead
  reduction" is read as the reduction of the geo-mean overheads, ``1 - (G(1 + o_p) - 1) /
  (G(1 + o_s) - 1)`` with G the geometric mean over the group: the geometric mean is taken
  of the positive time ratios ``1 + o`` (a per-row reduction can be negative and an
  overhead can be exactly 0, neither of which has a geometric mean).
* **Break-even** (Fig. 8): "the iteration number in which the curves of the cumulative
  times intersect" (§5.2.2).  The search's curve is its real cumulative time
  ``C_s(n) = t_0 + ... + t_(n-1)`` for n <= N, linear between iterations, and after its N
  iterations the search continues with its best configuration, ``C_s(n) = T + (n - N)
  t_roof``; the predictor's is ``C_p(n) = n t_p``.  The break-even is the last crossing,
  after which the search stays ahead.  When the search over N frames costs more than the
  predictor (T >= N t_p) the curves cross after N, at the extrapolated
  ``n* = (T - N t_roof) / (t_p - t_roof)`` (``break_even_method = "extrapolated"``); when it
  costs less (n* < N) they last crossed during the search, and that crossing is read off
  the real curves (``"search"``), not extrapolated.  Classes, counted separately as in
  §5.2.2: ``predictor_better`` (t_p < t_roof: n* is negative, extrapolated), ``parallel``
  (n* > 10000, including t_p = t_roof where the curves never cross) and ``break_even``
  (the plotted points).

**Infeasible configurations.**  A configuration Embree cannot build renders no frame with
it; the frame falls back to the recommended configuration: an infeasible search iteration
counts ``t_rec`` in ``T`` (the failed attempt's own time is not measured), and an infeasible
prediction is valued ``t_rec`` (flagged ``prediction_feasible = False``).

Geometric means are used where the paper uses them (speedups over search, roofline
fractions, overhead reductions: "using the geo-mean"); Fig. 4 is summarised by the median
("11% (median)") and break-even by the mean ("the mean break even point is 362").
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from bvhtune.evaluate.protocol import PREDICTORS, objective_values

__all__ = [
    "BREAK_EVEN_LIMIT",
    "break_even",
    "break_even_class",
    "break_even_on_curve",
    "converged_speedups",
    "derived_metrics",
    "geometric_mean",
    "late_best_share",
    "predictor_metrics",
    "search_summary",
    "search_times",
    "summarise",
    "summarise_converged",
    "summarise_models",
]

#: break-even points beyond this are "nearly parallel" curves (§5.2.2)
BREAK_EVEN_LIMIT = 10000.0

_KEY = ["scene", "camera", "objective"]


def geometric_mean(values) -> float:
    """exp(mean(log x)) of positive values; NaN for an empty input or any value <= 0."""
    x = np.asarray(values, dtype=np.float64)
    x = x[~np.isnan(x)]
    if x.size == 0 or np.any(x <= 0):
        return float("nan")
    return float(np.exp(np.mean(np.log(x))))


def break_even(search_time, n_iterations, roofline_value, predicted_value) -> np.ndarray:
    """n* = (T - N t_roof) / (t_p - t_roof): where the cumulative curves cross (Fig. 8).

    +inf when the prediction equals the roofline (parallel curves).
    """
    T = np.asarray(search_time, dtype=np.float64)
    N = np.asarray(n_iterations, dtype=np.float64)
    t_roof = np.asarray(roofline_value, dtype=np.float64)
    t_p = np.asarray(predicted_value, dtype=np.float64)
    gap = t_p - t_roof
    with np.errstate(divide="ignore", invalid="ignore"):
        n = (T - N * t_roof) / gap
    return np.where(gap == 0, np.inf, n)


def break_even_on_curve(times, predicted_value) -> float:
    """The last crossing of the search's real cumulative curve with ``n t_p`` (Fig. 8).

    ``times`` are the search's per-iteration times t_0 .. t_(N-1) (an infeasible iteration
    already replaced by its fallback).  Both curves start at 0; the result is the largest
    n in [0, N] where ``C_s(n) >= n t_p``, interpolated linearly between iterations.  Meant
    for a search that ends below the predictor (``sum(times) < N t_p``); otherwise the
    crossing lies after N and this returns N.
    """
    t = np.asarray(times, dtype=np.float64)
    steps = np.arange(t.size + 1, dtype=np.float64)
    gap = np.concatenate([[0.0], np.cumsum(t)]) - steps * float(predicted_value)
    ahead = np.flatnonzero(gap >= 0)
    k = int(ahead[-1])  # gap[0] = 0, so there is one
    if k == t.size:
        return float(k)
    return float(k + gap[k] / (gap[k] - gap[k + 1]))


def break_even_class(roofline_value, predicted_value, break_even_point) -> np.ndarray:
    """``predictor_better`` / ``parallel`` / ``break_even`` for each point (§5.2.2)."""
    t_roof = np.asarray(roofline_value, dtype=np.float64)
    t_p = np.asarray(predicted_value, dtype=np.float64)
    n = np.asarray(break_even_point, dtype=np.float64)
    out = np.full(n.shape, "break_even", dtype=object)
    out[(t_p == t_roof) | (n > BREAK_EVEN_LIMIT)] = "parallel"
    out[t_p < t_roof] = "predictor_better"
    out[np.isnan(t_p) | np.isnan(t_roof)] = "undefined"
    return out


def _recommended_values(recommended: pd.DataFrame, objectives) -> pd.DataFrame:
    rows = []
    for objective in objectives:
        part = recommended.loc[:, ["scene", "camera"]].copy()
        part["objective"] = objective
        part["recommended_value"] = objective_values(recommended, objective)
        rows.append(part)
    return pd.concat(rows, ignore_index=True)


def search_times(searches: pd.DataFrame, recommended: pd.DataFrame) -> pd.DataFrame:
    """``searches`` with ``recommended_value``, ``time`` (the frame's time: the value, or the
    recommended configuration's for an infeasible iteration) and ``feasible_value``."""
    searches = searches.copy()
    searches["feasible"] = searches["feasible"].astype(bool)
    rec = _recommended_values(recommended, sorted(searches["objective"].unique()))
    searches = searches.merge(rec, on=_KEY, how="left", validate="many_to_one")
    missing = searches["recommended_value"].isna() & ~searches["feasible"]
    if missing.any():
        r = searches[missing].iloc[0]
        raise ValueError(
            f"scene {r['scene']!r}, camera {r['camera']}: an infeasible search iteration needs "
            f"the recommended configuration's measurement (its fallback), which is missing"
        )
    # an infeasible iteration renders its frame with the recommended configuration
    searches["time"] = np.where(searches["feasible"], searches["value"], searches["recommended_value"])
    searches["feasible_value"] = searches["value"].where(searches["feasible"])
    return searches


def search_summary(searches: pd.DataFrame, recommended: pd.DataFrame) -> pd.DataFrame:
    """Per (scene, camera, objective): N, T, t_roof, t_rec and the infeasible count.

    ``searches`` has ``scene, camera, objective, iteration, feasible, value`` (the value
    under the row's own objective); ``recommended`` the measurement columns.
    """
    searches = search_times(searches, recommended)
    grouped = searches.groupby(_KEY, sort=True)
    out = pd.DataFrame({
        "n_iterations": grouped["iteration"].count(),
        "search_time": grouped["time"].sum(min_count=1),
        "roofline_value": grouped["feasible_value"].min(),
        "recommended_value": grouped["recommended_value"].first(),
        "search_infeasible": grouped["feasible"].apply(lambda f: int((~f).sum())),
    }).reset_index()
    return out


def converged_speedups(searches: pd.DataFrame, recommended: pd.DataFrame) -> pd.DataFrame:
    """Fig. 4: speedup t_rec / t_roof of the converged configuration, per camera and objective.

    ``best_iteration`` is the first iteration that reached t_roof: a search whose best came
    late (e.g. in its last 10%, :func:`late_best_share`) had not converged.
    """
    summary = search_summary(searches, recommended)
    out = summary.loc[:, [*_KEY, "n_iterations", "recommended_value", "roofline_value"]].copy()
    out = out.rename(columns={"roofline_value": "converged_value"})
    out["speedup"] = out["recommended_value"] / out["converged_value"]
    times = search_times(searches, recommended)
    times = times[np.isfinite(times["feasible_value"])]
    first = times.sort_values([*_KEY, "feasible_value", "iteration"], kind="mergesort") \
        .groupby(_KEY, sort=True).head(1).loc[:, [*_KEY, "iteration"]] \
        .rename(columns={"iteration": "best_iteration"})
    out = out.merge(first, on=_KEY, how="left", validate="one_to_one")
    return out


def late_best_share(speedups: pd.DataFrame, fraction: float = 0.1) -> pd.DataFrame:
    """Per objective: how many searches found their best in the last ``fraction`` of their
    iterations (``best_iteration >= N - max(1, round(fraction N))``; 0-based iterations).

    §5.2.1 chose 80 iterations as "sufficient for the search to converge"; a large share
    here says the run's N was not.  Columns ``objective, searches, late, share``.
    """
    rows = []
    for objective, g in speedups.groupby("objective", sort=True):
        n = g["n_iterations"].to_numpy(dtype=np.float64)
        tail = np.maximum(1.0, np.round(fraction * n))
        late = g["best_iteration"].to_numpy(dtype=np.float64) >= n - tail
        rows.append({"objective": objective, "searches": int(len(g)), "late": int(late.sum()),
                     "share": float(late.mean()) if len(g) else float("nan")})
    return pd.DataFrame(rows, columns=["objective", "searches", "late", "share"])


def derived_metrics(p: pd.DataFrame, searches: pd.DataFrame,
                    recommended: pd.DataFrame, search_scale=None) -> pd.DataFrame:
    """The §5.2 metrics derived from ``t_p`` (``predicted_value``), ``t_roof``
    (``roofline_value``), ``N`` (``n_iterations``) and ``T`` (``search_time``) of every row
    of ``p`` (one row per scene, split, camera, predictor, objective), written into ``p``:
    predictor time, speedup over the search, fraction of the roofline, the virtual
    baseline, both overheads and their reduction, and the break-even point (read off the
    search's own curve of single frames where the curves cross during the search).
    :func:`predictor_metrics` calls it on single measurements,
    :func:`bvhtune.evaluate.confirmed.confirmed_predictor_metrics` on confirmed ones.

    ``search_scale`` (one positive factor per row of ``p``, default 1) multiplies the
    search's frames, ``T`` and its curve alike, before they are compared; ``search_time``
    is written back scaled."""
    N = p["n_iterations"].to_numpy(dtype=np.float64)
    scale = (np.ones(len(p)) if search_scale is None
             else np.asarray(search_scale, dtype=np.float64))
    T = p["search_time"].to_numpy(dtype=np.float64) * scale
    p["search_time"] = T
    t_p = p["predicted_value"].to_numpy(dtype=np.float64)
    t_roof = p["roofline_value"].to_numpy(dtype=np.float64)

    p["predictor_time"] = N * t_p
    p["speedup_over_search"] = T / (N * t_p)
    p["roofline_fraction"] = t_roof / t_p

    # virtual baseline: the best known for the camera among the search and the two
    # predictors' predictions (a further variant's row also counts its own prediction)
    paper = p["predictor"].isin(PREDICTORS).to_numpy()
    best_prediction = p["predicted_value"].where(paper).groupby([p[k] for k in _KEY]) \
        .transform("min").to_numpy()
    t_star = np.fmin(t_roof, best_prediction)
    t_star = np.where(paper, t_star, np.fmin(t_star, t_p))
    p["virtual_best_value"] = t_star
    o_s = T / (N * t_star) - 1.0
    o_p = t_p / t_star - 1.0
    p["search_overhead"] = o_s
    p["predictor_overhead"] = o_p
    with np.errstate(divide="ignore", invalid="ignore"):
        p["overhead_reduction"] = np.where(o_s > 0, 1.0 - o_p / o_s, np.nan)

    n_star = break_even(T, N, t_roof, t_p)
    # n* < N: the curves last crossed during the search; read that crossing off them
    within = np.flatnonzero((t_p > t_roof) & (n_star < N))
    method = np.full(len(p), "extrapolated", dtype=object)
    if within.size:
        times = search_times(searches, recommended).sort_values([*_KEY, "iteration"])
        curves = {key: g["time"].to_numpy(dtype=np.float64)
                  for key, g in times.groupby(_KEY, sort=False)}
        keys = p.loc[:, _KEY].to_numpy()
        for i in within:
            n_star[i] = break_even_on_curve(curves[tuple(keys[i])] * scale[i], t_p[i])
        method[within] = "search"
    p["break_even"] = n_star
    p["break_even_method"] = method
    p["break_even_class"] = break_even_class(t_roof, t_p, n_star)
    return p


def predictor_metrics(predictions: pd.DataFrame, searches: pd.DataFrame,
                      recommended: pd.DataFrame) -> pd.DataFrame:
    """Every §5.2 metric for every prediction: one row per scene, split, camera, predictor,
    objective (see the module docstring for the definitions)."""
    summary = search_summary(searches, recommended)
    p = predictions.loc[:, ["scene", "split", "camera", "predictor", "objective", "feasible",
                            "source", "value"]].copy()
    p["feasible"] = p["feasible"].astype(bool)
    p = p.merge(summary, on=_KEY, how="left", validate="many_to_one")
    if p["n_iterations"].isna().any():
        r = p[p["n_iterations"].isna()].iloc[0]
        raise ValueError(f"no search for scene {r['scene']!r}, camera {r['camera']}, "
                         f"objective {r['objective']!r} to compare the prediction with")
    p = p.rename(columns={"feasible": "prediction_feasible", "source": "prediction_source"})
    p["predicted_value"] = np.where(p["prediction_feasible"], p["value"], p["recommended_value"])
    p = p.drop(columns="value")
    p = derived_metrics(p, searches, recommended)

    columns = ["scene", "split", "camera", "predictor", "objective", "n_iterations",
               "search_time", "search_infeasible", "recommended_value", "roofline_value",
               "predicted_value", "prediction_feasible", "prediction_source", "predictor_time",
               "speedup_over_search", "roofline_fraction", "virtual_best_value",
               "search_overhead", "predictor_overhead", "overhead_reduction", "break_even",
               "break_even_method", "break_even_class"]
    return p.loc[:, columns].sort_values(["objective", "predictor", "scene", "split", "camera"]) \
        .reset_index(drop=True)


def _with_pooled(frame: pd.DataFrame, keys: list[str]) -> list[tuple[tuple, pd.DataFrame]]:
    """Groups by ``keys`` + scene, then the same with every scene pooled as "all"."""
    groups = [(k, g) for k, g in frame.groupby([*keys, "scene"], sort=True)]
    groups += [((*k, "all") if isinstance(k, tuple) else (k, "all"), g)
               for k, g in frame.groupby(keys, sort=True)]
    return groups


def summarise(metrics: pd.DataFrame) -> pd.DataFrame:
    """Per objective, predictor and scene (and all scenes pooled, ``scene = "all"``).

    Geometric means of the speedups over search and the roofline fractions, the
    geo-mean overhead reduction (module docstring), and break-even mean/median over the
    plotted points with the two excluded classes counted.
    """
    rows = []
    for (objective, predictor, scene), g in _with_pooled(metrics, ["objective", "predictor"]):
        be = g.loc[g["break_even_class"] == "break_even", "break_even"]
        g_search = geometric_mean(1.0 + g["search_overhead"])
        g_pred = geometric_mean(1.0 + g["predictor_overhead"])
        reduction = (1.0 - (g_pred - 1.0) / (g_search - 1.0)) if g_search > 1.0 else np.nan
        rows.append({
            "objective": objective, "predictor": predictor, "scene": scene, "n": len(g),
            "geomean_speedup_over_search": geometric_mean(g["speedup_over_search"]),
            "median_speedup_over_search": float(g["speedup_over_search"].median()),
            "fraction_faster_than_search": float((g["speedup_over_search"] > 1).mean()),
            "geomean_roofline_fraction": geometric_mean(g["roofline_fraction"]),
            "geomean_overhead_reduction": reduction,
            "median_overhead_reduction": float(g["overhead_reduction"].median()),
            "break_even_mean": float(be.mean()) if len(be) else np.nan,
            "break_even_median": float(be.median()) if len(be) else np.nan,
            "n_break_even": int(len(be)),
            "n_predictor_better": int((g["break_even_class"] == "predictor_better").sum()),
            "n_parallel": int((g["break_even_class"] == "parallel").sum()),
            "n_infeasible_predictions": int((~g["prediction_feasible"].astype(bool)).sum()),
        })
    return pd.DataFrame(rows)


def summarise_converged(speedups: pd.DataFrame) -> pd.DataFrame:
    """Fig. 4 per objective and scene (and pooled): median, geo-mean and minimum speedup."""
    rows = []
    for (objective, scene), g in _with_pooled(speedups, ["objective"]):
        rows.append({
            "objective": objective, "scene": scene, "n": len(g),
            "median_speedup": float(g["speedup"].median()),
            "geomean_speedup": geometric_mean(g["speedup"]),
            "min_speedup": float(g["speedup"].min()),
        })
    return pd.DataFrame(rows)


def summarise_models(models: pd.DataFrame) -> pd.DataFrame:
    """Per objective and predictor, over the splits: size, learned-state bytes, training and
    query time (medians of the splits' measurements) and the RBF model's agreement with
    its ridge oracle (mean over splits)."""
    rows = []
    for (objective, predictor), g in models.groupby(["objective", "predictor"], sort=True):
        rows.append({
            "objective": objective, "predictor": predictor, "splits": len(g),
            "entries": float(g["entries"].mean()),
            "memory_bytes": float(g["memory_bytes"].mean()),
            "median_train_s": float(g["train_s"].median()),
            "median_query_s": float(g["query_s"].median()),
            "oracle_agreement": float(g["oracle_agreement"].mean()),
        })
    return pd.DataFrame(rows)
