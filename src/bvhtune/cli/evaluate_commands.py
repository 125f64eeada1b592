"""Sub-commands of the evaluate stage: ``bvhtune evaluate`` and ``bvhtune metrics``.

``evaluate`` runs the §5.2.1 protocol on the baseline traces (splits, training, predictions
measured through the cache) and writes the evaluation tables; ``metrics`` turns them into
the §5.1–5.2 metric tables the figures read.  See :mod:`bvhtune.evaluate.protocol` and
:mod:`bvhtune.evaluate.metrics`.
"""

from __future__ import annotations

import json
import platform
import sys
from pathlib import Path

from bvhtune.cli import arguments
from bvhtune.cli.main import UserError

from bvhtune.contracts import artifact
from bvhtune.evaluate.tables import EVALUATION_TABLES, METRIC_TABLES


def register(subparsers) -> None:
    """Add this stage's sub-commands to the ``bvhtune`` parser."""
    from bvhtune.scene.indicators import CAMERA_NORMALISATIONS

    p = subparsers.add_parser(
        "evaluate",
        help="train the predictors on 80/20 splits of the traces and measure their predictions",
        description="The §5.2.1 protocol: per scene, train-fraction of the cameras train the "
                    "nearest-neighbour table and the RBF model (pooled over scenes), the rest "
                    "are predicted; predicted configurations are measured on their camera "
                    "(traces first, then the measurement cache, then a render).",
    )
    arguments.add_trace_arguments(p)
    p.add_argument("--splits", type=arguments.positive_int, default=15, help="number of random splits (paper: 15)")
    p.add_argument("--train-fraction", type=arguments.open_fraction, default=0.8,
                   help="fraction of each scene's cameras used for training (paper: 0.8)")
    p.add_argument("--seed", type=arguments.non_negative_int, default=0, help="seed of the splits")
    p.add_argument("--out", required=True, type=Path, help="output directory of the tables")
    p.add_argument("--objectives", nargs="+", default=None,
                   help="objectives to evaluate (default: all in the traces)")
    p.add_argument("--scene-path", default="scenes/{scene}.yaml",
                   help="scene file of each scene, {scene} replaced by its name "
                        "(only opened when a prediction must be rendered)")
    p.add_argument("--cameras-path", default=None,
                   help="camera table of each scene, {scene} replaced by its name "
                        "(needed only when a prediction must be rendered)")
    p.add_argument("--cache", type=Path, default=None,
                   help="measurement cache directory (default: <traces>/cache when --traces is "
                        "one directory)")
    p.add_argument("--indicators", default=None,
                   help="indicator table of each scene (`bvhtune indicators`), {scene} replaced "
                        "by its name: the states are taken from it (default: the states the "
                        "traces recorded)")
    p.add_argument("--camera-normalisation", choices=CAMERA_NORMALISATIONS, default=None,
                   help="normalise the camera and target coordinates of the --indicators tables "
                        "again with this reading (default: as the tables were written)")
    arguments.add_rbf_arguments(p)
    p.add_argument("--rbf-also-step", default=None,
                   help="also train and evaluate, in the same pass, an RBF model with this step "
                        "rule (predictor rbf_<rule>, e.g. rbf_bounded: the paper's constant α "
                        "wherever it is stable)")
    arguments.add_ridge_argument(p)
    arguments.add_drift_arguments(p, "evaluate")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run_evaluate)

    m = subparsers.add_parser(
        "metrics",
        help="compute the §5.1-5.2 metric tables from an evaluation directory",
    )
    m.add_argument("--evaluation", required=True, nargs="+", type=Path, metavar="TABLE",
                   help="the tables of `bvhtune evaluate` (" + ", ".join(EVALUATION_TABLES)
                        + "), or its output directory")
    m.add_argument("--out", required=True, type=Path, help="output directory of the metric tables")
    m.add_argument("--confirmed", type=Path, default=None, metavar="MEDIANS",
                   help="the confirmation's medians (`bvhtune confirm gather`): the metrics "
                        "from confirmed values, the single measurements kept as <name>_single "
                        "(default: single measurements only)")
    m.add_argument("--n-resamples", type=arguments.positive_int, default=2000,
                   help="bootstrap replicates of every interval (default 2000)")
    m.add_argument("--confidence", type=arguments.open_fraction, default=0.95,
                   help="the intervals' confidence (default 0.95)")
    m.add_argument("--interval-seed", type=arguments.non_negative_int, default=0,
                   help="seed of the bootstrap replicates (default 0)")
    m.add_argument("--no-resample-splits", dest="resample_splits", action="store_false",
                   help="resample the cameras only, not the splits")
    m.add_argument("--json", action="store_true", help="print the pooled summary as JSON")
    m.set_defaults(func=run_metrics)


