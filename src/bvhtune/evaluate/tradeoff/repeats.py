"""Study 4, measurement accuracy: repeats per measurement against ranking stability and cost.

The paper measures every configuration once: "Each search iteration builds the
acceleration structure and renders one spp" (§5.2.1), and a search ranks configurations by
those single frames.  Timing noise can reorder configurations whose frames differ by less
than the noise, so the search's "best" may not be best.  This study re-measures real
configurations:

* for a few cameras of each scene (evenly spaced along the path), the **top k** distinct
  feasible configurations of each search (ranked by the trace's values, ties to the earlier
  iteration) are measured again — build the BVH, render the frame, with the baseline's
  settings — in ``trials`` independent rounds, each round in a fresh seeded random order
  so that a drift of the machine does not favour one rank;
* each measurement takes ``max(repeats)`` repeats, and a measurement with ``r`` repeats is
  the **prefix** of its first r repeats (medians of the first r builds and renders, as
  :meth:`bvhtune.render.session.RenderSession.measure` computes them; ``total_time`` is
  the median build plus the median render).  r = 1 is the baseline's own protocol; the
  prefixes of one measurement are what r-repeat measurements taken at that moment give.

Measurements bypass the measurement cache on purpose (a repeated measurement is the point
of the study); every raw repeat is kept.  Per scene, camera, objective, r and trial:

* ``best_stays_best`` — the search's best configuration is still the fastest of its top k;
* ``kendall_tau_vs_search`` — Kendall's τ-b between the re-measured values and the
  search's own (single-frame) values of the top k;
* ``cost_s`` — seconds of building and rendering spent to measure the top k once with r
  repeats (the timed parts: what the tuner pays in frames);
* ``ratio_to_search`` — the median over the top k of re-measured / search value: the drift
  between the baseline's measurements and now (1: none), which every study that compares
  a new measurement with a cached one inherits.

and per pair of trials (test–retest at the same r): ``retest_tau`` (Kendall's τ-b of the
two rounds' values) and ``retest_same_best`` (both rounds pick the same configuration).
"""

from __future__ import annotations

import itertools
import statistics
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from bvhtune.bvh.config import PARAMETER_NAMES, BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.evaluate.protocol import objective_values
from bvhtune.evaluate.tradeoff.common import check_positive_ints
from bvhtune.tune.objectives import OBJECTIVES
from bvhtune.tune.space import canonicalise, config_key

__all__ = ["DEFAULT_REPEATS", "RAW_COLUMNS", "path_cameras", "top_configurations",
           "measure_repeats", "repeat_stability", "summarise_repeats"]

#: the brief's repeat counts; 1 is the paper's protocol (§5.2.1)
DEFAULT_REPEATS = (1, 3, 5)

#: columns of the raw table: one row per repeat of a measurement
RAW_COLUMNS = ("scene", "camera", "trial", "order", "config_key", "repeat", "build_s",
               "render_s")

#: measure(scene, camera, config, repeats) -> Measurement with build_repeats, render_repeats
RepeatMeasure = Callable[[str, int, BuildConfig, int], Any]


