"""Sub-commands of the speed–accuracy studies: ``bvhtune tradeoff ...``.

* ``bvhtune tradeoff frontier --evaluation EVAL [--hybrid-run hybrid_run.csv] [--caps 10 20
  40 80] [--epsilons 0 0.1 0.25 0.5 1] --out DIR`` — study 1 (computes only):
  ``frontier.csv``, ``frontier_summary.csv``.
* ``bvhtune tradeoff hybrid-run --traces DIR --scene-path 'scenes/{scene}.yaml'
  --cameras-path 'results/{scene}/cameras.csv' [--cache DIR] [--objectives ...]
  [--scenes ...] [--epsilons ...] [--predictors nearest rbf] [--starts empty warm]
  [--runs N] [--seed S] [RBF options] --out DIR`` — study 2 (renders what the cache lacks;
  an exploration repeats the camera's baseline search, its seed read from the trace file):
  ``hybrid_run.csv``, ``hybrid_run_summary.csv``, ``hybrid_run.json``.
* ``bvhtune tradeoff model-size --traces DIR --splits EVAL/splits.csv [--features 25 50 100
  200] [--table-fractions 0.125 0.25 0.5 1] [RBF options] ... --out DIR`` — study 3
  (renders predictions nobody measured): ``model_size.csv``, ``model_size_predictions.csv``,
  ``model_size_summary.csv``, ``model_size.json``.
* ``bvhtune tradeoff repeats --traces DIR --scene-path ... --cameras-path ...
  [--scenes ...] [--cameras-per-scene 1] [--top-k 5] [--repeats 1 3 5] [--trials 3]
  --out DIR`` — study 4 (re-measures, bypassing the cache): ``repeats_raw.csv``,
  ``repeats_candidates.csv``, ``repeats_stability.csv``, ``repeats_retest.csv``,
  ``repeats_summary.csv``, ``repeats.json``.
* ``bvhtune tradeoff plot {frontier,hybrid-run,model-size,repeats} --table SUMMARY.csv
  [--scenes ...] --out FIG.png FIG.pdf`` — the figures, from the summary tables only.

The three studies that measure (hybrid-run, model-size, repeats) are timing jobs: with
``--drift F [--drift-repeats 3 --job NAME]`` each writes its drift table, the recommended
configuration of its first scene's first camera measured when it makes its first render
session and after its last measurement (:class:`bvhtune.tune.drift.DriftSessions`; issue
15).  A study that replays everything from the cache renders nothing: its table is empty.

See :mod:`bvhtune.evaluate.tradeoff` for the definitions.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

from bvhtune.cli.evaluate_commands import (_load_traces, _tables, _traces_text, _versions,
                                           scene_paths, traces_drift)
from bvhtune.cli.main import UserError
from bvhtune.contracts import artifact
from bvhtune.cli import arguments


def _file(name: str) -> str:
    """The file name (inside --out) of a study's artifact (bvhtune.contracts)."""
    return Path(artifact(name).path).name


#: what each study writes: artifact names of bvhtune.contracts, in the order written
FRONTIER_FILES = ("frontier", "frontier_summary")
HYBRID_FILES = ("hybrid_run", "hybrid_run_summary", "hybrid_run_meta")
MODEL_SIZE_FILES = ("model_size", "model_size_predictions", "model_size_summary",
                    "model_size_meta")
REPEATS_FILES = ("repeats_raw", "repeats_candidates", "repeats_stability", "repeats_retest",
                 "repeats_summary", "repeats_meta")


def _add_rendering(p: argparse.ArgumentParser, needed: bool) -> None:
    arguments.add_trace_arguments(p)
    p.add_argument("--scene-path", default="scenes/{scene}.yaml",
                   help="scene file of each scene, {scene} replaced by its name")
    p.add_argument("--cameras-path", default=None, required=needed,
                   help="camera table of each scene, {scene} replaced by its name")
    p.add_argument("--objectives", nargs="+", default=None,
                   help="objectives (default: every objective of the traces)")
    p.add_argument("--indicators", default=None,
                   help="indicator table of each scene (`bvhtune indicators`), {scene} replaced "
                        "by its name: the states are taken from it, as `bvhtune evaluate "
                        "--indicators` does (default: the states the traces recorded)")


def _add_cache(p: argparse.ArgumentParser, writer: str) -> None:
    p.add_argument("--cache", type=Path, default=None,
                   help="measurement cache directory (default: <traces>/cache when --traces is "
                        "one directory)")
    p.add_argument("--writer", default=writer,
                   help="name prefix of this run's cache segment (e.g. the workflow job)")


