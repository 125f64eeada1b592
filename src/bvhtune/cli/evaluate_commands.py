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

#: file name of the evaluation's metadata (seeds, parameters, counts)
EVALUATION_JSON = "evaluation.json"


def register(subparsers) -> None:
    """Add this stage's sub-commands to the ``bvhtune`` parser."""
    from bvhtune.predict.rbf import STEP_RULES
    from bvhtune.scene.indicators import CAMERA_NORMALISATIONS

    p = subparsers.add_parser(
        "evaluate",
        help="train the predictors on 80/20 splits of the traces and measure their predictions",
        description="The §5.2.1 protocol: per scene, train-fraction of the cameras train the "
                    "nearest-neighbour table and the RBF model (pooled over scenes), the rest "
                    "are predicted; predicted configurations are measured on their camera "
                    "(traces first, then the measurement cache, then a render).",
    )
    p.add_argument("--traces", required=True, type=Path,
                   help="directory holding the baseline trace files (searched recursively)")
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
                   help="measurement cache directory (default: <traces>/cache)")
    p.add_argument("--indicators", default=None,
                   help="indicator table of each scene (`bvhtune indicators`), {scene} replaced "
                        "by its name: the states are taken from it (default: the states the "
                        "traces recorded)")
    p.add_argument("--camera-normalisation", choices=CAMERA_NORMALISATIONS, default=None,
                   help="normalise the camera and target coordinates of the --indicators tables "
                        "again with this reading (default: as the tables were written)")
    p.add_argument("--rbf-features", type=arguments.positive_int, default=100, help="RBF feature count (paper: 100)")
    p.add_argument("--rbf-width", type=arguments.positive_number, default=1.0, help="RBF width ω (paper: 1)")
    p.add_argument("--learning-rate", type=arguments.positive_number, default=0.5, help="Greedy-GQ step α")
    p.add_argument("--epochs", type=arguments.positive_int, default=20, help="passes over the training samples")
    p.add_argument("--decay", type=arguments.non_negative_number, default=0.2,
                   help="epoch e uses α / (1 + decay·e)")
    p.add_argument("--step", choices=STEP_RULES, default="normalised",
                   help="how the Greedy-GQ step is kept stable (this reproduction's choice: "
                        "the paper gives a constant α and neither its value nor the passes)")
    p.add_argument("--rbf-also-step", choices=STEP_RULES, default=None,
                   help="also train and evaluate, in the same pass, an RBF model with this step "
                        "rule (predictor rbf_<rule>, e.g. rbf_bounded: the paper's constant α "
                        "wherever it is stable)")
    p.add_argument("--ridge-alpha", type=arguments.positive_number, default=1e-3,
                   help="regularisation of the ridge oracle")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run_evaluate)

    m = subparsers.add_parser(
        "metrics",
        help="compute the §5.1-5.2 metric tables from an evaluation directory",
    )
    m.add_argument("--evaluation", required=True, type=Path,
                   help="output directory of `bvhtune evaluate`")
    m.add_argument("--out", required=True, type=Path, help="output directory of the metric tables")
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


def _restate(traces, paths, camera_normalisation):
    """The traces with their states from the scenes' indicator tables (protocol.restate);
    a table that cannot serve is named by its file."""
    import pandas as pd

    from bvhtune.evaluate.protocol import restate

    parts, used = [], set()
    for scene, path in paths.items():
        try:
            table = pd.read_csv(path)
        except FileNotFoundError:
            raise UserError(f"--indicators: no indicator table {path} for scene {scene!r}") from None
        except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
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


