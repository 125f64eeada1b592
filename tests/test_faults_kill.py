"""A real ``bvhtune tune`` killed with SIGKILL mid-run (issue 14, "Tests"): the rerun
resumes, nothing is measured twice, and the searches equal those of an uninterrupted run.

The deterministic render_cost objective on the Cornell box keeps it quick and makes the
comparison exact (its values are traversal counters, not timings).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import write_box_scene

N_CAMERAS, ITERATIONS = 3, 40
#: fields of a trace row that legitimately differ between runs (timings, and whether the
#: value was measured or replayed from the cache)
VARYING = {"build_s", "render_s", "build_repeats", "render_repeats", "measured"}


@pytest.fixture(scope="module")
def inputs(mesh_dir, tmp_path_factory):
    return write_box_scene(tmp_path_factory.mktemp("kill"), mesh_dir, N_CAMERAS)


def _tune_command(inputs, out: Path, writer: str) -> list[str]:
    scene_file, cameras_file = inputs
    script = Path(sys.executable).parent / "bvhtune"
    program = [str(script)] if script.exists() else [sys.executable, "-m", "bvhtune.cli.main"]
    return [*program, "tune", "--scene", str(scene_file), "--cameras", str(cameras_file),
            "--objective", "render_cost", "--iterations", str(ITERATIONS), "--seed", "1",
            "--width", "64", "--height", "64", "--threads", "1", "--out", str(out),
            "--writer", writer, "--json"]


def _segment_lines(cache: Path) -> int:
    return sum(p.read_bytes().count(b"\n") for p in cache.glob("segment-*.jsonl"))


def _traces(out: Path) -> dict[int, dict]:
    traces = {}
    for path in sorted((out / "traces").rglob("camera_*.json")):
        document = json.loads(path.read_text())
        rows = [{k: v for k, v in row.items() if k not in VARYING}
                for row in (document["recommended"], *document["rows"])]
        traces[document["camera"]] = {"rows": rows, "best": document["best"]}
    return traces


def test_a_killed_tune_job_resumes_and_measures_nothing_twice(inputs, tmp_path):
    out = tmp_path / "run"
    cache = out / "cache"
    job = subprocess.Popen(_tune_command(inputs, out, "killed"), stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE)
    # kill it once the first camera is done and the second is being measured
    deadline = time.monotonic() + 120
    while job.poll() is None and time.monotonic() < deadline:
        if cache.is_dir() and _segment_lines(cache) >= ITERATIONS + 10:
            os.kill(job.pid, signal.SIGKILL)
            break
        time.sleep(0.002)
    job.wait(timeout=60)
    assert job.returncode == -signal.SIGKILL, (
        f"the job was not killed mid-run (exit {job.returncode}): "
        f"{job.stderr.read().decode()[-2000:]}")
    job.stderr.close()
    killed_lines = _segment_lines(cache)
    done_before = set(_traces(out))
    assert 0 in done_before and 2 not in done_before  # interrupted between cameras 0 and 2

    rerun = subprocess.run(_tune_command(inputs, out, "rerun"), capture_output=True, text=True,
                           timeout=300)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    summary = {r["camera"]: r for r in json.loads(rerun.stdout)["cameras"]}
    for camera in done_before:
        assert summary[camera]["resumed"], camera  # not searched again

    # nothing measured twice: every (scene, camera, configuration, settings) key once, over
    # the killed job's segment and the rerun's
    keys = []
    for segment in sorted(cache.glob("segment-*.jsonl")):
        for line in segment.read_text().splitlines():
            record = json.loads(line)
            keys.append((record["scene"], record["camera"], record["config_key"],
                         record["settings_key"]))
    assert len(keys) == len(set(keys)), "a configuration was measured twice"
    assert len(keys) >= killed_lines  # the rerun kept what the killed job had measured
    assert any(s.name.startswith("segment-killed-") for s in cache.glob("segment-*.jsonl"))

    # the resumed searches equal an uninterrupted run's
    reference = tmp_path / "reference"
    whole = subprocess.run(_tune_command(inputs, reference, "whole"), capture_output=True,
                           text=True, timeout=300)
    assert whole.returncode == 0, whole.stderr[-3000:]
    resumed, uninterrupted = _traces(out), _traces(reference)
    assert sorted(resumed) == list(range(N_CAMERAS))
    for camera in range(N_CAMERAS):
        for i, (a, b) in enumerate(zip(resumed[camera]["rows"], uninterrupted[camera]["rows"])):
            differ = {k: (a.get(k), b.get(k)) for k in set(a) | set(b) if a.get(k) != b.get(k)}
            assert not differ, f"camera {camera}, row {i - 1}: {differ}"
    assert resumed == uninterrupted
    # and the uninterrupted run measured exactly as many configurations as the two together
    assert _segment_lines(reference / "cache") == len(keys)
