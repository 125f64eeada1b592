"""Sub-commands of the confirmation stage (issue 15): ``bvhtune confirm candidates|run|gather|drift``.

The §5.1–5.2 metrics compare single frames (§5.2.1); the confirmation re-measures the
configurations they compare, R times each, interleaved (:mod:`bvhtune.evaluate.confirm`):

* ``candidates`` lists them from the evaluation's tables: per camera and objective the
  recommended configuration, the search's best and every predictor's configuration per
  split (not a timing job);
* ``run`` is one scene's timing job: one :class:`~bvhtune.render.session.RenderSession`
  with the settings of the scene's traces (the baseline's image size, bounces, render seed,
  threads and detail), the interleaved plan, and a drift probe of the job's first camera
  (its recommended configuration) at the start and at the end (:mod:`bvhtune.tune.drift`);
  the probes and repeats bypass the measurement cache (a repeat must be a new frame);
* ``trade`` and ``frame-size`` are the trade studies' timing jobs; with ``--drift`` each
  writes its drift table (a probe of its first camera around its measurements);
* ``gather`` joins the scenes' tables: the confirmed medians the metrics read;
* ``drift`` flags every timing job whose drift exceeds the confirmed spread
  (:func:`bvhtune.tune.drift.flag_drift`), for the summary.  It is its own step so that the
  metrics and figures do not wait for the sensitivity and trade-off stages' timing jobs,
  whose drift it also reads.

docs/confirmation.md describes the stage.
"""

from __future__ import annotations

import contextlib
import dataclasses
import sys
from pathlib import Path

from bvhtune.cli import arguments
from bvhtune.cli.main import UserError


