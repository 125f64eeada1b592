"""Sub-commands of the sensitivity study (issue 18, docs/sensitivity.md): which parameters matter.

* ``bvhtune sensitivity morris --scene S.yaml --cameras cams.csv --samples F --analysis F
  [--trajectories 6 --levels 4 --seed 0 --position start ... --objective O ...]``: Morris
  elementary effects measured at the start, middle and end cameras (a timing job;
  :func:`bvhtune.tune.sensitivity.run_morris`).  ``--drift F [--drift-repeats 3 --job
  NAME]``: the job's drift table (its first camera's recommended configuration measured
  at its start and end, :class:`bvhtune.tune.drift.DriftSessions`; issue 15).
* ``bvhtune sensitivity sobol --traces traces.csv --morris samples.csv --cameras cams.csv
  --scene NAME --indices F --pairs F --top-sets F --surrogates F --ranking F
  [--hold-out K ...]``: Sobol indices on a random-forest surrogate of every measured sample
  of the scene, and the ranking of the reduced searches from the samples of every camera
  but the held-out ones (:mod:`bvhtune.evaluate.sensitivity`).
* ``bvhtune sensitivity reduced --scene S.yaml --cameras cams.csv --ranking ranking.csv
  --k 2 --k 4 --camera K ... --out DIR``: Nelder–Mead over each objective's top-k
  parameters, the others at the recommended values (a timing job;
  :func:`bvhtune.tune.reduced.run_reduced`); ``--drift F`` as for ``morris``.
* ``bvhtune sensitivity reduced-metrics --reduced TRACE... --traces traces.csv
  --recommended recommended.csv [--full-k] --reduced-traces F --reduced-recommended F
  --metrics F --summary F``: the reduced searches against the full ones.
* ``bvhtune sensitivity plot heatmap|path|pairs --table FILE... --objective O --out ...``.

Every table is read and written through :mod:`bvhtune.contracts`, so a missing column is
reported naming the file; errors exit non-zero (``bvhtune.cli.main``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bvhtune.cli import arguments
from bvhtune.cli.main import UserError
from bvhtune.tune.objectives import OBJECTIVES

#: the positions along the path Morris and Sobol are computed at
POSITIONS = ("start", "middle", "end")
#: the surrogate's targets (bvhtune.evaluate.sensitivity.TARGETS; a test keeps them equal)
TARGETS = ("log", "value", "gain")


def _default(value, module: str, name: str):
    """``value``, or the library's default ``name`` of ``bvhtune.<module>``."""
    import importlib

    return getattr(importlib.import_module(f"bvhtune.{module}"), name) if value is None \
        else value


