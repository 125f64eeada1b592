"""Study 2, the ε-greedy hybrid tuner run for real along each scene's camera path (§4, §5).

The paper evaluates the two modes in isolation and only extrapolates the tuner: "The
ε-Greedy policy is purely stochastic.  Therefore the tuner behavior in a production
environment can be extrapolated from the per-mode results probabilistically" (§5).  Here
the tuner of :class:`bvhtune.predict.hybrid.HybridTuner` runs: the cameras of a scene are
visited in path order (§5.2.1: "cameras moving through the scenes"), every camera is a new
state, and on each the tuner explores with probability ε (a Nelder–Mead search of N
iterations whose samples train both models) or exploits (one prediction, kept for the
camera's N frames).  Its models learn online from what it explored, starting

* ``empty`` — no table entry, an untrained RBF model (exploitation falls back to the
  recommended configuration until the first exploration, as the tuner documents), or
* ``warm`` — from the other scenes' baselines (never the scene's own): the §4.1 table of
  their cameras' best configurations and the §4.2 model trained on all their search
  samples, with their best configurations as candidates (§5.2.2).

Every configuration the tuner asks for is measured on that camera through ``measure`` —
by default the tuning stage's measurement cache (a configuration already measured for the
camera, by a baseline or an earlier run, is not rendered again), else rendered with the
baseline's settings (:class:`bvhtune.evaluate.measure.CachedRenderMeasure`).

**Per camera** (N frames, :mod:`bvhtune.evaluate.tradeoff.common`): an exploration costs
the sum of its N frame times, an exploitation ``N · t_p``; an infeasible frame is charged
``t_rec``.  Compared along the path with

* the recommended configuration, ``N · t_rec``;
* pure search, the baseline search's ``T`` (§5.2.1);
* the paper's probabilistic extrapolation from the two modes, ``ε · T + (1 - ε) · C_0``
  with ``C_0`` the camera's time in the run with ε = 0 from the same start and predictor
  (exploitation in isolation; ε = 0 is always run for this).

**Common random numbers.**  For one scene, ε and run, every start and predictor gets the
same ``random_state``: the tuner draws its explore/exploit choices from it in the same
order whatever the models say, so all of them explore the same cameras, and their
differences are the models' alone.  An exploration runs the camera's baseline search
again when ``search_seeds`` gives its seed (the CLI reads them from the trace files): the
same seed and start, so the same Nelder–Mead search, measured from the cache.  Then an
exploration costs exactly the camera's ``search_time`` (without ``remeasure_repeats``),
ε = 1 reproduces pure search, and the hybrid differs from pure search only on the cameras
it exploits.  Without a camera's seed the search uses one the tuner draws
(``search_seed``, from ``random_state``): the same for every start and predictor.

**The table** (:data:`HYBRID_RUN_COLUMNS`) has one row per objective, scene, start,
predictor, ε, run and camera: the ``mode``, where the exploration's seed came from
(``search``: ``baseline`` or ``drawn``) and the drawn ``search_seed`` (a search can be
replayed from either), ``configs_measured`` / ``distinct_configs`` /
``rendered`` (measurements the tuner asked for, distinct configurations among them, and how
many were not in the cache), ``kept_value`` and ``kept_config_key`` (the configuration kept
for the camera), ``hybrid_time``, ``recommended_time``, ``search_time``,
``extrapolated_time``, and their running sums along the path (``path_*``).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from bvhtune.bvh.config import PARAMETER_NAMES, BuildConfig
from bvhtune.evaluate.protocol import (PREDICTORS, best_configurations, objective_values,
                                       state_columns)
from bvhtune.evaluate.tradeoff.common import check_probabilities
from bvhtune.evaluate.tradeoff.frontier import DEFAULT_EPSILONS
from bvhtune.tune.objectives import OBJECTIVES, objective_value
from bvhtune.tune.space import canonicalise, config_key, encode

__all__ = ["STARTS", "HYBRID_RUN_COLUMNS", "HybridRunResult", "run_hybrid_paths",
           "summarise_hybrid_run"]

#: how the tuner's models start (module docstring)
STARTS = ("empty", "warm")

#: columns of the per-camera table, in order
HYBRID_RUN_COLUMNS = (
    "objective", "scene", "start", "predictor", "epsilon", "run", "random_state",
    "path_position", "camera", "mode", "search", "search_seed", "n_frames", "configs_measured",
    "distinct_configs", "rendered", "infeasible", "kept_config_key", "kept_value", "hybrid_time",
    "recommended_time", "search_time", "roofline_value", "extrapolated_time",
    "path_hybrid_time", "path_recommended_time", "path_search_time",
    "path_extrapolated_time",
)

#: measure(scene, camera, config) -> measurement (Measurement or mapping); raises
#: EmbreeBuildError for a configuration Embree cannot build
Measure = Callable[[str, int, BuildConfig], Any]

_RUN_KEY = ["objective", "scene", "start", "predictor", "epsilon", "run"]


@dataclass
class HybridRunResult:
    """The per-camera table (:data:`HYBRID_RUN_COLUMNS`) and what it cost."""

    table: pd.DataFrame
    n_steps: int
    n_measurements: int  # measure() calls the tuners made
    n_rendered: int | None  # of which rendered (None when measure does not count)


def _configs(frame: pd.DataFrame) -> list[BuildConfig]:
    memo: dict[tuple, BuildConfig] = {}
    out = []
    for values in frame.loc[:, list(PARAMETER_NAMES)].itertuples(index=False, name=None):
        config = memo.get(values)
        if config is None:
            config = memo[values] = canonicalise(
                BuildConfig.from_dict(dict(zip(PARAMETER_NAMES, values))))
        out.append(config)
    return out


def _run_seed(seed: int, objective: int, scene: int, epsilon: int, run: int) -> int:
    """An independent, recorded random_state per (objective, scene, ε, run)."""
    sequence = np.random.SeedSequence(int(seed), spawn_key=(objective, scene, epsilon, run))
    return int(sequence.generate_state(1)[0])


class _WarmStart:
    """The §4.1 table and the §4.2 model of a set of scenes' baselines, for one objective."""

    def __init__(self, traces: pd.DataFrame, objective: str, rbf_params: Mapping[str, Any]):
        from bvhtune.predict.nearest import NearestNeighbourPredictor
        from bvhtune.predict.rbf import RBFGreedyGQ

        states = state_columns()
        best = best_configurations(traces, objective)
        if best.empty:
            raise ValueError("the other scenes' searches found no feasible configuration")
        self.table_states = best.loc[:, states].to_numpy(dtype=np.float64)
        self.table_actions = np.array([encode(c) for c in _configs(best)])
        searches = traces[traces["objective"] == objective]
        values = objective_values(searches, objective)
        usable = np.isfinite(values) & (values > 0)
        rows = searches[usable]
        X = np.hstack([rows.loc[:, states].to_numpy(dtype=np.float64),
                       np.array([encode(c) for c in _configs(rows)]).reshape(len(rows), -1)])
        self.nearest = NearestNeighbourPredictor().fit(self.table_states, self.table_actions)
        self.rbf = RBFGreedyGQ(**rbf_params).fit(X, values[usable],
                                                 candidates=self.table_actions)
        self.n_samples = int(usable.sum())

    def models(self):
        """Fresh copies (the tuner extends its table and trains its model in place)."""
        return copy.deepcopy(self.nearest), copy.deepcopy(self.rbf)


