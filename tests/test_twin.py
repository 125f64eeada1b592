"""The deterministic twin (issue 15, docs/confirmation.md): config/cost.yaml run twice.

With render_cost (node visits + triangle tests) in place of time every table of the
pipeline depends only on the seeds, so two runs must agree byte for byte once the
wall-clock columns (bvhtune.contracts.WALL_CLOCK_COLUMNS) are dropped.  The two runs use
``--cores 2`` into separate working directories, as a user would run them one after the
other.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from bvhtune.evaluate.confirm_twin import compare_runs, table_files, wall_clock

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


def _run(workdir: Path) -> Path:
    workdir.mkdir()
    result = subprocess.run(
        [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
         str(workdir), "--cores", "2", "--configfile", str(REPO / "config" / "cost.yaml")],
        capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    return workdir / "results" / "cost"


@pytest.fixture(scope="module")
def twins(tmp_path_factory):
    root = tmp_path_factory.mktemp("twin")
    return _run(root / "a"), _run(root / "b")


def test_two_runs_give_identical_tables(twins):
    a, b = twins
    assert compare_runs(a, b) == []


def test_the_twin_covers_every_stage(twins):
    a, _ = twins
    files = set(table_files(a))
    for name in ("traces.csv", "evaluation/predictions.csv", "confirm/medians.csv",
                 "metrics/predictor_metrics.csv", "metrics/intervals.csv", "confirm/drift.csv",
                 "tradeoffs/frontier.csv", "confirm/trade.csv", "confirm/frame_size.csv"):
        assert name in files, name
    # only wall-clock columns are dropped: the counters and every metric stay compared
    metrics = pd.read_csv(a / "metrics" / "predictor_metrics.csv", nrows=1)
    assert not any(wall_clock(c) for c in ("roofline_fraction", "speedup_over_search",
                                           "node_visits", "predicted_value_single"))
    assert wall_clock("build_s") and wall_clock("train_s") and wall_clock("cost_s_single")
    assert "roofline_fraction_single" in metrics.columns


def test_render_cost_is_confirmed_exactly(twins):
    a, _ = twins
    medians = pd.read_csv(a / "confirm" / "medians.csv")
    feasible = medians[medians["feasible"]]
    # every repeat of render_cost is equal: no spread, and the confirmed value is the count
    assert (feasible["confirmed_mad"] == 0).all() and (feasible["confirmed_iqr"] == 0).all()
    assert (feasible["confirmed_value"]
            == feasible["node_visits"] + feasible["triangle_tests"]).all()
    drift = pd.read_csv(a / "confirm" / "drift.csv")
    assert len(drift) and (drift["ratio"] == 1.0).all() and not drift["exceeds_spread"].any()
    metrics = pd.read_csv(a / "metrics" / "predictor_metrics.csv")
    # confirmed and single values agree: the renderer is deterministic
    assert (metrics["roofline_fraction"] == metrics["roofline_fraction_single"]).all()