def register(subparsers) -> None:
    """Add ``bvhtune sensitivity ...`` to the ``bvhtune`` parser.  The library's defaults
    (SALib and scikit-learn behind them) are looked up when a command runs, not here:
    building the parser must stay fast for every other command."""
    top = subparsers.add_parser(
        "sensitivity", help="which parameters matter: Morris, Sobol, reduced searches (issue 18)")
    sub = top.add_subparsers(dest="sensitivity_command", required=True)

    p = sub.add_parser("morris", help="Morris elementary effects, measured (timing job)")
    _scene_options(p)
    p.add_argument("--position", action="append", choices=POSITIONS,
                   help="cameras along the path; repeatable (default start, middle, end)")
    p.add_argument("--trajectories", type=arguments.positive_int, default=None,
                   help="Morris trajectories (default tune.sensitivity.DEFAULT_TRAJECTORIES)")
    p.add_argument("--levels", type=arguments.positive_int, default=None,
                   help="Morris grid levels, even (default tune.sensitivity.DEFAULT_LEVELS)")
    p.add_argument("--seed", type=arguments.non_negative_int, default=0,
                   help="seed of the Morris design (default 0)")
    _objective_option(p)
    _measurement_options(p)
    p.add_argument("--cache", type=Path, default=None,
                   help="measurement cache directory (shared with the baselines)")
    p.add_argument("--writer", default="sensitivity", help="name of this run's cache segment")
    arguments.add_drift_arguments(p)
    p.add_argument("--samples", required=True, type=Path, help="the Morris samples table to write")
    p.add_argument("--analysis", required=True, type=Path, help="the Morris analysis table to write")
    p.set_defaults(func=run_morris)

    p = sub.add_parser("sobol", help="Sobol indices on a random-forest surrogate")
    p.add_argument("--traces", required=True, type=Path, help="the trace table (traces.csv)")
    p.add_argument("--morris", type=Path, default=None,
                   help="the scene's Morris samples (morris_samples.csv), added to the samples")
    p.add_argument("--cameras", required=True, type=Path,
                   help="the scene's camera table (the path's length gives the positions)")
    p.add_argument("--scene", required=True, help="the scene's name in the tables")
    _objective_option(p)
    p.add_argument("--position", action="append", choices=POSITIONS,
                   help="named cameras besides the whole path; repeatable (default all)")
    p.add_argument("--base-samples", type=arguments.positive_int, default=None,
                   help="Saltelli base sample N, a power of two (default "
                        "evaluate.sensitivity.DEFAULT_BASE_SAMPLES)")
    p.add_argument("--trees", type=arguments.positive_int, default=100,
                   help="trees of the random forest (default 100)")
    p.add_argument("--folds", type=arguments.positive_int, default=5,
                   help="folds of the held-out R² (default 5)")
    p.add_argument("--r2-threshold", type=float, default=None,
                   help="below it indices are marked unreliable (default "
                        "evaluate.sensitivity.DEFAULT_R2_THRESHOLD)")
    p.add_argument("--share", type=arguments.fraction, default=None,
                   help="share of the total-order variance that matters (default "
                        "evaluate.sensitivity.DEFAULT_SHARE)")
    p.add_argument("--target", choices=TARGETS, default="log",
                   help="what the surrogate learns (default log)")
    p.add_argument("--seed", type=arguments.non_negative_int, default=0,
                   help="seed of the forest, the folds and the design (default 0)")
    p.add_argument("--rank-objective", action="append", choices=sorted(OBJECTIVES),
                   help="objectives ranked for the reduced searches; repeatable (default none)")
    p.add_argument("--rank-target", choices=TARGETS, default="log",
                   help="the ranking surrogate's target (default log)")
    p.add_argument("--hold-out", type=arguments.non_negative_int, action="append", default=[],
                   metavar="K", help="camera left out of the ranking (the reduced searches' "
                                     "cameras); repeatable")
    for name in ("indices", "pairs", "top-sets", "surrogates", "ranking"):
        p.add_argument(f"--{name}", required=name != "ranking", type=Path,
                       help=f"the {name.replace('-', ' ')} table to write")
    p.set_defaults(func=run_sobol)

    p = sub.add_parser("reduced", help="Nelder-Mead over the top-k parameters (timing job)")
    _scene_options(p)
    p.add_argument("--ranking", required=True, type=Path, help="the scene's ranking.csv")
    p.add_argument("--k", type=arguments.positive_int, action="append", required=True,
                   help="searched parameters (the top k of the ranking); repeatable")
    p.add_argument("--camera", type=arguments.non_negative_int, action="append", required=True,
                   metavar="K", help="camera searched; repeatable")
    _objective_option(p)
    p.add_argument("--iterations", type=arguments.positive_int, default=80,
                   help="search iterations (default 80)")
    p.add_argument("--seed", type=arguments.non_negative_int, default=0,
                   help="seed of the Latin hypercube, per camera as the baselines (default 0)")
    _measurement_options(p)
    p.add_argument("--remeasure-repeats", action="store_true",
                   help="render a new frame whenever a search repeats a configuration")
    p.add_argument("--cache", type=Path, default=None, help="measurement cache directory")
    p.add_argument("--writer", default="reduced", help="name of this run's cache segment")
    arguments.add_drift_arguments(p)
    p.add_argument("--out", required=True, type=Path,
                   help="results directory (traces at OUT/reduced/<scene>/<objective>/k<KK>/)")
    p.add_argument("--traces", type=Path, default=None,
                   help="the trace table (traces.csv): with --rbf-predictions, the RBF "
                        "model's training samples (every camera but the searched ones)")
    p.add_argument("--rbf-predictions", type=Path, default=None,
                   help="also train the RBF model on each reduced action space (and on all "
                        "eleven parameters), query it at the searched cameras, measure its "
                        "configurations and write them here")
    p.add_argument("--rbf-seed", type=arguments.non_negative_int, default=0,
                   help="random_state of the RBF models (default 0)")
    arguments.add_rbf_arguments(p)
    p.set_defaults(func=run_reduced_searches)

    p = sub.add_parser("reduced-metrics", help="the reduced searches against the full ones")
    p.add_argument("--reduced", nargs="*", default=[], type=Path, metavar="TRACE",
                   help="reduced trace files")
    p.add_argument("--traces", required=True, type=Path, help="the full searches (traces.csv)")
    p.add_argument("--recommended", required=True, type=Path, help="recommended.csv")
    p.add_argument("--full-k", action="store_true",
                   help="add k = 11: the full search of the same cameras (identical to a "
                        "reduced search over every parameter under the same seed)")
    p.add_argument("--target", type=arguments.fraction, default=0.95,
                   help="share of the full search's best to reach (default 0.95)")
    for name in ("reduced-traces", "reduced-recommended", "metrics", "summary"):
        p.add_argument(f"--{name}", required=True, type=Path,
                       help=f"the {name.replace('-', ' ')} table to write")
    p.add_argument("--rbf-predictions", nargs="+", type=Path, default=None,
                   help="the scenes' rbf_predictions.csv (`sensitivity reduced`)")
    p.add_argument("--rbf-summary", type=Path, default=None,
                   help="their summary against the full roofline, to write")
    p.set_defaults(func=run_reduced_metrics)

    p = sub.add_parser("plot", help="the study's figures")
    p.add_argument("figure", choices=("heatmap", "path", "pairs"),
                   help="heatmap: Morris μ*/σ, parameters × scenes; path: Sobol ST ranks "
                        "along the path; pairs: the most interacting pairs (S2)")
    p.add_argument("--table", required=True, nargs="+", type=Path,
                   help="the per-scene tables (heatmap: morris_analysis.csv, path: "
                        "sobol_indices.csv, pairs: sobol_pairs.csv)")
    p.add_argument("--objective", required=True, choices=sorted(OBJECTIVES))
    p.add_argument("--scenes", nargs="+", default=None, help="scenes in drawing order")
    p.add_argument("--out", required=True, nargs="+", type=Path,
                   help="figure file(s); the suffix chooses the format")
    p.set_defaults(func=run_plot)


