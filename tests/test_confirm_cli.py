"""The confirmation stage's commands end to end on real baselines (issue 15).

Real Embree builds and real frames of the two Cornell boxes of scenes/meshes: `bvhtune
tune --drift`, `evaluate`, `confirm candidates|run|gather|drift|trade`, `metrics --confirmed`
and the summary's sections.  The objective is the deterministic render_cost, so what the
confirmation must give is known exactly: the trace's counts, no spread, a drift of 1, and
confirmed metrics equal to the single-measurement ones.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from bvhtune.cli.main import main
from bvhtune.plots.intervals import confirmation_section, drift_section, interval_section
from bvhtune.scene import camera_path, load_scene, write_cameras

SCENES = ("CornellBox-Original", "CornellBox-Sphere")
N_CAMERAS, ITERATIONS, SPLITS, REPEATS = 5, 6, 2, 2
MEASUREMENT = ["--width", "16", "--height", "16", "--max-bounces", "1", "--threads", "1"]


@pytest.fixture(scope="module")
def run(tmp_path_factory, mesh_dir):
    root = tmp_path_factory.mktemp("confirm")
    for name in SCENES:
        cameras = root / f"cameras_{name}.csv"
        write_cameras(camera_path(load_scene(mesh_dir / f"{name}.obj"), n=N_CAMERAS), cameras)
        assert main(["tune", "--scene", str(mesh_dir / f"{name}.obj"), "--cameras", str(cameras),
                     "--objective", "render_cost", "--iterations", str(ITERATIONS),
                     "--out", str(root / "baseline"), *MEASUREMENT, "--writer", f"tune-{name}",
                     "--drift", str(root / "drift" / f"tune_{name}.csv"),
                     "--drift-repeats", "2"]) == 0
    assert main(["evaluate", "--traces", str(root / "baseline"), "--splits", str(SPLITS),
                 "--seed", "1", "--out", str(root / "evaluation"),
                 "--scene-path", str(mesh_dir / "{scene}.obj"),
                 "--cameras-path", str(root / "cameras_{scene}.csv"),
                 "--rbf-features", "10", "--epochs", "3"]) == 0
    ev = root / "evaluation"
    assert main(["confirm", "candidates", "--searches", str(ev / "searches.csv"),
                 "--predictions", str(ev / "predictions.csv"),
                 "--out", str(root / "confirm" / "candidates.csv")]) == 0
    traces = sorted(str(p) for p in (root / "baseline" / "traces").rglob("*.json"))
    for name in SCENES:
        assert main(["confirm", "run", "--scene", str(mesh_dir / f"{name}.obj"),
                     "--cameras", str(root / f"cameras_{name}.csv"),
                     "--candidates", str(root / "confirm" / "candidates.csv"),
                     "--traces", *traces, "--repeats", str(REPEATS), "--drift-repeats", "1",
                     "--drift", str(root / "drift" / f"confirm_{name}.csv"),
                     "--out", str(root / "confirm" / name)]) == 0
    assert main(["confirm", "gather",
                 "--medians", *(str(root / "confirm" / n / "medians.csv") for n in SCENES),
                 "--raw", *(str(root / "confirm" / n / "raw.csv") for n in SCENES),
                 "--out-medians", str(root / "confirm" / "medians.csv"),
                 "--out-raw", str(root / "confirm" / "raw.csv")]) == 0
    assert main(["confirm", "drift", "--medians", str(root / "confirm" / "medians.csv"),
                 "--drift", *(str(p) for p in sorted((root / "drift").glob("*.csv"))),
                 "--out", str(root / "confirm" / "drift.csv")]) == 0
    for out, extra in (("metrics", []),
                       ("confirmed", ["--confirmed", str(root / "confirm" / "medians.csv")])):
        assert main(["metrics", "--evaluation", str(ev), "--n-resamples", "50",
                     "--out", str(root / out), *extra]) == 0
    return root


def test_every_candidate_is_confirmed_exactly(run):
    candidates = pd.read_csv(run / "confirm" / "candidates.csv")
    medians = pd.read_csv(run / "confirm" / "medians.csv")
    assert len(medians) == len(candidates)
    assert set(candidates["label"]) >= {"recommended", "search_best", "nearest", "rbf"}
    ok = medians[medians["feasible"]]
    assert (ok["repeats"] == REPEATS).all()
    assert (ok["confirmed_iqr"] == 0).all()
    assert (ok["confirmed_value"] == ok["node_visits"] + ok["triangle_tests"]).all()
    # the search's best, confirmed, is the trace's best value (the renderer is deterministic)
    searches = pd.read_csv(run / "evaluation" / "searches.csv")
    best = searches[searches["feasible"]].groupby(["scene", "camera"])["value"].min()
    sb = ok[ok["label"] == "search_best"].set_index(["scene", "camera"])["confirmed_value"]
    assert (sb.sort_index() == best.loc[sb.index].sort_index()).all()
    # identical configurations are measured once: fewer units than candidates
    raw = pd.read_csv(run / "confirm" / "raw.csv")
    units = raw.drop_duplicates(["scene", "camera", "config_key"])
    assert len(units) < len(candidates)
    # each job's record counts those units, whose repeats are its measurements
    for name in SCENES:
        meta = json.loads((run / "confirm" / name / "confirm.json").read_text())
        mine = raw[raw["scene"] == name]
        assert meta["units"] == len(units[units["scene"] == name])
        assert meta["measurements"] == len(mine)


def test_drift_of_render_cost_is_one(run):
    drift = pd.read_csv(run / "confirm" / "drift.csv")
    assert set(drift["job"]) == {*(f"tune-{n}" for n in SCENES),
                                 *(f"confirm_{n}" for n in SCENES)}
    assert (drift["ratio"] == 1.0).all() and not drift["exceeds_spread"].any()
    assert (drift["spread_source"] == "camera").all()


def test_confirmed_metrics_keep_the_single_ones(run):
    single = pd.read_csv(run / "metrics" / "predictor_metrics.csv")
    confirmed = pd.read_csv(run / "confirmed" / "predictor_metrics.csv")
    key = ["objective", "predictor", "scene", "split", "camera"]
    single, confirmed = single.sort_values(key), confirmed.sort_values(key)
    for column in ("roofline_fraction", "speedup_over_search", "break_even"):
        pd.testing.assert_series_equal(confirmed[column].reset_index(drop=True),
                                       confirmed[f"{column}_single"].reset_index(drop=True),
                                       check_names=False)
        pd.testing.assert_series_equal(confirmed[column].reset_index(drop=True),
                                       single[column].reset_index(drop=True),
                                       check_names=False)
    intervals = pd.read_csv(run / "confirmed" / "intervals.csv")
    assert set(intervals["values"]) == {"confirmed", "single"}
    assert set(pd.read_csv(run / "metrics" / "intervals.csv")["values"]) == {"single"}
    a = intervals[intervals["values"] == "confirmed"].reset_index(drop=True)
    b = intervals[intervals["values"] == "single"].reset_index(drop=True)
    pd.testing.assert_frame_equal(a.drop(columns="values"), b.drop(columns="values"))
    assert (intervals["low"].fillna(0) <= intervals["estimate"].fillna(0)).all()


def test_summary_sections(run):
    drift = pd.read_csv(run / "confirm" / "drift.csv")
    text = "\n".join(drift_section(drift))
    assert "| confirm_CornellBox-Sphere | render_cost |" in text
    assert "0 of 4 rows are flagged" in text
    assert "ended faster" not in text  # render_cost: ratio 1 by construction, no direction
    flagged = drift.assign(ratio=1.5, exceeds_spread=True)
    assert "**yes**" in "\n".join(drift_section(flagged))
    timed = drift.assign(objective="render_time", ratio=np.resize([0.5, 2.0, 0.8], len(drift)))
    line = [x for x in drift_section(timed) if x.startswith("- render_time")]
    faster = int((timed["ratio"] < 1).sum())
    geo = float(np.exp(np.log(timed["ratio"]).mean()))
    assert line == [f"- render_time: {faster} of {len(timed)} jobs ended faster than they "
                    f"started; geometric mean of end / start {geo:.3f}."]
    assert "No timing job" in drift_section(None)[2]
    # without the confirmation: the tune jobs' own tables, with nothing to flag against
    own = pd.read_csv(run / "drift" / f"tune_{SCENES[0]}.csv")
    text = "\n".join(drift_section(own))
    assert "no spread to compare with" in text and "| - |" in text

    meta = [json.loads((run / "confirm" / n / "confirm.json").read_text()) for n in SCENES]
    lines = "\n".join(confirmation_section(meta))
    assert f"R = {REPEATS}" in lines
    # render_cost has no paper number: the interval section lists none
    intervals = pd.read_csv(run / "confirmed" / "intervals.csv")
    converged = pd.read_csv(run / "confirmed" / "converged_intervals.csv")
    assert interval_section(intervals, converged) == []


def test_trade_reads_rounds_back(run, mesh_dir):
    name = SCENES[0]
    traces = sorted(str(p) for p in (run / "baseline" / "traces" / name).rglob("*.json"))
    assert main(["confirm", "trade", "--scene", str(mesh_dir / f"{name}.obj"),
                 "--cameras", str(run / f"cameras_{name}.csv"), "--traces", *traces,
                 "--candidates", str(run / "confirm" / "candidates.csv"),
                 "--camera-count", "1", "--repeats", "1", "3", "--n-resamples", "20",
                 "--out", str(run / "trade.csv"), "--raw", str(run / "trade_raw.csv"),
                 "--drift", str(run / "trade_drift.csv"), "--drift-repeats", "1"]) == 0
    drift = pd.read_csv(run / "trade_drift.csv")  # issue 15: render_cost only, exactly 1
    assert set(drift["job"]) == {"confirm_trade"} and (drift["ratio"] == 1.0).all()
    trade = pd.read_csv(run / "trade.csv")
    assert list(trade["repeats"]) == [1, 3]
    assert (trade["median_relative_width"] == 0).all()  # render_cost: every repeat equal
    assert trade["measurements"].iloc[1] == 3 * trade["measurements"].iloc[0]


def test_overlap_of_two_runs(run, tmp_path, capsys):
    first = run / "confirmed" / "intervals.csv"
    assert main(["confirm", "overlap", str(first), str(first)]) == 0
    assert "pooled headline intervals overlap" in capsys.readouterr().out
    shifted = pd.read_csv(first)
    finite = shifted["high"].notna() & shifted["low"].notna() & (shifted["scene"] == "all")
    width = (shifted["high"] - shifted["low"]).abs() + 1.0
    shifted.loc[finite, ["estimate", "low", "high"]] = \
        shifted.loc[finite, ["estimate", "low", "high"]].add(2 * width[finite], axis=0)
    shifted.to_csv(tmp_path / "shifted.csv", index=False)
    assert main(["confirm", "overlap", str(first), str(tmp_path / "shifted.csv"),
                 "--values", "confirmed", "--out", str(tmp_path / "overlap.csv")]) == 1
    table = pd.read_csv(tmp_path / "overlap.csv")
    assert (~table["overlap"]).sum() == finite[shifted["values"] == "confirmed"].sum()
