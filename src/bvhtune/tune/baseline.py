"""The 80-iteration Nelder–Mead baselines (paper §5.1, §5.2.1) and the tidy trace tables.

§5.2.1: "To produce training and validation data, we first run the classic Nelder-Mead
tuner for 80 iterations ... Each search iteration builds the acceleration structure and
renders one spp."  For every camera of a scene and every objective, :func:`search_camera`
runs one search from Embree's recommended configuration (§5.1) and records one row per
iteration; it also records the recommended configuration's own measurement (the Fig. 4
baseline, ``iteration = -1``).  :func:`run_baseline` does this for the cameras of a scene
with the real :class:`~bvhtune.render.session.RenderSession`, one trace file per camera
and objective, resuming at the first camera without one; :func:`collect_traces` joins the
trace files into the two tidy tables of docs/ARCHITECTURE.md.

An *iteration* is one ask/tell of the search, i.e. one frame of the online tuning loop
(Figure 1).  A configuration that canonicalises to one measured before for the same camera
and settings is not measured again: its cached measurement is used (the row says
``measured = False``), within a search, across the two objectives and across runs.

``remeasure_repeats=True`` (profile key ``search.remeasure_repeats``) renders instead a
new frame whenever a search repeats a configuration it already visited (the recommended
start included), as the paper does: "Each search iteration builds the acceleration
structure and renders one spp" (§5.2.1).  The first visit of a configuration still comes
from the cache; the re-measurements are not cached (they are the search's own frames, and
the trace file records them), and a configuration Embree could not build is not tried
again.  The tail of a converged search is mostly such repeats.

The measuring function is injectable (``measure(config) -> Measurement``, raising
:class:`~bvhtune.bvh.errors.EmbreeBuildError` for configurations Embree cannot build), so
the search loop runs against any real measured function.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from bvhtune.contracts import columns as contract_columns
from bvhtune.contracts import write_table
from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED, BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.tune.nelder_mead import NelderMeadTuner
from bvhtune.tune.objectives import OBJECTIVES, PAPER_OBJECTIVES, objective_value
from bvhtune.tune.space import canonicalise, config_key
from bvhtune.tune.store import (
    MeasurementSettings,
    MeasurementStore,
    TraceFileError,
    iter_trace_files,
    measuring_code_digest,
    read_trace,
    write_trace,
)

__all__ = [
    "DEFAULT_ITERATIONS",
    "camera_seed",
    "search_camera",
    "run_baseline",
    "inputs_digest",
    "fingerprinted",
    "trace_path",
    "trace_columns",
    "collect_traces",
    "trace_tables",
    "trace_search_seeds",
]

#: §5.2.1: "the classic Nelder-Mead tuner for 80 iterations"
DEFAULT_ITERATIONS = 80


Measure = Callable[[BuildConfig], Any]


def camera_seed(seed: int, camera: int) -> np.random.SeedSequence:
    """The seed of camera ``camera``'s Latin hypercube: independent per camera, and the
    same whether a camera runs alone (``--camera K``) or with all others.  Both objectives
    of a camera start from the same simplex, so their first iterations share measurements."""
    return np.random.SeedSequence(int(seed), spawn_key=(int(camera),))


def _none_if_nan(value: float | None) -> float | None:
    if value is None or not math.isfinite(value):
        return None
    return float(value)


@dataclass
class _Evaluator:
    """Measures a configuration once per (scene, camera, settings), through the store."""

    measure: Measure
    store: MeasurementStore
    scene: str
    camera: int
    settings: MeasurementSettings
    measure_wall_s: float = 0.0
    fresh: int = 0
    remeasured: int = 0

    def __call__(self, config: BuildConfig):
        """(cached result, measured now?, wall and main-thread CPU time of the measurement)"""
        cached = self.store.get(self.scene, self.camera, config, self.settings)
        if cached is not None:
            return cached, False, 0.0, 0.0
        measurement, error, wall, cpu = self._timed(config)
        result = self.store.put(self.scene, self.camera, config, self.settings,
                                measurement=measurement, error=error)
        return result, True, wall, cpu

    def _timed(self, config: BuildConfig):
        """One fresh measurement: (measurement or None, Embree's error or None, wall and
        main-thread CPU seconds), counted in this camera's fresh measurements."""
        start, start_cpu = time.perf_counter(), time.thread_time()
        try:
            measurement = self.measure(config)
            error = None
        except EmbreeBuildError as exc:
            measurement, error = None, str(exc) or type(exc).__name__
        wall, cpu = time.perf_counter() - start, time.thread_time() - start_cpu
        self.measure_wall_s += wall
        self.fresh += 1
        return measurement, error, wall, cpu

    def remeasure(self, config: BuildConfig):
        """Like calling, but a new measurement that bypasses the cache (a repeat's frame)."""
        measurement, error, wall, cpu = self._timed(config)
        self.remeasured += 1
        # an in-memory store only to shape the result like a cached one
        result = MeasurementStore().put(self.scene, self.camera, config, self.settings,
                                        measurement=measurement, error=error)
        return result, True, wall, cpu


