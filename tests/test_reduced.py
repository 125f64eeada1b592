"""Reduced searches (issue 18): Nelder–Mead over a scene's top-k parameters, the others at
the recommended values, on the real renderer (Cornell box, 16 x 16, render_cost), and
their comparison with the full search."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from conftest import write_box_scene

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED
from bvhtune.render.session import RenderSession
from bvhtune.scene import load_scene, read_cameras
from bvhtune.tune.baseline import camera_seed, run_baseline, search_camera, trace_tables
from bvhtune.tune.nelder_mead import NelderMeadTuner
from bvhtune.tune.reduced import (FRONTIER_ROW_COLUMNS, METRIC_COLUMNS, ReducedTuner,
                                  reduced_frontier_rows, reduced_metrics,
                                  reduced_summary_lines,
                                  reduced_table, reduced_trace_path, run_reduced,
                                  search_reduced, summarise_reduced)
from bvhtune.tune.store import MeasurementSettings, TraceFileError, iter_trace_files

ITERATIONS = 16
SETTINGS = MeasurementSettings(width=16, height=16, threads=1)
TIMING = {"build_s", "render_s", "build_repeats", "render_repeats", "measured"}


@pytest.fixture(scope="module")
def box(mesh_dir, tmp_path_factory):
    scene_file, cameras_file = write_box_scene(tmp_path_factory.mktemp("box"), mesh_dir, 2)
    session = RenderSession(load_scene(scene_file), width=16, height=16, threads=1)
    return scene_file, cameras_file, session, read_cameras(cameras_file)


def deterministic(rows):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


def test_fixed_parameters_stay_at_the_recommended_values(box):
    _, _, session, cameras = box
    free = ["maxLeafSize", "quality", "travcost"]
    trace = search_reduced(lambda c: session.measure(c, cameras[0]), "render_cost", free,
                           iterations=ITERATIONS, seed=camera_seed(0, 0))
    assert trace["run"]["parameters"] == ["quality", "maxLeafSize", "travcost"]  # Table 1 order
    assert trace["run"]["k"] == 3
    rows = trace["rows"]
    assert len(rows) == ITERATIONS
    held = [n for n in PARAMETER_NAMES if n not in free]
    for row in rows:
        assert {n: row[n] for n in held} == {n: getattr(RECOMMENDED, n) for n in held}
    # the free ones do move (the test could fail), and best-so-far never exceeds the start
    assert len({(r["quality"], r["maxLeafSize"], r["travcost"]) for r in rows}) > 3
    assert trace["best"]["value"] <= trace["recommended"]["value"]
    assert rows[0]["step"] == "initial" and rows[4]["step"] != "initial"   # k + 1 = 4 vertices


def test_all_eleven_free_is_the_full_search_under_the_same_seed(box):
    _, _, session, cameras = box
    measure = lambda c: session.measure(c, cameras[1])  # noqa: E731
    # a fresh SeedSequence each time: scipy's LatinHypercube spawns from the one it is
    # given, so a reused SeedSequence object would draw another simplex
    full = search_camera(measure, "render_cost", iterations=30, seed=camera_seed(3, 1))
    reduced = search_reduced(measure, "render_cost", list(reversed(PARAMETER_NAMES)),
                             iterations=30, seed=camera_seed(3, 1))
    assert deterministic(reduced["rows"]) == deterministic(full["rows"])
    assert reduced["best"] == full["best"]
    a = NelderMeadTuner(RECOMMENDED, camera_seed(3, 1))
    b = ReducedTuner(PARAMETER_NAMES, RECOMMENDED, camera_seed(3, 1))
    assert np.array_equal(a.search.simplex, b.search.simplex)


def test_all_eleven_free_with_remeasured_repeats_is_the_full_search(box):
    """search_reduced drives search_camera, so remeasure_repeats and the overhead accounting
    carry over: with every parameter free it repeats the full search's frames."""
    _, _, session, cameras = box
    measure = lambda c: session.measure(c, cameras[0])  # noqa: E731
    full = search_camera(measure, "render_cost", iterations=40, seed=camera_seed(1, 0),
                         remeasure_repeats=True)
    reduced = search_reduced(measure, "render_cost", PARAMETER_NAMES, iterations=40,
                             seed=camera_seed(1, 0), remeasure_repeats=True)
    assert deterministic(reduced["rows"]) == deterministic(full["rows"])
    assert reduced["overhead"]["remeasured"] == full["overhead"]["remeasured"] > 0
    assert reduced["run"] == {**full["run"], "parameters": list(PARAMETER_NAMES), "k": 11}
    assert "parameters" not in full["run"]  # the default's run is unchanged (resume)


