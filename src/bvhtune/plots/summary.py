"""``results/summary.md``: our numbers beside the paper's, and what they were measured on.

The first table puts every summary number of §5.1–5.2 (:data:`bvhtune.plots.paper.
PAPER_NUMBERS`) beside ours, computed by :mod:`bvhtune.evaluate.metrics` and read from the
``bvhtune metrics`` tables:

* Fig. 4 — the median speedup of the converged configuration over the recommended one per
  scene (``converged_summary.csv``), for both objectives (the paper does not say which
  objective its 11% and 2–4% refer to);
* the geometric-mean speedup over the search and fraction of the roofline, all scenes
  pooled (``summary.csv``, ``scene = "all"``);
* the best per-scene geo-mean overhead reduction, with the scene it is reached on (the
  paper's "up to 87.5% (for the sponza scene)");
* the mean break-even point of the plotted points, and the excluded counts.

Then per-scene tables, the models' sizes and costs, how many predictions were measured,
the measured run time against the estimate, the machine (CPU model, core count, memory),
the versions of Python, Embree, numba and the other packages, and the configuration that
ran — so that two summaries can be compared honestly.
"""

from __future__ import annotations

import ctypes
import datetime as _dt
import json
import math
import os
import platform
from importlib import metadata
from pathlib import Path
from typing import Any, Iterable, Sequence

import pandas as pd

from bvhtune.atomic import write_text_atomic as _write_text_atomic
from bvhtune.evaluate.tables import read_table
from bvhtune.plots.paper import PAPER_MACHINE, PAPER_NUMBERS

__all__ = [
    "PACKAGES",
    "comparison_rows",
    "convergence_line",
    "run_size",
    "embree_version",
    "machine_info",
    "BENCHMARK_STAGES",
    "benchmark_stage",
    "read_benchmarks",
    "run_time_section",
    "software_versions",
    "summary_markdown",
    "write_summary",
    "write_text_atomic",
]

#: the packages whose versions the summary records (distribution names)
PACKAGES = ("bvhtune", "numpy", "numba", "llvmlite", "embreex", "scipy", "pandas",
            "scikit-learn", "matplotlib", "trimesh", "snakemake", "pyyaml", "jsonschema",
            "pillow")

_PREDICTOR_NAMES = {"nearest": "nearest neighbour", "rbf": "RBF"}
_OBJECTIVE_NAMES = {"render_time": "render time", "total_time": "total time",
                    "render_cost": "render cost"}


# -- the machine and the software ----------------------------------------------------------
def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _memory_bytes() -> int | None:
    from bvhtune.machine import meminfo_bytes

    return meminfo_bytes("MemTotal")


def machine_info() -> dict[str, Any]:
    """CPU model, logical cores, cores usable by this process, memory, OS."""
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count()
    return {
        "cpu": _cpu_model(),
        "logical_cores": os.cpu_count(),
        "usable_cores": usable,
        "memory_bytes": _memory_bytes(),
        "os": platform.platform(),
        "hostname": platform.node(),
    }


def embree_version() -> str:
    """Embree's own version (rtcGetDeviceProperty, RTC_DEVICE_PROPERTY_VERSION_*) and the
    library file, or why it could not be read."""
    try:
        from bvhtune.bvh.embree_api import embree_library, find_embree_library, get_device

        lib = embree_library()
        prop = lib.rtcGetDeviceProperty
        prop.restype = ctypes.c_ssize_t
        prop.argtypes = [ctypes.c_void_p, ctypes.c_int]
        handle = get_device().handle
        # RTC_DEVICE_PROPERTY_VERSION_MAJOR = 1, _MINOR = 2, _PATCH = 3
        major, minor, patch = (int(prop(handle, k)) for k in (1, 2, 3))
        return f"{major}.{minor}.{patch} ({find_embree_library().name})"
    except Exception as exc:  # a summary must not fail for want of a version string
        return f"unknown ({type(exc).__name__}: {exc})"


