"""The stage contracts, written once: every artifact the pipeline writes, where it lives,
what it holds and which stage (and which modules) make it.

Each :class:`Artifact` names

* ``name``: how code and the workflow refer to it (``"predictions"``),
* ``path``: a template relative to the results directory (``"evaluation/predictions.csv"``,
  ``"{scene}/cameras.csv"``); :func:`path` fills it in,
* ``columns``: for tables, the columns every reader relies on, each ``"name:dtype"``
  (dtype one of :data:`DTYPES`) or a group ``"@parameters"`` (the 11 Table 1 names),
  ``"@indicators"`` / ``"@states"`` (the 17 Table 2 names, raw / ``norm_``), ``"@bounds"`` (the scene's box).  A writer may
  add columns; it may not leave one out,
* ``key``: the columns that identify a row,
* ``stage``: the stage (and workflow rule) that writes it; :data:`STAGES` lists, per
  stage, the modules its results depend on, which the workflow declares as inputs so that
  editing one reruns exactly what it can change.

Every table is read with :func:`read_table` and written with :func:`write_table`, so a
missing or wrong column is reported in one shape, naming the file::

    results/evaluation/predictions.csv: the prediction table lacks the column(s) ['value']
    results/traces.csv: column 'feasible' of the trace table must be bool, found int64

Adding a stage (docs/ARCHITECTURE.md, "Adding a stage"): :func:`register` its artifacts
in the stage's own module or here, add its modules to :data:`STAGES`, and write its rule
with ``artifact_path(...)`` outputs and ``stage_code(...)`` inputs.

This module imports only the standard library at import time: the workflow imports it
in Snakemake's own process, which need not have numpy or pandas.
``python -m bvhtune.contracts --markdown`` prints the contract section of
docs/ARCHITECTURE.md and ``--write docs/ARCHITECTURE.md`` updates it (a test keeps the two
equal).
"""

from __future__ import annotations

import os
import string
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

__all__ = [
    "Artifact", "ContractError", "DTYPES", "MEASUREMENT_COLUMNS", "REGISTRY", "STAGES", "artifact", "check_columns",
    "columns", "markdown", "path", "read_table", "register", "require", "stage_code", "write_table",
]

#: the column types a contract may declare (``any``: not checked)
DTYPES = ("str", "int", "float", "bool", "any")

#: kinds of artifact
KINDS = ("table", "json", "trace", "image", "figure", "text", "directory")


class ContractError(ValueError):
    """A table does not hold what its contract says (the message names file and column)."""


@dataclass(frozen=True)
class Artifact:
    name: str
    path: str
    stage: str
    kind: str = "table"
    title: str = ""
    columns: tuple[str, ...] = ()
    key: tuple[str, ...] = ()
    doc: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"artifact {self.name!r}: kind {self.kind!r} is not one of {KINDS}")
        for spec in self.columns:
            if not spec.startswith("@"):
                dtype = spec.partition(":")[2]
                if dtype not in DTYPES:
                    raise ValueError(f"artifact {self.name!r}: column {spec!r} needs a dtype "
                                     f"of {DTYPES}")

    @property
    def wildcards(self) -> tuple[str, ...]:
        return tuple(f for _, f, _, _ in string.Formatter().parse(self.path) if f)

    @property
    def label(self) -> str:
        return self.title or self.name.replace("_", " ")


#: every artifact by name (insertion order: the data flow)
REGISTRY: dict[str, Artifact] = {}