def _scene_options(p) -> None:
    p.add_argument("--scene", required=True, type=Path, help="scene file (YAML)")
    p.add_argument("--cameras", required=True, type=Path, help="camera table (CSV)")


def _objective_option(p) -> None:
    p.add_argument("--objective", action="append", choices=sorted(OBJECTIVES),
                   help="objective; repeatable (default all three: render_time, total_time "
                        "and the deterministic twin render_cost)")


def _measurement_options(p) -> None:
    group = p.add_argument_group("measurement settings (part of the cache key)")
    arguments.add_measurement_arguments(group)
    group.add_argument("--detail", type=arguments.detail, default=None,
                       help="scene level of detail: a positive number or 'paper'")


def _objectives(args) -> list[str]:
    return list(dict.fromkeys(args.objective or OBJECTIVES))


def _settings(args):
    """The measurement settings of the options, as `bvhtune tune` makes them (so that the
    study replays the baselines' cached measurements)."""
    from bvhtune.cli.limits import check_detail, check_image
    from bvhtune.scene.detail import resolve_detail
    from bvhtune.tune.store import MeasurementSettings

    check_image(args.width, args.height)
    try:
        detail = resolve_detail(args.scene, args.detail)
    except (OSError, ValueError) as exc:
        raise UserError(f"--detail: {exc}") from None
    check_detail(args.scene, detail)
    return MeasurementSettings(width=args.width, height=args.height,
                               max_bounces=args.max_bounces, render_seed=args.render_seed,
                               frame=0, repeats=args.repeats, threads=args.threads,
                               detail=detail)


