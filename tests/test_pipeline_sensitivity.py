"""The sensitivity stage in the workflow (issue 18): the tiny profile on the mesh scene
``cornell_box``, its jobs only (and what they need: cameras, baselines, traces), then the
tables they write, the figures, the summary section and the switches that turn it off."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED
from bvhtune.contracts import read_table

REPO = Path(__file__).resolve().parents[1]
PROFILE = REPO / "config" / "test.yaml"

pytestmark = pytest.mark.slow


def snakemake(workdir, results, *args, dry=False):
    return subprocess.run(
        [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
         str(workdir), "--cores", "2", *(["-n"] if dry else []), *args, "--configfile",
         str(PROFILE), "--config", f"results={results}", 'scenes=["cornell_box"]'],
        capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("sensitivity")
    results = workdir / "results"
    targets = [str(results / "reduced" / "reduced_rbf_summary.csv"),
               *[str(results / "figures" / f"sensitivity_{p}_{o}.png")
                 for p in ("heatmap", "path", "pairs")
                 for o in ("render_time", "total_time", "render_cost")]]
    result = snakemake(workdir, results, *targets)
    return result, results


def test_the_stage_runs_and_writes_every_table(run):
    result, results = run
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    scene = results / "sensitivity" / "cornell_box"
    analysis = read_table(scene / "morris_analysis.csv", "morris_analysis")
    # start, middle and end of 5 cameras; the timed objectives and the twin
    assert sorted(analysis["camera"].unique()) == [0, 2, 4]
    assert set(analysis["objective"]) == {"render_time", "total_time", "render_cost"}
    sets = read_table(scene / "top_sets.csv", "top_sets")
    assert {"path", "start", "middle", "end"} == set(sets["position"])
    ranking = read_table(scene / "ranking.csv", "ranking")
    # test.yaml: one reduced camera (the middle of 5), left out of the ranking
    assert set(ranking["held_out"].astype(str)) == {"2"}
    assert (ranking.groupby("objective")["parameter"].nunique() == 11).all()
    for name in ("heatmap", "path", "pairs"):
        assert (results / "figures" / f"sensitivity_{name}_render_cost.pdf").is_file()


def test_reduced_searches_hold_the_others_at_the_recommended_values(run):
    result, results = run
    assert result.returncode == 0
    traces = read_table(results / "reduced" / "reduced_traces.csv", "reduced_traces")
    ranking = read_table(results / "sensitivity" / "cornell_box" / "ranking.csv", "ranking")
    for objective, g in traces[traces["k"] == 2].groupby("objective"):
        top = list(ranking[ranking["objective"] == objective].sort_values("rank")
                   ["parameter"][:2])
        for name in PARAMETER_NAMES:
            if name not in top:
                assert (g[name] == getattr(RECOMMENDED, name)).all(), (objective, name)
    metrics = read_table(results / "reduced" / "reduced_metrics.csv", "reduced_metrics")
    full = metrics[metrics["k"] == 11]
    assert len(full) == 2 and (full["final_roofline_fraction"] == 1.0).all()
    rbf = read_table(results / "reduced" / "cornell_box" / "rbf_predictions.csv",
                     "reduced_rbf")
    assert sorted(rbf["k"].unique()) == [2, 11]
    for r in rbf[rbf["k"] == 2].itertuples(index=False):
        held = [n for n in PARAMETER_NAMES if n not in r.parameters.split(",")]
        assert all(getattr(r, n) == getattr(RECOMMENDED, n) for n in held)
    summary = read_table(results / "reduced" / "reduced_rbf_summary.csv",
                         "reduced_rbf_summary")
    assert np.isfinite(summary["geomean_roofline_fraction"]).all()


def test_the_summary_section_names_every_objective(run):
    from bvhtune.plots.sensitivity import summary_section

    result, results = run
    assert result.returncode == 0
    files = [results / "sensitivity" / "cornell_box" / f"{n}.csv"
             for n in ("top_sets", "surrogates")]
    files += [results / "reduced" / f"{n}.csv" for n in ("reduced_summary",
                                                         "reduced_rbf_summary")]
    lines = summary_section(files)
    text = "\n".join(lines)
    assert lines[0] == "## Which parameters matter (issue 18)"
    for objective in ("render_time", "total_time", "render_cost"):
        assert f"- cornell_box, {objective}: " in text
    assert "top 2:" in text and "RBF model" in text
    with pytest.raises(ValueError, match="traces.csv"):
        summary_section([results / "traces.csv"])


@pytest.mark.parametrize("switch", ["sensitivity: {enabled: false}",
                                    "sensitivity: {morris: {trajectories: 0}}"])
def test_the_stage_switches_off(tmp_path, switch):
    override = tmp_path / "off.yaml"
    override.write_text(switch + "\n")
    result = subprocess.run(
        [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
         str(tmp_path), "--cores", "2", "-n", "--configfile", str(PROFILE), str(override),
         "--config", f"results={tmp_path / 'r'}"], capture_output=True, text=True,
        timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    jobs = set(re.findall(r"^(\w+)\s+\d+$", result.stdout, re.M))
    assert "tune" in jobs  # the dry run did list the jobs (rule tune: one job per scene and chunk)
    assert not jobs & {"sensitivity_morris", "sensitivity_sobol", "reduced",
                       "reduced_metrics", "fig_sensitivity"}


def test_the_default_profile_asks_for_the_stage(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
         str(tmp_path), "--cores", "2", "-n", "--config", f"results={tmp_path / 'r'}"],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    counts = dict(re.findall(r"^(\w+)\s+(\d+)$", result.stdout, re.M))
    assert counts["sensitivity_morris"] == counts["sensitivity_sobol"] == "7"
    assert counts["reduced"] == "7" and counts["reduced_metrics"] == "1"
    assert counts["fig_sensitivity"] == "9"