def test_bad_parameter_lists_are_named():
    with pytest.raises(ValueError, match="maxleafsize"):
        ReducedTuner(["maxleafsize"])
    with pytest.raises(ValueError, match="repeat"):
        ReducedTuner(["quality", "quality"])
    with pytest.raises(ValueError, match="at least one"):
        ReducedTuner([])


def test_run_reduced_writes_trace_files_the_tables_read(box, tmp_path):
    scene_file, cameras_file, session, _ = box
    factory = lambda scene, settings: session  # noqa: E731
    out = tmp_path / "run"
    free = {"render_cost": ["maxLeafSize", "quality"]}
    paths = run_reduced(scene_file, cameras_file, out, free, cameras=[0, 1],
                        iterations=ITERATIONS, seed=0, settings=SETTINGS,
                        session_factory=factory)
    assert paths == [reduced_trace_path(out, "box", "render_cost", 2, k) for k in (0, 1)]
    traces, recommended = reduced_table(paths)
    base, _ = trace_tables(paths)
    assert list(traces.columns) == [*base.columns, "k", "parameters"]
    assert (traces["k"] == 2).all() and (traces["parameters"] == "quality,maxLeafSize").all()
    assert len(traces) == 2 * ITERATIONS and len(recommended) == 2
    # resumed: the same run again measures nothing and keeps the files
    before = [p.stat().st_mtime_ns for p in paths]
    again = run_reduced(scene_file, cameras_file, out, free, cameras=[0, 1],
                        iterations=ITERATIONS, seed=0, settings=SETTINGS,
                        session_factory=factory)
    assert again == paths and [p.stat().st_mtime_ns for p in paths] == before
    with pytest.raises(TraceFileError, match="different reduced run"):
        run_reduced(scene_file, cameras_file, out, free, cameras=[0], iterations=ITERATIONS,
                    seed=1, settings=SETTINGS, session_factory=factory)

    # against the full baseline of the same cameras
    run_baseline(scene_file, cameras_file, tmp_path / "full", objectives=["render_cost"],
                 iterations=ITERATIONS, seed=0, settings=SETTINGS, session_factory=factory)
    full, full_rec = trace_tables(iter_trace_files(tmp_path / "full" / "traces"))
    metrics = reduced_metrics(traces, full, full_rec)
    assert list(metrics.columns) == list(METRIC_COLUMNS)
    assert len(metrics) == 2
    for m in metrics.itertuples():
        f = full[(full["camera"] == m.camera)]
        assert m.roofline_value == f["value"].min()
        assert m.final_roofline_fraction == pytest.approx(m.roofline_value / m.reduced_best)
        assert m.full_iterations_to_target <= ITERATIONS
    summary = summarise_reduced(metrics)
    assert set(summary["scene"]) == {"box", "all"}
    (line,) = reduced_summary_lines(summary)
    assert line.startswith("- render_cost, top 2: ") and "of 2 searches" in line

    # on the trade-off frontier, against the full search's roofline
    points = reduced_frontier_rows(traces, recommended, full, full_rec, caps=[10])
    assert list(points.columns) == list(FRONTIER_ROW_COLUMNS)
    assert sorted(set(points["iterations"])) == [10, ITERATIONS]
    last = points[points["iterations"] == ITERATIONS].set_index("camera")
    for m in metrics.itertuples():
        assert last.loc[m.camera, "reached_value"] == m.reduced_best
        assert last.loc[m.camera, "roofline_fraction"] == pytest.approx(m.final_roofline_fraction)
        values = traces.loc[traces["camera"] == m.camera, "value"]
        assert last.loc[m.camera, "cumulative_time"] == pytest.approx(values.sum())