def run_hybrid_paths(traces: pd.DataFrame, recommended: pd.DataFrame, measure: Measure, *,
                     objectives: Sequence[str] | None = None,
                     scenes: Sequence[str] | None = None,
                     epsilons: Sequence[float] = DEFAULT_EPSILONS,
                     predictors: Sequence[str] = PREDICTORS,
                     starts: Sequence[str] = STARTS, runs: int = 1, seed: int = 0,
                     rbf_params: Mapping[str, Any] | None = None,
                     search_seeds: Mapping[tuple[str, str, int], Any] | None = None,
                     progress: Callable[[str], None] | None = None) -> HybridRunResult:
    """Run the hybrid tuner along every selected scene's camera path (module docstring).

    ``traces`` and ``recommended`` are the tidy tables of docs/ARCHITECTURE.md (the
    baselines: states, N, T, t_rec, and the warm start's training data).  ``scenes``
    defaults to all scenes in the traces; the warm start needs at least one other scene.
    ``rbf_params`` are :class:`~bvhtune.predict.rbf.RBFGreedyGQ` keyword arguments (its
    ``random_state`` defaults to ``seed``).  ``search_seeds`` maps ``(scene, objective,
    camera)`` to the seed of the camera's baseline search
    (:func:`bvhtune.tune.baseline.trace_search_seeds`); an exploration of a listed camera
    repeats that search (module docstring).
    """
    # the tuner and its models import scikit-learn: not at module level, where the frontier
    # and the figures import this module's definitions
    from bvhtune.predict.hybrid import HybridTuner
    from bvhtune.predict.rbf import RBFGreedyGQ

    say = progress or (lambda message: None)
    states = state_columns()
    needed = ["scene", "camera", "objective", "iteration", *PARAMETER_NAMES, "feasible",
              "build_s", "render_s", "node_visits", "triangle_tests", "rays", *states]
    missing = [c for c in needed if c not in traces.columns]
    if missing:
        raise ValueError(f"the trace table lacks the column(s) {missing}")
    traces = traces.copy()
    traces["scene"] = traces["scene"].astype(str)
    traces["camera"] = traces["camera"].astype(int)
    present = sorted(traces["scene"].unique())
    objectives = sorted(traces["objective"].unique()) if objectives is None else list(objectives)
    for objective in objectives:
        if objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {objective!r}; the objectives are {sorted(OBJECTIVES)}")
        if not (traces["objective"] == objective).any():
            raise ValueError(f"the traces hold no search for objective {objective!r}")
    scenes = present if scenes is None else [str(s) for s in scenes]
    unknown = [s for s in scenes if s not in present]
    if unknown:
        raise ValueError(f"scene(s) {unknown} are not in the traces (they hold {present})")
    # ε = 0 is always run: it is exploitation in isolation, the extrapolation's other mode
    epsilons = check_probabilities([*epsilons, 0.0], "epsilon values")
    for p in predictors:
        if p not in PREDICTORS:
            raise ValueError(f"predictors must be among {PREDICTORS}, got {p!r}")
    for s in starts:
        if s not in STARTS:
            raise ValueError(f"starts must be among {STARTS}, got {s!r}")
    if not predictors or not starts:
        raise ValueError("at least one predictor and one start are needed")
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise ValueError(f"runs must be a positive integer, got {runs!r}")
    if "warm" in starts and len(present) < 2:
        raise ValueError("the warm start learns from the other scenes' baselines, but the "
                         f"traces hold only scene {present}")
    search_seeds = dict(search_seeds or {})
    rbf_params = {"random_state": int(seed), **dict(rbf_params or {})}
    try:
        RBFGreedyGQ(**rbf_params)._check_parameters()
    except TypeError as exc:
        raise ValueError(f"bad RBF model parameter: {exc}") from None

    rec = recommended.copy()
    rec["scene"] = rec["scene"].astype(str)
    rec["camera"] = rec["camera"].astype(int)
    rec = rec.drop_duplicates(["scene", "camera"]).set_index(["scene", "camera"])
    state_of = (traces.sort_values("iteration").groupby(["scene", "camera"], sort=True)[states]
                .first())

    rows: list[dict[str, Any]] = []
    n_measurements = 0
    rendered_before = getattr(measure, "n_rendered", None)
    for o_index, objective in enumerate(objectives):
        searches = traces[traces["objective"] == objective]
        values = objective_values(searches, objective)
        rec_values = pd.Series(objective_values(rec.reset_index(), objective),
                               index=rec.index)
        for s_index, scene in enumerate(present):
            if scene not in scenes:
                continue
            mine = searches["scene"] == scene
            part = searches[mine]
            part_values = values[mine.to_numpy()]
            counts = part.groupby("camera")["iteration"].count()
            if counts.nunique() != 1:
                raise ValueError(f"scene {scene!r}, objective {objective!r}: searches of "
                                 f"different lengths {sorted(counts.unique())}")
            n_frames = int(counts.iloc[0])
            cameras = sorted(counts.index.astype(int))
            baseline: dict[int, tuple[float, float, float]] = {}
            for camera in cameras:
                if (scene, camera) not in rec_values.index:
                    raise ValueError(f"scene {scene!r}, camera {camera}: the recommended "
                                     f"configuration's measurement is missing")
                t_rec = float(rec_values.loc[(scene, camera)])
                v = part_values[(part["camera"] == camera).to_numpy()]
                times = np.where(np.isfinite(v), v, t_rec)
                roof = float(np.nanmin(v)) if np.isfinite(v).any() else math.nan
                baseline[camera] = (t_rec, float(times.sum()), roof)
            warm = None
            if "warm" in starts:
                warm = _WarmStart(traces[traces["scene"] != scene], objective, rbf_params)
                say(f"{objective}, {scene}: warm start from {len(warm.table_states)} table "
                    f"entries and {warm.n_samples} samples of the other scenes")
            for e_index, epsilon in enumerate(epsilons):
                for run in range(runs):
                    random_state = _run_seed(seed, o_index, s_index, e_index, run)
                    for start in starts:
                        for predictor in predictors:
                            if start == "warm":
                                nearest, rbf = warm.models()
                            else:
                                nearest, rbf = None, RBFGreedyGQ(**rbf_params)
                            tuner = HybridTuner(epsilon, exploit_with=predictor,
                                                search_iterations=n_frames, rbf=rbf,
                                                nearest=nearest, random_state=random_state)
                            for position, camera in enumerate(cameras):
                                before = getattr(measure, "n_rendered", None)
                                calls = [0]

                                def value_of(config, camera=camera, calls=calls):
                                    calls[0] += 1
                                    return objective_value(objective, measure(scene, camera, config))

                                given = search_seeds.get((scene, objective, camera))
                                step = tuner.step(state_of.loc[(scene, camera)].to_numpy(
                                    dtype=np.float64), value_of, search_seed=given)
                                n_measurements += calls[0]
                                after = getattr(measure, "n_rendered", None)
                                t_rec, search_time, roof = baseline[camera]
                                frame_values = np.array(step.values, dtype=np.float64)
                                frame_values = np.where(np.isfinite(frame_values),
                                                        frame_values, t_rec)
                                kept = step.chosen_value if math.isfinite(step.chosen_value) \
                                    else t_rec
                                if step.mode == "explore":
                                    hybrid_time = float(frame_values.sum())
                                else:
                                    hybrid_time = n_frames * float(kept)
                                rows.append({
                                    "objective": objective, "scene": scene, "start": start,
                                    "predictor": predictor, "epsilon": epsilon, "run": run,
                                    "random_state": random_state, "path_position": position,
                                    "camera": camera, "mode": step.mode,
                                    "search": None if step.mode != "explore" else
                                    "drawn" if given is None else "baseline",
                                    "search_seed": step.search_seed if given is None else None,
                                    "n_frames": n_frames, "configs_measured": len(step.configs),
                                    "distinct_configs": len({config_key(c) for c in step.configs}),
                                    "rendered": None if before is None else after - before,
                                    "infeasible": int(sum(1 for v in step.values
                                                          if not math.isfinite(v))),
                                    "kept_config_key": config_key(step.chosen),
                                    "kept_value": float(kept), "hybrid_time": hybrid_time,
                                    "recommended_time": n_frames * t_rec,
                                    "search_time": search_time, "roofline_value": roof,
                                })
                            explored = sum(1 for s in tuner.steps_ if s.mode == "explore")
                            say(f"{objective}, {scene}, ε={epsilon:g}, run {run}, {start}, "
                                f"{predictor}: {explored} of {len(cameras)} cameras explored")
    table = pd.DataFrame(rows)
    table["search_seed"] = table["search_seed"].astype("Int64")  # None when exploiting
    table = _add_path_columns(table)
    rendered_after = getattr(measure, "n_rendered", None)
    return HybridRunResult(
        table=table.loc[:, list(HYBRID_RUN_COLUMNS)], n_steps=len(table),
        n_measurements=n_measurements,
        n_rendered=None if rendered_before is None else rendered_after - rendered_before)