def register(subparsers) -> None:
    """Add this stage's sub-commands to the ``bvhtune`` parser."""
    confirm = subparsers.add_parser(
        "confirm", help="re-measure the configurations the metrics compare (issue 15)",
        description="The confirmation stage: candidates from the evaluation, one timing job "
                    "per scene (R interleaved repeats), and the gathered tables.")
    sub = confirm.add_subparsers(dest="confirm_command", required=True)

    c = sub.add_parser("candidates", help="the configurations to confirm, from the evaluation")
    c.add_argument("--searches", required=True, type=Path, help="evaluation/searches.csv")
    c.add_argument("--predictions", type=Path, default=None,
                   help="evaluation/predictions.csv (without it: recommended and search best)")
    c.add_argument("--objectives", nargs="+", default=None,
                   help="objectives to confirm (default: every one evaluated)")
    c.add_argument("--out", required=True, type=Path, help="the candidates table (CSV)")
    c.set_defaults(func=run_candidates)

    r = sub.add_parser("run", help="one scene's confirmation: R interleaved repeats (timing job)")
    r.add_argument("--scene", required=True, type=Path, help="scene file (YAML)")
    r.add_argument("--cameras", required=True, type=Path, help="the scene's camera table")
    r.add_argument("--candidates", required=True, type=Path, help="`confirm candidates`' table")
    arguments.add_trace_arguments(r)
    r.add_argument("--repeats", type=arguments.non_negative_int, default=5,
                   help="repeats per configuration (default 5; 0 measures nothing)")
    r.add_argument("--seed", type=arguments.non_negative_int, default=0,
                   help="seed of the interleaved order (default 0)")
    r.add_argument("--warmup", type=arguments.non_negative_int, default=0,
                   help="discarded measurements before the plan (default 0: the drift probe "
                        "at the start warms up)")
    r.add_argument("--drift-repeats", type=arguments.positive_int, default=3,
                   help="repeats of each drift probe (default 3)")
    r.add_argument("--job", default=None, help="the job's name in the drift table "
                                               "(default confirm_<scene>)")
    r.add_argument("--drift", required=True, type=Path, help="the job's drift table (CSV)")
    r.add_argument("--out", required=True, type=Path,
                   help="output directory: plan.csv, raw.csv, medians.csv, confirm.json")
    r.set_defaults(func=run_confirm)

    tr = sub.add_parser("trade", help="what a repeat is worth: R in {1,3,5,9} on a few "
                                      "cameras, cost and interval width (timing job)")
    _add_session_arguments(tr)
    tr.add_argument("--candidates", required=True, type=Path, help="`confirm candidates`' table")
    tr.add_argument("--camera-count", type=arguments.positive_int, default=2,
                    help="cameras of the scene, evenly spaced along its path (default 2)")
    tr.add_argument("--repeats", type=arguments.positive_int, nargs="+", default=[1, 3, 5, 9],
                    help="the repeat counts compared (default 1 3 5 9)")
    tr.add_argument("--n-resamples", type=arguments.positive_int, default=1000,
                    help="bootstrap draws of each width (default 1000)")
    tr.add_argument("--out", required=True, type=Path, help="the trade table (CSV)")
    tr.add_argument("--raw", required=True, type=Path, help="its raw repeats (CSV)")
    arguments.add_drift_arguments(tr, "confirm_trade")
    tr.set_defaults(func=run_trade)

    fs = sub.add_parser("frame-size", help="Kendall τ of a search's top configurations at the "
                                           "traces' frame size and a larger one (timing job)")
    _add_session_arguments(fs)
    fs.add_argument("--camera-count", type=arguments.positive_int, default=3,
                    help="cameras of the scene, evenly spaced along its path (default 3)")
    fs.add_argument("--objectives", nargs="+", default=None,
                    help="objectives (default: those of the traces)")
    fs.add_argument("--top-k", type=arguments.positive_int, default=5,
                    help="the search's best distinct configurations ranked (default 5)")
    fs.add_argument("--repeats", type=arguments.positive_int, default=3,
                    help="interleaved repeats per configuration and size (default 3)")
    fs.add_argument("--size", nargs=2, type=arguments.positive_int, default=[128, 128],
                    metavar=("WIDTH", "HEIGHT"), help="the larger frame (default 128 128, §3.3)")
    fs.add_argument("--out", required=True, type=Path, help="the agreement table (CSV)")
    fs.add_argument("--raw", required=True, type=Path, help="the medians at both sizes (CSV)")
    arguments.add_drift_arguments(fs, "confirm_frame_size")
    fs.set_defaults(func=run_frame_size)

    o = sub.add_parser("overlap", help="do two runs' headline intervals overlap? (issue 15's "
                                       "target for two runs of one profile)")
    o.add_argument("first", type=Path, help="metrics/intervals.csv of the first run")
    o.add_argument("second", type=Path, help="metrics/intervals.csv of the second run")
    o.add_argument("--values", choices=("confirmed", "single"), default=None,
                   help="compare only these values (default: both where present)")
    o.add_argument("--out", type=Path, default=None, help="write the comparison (CSV)")
    o.set_defaults(func=run_overlap)

    g = sub.add_parser("gather", help="join the scenes' confirmations")
    g.add_argument("--medians", required=True, nargs="+", type=Path, help="per-scene medians.csv")
    g.add_argument("--raw", required=True, nargs="+", type=Path, help="per-scene raw.csv")
    g.add_argument("--out-medians", required=True, type=Path)
    g.add_argument("--out-raw", required=True, type=Path)
    g.set_defaults(func=run_gather)

    d = sub.add_parser("drift", help="flag the timing jobs whose drift exceeds the confirmed "
                                     "spread")
    d.add_argument("--medians", required=True, type=Path,
                   help="the gathered confirmed medians (confirm gather --out-medians)")
    d.add_argument("--drift", nargs="*", type=Path, default=[],
                   help="every timing job's drift table")
    d.add_argument("--spread", choices=("iqr", "mad"), default="iqr",
                   help="the confirmed spread drift is compared with (default iqr)")
    d.add_argument("--factor", type=arguments.positive_number, default=1.0,
                   help="flag |ratio - 1| > factor x relative spread (default 1)")
    d.add_argument("--out", required=True, type=Path)
    d.set_defaults(func=run_drift)