def register(subparsers) -> None:
    """Add ``bvhtune tradeoff`` and its sub-commands to the ``bvhtune`` parser."""
    from bvhtune.evaluate.tradeoff.frontier import DEFAULT_CAPS, DEFAULT_EPSILONS
    from bvhtune.evaluate.tradeoff.hybrid_run import STARTS
    from bvhtune.evaluate.tradeoff.model_size import DEFAULT_FEATURES, DEFAULT_TABLE_FRACTIONS
    from bvhtune.evaluate.tradeoff.repeats import DEFAULT_REPEATS
    from bvhtune.evaluate.protocol import PREDICTORS

    top = subparsers.add_parser(
        "tradeoff", help="the speed-accuracy studies: frontier, hybrid run, model size, repeats",
        description="Measure the whole speed-accuracy trade around the paper's single points "
                    "(see bvhtune.evaluate.tradeoff).")
    sub = top.add_subparsers(dest="study", required=True)

    f = sub.add_parser("frontier", help="study 1: overhead beyond the roofline against the "
                                        "roofline fraction reached, every strategy")
    f.add_argument("--evaluation", required=True, nargs="+", type=Path, metavar="TABLE",
                   help="searches.csv, recommended.csv and predictions.csv of `bvhtune "
                        "evaluate`, or its output directory")
    f.add_argument("--hybrid-run", type=Path, default=None,
                   help="hybrid_run.csv of `bvhtune tradeoff hybrid-run` (the real run)")
    f.add_argument("--caps", nargs="+", type=arguments.positive_int, default=list(DEFAULT_CAPS),
                   help="iterations after which the search is stopped (those above the "
                        "searches' N are dropped, N is always included)")
    f.add_argument("--epsilons", nargs="+", type=arguments.probability, default=list(DEFAULT_EPSILONS),
                   help="ε values of the extrapolated hybrid tuner")
    f.add_argument("--reduced", nargs="+", type=Path, default=None, metavar="TABLE",
                   help="the sensitivity study's reduced_traces.csv and reduced_recommended.csv "
                        "and its scenes' rbf_predictions.csv (issue 18): reduced searches and "
                        "the RBF on the reduced action spaces as points of the frontier")
    f.add_argument("--out", required=True, type=Path, help="output directory")
    f.set_defaults(func=run_frontier)

    h = sub.add_parser("hybrid-run", help="study 2: the ε-greedy hybrid tuner run along each "
                                          "scene's camera path")
    _add_rendering(h, needed=True)
    _add_cache(h, "tradeoff-hybrid")
    h.add_argument("--scenes", nargs="+", default=None,
                   help="scenes whose paths are run (default: all in the traces)")
    h.add_argument("--epsilons", nargs="+", type=arguments.probability, default=list(DEFAULT_EPSILONS),
                   help="ε values (0 is always run: it is the extrapolation's prediction mode)")
    h.add_argument("--predictors", nargs="+", choices=PREDICTORS, default=list(PREDICTORS),
                   help="the model exploitation asks")
    h.add_argument("--starts", nargs="+", choices=STARTS, default=list(STARTS),
                   help="empty models, or warm-started from the other scenes' baselines")
    h.add_argument("--runs", type=arguments.positive_int, default=1, help="independent runs per ε")
    h.add_argument("--seed", type=arguments.non_negative_int, default=0,
                   help="seed of the runs (their choices between the modes, the RBF models; "
                        "an exploration searches with the camera's baseline seed, from its "
                        "trace file)")
    arguments.add_rbf_arguments(h)
    h.add_argument("--out", required=True, type=Path, help="output directory")
    arguments.add_drift_arguments(h, "tradeoff_hybrid_run")
    h.set_defaults(func=run_hybrid)

    m = sub.add_parser("model-size", help="study 3: RBF feature counts and table sizes against "
                                          "quality, memory and query time")
    _add_rendering(m, needed=False)
    _add_cache(m, "tradeoff-model-size")
    m.add_argument("--splits", required=True, type=Path,
                   help="splits.csv of `bvhtune evaluate` (the same splits)")
    m.add_argument("--features", nargs="+", type=arguments.positive_int, default=list(DEFAULT_FEATURES),
                   help="RBF feature counts")
    m.add_argument("--table-fractions", nargs="+", type=arguments.fraction,
                   default=list(DEFAULT_TABLE_FRACTIONS),
                   help="fractions of each split's training cameras kept (per scene)")
    m.add_argument("--seed", type=arguments.non_negative_int, default=0, help="seed of the table subsampling")
    arguments.add_ridge_argument(m)
    arguments.add_rbf_arguments(m)
    m.add_argument("--out", required=True, type=Path, help="output directory")
    arguments.add_drift_arguments(m, "tradeoff_model_size")
    m.set_defaults(func=run_model_size_command)

    r = sub.add_parser("repeats", help="study 4: repeats per measurement against ranking "
                                       "stability and cost")
    _add_rendering(r, needed=True)
    r.add_argument("--scenes", nargs="+", default=None,
                   help="scenes re-measured (default: all in the traces)")
    r.add_argument("--cameras-per-scene", type=arguments.positive_int, default=1,
                   help="cameras per scene, evenly spaced along the path")
    r.add_argument("--top-k", type=arguments.positive_int, default=5,
                   help="configurations re-measured per search (its best k)")
    r.add_argument("--repeats", nargs="+", type=arguments.positive_int, default=list(DEFAULT_REPEATS),
                   help="repeats per measurement compared")
    r.add_argument("--trials", type=arguments.positive_int, default=3,
                   help="independent re-measurements of every configuration")
    r.add_argument("--seed", type=arguments.non_negative_int, default=0,
                   help="seed of the measuring order")
    r.add_argument("--out", required=True, type=Path, help="output directory")
    arguments.add_drift_arguments(r, "tradeoff_repeats")
    r.set_defaults(func=run_repeats)

    p = sub.add_parser("plot", help="draw a study's figure from its summary table")
    p.add_argument("figure", choices=("frontier", "hybrid-run", "model-size", "repeats"))
    p.add_argument("--table", required=True, type=Path,
                   help="the study's summary table (frontier_summary.csv, "
                        "hybrid_run_summary.csv, model_size_summary.csv, repeats_summary.csv)")
    p.add_argument("--scenes", nargs="+", default=None,
                   help="scenes in drawing order (frontier and hybrid-run)")
    p.add_argument("--out", required=True, nargs="+", type=Path,
                   help="figure file(s); the suffix chooses the format (png, pdf, svg)")
    p.set_defaults(func=run_plot)


