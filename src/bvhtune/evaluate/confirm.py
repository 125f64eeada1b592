"""The confirmation measurement: the configurations the headline numbers rest on, measured again.

The paper measures every configuration once, "Each search iteration builds the acceleration
structure and renders one spp" (§5.2.1), and takes the roofline as the minimum of those
single frames (§5.2).  On a shared machine a single frame is noisy, and the minimum of N
noisy frames is biased low (the winner's curse).  This module re-measures, for every
camera and objective, the configurations that the §5.1–5.2 metrics compare:

* ``recommended`` — Embree's recommended configuration (the Fig. 4 baseline, §5.1);
* ``search_best`` — the search's best configuration (the roofline, §5.2);
* one label per predictor (``nearest``, ``rbf``, a variant), one per split in which the
  camera was a validation camera (§5.2.1).

**The candidates table** (:data:`CANDIDATE_COLUMNS`) lists them: one row per (scene,
camera, objective, label, split) with the eleven Table 1 parameters; ``split`` is
:data:`NO_SPLIT` (-1) for the labels that do not depend on a split.
:func:`candidates_from_evaluation` builds it from the evaluation's tables.

**Identical configurations are measured once.**  Within a camera, every row whose
configuration canonicalises to the same :func:`~bvhtune.tune.space.config_key` (the
recommended configuration that is also the search's best, a predictor that predicts the
same configuration in several splits or for both objectives, two predictors that agree)
shares one series of repeats: a *unit* is one (scene, camera, config_key).  A measurement
does not depend on the objective (one measurement serves every objective, as the
measurement cache), so the medians table reports each unit's repeats under every label,
objective and split that names it (``shared_by`` says how many).

**The plan** (:func:`measurement_plan`) takes ``repeats`` (R) repeats of every unit in R
*rounds*; each round is a fresh seeded random permutation of all units of the job.  So
every unit has exactly one repeat in every part of the job, and a drift of the machine
(another process, a thermal state) shifts every configuration alike instead of favouring
those measured while the machine was fast.  (A full shuffle of the R × units entries is
also a random order, but could put all repeats of one unit into the job's first minutes.)

**A repeat** is one :meth:`~bvhtune.render.session.RenderSession.measure` call with
``repeats=1``: one build and one frame, the baseline's protocol (§5.2.1), timed by the
session (JIT warm-up happens in the session's constructor, outside every timing).  The
repeat's objective value is that of its own build and frame (``total_time`` = its build +
its render); the confirmed value is the **median over the R repeats**, its spread the
median absolute deviation (MAD, unscaled) and the interquartile range (IQR, linear
interpolation).  With ``render_cost`` every repeat gives the same value, so the confirmed
value equals the trace's exactly and the spread is 0.

A unit whose configuration Embree cannot build is tried once and recorded infeasible; its
further repeats are skipped.  ``repeats = 0`` turns the stage off: the tables are empty
(with their columns) and nothing is measured.
"""

from __future__ import annotations

import time
import zlib
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from bvhtune import contracts
from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED, BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.tune.objectives import OBJECTIVES, objective_value
from bvhtune.tune.space import canonicalise, config_key

__all__ = [
    "CANDIDATE_COLUMNS",
    "DEFAULT_REPEATS",
    "MEDIAN_COLUMNS",
    "NO_SPLIT",
    "PLAN_COLUMNS",
    "RAW_COLUMNS",
    "RECOMMENDED_LABEL",
    "SEARCH_BEST_LABEL",
    "ConfirmationResult",
    "candidates_from_evaluation",
    "confirm",
    "confirmed_medians",
    "measurement_plan",
    "normalise_candidates",
    "run_plan",
    "session_measure",
    "spread",
]

#: the issue's default (``confirm.repeats``); 0 turns the stage off
DEFAULT_REPEATS = 5

#: the ``split`` of a label that does not depend on a split (recommended, search_best)
NO_SPLIT = -1

#: the labels of the two configurations every camera has
RECOMMENDED_LABEL = "recommended"
SEARCH_BEST_LABEL = "search_best"

#: one row per (scene, camera, objective, label, split): what is confirmed
CANDIDATE_COLUMNS = ("scene", "camera", "objective", "label", "split", *PARAMETER_NAMES)

