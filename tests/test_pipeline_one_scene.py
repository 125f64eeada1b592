"""A profile in which only ``scenes:`` changed runs end to end (issue 17): the tiny profile on
the one mesh scene ``cornell_box``, nothing else edited. The figure and trade-off scenes the
profile names are not configured, and the warm start needs a second scene, so the workflow
falls back and says so in a note before any job runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def one_scene_run(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("one_scene")
    results = workdir / "results"
    result = subprocess.run(
        [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
         str(workdir), "--cores", "2", "--configfile", str(REPO / "config" / "test.yaml"),
         "--config", f"results={results}", 'scenes=["cornell_box"]'],
        capture_output=True, text=True, timeout=900)
    return result, results


def test_the_whole_workflow_runs_on_one_mesh_scene(one_scene_run):
    result, results = one_scene_run
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    for name in ("summary.md", "figures/fig2.png", "figures/fig4.png", "figures/fig5.png",
                 "figures/tradeoff_hybrid_run.png", "figures/tradeoff_repeats.png",
                 "cornell_box/indicators.csv"):
        assert (results / name).is_file(), name
    traces = pd.read_csv(results / "traces.csv")
    assert set(traces["scene"]) == {"cornell_box"}


def test_each_fallback_is_named_in_a_note(one_scene_run):
    result, _ = one_scene_run
    notes = [line for line in result.stderr.splitlines() if line.startswith("note: ")]
    text = "\n".join(notes)
    assert "figures.fig2.scene: 'sponza' is not among the scenes ['cornell_box']" in text
    assert "figures.fig5.scene: 'car'" in text
    assert "tradeoffs.hybrid.scenes: ['car']" in text and "tradeoffs.repeats.scenes: ['car']" in text
    assert "warm start" in text and "skipped" in text


def test_the_hybrid_run_used_only_the_empty_start(one_scene_run):
    _, results = one_scene_run
    hybrid = pd.read_csv(results / "tradeoffs" / "hybrid_run.csv")
    assert set(hybrid["scene"]) == {"cornell_box"}
    assert set(hybrid["start"]) == {"empty"}


def test_the_summary_says_the_scene_is_made_of_mesh_files(one_scene_run):
    _, results = one_scene_run
    summary = (results / "summary.md").read_text()
    assert "reproduced on 1 scene of real mesh files (cornell_box)" in summary
    assert "stand-in" not in summary.split("## ")[0]  # the opening paragraph