def _path_length(cameras: Path) -> int:
    from bvhtune.scene.cameras import read_cameras

    return len(read_cameras(cameras))


def run_morris(args: argparse.Namespace) -> int:
    from bvhtune.contracts import write_table
    from bvhtune.tune.sensitivity import path_cameras
    from bvhtune.tune.sensitivity import run_morris as morris

    settings = _settings(args)
    where = path_cameras(_path_length(args.cameras), args.position or POSITIONS)
    selected = sorted(set(where.values()))
    drift = arguments.drift_sessions(args, _objectives(args), selected[0])
    samples, analysis = morris(args.scene, args.cameras,
                               cameras=selected,
                               trajectories=_default(args.trajectories, "tune.sensitivity",
                                                     "DEFAULT_TRAJECTORIES"),
                               levels=_default(args.levels, "tune.sensitivity",
                                               "DEFAULT_LEVELS"),
                               seed=args.seed, objectives=_objectives(args), settings=settings,
                               cache_dir=args.cache, writer=args.writer,
                               session_factory=drift)
    if drift is not None:
        drift.write(args.drift)
    write_table(samples, args.samples, "morris_samples")
    write_table(analysis, args.analysis, "morris_analysis")
    measured = int(samples.drop_duplicates(["camera", "trajectory", "point"])["measured"].sum())
    print(f"Morris: {len(analysis)} indices from {len(samples)} sample rows "
          f"({measured} measured now) at cameras {sorted(set(where.values()))}")
    return 0


#: the columns of a sample the surrogate reads (the trace and Morris tables both have them)
_SAMPLE_COLUMNS = ("scene", "camera", "feasible", "build_s", "render_s", "node_visits",
                   "triangle_tests", "rays")


def _scene_samples(args):
    import pandas as pd

    from bvhtune.bvh.config import PARAMETER_NAMES
    from bvhtune.contracts import read_table

    wanted = [*_SAMPLE_COLUMNS[:2], *PARAMETER_NAMES, *_SAMPLE_COLUMNS[2:]]
    traces = read_table(args.traces, "traces")
    parts = [traces.loc[traces["scene"] == args.scene, wanted]]
    if args.morris is not None:
        morris = read_table(args.morris, "morris_samples")
        parts.append(morris.loc[morris["scene"] == args.scene, wanted])
    samples = pd.concat(parts, ignore_index=True)
    if samples.empty:
        raise UserError(f"{args.traces}: no samples of scene {args.scene!r}")
    return samples