def _versions() -> dict:
    import numpy
    import pandas
    import scipy
    import sklearn

    return {"python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__, "pandas": pandas.__version__,
            "scikit-learn": sklearn.__version__}


def scene_paths(pattern: str | None, scenes: list[str]) -> dict:
    """{scene: path} of a path pattern with ``{scene}`` (--scene-path, --cameras-path,
    --indicators); a pattern without it serves only one scene."""
    if pattern is None:
        return {}
    if "{scene}" not in pattern and len(scenes) > 1:
        raise UserError(f"the path pattern {pattern!r} must contain {{scene}}: "
                        f"the traces hold {len(scenes)} scenes")
    return {s: Path(pattern.replace("{scene}", s)) for s in scenes}


def _restate(traces, paths, camera_normalisation):
    """The traces with their states from the scenes' indicator tables (protocol.restate);
    a table that cannot serve is named by its file."""
    import pandas as pd

    from bvhtune.contracts import read_table
    from bvhtune.evaluate.protocol import restate

    parts, used = [], set()
    for scene, path in paths.items():
        try:
            table = read_table(path)
        except FileNotFoundError:
            raise UserError(f"--indicators: no indicator table {path} for scene {scene!r}") from None
        except (OSError, ValueError) as exc:
            raise UserError(f"--indicators: {path} is not an indicator table ({exc})") from None
        table.insert(0, "scene", scene)
        try:
            part, normalisation = restate(traces[traces["scene"].astype(str) == scene], table,
                                          camera_normalisation)
        except ValueError as exc:
            raise UserError(f"--indicators {path}: {exc}") from None
        parts.append(part)
        used.add(normalisation)
    if len(used) > 1:
        raise UserError(f"--indicators: the tables were normalised differently ({', '.join(sorted(used))});"
                        " make them again with one camera normalisation")
    return pd.concat(parts).sort_index(), used.pop()


def traces_drift(args, settings, traces):
    """The :class:`~bvhtune.tune.drift.DriftSessions` of a job that renders predictions of
    the traces' scenes (``--drift``), else None: the first session made (the first scene
    that needs a render) probes camera 0, the start of that scene's path, for the job's
    objectives (``--objectives``, default the traces').  A job that finds every prediction
    in the traces or the cache renders nothing and writes an empty drift table."""
    if args.drift is None:
        return None
    if args.cameras_path is None:
        raise UserError("--drift needs --cameras-path: the drift probe renders camera 0 of the "
                        "first scene measured")
    from bvhtune.scene.cameras import read_cameras

    paths = scene_paths(args.cameras_path, sorted(settings))
    objectives = args.objectives or sorted(set(traces["objective"].astype(str)))
    return arguments.drift_sessions(args, objectives, 0,
                                    cameras=lambda name: read_cameras(paths[name]))