#: stage -> the source files (relative to the package) its results depend on.  A directory
#: stands for every module in it.  This module, bvhtune.atomic, bvhtune.lazy and
#: bvhtune.cli.arguments are in none: they check and write what a stage computes, import
#: its modules, or parse options the workflow always passes, so editing them (registering
#: a new stage's artifacts) reruns nothing.
STAGES: dict[str, tuple[str, ...]] = {
    "scene": ("scene", "cli/scene_commands.py"),
    "preview": ("scene", "render", "bvh", "cli/render_commands.py"),
    "tune": ("scene", "render", "bvh", "tune/baseline.py", "tune/nelder_mead.py",
             "tune/objectives.py", "tune/space.py", "tune/store.py", "cli/tune_commands.py",
             "cli/limits.py", "tune/drift.py"),
    "collect": ("tune/baseline.py", "tune/store.py", "cli/tune_commands.py"),
    "estimate": ("plots/estimate.py", "cli/plot_commands.py"),
    "evaluate": ("evaluate/protocol.py", "evaluate/measure.py", "predict", "tune/objectives.py",
                 "tune/space.py", "tune/store.py", "scene", "render", "bvh",
                 "cli/evaluate_commands.py"),
    # the confirmation (issue 15): the configurations the metrics compare, measured again
    "confirm": ("evaluate/confirm.py", "tune/drift.py", "tune/objectives.py",
                "tune/space.py", "tune/store.py", "scene", "render", "bvh",
                "cli/confirm_commands.py"),
    # what a repeat and a larger frame are worth (issue 15, docs/confirmation.md)
    "confirm_trade": ("evaluate/confirm.py", "evaluate/tradeoff/confirm_repeats.py",
                      "evaluate/tradeoff/repeats.py", "evaluate/tradeoff/common.py",
                      "evaluate/protocol.py", "tune/objectives.py", "tune/space.py",
                      "tune/store.py", "scene", "render", "bvh", "cli/confirm_commands.py"),
    "metrics": ("evaluate/metrics.py", "evaluate/confirm.py", "evaluate/confirmed.py",
                "evaluate/intervals.py", "cli/evaluate_commands.py"),
    "tradeoffs": ("evaluate/tradeoff/__init__.py", "evaluate/tradeoff/common.py",
                  "evaluate/tradeoff/frontier.py", "evaluate/tradeoff/hybrid_run.py",
                  "evaluate/tradeoff/model_size.py", "evaluate/tradeoff/repeats.py",
                  "evaluate/protocol.py", "evaluate/measure.py",
                  "evaluate/metrics.py", "predict", "tune/objectives.py", "tune/space.py",
                  "tune/store.py", "render", "bvh", "scene", "cli/tradeoff_commands.py"),
    "figures": ("plots/style.py", "cli/plot_commands.py"),
    "summary": ("plots/summary.py", "plots/paper.py", "plots/previews.py",
                "plots/intervals.py", "cli/plot_commands.py"),
    # which parameters matter (issue 18): Morris measured, Sobol on a surrogate, searches
    # over the top-k parameters and their comparison with the full searches
    "sensitivity": ("tune/sensitivity.py", "tune/baseline.py", "tune/objectives.py",
                    "tune/space.py", "tune/store.py", "scene", "render", "bvh",
                    "cli/sensitivity_commands.py"),
    "sensitivity_sobol": ("evaluate/sensitivity.py", "evaluate/protocol.py",
                          "tune/sensitivity.py", "tune/objectives.py", "tune/space.py",
                          "bvh/config.py", "cli/sensitivity_commands.py"),
    "reduced": ("tune/reduced.py", "tune/baseline.py", "tune/nelder_mead.py",
                "tune/objectives.py", "tune/space.py", "tune/store.py", "scene", "render",
                "bvh", "cli/sensitivity_commands.py"),
    "reduced_metrics": ("tune/reduced.py", "tune/baseline.py", "tune/store.py",
                        "evaluate/metrics.py", "evaluate/tradeoff/common.py",
                        "cli/sensitivity_commands.py"),
}


def register(item: Artifact) -> Artifact:
    """Add an artifact (a new stage's table) to the registry; a name is registered once."""
    if item.name in REGISTRY and REGISTRY[item.name] != item:
        raise ValueError(f"artifact {item.name!r} is registered twice")
    if item.stage not in STAGES:
        raise ValueError(f"artifact {item.name!r}: stage {item.stage!r} is not in STAGES "
                         f"(add its modules there first)")
    REGISTRY[item.name] = item
    return item


def artifact(name: str) -> Artifact:
    try:
        return REGISTRY[name]
    except KeyError:
        raise KeyError(f"no artifact {name!r} in bvhtune.contracts.REGISTRY") from None


def path(name: str, results: str | os.PathLike = "", **wildcards) -> str:
    """The path of an artifact below ``results``; wildcards not given stay ``{name}``."""
    template = artifact(name).path
    values = {w: wildcards.get(w, f"{{{w}}}") for w in artifact(name).wildcards}
    filled = template.format(**values)
    return f"{results}/{filled}" if str(results) else filled


def stage_code(stage: str, package_dir: str | os.PathLike) -> list[str]:
    """The source files a stage's results depend on (:data:`STAGES`), below the package
    directory ``package_dir`` (``src/bvhtune``), sorted."""
    if stage not in STAGES:
        raise KeyError(f"no stage {stage!r} in bvhtune.contracts.STAGES")
    root = Path(package_dir)
    files = set()
    for entry in STAGES[stage]:
        target = root / entry
        if target.is_dir():
            files.update(str(p) for p in target.glob("*.py"))
        else:
            files.add(str(target))
    return sorted(files)


# -- columns ------------------------------------------------------------------------------
def _group(name: str) -> list[tuple[str, str]]:
    # imported here: they need numpy, which the workflow's own process may lack
    if name == "@parameters":
        from bvhtune.bvh.config import PARAMETER_NAMES
        return [(n, "any") for n in PARAMETER_NAMES]
    from bvhtune.scene.indicators import INDICATOR_NAMES
    if name == "@indicators":
        return [(n, "float") for n in INDICATOR_NAMES]
    if name == "@states":
        return [(f"norm_{n}", "float") for n in INDICATOR_NAMES]
    if name == "@bounds":
        from bvhtune.scene.indicators import BOUNDS_NAMES
        return [(n, "float") for n in BOUNDS_NAMES]
    raise ValueError(f"unknown column group {name!r}")


def typed_columns(name: str) -> list[tuple[str, str]]:
    """(column, dtype) of an artifact's contract, groups expanded, in order."""
    out = []
    for spec in artifact(name).columns:
        if spec.startswith("@"):
            out.extend(_group(spec))
        else:
            column, _, dtype = spec.partition(":")
            out.append((column, dtype))
    return out


def columns(name: str) -> list[str]:
    """The column names of an artifact's contract, in order."""
    return [c for c, _ in typed_columns(name)]


def _dtype_ok(series, dtype: str) -> bool:
    from pandas.api import types

    if dtype == "any" or len(series) == 0:
        return True
    if dtype == "bool":
        return types.is_bool_dtype(series)
    if dtype in ("int", "float"):
        # a nullable integer column with gaps reads back as float: both are numbers
        return types.is_numeric_dtype(series) and not types.is_bool_dtype(series)
    return True