#: one row per planned repeat, in the order of measurement
PLAN_COLUMNS = ("scene", "camera", "config_key", "round", "order", *PARAMETER_NAMES)

#: one row per measured repeat of a unit (scene, camera, config_key)
RAW_COLUMNS = ("scene", "camera", "config_key", "round", "order", "feasible", "build_s",
               "render_s", "node_visits", "triangle_tests", "rays", "error")

#: one row per candidate: the confirmed values (medians over the repeats) and the spread
MEDIAN_COLUMNS = ("scene", "camera", "objective", "label", "split", "config_key", "feasible",
                  "repeats", "confirmed_value", "confirmed_mad", "confirmed_iqr",
                  "confirmed_min", "confirmed_max", "build_s", "render_s", "node_visits",
                  "triangle_tests", "rays", "shared_by")


@dataclass
class ConfirmationResult:
    """The tables of one confirmation job (module docstring)."""

    plan: pd.DataFrame      #: :data:`PLAN_COLUMNS`
    raw: pd.DataFrame       #: :data:`RAW_COLUMNS`, every repeat (the raw repeats are kept)
    medians: pd.DataFrame   #: :data:`MEDIAN_COLUMNS`
    measure_s: float        #: wall seconds of the measurements (build + render + overhead)


def _check_repeats(repeats) -> int:
    if isinstance(repeats, bool) or not isinstance(repeats, (int, np.integer)) or repeats < 0:
        raise ValueError(f"confirm.repeats must be an integer >= 0 (0 turns the confirmation "
                         f"off), got {repeats!r}")
    return int(repeats)


def _config_of(row: Mapping[str, Any]) -> BuildConfig:
    return canonicalise(BuildConfig.from_dict({n: row[n] for n in PARAMETER_NAMES}))


def normalise_candidates(candidates: pd.DataFrame) -> pd.DataFrame:
    """The candidates table checked (columns, objectives, no duplicate row), typed, sorted by
    scene, camera, objective, label and split, with each row's ``config_key``."""
    contracts.require(candidates, CANDIDATE_COLUMNS, "candidates")
    out = candidates.loc[:, list(CANDIDATE_COLUMNS)].copy()
    out["scene"] = out["scene"].astype(str)
    out["camera"] = out["camera"].astype(int)
    out["split"] = out["split"].astype(int)
    bad = sorted(set(out["objective"]) - set(OBJECTIVES))
    if bad:
        raise ValueError(f"the candidates table names unknown objective(s) {bad}; the "
                         f"objectives are {sorted(OBJECTIVES)}")
    key = ["scene", "camera", "objective", "label", "split"]
    if out.duplicated(key).any():
        r = out[out.duplicated(key)].iloc[0]
        raise ValueError(f"the candidates table holds scene {r['scene']!r}, camera {r['camera']}, "
                         f"objective {r['objective']!r}, label {r['label']!r}, split {r['split']} "
                         f"twice")
    configs = {}
    keys = []
    for row in out.to_dict("records"):
        values = tuple(row[n] for n in PARAMETER_NAMES)
        if values not in configs:
            configs[values] = config_key(_config_of(row))
        keys.append(configs[values])
    out["config_key"] = keys
    return out.sort_values(key, kind="mergesort").reset_index(drop=True)


