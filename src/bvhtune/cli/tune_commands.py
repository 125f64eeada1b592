"""Sub-commands of the tune stage: ``tune`` (the §5.2.1 baselines) and ``collect-traces``.

``bvhtune tune --scene scenes/X.yaml --cameras cams.csv [--camera K] --objective
{render_time,total_time,render_cost} --iterations 80 [--seed S] --out DIR --json`` runs the
80-iteration Nelder–Mead search from the recommended configuration (§5.1) for one camera
or all, writes one trace file per camera and objective under ``DIR/traces`` and prints,
per camera and objective, ``camera``, ``default_value`` (the recommended configuration's
value), ``best_value``, ``best_config`` and ``best_iteration``.  ``--objective`` may be
given more than once; without it both paper objectives run (render and total time).

``bvhtune collect-traces TRACE... --traces traces.csv --recommended recommended.csv``
consolidates the trace files named (or those below a directory named) into the tidy tables
of docs/ARCHITECTURE.md: ``traces.csv`` (one row per iteration) and ``recommended.csv``
(the recommended configuration per camera, ``iteration = -1``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bvhtune.cli import arguments
from bvhtune.cli.main import UserError
from bvhtune.tune.objectives import OBJECTIVES, PAPER_OBJECTIVES


def register(subparsers) -> None:
    """Add this stage's sub-commands to the ``bvhtune`` parser."""
    tune = subparsers.add_parser(
        "tune",
        help="80-iteration Nelder-Mead baselines per camera (paper §5.2.1)",
        description="Run the Nelder-Mead search from Embree's recommended configuration "
                    "for one camera or all cameras of a scene; resumes at the first camera "
                    "without a trace file.",
    )
    tune.add_argument("--scene", required=True, type=Path, help="scene file (YAML)")
    tune.add_argument("--cameras", required=True, type=Path, help="camera table (CSV)")
    tune.add_argument("--camera", type=arguments.non_negative_int, action="append", metavar="K",
                      help="only camera K (0-based row of the camera table); repeatable")
    tune.add_argument("--objective", action="append", choices=sorted(OBJECTIVES),
                      help="objective to minimise; repeatable (default: render_time and total_time)")
    tune.add_argument("--iterations", type=arguments.positive_int, default=80, help="search iterations (default 80)")
    tune.add_argument("--seed", type=arguments.non_negative_int, default=0, help="seed of the Latin hypercube (default 0)")
    tune.add_argument("--out", required=True, type=Path, help="output directory")
    tune.add_argument("--cache", type=Path, default=None,
                      help="measurement cache directory (default OUT/cache); share it across runs")
    tune.add_argument("--writer", default="tune",
                      help="name prefix of this run's cache segment (e.g. the workflow job)")
    group = tune.add_argument_group("measurement settings (part of the cache key)")
    arguments.add_measurement_arguments(group)
    group.add_argument("--detail", type=arguments.detail, default=None,
                       help="scene level of detail: a positive number or 'paper' (recorded as "
                            "the number it stands for)")
    tune.add_argument("--remeasure-repeats", action="store_true",
                      help="render a new frame whenever a search repeats a configuration it "
                           "visited (as §5.2.1 does) instead of reusing its measurement")
    arguments.add_drift_arguments(tune)
    tune.add_argument("--json", action="store_true", help="print the results as JSON")
    tune.set_defaults(func=run_tune)

    collect = subparsers.add_parser(
        "collect-traces",
        help="consolidate per-camera trace files into the tidy trace tables (CSV)",
    )
    collect.add_argument("sources", nargs="+", type=Path, metavar="TRACE",
                         help="trace files (camera_*.json), or a directory holding them")
    collect.add_argument("--traces", type=Path, default=None,
                         help="output table of the iterations (default: DIRECTORY/traces.csv "
                              "when one directory is given)")
    collect.add_argument("--recommended", type=Path, default=None,
                         help="output table of the recommended configuration per camera "
                              "(default: DIRECTORY/recommended.csv when one directory is given)")
    collect.add_argument("--json", action="store_true", help="print a summary as JSON")
    collect.set_defaults(func=run_collect)