# -- helpers --------------------------------------------------------------------------------
def _environment() -> dict:
    """Machine and versions, and the load when the study ran (timings depend on it)."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {**_versions(), "machine": platform.machine(), "processor": platform.processor(),
            "cpu_count": os.cpu_count(), "load_average": list(load) if load else None}


def _load(args):
    """(traces, recommended, settings per scene) of --traces."""
    from bvhtune.evaluate.measure import trace_settings

    traces, recommended, paths = _load_traces(args.traces)
    if getattr(args, "indicators", None) is not None:
        from bvhtune.cli.evaluate_commands import _restate

        scenes = sorted(set(traces["scene"].astype(str)))
        traces, _ = _restate(traces, scene_paths(args.indicators, scenes), None)
    return traces, recommended, trace_settings(paths)


def _write_drift(args, drift) -> None:
    if drift is not None:
        drift.write(args.drift)


def _cached_measure(args, settings, drift=None):
    from bvhtune.evaluate.measure import CachedRenderMeasure

    scenes = sorted(settings)
    return CachedRenderMeasure(scene_paths(args.scene_path, scenes),
                               scene_paths(args.cameras_path, scenes), settings,
                               arguments.default_cache(args),
                               writer=args.writer, session_factory=drift)


def _write_json(path: Path, document: dict) -> None:
    from bvhtune.tune.store import write_json_atomic

    write_json_atomic(path, document)


def _write_tables(out: Path, names, tables) -> None:
    """Write a study's tables (artifacts ``names``, checked by bvhtune.contracts) into
    ``out`` and print the last one's path."""
    from bvhtune.contracts import write_table

    for name, table in zip(names, tables):
        write_table(table, out / _file(name), name)
    print(out / _file(names[len(tables) - 1]))


def _say(message: str) -> None:
    print(message, file=sys.stderr)


# -- the studies ----------------------------------------------------------------------------
def run_frontier(args) -> int:
    from bvhtune.contracts import read_table
    from bvhtune.evaluate.tradeoff.frontier import frontier_rows, summarise_frontier

    for path in args.evaluation:
        if not path.exists():
            raise UserError(f"--evaluation {path}: no such file or directory")
    tables = _tables(args.evaluation, ("searches", "evaluation_recommended", "predictions"),
                     "--evaluation")
    hybrid = (read_table(args.hybrid_run, "hybrid_run") if args.hybrid_run is not None
              else None)
    reduced, predictions = _reduced_tables(args.reduced or ())
    frontier = frontier_rows(tables["searches"], tables["evaluation_recommended"],
                             tables["predictions"], hybrid, caps=args.caps,
                             epsilons=args.epsilons, reduced=reduced,
                             reduced_predictions=predictions)
    _write_tables(args.out, FRONTIER_FILES, (frontier, summarise_frontier(frontier)))
    return 0