def candidates_from_evaluation(searches: pd.DataFrame, predictions: pd.DataFrame | None = None,
                               *, recommended: BuildConfig = RECOMMENDED,
                               objectives: Sequence[str] | None = None) -> pd.DataFrame:
    """The candidates table (:data:`CANDIDATE_COLUMNS`) from ``bvhtune evaluate``'s tables.

    ``searches`` (``searches.csv``: scene, camera, objective, iteration, the Table 1
    parameters, feasible, value) gives every searched camera its ``recommended`` row (the
    search's start, §5.1) and its ``search_best`` row: the lowest feasible value, ties to
    the earliest iteration (as :func:`bvhtune.evaluate.protocol.best_configurations`); a
    search with nothing feasible has no ``search_best``.  ``predictions``
    (``predictions.csv``) gives one row per (split, camera, objective, predictor), labelled
    with the predictor's name.
    """
    needed = ["scene", "camera", "objective", "iteration", "feasible", "value", *PARAMETER_NAMES]
    contracts.require(searches, needed, "search")
    s = searches.copy()
    s["scene"] = s["scene"].astype(str)
    s["camera"] = s["camera"].astype(int)
    if objectives is not None:
        s = s[s["objective"].isin(list(objectives))]
    start = canonicalise(recommended).to_dict()
    rows = []
    for (scene, camera, objective), g in s.groupby(["scene", "camera", "objective"], sort=True):
        rows.append({"scene": scene, "camera": int(camera), "objective": objective,
                     "label": RECOMMENDED_LABEL, "split": NO_SPLIT, **start})
        ok = g[g["feasible"].astype(bool) & np.isfinite(g["value"].to_numpy(dtype=np.float64))]
        if len(ok):
            best = ok.sort_values(["value", "iteration"], kind="mergesort").iloc[0]
            rows.append({"scene": scene, "camera": int(camera), "objective": objective,
                         "label": SEARCH_BEST_LABEL, "split": NO_SPLIT,
                         **{n: best[n] for n in PARAMETER_NAMES}})
    if predictions is not None and len(predictions):
        need = ["scene", "split", "camera", "objective", "predictor", *PARAMETER_NAMES]
        contracts.require(predictions, need, "prediction")
        p = predictions
        if objectives is not None:
            p = p[p["objective"].isin(list(objectives))]
        for row in p.to_dict("records"):
            if row["predictor"] in (RECOMMENDED_LABEL, SEARCH_BEST_LABEL):
                raise ValueError(f"a predictor cannot be called {row['predictor']!r}: that label "
                                 f"is the confirmation's own")
            rows.append({"scene": str(row["scene"]), "camera": int(row["camera"]),
                         "objective": row["objective"], "label": row["predictor"],
                         "split": int(row["split"]), **{n: row[n] for n in PARAMETER_NAMES}})
    table = pd.DataFrame(rows, columns=list(CANDIDATE_COLUMNS))
    return normalise_candidates(table).drop(columns="config_key")


def _units(candidates: pd.DataFrame) -> pd.DataFrame:
    """One row per (scene, camera, config_key), sorted, with its parameters."""
    units = candidates.drop_duplicates(["scene", "camera", "config_key"])
    return units.loc[:, ["scene", "camera", "config_key", *PARAMETER_NAMES]] \
        .sort_values(["scene", "camera", "config_key"]).reset_index(drop=True)


def _job_rng(seed: int, units: pd.DataFrame) -> np.random.Generator:
    # the job's own stream: the seed and the job's scenes (crc32: stable across runs and
    # Python versions, unlike hash()), so two jobs of one run do not share an order
    scenes = sorted(units["scene"].unique())
    spawn = tuple(zlib.crc32(s.encode("utf-8")) for s in scenes)
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=spawn))


def measurement_plan(candidates: pd.DataFrame, repeats: int = DEFAULT_REPEATS,
                     seed: int = 0) -> pd.DataFrame:
    """The interleaved plan (:data:`PLAN_COLUMNS`): ``repeats`` rounds, each a seeded random
    permutation of the job's distinct units (module docstring).  ``order`` is the position
    of the repeat in the job (0 first).  ``repeats = 0``: an empty plan."""
    repeats = _check_repeats(repeats)
    units = _units(normalise_candidates(candidates))
    if repeats == 0 or units.empty:
        return pd.DataFrame(columns=list(PLAN_COLUMNS))
    rng = _job_rng(seed, units)
    parts = []
    for r in range(repeats):
        part = units.iloc[rng.permutation(len(units))].copy()
        part.insert(3, "round", r)
        parts.append(part)
    plan = pd.concat(parts, ignore_index=True)
    plan.insert(4, "order", np.arange(len(plan)))
    return plan.loc[:, list(PLAN_COLUMNS)]


