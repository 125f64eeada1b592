"""The search loop of the baselines (bvhtune.tune.baseline.search_camera) on a real measured
function: an Embree build of a real mesh (CornellBox-Sphere, 2,188 triangles, read by
trimesh) and the traversal of a fixed set of rays, counted by the BVH kernels."""

from __future__ import annotations

import time

import numpy as np
import pytest
import trimesh

from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED, BuildConfig
from bvhtune.bvh.traverse import trace_closest
from bvhtune.render.session import Measurement
from bvhtune.tune.baseline import search_camera
from bvhtune.tune.space import canonicalise, config_key
from bvhtune.tune.store import MeasurementSettings, MeasurementStore

TIMING_FIELDS = {"build_s", "render_s", "build_repeats", "render_repeats"}


@pytest.fixture(scope="module")
def ray_measure(mesh_dir):
    """measure(config) -> Measurement: build the BVH, trace 2,000 fixed rays, count the work."""
    mesh = trimesh.load(mesh_dir / "CornellBox-Sphere.obj", force="mesh")
    vertices = np.asarray(mesh.vertices, np.float32)
    triangles = np.asarray(mesh.faces, np.int32)
    rng = np.random.default_rng(0)
    centre = vertices.mean(axis=0)
    origins = centre + 0.3 * rng.normal(size=(2000, 3))
    directions = rng.normal(size=(2000, 3))
    # JIT warm-up of the builder callbacks and the traversal kernel, outside every timing
    trace_closest(build_bvh(vertices, triangles, RECOMMENDED, threads=1), origins[:10], directions[:10])
    calls = []

    def measure(config: BuildConfig) -> Measurement:
        calls.append(config)
        t0 = time.perf_counter()
        bvh = build_bvh(vertices, triangles, config, threads=1)
        t1 = time.perf_counter()
        hits = trace_closest(bvh, origins, directions)
        t2 = time.perf_counter()
        return Measurement(build_s=t1 - t0, render_s=t2 - t1, build_repeats=[t1 - t0],
                           render_repeats=[t2 - t1], node_visits=hits["node_visits"],
                           triangle_tests=hits["triangle_tests"], rays=len(origins))

    measure.calls = calls
    return measure


def deterministic(rows):
    return [{k: v for k, v in row.items() if k not in TIMING_FIELDS} for row in rows]


def test_search_rows_and_best_so_far(ray_measure):
    ray_measure.calls.clear()
    trace = search_camera(ray_measure, "render_cost", iterations=40, seed=5, scene="box", camera=2)
    rows = trace["rows"]
    assert [r["iteration"] for r in rows] == list(range(40))
    assert trace["recommended"]["iteration"] == -1
    assert {r["camera"] for r in rows} == {2} and {r["objective"] for r in rows} == {"render_cost"}

    # the recommended configuration is measured and is the first vertex of the search
    rec = trace["recommended"]
    assert {n: rec[n] for n in PARAMETER_NAMES} == RECOMMENDED.to_dict()
    assert {n: rows[0][n] for n in PARAMETER_NAMES} == RECOMMENDED.to_dict()
    assert rows[0]["value"] == rec["value"] == rec["node_visits"] + rec["triangle_tests"]

    # best-so-far: running minimum of the feasible values, never worse than the recommended
    running = np.inf
    for r in rows:
        if r["feasible"]:
            assert r["value"] == r["node_visits"] + r["triangle_tests"]
            running = min(running, r["value"])
        assert r["best_value"] == running
    assert trace["best"]["value"] == running <= rec["value"]
    best_row = rows[trace["best"]["iteration"]]
    assert best_row["value"] == running
    assert trace["best"]["config"] == {n: best_row[n] for n in PARAMETER_NAMES}

    # every row holds a canonical configuration, and none was measured twice
    configs = [BuildConfig.from_dict({n: r[n] for n in PARAMETER_NAMES}) for r in rows]
    assert all(canonicalise(c) == c for c in configs)
    keys = [config_key(c) for c in ray_measure.calls]
    assert len(keys) == len(set(keys)) == trace["overhead"]["fresh_measurements"]
    assert sum(r["measured"] for r in rows) + rec["measured"] == len(keys)


def test_infeasible_configurations_are_recorded_and_the_search_goes_on(ray_measure):
    # maxDepth 1 cannot hold 2,188 triangles in leaves of at most 32 (Embree: "depth limit")
    start = BuildConfig(maxDepth=1)
    trace = search_camera(ray_measure, "render_cost", iterations=30, seed=1, start=start)
    assert trace["recommended"]["feasible"] is False
    assert "depth limit" in trace["recommended"]["error"]
    assert trace["recommended"]["value"] is None
    infeasible = [r for r in trace["rows"] if not r["feasible"]]
    assert infeasible and all(r["value"] is None and r["node_visits"] is None for r in infeasible)
    assert trace["infeasible"] == len(infeasible)
    assert len(trace["rows"]) == 30
    feasible = [r["value"] for r in trace["rows"] if r["feasible"]]
    assert feasible and trace["best"]["value"] == min(feasible)


def test_two_runs_with_one_seed_give_identical_traces(ray_measure):
    one = search_camera(ray_measure, "render_cost", iterations=30, seed=9)
    two = search_camera(ray_measure, "render_cost", iterations=30, seed=9)
    other = search_camera(ray_measure, "render_cost", iterations=30, seed=10)
    assert deterministic(one["rows"]) == deterministic(two["rows"])
    assert one["best"] == two["best"]
    assert deterministic(one["rows"]) != deterministic(other["rows"])


def test_objectives_share_measurements(ray_measure, tmp_path):
    settings = MeasurementSettings(width=16, height=16)
    store = MeasurementStore(tmp_path)
    ray_measure.calls.clear()
    first = search_camera(ray_measure, "render_cost", iterations=20, seed=4, store=store,
                          scene="box", camera=0, settings=settings)
    measured_first = len(ray_measure.calls)
    second = search_camera(ray_measure, "total_time", iterations=20, seed=4, store=store,
                           scene="box", camera=0, settings=settings)
    # same start, same simplex: the recommended configuration and the 12 vertices are reused
    assert second["recommended"]["measured"] is False
    assert not any(r["measured"] for r in second["rows"][:12])
    assert len(ray_measure.calls) - measured_first == second["overhead"]["fresh_measurements"]
    for a, b in zip(first["rows"][:12], second["rows"][:12]):
        assert a["feasible"] == b["feasible"]
        assert a["node_visits"] == b["node_visits"] and a["build_s"] == b["build_s"]
        if b["feasible"]:
            assert b["value"] == pytest.approx(b["build_s"] + b["render_s"])
    store.close()
    # a later reader (another search, the prediction checks) finds them on disk
    reader = MeasurementStore(tmp_path)
    assert reader.get("box", 0, RECOMMENDED, settings) is not None
    assert reader.get("box", 1, RECOMMENDED, settings) is None


def test_overhead_is_reported(ray_measure):
    trace = search_camera(ray_measure, "render_time", iterations=15, seed=0)
    overhead = trace["overhead"]
    # reported, not asserted on (timings): the fields exist and are consistent
    assert overhead["tuner_s"] >= 0 and overhead["iteration_s"] > 0
    assert overhead["fraction"] == pytest.approx(overhead["tuner_s"] / overhead["iteration_s"])


def test_bad_arguments_are_clear_errors(ray_measure):
    with pytest.raises(ValueError, match="unknown objective 'speed'"):
        search_camera(ray_measure, "speed")
    with pytest.raises(ValueError, match="iterations must be a positive integer"):
        search_camera(ray_measure, "render_cost", iterations=0)