def run_sobol(args: argparse.Namespace) -> int:
    import pandas as pd

    from bvhtune.contracts import write_table
    from bvhtune.evaluate.sensitivity import rank_parameters, scene_sensitivity
    from bvhtune.tune.sensitivity import path_cameras

    samples = _scene_samples(args)
    n = _path_length(args.cameras)
    module = "evaluate.sensitivity"
    options = dict(base_samples=_default(args.base_samples, module, "DEFAULT_BASE_SAMPLES"),
                   seed=args.seed,
                   r2_threshold=_default(args.r2_threshold, module, "DEFAULT_R2_THRESHOLD"),
                   share=_default(args.share, module, "DEFAULT_SHARE"),
                   n_estimators=args.trees, folds=args.folds)
    result = scene_sensitivity(samples, objectives=_objectives(args),
                               positions=path_cameras(n, args.position or POSITIONS),
                               target=args.target, **options)
    write_table(result.indices, args.indices, "sobol_indices")
    write_table(result.pairs, args.pairs, "sobol_pairs")
    write_table(result.top_sets, args.top_sets, "top_sets")
    write_table(result.surrogates, args.surrogates, "surrogates")
    if args.rank_objective:
        if args.ranking is None:
            raise UserError("--rank-objective needs --ranking (the table to write)")
        outside = [k for k in args.hold_out if not 0 <= k < n]
        if outside:
            raise UserError(f"--hold-out {outside}: {args.cameras} has cameras 0..{n - 1}")
        # the reduced searches' own cameras stay out of their ranking: no leak
        train = samples[~samples["camera"].isin(args.hold_out)]
        # the ranking reads the path's ST only: no S2 (half the design, no pair bootstraps)
        ranked = scene_sensitivity(train, objectives=list(dict.fromkeys(args.rank_objective)),
                                   positions={}, target=args.rank_target, second_order=False,
                                   **options)
        rows = []
        for objective in dict.fromkeys(args.rank_objective):
            st = ranked.indices[(ranked.indices["objective"] == objective)
                                & (ranked.indices["position"] == "path")].set_index("parameter")
            for rank, name in enumerate(rank_parameters(ranked.indices, args.scene, objective)):
                rows.append({"scene": args.scene, "objective": objective, "rank": rank + 1,
                             "parameter": name, "ST": float(st.loc[name, "ST"]),
                             "r2": float(st.loc[name, "r2"]),
                             "reliable": bool(st.loc[name, "reliable"]),
                             "held_out": ",".join(map(str, sorted(set(args.hold_out)))),
                             "target": args.rank_target})
        write_table(pd.DataFrame(rows), args.ranking, "ranking")
    for r in result.surrogates.itertuples(index=False):
        print(f"{r.scene} {r.objective}: surrogate R² {r.r2:.3f} on {r.n_samples} samples"
              f"{'' if r.reliable else ' (unreliable)'}")
    return 0


def _read_ranking(path: Path, scene: str, objectives: list[str]) -> dict[str, list[str]]:
    from bvhtune.bvh.config import PARAMETER_NAMES
    from bvhtune.contracts import read_table

    table = read_table(path, "ranking")
    ranking = {}
    for objective in objectives:
        g = table[(table["scene"] == scene) & (table["objective"] == objective)]
        names = list(g.sort_values("rank")["parameter"])
        if sorted(names) != sorted(PARAMETER_NAMES):
            raise UserError(f"{path}: field 'parameter' of scene {scene!r}, objective "
                            f"{objective!r} must rank the 11 Table 1 parameters once each, "
                            f"found {names}")
        ranking[objective] = names
    return ranking


def run_reduced_searches(args: argparse.Namespace) -> int:
    from bvhtune.scene import load_scene
    from bvhtune.tune.reduced import run_reduced

    settings = _settings(args)
    objectives = list(dict.fromkeys(args.objective or ("render_time", "total_time")))
    name = load_scene(args.scene, detail=settings.detail).name
    ranking = _read_ranking(args.ranking, name, objectives)
    if args.rbf_predictions is not None and args.traces is None:
        raise UserError("--rbf-predictions needs --traces (the RBF model's training samples)")
    # the RBF options checked before the searches, not after them
    rbf_params = arguments.rbf_params(args) if args.rbf_predictions is not None else None
    sessions = arguments.drift_sessions(args, objectives, args.camera[0]) or _OneSession()
    written = run_reduced(args.scene, args.cameras, args.out, ranking, cameras=args.camera,
                          iterations=args.iterations, seed=args.seed, settings=settings,
                          cache_dir=args.cache, writer=args.writer,
                          remeasure_repeats=args.remeasure_repeats,
                          ks=sorted(set(args.k)), session_factory=sessions)
    for path in written:
        print(path)
    if args.rbf_predictions is not None:
        _reduced_rbf(args, name, ranking, settings, sessions, rbf_params)
    if args.drift is not None:
        sessions.write(args.drift)
    return 0


class _OneSession:
    """A session factory that makes one render session (its JIT warm-up once) and hands
    it to the reduced searches and to the RBF predictions alike."""

    def __init__(self):
        self.session = None

    def __call__(self, scene, settings):
        from bvhtune.tune.baseline import _make_session

        if self.session is None:
            self.session = _make_session(None, scene, settings)
        return self.session