def run_candidates(args) -> int:
    from bvhtune.contracts import read_table, write_table
    from bvhtune.evaluate.confirm import candidates_from_evaluation

    searches = read_table(args.searches, "searches")
    predictions = None if args.predictions is None else read_table(args.predictions,
                                                                   "predictions")
    table = candidates_from_evaluation(searches, predictions, objectives=args.objectives)
    write_table(table, args.out, "confirm_candidates")
    print(f"{len(table)} candidates of {table.groupby(['scene', 'camera']).ngroups} cameras "
          f"-> {args.out}", file=sys.stderr)
    return 0


def _scene_name(path: Path) -> str:
    """The scene's name without loading it (its settings, the detail among them, come from
    the traces): a scene file's ``name`` (default its stem), a mesh file's stem."""
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        with open(path) as handle:
            return str((yaml.safe_load(handle) or {}).get("name", path.stem))
    return path.stem


def _scene_settings(traces, scene_name):
    """The measurement settings of the scene's traces (the baseline's), checked equal."""
    from bvhtune.evaluate.measure import trace_settings
    from bvhtune.tune.store import iter_trace_files

    settings = trace_settings(iter_trace_files(traces))
    if scene_name not in settings:
        raise UserError(f"--traces: no trace of scene {scene_name!r} among them "
                        f"(scenes {sorted(settings)})")
    return settings[scene_name]


def run_confirm(args) -> int:
    import json

    import pandas as pd

    from bvhtune.contracts import read_table, write_table
    from bvhtune.evaluate.confirm import confirm
    from bvhtune.scene import load_scene
    from bvhtune.scene.cameras import read_cameras
    from bvhtune.tune.drift import DRIFT_COLUMNS, DriftMonitor
    from bvhtune.tune.store import write_json_atomic

    candidates = read_table(args.candidates, "confirm_candidates")
    settings = _scene_settings(args.traces, _scene_name(args.scene))
    scene = load_scene(args.scene, detail=settings.detail)
    cameras = read_cameras(args.cameras)
    mine = candidates[candidates["scene"].astype(str) == scene.name]
    objectives = sorted(mine["objective"].unique())
    job = args.job or f"confirm_{scene.name}"
    drift = pd.DataFrame(columns=list(DRIFT_COLUMNS))
    if args.repeats and len(mine):
        session = settings.session(scene)
        first = int(mine["camera"].min())
        with DriftMonitor(session, cameras[first], job=job, scene=scene.name,
                          camera_index=first, objectives=objectives,
                          repeats=args.drift_repeats, frame=settings.frame) as monitor:
            result = confirm(session, cameras, mine, repeats=args.repeats, seed=args.seed,
                             frame=settings.frame, warmup=args.warmup,
                             progress=lambda m: print(m, file=sys.stderr))
        drift = monitor.table
    else:
        result = confirm(None, cameras, mine, repeats=0)
    out = args.out
    write_table(result.plan, out / "plan.csv", "confirm_plan")
    write_table(result.raw, out / "raw.csv", "confirm_scene_raw")
    write_table(result.medians, out / "medians.csv", "confirm_scene_medians")
    write_table(drift, args.drift, "drift")
    write_json_atomic(out / "confirm.json", {
        "scene": scene.name, "repeats": args.repeats, "seed": args.seed,
        "warmup": args.warmup, "drift_repeats": args.drift_repeats,
        "candidates": int(len(mine)),
        # a unit is one (camera, configuration): what the repeats repeat
        "units": int(len(result.plan.drop_duplicates(["camera", "config_key"])))
        if len(result.plan) else 0,
        "measurements": int(len(result.raw)), "measure_s": result.measure_s,
        "settings": settings.to_dict(),
    })
    print(json.dumps({"scene": scene.name, "measurements": int(len(result.raw)),
                      "measure_s": round(result.measure_s, 3)}), file=sys.stderr)
    return 0


