"""Nelder–Mead over a scene's top-k parameters, the others at the recommended values (issue 18).

The journal extension's point is that a use case can "target only crucial parameters".
A reduced search tunes only the ``k`` parameters the sensitivity study ranks highest
(:func:`bvhtune.evaluate.sensitivity.rank_parameters`) and keeps the other ``11 - k`` at
Embree's recommended configuration (:data:`bvhtune.bvh.config.RECOMMENDED`, §5.1).  Its
simplex has ``k + 1`` vertices instead of 12, so it spends fewer iterations on the start.

:class:`ReducedTuner` is :class:`~bvhtune.tune.nelder_mead.NelderMeadTuner` on a
``k``-dimensional face of the unit cube: the same ask/tell search
(:class:`~bvhtune.tune.nelder_mead.NelderMead`, scipy's moves), its initial simplex the
start configuration plus ``k`` Latin-hypercube points from the same seed.  The free axes
are taken in Table 1 order whatever order they are given in, so with all eleven free it
draws the very Latin hypercube of :func:`~bvhtune.tune.nelder_mead.initial_simplex` and
repeats the full search iterate for iterate (a test checks it).

:func:`search_reduced` runs it for one camera through the baseline's measurement path
(:func:`bvhtune.tune.baseline.search_camera` with ``tuner=``: the measurement cache, the
same trace document, tidy columns, overhead accounting and ``remeasure_repeats``), so reduced searches reuse the baselines' measurements
and :func:`bvhtune.tune.baseline.collect_traces` reads their trace files.  The trace's
``run`` records ``parameters`` (the free ones) and ``k``.  :func:`reduced_metrics`
compares them with the full searches: the iterations needed to reach 95% of the full
search's best and the final fraction of the full roofline.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED, BuildConfig
from bvhtune.tune.baseline import (
    DEFAULT_ITERATIONS,
    _camera_measure,
    _make_session,
    _seed_repr,
    camera_indicators,
    camera_seed,
    fingerprinted,
    search_camera,
    trace_tables,
)
from bvhtune.tune.nelder_mead import NelderMead, NelderMeadTuner, latin_hypercube
from bvhtune.tune.space import canonicalise, decode, encode
from bvhtune.tune.store import (MeasurementSettings, MeasurementStore, TraceFileError,
                                read_trace, write_trace)

__all__ = [
    "CameraMeasure",
    "summarise_reduced_rbf",
    "DEFAULT_KS",
    "FRONTIER_ROW_COLUMNS",
    "METRIC_COLUMNS",
    "ReducedTuner",
    "reduced_frontier_rows",
    "reduced_metrics",
    "reduced_summary_lines",
    "reduced_table",
    "reduced_trace_path",
    "run_reduced",
    "search_reduced",
    "summarise_reduced",
]

#: issue 18: searches over the top 2, 4, 6 and all 11 parameters
DEFAULT_KS = (2, 4, 6, 11)
#: "reach 95% of the full search's best" (issue 18; §6: "95% of the performance")
DEFAULT_TARGET = 0.95

METRIC_COLUMNS = ("scene", "camera", "objective", "k", "parameters", "n_iterations",
                  "roofline_value", "recommended_value", "reduced_best",
                  "final_roofline_fraction", "iterations_to_target",
                  "full_iterations_to_target")


def _free_axes(parameters: Sequence[str]) -> list[int]:
    names = list(parameters)
    unknown = [n for n in names if n not in PARAMETER_NAMES]
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for a reduced search; the "
                         f"parameters are {list(PARAMETER_NAMES)}")
    if len(set(names)) != len(names):
        raise ValueError(f"the free parameters of a reduced search repeat a name: {names}")
    if not names:
        raise ValueError("a reduced search needs at least one free parameter")
    return sorted(PARAMETER_NAMES.index(n) for n in names)


class ReducedTuner(NelderMeadTuner):
    """Nelder–Mead over the ``parameters`` axes of the unit cube, the rest held at ``start``.

    A :class:`~bvhtune.tune.nelder_mead.NelderMeadTuner` whose search
    (:class:`~bvhtune.tune.nelder_mead.NelderMead`) runs on ``k`` axes: ``ask``,
    ``ask_point`` (the full 11-dimensional point) and ``best_config`` put the held
    coordinates back; ``tell``, ``step``, ``best_value`` and ``converged`` are inherited.
    Held parameters sit at the encoding of their ``start`` value, so every configuration
    asked has them at that value (up to canonicalisation: with Morton codes
    ``sahBlockSize`` and the costs take their defaults, which are the recommended values).
    """

    def __init__(self, parameters: Sequence[str], start: BuildConfig = RECOMMENDED,
                 seed: int | np.random.SeedSequence | np.random.Generator | None = 0, *,
                 xatol: float = 1e-4, fatol: float = 1e-4, penalty: float = math.inf) -> None:
        # not NelderMeadTuner.__init__: its simplex spans all eleven axes
        self.axes = _free_axes(parameters)
        self.parameters = tuple(PARAMETER_NAMES[a] for a in self.axes)
        self.start = start
        self._base = encode(start)
        k = len(self.axes)
        # as initial_simplex: start, then a Latin hypercube from the same seed (identical
        # to it when every axis is free)
        simplex = np.vstack([self._base[self.axes][None, :], latin_hypercube(k, seed)])
        self.search = NelderMead(simplex, lower=0.0, upper=1.0, xatol=xatol, fatol=fatol,
                                 penalty=penalty)

    def _full(self, point: np.ndarray) -> np.ndarray:
        u = self._base.copy()
        u[self.axes] = point
        return u

    def ask(self) -> BuildConfig:
        return decode(self.ask_point())

    def ask_point(self) -> np.ndarray:
        """The full 11-dimensional unit-cube point behind :meth:`ask`."""
        return self._full(self.search.ask())

    @property
    def best_config(self) -> BuildConfig | None:
        p = self.search.best_point
        return None if p is None else decode(self._full(p))


def search_reduced(
    measure: Callable[[BuildConfig], Any],
    objective: str,
    parameters: Sequence[str],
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
) -> dict[str, Any]:
    """One reduced search for one camera: :func:`bvhtune.tune.baseline.search_camera`
    driving a :class:`ReducedTuner` (the same rows, recommended row, best, overhead
    accounting and ``remeasure_repeats``), with ``run.parameters`` and ``run.k``.  With
    all eleven parameters and the same seed its rows are those of the full search."""
    start = canonicalise(start if isinstance(start, BuildConfig) else BuildConfig.from_dict(start))
    return search_camera(measure, objective, iterations=iterations, seed=seed, start=start,
                         store=store, scene=scene, camera=camera, settings=settings,
                         indicators=indicators, remeasure_repeats=remeasure_repeats,
                         tuner=ReducedTuner(parameters, start, seed))


def reduced_trace_path(out: str | os.PathLike, scene: str, objective: str, k: int,
                       camera: int) -> Path:
    """``<out>/reduced/<scene>/<objective>/k<KK>/camera_<KKKK>.json``"""
    return (Path(out) / "reduced" / scene / objective / f"k{int(k):02d}"
            / f"camera_{int(camera):04d}.json")


def run_reduced(
    scene_path: str | os.PathLike,
    cameras_path: str | os.PathLike,
    out: str | os.PathLike,
    parameters: Mapping[str, Sequence[str]],
    *,
    cameras: Iterable[int],
    iterations: int = DEFAULT_ITERATIONS,
    seed: int = 0,
    settings: MeasurementSettings = MeasurementSettings(),
    cache_dir: str | os.PathLike | None = None,
    writer: str = "reduced",
    session_factory: Callable[..., Any] | None = None,
    remeasure_repeats: bool = False,
    ks: Sequence[int] | None = None,
) -> list[Path]:
    """Reduced searches of a scene: for every objective in ``parameters`` (objective ->
    the free parameters, e.g. the top-k of the ranking) and every camera, one trace file at
    :func:`reduced_trace_path`, seeded per camera like the baselines
    (:func:`~bvhtune.tune.baseline.camera_seed`).  With ``ks``, ``parameters`` holds each
    objective's ranking and one search runs per k over its first k parameters (one render
    session for all of them).  An existing trace file of the same run is kept (resume);
    one of a different run is an error naming it.  Returns the paths."""
    searches = []
    for objective, free in parameters.items():
        for k in ([len(free)] if ks is None else ks):
            if not 1 <= int(k) <= len(free):
                raise ValueError(f"k = {k} for objective {objective!r}: the ranking has "
                                 f"{len(free)} parameters")
            searches.append((objective, list(free)[:int(k)]))
    from bvhtune.scene import load_scene
    from bvhtune.scene.cameras import read_cameras

    scene = load_scene(scene_path, detail=settings.detail)
    all_cameras = read_cameras(cameras_path)
    settings = fingerprinted(settings, scene, all_cameras)
    selected = [int(c) for c in cameras]
    for k in selected:
        if not 0 <= k < len(all_cameras):
            raise ValueError(f"camera {k} is not in {cameras_path} "
                             f"(it has cameras 0..{len(all_cameras) - 1})")
    store = MeasurementStore(Path(out) / "cache" if cache_dir is None else cache_dir,
                             writer=writer)
    session = None
    written = []
    try:
        for camera in selected:
            store.refresh()
            indicators = None
            for objective, free in searches:
                free = [PARAMETER_NAMES[a] for a in _free_axes(free)]
                path = reduced_trace_path(out, scene.name, objective, len(free), camera)
                run = {"iterations": iterations, "seed": _seed_repr(camera_seed(seed, camera)),
                       "start": RECOMMENDED.to_dict(), "settings": settings.to_dict(),
                       "parameters": free, "k": len(free)}
                if remeasure_repeats:
                    run["remeasure_repeats"] = True
                if path.exists():
                    if read_trace(path)["run"] != run:
                        raise TraceFileError(f"{path}: was written by a different reduced "
                                             f"run; remove it or choose another output "
                                             f"directory")
                    written.append(path)
                    continue
                if session is None:
                    session = _make_session(session_factory, scene, settings)
                if indicators is None:
                    indicators = camera_indicators(scene, all_cameras[camera])
                trace = search_reduced(_camera_measure(session, all_cameras[camera], settings),
                                       objective, free, iterations=iterations,
                                       seed=camera_seed(seed, camera), store=store,
                                       scene=scene.name, camera=camera, settings=settings,
                                       indicators=indicators,
                                       remeasure_repeats=remeasure_repeats)
                written.append(write_trace(path, trace))
    finally:
        store.close()
    return written


def reduced_table(paths: Iterable[str | os.PathLike]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(traces, recommended) tidy tables of reduced trace files: the columns of
    :func:`bvhtune.tune.baseline.trace_tables` plus ``k`` and ``parameters``
    (comma-separated free parameters)."""
    traces, recommended = [], []
    for path in paths:
        run = read_trace(path)["run"]
        if "parameters" not in run:
            raise TraceFileError(f"{path}: not a reduced search (its run has no 'parameters')")
        t, r = trace_tables([path])
        for table in (t, r):
            table["k"] = len(run["parameters"])
            table["parameters"] = ",".join(run["parameters"])
        traces.append(t)
        recommended.append(r)
    if not traces:
        raise ValueError("no reduced trace files given")
    return pd.concat(traces, ignore_index=True), pd.concat(recommended, ignore_index=True)