def _reduced_rbf(args, name, ranking, settings, sessions, rbf_params) -> None:
    from bvhtune.bvh.config import PARAMETER_NAMES
    from bvhtune.contracts import read_table, write_table
    from bvhtune.evaluate.sensitivity import reduced_rbf_predictions
    from bvhtune.tune.reduced import CameraMeasure

    traces = read_table(args.traces, "traces")
    traces = traces[traces["scene"] == name]
    if traces.empty:
        raise UserError(f"{args.traces}: no trace rows of scene {name!r}")
    ks = sorted({*args.k, len(PARAMETER_NAMES)})  # 11: the unmasked model beside them
    with CameraMeasure(args.scene, args.cameras, settings=settings, cache_dir=args.cache,
                       writer=f"{args.writer}-rbf", session_factory=sessions) as measure:
        table = reduced_rbf_predictions(traces, ranking, ks, args.camera, measure,
                                        rbf_params=rbf_params, seed=args.rbf_seed)
    write_table(table, args.rbf_predictions, "reduced_rbf")
    print(f"RBF on the reduced action spaces: {len(table)} predictions -> "
          f"{args.rbf_predictions}")


def run_reduced_metrics(args: argparse.Namespace) -> int:
    import pandas as pd

    from bvhtune.bvh.config import PARAMETER_NAMES
    from bvhtune.contracts import read_table, write_table
    from bvhtune.tune.reduced import reduced_metrics, reduced_table, summarise_reduced

    full = read_table(args.traces, "traces")
    full_rec = read_table(args.recommended, "recommended_traces")
    if not args.reduced:
        raise UserError("--reduced: no reduced trace files given")
    reduced, reduced_rec = reduced_table(args.reduced)
    if args.full_k:
        # k = 11 is the full search itself, iterate for iterate (tests/test_reduced.py)
        key = ["scene", "camera", "objective"]
        searched = reduced[key].drop_duplicates()
        parts = []
        for table, into in ((full, reduced), (full_rec, reduced_rec)):
            same = table.merge(searched, on=key)[table.columns].assign(
                k=len(PARAMETER_NAMES), parameters=",".join(PARAMETER_NAMES))
            parts.append(pd.concat([into, same], ignore_index=True))
        reduced, reduced_rec = parts
    metrics = reduced_metrics(reduced, full, full_rec, target=args.target)
    write_table(reduced, args.reduced_traces, "reduced_traces")
    write_table(reduced_rec, args.reduced_recommended, "reduced_recommended")
    write_table(metrics, args.metrics, "reduced_metrics")
    write_table(summarise_reduced(metrics), args.summary, "reduced_summary")
    if bool(args.rbf_predictions) != (args.rbf_summary is not None):
        raise UserError("--rbf-predictions and --rbf-summary go together")
    if args.rbf_predictions:
        from bvhtune.tune.reduced import summarise_reduced_rbf

        predictions = pd.concat([read_table(p, "reduced_rbf") for p in args.rbf_predictions],
                                ignore_index=True)
        write_table(summarise_reduced_rbf(predictions, full, full_rec), args.rbf_summary,
                    "reduced_rbf_summary")
    print(f"reduced searches: {len(metrics)} compared with the full searches")
    return 0


def run_plot(args: argparse.Namespace) -> int:
    import pandas as pd

    from bvhtune.contracts import read_table
    from bvhtune.plots import sensitivity as plots
    from bvhtune.plots.style import save_figure

    name = {"heatmap": "morris_analysis", "path": "sobol_indices",
            "pairs": "sobol_pairs"}[args.figure]
    table = pd.concat([read_table(path, name) for path in args.table], ignore_index=True)
    if args.figure == "heatmap":
        fig = plots.draw_morris_heatmap(table, args.objective, scenes=args.scenes)
    elif args.figure == "path":
        fig = plots.draw_importance_path(table, args.objective, scenes=args.scenes)
    else:
        fig = plots.draw_interactions(table, args.objective, scenes=args.scenes)
    for path in save_figure(fig, args.out):
        print(path)
    return 0
