"""Sub-commands of the figures and reports: ``plot``, ``summary`` and ``estimate``.

They read only the cached tidy tables of the earlier stages (docs/ARCHITECTURE.md), so the
workflow can redraw a figure without measuring anything.

* ``bvhtune plot traces --traces traces.csv --recommended recommended.csv --scene S
  --camera K --out fig2.png fig2.pdf`` — Fig. 2.
* ``bvhtune plot converged --converged converged_speedups.csv --out ...`` — Fig. 4.
* ``bvhtune plot example --searches searches.csv --metrics predictor_metrics.csv --scene S
  [--objective O] [--split N] [--camera K] [--shade rbf] --out ...`` — Fig. 5.
* ``bvhtune plot speedup --metrics predictor_metrics.csv --objective O --out ...`` —
  Fig. 6 (render_time) and Fig. 9 (total_time).
* ``bvhtune plot roofline --metrics predictor_metrics.csv --objective O --out ...`` —
  Fig. 7 (render_time) and Fig. 10 (total_time).
* ``bvhtune plot break-even --metrics predictor_metrics.csv [--objective O] --out ...`` —
  Fig. 8.
* ``bvhtune plot previews --images A.png B.png ... [--scene-info A.json ...] --out ...``.

Every ``--out`` takes one or more files, each written in the format of its suffix (png,
pdf, svg).

* ``bvhtune summary --metrics DIR --evaluation evaluation.json --out summary.md [...]``:
  our numbers beside the paper's, the machine, the versions, the configuration.
* ``bvhtune estimate --probes T.json ... --benchmarks B.tsv ... --cameras N --iterations N
  --objectives O ... --out estimate.md``: the run-time estimate of a profile from measured
  per-sample costs, printed and written.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from bvhtune.cli import arguments


_NO_OBJECTIVE = object()


def _figure(figures, name: str, helptext: str, func, tables: dict[str, str], *,
            intervals: bool = False, objective=_NO_OBJECTIVE, scenes: bool = False
            ) -> argparse.ArgumentParser:
    """The sub-command of one figure: its tables ({option: artifact}), --intervals,
    --objective (its default; None: required), --scenes and --out; the caller adds the
    figure's own options to the parser returned."""
    p = figures.add_parser(name, help=helptext)
    for option, table in tables.items():
        _add_table(p, option, table)
    if intervals:
        _add_intervals(p)
    if objective is not _NO_OBJECTIVE:
        _objective(p, objective)
    if scenes:
        _add_scenes(p)
    _add_out(p)
    p.set_defaults(func=func)
    return p


def _add_out(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, nargs="+", type=Path,
                   help="figure file(s); the suffix chooses the format (png, pdf, svg)")


def _add_table(p: argparse.ArgumentParser, option: str, name: str) -> None:
    """A required table option, named after its artifact of bvhtune.contracts."""
    from bvhtune.contracts import artifact

    a = artifact(name)
    p.add_argument(option, required=True, type=Path,
                   help=f"{Path(a.path).name}: {a.doc} (stage {a.stage})")


def _add_scenes(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenes", nargs="+", default=None,
                   help="scenes in drawing order (default: those in the table, sorted); "
                        "a scene missing from the table is an error")


def _objective(p: argparse.ArgumentParser, default: str | None) -> None:
    from bvhtune.tune.objectives import OBJECTIVES

    p.add_argument("--objective", choices=sorted(OBJECTIVES), default=default,
                   required=default is None, help="objective the searches minimised")


def _save(fig, args) -> int:
    from bvhtune.plots.style import save_figure

    for path in save_figure(fig, args.out):
        print(path)
    return 0


def plot_traces(args) -> int:
    from bvhtune.contracts import read_table
    from bvhtune.plots.traces import draw_tuning_traces

    traces = read_table(args.traces, "traces")
    recommended = read_table(args.recommended, "recommended_traces")
    return _save(draw_tuning_traces(traces, recommended, args.scene, args.camera), args)


def plot_converged(args) -> int:
    from bvhtune.plots.converged import draw_converged_speedups
    from bvhtune.contracts import read_table

    table = read_table(args.converged, "converged_speedups")
    intervals = None if args.intervals is None else read_table(args.intervals,
                                                              "converged_intervals")
    return _save(draw_converged_speedups(table, args.scenes, intervals), args)


def plot_example(args) -> int:
    from bvhtune.plots.example import draw_example_trace
    from bvhtune.contracts import read_table

    searches = read_table(args.searches, "searches")
    metrics = read_table(args.metrics, "predictor_metrics")
    fig = draw_example_trace(searches, metrics, args.scene, args.objective, args.split,
                             args.camera, args.shade, args.values)
    return _save(fig, args)


