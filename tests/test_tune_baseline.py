"""End to end: ``bvhtune tune`` and ``collect-traces`` with the real renderer on the Cornell
box (McGuire's OBJ from scenes/meshes), 16 x 16 pixels, the deterministic render_cost
objective and a few iterations."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from conftest import write_box_scene

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED
from bvhtune.cli.main import main
from bvhtune.scene import (INDICATOR_NAMES, Camera, read_cameras,
                           write_cameras)
from bvhtune.tune import baseline
from bvhtune.tune.baseline import trace_path
from bvhtune.tune.store import read_trace

ITERATIONS = 14
TIMING_FIELDS = {"build_s", "render_s", "build_repeats", "render_repeats"}
CONTRACT_COLUMNS = (["scene", "camera", "objective", "iteration", *PARAMETER_NAMES,
                     "feasible", "build_s", "render_s", "node_visits", "triangle_tests",
                     "rays", "value", "best_value", *INDICATOR_NAMES,
                     *(f"norm_{n}" for n in INDICATOR_NAMES)])


@pytest.fixture(scope="module")
def inputs(mesh_dir, tmp_path_factory):
    return write_box_scene(tmp_path_factory.mktemp("inputs"), mesh_dir, 2)


def tune(inputs, out, capsys, *extra):
    scene_file, cameras_file = inputs
    code = main(["tune", "--scene", str(scene_file), "--cameras", str(cameras_file),
                 "--objective", "render_cost", "--iterations", str(ITERATIONS), "--seed", "3",
                 "--width", "16", "--height", "16", "--threads", "1",
                 "--out", str(out), "--json", *extra])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def deterministic(trace):
    rows = [trace["recommended"], *trace["rows"]]
    return [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in rows]


def segment_lines(cache):
    return sum(len(p.read_text().splitlines()) for p in cache.glob("segment-*.jsonl"))


def test_tune_twice_with_one_seed_gives_identical_traces(inputs, tmp_path, capsys):
    one = tune(inputs, tmp_path / "one", capsys)
    two = tune(inputs, tmp_path / "two", capsys)

    assert [r["camera"] for r in one["cameras"]] == [0, 1]
    for r1, r2 in zip(one["cameras"], two["cameras"]):
        for key in ("camera", "objective", "default_value", "best_value", "best_config",
                    "best_iteration"):
            assert r1[key] == r2[key]
        # best-so-far is never worse than the recommended configuration (§5.1)
        assert r1["best_value"] <= r1["default_value"]
        assert set(r1["best_config"]) == set(PARAMETER_NAMES)
        t1, t2 = read_trace(r1["trace"]), read_trace(r2["trace"])
        assert deterministic(t1) == deterministic(t2)
        assert len(t1["rows"]) == ITERATIONS
        assert {n: t1["recommended"][n] for n in PARAMETER_NAMES} == RECOMMENDED.to_dict()
        assert t1["recommended"]["value"] == r1["default_value"]
        assert min(r["value"] for r in t1["rows"] if r["feasible"]) == r1["best_value"]
    # the tuner's overhead is measured and reported (not asserted on: a timing)
    assert one["overhead"]["iteration_s"] > 0 and one["overhead"]["fraction"] is not None
    # the session's JIT compile is recorded once per job, on its first trace (a structural
    # fact; its value depends on numba's cache)
    compiles = [read_trace(r["trace"])["overhead"]["jit_compile_s"] for r in one["cameras"]]
    assert compiles[0] >= 0 and compiles[1:] == [0.0] * (len(compiles) - 1)


def test_resume_and_collect(inputs, tmp_path, capsys):
    out = tmp_path / "run"
    first = tune(inputs, out, capsys, "--camera", "0")
    assert [r["camera"] for r in first["cameras"]] == [0]
    cache = out / "cache"
    measured = segment_lines(cache)
    assert measured == sum(
        r["measured"] for t in [read_trace(first["cameras"][0]["trace"])]
        for r in [t["recommended"], *t["rows"]])

    # all cameras: camera 0 is resumed from its trace file, camera 1 is searched
    second = tune(inputs, out, capsys)
    assert [(r["camera"], r["resumed"]) for r in second["cameras"]] == [(0, True), (1, False)]
    assert second["cameras"][0]["best_value"] == first["cameras"][0]["best_value"]

    # an interrupted camera: its trace file is gone but its measurements are cached
    lines = segment_lines(cache)
    trace_path(out, "box", "render_cost", 1).unlink()
    third = tune(inputs, out, capsys)
    assert [(r["camera"], r["resumed"]) for r in third["cameras"]] == [(0, True), (1, False)]
    assert segment_lines(cache) == lines  # nothing measured twice
    assert third["cameras"][1]["best_value"] == second["cameras"][1]["best_value"]

    # the tidy tables
    code = main(["collect-traces", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["rows"] == 2 * ITERATIONS
    traces = pd.read_csv(out / "traces.csv")
    recommended = pd.read_csv(out / "recommended.csv")
    assert list(traces.columns) == CONTRACT_COLUMNS
    assert list(recommended.columns) == CONTRACT_COLUMNS
    assert traces.groupby("camera")["iteration"].apply(list).to_dict() == {
        0: list(range(ITERATIONS)), 1: list(range(ITERATIONS))}
    assert (recommended["iteration"] == -1).all() and len(recommended) == 2
    feasible = traces[traces["feasible"]]
    assert (feasible["value"] == feasible["node_visits"] + feasible["triangle_tests"]).all()
    # indicators joined in: the camera position differs per camera, the scene's does not
    per_camera = traces.groupby("camera")[["camera_x", "num_triangles", "norm_extent"]].nunique()
    assert (per_camera == 1).all().all()
    assert traces["num_triangles"].nunique() == 1 and traces["num_triangles"].iloc[0] > 0


def test_a_foreign_trace_file_is_an_error_naming_it(inputs, tmp_path, capsys):
    out = tmp_path / "run"
    tune(inputs, out, capsys, "--camera", "0")
    path = trace_path(out, "box", "render_cost", 0)
    path.write_text(path.read_text()[:100])  # truncated
    scene_file, cameras_file = inputs
    code = main(["tune", "--scene", str(scene_file), "--cameras", str(cameras_file),
                 "--objective", "render_cost", "--iterations", str(ITERATIONS), "--seed", "3",
                 "--width", "16", "--height", "16", "--camera", "0", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "camera_0000.json" in err and "truncated" in err


def test_unknown_camera_is_an_error(inputs, tmp_path, capsys):
    scene_file, cameras_file = inputs
    code = main(["tune", "--scene", str(scene_file), "--cameras", str(cameras_file),
                 "--camera", "7", "--out", str(tmp_path)])
    assert code == 2 and "camera 7" in capsys.readouterr().err


def retune_after_an_edit(scene_file, cameras_file, out, fresh, capsys):
    """Camera 0's run again after an edit (of an input or of the measuring code): into
    ``out`` it fails, naming the old trace file as a 'different run'; into ``fresh``, with
    ``out``'s cache, it succeeds.  Returns that fresh trace."""
    args = ["tune", "--scene", str(scene_file), "--cameras", str(cameras_file), "--objective",
            "render_cost", "--iterations", str(ITERATIONS), "--seed", "3", "--width", "16",
            "--height", "16", "--threads", "1", "--camera", "0", "--json"]
    code = main([*args, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "camera_0000.json" in err and "different run" in err
    code = main([*args, "--out", str(fresh), "--cache", str(out / "cache")])
    result = json.loads(capsys.readouterr().out)
    assert code == 0
    return read_trace(result["cameras"][0]["trace"])


def test_edited_inputs_are_not_resumed_or_reused(inputs, tmp_path, capsys):
    """A changed camera table changes the inputs fingerprint: the old trace file is a
    'different run' (an error naming it), and a fresh output measures anew."""
    scene_file, cameras_file = inputs
    out = tmp_path / "run"
    tune(inputs, out, capsys, "--camera", "0")
    cameras = read_cameras(cameras_file)
    moved = [Camera(cameras[0].position + 0.1, cameras[0].target, cameras[0].vertical_fov),
             *cameras[1:]]
    edited = tmp_path / "cams.csv"
    write_cameras(moved, edited)
    # same cache, new output: nothing of the old camera is reused
    trace = retune_after_an_edit(scene_file, edited, out, tmp_path / "fresh", capsys)
    assert trace["recommended"]["measured"] is True


def test_measurements_of_edited_measuring_code_are_not_resumed_or_reused(
        inputs, tmp_path, capsys, monkeypatch):
    """After an edit of the builder, the traversal or the renderer (a new measuring-code
    fingerprint), the old trace file is a 'different run' and the cache holds nothing the
    edited code measured: everything is measured again."""
    scene_file, cameras_file = inputs
    out = tmp_path / "run"
    first = read_trace(tune(inputs, out, capsys, "--camera", "0")["cameras"][0]["trace"])
    monkeypatch.setattr(baseline, "measuring_code_digest", lambda: "0123456789abcdef")
    trace = retune_after_an_edit(scene_file, cameras_file, out, tmp_path / "fresh", capsys)
    assert trace["run"]["settings"]["code"] == "0123456789abcdef"
    # the same search (render_cost is deterministic) measures as much as the first did,
    # where the unchanged code would have replayed all of it from the cache
    measured = [sum(r["measured"] for r in [t["recommended"], *t["rows"]]) for t in (first, trace)]
    assert measured[0] > 0 and measured[1] == measured[0]
    assert [r["value"] for r in trace["rows"]] == [r["value"] for r in first["rows"]]
