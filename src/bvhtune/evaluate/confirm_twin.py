"""The deterministic twin's check (issue 15): two runs of config/cost.yaml, table by table.

With ``render_cost`` (node visits + triangle tests) in place of time every search,
prediction, confirmation, metric and interval depends only on the seeds, so two runs of
the twin must write the same tables.  :func:`compare_runs` reads every CSV table below two
results directories (the measurement cache, logs and benchmarks are not tables of the
pipeline) and compares them after dropping the columns that are wall-clock by definition
(:data:`bvhtune.contracts.WALL_CLOCK_COLUMNS`: ``*_s``, ``relative_cost``) and the
run-order provenance (:data:`~bvhtune.contracts.RUN_ORDER_COLUMNS`); every other byte must
agree.
``python -m bvhtune.evaluate.confirm_twin A B`` prints the differences and exits 1 on any.
"""

from __future__ import annotations

import fnmatch
import io
import sys
from pathlib import Path

from bvhtune import contracts

__all__ = ["compare_runs", "table_files", "wall_clock"]

#: directories below a results directory that hold no pipeline table
SKIPPED = ("cache", "logs", "benchmarks")


def wall_clock(column: str) -> bool:
    """Whether ``column`` is wall-clock by definition (``WALL_CLOCK_COLUMNS``) or run-order
    provenance (``RUN_ORDER_COLUMNS``): the columns the twin does not compare."""
    return any(fnmatch.fnmatchcase(column, p)
               for p in (*contracts.WALL_CLOCK_COLUMNS, *contracts.RUN_ORDER_COLUMNS))


def table_files(results: str | Path) -> list[str]:
    """Every CSV table below ``results``, relative to it, sorted."""
    root = Path(results)
    return sorted(str(p.relative_to(root)) for p in root.rglob("*.csv")
                  if p.relative_to(root).parts[0] not in SKIPPED)


def _deterministic_text(path: Path) -> str:
    import pandas as pd

    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    kept = table.loc[:, [c for c in table.columns if not wall_clock(c)]]
    buffer = io.StringIO()
    kept.to_csv(buffer, index=False)
    return buffer.getvalue()


def compare_runs(a: str | Path, b: str | Path) -> list[str]:
    """The differences between two runs' tables (empty: byte-identical but for the
    wall-clock columns): a table in one run only, or the first differing line of each."""
    files_a, files_b = table_files(a), table_files(b)
    problems = [f"{f}: only in {a}" for f in sorted(set(files_a) - set(files_b))]
    problems += [f"{f}: only in {b}" for f in sorted(set(files_b) - set(files_a))]
    for name in sorted(set(files_a) & set(files_b)):
        ta, tb = _deterministic_text(Path(a) / name), _deterministic_text(Path(b) / name)
        if ta != tb:
            la, lb = ta.splitlines(), tb.splitlines()
            i = next((k for k, (x, y) in enumerate(zip(la, lb)) if x != y), min(len(la), len(lb)))
            header = la[0] if la else ""
            problems.append(f"{name}: line {i + 1} differs (columns {header[:200]!r}):\n"
                            f"  {la[i][:300] if i < len(la) else '<end>'!r}\n"
                            f"  {lb[i][:300] if i < len(lb) else '<end>'!r}")
    return problems


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m bvhtune.evaluate.confirm_twin RESULTS_A RESULTS_B", file=sys.stderr)
        return 2
    problems = compare_runs(*args)
    n = len(set(table_files(args[0])) | set(table_files(args[1])))
    for p in problems:
        print(p)
    dropped = (*contracts.WALL_CLOCK_COLUMNS, *contracts.RUN_ORDER_COLUMNS)
    print(f"{n} tables compared, {len(problems)} differ (columns {', '.join(dropped)} "
          f"dropped)")
    return 1 if problems else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