def _reduced_tables(paths):
    """(reduced traces, reduced recommended) or None, and the RBF predictions or None, of
    --reduced, told apart by their file names."""
    import pandas as pd

    from bvhtune.contracts import read_table

    names = {"reduced_traces": "reduced_traces", "reduced_recommended": "reduced_recommended",
             "rbf_predictions": "reduced_rbf"}
    found: dict[str, list] = {name: [] for name in names}
    for path in paths:
        if path.stem not in names:
            raise UserError(f"--reduced {path}: expected {', '.join(f'{n}.csv' for n in names)}")
        found[path.stem].append(read_table(path, names[path.stem]))
    if bool(found["reduced_traces"]) != bool(found["reduced_recommended"]):
        raise UserError("--reduced needs both reduced_traces.csv and reduced_recommended.csv")
    reduced = (None if not found["reduced_traces"] else
               (pd.concat(found["reduced_traces"], ignore_index=True),
                pd.concat(found["reduced_recommended"], ignore_index=True)))
    predictions = (pd.concat(found["rbf_predictions"], ignore_index=True)
                   if found["rbf_predictions"] else None)
    return reduced, predictions


def run_hybrid(args) -> int:
    from bvhtune.evaluate.tradeoff.hybrid_run import run_hybrid_paths, summarise_hybrid_run
    from bvhtune.tune.baseline import trace_search_seeds
    from bvhtune.tune.store import iter_trace_files

    rbf_params = arguments.rbf_params(args)
    traces, recommended, settings = _load(args)
    # explorations repeat the cameras' baseline searches (common random numbers)
    search_seeds = trace_search_seeds(iter_trace_files(args.traces))
    drift = traces_drift(args, settings, traces)
    measure = _cached_measure(args, settings, drift)
    environment_before = _environment()
    try:
        result = run_hybrid_paths(traces, recommended, measure, objectives=args.objectives,
                                  scenes=args.scenes, epsilons=args.epsilons,
                                  predictors=args.predictors, starts=args.starts,
                                  runs=args.runs, seed=args.seed, rbf_params=rbf_params,
                                  search_seeds=search_seeds, progress=_say)
    finally:
        measure.close()
    _write_drift(args, drift)
    _write_json(args.out / _file(HYBRID_FILES[2]), {
        "traces": _traces_text(args.traces), "scenes": args.scenes, "objectives": args.objectives,
        "epsilons": sorted(set(args.epsilons) | {0.0}), "predictors": args.predictors,
        "starts": args.starts, "runs": args.runs, "seed": args.seed, "rbf": rbf_params,
        "steps": result.n_steps, "measurements": result.n_measurements,
        "rendered": measure.n_rendered, "from_cache": measure.n_cached,
        "settings": {s: settings[s].to_dict() for s in sorted(settings)},
        "environment_before": environment_before, "environment_after": _environment(),
    })
    _write_tables(args.out, HYBRID_FILES, (result.table, summarise_hybrid_run(result.table)))
    return 0


def run_model_size_command(args) -> int:
    from bvhtune.contracts import read_table
    from bvhtune.evaluate.tradeoff.model_size import run_model_size, summarise_model_size

    rbf_params, ridge_alpha = arguments.rbf_params(args), arguments.ridge_alpha(args)
    traces, recommended, settings = _load(args)
    splits = read_table(args.splits, "splits")
    drift = traces_drift(args, settings, traces)
    measure = _cached_measure(args, settings, drift)
    environment_before = _environment()
    try:
        result = run_model_size(traces, recommended, splits, measure,
                                objectives=args.objectives, rbf_features=args.features,
                                table_fractions=args.table_fractions,
                                rbf_params=rbf_params, ridge_alpha=ridge_alpha,
                                seed=args.seed, progress=_say)
    finally:
        measure.close()
    _write_drift(args, drift)
    _write_json(args.out / _file(MODEL_SIZE_FILES[3]), {
        "traces": _traces_text(args.traces), "splits": str(args.splits), "features": args.features,
        "table_fractions": args.table_fractions, "seed": args.seed, "rbf": rbf_params,
        "ridge_alpha": ridge_alpha, "reused_from_traces": result.n_reused,
        "measured": result.n_measured, "rendered": measure.n_rendered,
        "from_cache": measure.n_cached,
        "settings": {s: settings[s].to_dict() for s in sorted(settings)},
        "environment_before": environment_before, "environment_after": _environment(),
    })
    _write_tables(args.out, MODEL_SIZE_FILES, (
        result.models, result.metrics, summarise_model_size(result.models, result.metrics)))
    return 0