def run_evaluate(args) -> int:
    from bvhtune.evaluate.measure import CachedRenderMeasure, trace_settings
    from bvhtune.evaluate.protocol import load_traces, make_splits, run_protocol
    from bvhtune.tune.store import write_json_atomic
    from bvhtune.contracts import write_table

    # the model options checked before anything is read
    rbf_params = arguments.rbf_params(args)
    ridge_alpha = arguments.ridge_alpha(args)
    traces, recommended, paths = _load_traces(args.traces)
    settings = trace_settings(paths)
    scenes = sorted(settings)

    def paths_for(pattern):
        return scene_paths(pattern, scenes)

    drift = traces_drift(args, settings, traces)
    measure = CachedRenderMeasure(paths_for(args.scene_path), paths_for(args.cameras_path),
                                  settings, arguments.default_cache(args), session_factory=drift)
    camera_normalisation = None
    if args.indicators is not None:
        traces, camera_normalisation = _restate(traces, paths_for(args.indicators),
                                                args.camera_normalisation)
    elif args.camera_normalisation is not None:
        raise UserError("--camera-normalisation needs --indicators (the tables to normalise)")
    cameras = traces.loc[:, ["scene", "camera"]].drop_duplicates()
    splits = make_splits(cameras, args.splits, args.train_fraction, args.seed)
    variants = {}
    if args.rbf_also_step is not None:
        from bvhtune.predict.rbf import STEP_RULES

        if args.rbf_also_step not in STEP_RULES:
            raise UserError(f"--rbf-also-step: {args.rbf_also_step!r} is not a step rule; the "
                            f"rules are {', '.join(STEP_RULES)}")
        if args.rbf_also_step == rbf_params["step"]:
            raise UserError(f"--rbf-also-step {args.rbf_also_step} is the --step already evaluated")
        variants[f"rbf_{args.rbf_also_step}"] = {"step": args.rbf_also_step}
    try:
        result = run_protocol(traces, recommended, splits, objectives=args.objectives,
                              measure=measure, rbf_params=rbf_params, rbf_variants=variants,
                              ridge_alpha=ridge_alpha,
                              progress=lambda msg: print(msg, file=sys.stderr))
    finally:
        measure.close()
    if drift is not None:
        drift.write(args.drift)

    out = args.out
    for name, table in (("splits", result.splits), ("predictions", result.predictions),
                        ("searches", result.searches),
                        ("evaluation_recommended", result.recommended),
                        ("models", result.models)):
        write_table(table, out / Path(artifact(name).path).name, name)
    agreement = (result.models[result.models["predictor"] == "rbf"]
                 .groupby("objective")["oracle_agreement"].mean().to_dict())
    metadata = {
        "traces": _traces_text(args.traces), "trace_files": len(paths), "scenes": scenes,
        "objectives": sorted(result.predictions["objective"].unique()),
        "splits": args.splits, "train_fraction": args.train_fraction, "seed": args.seed,
        "split_seeds": sorted(set(int(s) for s in result.splits["split_seed"])),
        "rbf": rbf_params, "rbf_variants": variants, "ridge_alpha": ridge_alpha,
        "camera_normalisation": camera_normalisation or "as recorded in the traces",
        "predictions": len(result.predictions),
        "reused_from_traces": result.n_reused, "measured": result.n_measured,
        "rendered": measure.n_rendered, "from_cache": measure.n_cached,
        "oracle_agreement": agreement,
        "settings": {s: settings[s].to_dict() for s in scenes},
        "versions": _versions(),
    }
    write_json_atomic(out / Path(artifact("evaluation_meta").path).name, metadata)
    if args.json:
        print(json.dumps(metadata, indent=1))
    return 0


def _load_traces(sources):
    from bvhtune.evaluate.protocol import load_traces

    try:
        return load_traces(sources)
    except FileNotFoundError as exc:
        raise UserError(f"--traces: {exc}") from None


def _traces_text(sources) -> str:
    """--traces as recorded in the metadata: the directory given (as before), or the
    common folder of the trace files named."""
    import os

    if len(sources) == 1:
        return str(sources[0])
    return os.path.commonpath([str(p) for p in sources])


