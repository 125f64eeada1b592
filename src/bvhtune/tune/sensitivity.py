"""Morris elementary effects of the Table 1 parameters, per scene and camera (issue 18).

The paper tunes all eleven parameters everywhere; its journal extension ("Analysis of
Acceleration Structure Parameters and Hybrid Autotuning for Ray Tracing") asks which of
them matter for a scene and viewpoint, so that a use case can "target only crucial
parameters".  This module screens them with the Morris method (elementary effects),
through SALib (``SALib.sample.morris``, ``SALib.analyze.morris``), in the unit-cube
encoding of :mod:`bvhtune.tune.space`.

**Design.**  A Morris trajectory starts at a point of a ``levels``-level grid and moves one
parameter at a time by ``Δ = levels / (2 (levels - 1))`` grid units, so it has ``d + 1``
points for ``d`` free parameters (12 for all eleven).  SALib's grid is {0, 1/(p-1), ..., 1};
the problem is given the bounds ``[0.5/p, 1 - 0.5/p]`` per axis, so SALib scales level
``i`` to ``(i + 0.5) / p``, the centre of the i-th of p equal cells.  Grid points never sit
on a cell boundary of a discrete parameter (where ``floor(u k)`` would depend on rounding),
and with the default ``p = 4`` every step of a boolean flips it and every step of
``quality`` or ``branchingFactor`` changes it.  Every point is decoded and canonicalised
(:func:`~bvhtune.tune.space.decode`), so with Morton codes (``quality = 1``) a step in
``sahBlockSize``, ``travcost`` or ``intcost`` gives the same configuration and exactly zero
effect (§3.2: "For Morton codes the sahBlockSize, travcost and intcost parameters are not
used").  ``fixed`` holds parameters out of the design at a given value (e.g.
``{"quality": 1}``: the Morris study of the Morton builder alone).

**One design per scene, paired across cameras.**  Every camera of a study uses the same
trajectories (``seed``), so the viewpoint comparison (start, middle, end of the path,
:func:`path_cameras`) is paired: differences between cameras are not sampling noise of
the design.

**Measured once, valued thrice.**  A configuration is measured through the baseline's
measurement path (:class:`bvhtune.tune.baseline._Evaluator`: the measurement cache keyed by
scene, camera, canonical configuration and settings), so identical canonical
configurations are measured once, within a study, across cameras' repeated points, and
with the baselines' own cache.  One measurement serves every objective
(``render_time``, ``total_time``, ``render_cost``), as in the baselines.

**Infeasible points.**  A configuration Embree cannot build is valued as the recommended
configuration's frame on that camera (``imputed = True``), the fallback the metrics use
(:mod:`bvhtune.evaluate.metrics`: "an infeasible search iteration counts t_rec"): an online
tuner whose build fails renders that frame with the recommended configuration.  A
trajectory whose value is still undefined (the recommended configuration itself failed) is
left out of the analysis (``n_trajectories`` counts those used).

**Cost.**  ``trajectories · (d + 1)`` points per camera (plus the recommended
configuration), fewer measurements when points canonicalise alike.  Six trajectories of
all eleven parameters are 72 points: less than the baselines of two cameras of the default
profile (2 × 40 iterations).
"""

from __future__ import annotations

import os
import warnings
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd
from SALib.analyze import morris as morris_analyze
from SALib.sample import morris as morris_sample

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED, BuildConfig
from bvhtune.tune.baseline import _camera_measure, _Evaluator, _make_session, fingerprinted
from bvhtune.tune.objectives import OBJECTIVES
from bvhtune.tune.space import canonicalise, config_key, decode, encode
from bvhtune.tune.store import MeasurementSettings, MeasurementStore

__all__ = [
    "ANALYSIS_COLUMNS",
    "DEFAULT_LEVELS",
    "DEFAULT_TRAJECTORIES",
    "SAMPLE_COLUMNS",
    "UNIT_COLUMNS",
    "analyse_morris",
    "morris_camera",
    "morris_design",
    "path_cameras",
    "run_morris",
    "unique_configurations",
]

#: SALib's default and the usual choice: an even number of levels, Δ = 2/3 of the range
DEFAULT_LEVELS = 4
#: 6 trajectories × 12 points = 72 measurements per camera, below two baselines (2 × 40)
DEFAULT_TRAJECTORIES = 6

#: unit-cube coordinate columns of the samples table, one per Table 1 parameter
UNIT_COLUMNS = tuple(f"u_{name}" for name in PARAMETER_NAMES)

#: measurement columns of the samples table (those of the trace table, docs/ARCHITECTURE.md)
_MEASUREMENT = ("feasible", "build_s", "render_s", "node_visits", "triangle_tests", "rays")