def run_evaluate(args) -> int:
    from bvhtune.evaluate.measure import CachedRenderMeasure, trace_settings
    from bvhtune.evaluate.protocol import load_traces, make_splits, run_protocol
    from bvhtune.evaluate.tables import write_table
    from bvhtune.tune.store import write_json_atomic

    if not args.traces.is_dir():
        raise UserError(f"--traces {args.traces}: not a directory")
    traces, recommended, paths = load_traces(args.traces)
    settings = trace_settings(paths)
    scenes = sorted(settings)

    def paths_for(pattern):
        if pattern is None:
            return {}
        if "{scene}" not in pattern and len(scenes) > 1:
            raise UserError(f"the path pattern {pattern!r} must contain {{scene}}: "
                            f"the traces hold {len(scenes)} scenes")
        return {s: Path(pattern.replace("{scene}", s)) for s in scenes}

    measure = CachedRenderMeasure(paths_for(args.scene_path), paths_for(args.cameras_path),
                                  settings, args.cache if args.cache else args.traces / "cache")
    camera_normalisation = None
    if args.indicators is not None:
        traces, camera_normalisation = _restate(traces, paths_for(args.indicators),
                                                args.camera_normalisation)
    elif args.camera_normalisation is not None:
        raise UserError("--camera-normalisation needs --indicators (the tables to normalise)")
    cameras = traces.loc[:, ["scene", "camera"]].drop_duplicates()
    splits = make_splits(cameras, args.splits, args.train_fraction, args.seed)
    rbf_params = {"n_features": args.rbf_features, "width": args.rbf_width,
                  "learning_rate": args.learning_rate, "n_epochs": args.epochs,
                  "decay": args.decay, "step": args.step}
    variants = {}
    if args.rbf_also_step is not None:
        if args.rbf_also_step == args.step:
            raise UserError(f"--rbf-also-step {args.rbf_also_step} is the --step already evaluated")
        variants[f"rbf_{args.rbf_also_step}"] = {"step": args.rbf_also_step}
    try:
        result = run_protocol(traces, recommended, splits, objectives=args.objectives,
                              measure=measure, rbf_params=rbf_params, rbf_variants=variants,
                              ridge_alpha=args.ridge_alpha,
                              progress=lambda msg: print(msg, file=sys.stderr))
    finally:
        measure.close()

    out = args.out
    write_table(result.splits, out / "splits.csv")
    write_table(result.predictions, out / "predictions.csv")
    write_table(result.searches, out / "searches.csv")
    write_table(result.recommended, out / "recommended.csv")
    write_table(result.models, out / "models.csv")
    agreement = (result.models[result.models["predictor"] == "rbf"]
                 .groupby("objective")["oracle_agreement"].mean().to_dict())
    metadata = {
        "traces": str(args.traces), "trace_files": len(paths), "scenes": scenes,
        "objectives": sorted(result.predictions["objective"].unique()),
        "splits": args.splits, "train_fraction": args.train_fraction, "seed": args.seed,
        "split_seeds": sorted(set(int(s) for s in result.splits["split_seed"])),
        "rbf": rbf_params, "rbf_variants": variants, "ridge_alpha": args.ridge_alpha,
        "camera_normalisation": camera_normalisation or "as recorded in the traces",
        "predictions": len(result.predictions),
        "reused_from_traces": result.n_reused, "measured": result.n_measured,
        "rendered": measure.n_rendered, "from_cache": measure.n_cached,
        "oracle_agreement": agreement,
        "settings": {s: settings[s].to_dict() for s in scenes},
        "versions": _versions(),
    }
    write_json_atomic(out / EVALUATION_JSON, metadata)
    if args.json:
        print(json.dumps(metadata, indent=1))
    return 0


def run_metrics(args) -> int:
    from bvhtune.evaluate.metrics import (
        converged_speedups,
        predictor_metrics,
        summarise,
        summarise_converged,
        summarise_models,
    )
    from bvhtune.evaluate.tables import EVALUATION_TABLES, read_table, write_table

    ev = args.evaluation
    if not ev.is_dir():
        raise UserError(f"--evaluation {ev}: not a directory")
    tables = {name: read_table(ev / name, columns) for name, columns in EVALUATION_TABLES.items()}
    fig4 = converged_speedups(tables["searches.csv"], tables["recommended.csv"])
    per_row = predictor_metrics(tables["predictions.csv"], tables["searches.csv"],
                                tables["recommended.csv"])
    summary = summarise(per_row)
    out = args.out
    write_table(fig4, out / "converged_speedups.csv")
    write_table(summarise_converged(fig4), out / "converged_summary.csv")
    write_table(per_row, out / "predictor_metrics.csv")
    write_table(summary, out / "summary.csv")
    write_table(summarise_models(tables["models.csv"]), out / "model_summary.csv")
    if args.json:
        pooled = summary[summary["scene"] == "all"]
        print(json.dumps(json.loads(pooled.to_json(orient="records")), indent=1))
    return 0
