"""The whole workflow, end to end, with the tiny profile (config/test.yaml).

The workflow files (Snakefile, workflow/, config/, scenes/ and the plotting modules the
figure rules track) are copied into a temporary clone, so that the test can edit a
plotting module there; the jobs run the installed ``bvhtune``.  One run of
``snakemake --cores 2`` makes every table, figure and the summary; the tests then check
what it made and that a plotting change reruns only plotting rules.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from PIL import Image

REPO = Path(__file__).resolve().parents[1]
PAPER_FIGURES = ("fig2", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9", "fig10", "previews")
TRADEOFF_FIGURES = ("tradeoff_frontier", "tradeoff_hybrid_run", "tradeoff_model_size",
                    "tradeoff_repeats")
FIGURES = PAPER_FIGURES + TRADEOFF_FIGURES
# rule names: fig2 ... previews draw the paper's figures, fig_tradeoff the trade studies
FIGURE_RULES = set(PAPER_FIGURES) | {"fig_tradeoff", "fig_sensitivity", "all"}

pytestmark = pytest.mark.slow


def _copy_workflow(clone: Path) -> None:
    shutil.copy2(REPO / "Snakefile", clone / "Snakefile")
    for folder in ("workflow", "config", "scenes"):
        shutil.copytree(REPO / folder, clone / folder)
    # the modules every rule declares as inputs (bvhtune.contracts.STAGES; the jobs run the
    # installed package, these are what an edit is made to)
    shutil.copytree(REPO / "src" / "bvhtune", clone / "src" / "bvhtune",
                    ignore=shutil.ignore_patterns("__pycache__"))


class Workflow:
    """A clone of the workflow and a working directory, with ``snakemake`` bound to both."""

    def __init__(self, root: Path):
        self.clone = root / "clone"
        self.workdir = root / "run"
        self.clone.mkdir()
        self.workdir.mkdir()
        _copy_workflow(self.clone)
        self.config = yaml.safe_load((self.clone / "config" / "test.yaml").read_text())
        self.results = self.workdir / self.config["results"]

    def snakemake(self, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "snakemake", "-s", str(self.clone / "Snakefile"),
             "--directory", str(self.workdir), "--cores", "2", *args,
             "--configfile", str(self.clone / "config" / "test.yaml")],
            capture_output=True, text=True, timeout=timeout,
        )

    def planned_jobs(self, *args: str) -> set[str]:
        """Rules a dry run would execute (empty when nothing is to be done)."""
        return {rule for rule, _ in self.planned(*args)}

    def planned(self, *args: str) -> list[tuple[str, str]]:
        """(rule, its wildcards as printed, "scene=car, chunk=0") of every job a dry run
        would execute."""
        result = self.snakemake("-n", *args)
        assert result.returncode == 0, result.stdout + result.stderr
        text = result.stdout + result.stderr
        if "Nothing to be done" in text:
            return []
        jobs = []
        for block in re.split(r"\n(?=(?:local)?rule \w+:)", text):
            m = re.match(r"(?:local)?rule (\w+):", block)
            if m:
                w = re.search(r"^\s*wildcards: (.*)$", block, flags=re.M)
                jobs.append((m.group(1), w.group(1) if w else ""))
        return jobs


@pytest.fixture(scope="module")
def workflow(tmp_path_factory):
    wf = Workflow(tmp_path_factory.mktemp("pipeline"))
    result = wf.snakemake(timeout=900)
    wf.output = result.stdout + result.stderr
    assert result.returncode == 0, wf.output[-6000:]
    return wf


def test_every_figure_exists_as_png_and_pdf(workflow):
    for name in FIGURES:
        png = workflow.results / "figures" / f"{name}.png"
        pdf = workflow.results / "figures" / f"{name}.pdf"
        with Image.open(png) as image:
            image.verify()
        with Image.open(png) as image:
            assert image.width > 200 and image.height > 150, name
        assert pdf.read_bytes().startswith(b"%PDF"), name
    for scene in workflow.config["scenes"]:
        with Image.open(workflow.results / scene / "preview.png") as image:
            assert (image.width, image.height) == (workflow.config["preview"]["width"],
                                                   workflow.config["preview"]["height"])


def test_tradeoff_tables_are_complete_and_finite(workflow):
    # strategy descriptors that do not apply to a row are empty (epsilon of a search,
    # iterations of a prediction, feature count of a table, k of a full search: k is the
    # number of searched parameters of the sensitivity study's reduced points, 11 the
    # unmasked RBF beside them); every
    # measured number is finite
    descriptors = {"epsilon", "iterations", "n_features", "k"}
    for study in ("frontier", "hybrid_run", "model_size", "repeats"):
        table = pd.read_csv(workflow.results / "tradeoffs" / f"{study}_summary.csv")
        assert len(table) > 0, study
        if "k" in table:
            reduced = table["strategy"].str.startswith("reduced_")
            assert reduced.any() and table.loc[reduced, "k"].between(1, 11).all(), study
            assert table.loc[~reduced, "k"].isna().all(), study
        numbers = table.select_dtypes("number").drop(columns=descriptors, errors="ignore")
        assert numbers.shape[1] > 3 and np.isfinite(numbers.to_numpy(float)).all(), study


def test_tables_have_the_expected_rows(workflow):
    c = workflow.config
    scenes, n_cameras = c["scenes"], c["cameras"]
    objectives, iterations = c["search"]["objectives"], c["search"]["iterations"]
    n_valid = n_cameras - round(c["evaluation"]["train_fraction"] * n_cameras)
    splits = c["evaluation"]["splits"]
    r = workflow.results
    for scene in scenes:
        assert len(pd.read_csv(r / scene / "cameras.csv")) == n_cameras
        indicators = pd.read_csv(r / scene / "indicators.csv")
        assert len(indicators) == n_cameras and "norm_num_triangles" in indicators
    traces = pd.read_csv(r / "traces.csv")
    assert len(traces) == len(scenes) * n_cameras * len(objectives) * iterations
    assert sorted(traces["scene"].unique()) == sorted(scenes)
    recommended = pd.read_csv(r / "recommended.csv")
    assert len(recommended) == len(scenes) * n_cameras * len(objectives)
    assert (recommended["iteration"] == -1).all()
    converged = pd.read_csv(r / "metrics" / "converged_speedups.csv")
    assert len(converged) == len(scenes) * n_cameras * len(objectives)
    # the two predictors, and the RBF model with the other step rule beside them
    also = c["evaluation"]["rbf"].get("also_step")
    predictors = {"nearest", "rbf"} | ({f"rbf_{also}"} if also else set())
    metrics = pd.read_csv(r / "metrics" / "predictor_metrics.csv")
    assert set(metrics["predictor"]) == predictors
    assert len(metrics) == splits * len(scenes) * n_valid * len(predictors) * len(objectives)
    summary = pd.read_csv(r / "metrics" / "summary.csv")
    assert len(summary) == len(objectives) * len(predictors) * (len(scenes) + 1)
    assert set(summary["scene"]) == set(scenes) | {"all"}
    # the same evaluation under every other camera normalisation, with its own metrics
    own = c["indicators"]["camera_normalisation"]
    assert set(pd.read_csv(r / scenes[0] / "indicators.csv")["camera_normalisation"]) == {own}
    for reading in c["evaluation"]["camera_normalisations"]:
        if reading == own:
            continue
        info = json.loads((r / "camera_normalisation" / reading / "evaluation"
                           / "evaluation.json").read_text())
        assert info["camera_normalisation"] == reading
        other = pd.read_csv(r / "camera_normalisation" / reading / "metrics" / "summary.csv")
        assert len(other) == len(summary)


def _finite(values) -> bool:
    return bool(np.isfinite(np.asarray(values, dtype=np.float64)).all())


def test_every_number_is_finite(workflow):
    """Every number of the tables the figures read is finite, except where a metric is
    undefined by definition (and then only there): break-even of parallel curves (+inf),
    the overhead reduction where the search had no overhead, a mean over no points, the
    ridge agreement of the nearest-neighbour table."""
    r = workflow.results
    for name in ("traces.csv", "recommended.csv"):
        table = pd.read_csv(r / name)
        feasible = table[table["feasible"]]
        numeric = feasible.select_dtypes("number").drop(columns=["best_value"], errors="ignore")
        assert _finite(numeric), name
    converged = pd.read_csv(r / "metrics" / "converged_speedups.csv")
    assert _finite(converged.select_dtypes("number"))
    # §5.1: the search's best never falls below the recommended one as it measured them
    # (the single frames); confirmed, both are measured again, and either may win
    assert (converged["speedup_single"] >= 1.0).all()
    assert (converged["speedup"] > 0).all() and "converged_iqr" in converged.columns
    metrics = pd.read_csv(r / "metrics" / "predictor_metrics.csv")
    # (and their single-measurement twins beside the confirmed values)
    exempt = {"break_even", "overhead_reduction", "break_even_single",
              "overhead_reduction_single"}
    assert _finite(metrics.select_dtypes("number").drop(columns=list(exempt)))
    be = metrics["break_even"].to_numpy(float)
    assert (np.isfinite(be) | (metrics["break_even_class"] == "parallel")).all()
    reduction = metrics["overhead_reduction"].to_numpy(float)
    # undefined where the search had no overhead to reduce (o_s <= 0; evaluate/metrics.py):
    # confirmed, the best's re-measured median can exceed the search's mean single frame
    assert (np.isfinite(reduction) | (metrics["search_overhead"] <= 0)).all()
    assert np.isfinite(reduction[metrics["search_overhead"].to_numpy(float) > 0]).all()
    summary = pd.read_csv(r / "metrics" / "summary.csv")
    for column in summary.select_dtypes("number").columns:
        values = summary[column].to_numpy(float)
        # a confirmed summary holds the single-measurement one as <column>_single
        base, single = column.removesuffix("_single"), column.endswith("_single")
        undefined_mean = summary["n_break_even" + ("_single" if single else "")] == 0
        if base in ("break_even_mean", "break_even_median"):
            assert (np.isfinite(values) | undefined_mean).all(), column
        elif base in ("geomean_overhead_reduction", "median_overhead_reduction"):
            continue  # undefined where no search had overhead (checked per row above)
        else:
            assert np.isfinite(values).all(), column
    models = pd.read_csv(r / "metrics" / "model_summary.csv")
    rbf = models[models["predictor"] == "rbf"]
    assert _finite(rbf.select_dtypes("number"))
    assert ((rbf["oracle_agreement"] >= 0) & (rbf["oracle_agreement"] <= 1)).all()


def test_summary_puts_our_numbers_beside_the_papers(workflow):
    text = (workflow.results / "summary.md").read_text()
    for paper_value in ("1.11", "1.05", "1.04", "1.12", "> 95.0%", "92.0%", "83.0%", "87.5%",
                        "79.2%", "89.3%", "53.4%", "362", "1.77e+03"):
        assert paper_value in text, paper_value
    main_table = text.split("## Intervals and the paper")[0]
    rows = [line for line in main_table.splitlines() if line.startswith("| Geo-mean speedup")]
    assert len(rows) == 4
    for row in rows:  # our value is a number, not a placeholder (marked when N differs)
        ours = row.rstrip(" |").rsplit("|", 1)[1].strip()
        number, *mark = ours.split()
        assert math.isfinite(float(number)), row
        assert mark == (["†"] if workflow.config["search"]["iterations"] != 80 else []), row
    assert f"| Iterations per search N | §5.2.1 | 80 | {workflow.config['search']['iterations']} |" \
        in text
    assert "Convergence: " in text and "in the last 10% of their iterations" in text
    assert "## RBF step rule" in text and "| rbf_bounded |" in text
    assert "## Camera normalisation" in text and "scene (profile)" in text
    for scene in workflow.config["scenes"]:
        assert f"over the recommended one, {scene}" in text
    from bvhtune.plots.summary import machine_info

    assert machine_info()["cpu"] in text
    for package in ("| python |", "| embree |", "| numba |", "| embreex |", "| numpy |",
                    "| scikit-learn |", "| snakemake |"):
        assert package in text, package
    assert "```yaml" in text and "profile: test" in text
    # issue 15: every headline number with its intervals, confirmed and single, a sentence
    # each, the confirmation's cost, the trade and every timing job's drift
    intervals = text.split("## Intervals and the paper")[1].split("\n## ")[0]
    rows = [line for line in intervals.splitlines() if line.startswith("| Geo-mean speedup")]
    assert len(rows) == 4 and all(row.count("[") == 2 for row in rows), rows
    assert intervals.count("within its interval") + intervals.count("is above the paper's") \
        + intervals.count("is below the paper's") >= 10
    assert "## Confirmation" in text and "| render_time | 9 |" in text
    assert "Kendall τ" in text
    drift = text.split("## Drift")[1].split("\n## ")[0]
    for scene in workflow.config["scenes"]:
        assert f"| confirm_{scene} |" in drift and f"| tune_{scene}_0 |" in drift
    # every drift row names its job as its benchmark file does (the run-time table's names)
    drift_jobs = {line.split("|")[1].strip() for line in drift.splitlines()
                  if line.startswith("| ") and not line.startswith("| job ")}
    benchmarks = {path.stem for path in (workflow.results / "benchmarks").glob("*.tsv")}
    assert drift_jobs and drift_jobs <= benchmarks, drift_jobs - benchmarks
    assert "## Run time" in text and "The estimate" in text


def test_the_estimate_is_printed_before_the_baselines_start(workflow):
    text = workflow.output
    assert "# Run-time estimate: profile test" in text
    first_tune = re.search(r"rule tune:", text)
    assert first_tune is not None
    assert text.index("# Run-time estimate") < first_tune.start()
    estimate = (workflow.results / "runtime_estimate.md").read_text()
    for scene in workflow.config["scenes"]:
        assert f"| {scene} |" in estimate


def test_nothing_to_do_after_the_run(workflow):
    assert workflow.planned_jobs() == set()


def _copy(workflow: Workflow, root: Path) -> Workflow:
    """The finished run (clone and working directory, side by side as before, time stamps
    and Snakemake's records kept) copied below ``root``."""
    copy = Workflow.__new__(Workflow)
    copy.clone, copy.workdir = root / "clone", root / "run"
    shutil.copytree(workflow.clone, copy.clone)
    shutil.copytree(workflow.workdir, copy.workdir)
    copy.config = workflow.config
    copy.results = copy.workdir / copy.config["results"]
    return copy


def test_a_moved_project_is_up_to_date(workflow, tmp_path):
    """Issue 14, item 8: inputs and params name the repository's files relative to the
    working directory, so a project copied (or mounted) elsewhere reruns nothing."""
    moved = _copy(workflow, tmp_path / "somewhere" / "else")
    assert moved.planned_jobs() == set()


# what is deleted, jobs that must be planned, jobs that must not be: a rule's name, or
# "rule wildcards" for one job of it ("tune scene=car, chunk=0")
TUNE_SPONZA, TUNE_CAR = "tune scene=sponza, chunk=0", "tune scene=car, chunk=0"
DELETIONS = {
    "cache and tune jobs": (["cache", "tune"], {TUNE_SPONZA, TUNE_CAR, "collect_traces",
                                                "evaluate", "metrics", "fig4", "summary"},
                            {"cameras", "indicators"}),
    "one cameras.csv": (["sponza/cameras.csv"], {"cameras", "indicators", "preview", "probe",
                                                  TUNE_SPONZA, "evaluate", "summary"},
                        {TUNE_CAR, "scene_info"}),
    "evaluation": (["evaluation"], {"evaluate", "metrics", "fig4", "fig5", "tradeoff_frontier",
                                    "summary"}, {"collect_traces", "tune"}),
    # one chunk directory: its tune job alone searches again (replaying the cache)
    "one tune job": (["tune/car/chunk_0"], {TUNE_CAR, "collect_traces", "evaluate", "summary"},
                     {TUNE_SPONZA, "cameras", "indicators"}),
    "a trade-off table": (["tradeoffs/repeats_summary.csv"],
                          {"tradeoff_repeats", "fig_tradeoff"}, {"evaluate"}),
}


@pytest.mark.parametrize("what", DELETIONS)
def test_a_deleted_intermediate_is_rebuilt_with_what_depends_on_it(workflow, tmp_path, what):
    """Issue 14, item 1: Snakemake does not rebuild a missing intermediate while what was
    made from it is present, unless a target asks for it; `all` asks for every result."""
    paths, planned, untouched = DELETIONS[what]
    copy = _copy(workflow, tmp_path)
    for relative in paths:
        path = copy.results / relative
        assert path.exists(), path
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    jobs = copy.planned()
    names = {rule for rule, _ in jobs} | {f"{rule} {w}" for rule, w in jobs}
    assert planned <= names, planned - names
    assert not untouched & names, untouched & names


def test_one_forcerun_reruns_every_tune_job(workflow):
    """Issue 13: the tune jobs are one rule, so `--forcerun tune` names them all; every
    later stage reruns, the scenes' own stages do not."""
    jobs = workflow.planned("--forcerun", "tune")
    tune = sorted(w for rule, w in jobs if rule == "tune")
    assert tune == sorted(f"scene={s}, chunk=0" for s in workflow.config["scenes"]), tune
    names = {rule for rule, _ in jobs}
    assert {"collect_traces", "evaluate", "summary"} <= names
    assert not {"cameras", "indicators", "scene_info", "preview", "probe"} & names


def test_results_are_readable_as_the_umask_allows(workflow):
    """Issue 14, item 7: traces, tables, figures, summary.md and config.yaml get the mode
    open() gives (0666 minus the umask), not mkstemp's 0600."""
    import os
    import stat

    mask = os.umask(0o022)
    os.umask(mask)
    checked = 0
    for path in workflow.results.rglob("*"):
        if path.is_file() and "logs" not in path.parts and "benchmarks" not in path.parts:
            assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask, path
            checked += 1
    assert checked > 50


def test_deleting_a_figure_reruns_only_that_figure(workflow):
    (workflow.results / "figures" / "fig4.pdf").unlink()
    assert workflow.planned_jobs() == {"fig4", "all"}
    result = workflow.snakemake("fig4")
    assert result.returncode == 0, result.stderr
    assert workflow.planned_jobs() == set()


@pytest.mark.parametrize("module, figures", [
    ("break_even.py", {"fig8"}),
    ("speedup.py", {"fig6", "fig9", "fig7", "fig10"}),  # Fig. 7/10 reuse its series
    ("paper.py", {"summary"}),
])
def test_editing_a_plotting_module_reruns_only_what_it_draws(workflow, module, figures):
    assert _planned_after_editing(workflow, f"plots/{module}") == figures | {"all"}
    assert workflow.planned_jobs() == set()  # same content again: nothing to do


def _planned_after_editing(workflow, module: str) -> set:
    """The jobs planned while ``src/bvhtune/<module>`` has an edit (undone afterwards)."""
    path = workflow.clone / "src" / "bvhtune" / module
    original = path.read_text()
    path.write_text(original + "\n# an edit\n")
    try:
        return workflow.planned_jobs()
    finally:
        path.write_text(original)


def test_editing_a_metric_module_reruns_the_metrics_and_what_reads_them(workflow):
    """Issue 13: a rule's outputs depend on the modules that compute them (contracts.STAGES),
    not only on the plotting modules."""
    planned = _planned_after_editing(workflow, "evaluate/metrics.py")
    assert {"metrics", "metrics_normalisation", "fig4", "fig6", "summary"} <= planned, planned
    assert not {"evaluate", "collect_traces", "cameras", "probe"} & planned, planned
    assert not any(job.startswith("tune_") for job in planned), planned


def test_editing_the_shared_style_reruns_every_figure_and_nothing_else(workflow):
    planned = _planned_after_editing(workflow, "plots/style.py")
    assert planned == FIGURE_RULES  # no baseline, no evaluation, no summary


def test_touching_without_an_edit_reruns_nothing(workflow):
    """Snakemake 9 compares the checksum of a changed-looking input with the recorded one:
    a plotting module whose time stamp changed but whose content did not reruns nothing."""
    import os
    import time

    module = workflow.clone / "src" / "bvhtune" / "plots" / "converged.py"
    now = time.time() + 5
    os.utime(module, (now, now))
    assert workflow.planned_jobs() == set()


def test_report_has_the_figures(workflow, tmp_path):
    report = tmp_path / "report.html"
    result = workflow.snakemake("--report", str(report))
    assert result.returncode == 0, result.stdout + result.stderr
    html = report.read_text(errors="replace")
    for name in FIGURES:
        assert f"{name}.png" in html, name
    assert "summary.md" in html