def plot_speedup(args) -> int:
    from bvhtune.plots.speedup import draw_speedup_over_search
    from bvhtune.contracts import read_table

    metrics = read_table(args.metrics, "predictor_metrics")
    return _save(draw_speedup_over_search(metrics, args.objective, args.scenes,
                                          _intervals(args)), args)


def plot_roofline(args) -> int:
    from bvhtune.plots.roofline import draw_roofline_fraction
    from bvhtune.contracts import read_table

    metrics = read_table(args.metrics, "predictor_metrics")
    return _save(draw_roofline_fraction(metrics, args.objective, args.scenes,
                                        _intervals(args)), args)


def plot_break_even(args) -> int:
    from bvhtune.plots.break_even import draw_break_even
    from bvhtune.contracts import read_table

    metrics = read_table(args.metrics, "predictor_metrics")
    return _save(draw_break_even(metrics, args.objective, bins=args.bins,
                                 intervals=_intervals(args)), args)


def _intervals(args):
    """--intervals (metrics/intervals.csv), or None."""
    from bvhtune.contracts import read_table

    return None if args.intervals is None else read_table(args.intervals, "intervals")


def _add_intervals(p) -> None:
    p.add_argument("--intervals", type=Path, default=None,
                   help="metrics/intervals.csv: the legend's summaries with their 95%% intervals")


def plot_previews(args) -> int:
    from bvhtune.plots.previews import draw_previews

    return _save(draw_previews(args.images, args.scene_info, columns=args.columns), args)


def summary(args) -> int:
    from bvhtune.plots.summary import write_summary

    path = write_summary(args.out, metrics_dir=args.metrics, evaluation=args.evaluation,
                         scene_info=args.scene_info or (), config=args.config,
                         estimate=args.estimate, benchmarks=args.benchmarks or (),
                         sensitivity=args.sensitivity or (), normalisations=args.normalisations or (),
                         drift=args.drift or (), confirm_meta=args.confirm_meta or (),
                         confirm_trade=args.confirm_trade, frame_size=args.frame_size)
    print(path)
    return 0


def estimate(args) -> int:
    from bvhtune.plots.estimate import PlannedRun, estimate_markdown, estimate_runtime
    from bvhtune.plots.summary import write_text_atomic

    plan = PlannedRun(cameras=args.cameras, iterations=args.iterations,
                      objectives=tuple(args.objectives), cameras_per_job=args.cameras_per_job,
                      splits=args.splits, train_fraction=args.train_fraction,
                      confirm_repeats=args.confirm_repeats, drift_repeats=args.drift_repeats)
    table = estimate_runtime(args.probes, args.benchmarks, plan)
    text = estimate_markdown(table, plan, profile=args.profile)
    write_text_atomic(args.out, text + "\n")
    print(text)
    return 0