def _row(scene, camera, objective, iteration, config, result, measured, best_value, step):
    m = result.measurement if result.feasible else None
    value = objective_value(objective, m) if m is not None else None
    row: dict[str, Any] = {"scene": scene, "camera": camera, "objective": objective,
                           "iteration": iteration}
    row.update(config.to_dict())
    row.update({
        "feasible": bool(result.feasible),
        "build_s": m["build_s"] if m else None,
        "render_s": m["render_s"] if m else None,
        "node_visits": m["node_visits"] if m else None,
        "triangle_tests": m["triangle_tests"] if m else None,
        "rays": m["rays"] if m else None,
        "value": _none_if_nan(value),
        "best_value": _none_if_nan(best_value),
        # beyond the tidy table: raw repeats (medians above), provenance
        "build_repeats": list(m["build_repeats"]) if m else None,
        "render_repeats": list(m["render_repeats"]) if m else None,
        "measured": bool(measured),
        "step": step,
        "error": result.error,
    })
    return row


def search_camera(
    measure: Measure,
    objective: str,
    *,
    iterations: int = DEFAULT_ITERATIONS,
    seed: int | np.random.SeedSequence = 0,
    start: BuildConfig = RECOMMENDED,
    store: MeasurementStore | None = None,
    scene: str = "scene",
    camera: int = 0,
    settings: MeasurementSettings = MeasurementSettings(),
    indicators: Mapping[str, float] | None = None,
    remeasure_repeats: bool = False,
    tuner: Any = None,
) -> dict[str, Any]:
    """One Nelder–Mead search for one camera (§5.1); returns the trace document.

    ``tuner``: the ask/tell search to drive (default ``NelderMeadTuner(start, seed)``,
    the full search over the eleven parameters), e.g. a
    :class:`~bvhtune.tune.reduced.ReducedTuner` over a few of them.  A given tuner's
    searched parameters are recorded in ``run.parameters`` and ``run.k``; the default's
    run stays as it was, so existing trace files still resume.

    With ``remeasure_repeats`` an iteration that repeats a configuration this search
    already visited renders a new frame (module docstring, §5.2.1); ``run`` then records
    ``remeasure_repeats: true`` and ``overhead.remeasured`` counts those frames.

    ``measure(config)`` measures one canonical configuration (build + one frame) and raises
    :class:`EmbreeBuildError` when Embree cannot build it.  The recommended configuration
    ``start`` is measured first (row ``recommended``, iteration -1) and is the search's
    first vertex, so ``best.value`` is never worse than ``recommended.value``.

    The document has the keys of :data:`bvhtune.tune.store.TRACE_KEYS` (without schema)
    plus ``overhead``: the tuner's own time (asking, telling, cache look-ups and appends,
    row bookkeeping) against the time of the iterations it drives (``build_s + render_s``
    of each iteration's measurement).
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r}; the objectives are {sorted(OBJECTIVES)}")
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations must be a positive integer, got {iterations!r}")
    if store is None:
        store = MeasurementStore()  # in memory: no configuration measured twice in the search
    evaluate = _Evaluator(measure, store, scene, int(camera), settings)

    # The Fig. 4 baseline: the recommended configuration's own measurement.
    start = canonicalise(start if isinstance(start, BuildConfig) else BuildConfig.from_dict(start))
    result, measured, _, _ = evaluate(start)
    recommended = _row(scene, int(camera), objective, -1, start, result, measured, None, "recommended")
    recommended["best_value"] = recommended["value"]

    searched = None if tuner is None else list(getattr(tuner, "parameters", PARAMETER_NAMES))
    if tuner is None:
        tuner = NelderMeadTuner(start, seed)
    visited = {config_key(start): result} if remeasure_repeats else None
    rows: list[dict[str, Any]] = []
    # The tuner's own work per iteration, as wall time (what the application waits for)
    # and as CPU time of this thread (the same work without the moments the OS gave the
    # core to another process: on a loaded machine the two differ).
    tuner_s: list[float] = []
    tuner_cpu_s: list[float] = []
    driven_s: list[float] = []
    for iteration in range(iterations):
        t0, c0 = time.perf_counter(), time.thread_time()
        config = tuner.ask()
        step = tuner.step
        key = config_key(canonicalise(config)) if visited is not None else None
        if key is not None and key in visited and visited[key].feasible:
            result, measured, wall, cpu = evaluate.remeasure(config)
        else:
            result, measured, wall, cpu = evaluate(config)
            if key is not None:
                visited[key] = result
        t1, c1 = time.perf_counter(), time.thread_time()
        value = None
        if result.feasible:
            value = objective_value(objective, result.measurement)
        tuner.tell(value, feasible=result.feasible)
        best = tuner.best_value
        rows.append(_row(scene, int(camera), objective, iteration, config, result, measured,
                         best if math.isfinite(best) else None, step))
        t2, c2 = time.perf_counter(), time.thread_time()
        tuner_s.append((t1 - t0 - wall) + (t2 - t1))
        tuner_cpu_s.append((c1 - c0 - cpu) + (c2 - c1))
        if result.feasible:
            driven_s.append(result.measurement["build_s"] + result.measurement["render_s"])
        else:
            driven_s.append(wall)  # a failed build costs what it took (0 when cached)

    search = tuner.search
    if search.best_evaluation is None:
        best = {"iteration": None, "value": None, "config": None}
    else:
        best_row = rows[search.best_evaluation]
        best = {"iteration": best_row["iteration"], "value": best_row["value"],
                "config": {name: best_row[name] for name in PARAMETER_NAMES}}
    total_driven = float(sum(driven_s))
    overhead = {
        "tuner_s": float(sum(tuner_s)),
        "tuner_s_median": float(statistics.median(tuner_s)),
        "tuner_s_max": float(max(tuner_s)),
        "tuner_s_per_iteration": [float(t) for t in tuner_s],
        "iteration_s": total_driven,
        "fraction": float(sum(tuner_s)) / total_driven if total_driven > 0 else None,
        "tuner_cpu_s": float(sum(tuner_cpu_s)),
        "fraction_cpu": float(sum(tuner_cpu_s)) / total_driven if total_driven > 0 else None,
        "fresh_measurements": evaluate.fresh,
        "remeasured": evaluate.remeasured,
        "measure_wall_s": evaluate.measure_wall_s,
    }
    run = {"iterations": iterations, "seed": _seed_repr(seed), "start": start.to_dict(),
           "settings": settings.to_dict()}
    if remeasure_repeats:  # only then, so the traces of the default stay as they were
        run["remeasure_repeats"] = True
    if searched is not None:
        run.update(parameters=searched, k=len(searched))
    return {
        "scene": scene,
        "camera": int(camera),
        "objective": objective,
        "run": run,
        "indicators": dict(indicators or {}),
        "recommended": recommended,
        "rows": rows,
        "best": best,
        "converged": bool(tuner.converged),
        "infeasible": int(search.n_infeasible),
        "overhead": overhead,
    }


def _seed_repr(seed) -> Any:
    if isinstance(seed, np.random.SeedSequence):
        return {"entropy": int(seed.entropy), "spawn_key": [int(k) for k in seed.spawn_key]}
    return seed if seed is None else int(seed)


def _seed_of(value: Any, path) -> int | np.random.SeedSequence:
    """The seed a trace's ``run.seed`` records (the inverse of ``_seed_repr``)."""
    if isinstance(value, dict) and set(value) == {"entropy", "spawn_key"}:
        return np.random.SeedSequence(int(value["entropy"]),
                                      spawn_key=tuple(int(k) for k in value["spawn_key"]))
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    raise TraceFileError(f"{path}: run.seed {value!r} is neither an integer nor "
                         "{entropy, spawn_key}")


