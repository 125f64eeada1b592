"""Study 1, the tuning frontier: overhead beyond the roofline against the roofline reached.

The paper reports two ends of one trade: the 80-iteration search reaches the roofline (by
definition, §5.2) at a large overhead, a prediction costs no search but reaches "95% of the
performance offered by the search-based tuning" (§6).  The frontier places every strategy
between them, per scene and objective and pooled over the scenes (definitions in
:mod:`bvhtune.evaluate.tradeoff.common`; each camera is shown for N frames):

============================  ===============================================  ============================
strategy                      cumulative time C over the N frames              configuration kept, value v
============================  ===============================================  ============================
``recommended``               ``N t_rec``                                      ``t_rec``
``prediction`` (NN, RBF)      ``N t_p``                                        ``t_p``
``search`` (k iterations)     ``Σ_{i<k} t_i + (N - k) b_k``                    ``b_k``
``hybrid_extrapolated`` (ε)   ``ε T + (1 - ε) N t_p``                          ``ε t_roof + (1 - ε) t_p``
``hybrid_run`` (ε, start)     the real ε-greedy run's N frames on the camera   what it kept
``reduced_search`` (k, its)   as ``search``, over the top-k parameters         ``b_k`` of the reduced search
``reduced_prediction`` (k)    ``N t_p``, the RBF on the top-k action space     ``t_p``
============================  ===============================================  ============================

The last two come from the sensitivity study (issue 18, docs/sensitivity.md): they run on
the cameras the study's ranking left out, not on the evaluation's splits, so their rows
have ``split = -1``, and they are measured against the **full** search's roofline of the
same camera (``roofline_fraction`` is the final fraction of the full roofline).

``hybrid_extrapolated`` is the paper's "the tuner behavior in a production environment can
be extrapolated from the per-mode results probabilistically" (§5): with probability ε the
camera is searched (the baseline search, T frames' time, ending at the roofline), otherwise
predicted (the evaluation's prediction for that split); the expected cumulative time and
the expected frame time of the kept configuration.  ``hybrid_run`` comes from study 2
(:mod:`~bvhtune.evaluate.tradeoff.hybrid_run`).  An infeasible prediction is valued
``t_rec`` (as in :mod:`bvhtune.evaluate.metrics`).

Axes: ``overhead = C / (N t_roof) - 1`` and ``roofline_fraction = t_roof / v``.

**The same rows for every strategy.**  Predictions exist only for the evaluation's validation
cameras of each split, so every strategy is evaluated on exactly those rows — one per
(split, scene, validation camera, objective), a camera validated in several splits counting
once per split, as in the §5.2 metrics.  Split-independent strategies (recommended, search,
the real hybrid run) repeat their per-camera value on each such row.  Summaries take
geometric means over the rows, as the paper averages ratios ("using the geo-mean", §5.2.2):
``G(t_roof / v)`` and ``G(1 + overhead) - 1``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from bvhtune.contracts import require
from bvhtune.evaluate.metrics import geometric_mean
from bvhtune.evaluate.tradeoff.common import (
    KEY,
    check_probabilities,
    cumulative_search_time,
    iteration_caps,
    search_frames,
)

__all__ = [
    "DEFAULT_CAPS",
    "DEFAULT_EPSILONS",
    "FRONTIER_COLUMNS",
    "STRATEGIES",
    "SUMMARY_KEYS",
    "frontier_rows",
    "summarise_frontier",
]

#: the brief's stopping points (§5.2.1 searches run 80 iterations)
DEFAULT_CAPS = (10, 20, 40, 80)
#: ε of the hybrid tuner (§4): 0 is pure prediction, 1 pure search
DEFAULT_EPSILONS = (0.0, 0.1, 0.25, 0.5, 1.0)

STRATEGIES = ("recommended", "prediction", "search", "hybrid_extrapolated", "hybrid_run",
              "reduced_search", "reduced_prediction")

#: columns of the frontier table, in order
FRONTIER_COLUMNS = ("strategy", "predictor", "start", "epsilon", "iterations", "k", "run",
                    "objective", "scene", "split", "camera", "n_frames", "cumulative_time",
                    "reached_value", "roofline_value", "recommended_value",
                    "roofline_fraction", "overhead", "overhead_s")

#: what identifies one point of the frontier (besides objective and scene)
SUMMARY_KEYS = ["strategy", "predictor", "start", "epsilon", "iterations", "k"]

#: columns the real-run table of study 2 must have
HYBRID_RUN_COLUMNS = ("objective", "scene", "camera", "start", "predictor", "epsilon", "run",
                      "n_frames", "hybrid_time", "kept_value")


def frontier_rows(searches: pd.DataFrame, recommended: pd.DataFrame,
                  predictions: pd.DataFrame, hybrid_run: pd.DataFrame | None = None,
                  caps: Sequence[int] = DEFAULT_CAPS,
                  epsilons: Sequence[float] = DEFAULT_EPSILONS,
                  reduced: tuple[pd.DataFrame, pd.DataFrame] | None = None,
                  reduced_predictions: pd.DataFrame | None = None) -> pd.DataFrame:
    """The frontier table: one row per strategy and (split, scene, validation camera, objective).

    ``searches``, ``recommended``, ``predictions`` are the tables of ``bvhtune evaluate``
    (``searches.csv``, ``recommended.csv``, ``predictions.csv``); ``hybrid_run`` is the
    per-camera table of study 2 (``hybrid_run.csv``), or None to leave the real run out.
    ``caps`` are the search's stopping points (those above a search's N are dropped, N is
    always included: :func:`~bvhtune.evaluate.tradeoff.common.iteration_caps`).
    ``reduced`` is the sensitivity study's (reduced traces, reduced recommended) tables and
    ``reduced_predictions`` its RBF predictions on the reduced action spaces (module
    docstring); both may be None.
    """
    epsilons = check_probabilities(epsilons, "epsilon values")
    frames = search_frames(searches, recommended)
    frames = frames[np.isfinite(frames["roofline_value"])]
    needed = ["scene", "split", "camera", "objective", "predictor", "feasible", "value"]
    require(predictions, needed, "prediction")
    p = predictions.loc[:, needed].copy()
    p["scene"] = p["scene"].astype(str)
    p["camera"] = p["camera"].astype(int)
    p["feasible"] = p["feasible"].astype(bool)
    base = frames.loc[:, [*KEY, "n_iterations", "search_time", "roofline_value",
                          "recommended_value"]]
    p = p.merge(base, on=KEY, how="inner", validate="many_to_one")
    if p.empty:
        raise ValueError("no prediction has a search with a feasible configuration to compare with")
    validation = p.loc[:, ["split", *KEY]].drop_duplicates()

    parts: list[pd.DataFrame] = []

    def per_camera(rows: list[dict]) -> None:
        """Split-independent rows, repeated on every validation row of their camera."""
        if rows:
            frame = pd.DataFrame(rows).merge(validation, on=KEY, how="inner")
            parts.append(frame)

    # recommended configuration and the search stopped after k iterations
    rows = []
    for f in frames.itertuples(index=False):
        n = int(f.n_iterations)
        rows.append({"strategy": "recommended", "scene": f.scene, "camera": f.camera,
                     "objective": f.objective, "n_frames": n,
                     "cumulative_time": n * f.recommended_value,
                     "reached_value": f.recommended_value})
        for k in iteration_caps(caps, n):
            c, b = cumulative_search_time(f.frame_times, f.feasible_values, k, n,
                                          f.recommended_value)
            rows.append({"strategy": "search", "iterations": k, "scene": f.scene,
                         "camera": f.camera, "objective": f.objective, "n_frames": n,
                         "cumulative_time": c, "reached_value": b})
    per_camera(rows)

    # the predictions and the paper's extrapolation of the hybrid tuner from them
    t_p = np.where(p["feasible"], p["value"].to_numpy(dtype=np.float64),
                   p["recommended_value"].to_numpy(dtype=np.float64))
    n = p["n_iterations"].to_numpy(dtype=np.float64)
    common = p.loc[:, ["scene", "split", "camera", "objective", "predictor"]].copy()
    common["n_frames"] = p["n_iterations"].to_numpy()
    prediction = common.copy()
    prediction["strategy"] = "prediction"
    prediction["cumulative_time"] = n * t_p
    prediction["reached_value"] = t_p
    parts.append(prediction)
    for eps in epsilons:
        hybrid = common.copy()
        hybrid["strategy"] = "hybrid_extrapolated"
        hybrid["epsilon"] = eps
        hybrid["cumulative_time"] = eps * p["search_time"].to_numpy() + (1.0 - eps) * n * t_p
        hybrid["reached_value"] = eps * p["roofline_value"].to_numpy() + (1.0 - eps) * t_p
        parts.append(hybrid)

    # the real run of study 2
    if hybrid_run is not None and len(hybrid_run):
        require(hybrid_run, HYBRID_RUN_COLUMNS, "hybrid-run")
        run = hybrid_run.loc[:, list(HYBRID_RUN_COLUMNS)].copy()
        run["scene"] = run["scene"].astype(str)
        run["camera"] = run["camera"].astype(int)
        check = run.merge(frames.loc[:, [*KEY, "n_iterations"]], on=KEY, how="inner")
        bad = check[check["n_frames"] != check["n_iterations"]]
        if len(bad):
            r = bad.iloc[0]
            raise ValueError(
                f"the hybrid run shows scene {r['scene']!r}, camera {r['camera']} for "
                f"{r['n_frames']} frames, but its search has {r['n_iterations']} iterations: "
                f"the run and the evaluation must come from the same traces")
        run = run.rename(columns={"hybrid_time": "cumulative_time", "kept_value": "reached_value"})
        run["strategy"] = "hybrid_run"
        per_camera(run.to_dict("records"))

    parts += _reduced_parts(frames, searches, recommended, reduced, reduced_predictions, caps)

    table = pd.concat(parts, ignore_index=True, sort=False)
    table = table.drop(columns=["roofline_value", "recommended_value"], errors="ignore")
    table = table.merge(base.loc[:, [*KEY, "roofline_value", "recommended_value"]], on=KEY,
                        how="left", validate="many_to_one")
    for column in FRONTIER_COLUMNS:
        if column not in table.columns:
            table[column] = np.nan
    c = table["cumulative_time"].to_numpy(dtype=np.float64)
    roof = table["roofline_value"].to_numpy(dtype=np.float64)
    nf = table["n_frames"].to_numpy(dtype=np.float64)
    table["roofline_fraction"] = roof / table["reached_value"].to_numpy(dtype=np.float64)
    table["overhead"] = c / (nf * roof) - 1.0
    table["overhead_s"] = c - nf * roof
    table["split"] = table["split"].astype(int)
    table["camera"] = table["camera"].astype(int)
    table["n_frames"] = table["n_frames"].astype(int)
    table["iterations"] = table["iterations"].astype("Int64")
    table["k"] = table["k"].astype("Int64")
    table["run"] = table["run"].astype("Int64")
    order = {s: i for i, s in enumerate(STRATEGIES)}
    table["_order"] = table["strategy"].map(order)
    table = table.sort_values(["objective", "_order", "predictor", "start", "epsilon",
                               "iterations", "k", "run", "scene", "split", "camera"],
                              na_position="first", kind="mergesort")
    return table.loc[:, list(FRONTIER_COLUMNS)].reset_index(drop=True)


def _reduced_parts(frames: pd.DataFrame, searches: pd.DataFrame, recommended: pd.DataFrame,
                   reduced, predictions, caps) -> list[pd.DataFrame]:
    """The sensitivity study's points (split -1): reduced searches stopped after each cap
    (k < 11; k = 11 is the ``search`` strategy itself) and the reduced RBF's predictions."""
    from bvhtune.tune.reduced import reduced_frontier_rows

    parts = []
    base = frames.set_index(KEY)
    if reduced is not None:
        traces, reduced_recommended = reduced
        full = frames.loc[:, KEY]
        rows = reduced_frontier_rows(traces[traces["k"] < 11], reduced_recommended, searches,
                                     recommended, caps)
        if len(rows):
            parts.append(rows.drop(columns=["parameters"]).merge(full, on=KEY)
                         .assign(split=-1))
    if predictions is not None and len(predictions):
        require(predictions, ["scene", "camera", "objective", "k", "predictor", "feasible",
                              "value"], "reduced RBF prediction")
        rows = []
        for r in predictions.itertuples(index=False):
            key = (str(r.scene), int(r.camera), r.objective)
            if key not in base.index:
                continue
            f = base.loc[key]
            n = int(f["n_iterations"])
            t_p = float(r.value) if bool(r.feasible) and np.isfinite(r.value) else \
                float(f["recommended_value"])
            rows.append({"strategy": "reduced_prediction", "predictor": r.predictor,
                         "k": int(r.k), "scene": key[0], "camera": key[1],
                         "objective": key[2], "split": -1, "n_frames": n,
                         "cumulative_time": n * t_p, "reached_value": t_p})
        if rows:
            parts.append(pd.DataFrame(rows))
    return parts