def run_tune(args: argparse.Namespace) -> int:
    from bvhtune.cli.limits import check_detail, check_image
    from bvhtune.tune.baseline import run_baseline
    from bvhtune.tune.store import MeasurementSettings

    from bvhtune.scene.detail import resolve_detail

    check_image(args.width, args.height)
    try:
        detail = resolve_detail(args.scene, args.detail)
    except (OSError, ValueError) as exc:
        raise UserError(f"--detail: {exc}") from None
    check_detail(args.scene, detail)
    settings = MeasurementSettings(
        width=args.width, height=args.height, max_bounces=args.max_bounces,
        render_seed=args.render_seed, frame=0, repeats=args.repeats, threads=args.threads,
        detail=detail,
    )
    objectives = tuple(args.objective or PAPER_OBJECTIVES)
    # the job's drift: the first session made (before its first search) starts the probe
    drift = arguments.drift_sessions(args, objectives, (args.camera or [0])[0])
    result = run_baseline(
        args.scene, args.cameras, args.out,
        objectives=objectives,
        cameras=args.camera, iterations=args.iterations, seed=args.seed,
        settings=settings, cache_dir=args.cache, writer=args.writer,
        remeasure_repeats=args.remeasure_repeats,
        session_factory=drift,
    )
    if drift is not None:
        drift.write(args.drift)
    if args.json:
        from bvhtune.tune.store import _json_safe  # NaN/inf -> None: standard JSON

        json.dump(_json_safe(result), sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    print(f"scene {result['scene']}: {len(result['cameras'])} searches of "
          f"{result['iterations']} iterations")
    print(f"{'camera':>6} {'objective':<12} {'default':>14} {'best':>14} {'iteration':>9}  speedup")
    for r in result["cameras"]:
        d, b = r["default_value"], r["best_value"]
        speedup = f"{d / b:.3f}" if d is not None and b else "-"
        print(f"{r['camera']:>6} {r['objective']:<12} {_fmt(d):>14} {_fmt(b):>14} "
              f"{r['best_iteration'] if r['best_iteration'] is not None else '-':>9}  {speedup}"
              f"{'  (resumed)' if r['resumed'] else ''}")
    fraction = result["overhead"]["fraction"]
    if fraction is not None:
        print(f"tuner overhead: {100 * fraction:.3f}% of the measured iteration time")
    return 0


def run_collect(args: argparse.Namespace) -> int:
    from bvhtune.tune.baseline import collect_traces

    from bvhtune.contracts import artifact

    def output(given, name):
        if given is not None:
            return given
        if len(args.sources) == 1 and args.sources[0].is_dir():
            return args.sources[0] / artifact(name).path
        raise UserError(f"collect-traces: --{name.split('_')[0]} is needed when trace files "
                        f"are named")

    traces_csv = output(args.traces, "traces")
    recommended_csv = output(args.recommended, "recommended_traces")
    try:
        traces, recommended = collect_traces(args.sources, traces_csv, recommended_csv)
    except FileNotFoundError as exc:
        raise UserError(f"collect-traces: {exc}") from None
    summary = {
        "traces": str(traces_csv), "recommended": str(recommended_csv),
        "rows": len(traces), "recommended_rows": len(recommended),
        "scenes": sorted(traces["scene"].unique().tolist()),
        "objectives": sorted(traces["objective"].unique().tolist()),
    }
    if args.json:
        json.dump(summary, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(f"{summary['rows']} iterations -> {traces_csv}; "
              f"{summary['recommended_rows']} recommended rows -> {recommended_csv}")
    return 0


def _fmt(value) -> str:
    return "-" if value is None else f"{value:.6g}"