# -- whole scenes ---------------------------------------------------------------------------
def trace_path(out: str | os.PathLike, scene: str, objective: str, camera: int) -> Path:
    """``<out>/traces/<scene>/<objective>/camera_<KKKK>.json``"""
    return Path(out) / "traces" / scene / objective / f"camera_{int(camera):04d}.json"


def camera_indicators(scene, camera) -> dict[str, float]:
    """The 17 Table 2 indicators of a camera and their normalised twins (``norm_<name>``,
    with the default camera normalisation; the evaluation takes its states from the
    indicators stage's tables, which follow the profile)."""
    from bvhtune.scene.indicators import (INDICATOR_NAMES, compute_indicators,
                                          normalise_indicators, scene_bounds)

    raw = compute_indicators(scene, camera)
    norm = normalise_indicators({**raw, **scene_bounds(scene)})
    out = {name: float(raw[name]) for name in INDICATOR_NAMES}
    out.update({f"norm_{name}": float(norm[f"norm_{name}"]) for name in INDICATOR_NAMES})
    return out


def inputs_digest(scene, cameras: Sequence[Any]) -> str:
    """Fingerprint (hex, 16 characters) of what a measurement depends on besides the
    configuration and the render settings: the scene's geometry, materials and environment
    and every camera of the camera table."""
    h = hashlib.sha256()
    for array in (scene.vertices, scene.triangles, scene.triangle_material):
        h.update(np.ascontiguousarray(array).tobytes())
    materials = [[m.name, m.kind, np.asarray(m.albedo, np.float64).tolist(),
                  np.asarray(m.emission, np.float64).tolist(), float(m.ior),
                  np.asarray(m.roughness, np.float64).tolist()] for m in scene.materials]
    environment = [np.asarray(scene.environment.top, np.float64).tolist(),
                   np.asarray(scene.environment.bottom, np.float64).tolist()]
    cams = [c.as_row() for c in cameras]
    h.update(json.dumps([scene.name, materials, environment, cams]).encode("utf-8"))
    return h.hexdigest()[:16]