def summarise_frontier(frontier: pd.DataFrame) -> pd.DataFrame:
    """One row per frontier point (strategy, predictor, start, ε, iterations), objective and
    scene, plus the scenes pooled (``scene = "all"``): geometric means of the roofline
    fraction and of ``1 + overhead`` (minus one), medians, and the mean overhead seconds
    per camera.  Runs of the real hybrid tuner are pooled."""
    require(frontier, FRONTIER_COLUMNS, "frontier")
    keys = [*SUMMARY_KEYS, "objective"]
    groups = [((*k[:-1], k[-1]), g) for k, g in
              frontier.groupby([*keys, "scene"], sort=True, dropna=False)]
    groups += [((*k, "all"), g) for k, g in frontier.groupby(keys, sort=True, dropna=False)]
    rows = []
    for key, g in groups:
        row = dict(zip([*keys, "scene"], key))
        g_overhead = geometric_mean(1.0 + g["overhead"])
        row.update({
            "n": len(g),
            "cameras": int(g.loc[:, ["scene", "camera"]].drop_duplicates().shape[0]),
            "geomean_roofline_fraction": geometric_mean(g["roofline_fraction"]),
            "median_roofline_fraction": float(g["roofline_fraction"].median()),
            "geomean_overhead": g_overhead - 1.0,
            "median_overhead": float(g["overhead"].median()),
            "mean_overhead_s": float(g["overhead_s"].mean()),
            "mean_cumulative_time": float(g["cumulative_time"].mean()),
        })
        rows.append(row)
    out = pd.DataFrame(rows)
    out["iterations"] = out["iterations"].astype("Int64")
    order = {s: i for i, s in enumerate(STRATEGIES)}
    out["_order"] = out["strategy"].map(order)
    out = out.sort_values(["objective", "scene", "_order", "predictor", "start", "epsilon",
                           "iterations"], na_position="first", kind="mergesort")
    return out.drop(columns="_order").reset_index(drop=True)