def path_cameras(cameras: Sequence[int], per_scene: int) -> list[int]:
    """``per_scene`` cameras evenly spaced along the path (first and last included)."""
    cameras = sorted(int(c) for c in cameras)
    per_scene = check_positive_ints([per_scene], "cameras per scene")[0]
    if per_scene >= len(cameras):
        return cameras
    if per_scene == 1:
        return [cameras[len(cameras) // 2]]
    index = np.round(np.linspace(0, len(cameras) - 1, per_scene)).astype(int)
    return [cameras[i] for i in sorted(set(index.tolist()))]


def top_configurations(traces: pd.DataFrame, scene: str, camera: int, objective: str,
                       top_k: int) -> pd.DataFrame:
    """The search's ``top_k`` distinct feasible configurations on a camera, best first.

    Columns: ``rank``, ``config_key``, ``search_value``, ``iteration`` (first occurrence)
    and the eleven Table 1 parameters.
    """
    top_k = check_positive_ints([top_k], "top k")[0]
    rows = traces[(traces["scene"].astype(str) == scene) & (traces["camera"] == camera)
                  & (traces["objective"] == objective)]
    if rows.empty:
        raise ValueError(f"no search for scene {scene!r}, camera {camera}, objective {objective!r}")
    values = objective_values(rows, objective)
    ok = np.isfinite(values)
    rows = rows[ok].copy()
    rows["search_value"] = values[ok]
    rows["config_key"] = [config_key(canonicalise(BuildConfig.from_dict(
        dict(zip(PARAMETER_NAMES, v))))) for v in
        rows.loc[:, list(PARAMETER_NAMES)].itertuples(index=False, name=None)]
    rows = rows.sort_values(["iteration"]).drop_duplicates("config_key")
    rows = rows.sort_values(["search_value", "iteration"], kind="mergesort").head(top_k)
    out = rows.loc[:, ["config_key", "search_value", "iteration", *PARAMETER_NAMES]]
    out.insert(0, "rank", np.arange(len(out)))
    return out.reset_index(drop=True)


def measure_repeats(traces: pd.DataFrame, measure: RepeatMeasure, *,
                    scenes: Sequence[str] | None = None, cameras_per_scene: int = 1,
                    objectives: Sequence[str] | None = None, top_k: int = 5,
                    repeats: Sequence[int] = DEFAULT_REPEATS, trials: int = 3, seed: int = 0,
                    progress: Callable[[str], None] | None = None
                    ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Re-measure the top configurations (module docstring); returns ``(raw, candidates)``.

    ``raw`` has :data:`RAW_COLUMNS` (one row per repeat); ``candidates`` one row per scene,
    camera, objective and rank (:func:`top_configurations`).  Each measurement takes
    ``max(repeats)`` repeats.
    """
    say = progress or (lambda message: None)
    n_repeats = max(check_positive_ints(repeats, "repeats"))
    trials = check_positive_ints([trials], "trials")[0]
    traces = traces.copy()
    traces["scene"] = traces["scene"].astype(str)
    present = sorted(traces["scene"].unique())
    scenes = present if scenes is None else [str(s) for s in scenes]
    unknown = [s for s in scenes if s not in present]
    if unknown:
        raise ValueError(f"scene(s) {unknown} are not in the traces (they hold {present})")
    objectives = sorted(traces["objective"].unique()) if objectives is None else list(objectives)
    for objective in objectives:
        if objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {objective!r}; the objectives are {sorted(OBJECTIVES)}")
    raw_rows, candidate_rows = [], []
    for s_index, scene in enumerate(scenes):
        cameras = path_cameras(traces.loc[traces["scene"] == scene, "camera"].unique(),
                               cameras_per_scene)
        for camera in cameras:
            configs: dict[str, BuildConfig] = {}
            for objective in objectives:
                top = top_configurations(traces, scene, camera, objective, top_k)
                for row in top.to_dict("records"):
                    configs.setdefault(row["config_key"], BuildConfig.from_dict(
                        {n: row[n] for n in PARAMETER_NAMES}))
                    candidate_rows.append({"scene": scene, "camera": int(camera),
                                           "objective": objective, **row})
            keys = sorted(configs)
            rng = np.random.default_rng(
                np.random.SeedSequence(int(seed), spawn_key=(s_index, int(camera))))
            for trial in range(trials):
                for order, i in enumerate(rng.permutation(len(keys))):
                    key = keys[i]
                    try:
                        m = measure(scene, int(camera), configs[key], n_repeats)
                    except EmbreeBuildError as exc:
                        raise ValueError(
                            f"scene {scene!r}, camera {camera}: configuration {key}, feasible "
                            f"in the traces, failed to build on re-measurement ({exc})") from None
                    builds, renders = list(m.build_repeats), list(m.render_repeats)
                    if len(builds) != n_repeats or len(renders) != n_repeats:
                        raise ValueError(f"the measurement returned {len(builds)} builds and "
                                         f"{len(renders)} renders, {n_repeats} were asked for")
                    for r in range(n_repeats):
                        raw_rows.append({"scene": scene, "camera": int(camera), "trial": trial,
                                         "order": order, "config_key": key, "repeat": r,
                                         "build_s": float(builds[r]),
                                         "render_s": float(renders[r]),
                                         # the counters (render_cost): equal in every repeat
                                         "node_visits": int(m.node_visits),
                                         "triangle_tests": int(m.triangle_tests)})
            say(f"{scene}, camera {camera}: {len(keys)} configurations x {trials} trials x "
                f"{n_repeats} repeats")
    raw = pd.DataFrame(raw_rows, columns=[*RAW_COLUMNS, "node_visits", "triangle_tests"])
    return raw, pd.DataFrame(candidate_rows)


def _prefix_value(builds: Sequence[float], renders: Sequence[float], objective: str,
                  cost: float | None = None) -> float:
    """The objective's value of a measurement with these repeats (medians, as the session).
    ``render_cost`` is the measurement's counters (``cost``), equal in every repeat: the
    deterministic twin (config/cost.yaml) runs this study with nothing to stabilise."""
    build, render = statistics.median(builds), statistics.median(renders)
    if objective == "render_time":
        return float(render)
    if objective == "total_time":
        return float(build + render)
    if objective == "render_cost" and cost is not None:
        return float(cost)
    raise ValueError(f"objective {objective!r} needs the counters node_visits and "
                     f"triangle_tests in the raw table" if objective == "render_cost" else
                     f"objective {objective!r} is not an objective of the repeats study")


def _tau(a, b) -> float:
    if len(a) < 2:
        return float("nan")
    from scipy.stats import kendalltau  # ~0.7 s of import: not for the figures' readers

    return float(kendalltau(a, b).statistic)


def repeat_stability(raw: pd.DataFrame, candidates: pd.DataFrame,
                     repeats: Sequence[int] = DEFAULT_REPEATS
                     ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(stability, retest)`` tables from the raw repeats (module docstring).

    ``stability``: one row per scene, camera, objective, repeats and trial; ``retest``: one
    row per scene, camera, objective, repeats and pair of trials.
    """
    repeats = check_positive_ints(repeats, "repeats")
    for name, columns in (("raw", RAW_COLUMNS),
                          ("candidate", ("scene", "camera", "objective", "rank", "config_key",
                                         "search_value"))):
        table = raw if name == "raw" else candidates
        missing = [c for c in columns if c not in table.columns]
        if missing:
            raise ValueError(f"the {name} table lacks the column(s) {missing}")
    available = int(raw["repeat"].max()) + 1 if len(raw) else 0
    if repeats[-1] > available:
        raise ValueError(f"{repeats[-1]} repeats asked for, the measurements have {available}")
    raw = raw.sort_values(["scene", "camera", "trial", "config_key", "repeat"])
    counted = {"node_visits", "triangle_tests"} <= set(raw.columns)
    series = {key: (g["build_s"].to_numpy(), g["render_s"].to_numpy(),
                    float(g["node_visits"].iloc[0] + g["triangle_tests"].iloc[0])
                    if counted else None)
              for key, g in raw.groupby(["scene", "camera", "trial", "config_key"], sort=False)}
    trials = sorted(raw["trial"].unique())
    stability_rows, retest_rows = [], []
    for (scene, camera, objective), top in candidates.groupby(["scene", "camera", "objective"],
                                                              sort=True):
        top = top.sort_values("rank")
        keys = top["config_key"].tolist()
        search_values = top["search_value"].to_numpy(dtype=np.float64)
        for r in repeats:
            per_trial = {}
            for trial in trials:
                values, cost = [], 0.0
                for key in keys:
                    builds, renders, counters = series[(scene, camera, trial, key)]
                    values.append(_prefix_value(builds[:r], renders[:r], objective, counters))
                    # the frames the measurement took: r builds and r renders (total_time
                    # and render_time measurements alike build and render each repeat)
                    cost += float(builds[:r].sum() + renders[:r].sum())
                values = np.array(values)
                per_trial[trial] = values
                stability_rows.append({
                    "scene": scene, "camera": int(camera), "objective": objective,
                    "repeats": r, "trial": int(trial), "configurations": len(keys),
                    "best_stays_best": bool(int(np.argmin(values)) == 0),
                    "kendall_tau_vs_search": _tau(values, search_values),
                    "cost_s": cost, "cost_per_measurement_s": cost / len(keys),
                    # drift: the same configurations now against when the search measured
                    # them (1 = no drift; a loaded machine during either shifts it)
                    "ratio_to_search": float(np.median(values / search_values)),
                })
            for a, b in itertools.combinations(trials, 2):
                retest_rows.append({
                    "scene": scene, "camera": int(camera), "objective": objective,
                    "repeats": r, "trial_a": int(a), "trial_b": int(b),
                    "retest_tau": _tau(per_trial[a], per_trial[b]),
                    "retest_same_best": bool(np.argmin(per_trial[a]) == np.argmin(per_trial[b])),
                })
    return pd.DataFrame(stability_rows), pd.DataFrame(retest_rows)


def summarise_repeats(stability: pd.DataFrame, retest: pd.DataFrame) -> pd.DataFrame:
    """Per objective, repeats and scene (and all scenes, ``scene = "all"``): how often the
    search's best stays best, mean Kendall τ against the search and between trials, how
    often two trials agree on the best, and the cost (median seconds per measurement, mean
    seconds for the top k, and the cost relative to the fewest repeats)."""
    rows = []
    for scope in ("scene", "all"):
        keys = ["objective", "repeats"] + (["scene"] if scope == "scene" else [])
        for key, g in stability.groupby(keys, sort=True):
            row = dict(zip(keys, key))
            row.setdefault("scene", "all")
            mask = np.ones(len(retest), dtype=bool)
            for k, v in zip(keys, key):
                mask &= (retest[k] == v).to_numpy()
            rt = retest[mask]
            row.update({
                "cameras": int(g.loc[:, ["scene", "camera"]].drop_duplicates().shape[0]),
                "trials": int(g["trial"].nunique()),
                "best_stays_best": float(g["best_stays_best"].mean()),
                "kendall_tau_vs_search": float(g["kendall_tau_vs_search"].mean()),
                "retest_tau": float(rt["retest_tau"].mean()) if len(rt) else float("nan"),
                "retest_same_best": float(rt["retest_same_best"].mean()) if len(rt)
                else float("nan"),
                "median_ratio_to_search": float(g["ratio_to_search"].median()),
                "median_cost_per_measurement_s": float(g["cost_per_measurement_s"].median()),
                "mean_cost_top_k_s": float(g["cost_s"].mean()),
            })
            rows.append(row)
    out = pd.DataFrame(rows)
    fewest = out.groupby(["objective", "scene"])["repeats"].transform("min")
    base = out[out["repeats"] == fewest].set_index(["objective", "scene"])[
        "median_cost_per_measurement_s"]
    out["relative_cost"] = out["median_cost_per_measurement_s"].to_numpy() / \
        base.reindex(pd.MultiIndex.from_frame(out[["objective", "scene"]])).to_numpy()
    return out.sort_values(["objective", "scene", "repeats"]).reset_index(drop=True)