class _SessionMeasure:
    """measure(scene, camera, config, repeats) with one RenderSession per scene, created on
    first use with the traces' settings (its constructor warms the JIT up, untimed), by
    ``session_factory(scene, settings)`` when given (the drift's)."""

    def __init__(self, scene_paths, camera_paths, settings, session_factory=None):
        self.scene_paths, self.camera_paths, self.settings = scene_paths, camera_paths, settings
        self.session_factory = session_factory
        self._sessions = {}

    def __call__(self, scene_name, camera, config, repeats):
        if scene_name not in self._sessions:
            from bvhtune.scene import load_scene, read_cameras

            for what, paths in (("scene file", self.scene_paths),
                                ("camera table", self.camera_paths)):
                if scene_name not in paths:
                    raise UserError(f"scene {scene_name!r} must be re-measured, but no {what} "
                                    f"was given for it")
            s = self.settings[scene_name]
            scene = load_scene(self.scene_paths[scene_name], detail=s.detail)
            if scene.name != scene_name:
                raise UserError(f"{self.scene_paths[scene_name]} holds scene {scene.name!r}, "
                                f"but the traces are of scene {scene_name!r}")
            session = (s.session(scene) if self.session_factory is None
                       else self.session_factory(scene, s))
            self._sessions[scene_name] = (session, read_cameras(self.camera_paths[scene_name]))
        session, cameras = self._sessions[scene_name]
        if not 0 <= int(camera) < len(cameras):
            raise UserError(f"camera {camera} of scene {scene_name!r} is not in "
                            f"{self.camera_paths[scene_name]} (it has {len(cameras)} cameras)")
        return session.measure(config, cameras[int(camera)],
                               frame=self.settings[scene_name].frame, repeats=repeats)


def run_repeats(args) -> int:
    from bvhtune.evaluate.tradeoff.repeats import (
        measure_repeats,
        repeat_stability,
        summarise_repeats,
    )

    traces, _, settings = _load(args)
    scenes = sorted(settings)
    drift = traces_drift(args, settings, traces)
    measure = _SessionMeasure(scene_paths(args.scene_path, scenes),
                              scene_paths(args.cameras_path, scenes), settings, drift)
    environment_before = _environment()
    raw, candidates = measure_repeats(traces, measure, scenes=args.scenes,
                                      cameras_per_scene=args.cameras_per_scene,
                                      objectives=args.objectives, top_k=args.top_k,
                                      repeats=args.repeats, trials=args.trials,
                                      seed=args.seed, progress=_say)
    _write_drift(args, drift)
    environment_after = _environment()
    stability, retest = repeat_stability(raw, candidates, args.repeats)
    _write_json(args.out / _file(REPEATS_FILES[5]), {
        "traces": _traces_text(args.traces), "scenes": args.scenes,
        "cameras_per_scene": args.cameras_per_scene, "top_k": args.top_k,
        "repeats": args.repeats, "trials": args.trials, "seed": args.seed,
        "measurements": int(raw.groupby(["scene", "camera", "trial", "config_key"]).ngroups),
        "search_repeats": {s: settings[s].repeats for s in scenes},
        "settings": {s: settings[s].to_dict() for s in scenes},
        "environment_before": environment_before, "environment_after": environment_after,
    })
    _write_tables(args.out, REPEATS_FILES, (raw, candidates, stability, retest,
                                            summarise_repeats(stability, retest)))
    return 0


#: the summary table each figure draws (artifacts of bvhtune.contracts)
_PLOT_TABLES = {"frontier": "frontier_summary", "hybrid-run": "hybrid_run_summary",
                "model-size": "model_size_summary", "repeats": "repeats_summary"}


def run_plot(args) -> int:
    from bvhtune.plots import tradeoffs
    from bvhtune.contracts import read_table
    from bvhtune.plots.style import save_figure

    table = read_table(args.table, _PLOT_TABLES[args.figure])
    if args.figure == "frontier":
        fig = tradeoffs.draw_frontier(table, args.scenes)
    elif args.figure == "hybrid-run":
        fig = tradeoffs.draw_hybrid_run(table, args.scenes)
    elif args.figure == "model-size":
        fig = tradeoffs.draw_model_size(table)
    else:
        fig = tradeoffs.draw_repeats(table)
    for path in save_figure(fig, args.out):
        print(path)
    return 0