def run_plan(plan: pd.DataFrame, measure: Callable[[str, int, BuildConfig], Any],
             progress: Callable[[str], None] | None = None) -> tuple[pd.DataFrame, float]:
    """Measure every entry of ``plan`` in its order; ``(raw, wall seconds)``.

    ``measure(scene, camera, config)`` takes one repeat (one build, one frame) and returns a
    :class:`~bvhtune.render.session.Measurement` (or a mapping of its fields); it raises
    :class:`~bvhtune.bvh.errors.EmbreeBuildError` for a configuration Embree cannot build,
    which is recorded once (``feasible = False``, ``error``), its later repeats skipped.
    """
    say = progress or (lambda message: None)
    failed: dict[tuple, str] = {}
    rows = []
    started = time.perf_counter()
    for entry in plan.to_dict("records"):
        unit = (entry["scene"], int(entry["camera"]), entry["config_key"])
        if unit in failed:
            continue
        row = {"scene": unit[0], "camera": unit[1], "config_key": unit[2],
               "round": int(entry["round"]), "order": int(entry["order"])}
        try:
            m = measure(unit[0], unit[1], _config_of(entry))
        except EmbreeBuildError as exc:
            failed[unit] = str(exc) or type(exc).__name__
            rows.append({**row, "feasible": False, "build_s": np.nan, "render_s": np.nan,
                         "node_visits": pd.NA, "triangle_tests": pd.NA, "rays": pd.NA,
                         "error": failed[unit]})
            continue
        get = m.get if isinstance(m, Mapping) else (lambda name, _m=m: getattr(_m, name))
        rows.append({**row, "feasible": True, "build_s": float(get("build_s")),
                     "render_s": float(get("render_s")), "node_visits": int(get("node_visits")),
                     "triangle_tests": int(get("triangle_tests")), "rays": int(get("rays")),
                     "error": ""})
    seconds = time.perf_counter() - started
    say(f"confirmation: {len(rows)} repeats of {plan['config_key'].nunique() if len(plan) else 0} "
        f"configurations in {seconds:.1f} s")
    raw = pd.DataFrame(rows, columns=list(RAW_COLUMNS))
    for name in ("node_visits", "triangle_tests", "rays"):
        raw[name] = raw[name].astype("Int64")
    raw["feasible"] = raw["feasible"].astype(bool)
    return raw, seconds