def require(table, wanted: Iterable[str], label: str, where: str | os.PathLike | None = None
            ) -> None:
    """Raise :class:`ContractError` naming ``where`` (a file, if any), the table and the
    columns of ``wanted`` that ``table`` lacks: the one shape of every column error."""
    missing = [c for c in wanted if c not in table.columns]
    if missing:
        prefix = f"{where}: " if where is not None else ""
        label = f"{label} " if label else ""
        raise ContractError(f"{prefix}the {label}table lacks the column(s) {missing}")


def check_columns(table, name: str, where: str | os.PathLike | None = None,
                  dtypes: bool = True, only: Iterable[str] | None = None) -> None:
    """Raise :class:`ContractError` when ``table`` lacks a column of artifact ``name``'s
    contract (or, with ``dtypes``, holds one of another type).  ``only`` restricts the check
    to those columns; ``where`` (a file) starts the message."""
    wanted = typed_columns(name)
    if only is not None:
        keep = set(only)
        wanted = [(c, d) for c, d in wanted if c in keep]
    require(table, [c for c, _ in wanted], artifact(name).label, where)
    prefix = f"{where}: " if where is not None else ""
    if dtypes:
        for column, dtype in wanted:
            if not _dtype_ok(table[column], dtype):
                raise ContractError(f"{prefix}column {column!r} of the {artifact(name).label} "
                                    f"table must be {dtype}, found {table[column].dtype}")


# -- reading and writing ------------------------------------------------------------------
#: measured columns that every feasible row has as a finite number (an infeasible row,
#: a configuration Embree refused, has none)
MEASURED_COLUMNS = ("build_s", "render_s", "node_visits", "triangle_tests", "rays", "value")


def _check_measured(table, file: Path) -> None:
    """A feasible row without a finite measurement would silently change every mean and
    ratio computed from the table: an error naming the file, line, camera and column."""
    import numpy as np
    import pandas as pd

    feasible = table["feasible"].to_numpy(bool)
    for column in MEASURED_COLUMNS:
        if column not in table.columns:
            continue
        values = pd.to_numeric(table[column], errors="coerce").to_numpy(float)
        bad = np.flatnonzero(feasible & ~np.isfinite(values))
        if len(bad):
            row = table.iloc[bad[0]]
            where = ", ".join(f"{k} {row[k]}" for k in ("scene", "camera", "objective",
                                                       "predictor", "split")
                              if k in table.columns)
            raise ContractError(
                f"{file}, line {bad[0] + 2} ({where}): a feasible row with {column} "
                f"{table[column].iloc[bad[0]]}; every feasible row needs a finite "
                f"measurement ({len(bad)} such row(s))"
            )


def read_table(file: str | os.PathLike, name: str | Iterable[str] | None = None):
    """Read a CSV table and check it against artifact ``name``'s contract (``None``: any
    table; a list of column names: a table that has those); errors name the file and the
    column.  ``feasible`` must hold True/False and
    every feasible row a finite measurement; ``scene`` is read as text."""
    import pandas as pd

    file = Path(file)
    try:
        table = pd.read_csv(file)
    except (FileNotFoundError, IsADirectoryError):
        raise FileNotFoundError(f"table not found: {file}") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ContractError(f"{file}: not a readable CSV table ({exc})") from None
    if isinstance(name, str):
        check_columns(table, name, file)
    elif name is not None:
        require(table, name, "", file)
    if "feasible" in table.columns:
        if not _dtype_ok(table["feasible"], "bool"):
            raise ContractError(f"{file}: column 'feasible' must be bool (True/False), "
                                f"found {table['feasible'].dtype}")
        _check_measured(table, file)
    if "scene" in table.columns:
        table["scene"] = table["scene"].astype(str)
    return table


def write_table(table, file: str | os.PathLike, name: str | None = None) -> Path:
    """Write ``table`` as CSV atomically, after checking it holds artifact ``name``'s
    columns (a writer that lost one fails here, not in the next stage)."""
    from bvhtune.atomic import write_csv_atomic

    if name is not None:
        check_columns(table, name, file, dtypes=False)
    return write_csv_atomic(table, file)


# -- the registry -------------------------------------------------------------------------
_MEASURED = ("feasible:bool", "build_s:float", "render_s:float", "node_visits:int",
             "triangle_tests:int", "rays:int")
#: the same, where an infeasible row leaves the counters empty (any: not type-checked)
_MEASURED_ANY = (*_MEASURED[:3], "node_visits:any", "triangle_tests:any", "rays:any")
#: what one measurement holds (one build + one frame, §5.2.1), in every table that has one
MEASUREMENT_COLUMNS = tuple(spec.partition(":")[0] for spec in _MEASURED)
#: columns that are wall-clock by definition (seconds measured, not computed): every
#: column named ``*_s`` (and its ``*_s_single`` twin) and ``relative_cost`` (a ratio of
#: measured seconds).  The deterministic twin (config/cost.yaml) compares every other
#: column of every table byte for byte, except :data:`RUN_ORDER_COLUMNS`.
WALL_CLOCK_COLUMNS = ("*_s", "*_s_single", "relative_cost")
#: provenance that depends on which job ran first, not on the seeds: ``measured`` (the
#: sensitivity study's: measured by this job, or replayed from the cache another job
#: filled before it)
RUN_ORDER_COLUMNS = ("measured",)
_TRACE = ("scene:str", "camera:int", "objective:str", "iteration:int", "@parameters",
          *_MEASURED, "value:float", "best_value:float", "@indicators", "@states")