def _tables(given, names, option):
    """{artifact name: table} of ``names``, from the files ``given`` (matched by file name)
    or the directory among them."""
    from bvhtune.contracts import read_table

    files = {}
    for path in given:
        if path.is_dir():
            files.update({Path(artifact(n).path).name: path / Path(artifact(n).path).name
                          for n in names})
        else:
            files[path.name] = path
    tables = {}
    for name in names:
        file = Path(artifact(name).path).name
        if file not in files:
            raise UserError(f"{option}: no {file} given")
        tables[name] = read_table(files[file], name)
    return tables


def run_metrics(args) -> int:
    from bvhtune.contracts import write_table
    from bvhtune.evaluate.metrics import (
        converged_speedups,
        predictor_metrics,
        summarise,
        summarise_converged,
        summarise_models,
    )

    for path in args.evaluation:
        if not path.exists():
            raise UserError(f"--evaluation {path}: no such file or directory")
    tables = _tables(args.evaluation, list(EVALUATION_TABLES.values()), "--evaluation")
    searches, recommended = tables["searches"], tables["evaluation_recommended"]
    if args.confirmed is None:
        fig4 = converged_speedups(searches, recommended)
        per_row = predictor_metrics(tables["predictions"], searches, recommended)
        summary, fig4_summary = summarise(per_row), summarise_converged(fig4)
    else:
        fig4, per_row, summary, fig4_summary = _confirmed_metrics(args.confirmed, tables)
    predictor, converged = _intervals(per_row, fig4, args)
    out = args.out
    for name, table in (("converged_speedups", fig4),
                        ("converged_summary", fig4_summary),
                        ("predictor_metrics", per_row), ("summary", summary),
                        ("intervals", predictor), ("converged_intervals", converged),
                        ("model_summary", summarise_models(tables["models"]))):
        write_table(table, out / Path(artifact(name).path).name, name)
    if args.json:
        pooled = summary[summary["scene"] == "all"]
        print(json.dumps(json.loads(pooled.to_json(orient="records")), indent=1))
    return 0


def _confirmed_metrics(path, tables):
    """Fig. 4 and the §5.2 metrics from the confirmed medians (bvhtune.evaluate.confirmed),
    each table with its single-measurement twin columns (<name>_single)."""
    from bvhtune.contracts import read_table
    from bvhtune.evaluate.confirmed import (
        confirmed_converged_speedups,
        confirmed_predictor_metrics,
        converged_summary_both,
        summary_both,
    )

    medians = read_table(path, "confirmed_medians")
    searches, recommended = tables["searches"], tables["evaluation_recommended"]
    try:
        fig4 = confirmed_converged_speedups(searches, recommended, medians)
        per_row = confirmed_predictor_metrics(tables["predictions"], searches, recommended,
                                              medians)
    except ValueError as exc:
        raise UserError(f"--confirmed {path}: {exc}") from None
    return fig4, per_row, summary_both(per_row), converged_summary_both(fig4)


def _intervals(per_row, fig4, args):
    """The bootstrap intervals of the headline numbers (bvhtune.evaluate.intervals):
    ``values`` "confirmed" and "single" when the metrics are confirmed, else "single"."""
    import pandas as pd

    from bvhtune.evaluate.intervals import converged_intervals, predictor_intervals

    options = dict(n_resamples=args.n_resamples, confidence=args.confidence,
                   random_state=args.interval_seed)
    confirmed = "speedup_single" in fig4.columns
    variants = [("confirmed", ""), ("single", "_single")] if confirmed else [("single", "")]
    predictor, converged = [], []
    for values, suffix in variants:
        predictor.append(predictor_intervals(per_row, suffix=suffix,
                                             resample_splits=args.resample_splits, **options)
                         .assign(values=values))
        converged.append(converged_intervals(fig4, column=f"speedup{suffix}", **options)
                         .assign(values=values))
    return pd.concat(predictor, ignore_index=True), pd.concat(converged, ignore_index=True)