def run_gather(args) -> int:
    import pandas as pd

    from bvhtune.contracts import read_table, write_table

    medians = pd.concat([read_table(p, "confirm_scene_medians") for p in args.medians],
                        ignore_index=True)
    raw = pd.concat([read_table(p, "confirm_scene_raw") for p in args.raw], ignore_index=True)
    key = ["scene", "camera", "objective", "label", "split"]
    medians = medians.sort_values(key, kind="mergesort").reset_index(drop=True)
    raw = raw.sort_values(["scene", "order"], kind="mergesort").reset_index(drop=True)
    write_table(medians, args.out_medians, "confirmed_medians")
    write_table(raw, args.out_raw, "confirm_raw")
    print(f"{len(medians)} confirmed values", file=sys.stderr)
    return 0


def run_drift(args) -> int:
    import pandas as pd

    from bvhtune.contracts import read_table, write_table
    from bvhtune.tune.drift import DRIFT_COLUMNS, flag_drift

    medians = read_table(args.medians, "confirmed_medians")
    drifts = [read_table(p, "drift") for p in args.drift]
    drifts = [d for d in drifts if len(d)]
    drift = pd.concat(drifts, ignore_index=True) if drifts else \
        pd.DataFrame(columns=list(DRIFT_COLUMNS))
    flagged = flag_drift(drift.astype({"camera": int}) if len(drift) else drift, medians,
                         spread=args.spread, factor=args.factor)
    flagged = flagged.sort_values(["job", "objective"], kind="mergesort").reset_index(drop=True)
    write_table(flagged, args.out, "drift_summary")
    n = int(flagged["exceeds_spread"].sum()) if len(flagged) else 0
    print(f"{n} of {len(flagged)} drift rows exceed the confirmed spread", file=sys.stderr)
    return 0


def _add_session_arguments(p) -> None:
    p.add_argument("--scene", required=True, type=Path, help="scene file (YAML)")
    p.add_argument("--cameras", required=True, type=Path, help="the scene's camera table")
    arguments.add_trace_arguments(p)
    p.add_argument("--seed", type=arguments.non_negative_int, default=0,
                   help="seed of the interleaved order (default 0)")


def _session(args):
    """(scene, cameras, settings, session) with the settings of the scene's traces."""
    from bvhtune.scene import load_scene
    from bvhtune.scene.cameras import read_cameras

    settings = _scene_settings(args.traces, _scene_name(args.scene))
    scene = load_scene(args.scene, detail=settings.detail)
    return scene, read_cameras(args.cameras), settings, settings.session(scene)


@contextlib.contextmanager
def _drift(args, session, cameras, scene, picked, objectives, frame):
    """A trade study's drift (``--drift``): a
    :class:`~bvhtune.tune.drift.DriftMonitor` on its first camera around the block, its
    table written after it (empty without cameras)."""
    from bvhtune.contracts import write_table
    from bvhtune.tune.drift import DriftMonitor, drift_objectives, empty_drift

    if args.drift is None or not picked or not len(objectives):
        yield
        if args.drift is not None:
            write_table(empty_drift(), args.drift, "drift")
        return
    first = int(picked[0])
    with DriftMonitor(session, cameras[first], job=args.job, scene=scene.name,
                      camera_index=first, objectives=drift_objectives(objectives),
                      repeats=args.drift_repeats, frame=frame) as monitor:
        yield
    write_table(monitor.table, args.drift, "drift")


def _spaced(n: int, k: int) -> list[int]:
    """``k`` camera indices evenly spaced over ``0..n-1`` (the path's start and end)."""
    import numpy as np

    return sorted({int(round(x)) for x in np.linspace(0, n - 1, min(k, n))})