_CONFIRM_RAW = ("scene:str", "camera:int", "config_key:str", "round:int", "order:int",
                *_MEASURED_ANY, "error:any")
_CONFIRM_MEDIANS = ("scene:str", "camera:int", "objective:str", "label:str", "split:int",
                    "config_key:str", "feasible:bool", "repeats:int", "confirmed_value:float",
                    "confirmed_mad:float", "confirmed_iqr:float", "confirmed_min:float",
                    "confirmed_max:float", *_MEASURED_ANY[1:], "shared_by:int")
_DRIFT = ("job:str", "scene:str", "camera:int", "objective:str", "repeats:int",
          "start_value:float", "end_value:float", "ratio:float", "elapsed_s:float")
_INTERVAL = ("objective:str", "predictor:any", "scene:str", "statistic:str", "values:str",
             "estimate:float", "low:float", "high:float", "n:int", "n_valid:int",
             "n_resamples:int", "confidence:float", "random_state:int")

for _item in (
    # scene stage
    Artifact("cameras", "{scene}/cameras.csv", "scene", title="camera",
             columns=("camera:int", "position_x:float", "position_y:float", "position_z:float",
                      "target_x:float", "target_y:float", "target_z:float",
                      "vertical_fov:float"),
             key=("camera",), doc="the §5.2.1 camera path (`bvhtune cameras`)"),
    Artifact("indicators", "{scene}/indicators.csv", "scene", title="indicator",
             columns=("camera:int", "camera_normalisation:str", "@indicators", "@bounds",
                      "@states"),
             key=("camera",), doc="the 17 Table 2 indicators per camera, raw and normalised"),
    Artifact("scene_info", "{scene}/scene_info.json", "scene", kind="json",
             doc="triangles, meshes, lights, materials as measured (`bvhtune scene-info`)"),
    Artifact("preview", "{scene}/preview.png", "preview", kind="image",
             doc="a progressive render from one camera"),
    Artifact("preview_info", "{scene}/preview.json", "preview", kind="json",
             doc="the preview's render statistics"),
    # tune stage
    Artifact("tune_chunk", "tune/{scene}/chunk_{chunk}", "tune", kind="directory",
             doc="one tune job's `--out`: the trace files of its chunk of cameras (below it "
                 "as `trace`'s path), the input of every stage that reads searches"),
    Artifact("trace", "traces/{scene}/{objective}/camera_{camera}.json", "tune", kind="trace",
             doc="one search (one camera, one objective); `{camera}` is 4 digits"),
    Artifact("probe_trace", "probe/traces/{scene}/{objective}/camera_0000.json", "tune",
             kind="trace", doc="the run-time estimate's probe (camera 0)"),
    Artifact("cache", "cache", "tune", kind="directory",
             doc="the measurement cache: one append-only segment per writing job"),
    Artifact("runtime_estimate", "runtime_estimate.md", "estimate", kind="text",
             doc="the profile's run time from the probes"),
    Artifact("traces", "traces.csv", "collect", title="trace", columns=_TRACE,
             key=("scene", "objective", "camera", "iteration"),
             doc="one row per search iteration (`bvhtune collect-traces`)"),
    Artifact("recommended_traces", "recommended.csv", "collect", title="recommended trace",
             columns=_TRACE, key=("scene", "objective", "camera"),
             doc="the recommended configuration's measurement per camera (iteration -1)"),
    # evaluate stage
    Artifact("splits", "evaluation/splits.csv", "evaluate", title="split",
             columns=("split:int", "split_seed:int", "scene:str", "camera:int", "role:str"),
             key=("split", "scene", "camera"), doc="the 80/20 splits (role train|validation)"),
    Artifact("predictions", "evaluation/predictions.csv", "evaluate", title="prediction",
             columns=("scene:str", "split:int", "camera:int", "objective:str", "predictor:str",
                      "config_key:str", "source:str", "@parameters", *_MEASURED,
                      "value:float"),
             key=("split", "scene", "camera", "objective", "predictor"),
             doc="every predicted configuration, measured on its validation camera"),
    Artifact("searches", "evaluation/searches.csv", "evaluate", title="search",
             columns=("scene:str", "camera:int", "objective:str", "iteration:int",
                      "@parameters", "config_key:str", *_MEASURED, "value:float"),
             key=("scene", "camera", "objective", "iteration"), doc="the baselines' iterations"),
    Artifact("evaluation_recommended", "evaluation/recommended.csv", "evaluate",
             title="recommended", columns=("scene:str", "camera:int", *_MEASURED),
             key=("scene", "camera"), doc="the recommended configuration per camera"),
    Artifact("models", "evaluation/models.csv", "evaluate", title="model",
             columns=("split:int", "objective:str", "predictor:str", "entries:int",
                      "memory_bytes:int", "train_s:float", "query_s:float",
                      "oracle_agreement:float"),
             key=("split", "objective", "predictor"), doc="size and cost of every trained model"),
    Artifact("evaluation_meta", "evaluation/evaluation.json", "evaluate", kind="json",
             doc="seeds, parameters, counts, settings and versions of the evaluation"),
    # confirmation stage (issue 15; bvhtune.evaluate.confirm)
    Artifact("confirm_candidates", "confirm/candidates.csv", "confirm",
             title="confirmation candidate",
             columns=("scene:str", "camera:int", "objective:str", "label:str", "split:int",
                      "@parameters"),
             key=("scene", "camera", "objective", "label", "split"),
             doc="what is confirmed: recommended, search_best, each predictor per split"),
    Artifact("confirm_plan", "confirm/{scene}/plan.csv", "confirm", title="confirmation plan",
             columns=("scene:str", "camera:int", "config_key:str", "round:int", "order:int",
                      "@parameters"),
             doc="one scene's interleaved plan: R rounds, each a seeded permutation"),
    Artifact("confirm_scene_raw", "confirm/{scene}/raw.csv", "confirm",
             title="confirmation repeat", columns=_CONFIRM_RAW,
             doc="one scene's repeats, in the order measured"),
    Artifact("confirm_scene_medians", "confirm/{scene}/medians.csv", "confirm",
             title="confirmed median", columns=_CONFIRM_MEDIANS,
             key=("scene", "camera", "objective", "label", "split"),
             doc="one scene's confirmed values (median, MAD, IQR of R repeats)"),
    Artifact("confirm_meta", "confirm/{scene}/confirm.json", "confirm", kind="json",
             doc="one confirmation job's repeats, seed, settings and measured seconds"),
    Artifact("drift", "drift/{job}.csv", "tune", title="drift",
             columns=_DRIFT, key=("job", "objective"),
             doc="one timing job's drift: its first camera's recommended configuration at "
                 "start and end (jobs tune_<scene>_<chunk>, confirm_<scene>)"),
    Artifact("confirmed_medians", "confirm/medians.csv", "confirm", title="confirmed median",
             columns=_CONFIRM_MEDIANS, key=("scene", "camera", "objective", "label", "split"),
             doc="every scene's confirmed values (the metrics read them)"),
    Artifact("confirm_raw", "confirm/raw.csv", "confirm", title="confirmation repeat",
             columns=_CONFIRM_RAW, doc="every repeat of every scene"),
    Artifact("drift_summary", "confirm/drift.csv", "confirm", title="drift summary",
             columns=(*_DRIFT, "relative_spread:float", "spread_source:str",
                      "exceeds_spread:bool"),
             key=("job", "objective"),
             doc="every job's drift, flagged where it exceeds the confirmed spread"),
    Artifact("confirm_trade", "confirm/trade.csv", "confirm_trade", title="repeats trade",
             columns=("scene:str", "cameras:int", "objective:str", "repeats:int",
                      "configurations:int", "measurements:int", "cost_s:float",
                      "relative_cost:float", "median_relative_width:float",
                      "confidence:float"),
             key=("scene", "objective", "repeats"),
             doc="what a repeat is worth: the confirmation's cost and precision per R"),
    Artifact("confirm_trade_raw", "confirm/trade_raw.csv", "confirm_trade",
             title="repeats-trade repeat", columns=_CONFIRM_RAW,
             doc="the repeats trade's raw repeats"),
    Artifact("frame_size_agreement", "confirm/frame_size.csv", "confirm_trade",
             title="frame-size agreement",
             columns=("scene:str", "camera:int", "objective:str", "size_a:str", "size_b:str",
                      "configurations:int", "kendall_tau:float", "same_best:bool"),
             key=("scene", "camera", "objective", "size_a", "size_b"),
             doc="Kendall τ of a search's top configurations at two frame sizes"),
    Artifact("frame_size_medians", "confirm/frame_size_medians.csv", "confirm_trade",
             title="frame-size median", columns=_CONFIRM_MEDIANS[:9],
             doc="the top configurations confirmed at each frame size (column size)"),
    # metrics stage
    Artifact("converged_speedups", "metrics/converged_speedups.csv", "metrics",
             title="converged speedup",
             columns=("scene:str", "camera:int", "objective:str", "n_iterations:int",
                      "recommended_value:float", "converged_value:float", "speedup:float",
                      "best_iteration:any"),
             key=("scene", "camera", "objective"), doc="Fig. 4: converged over recommended"),
    Artifact("converged_summary", "metrics/converged_summary.csv", "metrics",
             title="converged summary",
             columns=("objective:str", "scene:str", "n:int", "median_speedup:float",
                      "geomean_speedup:float", "min_speedup:float"),
             key=("scene", "objective"), doc="Fig. 4 per scene"),
    Artifact("predictor_metrics", "metrics/predictor_metrics.csv", "metrics",
             title="predictor metric",
             columns=("scene:str", "split:int", "camera:int", "predictor:str", "objective:str",
                      "n_iterations:int", "search_time:float", "search_infeasible:any",
                      "recommended_value:float", "roofline_value:float",
                      "predicted_value:float", "prediction_feasible:any",
                      "prediction_source:any", "predictor_time:float",
                      "speedup_over_search:float", "roofline_fraction:float",
                      "virtual_best_value:float", "search_overhead:float",
                      "predictor_overhead:float", "overhead_reduction:float",
                      "break_even:float", "break_even_method:any", "break_even_class:str"),
             key=("split", "scene", "camera", "objective", "predictor"),
             doc="§5.2 metrics per validation camera and predictor (Fig. 5-10)"),
    Artifact("summary", "metrics/summary.csv", "metrics", title="metric summary",
             columns=("objective:str", "predictor:str", "scene:str", "n:int",
                      "geomean_speedup_over_search:float", "median_speedup_over_search:float",
                      "fraction_faster_than_search:float", "geomean_roofline_fraction:float",
                      "geomean_overhead_reduction:float", "median_overhead_reduction:float",
                      "break_even_mean:float", "break_even_median:float",
                      "n_break_even:int", "n_predictor_better:int", "n_parallel:int",
                      "n_infeasible_predictions:int"),
             key=("scene", "objective", "predictor"), doc="the metrics per scene and pooled (all)"),
    Artifact("intervals", "metrics/intervals.csv", "metrics", title="interval",
             columns=_INTERVAL, key=("objective", "predictor", "scene", "statistic", "values"),
             doc="95% bootstrap intervals of the headline numbers (values confirmed|single)"),
    Artifact("converged_intervals", "metrics/converged_intervals.csv", "metrics",
             title="converged interval", columns=_INTERVAL,
             key=("objective", "scene", "statistic", "values"),
             doc="95% bootstrap intervals of Fig. 4's summaries (values confirmed|single)"),
    Artifact("model_summary", "metrics/model_summary.csv", "metrics", title="model summary",
             columns=("objective:str", "predictor:str", "splits:int", "entries:float",
                      "memory_bytes:float", "median_train_s:float", "median_query_s:float",
                      "oracle_agreement:float"),
             key=("objective", "predictor"),
             doc="model size and cost per predictor"),
    # trade-off studies
    Artifact("frontier", "tradeoffs/frontier.csv", "tradeoffs", title="frontier",
             columns=("strategy:str", "predictor:any", "start:any", "epsilon:float",
                      "iterations:float", "run:float", "objective:str", "scene:str",
                      "split:float", "camera:float", "n_frames:float", "cumulative_time:float",
                      "reached_value:float", "roofline_fraction:float", "overhead:float",
                      "overhead_s:float"),
             doc="every strategy's overhead and roofline fraction per camera"),
    Artifact("frontier_summary", "tradeoffs/frontier_summary.csv", "tradeoffs",
             title="frontier summary",
             columns=("strategy:str", "predictor:any", "start:any", "epsilon:float",
                      "iterations:float", "objective:str", "scene:str", "n:int",
                      "geomean_roofline_fraction:float", "geomean_overhead:float"),
             doc="the frontier per scene and pooled"),
    Artifact("hybrid_run", "tradeoffs/hybrid_run.csv", "tradeoffs", title="hybrid-run",
             columns=("objective:str", "scene:str", "camera:int", "start:str", "predictor:str",
                      "epsilon:float", "run:int", "n_frames:int", "hybrid_time:float",
                      "kept_value:float"),
             doc="the ε-greedy hybrid tuner along each camera path"),
    Artifact("hybrid_run_summary", "tradeoffs/hybrid_run_summary.csv", "tradeoffs",
             title="hybrid-run summary",
             columns=("objective:str", "scene:str", "start:str", "predictor:str",
                      "epsilon:float", "runs:int", "hybrid_over_search:float",
                      "recommended_over_search:float", "extrapolated_over_search:float",
                      "hybrid_time_min:float", "hybrid_time_max:float", "search_time:float"),
             doc="the hybrid run per scene"),
    Artifact("hybrid_run_meta", "tradeoffs/hybrid_run.json", "tradeoffs", kind="json",
             doc="the hybrid run's parameters"),
    Artifact("model_size", "tradeoffs/model_size.csv", "tradeoffs", title="model-size",
             columns=("objective:str", "predictor:str", "n_features:float",
                      "table_fraction:float", "split:int", "memory_bytes:int", "query_s:float"),
             doc="RBF feature counts and table sizes per split"),
    Artifact("model_size_predictions", "tradeoffs/model_size_predictions.csv", "tradeoffs",
             title="model-size prediction", doc="every model size's predictions, measured"),
    Artifact("model_size_summary", "tradeoffs/model_size_summary.csv", "tradeoffs",
             title="model-size summary",
             columns=("objective:str", "scene:str", "predictor:str", "n_features:float",
                      "table_fraction:float", "memory_bytes:float", "query_s:float",
                      "geomean_roofline_fraction:float", "geomean_speedup_over_search:float"),
             doc="model size against quality, memory, query time"),
    Artifact("model_size_meta", "tradeoffs/model_size.json", "tradeoffs", kind="json",
             doc="the model-size study's parameters"),
    Artifact("repeats_raw", "tradeoffs/repeats_raw.csv", "tradeoffs", title="repeats raw",
             columns=("scene:str", "camera:int", "trial:int", "order:int", "config_key:str",
                      "repeat:int", "build_s:float", "render_s:float"),
             doc="every re-measurement"),
    Artifact("repeats_candidates", "tradeoffs/repeats_candidates.csv", "tradeoffs",
             title="repeats candidate", doc="the searches' best configurations re-measured"),
    Artifact("repeats_stability", "tradeoffs/repeats_stability.csv", "tradeoffs",
             title="repeats stability", doc="ranking stability per repeat count"),
    Artifact("repeats_retest", "tradeoffs/repeats_retest.csv", "tradeoffs",
             title="repeats retest", doc="test-retest agreement per repeat count"),
    Artifact("repeats_summary", "tradeoffs/repeats_summary.csv", "tradeoffs",
             title="repeats summary",
             columns=("objective:str", "scene:str", "repeats:int", "best_stays_best:float",
                      "kendall_tau_vs_search:float", "retest_tau:float",
                      "retest_same_best:float", "median_cost_per_measurement_s:float"),
             doc="repeats against ranking stability and cost"),
    Artifact("repeats_meta", "tradeoffs/repeats.json", "tradeoffs", kind="json",
             doc="the repeats study's parameters"),
):
    register(_item)