# -- against the full search -----------------------------------------------------------------
def _iterations_to(values: np.ndarray, threshold: float) -> float:
    """1 + the first iteration whose best-so-far is <= threshold (NaN: never)."""
    best = np.fmin.accumulate(np.where(np.isfinite(values), values, np.inf))
    hit = np.flatnonzero(best <= threshold)
    return float(hit[0] + 1) if hit.size else np.nan


def reduced_metrics(reduced: pd.DataFrame, full: pd.DataFrame, recommended: pd.DataFrame
                    | None = None, target: float = DEFAULT_TARGET) -> pd.DataFrame:
    """Per reduced search (scene, camera, objective, k): the full search's roofline
    ``t_roof`` (its best feasible value), the reduced search's best, ``final_roofline_fraction
    = t_roof / reduced_best`` (> 1 when the reduced search beats the full one) and the
    iterations needed to reach ``target`` of the full search's best (best-so-far
    ``<= t_roof / target``; NaN when never), beside the full search's own.

    ``reduced`` has the columns of :func:`reduced_table`, ``full`` those of the trace
    table (``scene, camera, objective, iteration, feasible, value``); only searches present
    in both are compared.  ``recommended`` (the recommended table) adds
    ``recommended_value``.
    """
    if not 0.0 < target <= 1.0:
        raise ValueError(f"target must be a fraction in (0, 1], got {target!r}")
    key = ["scene", "camera", "objective"]
    for name, table, needed in (("reduced", reduced, [*key, "k", "parameters", "iteration",
                                                      "feasible", "value"]),
                                ("full", full, [*key, "iteration", "feasible", "value"])):
        missing = [c for c in needed if c not in table.columns]
        if missing:
            raise ValueError(f"the {name} search table lacks the column(s) {missing}")

    def values(g: pd.DataFrame) -> np.ndarray:
        g = g.sort_values("iteration")
        return np.where(g["feasible"].astype(bool), g["value"].to_numpy(np.float64), np.nan)

    full_values = {k: values(g) for k, g in full.groupby(key, sort=True)}
    rec = {}
    if recommended is not None:
        for r in recommended.itertuples(index=False):
            if r.feasible:
                rec[(r.scene, int(r.camera), r.objective)] = float(r.value)
    rows = []
    for (scene, camera, objective, k, parameters), g in reduced.groupby(
            [*key, "k", "parameters"], sort=True):
        f = full_values.get((scene, camera, objective))
        if f is None or not np.isfinite(f).any():
            continue
        roof = float(np.nanmin(f))
        v = values(g)
        best = float(np.nanmin(v)) if np.isfinite(v).any() else np.nan
        threshold = roof / target
        rows.append({"scene": scene, "camera": int(camera), "objective": objective,
                     "k": int(k), "parameters": parameters, "n_iterations": len(v),
                     "roofline_value": roof,
                     "recommended_value": rec.get((scene, int(camera), objective), np.nan),
                     "reduced_best": best, "final_roofline_fraction": roof / best,
                     "iterations_to_target": _iterations_to(v, threshold),
                     "full_iterations_to_target": _iterations_to(f, threshold)})
    table = pd.DataFrame(rows, columns=list(METRIC_COLUMNS))
    for name in ("iterations_to_target", "full_iterations_to_target"):
        table[name] = table[name].astype("Float64").round().astype("Int64")
    return table