def run_trade(args) -> int:
    from bvhtune.contracts import read_table, write_table
    from bvhtune.evaluate.confirm import confirm
    from bvhtune.evaluate.tradeoff.confirm_repeats import repeats_trade

    scene, cameras, settings, session = _session(args)
    candidates = read_table(args.candidates, "confirm_candidates")
    mine = candidates[candidates["scene"].astype(str) == scene.name]
    picked = [c for c in _spaced(len(cameras), args.camera_count)
              if c in set(mine["camera"].astype(int))]
    mine = mine[mine["camera"].astype(int).isin(picked)]
    objectives = sorted(mine["objective"].unique())
    with _drift(args, session, cameras, scene, picked, objectives, settings.frame):
        result = confirm(session, cameras, mine, repeats=max(args.repeats), seed=args.seed,
                         frame=settings.frame, warmup=1,
                         progress=lambda m: print(m, file=sys.stderr))
    trade = repeats_trade(result.raw, objectives, args.repeats, n_resamples=args.n_resamples,
                          random_state=args.seed)
    trade.insert(0, "scene", scene.name)
    trade.insert(1, "cameras", len(picked))
    write_table(result.raw, args.raw, "confirm_trade_raw")
    write_table(trade, args.out, "confirm_trade")
    return 0


def run_frame_size(args) -> int:
    from bvhtune.contracts import write_table
    from bvhtune.evaluate.protocol import load_traces
    from bvhtune.evaluate.tradeoff.confirm_repeats import frame_size_agreement
    scene, cameras, settings, small = _session(args)
    width, height = args.size
    if (width, height) == (settings.width, settings.height):
        raise UserError(f"--size {width} {height} is the traces' own frame size")
    large = dataclasses.replace(settings, width=width, height=height).session(scene)
    traces, _, _ = load_traces(args.traces)
    traces = traces[traces["scene"].astype(str) == scene.name]
    objectives = args.objectives or sorted(traces["objective"].unique())
    picked = _spaced(len(cameras), args.camera_count)
    # the drift at the traces' frame size (the one every other job measures at)
    with _drift(args, small, cameras, scene, picked, objectives, settings.frame):
        _, medians, agreement = frame_size_agreement(
            traces, [small, large], cameras, picked, objectives=objectives, top_k=args.top_k,
            repeats=args.repeats, seed=args.seed)
    write_table(medians, args.raw, "frame_size_medians")
    write_table(agreement, args.out, "frame_size_agreement")
    return 0


def run_overlap(args) -> int:
    """Exit 0 when every pooled headline interval of the two runs overlaps, else 1."""
    import pandas as pd

    from bvhtune.atomic import write_csv_atomic
    from bvhtune.contracts import read_table
    from bvhtune.evaluate.intervals import interval_overlap

    parts = []
    tables = [read_table(path, "intervals") for path in (args.first, args.second)]
    kinds = [args.values] if args.values else sorted(set(tables[0]["values"]))
    for kind in kinds:
        a, b = (t[(t["values"] == kind) & (t["scene"] == "all")] for t in tables)
        parts.append(interval_overlap(a, b).assign(values=kind))
    table = pd.concat(parts, ignore_index=True)
    # a statistic without an interval (e.g. no break-even point) is not a disagreement
    defined = table[["low_a", "high_a", "low_b", "high_b"]].notna().all(axis=1)
    undefined = int((~defined).sum())
    table = table[defined].reset_index(drop=True)
    if args.out is not None:
        write_csv_atomic(table, args.out)
    apart = table[~table["overlap"]]
    for r in apart.to_dict("records"):
        print(f"{r['values']}: {r['objective']} {r['predictor']} {r['statistic']}: "
              f"[{r['low_a']:.4g}, {r['high_a']:.4g}] and [{r['low_b']:.4g}, {r['high_b']:.4g}] "
              f"do not overlap")
    print(f"{len(table) - len(apart)} of {len(table)} pooled headline intervals overlap"
          + (f" ({undefined} without an interval in a run left out)" if undefined else ""))
    return 0 if apart.empty else 1