# the per-scene target, figures and the summary: (name, path, stage, kind, doc)
for _name, _path, _stage, _kind, _doc in (
    ("scene_results", "{scene}/results.txt", "scene", "text",
     "the per-scene target (`snakemake <results>/<scene>/results.txt`): every file the "
     "scene has on its own, one a line"),
    ("figure", "figures/{figure}.{ext}", "figures", "figure",
     "a figure (PNG and PDF): fig2, fig4-fig10, previews, tradeoff_<study>"),
    ("summary_md", "summary.md", "summary", "text",
     "our numbers beside the paper's, machine, versions, configuration"),
    ("resolved_config", "config.yaml", "summary", "text",
     "the configuration that ran, after defaults"),
):
    register(Artifact(_name, _path, _stage, kind=_kind, doc=_doc))
del _item, _name, _path, _stage, _kind, _doc

# which parameters matter (issue 18; docs/sensitivity.md)
_POSITION = ("scene:str", "objective:str", "position:str", "camera:any")
_PARAMETER = (*_POSITION, "parameter:str")
#: a surrogate's fit: held-out R² and whether it passes the bar
_FIT = ("r2:float", "reliable:bool")
for _item in (
    Artifact("morris_samples", "sensitivity/{scene}/morris_samples.csv", "sensitivity",
             title="Morris sample",
             columns=("scene:str", "camera:int", "objective:str", "trajectory:int",
                      "point:int", "@parameters", *_MEASURED_ANY, "measured:bool",
                      "imputed:bool", "value:float"),
             key=("scene", "camera", "objective", "trajectory", "point"),
             doc="every Morris point measured at the start, middle and end cameras"),
    Artifact("morris_analysis", "sensitivity/{scene}/morris_analysis.csv", "sensitivity",
             title="Morris analysis",
             columns=("scene:str", "camera:int", "objective:str", "parameter:str",
                      "mu:float", "mu_star:float", "sigma:float", "mu_star_conf:float",
                      "mu_star_share:float", "n_trajectories:int", "levels:int"),
             key=("scene", "camera", "objective", "parameter"),
             doc="μ*, μ, σ per camera, objective and parameter (SALib)"),
    Artifact("sobol_indices", "sensitivity/{scene}/sobol_indices.csv", "sensitivity_sobol",
             title="Sobol index",
             columns=(*_PARAMETER, "S1:float", "S1_conf:float", "ST:float", "ST_conf:float",
                      *_FIT, "n_samples:int", "target:str"),
             key=("scene", "objective", "position", "parameter"),
             doc="first- and total-order indices on the surrogate, per position and the path"),
    Artifact("sobol_pairs", "sensitivity/{scene}/sobol_pairs.csv", "sensitivity_sobol",
             title="Sobol pair",
             columns=(*_POSITION, "parameter_1:str", "parameter_2:str", "S2:float",
                      "S2_conf:float", "significant:bool", *_FIT),
             key=("scene", "objective", "position", "parameter_1", "parameter_2"),
             doc="second-order indices of every pair on the surrogate"),
    Artifact("top_sets", "sensitivity/{scene}/top_sets.csv", "sensitivity_sobol",
             title="top set",
             columns=(*_POSITION, "parameters:any", "size:int", "share:float", *_FIT),
             key=("scene", "objective", "position"),
             doc="the parameters carrying 90% of the total-order variance"),
    Artifact("surrogates", "sensitivity/{scene}/surrogates.csv", "sensitivity_sobol",
             title="surrogate",
             columns=("scene:str", "objective:str", "n_samples:int", "n_cameras:int",
                      "n_infeasible:int", *_FIT, "target:str"),
             key=("scene", "objective"), doc="the random forests and their held-out R²"),
    Artifact("ranking", "sensitivity/{scene}/ranking.csv", "sensitivity_sobol",
             title="ranking",
             columns=("scene:str", "objective:str", "rank:int", "parameter:str", "ST:float",
                      *_FIT, "held_out:str", "target:str"),
             key=("scene", "objective", "rank"),
             doc="the reduced searches' ranking: path ST without the searched cameras"),
    Artifact("reduced_trace", "reduced/{scene}/{objective}/k{k}/camera_{camera}.json",
             "reduced", kind="trace",
             doc="one reduced search (top-k parameters; `{k}` 2 and `{camera}` 4 digits)"),
    Artifact("reduced_rbf", "reduced/{scene}/rbf_predictions.csv", "reduced",
             title="reduced RBF prediction",
             columns=("scene:str", "camera:int", "objective:str", "k:int", "parameters:str",
                      "predictor:str", "config_key:str", "@parameters", *_MEASURED_ANY,
                      "value:float"),
             key=("scene", "camera", "objective", "k"),
             doc="the RBF model on each reduced action space, queried at the searched "
                 "cameras and measured (k = 11: unmasked)"),
    Artifact("reduced_traces", "reduced/reduced_traces.csv", "reduced_metrics",
             title="reduced trace",
             columns=(*_TRACE, "k:int", "parameters:str"),
             key=("scene", "objective", "k", "camera", "iteration"),
             doc="one row per reduced search iteration (k = 11: the full search's)"),
    Artifact("reduced_recommended", "reduced/reduced_recommended.csv", "reduced_metrics",
             title="reduced recommended", columns=(*_TRACE, "k:int", "parameters:str"),
             key=("scene", "objective", "k", "camera"),
             doc="the recommended configuration's measurement per reduced search"),
    Artifact("reduced_metrics", "reduced/reduced_metrics.csv", "reduced_metrics",
             title="reduced metric",
             columns=("scene:str", "camera:int", "objective:str", "k:int", "parameters:str",
                      "n_iterations:int", "roofline_value:float", "recommended_value:float",
                      "reduced_best:float", "final_roofline_fraction:float",
                      "iterations_to_target:any", "full_iterations_to_target:any"),
             key=("scene", "camera", "objective", "k"),
             doc="iterations to 95% of the full best, final fraction of the full roofline"),
    Artifact("reduced_summary", "reduced/reduced_summary.csv", "reduced_metrics",
             title="reduced summary",
             columns=("scene:str", "objective:str", "k:int", "cameras:int",
                      "reached_share:float", "median_iterations_to_target:float",
                      "median_full_iterations_to_target:float",
                      "geomean_final_roofline_fraction:float"),
             key=("scene", "objective", "k"), doc="the reduced searches per scene and pooled"),
    Artifact("reduced_rbf_summary", "reduced/reduced_rbf_summary.csv", "reduced_metrics",
             title="reduced RBF summary",
             columns=("scene:str", "objective:str", "predictor:str", "k:int", "cameras:int",
                      "geomean_roofline_fraction:float"),
             key=("scene", "objective", "predictor", "k"),
             doc="the RBF on the reduced action spaces: fraction of the full roofline"),
):
    register(_item)
