"""The Snakemake workflow itself, without running it: lint, formatting, the configuration
schema, and the shape of its DAG (targets, timing jobs), by dry runs in empty directories."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
PROFILES = ("config", "paper", "test")
SNAKEFMT = Path(sys.executable).parent / "snakefmt"


def snakemake(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m snakemake -s <repo>/Snakefile ARGS`` in ``cwd``."""
    return subprocess.run(
        [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), *args],
        cwd=cwd, capture_output=True, text=True, timeout=timeout,
    )


def dry_run(tmp_path: Path, *targets: str, profile: str = "test", cores: int = 2) -> dict:
    """Jobs of a dry run: {rule: count}, and the full output (``_text``)."""
    result = snakemake(*targets, "-n", "--cores", str(cores), "--configfile",
                       str(REPO / "config" / f"{profile}.yaml"), cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    text = result.stdout + result.stderr
    stats = text.split("Job stats:")[1].split("Reasons:")[0] if "Job stats:" in text else ""
    jobs = {m.group(1): int(m.group(2))
            for m in re.finditer(r"^(\w+)\s+(\d+)$", stats, flags=re.M) if m.group(1) != "total"}
    jobs["_text"] = text
    return jobs


@pytest.mark.parametrize("profile", PROFILES)
def test_lint_is_clean(profile, tmp_path):
    result = snakemake("--lint", "--cores", "2", "--configfile",
                       str(REPO / "config" / f"{profile}.yaml"), cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Congratulations, your workflow is in a good condition!" in result.stdout + result.stderr


@pytest.mark.skipif(not SNAKEFMT.exists(), reason="snakefmt is not installed beside python")
def test_workflow_is_snakefmt_formatted():
    rules = REPO / "workflow" / "rules"
    files = [REPO / "Snakefile", *(rules / f"{name}.smk" for name in
                                   ("common", "scenes", "baselines", "evaluate", "plots", "report",
                                    "tradeoffs", "sensitivity"))]
    result = subprocess.run([str(SNAKEFMT), "--check", *map(str, files)], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr


def test_profiles_validate_against_the_schema():
    from jsonschema import Draft202012Validator

    schema = yaml.safe_load((REPO / "workflow" / "schemas" / "config.schema.yaml").read_text())
    validator = Draft202012Validator(schema)
    for profile in PROFILES:
        config = yaml.safe_load((REPO / "config" / f"{profile}.yaml").read_text())
        errors = [e.message for e in validator.iter_errors(config)]
        assert errors == [], (profile, errors)


def test_paper_profile_is_the_papers_protocol():
    """§5.2.1: 100 cameras, 80 iterations, 15 splits of 80/20, both objectives, all seven
    scenes at their paper detail; §4.2: 100 RBF features of width 1."""
    paper = yaml.safe_load((REPO / "config" / "paper.yaml").read_text())
    assert paper["scenes"] == ["sponza", "gallery", "vokselia_spawn", "conference",
                               "fireplace_room", "buddha", "car"]
    assert paper["cameras"] == 100 and paper["search"]["iterations"] == 80
    assert paper["evaluation"]["splits"] == 15 and paper["evaluation"]["train_fraction"] == 0.8
    assert paper["search"]["objectives"] == ["render_time", "total_time"]
    assert paper["detail"] == "paper" and paper["measurement"]["max_bounces"] == 3
    assert paper["evaluation"]["rbf"]["features"] == 100
    assert paper["evaluation"]["rbf"]["width"] == 1.0
    default = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    assert default["scenes"] == paper["scenes"]  # the default keeps the full structure
    assert set(default) == set(paper)


def test_a_bad_config_value_is_named(tmp_path):
    result = snakemake("-n", "--cores", "2", "--configfile", str(REPO / "config" / "test.yaml"),
                       "--config", "cameras=1", cwd=tmp_path)
    assert result.returncode != 0
    assert "cameras" in result.stderr + result.stdout


def test_an_unknown_scene_is_named(tmp_path):
    config = yaml.safe_load((REPO / "config" / "test.yaml").read_text())
    config["scenes"] = ["sponza", "no_such_scene"]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(config))
    result = snakemake("-n", "--cores", "2", "--configfile", str(path), cwd=tmp_path)
    assert result.returncode != 0
    assert "no_such_scene" in result.stderr + result.stdout


def _wildcards(text: str, rule: str) -> list[dict[str, str]]:
    """The wildcards of every job of ``rule`` in a dry run's output."""
    found = []
    for name, block in _job_blocks(text):
        m = re.search(r"^\s*wildcards: (.*)$", block, flags=re.M)
        if name == rule and m:
            found.append(dict(item.split("=", 1) for item in m.group(1).split(", ")))
    return found


def test_full_dag_of_the_test_profile(tmp_path):
    """Every stage is in the default target, each scene's baseline in its own chunk jobs
    (one rule `tune`, wildcards scene and chunk), no job per trace file."""
    config = yaml.safe_load((REPO / "config" / "test.yaml").read_text())
    jobs = dry_run(tmp_path)
    n_scenes = len(config["scenes"])
    for rule in ("cameras", "indicators", "scene_info", "preview", "probe", "tune", "scene"):
        assert jobs[rule] == n_scenes, rule
    assert sorted((w["scene"], w["chunk"]) for w in _wildcards(jobs["_text"], "tune")) \
        == sorted((scene, "0") for scene in config["scenes"])
    assert "trace" not in jobs
    for rule in ("runtime_estimate", "collect_traces", "evaluate", "metrics", "fig2", "fig4",
                 "fig5", "fig6", "fig7", "fig8", "fig9", "fig10", "previews",
                 "resolved_config", "summary", "all"):
        assert jobs[rule] == 1, rule


def test_paper_profile_chunks_the_baselines(tmp_path):
    """100 cameras in jobs of 10: ten tune jobs per scene, and the probe before them."""
    jobs = dry_run(tmp_path, profile="paper")
    assert jobs["tune"] == 7 * 10 and "trace" not in jobs
    chunks = {(w["scene"], w["chunk"]) for w in _wildcards(jobs["_text"], "tune")}
    assert len(chunks) == 7 * 10 and {c for _, c in chunks} == {str(c) for c in range(10)}
    assert jobs["probe"] == 7 and jobs["runtime_estimate"] == 1


def _job_blocks(text: str):
    """(rule, block text) of every job in a dry run's output."""
    for block in re.split(r"\n(?=(?:local)?rule \w+:)", text):
        m = re.match(r"(?:local)?rule (\w+):", block)
        if m:
            yield m.group(1), block


def test_timing_jobs_claim_every_core_and_the_timing_resource(tmp_path):
    """Measuring jobs (probe, tune, evaluate and its runs under the other camera
    normalisations, and the trade studies that render: the
    hybrid run, model size, repeats) never run beside another job: they claim all the cores
    given and timing=1 (registered as 1 by default); the preview renders on one thread (so
    two run side by side), and everything else only computes."""
    jobs = dry_run(tmp_path, cores=2)
    seen, benchmarks, summary_inputs = set(), [], set()
    for rule, block in _job_blocks(jobs["_text"]):
        timing = (rule in ("probe", "evaluate", "tradeoff_hybrid_run", "tradeoff_model_size",
                          "tradeoff_repeats", "confirm", "confirm_trade",
                          "confirm_frame_size", "sensitivity_morris", "reduced", "tune")
                 or rule.startswith("evaluate_"))
        if timing:
            assert "threads: 2" in block, block
            assert re.search(r"resources:.*timing=1", block), block
            seen.add(rule)
            benchmarks.append(re.search(r"benchmark: (\S+)", block).group(1))
        else:
            assert "timing=" not in block, block
        if rule == "summary":
            summary_inputs = set(re.search(r"input: (.*)", block).group(1).split(", "))
        if rule == "preview":
            assert "threads: 2" not in block, block  # one thread: Snakemake prints no line
    assert {"evaluate", "probe", "tune", "tradeoff_hybrid_run", "tradeoff_repeats", "confirm",
            "confirm_trade", "confirm_frame_size"} <= seen
    # the evaluation under the other camera normalisations renders too
    assert "evaluate_normalisation" in seen
    # summary.md's run time counts every measuring job's wall time
    assert len(benchmarks) == len(set(benchmarks)) > len(seen)
    assert set(benchmarks) <= summary_inputs, sorted(set(benchmarks) - summary_inputs)
    assert "timing=1" in snakemake("-n", "--cores", "2", "--configfile",
                                   str(REPO / "config" / "test.yaml"), cwd=tmp_path).stdout


def test_per_scene_target_makes_only_that_scene(tmp_path):
    """`snakemake <results>/car/results.txt`: the scene's own results (rule scene)."""
    jobs = dry_run(tmp_path, "results/test/car/results.txt")
    assert jobs["tune"] == 1 and jobs["scene"] == 1
    assert _wildcards(jobs["_text"], "tune") == [{"scene": "car", "chunk": "0"}]
    for rule in ("cameras", "indicators", "scene_info", "preview"):
        assert jobs[rule] == 1, rule
    for rule in ("evaluate", "metrics", "summary", "probe"):
        assert rule not in jobs, rule


def test_per_figure_target_makes_only_that_figure(tmp_path):
    jobs = dry_run(tmp_path, "fig4")
    assert jobs["fig4"] == 1 and jobs["metrics"] == 1 and jobs["evaluate"] == 1
    others = {"fig2", "fig5", "fig6", "fig7", "fig8", "fig9", "fig10", "previews", "summary",
              "preview"}
    assert not others & set(jobs), others & set(jobs)
    # the metrics read the confirmed medians, not the drift summary: no sensitivity or
    # trade-off job stands between the searches and a figure
    assert jobs["confirm_gather"] == 1 and "drift_summary" not in jobs
    studies = {rule for rule in jobs if rule.startswith(("sensitivity", "reduced", "tradeoff"))}
    assert not studies, studies


def test_default_profile_runs_from_a_different_working_directory(tmp_path):
    """The default configfile is found beside the Snakefile (e.g. with --directory)."""
    result = snakemake("-n", "--cores", "2", cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "wildcards: scene=sponza, chunk=0" in result.stdout
    assert not (tmp_path / "results").exists()  # a dry run writes nothing


def test_stale_trace_files_are_never_read(tmp_path):
    """A search the configuration does not produce (an earlier run's) is no input: the
    commands are given the configuration's own chunk directories (declared outputs, which
    Snakemake empties before their job reruns), never the results folder to scan."""
    config = yaml.safe_load((REPO / "config" / "test.yaml").read_text())
    stale = tmp_path / "results" / "test" / "tune" / "gallery" / "chunk_7"
    (stale / "traces" / "gallery" / "render_time").mkdir(parents=True)
    (stale / "traces" / "gallery" / "render_time" / "camera_0070.json").write_text("{}")
    result = snakemake("-n", "-p", "--cores", "2", "--configfile",
                       str(REPO / "config" / "test.yaml"), cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    commands = [line for line in result.stdout.splitlines()
                if "bvhtune collect-traces" in line or "bvhtune evaluate" in line]
    assert commands
    for command in commands:
        for scene in config["scenes"]:
            assert f"results/test/tune/{scene}/chunk_0" in command, (scene, command)
        assert "gallery" not in command and "chunk_7" not in command
        assert not any(word.rstrip("/").endswith(("results/test", "/tune", "/traces"))
                       for word in command.split())
    shutil.rmtree(tmp_path / "results")