def summarise_reduced(metrics: pd.DataFrame) -> pd.DataFrame:
    """Per scene, objective and k (and the scenes pooled, ``scene = "all"``): cameras, the
    share of searches reaching the target, the median iterations to it (over those that
    do) beside the full search's, and the geometric mean final fraction of the roofline."""
    from bvhtune.evaluate.metrics import geometric_mean

    groups = [((s, o, k), g) for (s, o, k), g in metrics.groupby(["scene", "objective", "k"])]
    groups += [(("all", o, k), g) for (o, k), g in metrics.groupby(["objective", "k"])]
    rows = []
    for (scene, objective, k), g in groups:
        reached = g["iterations_to_target"].notna()
        rows.append({"scene": scene, "objective": objective, "k": int(k), "cameras": len(g),
                     "reached_share": float(reached.mean()),
                     "median_iterations_to_target":
                         float(g.loc[reached, "iterations_to_target"].median())
                         if reached.any() else np.nan,
                     "median_full_iterations_to_target":
                         float(g["full_iterations_to_target"].median()),
                     "geomean_final_roofline_fraction":
                         geometric_mean(g["final_roofline_fraction"])})
    return pd.DataFrame(rows)


#: columns of :func:`reduced_frontier_rows` (the frontier's, with ``k`` and ``parameters``)
FRONTIER_ROW_COLUMNS = ("strategy", "k", "parameters", "iterations", "objective", "scene",
                        "camera", "n_frames", "cumulative_time", "reached_value",
                        "roofline_value", "recommended_value", "roofline_fraction",
                        "overhead", "overhead_s")