def test_iterations_to_the_target_and_the_final_fraction():
    def table(values, k=None):
        rows = [{"scene": "s", "camera": 0, "objective": "render_cost", "iteration": i,
                 "feasible": np.isfinite(v), "value": v} for i, v in enumerate(values)]
        t = pd.DataFrame(rows)
        if k is not None:
            t["k"], t["parameters"] = k, "quality,maxLeafSize"
        return t

    full = table([10.0, 8.0, 5.0, 6.0])
    reduced = table([9.0, np.nan, 5.2, 5.1], k=2)       # 5.2 <= 5 / 0.95 = 5.263
    (m,) = reduced_metrics(reduced, full).itertuples()
    assert m.roofline_value == 5.0 and m.reduced_best == 5.1
    assert m.final_roofline_fraction == pytest.approx(5.0 / 5.1)
    assert m.iterations_to_target == 3 and m.full_iterations_to_target == 3
    (never,) = reduced_metrics(table([9.0, 7.0], k=2), full).itertuples()
    assert pd.isna(never.iterations_to_target)
    with pytest.raises(ValueError, match="target"):
        reduced_metrics(reduced, full, target=1.5)


def test_reduced_searches_and_the_reduced_rbf_on_the_frontier():
    """frontier_rows places reduced searches (k < 11) and the RBF on the reduced action
    space against the full search's roofline, on rows of split -1."""
    from bvhtune.evaluate.tradeoff.frontier import frontier_rows, summarise_frontier

    measured = {"feasible": True, "build_s": 1.0, "render_s": 1.0, "node_visits": 6,
                "triangle_tests": 4, "rays": 1}  # render_cost 10
    key = {"scene": "s", "camera": 0, "objective": "render_cost"}
    searches = pd.DataFrame([{**key, "iteration": i, "feasible": True, "value": v,
                              **{c: measured[c] for c in ("build_s", "render_s")}}
                             for i, v in enumerate([10.0, 8.0, 5.0, 6.0])])
    recommended = pd.DataFrame([{"scene": "s", "camera": 0, **measured}])
    predictions = pd.DataFrame([{**key, "split": 0, "predictor": "nearest",
                                 "feasible": True, "value": 7.0}])
    reduced = pd.DataFrame([{**key, "iteration": i, "feasible": bool(np.isfinite(v)),
                             "value": v, "k": 2, "parameters": "quality,maxLeafSize"}
                            for i, v in enumerate([9.0, np.nan, 5.2, 5.1])])
    reduced_rec = pd.DataFrame([{**key, "k": 2, **measured}])
    rbf = pd.DataFrame([{**key, "k": 2, "predictor": "rbf_reduced", "feasible": True,
                         "value": 6.0},
                        {**key, "k": 11, "predictor": "rbf_reduced", "feasible": False,
                         "value": np.nan}])
    table = frontier_rows(searches, recommended, predictions, caps=[2],
                          reduced=(reduced, reduced_rec), reduced_predictions=rbf)
    mine = table[table["strategy"].str.startswith("reduced")].set_index(
        ["strategy", "k", "iterations"])
    assert (mine["split"] == -1).all()
    last = mine.loc[("reduced_search", 2, 4)]
    assert last["reached_value"] == 5.1
    assert last["roofline_fraction"] == pytest.approx(5.0 / 5.1)
    # the infeasible frame costs the recommended configuration's (10)
    assert last["cumulative_time"] == pytest.approx(9.0 + 10.0 + 5.2 + 5.1)
    pred = table[(table["strategy"] == "reduced_prediction")].set_index("k")
    assert pred.loc[2, "roofline_fraction"] == pytest.approx(5.0 / 6.0)
    assert pred.loc[2, "overhead"] == pytest.approx(4 * 6.0 / (4 * 5.0) - 1)
    assert pred.loc[11, "reached_value"] == 10.0  # infeasible: the recommended frame
    summary = summarise_frontier(table)
    assert {2, 11} <= set(summary.loc[summary["strategy"] == "reduced_prediction", "k"])