def fingerprinted(settings: MeasurementSettings, scene, cameras: Sequence[Any]
                  ) -> MeasurementSettings:
    """``settings`` with the fingerprints a measurement's cache key carries: of the scene
    and the camera table (``inputs``, :func:`inputs_digest`) and of the code that measures
    (``code``, :func:`~bvhtune.tune.store.measuring_code_digest`)."""
    return dataclasses.replace(settings, inputs=inputs_digest(scene, cameras),
                               code=measuring_code_digest())


def _summary(trace: Mapping[str, Any], path: Path, resumed: bool) -> dict[str, Any]:
    return {
        "camera": trace["camera"],
        "objective": trace["objective"],
        "default_value": trace["recommended"]["value"],
        "best_value": trace["best"]["value"],
        "best_config": trace["best"]["config"],
        "best_iteration": trace["best"]["iteration"],
        "resumed": resumed,
        "trace": str(path),
        # per-iteration timings stay in the trace file
        "overhead": {k: v for k, v in (trace.get("overhead") or {}).items()
                     if k != "tuner_s_per_iteration"},
    }


def run_baseline(
    scene_path: str | os.PathLike,
    cameras_path: str | os.PathLike,
    out: str | os.PathLike,
    *,
    objectives: Sequence[str] = PAPER_OBJECTIVES,
    cameras: Iterable[int] | None = None,
    iterations: int = DEFAULT_ITERATIONS,
    seed: int = 0,
    settings: MeasurementSettings = MeasurementSettings(),
    cache_dir: str | os.PathLike | None = None,
    writer: str = "tune",
    session_factory: Callable[..., Any] | None = None,
    remeasure_repeats: bool = False,
) -> dict[str, Any]:
    """The 80-iteration baselines of a scene (§5.2.1): every camera, every objective.

    ``remeasure_repeats``: see :func:`search_camera` (part of the run a trace file must
    match to be resumed).

    For each selected camera (all by default) and objective, a trace file is written to
    :func:`trace_path`; cameras whose trace files exist (and were made with the same
    iterations, seed, start and settings) are not searched again, so an interrupted run
    resumes at the first unfinished camera; a trace file of a different run (other seed,
    iterations, settings, or edited scene/camera files: ``settings.inputs``) is an error
    naming it.  Measurements go to the cache in ``cache_dir`` (default ``<out>/cache``).

    ``session_factory(scene, settings)`` returns an object with
    ``measure(config, camera, frame, repeats)``; by default a
    :class:`~bvhtune.render.session.RenderSession`, created only when a camera needs it
    (its construction warms up the JIT, outside every timing).

    Returns ``{"scene", "objectives", "iterations", "seed", "settings", "cameras": [...],
    "overhead": {...}}`` with one result per (camera, objective): ``camera``,
    ``objective``, ``default_value``, ``best_value``, ``best_config``, ``best_iteration``.
    """
    from bvhtune.scene import load_scene
    from bvhtune.scene.cameras import read_cameras

    for objective in objectives:
        if objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {objective!r}; the objectives are {sorted(OBJECTIVES)}")
    if not objectives:
        raise ValueError("at least one objective is needed")
    scene = load_scene(scene_path, detail=settings.detail)
    all_cameras = read_cameras(cameras_path)
    settings = fingerprinted(settings, scene, all_cameras)
    selected = list(range(len(all_cameras))) if cameras is None else [int(c) for c in cameras]
    for k in selected:
        if not 0 <= k < len(all_cameras):
            raise ValueError(f"camera {k} is not in {cameras_path} (it has cameras 0..{len(all_cameras) - 1})")
    out = Path(out)
    store = MeasurementStore(out / "cache" if cache_dir is None else cache_dir, writer=writer)
    session, compile_s = None, 0.0
    results = []
    totals = {"tuner_s": 0.0, "tuner_cpu_s": 0.0, "storage_s": 0.0, "iteration_s": 0.0}
    try:
        for k in selected:
            camera = all_cameras[k]
            indicators = None
            store.refresh()  # measurements other jobs appended meanwhile
            for objective in objectives:
                path = trace_path(out, scene.name, objective, k)
                run = {"iterations": iterations,
                       "seed": _seed_repr(camera_seed(seed, k)),
                       "start": RECOMMENDED.to_dict(),
                       "settings": settings.to_dict()}
                if remeasure_repeats:
                    run["remeasure_repeats"] = True
                if path.exists():
                    trace = read_trace(path)
                    if trace["run"] != run or trace["scene"] != scene.name:
                        raise TraceFileError(
                            f"{path}: was written by a different run ({trace['run']}); "
                            f"remove it or choose another output directory"
                        )
                    results.append(_summary(trace, path, resumed=True))
                    continue
                if session is None:
                    session = _make_session(session_factory, scene, settings)
                    # the JIT compile of the session's warm-up, recorded on the job's first
                    # new trace (the estimate counts it once, not per job)
                    compile_s = float(session.compile_s)
                if indicators is None:
                    indicators = camera_indicators(scene, camera)
                measure = _camera_measure(session, camera, settings)
                trace = search_camera(
                    measure, objective, iterations=iterations, seed=camera_seed(seed, k),
                    store=store, scene=scene.name, camera=k, settings=settings,
                    indicators=indicators, remeasure_repeats=remeasure_repeats,
                )
                trace["overhead"]["jit_compile_s"], compile_s = compile_s, 0.0
                t0 = time.perf_counter()
                write_trace(path, trace)
                storage = time.perf_counter() - t0
                trace["overhead"]["trace_write_s"] = storage
                totals["tuner_s"] += trace["overhead"]["tuner_s"]
                totals["tuner_cpu_s"] += trace["overhead"]["tuner_cpu_s"]
                totals["storage_s"] += storage
                totals["iteration_s"] += trace["overhead"]["iteration_s"]
                results.append(_summary(trace, path, resumed=False))
    finally:
        store.close()
    spent = totals["tuner_s"] + totals["storage_s"]
    driven = totals["iteration_s"]
    totals["fraction"] = spent / driven if driven > 0 else None
    totals["fraction_cpu"] = (totals["tuner_cpu_s"] + totals["storage_s"]) / driven if driven > 0 else None
    return {
        "scene": scene.name,
        "objectives": list(objectives),
        "iterations": iterations,
        "seed": seed,
        "settings": settings.to_dict(),
        "cameras": results,
        "overhead": totals,
    }