def register(subparsers) -> None:
    """Add this stage's sub-commands to the ``bvhtune`` parser."""
    plot = subparsers.add_parser("plot", help="draw one of the paper's figures from the "
                                              "cached tables (PNG/PDF)")
    figures = plot.add_subparsers(dest="figure", required=True)

    p = _figure(figures, "traces", "Fig. 2: one camera's tuning traces under both objectives "
                "(§3.3, §5.1)", plot_traces, {"--traces": "traces",
                                             "--recommended": "recommended_traces"})
    p.add_argument("--scene", required=True)
    p.add_argument("--camera", type=arguments.non_negative_int, default=0)

    p = _figure(figures, "converged", "Fig. 4: converged vs. recommended configuration per "
                "scene (§5.1)", plot_converged, {"--converged": "converged_speedups"},
                scenes=True)
    p.add_argument("--intervals", type=Path, default=None,
                   help="converged_intervals.csv: each median's 95%% bootstrap interval")

    p = _figure(figures, "example", "Fig. 5: one validation camera's trace, the predictions "
                "and the roofline (§5.2)", plot_example,
                {"--searches": "searches", "--metrics": "predictor_metrics"},
                objective="render_time")
    p.add_argument("--scene", required=True)
    p.add_argument("--split", type=arguments.non_negative_int, default=0)
    p.add_argument("--camera", type=arguments.non_negative_int, default=None,
                   help="a validation camera of the split (default: the first)")
    p.add_argument("--shade", choices=("nearest", "rbf"), default="rbf",
                   help="predictor whose saved and missed areas are shaded (paper: RBF)")
    p.add_argument("--values", choices=("confirmed", "single"), default=None,
                   help="draw the confirmed values (the search's frames at the "
                        "confirmation's speed) or single frames, the paper's method "
                        "(default: confirmed when the metrics table is confirmed)")

    metrics = {"--metrics": "predictor_metrics"}
    _figure(figures, "speedup", "Fig. 6 / Fig. 9: predictor speedups over the search per "
            "scene (§5.2.2, §5.2.3)", plot_speedup, metrics, intervals=True, objective=None,
            scenes=True)
    _figure(figures, "roofline", "Fig. 7 / Fig. 10: predictors against the roofline per scene "
            "and camera (§5.2.2, §5.2.3)", plot_roofline, metrics, intervals=True,
            objective=None, scenes=True)
    p = _figure(figures, "break-even", "Fig. 8: histogram of break-even iterations with the "
                "excluded counts (§5.2.2)", plot_break_even, metrics, intervals=True,
                objective="render_time")
    p.add_argument("--bins", type=arguments.positive_int, default=20)

    p = figures.add_parser("previews", help="every scene's preview render on one page")
    p.add_argument("--images", required=True, nargs="+", type=Path, help="preview PNGs")
    p.add_argument("--scene-info", nargs="+", type=Path, default=None,
                   help="`bvhtune scene-info --json` output per image, same order")
    p.add_argument("--columns", type=arguments.positive_int, default=4)
    _add_out(p)
    p.set_defaults(func=plot_previews)

    p = subparsers.add_parser("summary", help="results/summary.md: our numbers beside the "
                                              "paper's, machine, versions, configuration")
    p.add_argument("--metrics", required=True, type=Path,
                   help="directory of the `bvhtune metrics` tables")
    p.add_argument("--evaluation", required=True, type=Path,
                   help="evaluation.json of `bvhtune evaluate`")
    # the optional inputs: (option, several files?, help)
    for option, several, helptext in (
        ("--scene-info", True, "`bvhtune scene-info --json` output per scene"),
        ("--config", False, "the configuration the run used (YAML), quoted in the summary"),
        ("--estimate", False, "the run-time estimate (bvhtune estimate), to compare with"),
        ("--benchmarks", True, "Snakemake benchmark files (TSV) of the measuring jobs"),
        ("--normalisations", True, "directories of the evaluation under the other camera "
         "normalisations (each with evaluation/evaluation.json and metrics/summary.csv)"),
        ("--drift", True, "the timing jobs' drift (confirm/drift.csv, flagged; or the jobs' "
         "own drift tables)"),
        ("--confirm-meta", True, "the confirmation jobs' confirm.json (measurements, seconds, "
         "R)"),
        ("--confirm-trade", False, "`tradeoff confirm-repeats`' table (cost and width per R)"),
        ("--frame-size", False, "`tradeoff frame-size`' agreement table"),
        ("--sensitivity", True, "the sensitivity study's top_sets.csv and surrogates.csv per "
         "scene and reduced_summary.csv (issue 18)"),
    ):
        p.add_argument(option, nargs="+" if several else None, type=Path, default=None,
                       help=helptext)
    p.add_argument("--out", required=True, type=Path, help="markdown file to write")
    p.set_defaults(func=summary)

    p = subparsers.add_parser("estimate", help="estimate a profile's run time from the "
                                               "measured per-sample costs of probe searches")
    p.add_argument("--probes", required=True, nargs="+", type=Path,
                   help="trace files of the probe searches (bvhtune tune), any scenes")
    p.add_argument("--benchmarks", nargs="+", type=Path, default=(),
                   help="Snakemake benchmark TSV of each scene's probe job, named "
                        "probe_<scene>.tsv (their wall time gives the per-job overhead)")
    p.add_argument("--cameras", required=True, type=arguments.positive_int, help="cameras per scene")
    p.add_argument("--iterations", required=True, type=arguments.positive_int,
                   help="search iterations per camera and objective")
    p.add_argument("--objectives", required=True, nargs="+", help="objectives searched")
    p.add_argument("--cameras-per-job", type=arguments.positive_int, default=10)
    p.add_argument("--splits", type=arguments.positive_int, default=15)
    p.add_argument("--train-fraction", type=arguments.open_fraction, default=0.8)
    p.add_argument("--confirm-repeats", type=arguments.non_negative_int, default=0,
                   help="confirm.repeats: the confirmation's repeats (default 0: not estimated)")
    p.add_argument("--drift-repeats", type=arguments.non_negative_int, default=3,
                   help="confirm.drift_repeats: each drift probe's repeats (default 3)")
    p.add_argument("--profile", default="")
    p.add_argument("--out", required=True, type=Path, help="markdown file to write")
    p.set_defaults(func=estimate)