def spread(values) -> tuple[float, float, float]:
    """``(median, MAD, IQR)`` of repeated values (MAD unscaled: median |x - median|; IQR with
    linear interpolation); NaNs for no values."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return (np.nan, np.nan, np.nan)
    med = float(np.median(x))
    q25, q75 = np.percentile(x, [25, 75])
    return med, float(np.median(np.abs(x - med))), float(q75 - q25)


def _repeat_values(raw: pd.DataFrame, objective: str) -> np.ndarray:
    """The objective value of every (feasible) repeat: its own build and frame."""
    return np.array([objective_value(objective, r) for r in raw.to_dict("records")],
                    dtype=np.float64)


def confirmed_medians(candidates: pd.DataFrame, raw: pd.DataFrame) -> pd.DataFrame:
    """The medians table (:data:`MEDIAN_COLUMNS`): every candidate row with the median, MAD,
    IQR, minimum and maximum of its unit's repeats under the row's objective (module
    docstring), the medians of build and render seconds, the counters (equal in every
    repeat: the renderer is deterministic) and ``shared_by``, the number of candidate rows
    measured by the same unit.  A candidate whose unit has no repeat is an error."""
    cand = normalise_candidates(candidates)
    contracts.require(raw, RAW_COLUMNS, "raw confirmation")
    groups = {key: g for key, g in raw.groupby(["scene", "camera", "config_key"], sort=False)}
    shared = cand.groupby(["scene", "camera", "config_key"])["label"].transform("size")
    rows = []
    for i, c in enumerate(cand.to_dict("records")):
        unit = (c["scene"], c["camera"], c["config_key"])
        g = groups.get(unit)
        if g is None:
            raise ValueError(f"scene {unit[0]!r}, camera {unit[1]}: configuration {unit[2]} "
                             f"({c['label']}, {c['objective']}) was not measured")
        row = {k: c[k] for k in ("scene", "camera", "objective", "label", "split", "config_key")}
        ok = g[g["feasible"].astype(bool)]
        row["feasible"] = bool(len(ok))
        row["repeats"] = int(len(ok))
        row["shared_by"] = int(shared.iloc[i])
        if len(ok):
            counters = ok.loc[:, ["node_visits", "triangle_tests", "rays"]].drop_duplicates()
            if len(counters) != 1:
                raise RuntimeError(f"scene {unit[0]!r}, camera {unit[1]}, configuration {unit[2]}: "
                                   f"the counters differ between repeats; the renderer is not "
                                   f"deterministic")
            values = _repeat_values(ok, c["objective"])
            med, mad, iqr = spread(values)
            row.update({"confirmed_value": med, "confirmed_mad": mad, "confirmed_iqr": iqr,
                        "confirmed_min": float(values.min()),
                        "confirmed_max": float(values.max()),
                        "build_s": float(ok["build_s"].median()),
                        "render_s": float(ok["render_s"].median()),
                        **{k: int(counters[k].iloc[0]) for k in counters.columns}})
        else:
            row.update({k: np.nan for k in ("confirmed_value", "confirmed_mad", "confirmed_iqr",
                                            "confirmed_min", "confirmed_max", "build_s",
                                            "render_s")})
            row.update({k: pd.NA for k in ("node_visits", "triangle_tests", "rays")})
        rows.append(row)
    out = pd.DataFrame(rows, columns=list(MEDIAN_COLUMNS))
    for name in ("node_visits", "triangle_tests", "rays"):
        out[name] = out[name].astype("Int64")
    out["feasible"] = out["feasible"].astype(bool)
    return out


def session_measure(sessions: Mapping[str, Any], cameras: Mapping[str, Sequence[Any]],
                    frame: int = 0) -> Callable[[str, int, BuildConfig], Any]:
    """``measure(scene, camera, config)`` for :func:`run_plan`: one repeat with the scene's
    :class:`~bvhtune.render.session.RenderSession` (``sessions[scene]``) on camera
    ``cameras[scene][camera]``, frame ``frame`` (the baseline's, ``measurement.frame``)."""
    def measure(scene: str, camera: int, config: BuildConfig):
        try:
            session, path = sessions[scene], cameras[scene]
        except KeyError:
            raise ValueError(f"no render session or cameras for scene {scene!r}") from None
        if not 0 <= camera < len(path):
            raise ValueError(f"scene {scene!r} has cameras 0..{len(path) - 1}, not {camera}")
        return session.measure(config, path[camera], frame=frame, repeats=1)
    return measure


def confirm(session, cameras: Sequence[Any], candidates: pd.DataFrame, *,
            repeats: int = DEFAULT_REPEATS, seed: int = 0, frame: int = 0, warmup: int = 1,
            progress: Callable[[str], None] | None = None) -> ConfirmationResult:
    """Confirm the candidates of one scene with one ``RenderSession`` (module docstring).

    ``cameras``: the scene's camera table (``read_cameras``), indexed by the candidates'
    ``camera``; ``session.scene.name`` must be the candidates' scene.  ``warmup``
    measurements of the plan's first entry are taken first and discarded (the session's
    constructor compiles the kernels; this also brings the scene's arrays and the
    allocator into the state of the measurements that follow, so the first planned repeat
    is not the only cold one; a job that starts with a drift probe may pass 0).
    ``repeats = 0`` measures nothing (``session`` may then be None) and returns empty
    tables.
    """
    if isinstance(warmup, bool) or not isinstance(warmup, (int, np.integer)) or warmup < 0:
        raise ValueError(f"warmup must be an integer >= 0, got {warmup!r}")
    repeats = _check_repeats(repeats)
    cand = normalise_candidates(candidates)
    if repeats == 0:
        empty = pd.DataFrame(columns=list(RAW_COLUMNS))
        return ConfirmationResult(plan=pd.DataFrame(columns=list(PLAN_COLUMNS)), raw=empty,
                                  medians=pd.DataFrame(columns=list(MEDIAN_COLUMNS)),
                                  measure_s=0.0)
    scenes = sorted(cand["scene"].unique())
    name = str(session.scene.name)
    if scenes and scenes != [name]:
        raise ValueError(f"the candidates name scene(s) {scenes}; the render session renders "
                         f"{name!r}")
    plan = measurement_plan(cand, repeats, seed)
    measure = session_measure({name: session}, {name: cameras}, frame)
    if len(plan) and warmup:
        first = plan.iloc[:1].to_dict("records")[0]   # Python scalars, as BuildConfig wants
        for _ in range(int(warmup)):
            try:
                measure(first["scene"], int(first["camera"]), _config_of(first))
            except EmbreeBuildError:
                break  # run_plan records it
    raw, seconds = run_plan(plan, measure, progress)
    return ConfirmationResult(plan=plan, raw=raw, medians=confirmed_medians(cand, raw),
                              measure_s=seconds)