del _item, _POSITION, _PARAMETER, _FIT


def stage_artifacts(stage: str, kind: str | None = None) -> list[Artifact]:
    """The artifacts a stage writes (of one kind), in registry order."""
    return [a for a in REGISTRY.values() if a.stage == stage and (kind is None or a.kind == kind)]


# -- documentation ------------------------------------------------------------------------
MARKDOWN_BEGIN = "<!-- contracts: generated by `python -m bvhtune.contracts --markdown` -->"
MARKDOWN_END = "<!-- end of the generated contracts -->"


def markdown() -> str:
    """The contract section of docs/ARCHITECTURE.md, from the registry."""
    lines = [MARKDOWN_BEGIN, "",
             "| artifact | path below `results` | stage | kind | key | what |",
             "|---|---|---|---|---|---|"]
    for a in REGISTRY.values():
        lines.append(f"| `{a.name}` | `{a.path}` | {a.stage} | {a.kind} | "
                     f"{', '.join(a.key) or '-'} | {a.doc} |")
    lines += ["", "Columns every reader relies on (`name:dtype`; writers may add more):", ""]
    for a in REGISTRY.values():
        if a.columns:
            lines.append(f"* `{a.name}`: {', '.join(a.columns)}")
    lines += ["", "Groups: `@parameters` the 11 Table 1 names, `@indicators` the 17 Table 2 "
              "names, `@states` their `norm_` twins, `@bounds` the scene's bounding box.", "",
              "Modules each stage's results depend on (below `src/bvhtune`; the workflow "
              "declares them as inputs):", ""]
    for stage, modules in STAGES.items():
        lines.append(f"* {stage}: {', '.join(f'`{m}`' for m in modules)}")
    lines += ["", MARKDOWN_END]
    return "\n".join(lines) + "\n"


def update_markdown(text: str) -> str:
    """``text`` (docs/ARCHITECTURE.md) with its generated block replaced by :func:`markdown`."""
    start, end = text.find(MARKDOWN_BEGIN), text.find(MARKDOWN_END)
    if start < 0 or end < start:
        raise ValueError(f"no block between {MARKDOWN_BEGIN!r} and {MARKDOWN_END!r}")
    return text[:start] + markdown() + text[end + len(MARKDOWN_END) + 1:]


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m bvhtune.contracts",
                                     description="print the stage contracts")
    parser.add_argument("--markdown", action="store_true",
                        help="the contract section of docs/ARCHITECTURE.md")
    parser.add_argument("--write", type=Path, metavar="FILE",
                        help="replace the generated block of FILE (docs/ARCHITECTURE.md)")
    args = parser.parse_args(argv)
    if args.write is not None:
        from bvhtune.atomic import write_text_atomic

        write_text_atomic(args.write, update_markdown(args.write.read_text(encoding="utf-8")))
    elif args.markdown:
        sys.stdout.write(markdown())
    else:
        for a in REGISTRY.values():
            print(f"{a.name}\t{a.path}\t{a.stage}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