#: columns of the tidy samples table: one row per point and objective.  ``trajectory`` is
#: -1 (and ``point`` 0) for the recommended configuration's own measurement.
SAMPLE_COLUMNS = ("scene", "camera", "objective", "trajectory", "point", *PARAMETER_NAMES,
                  *UNIT_COLUMNS, *_MEASUREMENT, "measured", "imputed", "value")

#: columns of the analysis table: one row per camera, objective and free parameter.
#: ``mu_star_share`` is μ* over the sum of μ* of that camera and objective (comparable
#: across scenes whose values differ by orders of magnitude).
ANALYSIS_COLUMNS = ("scene", "camera", "objective", "parameter", "mu", "mu_star", "sigma",
                    "mu_star_conf", "mu_star_share", "n_trajectories", "levels")


def _check_int(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _free_parameters(fixed: Mapping[str, Any] | None) -> tuple[list[str], BuildConfig]:
    """(free parameter names in Table 1 order, the base configuration holding ``fixed``)."""
    fixed = dict(fixed or {})
    unknown = sorted(set(fixed) - set(PARAMETER_NAMES))
    if unknown:
        raise ValueError(f"fixed parameter(s) {unknown} are not Table 1 parameters "
                         f"{list(PARAMETER_NAMES)}")
    base = RECOMMENDED.replace(**fixed)  # validates the values, naming the parameter
    free = [name for name in PARAMETER_NAMES if name not in fixed]
    if not free:
        raise ValueError("every parameter is fixed: nothing to screen")
    return free, base


def morris_design(trajectories: int = DEFAULT_TRAJECTORIES, levels: int = DEFAULT_LEVELS,
                  seed: int = 0, fixed: Mapping[str, Any] | None = None):
    """The Morris points: ``(problem, X, U, configs)``.

    ``problem`` is SALib's problem dict over the free parameters, ``X`` (n, d) SALib's
    sample in its bounds (cell centres, module docstring), ``U`` (n, 11) the full unit-cube
    points (fixed parameters at the encoding of their value) and ``configs`` the canonical
    configuration at each point.  Reproducible under ``seed``.
    """
    trajectories = _check_int(trajectories, "the number of Morris trajectories", 1)
    levels = _check_int(levels, "the number of Morris levels", 2)
    if levels % 2:
        # SALib warns and its Δ then misses the grid; refuse instead of mis-sampling
        raise ValueError(f"the number of Morris levels must be even, got {levels}")
    free, base = _free_parameters(fixed)
    half = 0.5 / levels
    problem = {"num_vars": len(free), "names": list(free),
               "bounds": [[half, 1.0 - half]] * len(free)}
    X = morris_sample.sample(problem, trajectories, num_levels=levels, seed=int(seed))
    axes = [PARAMETER_NAMES.index(name) for name in free]
    U = np.tile(encode(base), (len(X), 1))
    U[:, axes] = X
    configs = [decode(u) for u in U]
    return problem, X, U, configs


def path_cameras(n_cameras: int, positions: Sequence[str] = ("start", "middle", "end")
                 ) -> dict[str, int]:
    """Camera indices of the named positions along a path of ``n_cameras`` cameras:
    ``start`` 0, ``middle`` (n - 1) // 2, ``end`` n - 1."""
    n = _check_int(n_cameras, "the number of cameras", 1)
    where = {"start": 0, "middle": (n - 1) // 2, "end": n - 1}
    unknown = [p for p in positions if p not in where]
    if unknown:
        raise ValueError(f"unknown path position(s) {unknown}; they are {list(where)}")
    return {p: where[p] for p in positions}


def _sample_rows(scene, camera, objective, trajectory, point, config, u, result, measured,
                 value, imputed) -> dict[str, Any]:
    m = result.measurement if result.feasible else None
    row = {"scene": scene, "camera": int(camera), "objective": objective,
           "trajectory": int(trajectory), "point": int(point)}
    row.update(config.to_dict())
    row.update({c: float(x) for c, x in zip(UNIT_COLUMNS, u)})
    row["feasible"] = bool(result.feasible)
    for name in _MEASUREMENT[1:]:
        row[name] = m[name] if m else None
    row.update({"measured": bool(measured), "imputed": bool(imputed), "value": value})
    return row


def morris_camera(
    measure: Callable[[BuildConfig], Any],
    *,
    trajectories: int = DEFAULT_TRAJECTORIES,
    levels: int = DEFAULT_LEVELS,
    seed: int = 0,
    fixed: Mapping[str, Any] | None = None,
    objectives: Sequence[str] = tuple(OBJECTIVES),
    store: MeasurementStore | None = None,
    scene: str = "scene",
    camera: int = 0,
    settings: MeasurementSettings = MeasurementSettings(),
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The Morris study of one camera: ``(samples, analysis)`` tables.

    ``measure(config)`` measures one canonical configuration (build + one frame; e.g.
    ``RenderSession.measure`` bound to a camera) and raises
    :class:`~bvhtune.bvh.errors.EmbreeBuildError` when Embree cannot build it.  Every
    point goes through the measurement cache ``store`` (in memory by default), so a
    canonical configuration is measured once.  The recommended configuration is measured
    too (row ``trajectory = -1``): it values infeasible points (module docstring).
    """
    objectives = _check_objectives(objectives)
    problem, X, U, configs = morris_design(trajectories, levels, seed, fixed)
    if store is None:
        store = MeasurementStore()
    evaluate = _Evaluator(measure, store, scene, int(camera), settings)
    start = canonicalise(RECOMMENDED)
    rec_result, rec_measured, _, _ = evaluate(start)
    results = [evaluate(config)[:2] for config in configs]

    size = problem["num_vars"] + 1
    rows = []
    for objective in objectives:
        rec_value = _value(objective, rec_result)
        rows.append(_sample_rows(scene, camera, objective, -1, 0, start, encode(start),
                                 rec_result, rec_measured, rec_value, False))
        for i, (config, u, (result, measured)) in enumerate(zip(configs, U, results)):
            value = _value(objective, result)
            imputed = value is None
            rows.append(_sample_rows(scene, camera, objective, i // size, i % size, config, u,
                                     result, measured, rec_value if imputed else value,
                                     imputed))
    samples = _samples_frame(rows)
    return samples, analyse_morris(samples, levels=levels, seed=seed, fixed=fixed)


def _check_objectives(objectives: Sequence[str]) -> list[str]:
    objectives = list(objectives)
    if not objectives:
        raise ValueError("at least one objective is needed")
    for objective in objectives:
        if objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {objective!r}; the objectives are "
                             f"{sorted(OBJECTIVES)}")
    return objectives


def _value(objective: str, result) -> float | None:
    if not result.feasible:
        return None
    value = float(OBJECTIVES[objective](result.measurement))
    return value if np.isfinite(value) else None


def _samples_frame(rows: list[dict]) -> pd.DataFrame:
    table = pd.DataFrame(rows, columns=list(SAMPLE_COLUMNS))
    for name in ("camera", "trajectory", "point"):
        table[name] = table[name].astype("int64")
    for name in ("node_visits", "triangle_tests", "rays"):
        table[name] = table[name].astype("Int64")
    for name in ("build_s", "render_s", "value"):
        table[name] = table[name].astype("float64")
    for name in ("feasible", "measured", "imputed"):
        table[name] = table[name].astype(bool)
    return table


def analyse_morris(samples: pd.DataFrame, *, levels: int = DEFAULT_LEVELS, seed: int = 0,
                   fixed: Mapping[str, Any] | None = None, num_resamples: int = 1000,
                   conf_level: float = 0.95) -> pd.DataFrame:
    """The analysis table (:data:`ANALYSIS_COLUMNS`) of a samples table, per scene, camera
    and objective, through ``SALib.analyze.morris`` (bootstrap confidence of μ* seeded).

    ``levels`` and ``fixed`` must be those the samples were drawn with (they define the
    trajectories' length and Δ); a samples table read back from CSV is analysed alike.
    """
    missing = [c for c in SAMPLE_COLUMNS if c not in samples.columns]
    if missing:
        raise ValueError(f"the Morris samples table lacks the column(s) {missing}")
    free, _ = _free_parameters(fixed)
    size = len(free) + 1
    problem = {"num_vars": len(free), "names": free,
               "bounds": [[0.5 / levels, 1.0 - 0.5 / levels]] * len(free)}
    out = []
    points = samples[samples["trajectory"] >= 0]
    for (scene, camera, objective), g in points.groupby(["scene", "camera", "objective"],
                                                          sort=True):
        g = g.sort_values(["trajectory", "point"], kind="stable")
        counts = g.groupby("trajectory")["point"].count()
        if (counts != size).any():
            raise ValueError(f"scene {scene!r}, camera {camera}, objective {objective!r}: "
                             f"Morris trajectories of {len(free)} free parameters have "
                             f"{size} points, found {sorted(set(counts))}")
        values = g["value"].to_numpy(dtype=np.float64).reshape(-1, size)
        ok = np.all(np.isfinite(values), axis=1)  # trajectories with every value defined
        base = {"scene": scene, "camera": int(camera), "objective": objective,
                "n_trajectories": int(ok.sum()), "levels": int(levels)}
        if not ok.any():
            out += [{**base, "parameter": name} for name in free]
            continue
        X = g[[f"u_{name}" for name in free]].to_numpy(dtype=np.float64).reshape(-1, size,
                                                                                  len(free))
        single = int(ok.sum()) == 1
        with warnings.catch_warnings():
            if single:
                # SALib's σ is a sample standard deviation (ddof = 1): over one trajectory
                # numpy warns and returns NaN; both spreads are replaced just below
                warnings.filterwarnings("ignore", category=RuntimeWarning)
            result = morris_analyze.analyze(problem, X[ok].reshape(-1, len(free)),
                                            values[ok].ravel(), num_resamples=num_resamples,
                                            conf_level=conf_level, num_levels=levels,
                                            seed=int(seed))
        mu_star = np.asarray(result["mu_star"], dtype=np.float64)
        total = mu_star.sum()
        for j, name in enumerate(free):
            # One trajectory has one elementary effect per parameter: no spread to report.
            # SALib's σ is then NaN and its bootstrap confidence of μ* 0 (every resample
            # the same effect), which would read as certainty; both are undefined (NaN).
            sigma = np.nan if single else float(result["sigma"][j])
            conf = np.nan if single else float(result["mu_star_conf"][j])
            out.append({**base, "parameter": name, "mu": float(result["mu"][j]),
                        "mu_star": float(mu_star[j]), "sigma": sigma, "mu_star_conf": conf,
                        "mu_star_share": float(mu_star[j] / total) if total > 0 else 0.0})
    table = pd.DataFrame(out, columns=list(ANALYSIS_COLUMNS))
    for name in ("mu", "mu_star", "sigma", "mu_star_conf", "mu_star_share"):
        table[name] = table[name].astype("float64")
    return table


def run_morris(
    scene_path: str | os.PathLike,
    cameras_path: str | os.PathLike,
    *,
    cameras: Iterable[int] | None = None,
    trajectories: int = DEFAULT_TRAJECTORIES,
    levels: int = DEFAULT_LEVELS,
    seed: int = 0,
    fixed: Mapping[str, Any] | None = None,
    objectives: Sequence[str] = tuple(OBJECTIVES),
    settings: MeasurementSettings = MeasurementSettings(),
    cache_dir: str | os.PathLike | None = None,
    writer: str = "sensitivity",
    session_factory: Callable[..., Any] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The Morris study of a scene's cameras (default: start, middle and end of the path,
    :func:`path_cameras`): the concatenated ``(samples, analysis)`` tables.

    Measurements go to the measurement cache in ``cache_dir`` (the baselines' cache
    shares them; ``None``: in memory), with the settings fingerprinted as the baselines do
    (``settings.inputs``), so a cached measurement is only reused for the same scene and
    camera files.  ``session_factory(scene, settings)`` as in
    :func:`bvhtune.tune.baseline.run_baseline`.
    """
    from bvhtune.scene import load_scene
    from bvhtune.scene.cameras import read_cameras

    objectives = _check_objectives(objectives)
    scene = load_scene(scene_path, detail=settings.detail)
    all_cameras = read_cameras(cameras_path)
    settings = fingerprinted(settings, scene, all_cameras)
    selected = (sorted(set(path_cameras(len(all_cameras)).values())) if cameras is None
                else [int(c) for c in cameras])
    for k in selected:
        if not 0 <= k < len(all_cameras):
            raise ValueError(f"camera {k} is not in {cameras_path} "
                             f"(it has cameras 0..{len(all_cameras) - 1})")
    store = MeasurementStore(cache_dir, writer=writer)
    session = _make_session(session_factory, scene, settings)
    parts = []
    try:
        for k in selected:
            store.refresh()
            measure = _camera_measure(session, all_cameras[k], settings)
            parts.append(morris_camera(measure, trajectories=trajectories, levels=levels,
                                       seed=seed, fixed=fixed, objectives=objectives,
                                       store=store, scene=scene.name, camera=k,
                                       settings=settings))
    finally:
        store.close()
    samples = pd.concat([p[0] for p in parts], ignore_index=True)
    analysis = pd.concat([p[1] for p in parts], ignore_index=True)
    return samples, analysis


def unique_configurations(samples: pd.DataFrame) -> int:
    """How many distinct canonical configurations a samples table holds per camera, summed
    (the measurements a study needs at most, the recommended configuration included)."""
    n = 0
    for _, g in samples.drop_duplicates(["scene", "camera", "trajectory", "point"]).groupby(
            ["scene", "camera"]):
        keys = {config_key({name: _plain(row[name]) for name in PARAMETER_NAMES})
                for _, row in g.iterrows()}
        n += len(keys)
    return n


def _plain(value: Any) -> Any:
    """numpy scalars as Python ones (BuildConfig validates types)."""
    return value.item() if hasattr(value, "item") else value

