"""Faults of the workflow configuration (issue 14): a profile value the jobs cannot use is
refused when the workflow is read, before any job starts, naming the key."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]


def _dry_run(tmp_path: Path, edit) -> subprocess.CompletedProcess:
    """``snakemake -n`` on config/test.yaml after ``edit(config)``, in an empty folder."""
    config = yaml.safe_load((REPO / "config" / "test.yaml").read_text())
    edit(config)
    path = tmp_path / "profile.yaml"
    path.write_text(yaml.safe_dump(config))
    return subprocess.run(
        [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-n", "--cores", "2",
         "--configfile", str(path)],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )


def _set(*keys, value):
    def edit(config):
        node = config
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
    return edit


@pytest.mark.parametrize("keys, value", [
    (("evaluation", "rbf", "learning_rate"), float("nan")),
    (("evaluation", "ridge_alpha"), float("inf")),
    (("evaluation", "rbf", "width"), float("nan")),
    (("evaluation", "train_fraction"), float("nan")),
    (("detail",), float("nan")),
])
def test_nan_and_infinity_are_refused_naming_the_key(keys, value, tmp_path):
    result = _dry_run(tmp_path, _set(*keys, value=value))
    text = result.stdout + result.stderr
    assert result.returncode != 0
    assert f"config {'.'.join(keys)}: {value!r} is not a finite number" in text
    assert "Job stats" not in text  # refused before any job was planned


def test_more_threads_than_the_machine_has_are_refused(tmp_path):
    threads = int(os.environ.get("NUMBA_NUM_THREADS") or os.cpu_count()) + 1
    result = _dry_run(tmp_path, _set("measurement", "threads", value=threads))
    text = result.stdout + result.stderr
    assert result.returncode != 0
    assert f"config measurement.threads: {threads}" in text and "at most" in text


def test_a_one_iteration_search_is_refused_with_the_reason(tmp_path):
    """Iteration 0 measures the recommended configuration: one iteration would report
    speedup 1 and 100% of the roofline without a word."""
    result = _dry_run(tmp_path, _set("search", "iterations", value=1))
    text = result.stdout + result.stderr
    assert result.returncode != 0
    assert "iterations" in text and "minimum of 2" in text
