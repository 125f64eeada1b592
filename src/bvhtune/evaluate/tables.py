"""The evaluation's tidy tables by file name, read and written through
:mod:`bvhtune.contracts` (the one registry of every artifact's path and columns).

``bvhtune evaluate --out DIR`` writes :data:`EVALUATION_TABLES` and ``evaluation.json``;
``bvhtune metrics --evaluation DIR --out DIR`` reads them and writes :data:`METRIC_TABLES`.
Floats are written with 17 significant digits, so reading back is bit-exact.
"""

from __future__ import annotations

import os
from pathlib import Path

from bvhtune import contracts

__all__ = ["EVALUATION_TABLES", "METRIC_TABLES", "read_table", "write_table"]


def _by_file(stage: str) -> dict[str, str]:
    return {Path(a.path).name: a.name for a in contracts.stage_artifacts(stage, "table")}


#: file name -> artifact name of the tables ``bvhtune evaluate`` writes
EVALUATION_TABLES = _by_file("evaluate")
#: file name -> artifact name of the tables ``bvhtune metrics`` writes
METRIC_TABLES = _by_file("metrics")


def write_table(table, path: str | os.PathLike, name: str | None = None) -> Path:
    """Write ``table`` atomically, checked against artifact ``name``'s contract."""
    return contracts.write_table(table, path, name)


def read_table(path: str | os.PathLike, name=None):
    """Read a table, checked against artifact ``name``'s contract (``None``: any table; a
    list of columns: a table with those; :mod:`bvhtune.contracts` names file and column)."""
    return contracts.read_table(path, name)