def _add_path_columns(table: pd.DataFrame) -> pd.DataFrame:
    """The extrapolation ε T + (1 - ε) C_0 per camera, and running sums along the path."""
    exploit = table[table["epsilon"] == 0.0]
    exploit = exploit[exploit["run"] == exploit.groupby(
        ["objective", "scene", "start", "predictor"])["run"].transform("min")]
    c0 = exploit.loc[:, ["objective", "scene", "start", "predictor", "camera", "hybrid_time"]] \
        .rename(columns={"hybrid_time": "_exploit_time"})
    table = table.merge(c0, on=["objective", "scene", "start", "predictor", "camera"],
                        how="left", validate="many_to_one")
    eps = table["epsilon"].to_numpy(dtype=np.float64)
    table["extrapolated_time"] = eps * table["search_time"] + (1.0 - eps) * table["_exploit_time"]
    table = table.sort_values([*_RUN_KEY, "path_position"], kind="mergesort")
    grouped = table.groupby(_RUN_KEY, sort=False)
    for name in ("hybrid", "recommended", "search", "extrapolated"):
        table[f"path_{name}_time"] = grouped[f"{name}_time"].cumsum()
    return table.drop(columns="_exploit_time").reset_index(drop=True)


def summarise_hybrid_run(table: pd.DataFrame) -> pd.DataFrame:
    """Path totals per objective, scene (and all scenes, ``scene = "all"``), start, predictor
    and ε: the hybrid tuner's cumulative time (mean, min and max over the runs) beside the
    recommended configuration, pure search and the extrapolation, their ratios to pure
    search, and how many cameras were explored and configurations rendered."""
    missing = [c for c in HYBRID_RUN_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"the hybrid-run table lacks the column(s) {missing}")
    per_run = table.groupby(_RUN_KEY, sort=True).agg(
        cameras=("camera", "count"), hybrid_time=("hybrid_time", "sum"),
        recommended_time=("recommended_time", "sum"), search_time=("search_time", "sum"),
        extrapolated_time=("extrapolated_time", "sum"),
        explored=("mode", lambda m: int((m == "explore").sum())),
        rendered=("rendered", lambda r: float(r.sum(min_count=1))),
    ).reset_index()
    pooled = per_run.groupby(["objective", "start", "predictor", "epsilon", "run"], sort=True) \
        .agg(cameras=("cameras", "sum"), hybrid_time=("hybrid_time", "sum"),
             recommended_time=("recommended_time", "sum"), search_time=("search_time", "sum"),
             extrapolated_time=("extrapolated_time", "sum"), explored=("explored", "sum"),
             rendered=("rendered", lambda r: float(r.sum(min_count=1)))).reset_index()
    pooled["scene"] = "all"
    both = pd.concat([per_run, pooled], ignore_index=True)
    out = both.groupby(["objective", "scene", "start", "predictor", "epsilon"], sort=True).agg(
        runs=("run", "count"), cameras=("cameras", "first"),
        hybrid_time=("hybrid_time", "mean"), hybrid_time_min=("hybrid_time", "min"),
        hybrid_time_max=("hybrid_time", "max"),
        recommended_time=("recommended_time", "first"), search_time=("search_time", "first"),
        extrapolated_time=("extrapolated_time", "mean"), explored=("explored", "mean"),
        rendered=("rendered", lambda r: float(r.sum(min_count=1))),
    ).reset_index()
    for name in ("hybrid", "recommended", "extrapolated"):
        out[f"{name}_over_search"] = out[f"{name}_time"] / out["search_time"]
    out["hybrid_over_extrapolated"] = out["hybrid_time"] / out["extrapolated_time"]
    return out
