"""Faults of the workflow configuration (issue 14): a profile value the jobs cannot use is
refused when the workflow is read, before any job starts, naming the key."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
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


def _cache_keys(cache: Path, prefix: str = "segment-") -> list[tuple]:
    """(scene, camera, configuration, settings) of every measurement in the cache's
    segments whose name starts with ``prefix``."""
    keys = []
    for segment in sorted(cache.glob(f"{prefix}*.jsonl")):
        for line in segment.read_text().splitlines():
            try:
                record = json.loads(line)
            except json.JSONDecodeError:  # the killed writer's torn last line
                continue
            keys.append((record["scene"], record["camera"], record["config_key"],
                         record["settings_key"]))
    return keys


def test_a_killed_tune_job_resumes_from_the_cache_under_snakemake(tmp_path):
    """Issue 13: the tune job (rule tune, wildcards scene and chunk) declares its chunk
    directory, which Snakemake deletes before it reruns an interrupted job; the cache is
    undeclared, so the rerun replays every camera the killed job had finished and nothing
    is measured twice.  The whole run is killed (a crash: no clean-up), then unlocked and
    rerun with --rerun-incomplete."""
    config = yaml.safe_load((REPO / "config" / "cost.yaml").read_text())
    config["results"] = "r"
    config["measurement"].update(width=64, height=48, threads=1)  # a window to kill in
    profile = tmp_path / "profile.yaml"
    profile.write_text(yaml.safe_dump(config))
    def command(*args):  # the targets first: --configfile takes every word after it
        return [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), *args,
                "--cores", "1", "--configfile", str(profile)]

    chunk = tmp_path / "r" / "tune" / "car" / "chunk_0"
    traces = chunk / "traces" / "car" / "render_cost"
    run = subprocess.Popen(command("r/tune/car/chunk_0"), cwd=tmp_path,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           start_new_session=True)
    deadline = time.monotonic() + 300
    while run.poll() is None and time.monotonic() < deadline:
        if (traces / "camera_0000.json").exists():
            os.killpg(run.pid, signal.SIGKILL)  # snakemake and its job
            break
        time.sleep(0.002)
    run.wait(timeout=60)
    assert run.returncode == -signal.SIGKILL, f"not killed mid-run (exit {run.returncode})"
    done = sorted(p.name for p in traces.glob("camera_*.json"))
    assert "camera_0000.json" in done and "camera_0004.json" not in done, done
    cache = tmp_path / "r" / "cache"
    killed = _cache_keys(cache, "segment-tune-car-0-")
    finished = {key for key in killed if key[1] == 0}
    assert finished

    assert subprocess.run(command("--unlock"), cwd=tmp_path, capture_output=True,
                          timeout=120).returncode == 0
    rerun = subprocess.run(command("r/tune/car/chunk_0", "--rerun-incomplete"),
                           cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stdout[-3000:] + rerun.stderr[-3000:]
    assert sorted(p.name for p in traces.glob("camera_*.json")) == [
        f"camera_{k:04d}.json" for k in range(config["cameras"])]
    keys = _cache_keys(cache)
    assert len(keys) == len(set(keys)), "a configuration was measured twice"
    # the rerun measured none of camera 0's configurations: it replayed them
    rerun_keys = set(keys) - set(killed) - set(_cache_keys(cache, "segment-probe-"))
    assert rerun_keys and not {key for key in rerun_keys if key[1] == 0}