def _make_session(factory, scene, settings: MeasurementSettings):
    return factory(scene, settings) if factory is not None else settings.session(scene)


def _camera_measure(session, camera, settings: MeasurementSettings) -> Measure:
    def measure(config: BuildConfig):
        return session.measure(config, camera, frame=settings.frame, repeats=settings.repeats)
    return measure


# -- tidy tables ---------------------------------------------------------------------------
def trace_columns() -> list[str]:
    """Columns of the tidy trace table (artifact ``traces`` of bvhtune.contracts), in order."""
    return contract_columns("traces")


def trace_tables(paths: Iterable[str | os.PathLike]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(traces, recommended) tables from trace files, indicators joined in.

    ``traces`` has one row per search iteration, ``recommended`` one row per camera and
    objective (``iteration = -1``, ``best_value = value``).  Rows are sorted by scene,
    objective, camera and iteration.  Integer columns with missing values (infeasible
    iterations) are pandas nullable integers.
    """
    columns = trace_columns()
    indicator_columns = columns[columns.index("best_value") + 1:]
    iteration_rows: list[dict] = []
    recommended_rows: list[dict] = []
    for path in paths:
        trace = read_trace(path)
        indicators = trace["indicators"]
        missing = [c for c in indicator_columns if c not in indicators]
        if missing:
            raise TraceFileError(f"{path}: indicators lack {', '.join(missing[:3])}"
                                 f"{' ...' if len(missing) > 3 else ''}")
        for row in trace["rows"]:
            iteration_rows.append({**row, **indicators})
        recommended_rows.append({**trace["recommended"], **indicators})
    return _frame(iteration_rows, columns), _frame(recommended_rows, columns)


def trace_search_seeds(paths: Iterable[str | os.PathLike]
                       ) -> dict[tuple[str, str, int], int | np.random.SeedSequence]:
    """The seed of every full search in ``paths``: ``(scene, objective, camera) -> seed``.

    ``NelderMeadTuner(seed=seed)`` then asks for the search's configurations in its order
    (told the same values).  Only searches over all eleven parameters from the recommended
    configuration are listed (every :func:`run_baseline`'s); searches over a few
    parameters (``run.parameters``) or from another start are skipped.
    """
    recommended = config_key(RECOMMENDED)
    seeds: dict[tuple[str, str, int], int | np.random.SeedSequence] = {}
    for path in paths:
        trace = read_trace(path)
        run = trace["run"]
        if "parameters" in run:
            continue
        try:
            start = config_key(canonicalise(BuildConfig.from_dict(run["start"])))
        except (KeyError, TypeError, ValueError) as exc:
            raise TraceFileError(f"{path}: run.start is not a configuration ({exc})") from None
        if start != recommended:
            continue
        key = (str(trace["scene"]), str(trace["objective"]), int(trace["camera"]))
        seeds[key] = _seed_of(run.get("seed"), path)
    return seeds


def _frame(rows: list[dict], columns: list[str]) -> pd.DataFrame:
    table = pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)
    for name in ("camera", "iteration"):
        table[name] = table[name].astype("int64")
    for name in ("node_visits", "triangle_tests", "rays"):
        table[name] = table[name].astype("Int64")
    for name in ("build_s", "render_s", "value", "best_value"):
        table[name] = table[name].astype("float64")
    table["feasible"] = table["feasible"].astype(bool)
    if len(table):
        table = table.sort_values(["scene", "objective", "camera", "iteration"], kind="stable")
    return table.reset_index(drop=True)


def collect_traces(
    sources: str | os.PathLike | Iterable[str | os.PathLike],
    traces_csv: str | os.PathLike,
    recommended_csv: str | os.PathLike,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Consolidate trace files (or those below directories among ``sources``) into the two
    tidy CSV tables (artifacts ``traces`` and ``recommended_traces``)."""
    traces, recommended = trace_tables(iter_trace_files(sources))
    write_table(traces, Path(traces_csv), "traces")
    write_table(recommended, Path(recommended_csv), "recommended_traces")
    return traces, recommended