def software_versions() -> dict[str, str]:
    """Python, Embree and :data:`PACKAGES` (installed distribution versions)."""
    versions = {"python": f"{platform.python_version()} ({platform.python_implementation()})",
                "embree": embree_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


# -- inputs --------------------------------------------------------------------------------
#: the measuring stages by their jobs' names (workflow/rules: a benchmark file is named by
#: its job): a name, or a prefix ending in "_"; the first match wins
BENCHMARK_STAGES = (
    ("probe_", "probe"),
    ("tune_", "tune"),
    ("evaluate", "evaluate"),
    ("evaluate_", "evaluate, the other camera normalisations"),
    ("confirm_trade", "confirmation: what a repeat is worth"),
    ("confirm_frame_size", "confirmation: the frame size"),
    ("confirm_", "confirmation"),
    ("sensitivity_morris_", "sensitivity: Morris"),
    ("reduced_", "sensitivity: reduced searches"),
    ("tradeoff_", "trade-off studies"),
)


def benchmark_stage(job: str) -> str:
    """The stage of a measuring job (:data:`BENCHMARK_STAGES`); else the part of the name
    before its first underscore."""
    for key, stage in BENCHMARK_STAGES:
        if job == key or (key.endswith("_") and job.startswith(key)):
            return stage
    return job.split("_", 1)[0]


def _english_list(words: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return words[0] if len(words) == 1 else f"{', '.join(words[:-1])} and {words[-1]}"


def read_benchmarks(paths: Iterable[str | os.PathLike]) -> pd.DataFrame:
    """``job`` (file stem), ``stage`` (:func:`benchmark_stage`) and ``wall_s`` of Snakemake
    benchmark files (TSV, column ``s``)."""
    rows = []
    for path in paths:
        path = Path(path)
        try:
            table = pd.read_csv(path, sep="\t")
        except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
            raise ValueError(f"{path}: not a Snakemake benchmark file ({exc})") from None
        if "s" not in table.columns or table.empty:
            raise ValueError(f"{path}: a Snakemake benchmark file has a column 's' and a row")
        rows.append({"job": path.stem, "stage": benchmark_stage(path.stem),
                     "wall_s": float(table["s"].iloc[0])})
    return pd.DataFrame(rows, columns=["job", "stage", "wall_s"])


def run_time_section(bench: pd.DataFrame | None, estimate: str | None) -> list[str]:
    """The summary's run time: the measuring jobs' wall time per stage (``bench``, from
    :func:`read_benchmarks`), then the estimate printed before the run (its markdown)."""
    out = []
    if bench is not None and len(bench):
        per_stage = bench.groupby("stage", sort=False)["wall_s"].agg(["count", "sum"])
        rows = [{"stage": stage, "jobs": int(r["count"]), "wall": f"{r['sum']:.1f} s"}
                for stage, r in per_stage.iterrows()]
        rows.append({"stage": "all of them", "jobs": int(per_stage["count"].sum()),
                     "wall": f"{per_stage['sum'].sum():.1f} s"})
        # the estimate (bvhtune.plots.estimate) prices the baselines, the evaluation and,
        # when it runs, the confirmation: name only the rows of this table it covers
        covered = [stage for stage in ("tune", "evaluate", "confirmation")
                   if stage in per_stage.index]
        out += ["## Run time", "",
                "Wall time of the measuring jobs (Snakemake benchmark files). They run one "
                "at a time, each claiming every core."
                + (f" The estimate printed before the run covers the {_english_list(covered)} "
                   f"row{'s' if len(covered) > 1 else ''}:" if estimate and covered else ""),
                "", _markdown_table(rows, [("stage", "stage"), ("jobs", "jobs"),
                                            ("wall", "wall time")]), ""]
    if estimate:
        # the estimate's own heading becomes a sub-heading here
        out += ["<details><summary>The estimate</summary>", "",
                estimate.strip().replace("\n# ", "\n### ").replace("# ", "### ", 1), "",
                "</details>", ""]
    return out


def _read_json(path: Path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"not found: {path}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc.msg})") from None


# -- the comparison ------------------------------------------------------------------------
def _fmt(value: float, digits: int = 3, percent: bool = False) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return f"{100 * value:.1f}%" if percent else f"{value:.{digits}g}"


def _pooled(summary: pd.DataFrame, objective: str, predictor: str) -> pd.Series | None:
    rows = summary[(summary["objective"] == objective) & (summary["predictor"] == predictor)
                   & (summary["scene"] == "all")]
    return None if rows.empty else rows.iloc[0]


def _median_speedup(converged: pd.DataFrame, objective: str, scene: str) -> float:
    rows = converged[(converged["objective"] == objective) & (converged["scene"] == scene)]
    return float(rows["median_speedup"].iloc[0]) if len(rows) else float("nan")


#: the paper's run (§5.2.1): 80 iterations per search, 100 cameras per scene, 15 splits
PAPER_RUN = {"iterations": 80, "cameras": 100, "splits": 15}
#: which paper numbers depend on the iterations per search N: directly (through T / N, the
#: search's accumulated time, †) or through the best configuration found in N iterations (‡)
N_DEPENDENCE = {"geomean_speedup_over_search": "†", "best_overhead_reduction": "†",
                "mean_break_even": "†", "break_even_excluded": "†",
                "converged_median_speedup": "‡", "geomean_roofline_fraction": "‡"}
OVERHEAD_FORMULA = "1 − (G(1+o_p) − 1)/(G(1+o_s) − 1)"


def run_size(converged_speedups: pd.DataFrame, info: dict) -> dict[str, Any]:
    """N (iterations per search), cameras per scene and splits of a run, from the metrics'
    ``converged_speedups.csv`` and ``evaluation.json``; a quantity that varies is a range."""
    def span(values) -> Any:
        values = sorted({int(v) for v in values})
        if not values:
            return None
        return values[0] if len(values) == 1 else f"{values[0]}–{values[-1]}"

    cameras = converged_speedups.groupby(["scene", "objective"]).size()
    return {"iterations": span(converged_speedups["n_iterations"]),
            "cameras": span(cameras.to_numpy()), "splits": info.get("splits")}


def comparison_rows(summary: pd.DataFrame, converged: pd.DataFrame,
                    run: dict | None = None) -> list[dict[str, str]]:
    """The rows of the main table: result, section, the paper's value, ours.

    With ``run`` (:func:`run_size`) the table starts with the run's N, cameras and splits
    beside the paper's, and when N differs from the paper's 80 the values that depend on
    N are marked (:data:`N_DEPENDENCE`).
    """
    rows: list[dict[str, str]] = []
    mark_n = run is not None and run.get("iterations") != PAPER_RUN["iterations"]
    if run is not None:
        for key, label in (("iterations", "Iterations per search N"),
                           ("cameras", "Cameras per scene"),
                           ("splits", "Random 80/20 splits")):
            rows.append({"result": label, "section": "§5.2.1", "paper": str(PAPER_RUN[key]),
                         "ours": "n/a" if run.get(key) is None else str(run[key])})

    def marked(key: str, text: str) -> str:
        return f"{text} {N_DEPENDENCE[key]}" if mark_n and key in N_DEPENDENCE else text
    scenes = [s for s in converged["scene"].unique() if s != "all"]
    objectives = [o for o in ("render_time", "total_time")
                  if (converged["objective"] == o).any()]

    def fig4_ours(scene: str) -> str:
        return " / ".join(f"{_fmt(_median_speedup(converged, o, scene))} "
                          f"({_OBJECTIVE_NAMES[o]})" for o in objectives)

    for number in PAPER_NUMBERS:
        if number.key == "converged_median_speedup":
            targets = [number.scene] if number.scene != "others" else \
                [s for s in scenes if s != "sponza"]
            for scene in targets:
                if scene not in scenes:
                    continue
                rows.append({"result": f"Fig. 4 median speedup of the converged configuration "
                                       f"over the recommended one, {scene}",
                             "section": number.section, "paper": number.text(),
                             "ours": marked(number.key, fig4_ours(scene))})
            continue
        objective, predictor = number.objective, number.predictor
        who = _PREDICTOR_NAMES.get(predictor, "")
        what = _OBJECTIVE_NAMES.get(objective, "")
        if number.key == "break_even_excluded":
            parts = [_pooled(summary, objective, p) for p in ("nearest", "rbf")]
            parts = [p for p in parts if p is not None]
            parallel = sum(int(p["n_parallel"]) for p in parts)
            better = sum(int(p["n_predictor_better"]) for p in parts)
            total = sum(int(p["n"]) for p in parts)
            rows.append({"result": f"Fig. 8 points excluded ({what}): negative break-even "
                                   f"(predictor better) + beyond 10000 (parallel)",
                         "section": number.section, "paper": "875 = 845 + 30 (of all points)",
                         "ours": marked(number.key,
                                        f"{better + parallel} = {better} + {parallel} (of {total})")})
            continue
        pooled = _pooled(summary, objective, predictor)
        if pooled is None:
            continue
        percent = number.key in ("geomean_roofline_fraction", "best_overhead_reduction")
        if number.key == "geomean_speedup_over_search":
            result = f"Geo-mean speedup over the search, {who}, {what}"
            ours = _fmt(pooled["geomean_speedup_over_search"])
        elif number.key == "geomean_roofline_fraction":
            result = f"Geo-mean fraction of the roofline, {who}, {what}"
            ours = _fmt(pooled["geomean_roofline_fraction"], percent=True)
        elif number.key == "best_overhead_reduction":
            per_scene = summary[(summary["objective"] == objective)
                                & (summary["predictor"] == predictor)
                                & (summary["scene"] != "all")]
            per_scene = per_scene[per_scene["geomean_overhead_reduction"].notna()]
            result = (f"Best geo-mean overhead reduction over the scenes, "
                      f"{OVERHEAD_FORMULA}, {who}, {what}")
            if per_scene.empty:
                ours = "n/a"
            else:
                best = per_scene.loc[per_scene["geomean_overhead_reduction"].idxmax()]
                ours = (f"{_fmt(best['geomean_overhead_reduction'], percent=True)} "
                        f"({best['scene']})")
                if "median_overhead_reduction" in best.index:
                    ours += (f"; per-row median there "
                             f"{_fmt(best['median_overhead_reduction'], percent=True)}")
            if number.scene:
                result += f" (paper: {number.scene})"
        elif number.key == "mean_break_even":
            result = f"Mean break-even iteration, {who}, {what} (plotted points)"
            ours = (f"{_fmt(pooled['break_even_mean'], digits=4)} "
                    f"({int(pooled['n_break_even'])} points)")
        else:  # pragma: no cover - a new paper number needs a row here
            raise ValueError(f"no summary row for paper number {number.key!r}")
        rows.append({"result": result, "section": number.section,
                     "paper": number.text(percent=percent), "ours": marked(number.key, ours)})
    return rows


def convergence_line(speedups: pd.DataFrame, fraction: float = 0.1) -> str:
    """One sentence: the share of searches whose best came in their last ``fraction`` of
    iterations, per objective (:func:`bvhtune.evaluate.metrics.late_best_share`)."""
    from bvhtune.evaluate.metrics import late_best_share

    if "best_iteration" not in speedups.columns:
        return ""
    parts = [f"{_fmt(r['share'], percent=True)} of the {_OBJECTIVE_NAMES.get(r['objective'], r['objective'])} "
             f"searches ({r['late']} of {r['searches']})"
             for r in late_best_share(speedups, fraction).to_dict("records")]
    return (f"Convergence: {' and '.join(parts)} found their best configuration in the last "
            f"{100 * fraction:.0f}% of their iterations; the paper chose 80 iterations as "
            "\"sufficient for the search to converge\" (§5.2.1).")


def _markdown_table(rows: Sequence[dict[str, Any]], columns: Sequence[tuple[str, str]]) -> str:
    header = "| " + " | ".join(title for _, title in columns) + " |"
    rule = "|" + "|".join("---" for _ in columns) + "|"
    lines = [header, rule]
    for row in rows:
        lines.append("| " + " | ".join(str(row[key]) for key, _ in columns) + " |")
    return "\n".join(lines)


def _frame_table(frame: pd.DataFrame, formats: dict[str, Any] | None = None) -> str:
    formats = formats or {}
    rows = []
    for record in frame.to_dict("records"):
        out = {}
        for key, value in record.items():
            if key in formats:
                out[key] = formats[key](value)
            elif isinstance(value, float):
                out[key] = _fmt(value, digits=4)
            else:
                out[key] = value
        rows.append(out)
    return _markdown_table(rows, [(c, c) for c in frame.columns])


def normalisation_rows(main: tuple[pd.DataFrame, dict],
                       others: Sequence[tuple[pd.DataFrame, dict]]) -> pd.DataFrame:
    """The pooled (all scenes) results of the same evaluation under each camera
    normalisation: one row per reading, objective and predictor.  ``main`` and ``others``
    are (``summary.csv`` table, ``evaluation.json`` contents); the main run is marked
    ``profile``."""
    rows = []
    for (table, info), role in [(main, "profile"), *((o, "") for o in others)]:
        pooled = table[table["scene"] == "all"]
        for record in pooled.to_dict("records"):
            rows.append({"camera_normalisation": str(info.get("camera_normalisation", "n/a"))
                         + (" (profile)" if role else ""),
                         "objective": record["objective"], "predictor": record["predictor"],
                         "geomean_speedup_over_search": record["geomean_speedup_over_search"],
                         "geomean_roofline_fraction": record["geomean_roofline_fraction"],
                         "geomean_overhead_reduction": record["geomean_overhead_reduction"],
                         "rendered": info.get("rendered")})
    out = pd.DataFrame(rows)
    return out.sort_values(["objective", "predictor"], kind="mergesort").reset_index(drop=True) \
        if len(out) else out


def _scene_origins(scene_info: Sequence[str | os.PathLike]) -> str:
    """'7 stand-in scenes', '1 mesh scene (cornell_box)', ... from the scene-info files."""
    if not scene_info:
        return "the scenes listed below"
    from bvhtune.plots.previews import read_scene_info

    stand_ins, meshes, unknown = [], [], []
    for path in scene_info:
        info = read_scene_info(path)
        origin = str(info.get("origin", ""))  # absent in scene-info files of older runs
        bucket = stand_ins if origin.startswith("stand-in") else meshes if origin == "meshes" \
            else unknown
        bucket.append(info["name"])
    parts = []
    if stand_ins:
        parts.append(f"{len(stand_ins)} generated stand-in scene{'s' if len(stand_ins) != 1 else ''} "
                     f"of §5 ({', '.join(stand_ins)})")
    if meshes:
        parts.append(f"{len(meshes)} scene{'s' if len(meshes) != 1 else ''} of real mesh files "
                     f"({', '.join(meshes)})")
    if unknown:
        parts.append(f"{len(unknown)} scene{'s' if len(unknown) != 1 else ''} ({', '.join(unknown)})")
    return " and ".join(parts)


def _trust_sections(metrics_dir: Path, drift, confirm_meta, confirm_trade,
                    frame_size) -> list[str]:
    """Issue 15's sections: the headline numbers with their intervals (confirmed and
    single), the confirmation's cost and trade, and every timing job's drift
    (bvhtune.plots.intervals)."""
    from bvhtune.plots.intervals import confirmation_section, drift_section, interval_section

    out: list[str] = []
    intervals = metrics_dir / "intervals.csv"
    if intervals.exists():
        out += interval_section(read_table(intervals, "intervals"),
                                read_table(metrics_dir / "converged_intervals.csv",
                                           "converged_intervals"))
    trade = read_table(confirm_trade, "confirm_trade") if confirm_trade else None
    sizes = read_table(frame_size, "frame_size_agreement") if frame_size else None
    out += confirmation_section([_read_json(Path(m)) for m in confirm_meta], trade, sizes)
    if drift:
        paths = [drift] if isinstance(drift, (str, os.PathLike)) else list(drift)
        tables = [t for t in (read_table(p) for p in paths) if len(t)]
        out += drift_section(pd.concat(tables, ignore_index=True) if tables else None)
    return out


def summary_markdown(*, metrics_dir: str | os.PathLike, evaluation: str | os.PathLike,
                     scene_info: Sequence[str | os.PathLike] = (),
                     config: str | os.PathLike | None = None,
                     estimate: str | os.PathLike | None = None,
                     benchmarks: Sequence[str | os.PathLike] = (),
                     normalisations: Sequence[str | os.PathLike] = (),
                     sensitivity: Sequence[str | os.PathLike] = (),
                     drift: str | os.PathLike | Sequence[str | os.PathLike] = (),
                     confirm_meta: Sequence[str | os.PathLike] = (),
                     confirm_trade: str | os.PathLike | None = None,
                     frame_size: str | os.PathLike | None = None,
                     machine: dict | None = None, versions: dict | None = None,
                     now: _dt.datetime | None = None) -> str:
    """The whole summary as markdown (see the module docstring).

    ``normalisations``: directories of the same evaluation under the other camera
    normalisations, each with ``evaluation/evaluation.json`` and ``metrics/summary.csv``.
    """
    metrics_dir = Path(metrics_dir)
    summary = read_table(metrics_dir / "summary.csv", "summary")
    converged = read_table(metrics_dir / "converged_summary.csv", "converged_summary")
    models = read_table(metrics_dir / "model_summary.csv", "model_summary")
    speedups = read_table(metrics_dir / "converged_speedups.csv", "converged_speedups")
    info = _read_json(Path(evaluation))
    run = run_size(speedups, info)
    config_text = Path(config).read_text() if config else None
    profile = None
    if config_text:
        import yaml

        profile = (yaml.safe_load(config_text) or {}).get("profile")
    machine = machine_info() if machine is None else machine
    versions = software_versions() if versions is None else versions
    now = now or _dt.datetime.now(_dt.timezone.utc)

    out: list[str] = []
    title = "# Reproduction summary" + (f": profile `{profile}`" if profile else "")
    out += [title, "",
            "*Hybrid Online Autotuning for Parallel Ray Tracing* (EGPGV 2019), reproduced on "
            f"{_scene_origins(scene_info)}.  Generated " + now.strftime("%Y-%m-%d %H:%M UTC") + " on "
            f"{machine['cpu']} ({machine['logical_cores']} logical cores).  Speedups are "
            "ratios (1.05 = 5% faster); the paper's values are quoted from the section "
            "given.", ""]

    out += ["## Our numbers beside the paper's", ""]
    out.append(_markdown_table(comparison_rows(summary, converged, run),
                               [("result", "Result"), ("section", "Paper §"),
                                ("paper", "Paper"), ("ours", "Ours")]))
    out += ["", "Ours: from the confirmation's medians (docs/confirmation.md; the single "
            "measurements, the paper's method, and both intervals under \"Intervals and the "
            "paper\")." if "geomean_roofline_fraction_single" in summary.columns else
            "Ours: single measurements, the paper's method (the confirmation is off)."]
    if run["iterations"] != PAPER_RUN["iterations"]:
        out += ["", f"This run's searches have N = {run['iterations']} iterations, the paper's "
                f"{PAPER_RUN['iterations']}: values marked † depend on N directly (the search's "
                "accumulated time T over N frames), values marked ‡ through the best "
                f"configuration found in N iterations, so they compare unlike runs."]
    line = convergence_line(speedups)
    if line:
        out += ["", line]
    out += ["", f"Overhead reduction: o_s = T/(N·t*) − 1 and o_p = t_p/t* − 1 against the virtual "
            f"baseline t* (§5.2.2); the geo-mean reduction is {OVERHEAD_FORMULA} with G the "
            "geometric mean over the group, the per-row median the median of 1 − o_p/o_s."]
    out += ["", "The paper measured on " + f"{PAPER_MACHINE['cpu']}, "
            f"{PAPER_MACHINE['hardware_threads']} hardware threads, {PAPER_MACHINE['memory']} "
            f"RAM ({PAPER_MACHINE['section']}), with the original scenes; timings here depend "
            "on this machine and the scenes, so compare shapes and ratios, not "
            "milliseconds.", ""]

    out += _trust_sections(metrics_dir, drift, confirm_meta, confirm_trade, frame_size)

    out += ["## Per scene", "",
            "Geometric means over the validation cameras of every split; break-even over the "
            "plotted points (the excluded counted separately).", ""]
    columns = ["objective", "predictor", "scene", "n", "geomean_speedup_over_search",
               "geomean_roofline_fraction", "geomean_overhead_reduction",
               *(["median_overhead_reduction"] if "median_overhead_reduction" in summary.columns
                 else []),
               "break_even_mean", "n_break_even", "n_predictor_better", "n_parallel"]
    out += [_frame_table(summary.loc[:, columns]), ""]
    out += ["Fig. 4, the converged configuration over the recommended one per camera:", ""]
    out += [_frame_table(converged), ""]

    variants = sorted(set(summary["predictor"]) - {"nearest", "rbf"})
    if variants:
        rbf = info.get("rbf", {})
        pooled = summary[(summary["scene"] == "all")
                         & summary["predictor"].isin(["rbf", *variants])]
        out += ["## RBF step rule", "",
                "The paper writes the myopic Greedy-GQ update with a constant α and gives neither "
                "its value nor a number of passes (§4.2). This reproduction's choice is `rbf`: "
                f"step `{rbf.get('step', 'normalised')}`, α = {rbf.get('learning_rate')}, "
                f"{rbf.get('n_epochs')} passes with α/(1 + {rbf.get('decay')}·pass). Evaluated "
                "beside it in the same pass, on the same samples and candidates: "
                + ", ".join(f"`{v}` ({info.get('rbf_variants', {}).get(v, {})})" for v in variants)
                + "; `rbf_bounded` is the paper's constant α wherever that is stable. "
                "All scenes pooled:", ""]
        columns = ["objective", "predictor", "n", "geomean_speedup_over_search",
                   "geomean_roofline_fraction", "geomean_overhead_reduction", "break_even_mean",
                   "n_predictor_better"]
        out += [_frame_table(pooled.loc[:, [c for c in columns if c in pooled.columns]]), ""]

    if normalisations:
        others = []
        for directory in normalisations:
            directory = Path(directory)
            others.append((read_table(directory / "metrics" / "summary.csv", "summary"),
                           _read_json(directory / "evaluation" / "evaluation.json")))
        out += ["## Camera normalisation", "",
                "The paper gives the camera and target coordinates the range −10 to 10 (Table 2) "
                "and \"a maximum of 10000\" (§4.2); `scene` normalises them by the scene's "
                "bounding box (docs/predictors.md). The same evaluation (splits, seeds, models) "
                "under each reading, all scenes pooled; `rendered` counts the predictions no "
                "search or earlier evaluation had measured:", "",
                _frame_table(normalisation_rows((summary, info), others)), ""]

    if sensitivity:  # issue 18: which parameters matter (bvhtune.plots.sensitivity)
        from bvhtune.plots.sensitivity import summary_section

        out += summary_section(sensitivity)
    out += ["## Models", "",
            "Per objective and predictor, over the splits: table entries or candidates, "
            "learned-state bytes, training and query time, and how often the ridge-regression "
            "oracle picks the RBF model's arg-max on the validation states (§4.2).", ""]
    out += [_frame_table(models), ""]

    out += ["## What was measured", ""]
    counts = [("scenes", ", ".join(info.get("scenes", []))),
              ("objectives", ", ".join(info.get("objectives", []))),
              ("trace files (one search each)", info.get("trace_files")),
              ("splits (train fraction)", f"{info.get('splits')} ({info.get('train_fraction')})"),
              ("split seeds", ", ".join(str(s) for s in info.get("split_seeds", []))),
              ("camera normalisation of the states", info.get("camera_normalisation",
                                                              "not recorded")),
              ("predictions", info.get("predictions")),
              ("... taken from the traces", info.get("reused_from_traces")),
              ("... measured (rendered / from the cache)",
               f"{info.get('measured')} ({info.get('rendered')} / {info.get('from_cache')})")]
    out += [_markdown_table([{"k": k, "v": v} for k, v in counts], [("k", "What"), ("v", "")]),
            ""]
    settings = info.get("settings", {})
    if settings:
        keys = sorted({k for s in settings.values() for k in s})
        rows = [{"scene": scene, **{k: s.get(k) for k in keys}} for scene, s in
                sorted(settings.items())]
        out += ["Measurement settings of the traces (one iteration = one BVH build + one frame "
                "at 1 spp, §5.2.1):", "",
                _markdown_table(rows, [("scene", "scene"), *[(k, k) for k in keys]]), ""]
    if scene_info:
        from bvhtune.plots.previews import read_scene_info

        rows = []
        for path in scene_info:
            s = read_scene_info(path)
            rows.append({"name": s["name"], "origin": s.get("origin", "unknown"),
                         "triangles": f"{s['triangles']:,}",
                         "meshes": s["meshes"], "lights": s["lights"],
                         "extent": _fmt(float(s.get("extent", float("nan"))), digits=4)})
        out += ["Scenes as measured:", "",
                _markdown_table(rows, [("name", "scene"), ("origin", "geometry"),
                                       ("triangles", "triangles"),
                                       ("meshes", "meshes"), ("lights", "lights"),
                                       ("extent", "extent")]), ""]

    out += run_time_section(read_benchmarks(benchmarks) if benchmarks else None,
                            Path(estimate).read_text() if estimate else None)

    out += ["## Machine", ""]
    memory = machine.get("memory_bytes")
    rows = [("CPU", machine["cpu"]), ("logical cores", machine["logical_cores"]),
            ("cores usable by the run", machine.get("usable_cores")),
            ("memory", f"{memory / 2**30:.1f} GiB" if memory else "unknown"),
            ("OS", machine.get("os")), ("host", machine.get("hostname"))]
    out += [_markdown_table([{"k": k, "v": v} for k, v in rows], [("k", ""), ("v", "")]), ""]
    out += ["## Software", ""]
    out += [_markdown_table([{"k": k, "v": v} for k, v in versions.items()],
                            [("k", "package"), ("v", "version")]), ""]
    if config_text:
        out += ["## Configuration", "", "```yaml", config_text.rstrip(), "```", ""]
    return "\n".join(out)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (temp file in the same directory + os.replace)."""
    return _write_text_atomic(path, text)


def write_summary(path: str | os.PathLike, **inputs) -> Path:
    """Write :func:`summary_markdown` of ``inputs`` to ``path`` (atomically)."""
    return write_text_atomic(path, summary_markdown(**inputs) + "\n")
