"""Reading and writing the evaluation's tidy tables (CSV, written atomically).

``bvhtune evaluate --out DIR`` writes :data:`EVALUATION_TABLES` and ``evaluation.json``;
``bvhtune metrics --evaluation DIR --out DIR`` reads them and writes :data:`METRIC_TABLES`.
Floats are written with 17 significant digits, so reading back is bit-exact.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

import numpy as np
import pandas as pd

from bvhtune.atomic import write_csv_atomic

__all__ = ["EVALUATION_TABLES", "METRIC_TABLES", "read_table", "write_table"]

#: file name -> columns every reader relies on
EVALUATION_TABLES = {
    "splits.csv": ("split", "split_seed", "scene", "camera", "role"),
    "predictions.csv": ("scene", "split", "camera", "objective", "predictor", "config_key",
                        "source", "feasible", "build_s", "render_s", "node_visits",
                        "triangle_tests", "rays", "value"),
    "searches.csv": ("scene", "camera", "objective", "iteration", "feasible", "build_s",
                     "render_s", "node_visits", "triangle_tests", "rays", "value"),
    "recommended.csv": ("scene", "camera", "feasible", "build_s", "render_s", "node_visits",
                        "triangle_tests", "rays"),
    "models.csv": ("split", "objective", "predictor", "entries", "memory_bytes", "train_s",
                   "query_s", "oracle_agreement"),
}

#: the tables ``bvhtune metrics`` writes
METRIC_TABLES = ("converged_speedups.csv", "converged_summary.csv", "predictor_metrics.csv",
                 "summary.csv", "model_summary.csv")


#: measured columns that every feasible row has as a finite number (an infeasible row,
#: a configuration Embree refused, has none)
MEASURED_COLUMNS = ("build_s", "render_s", "node_visits", "triangle_tests", "rays", "value")


def _check_measured(table: pd.DataFrame, path: Path) -> None:
    """A feasible row without a finite measurement would silently change every mean and
    ratio computed from the table: an error naming the file, line, camera and column."""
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
            raise ValueError(
                f"{path}, line {bad[0] + 2} ({where}): a feasible row with {column} "
                f"{table[column].iloc[bad[0]]}; every feasible row needs a finite "
                f"measurement ({len(bad)} such row(s))"
            )


def write_table(table: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write ``table`` as CSV atomically (temp file in the same directory + os.replace)."""
    return write_csv_atomic(table, path)


def read_table(path: str | os.PathLike, columns: Iterable[str] = ()) -> pd.DataFrame:
    """Read a CSV table, checking that it has ``columns``; errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"table not found: {path}")
    try:
        table = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a readable CSV table ({exc})") from None
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)}")
    if "feasible" in table.columns:
        if table["feasible"].dtype != bool:
            raise ValueError(f"{path}: column feasible must hold True/False")
        _check_measured(table, path)
    if "scene" in table.columns:
        table["scene"] = table["scene"].astype(str)
    return table