def reduced_frontier_rows(reduced: pd.DataFrame, reduced_recommended: pd.DataFrame,
                          full: pd.DataFrame, full_recommended: pd.DataFrame,
                          caps: Sequence[int] = (10, 20, 40, 80)) -> pd.DataFrame:
    """Reduced searches as points of the trade-off frontier
    (:mod:`bvhtune.evaluate.tradeoff.frontier`), strategy ``reduced_search``: per camera,
    ``k`` and stopping point, the cumulative time over the full search's N frames and the
    configuration kept, against the **full** search's roofline (so ``roofline_fraction``
    is the "final fraction of the full roofline" and ``overhead`` is comparable with the
    full search's).  One row per camera (the frontier repeats per-camera strategies on
    each validation row of a split; that merge is the caller's).
    """
    from bvhtune.evaluate.tradeoff.common import (cumulative_search_time, iteration_caps,
                                                  search_frames)

    full_frames = search_frames(full, full_recommended).set_index(["scene", "camera",
                                                                   "objective"])
    rows = []
    for (k, parameters), part in reduced.groupby(["k", "parameters"], sort=True):
        frames = search_frames(part, reduced_recommended)
        for f in frames.itertuples(index=False):
            key = (f.scene, f.camera, f.objective)
            if key not in full_frames.index:
                continue
            whole = full_frames.loc[key]
            roof, n = float(whole["roofline_value"]), int(whole["n_iterations"])
            if not np.isfinite(roof):
                continue
            for cap in iteration_caps(caps, min(n, int(f.n_iterations))):
                c, b = cumulative_search_time(f.frame_times, f.feasible_values, cap, n,
                                              f.recommended_value)
                rows.append({"strategy": "reduced_search", "k": int(k), "parameters": parameters,
                             "iterations": cap, "objective": f.objective, "scene": f.scene,
                             "camera": int(f.camera), "n_frames": n, "cumulative_time": c,
                             "reached_value": b, "roofline_value": roof,
                             "recommended_value": f.recommended_value,
                             "roofline_fraction": roof / b, "overhead": c / (n * roof) - 1.0,
                             "overhead_s": c - n * roof})
    return pd.DataFrame(rows, columns=list(FRONTIER_ROW_COLUMNS))


