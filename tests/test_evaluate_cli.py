"""`bvhtune evaluate` and `bvhtune metrics` end to end on real baselines of two real scenes.

The baselines are real: Embree builds and the path tracer renders the two Cornell boxes of
scenes/meshes (tiny images, a few cameras and iterations), and predictions that no
search measured are rendered through the measurement cache.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from bvhtune.cli.main import main
from bvhtune.evaluate.tables import METRIC_TABLES
from bvhtune.scene import camera_path, load_scene, write_cameras
from bvhtune.tune.baseline import run_baseline
from bvhtune.tune.store import MeasurementSettings

SCENES = ("CornellBox-Original", "CornellBox-Sphere")
N_CAMERAS, ITERATIONS, SPLITS = 5, 6, 3
OBJECTIVES = ("render_cost", "render_time")


@pytest.fixture(scope="module")
def baselines(tmp_path_factory, mesh_dir):
    root = tmp_path_factory.mktemp("evaluate")
    settings = MeasurementSettings(width=16, height=16, max_bounces=1, threads=1)
    for name in SCENES:
        scene_file = mesh_dir / f"{name}.obj"
        cameras = root / f"cameras_{name}.csv"
        write_cameras(camera_path(load_scene(scene_file), n=N_CAMERAS), cameras)
        run_baseline(scene_file, cameras, root / "baseline", objectives=OBJECTIVES,
                     iterations=ITERATIONS, seed=0, settings=settings)
    return root


def _evaluate(root, out, capsys, mesh_dir):
    code = main(["evaluate", "--traces", str(root / "baseline"), "--splits", str(SPLITS),
                 "--train-fraction", "0.8", "--seed", "3", "--out", str(out),
                 "--scene-path", str(mesh_dir / "{scene}.obj"),
                 "--cameras-path", str(root / "cameras_{scene}.csv"),
                 "--rbf-features", "20", "--epochs", "5", "--json"])
    assert code == 0
    return json.loads(capsys.readouterr().out)


def test_evaluate_then_metrics(baselines, mesh_dir, capsys):
    root = baselines
    info = _evaluate(root, root / "evaluation", capsys, mesh_dir)
    n_predictions = SPLITS * len(OBJECTIVES) * 2 * len(SCENES) * 1  # 1 validation camera
    assert info["predictions"] == n_predictions
    assert info["reused_from_traces"] + info["measured"] <= n_predictions
    assert info["rendered"] == info["measured"]  # nothing of this was cached before
    assert info["measured"] > 0  # these baselines leave some predictions to be rendered
    assert len(info["split_seeds"]) == SPLITS

    predictions = pd.read_csv(root / "evaluation" / "predictions.csv")
    assert len(predictions) == n_predictions
    assert set(predictions["source"]) <= {"trace", "measured"}
    assert set(predictions["scene"]) == set(SCENES)
    searches = pd.read_csv(root / "evaluation" / "searches.csv")
    assert len(searches) == len(SCENES) * N_CAMERAS * len(OBJECTIVES) * ITERATIONS
    # render_cost is deterministic: a prediction found in the traces has the trace's value
    cost = searches[searches["objective"] == "render_cost"] \
        .drop_duplicates(["scene", "camera", "config_key"]).set_index(["scene", "camera", "config_key"])
    reused = predictions[(predictions["source"] == "trace") & (predictions["objective"] == "render_cost")]
    for _, row in reused.iterrows():
        key = (row["scene"], row["camera"], row["config_key"])
        if key in cost.index:  # else it was measured by the other objective's search
            assert row["value"] == cost.loc[key, "value"]

    assert main(["metrics", "--evaluation", str(root / "evaluation"),
                 "--out", str(root / "metrics"), "--json"]) == 0
    pooled = json.loads(capsys.readouterr().out)
    assert {(r["objective"], r["predictor"]) for r in pooled} == \
        {(o, p) for o in OBJECTIVES for p in ("nearest", "rbf")}
    for name in METRIC_TABLES:
        assert (root / "metrics" / name).is_file()
    metrics = pd.read_csv(root / "metrics" / "predictor_metrics.csv")
    assert len(metrics) == n_predictions
    assert not metrics.duplicated(["scene", "split", "camera", "predictor", "objective"]).any()
    for column in ("speedup_over_search", "roofline_fraction", "search_overhead",
                   "predictor_overhead"):
        assert np.isfinite(metrics[column]).all(), column
    assert (metrics["search_overhead"] >= 0).all() and (metrics["predictor_overhead"] >= 0).all()
    assert set(metrics["break_even_class"]) <= {"break_even", "predictor_better", "parallel"}
    fig4 = pd.read_csv(root / "metrics" / "converged_speedups.csv")
    assert len(fig4) == len(SCENES) * N_CAMERAS * len(OBJECTIVES)
    # the search starts at the recommended configuration: never worse (§5.1); render_cost
    # is deterministic, so this holds exactly there
    assert (fig4.loc[fig4["objective"] == "render_cost", "speedup"] >= 1.0).all()

    # a second evaluation renders nothing: every prediction is in the traces or the cache
    again = _evaluate(root, root / "evaluation-again", capsys, mesh_dir)
    assert again["rendered"] == 0
    assert again["from_cache"] == info["measured"]
    first = predictions.sort_values(["objective", "split", "scene", "predictor"])
    second = pd.read_csv(root / "evaluation-again" / "predictions.csv") \
        .sort_values(["objective", "split", "scene", "predictor"])
    cost = first["objective"] == "render_cost"
    np.testing.assert_array_equal(first.loc[cost, "value"], second.loc[cost.values, "value"])


def test_a_prediction_to_render_needs_the_scenes_cameras(baselines, mesh_dir, tmp_path,
                                                         capsys):
    code = main(["evaluate", "--traces", str(baselines / "baseline"), "--splits", str(SPLITS),
                 "--seed", "3", "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache"),
                 "--scene-path", str(mesh_dir / "{scene}.obj"), "--rbf-features", "20",
                 "--epochs", "5"])
    assert code == 2
    assert "must be measured, but no camera table was given for it" in capsys.readouterr().err


def test_errors_name_the_problem(baselines, tmp_path, capsys):
    assert main(["metrics", "--evaluation", str(tmp_path / "missing"), "--out", str(tmp_path)]) == 2
    assert "missing: no such file or directory" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["metrics", "--evaluation", str(tmp_path / "empty"), "--out", str(tmp_path)]) == 2
    assert "splits.csv" in capsys.readouterr().err
    assert main(["evaluate", "--traces", str(tmp_path / "empty"), "--out", str(tmp_path)]) == 2
    assert "no trace files" in capsys.readouterr().err


def test_states_from_the_indicator_tables_under_a_chosen_normalisation(baselines, mesh_dir,
                                                                       tmp_path, capsys):
    root = baselines
    for name in SCENES:
        assert main(["indicators", "--scene", str(mesh_dir / f"{name}.obj"),
                     "--cameras", str(root / f"cameras_{name}.csv"),
                     "--out", str(tmp_path / f"indicators_{name}.csv")]) == 0
    capsys.readouterr()
    common = ["evaluate", "--traces", str(root / "baseline"), "--splits", "2", "--seed", "3",
              "--scene-path", str(mesh_dir / "{scene}.obj"),
              "--cameras-path", str(root / "cameras_{scene}.csv"),
              "--cache", str(tmp_path / "cache"), "--rbf-features", "10", "--epochs", "2"]
    pattern = str(tmp_path / "indicators_{scene}.csv")
    for reading in ("table2", None):
        option = ["--camera-normalisation", reading] if reading else []
        out = tmp_path / f"ev-{reading}"
        assert main([*common, "--indicators", pattern, *option, "--out", str(out)]) == 0
        info = json.loads((out / "evaluation.json").read_text())
        assert info["camera_normalisation"] == (reading or "scene")  # the tables' default
    capsys.readouterr()

    # a stale table is named by its file; a reading needs the tables
    stale = pd.read_csv(tmp_path / f"indicators_{SCENES[1]}.csv")
    stale.loc[2, "camera_z"] += 1.0
    stale.to_csv(tmp_path / f"indicators_{SCENES[1]}.csv", index=False)
    assert main([*common, "--indicators", pattern, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert f"indicators_{SCENES[1]}.csv" in err and "camera 2: camera_z" in err
    assert main([*common, "--indicators", str(tmp_path / "none_{scene}.csv"),
                 "--out", str(tmp_path / "x")]) == 2
    assert "none_CornellBox-Original.csv" in capsys.readouterr().err
    assert main([*common, "--camera-normalisation", "table2", "--out", str(tmp_path / "x")]) == 2
    assert "--camera-normalisation needs --indicators" in capsys.readouterr().err


def test_the_bounded_step_is_evaluated_beside_the_normalised_one(baselines, mesh_dir, tmp_path,
                                                                 capsys):
    root = baselines
    common = ["evaluate", "--traces", str(root / "baseline"), "--splits", "2", "--seed", "3",
              "--scene-path", str(mesh_dir / "{scene}.obj"),
              "--cameras-path", str(root / "cameras_{scene}.csv"),
              "--cache", str(tmp_path / "cache"), "--rbf-features", "10", "--epochs", "2"]
    out = tmp_path / "ev"
    assert main([*common, "--rbf-also-step", "bounded", "--out", str(out)]) == 0
    info = json.loads((out / "evaluation.json").read_text())
    assert info["rbf_variants"] == {"rbf_bounded": {"step": "bounded"}}
    predictions = pd.read_csv(out / "predictions.csv")
    counts = predictions["predictor"].value_counts()
    assert set(counts.index) == {"nearest", "rbf", "rbf_bounded"}
    assert counts["rbf_bounded"] == counts["rbf"] == counts["nearest"]
    assert main(["metrics", "--evaluation", str(out), "--out", str(tmp_path / "m")]) == 0
    summary = pd.read_csv(tmp_path / "m" / "summary.csv")
    assert "rbf_bounded" in set(summary["predictor"])
    capsys.readouterr()
    assert main([*common, "--rbf-also-step", "normalised", "--out", str(tmp_path / "x")]) == 2
    assert "--rbf-also-step normalised is the --step" in capsys.readouterr().err