def reduced_summary_lines(summary: pd.DataFrame, target: float = DEFAULT_TARGET) -> list[str]:
    """Markdown bullet lines for the closing note, from :func:`summarise_reduced` (the
    pooled rows, ``scene = "all"``): per objective and k, whether the reduced searches
    reach ``target`` of the full search's best and in how many iterations, beside the
    full search's, and the final fraction of the full roofline."""
    lines = []
    pooled = summary[summary["scene"] == "all"].sort_values(["objective", "k"])
    for r in pooled.itertuples(index=False):
        reached = (f"median {r.median_iterations_to_target:.0f} iterations"
                   if np.isfinite(r.median_iterations_to_target) else "never")
        lines.append(
            f"- {r.objective}, top {r.k}: {r.reached_share:.0%} of {r.cameras} searches reach "
            f"{target:.0%} of the full search's best ({reached}; the full search: median "
            f"{r.median_full_iterations_to_target:.0f}); final fraction of the full roofline "
            f"{r.geomean_final_roofline_fraction:.1%} (geometric mean)")
    return lines


class CameraMeasure:
    """``measure(camera, config)`` on a scene's cameras through the measurement cache (the
    baselines' settings fingerprint), for configurations chosen outside a search (the
    reduced RBF's predictions).  ``session_factory`` as in :func:`run_reduced` (pass the
    same memoising factory to share one render session).  Close it (or use ``with``)."""

    def __init__(self, scene_path, cameras_path, *, settings: MeasurementSettings,
                 cache_dir=None, writer: str = "reduced-rbf", session_factory=None) -> None:
        from bvhtune.scene import load_scene
        from bvhtune.scene.cameras import read_cameras

        self.scene = load_scene(scene_path, detail=settings.detail)
        self.cameras = read_cameras(cameras_path)
        self.settings = fingerprinted(settings, self.scene, self.cameras)
        self.store = MeasurementStore(cache_dir, writer=writer)
        self.factory = session_factory
        self.session = None

    def __call__(self, camera: int, config: BuildConfig):
        from bvhtune.tune.baseline import _Evaluator

        if self.session is None:
            self.session = _make_session(self.factory, self.scene, self.settings)
        evaluate = _Evaluator(_camera_measure(self.session, self.cameras[int(camera)],
                                              self.settings),
                              self.store, self.scene.name, int(camera), self.settings)
        return evaluate(canonicalise(config))[0]

    def close(self) -> None:
        self.store.close()

    def __enter__(self) -> "CameraMeasure":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def summarise_reduced_rbf(predictions: pd.DataFrame, full: pd.DataFrame,
                          recommended: pd.DataFrame) -> pd.DataFrame:
    """The RBF model on the reduced action spaces against the full search (issue 18): per
    scene, objective, predictor and k (and the scenes pooled, ``scene = "all"``) the
    cameras and the geometric mean of ``t_roof / t_p``, the fraction of the full
    roofline its configuration reaches (an infeasible one renders with the recommended
    configuration, as in the metrics)."""
    from bvhtune.evaluate.metrics import geometric_mean

    key = ["scene", "camera", "objective"]
    f = full[full["feasible"].astype(bool)].groupby(key)["value"].min().rename("roof")
    rec = recommended.drop_duplicates(key).set_index(key)["value"].rename("rec")
    p = predictions.join(f, on=key).join(rec, on=key)
    p = p[np.isfinite(p["roof"])]
    t_p = np.where(p["feasible"].astype(bool) & np.isfinite(p["value"]), p["value"], p["rec"])
    p = p.assign(fraction=p["roof"] / t_p)
    groups = [((s_, o, pr, k), g) for (s_, o, pr, k), g in
              p.groupby(["scene", "objective", "predictor", "k"])]
    groups += [(("all", o, pr, k), g) for (o, pr, k), g in
               p.groupby(["objective", "predictor", "k"])]
    return pd.DataFrame([{"scene": s_, "objective": o, "predictor": pr, "k": int(k),
                          "cameras": len(g),
                          "geomean_roofline_fraction": geometric_mean(g["fraction"])}
                         for (s_, o, pr, k), g in groups],
                        columns=["scene", "objective", "predictor", "k", "cameras",
                                 "geomean_roofline_fraction"])
