"""The confirmation stage (bvhtune.evaluate.confirm), drift (bvhtune.tune.drift), the metrics
from confirmed values (bvhtune.evaluate.confirmed) and the measured trades
(bvhtune.evaluate.tradeoff.confirm_repeats) on a real baseline: the Cornell box read by trimesh,
five cameras, 8-iteration searches and a 2-split evaluation, measured by the real renderer at
16 x 12 pixels.  Value assertions use ``render_cost`` (node visits + triangle tests, deterministic);
timings are only checked for structure, never for values."""

from __future__ import annotations

from collections import Counter
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED, BuildConfig
from bvhtune.evaluate.confirm import (
    MEDIAN_COLUMNS,
    NO_SPLIT,
    PLAN_COLUMNS,
    RAW_COLUMNS,
    candidates_from_evaluation,
    confirm,
    confirmed_medians,
    measurement_plan,
    normalise_candidates,
)
from bvhtune.evaluate.confirmed import (
    PREDICTOR_SUBSTITUTED,
    confirmed_converged_speedups,
    confirmed_predictor_metrics,
    converged_summary_both,
    single_view,
    summary_both,
)
from bvhtune.tune.drift import (
    DRIFT_COLUMNS,
    DriftMonitor,
    DriftSessions,
    drift_objectives,
    drift_probe,
    drift_record,
    flag_drift,
)
from bvhtune.evaluate.intervals import predictor_intervals
from bvhtune.evaluate.measure import CachedRenderMeasure, trace_settings
from bvhtune.evaluate.metrics import converged_speedups, predictor_metrics
from bvhtune.evaluate.protocol import load_traces, make_splits, run_protocol
from bvhtune.evaluate.tradeoff.confirm_repeats import (
    frame_size_agreement,
    headline_widths,
    prefix_rounds,
    repeats_trade,
)
from bvhtune.render.session import RenderSession
from bvhtune.scene import camera_path, load_scene, read_cameras, write_cameras
from bvhtune.tune.baseline import run_baseline
from bvhtune.tune.space import config_key
from bvhtune.tune.store import MeasurementSettings

SCENE = "CornellBox-Original"
N_CAMERAS = 5
ITERATIONS = 8
OBJECTIVES = ("render_cost", "render_time")
REPEATS = 3


@pytest.fixture(scope="module")
def run(tmp_path_factory, mesh_dir):
    out = tmp_path_factory.mktemp("confirm")
    path = mesh_dir / f"{SCENE}.obj"
    scene = load_scene(path)
    cameras_file = out / "cameras.csv"
    write_cameras(camera_path(scene, N_CAMERAS), cameras_file)
    run_baseline(path, cameras_file, out, objectives=OBJECTIVES, iterations=ITERATIONS, seed=0,
                 settings=MeasurementSettings(width=16, height=12), writer="test-tune")
    traces, recommended, paths = load_traces(out / "traces")
    splits = make_splits(traces.loc[:, ["scene", "camera"]].drop_duplicates(), n_splits=2,
                         train_fraction=0.6, seed=0)
    measure = CachedRenderMeasure({SCENE: path}, {SCENE: cameras_file}, trace_settings(paths),
                                  out / "cache", writer="test-evaluate")
    try:
        evaluation = run_protocol(traces, recommended, splits, objectives=list(OBJECTIVES),
                                  measure=measure, rbf_params={"n_features": 12, "n_epochs": 3})
    finally:
        measure.close()
    session = RenderSession(scene, 16, 12, max_bounces=3, seed=0)
    cameras = read_cameras(cameras_file)
    candidates = candidates_from_evaluation(evaluation.searches, evaluation.predictions)
    result = confirm(session, cameras, candidates, repeats=REPEATS, seed=7)
    return SimpleNamespace(out=out, scene=scene, traces=traces, recommended=recommended,
                           evaluation=evaluation, session=session, cameras=cameras,
                           candidates=candidates, result=result)


def _cost_rows(table):
    return table[table["objective"] == "render_cost"]


# -- the plan --------------------------------------------------------------------------------
def test_candidates_cover_every_camera_and_prediction(run):
    c = run.candidates
    ev = run.evaluation
    for label in ("recommended", "search_best"):
        part = c[c["label"] == label]
        assert len(part) == N_CAMERAS * len(OBJECTIVES) and (part["split"] == NO_SPLIT).all()
    rec = c[c["label"] == "recommended"]
    assert {config_key(BuildConfig.from_dict({n: r[n] for n in PARAMETER_NAMES}))
            for r in rec.to_dict("records")} == {config_key(RECOMMENDED)}
    predicted = c[~c["label"].isin(["recommended", "search_best"])]
    assert len(predicted) == len(ev.predictions)
    keys = normalise_candidates(predicted).merge(
        ev.predictions.rename(columns={"predictor": "label"}),
        on=["scene", "camera", "objective", "label", "split"], suffixes=("", "_p"))
    assert len(keys) == len(predicted) and (keys["config_key"] == keys["config_key_p"]).all()


def test_the_plan_is_rounds_of_seeded_permutations(run):
    plan = measurement_plan(run.candidates, repeats=4, seed=3)
    assert list(plan.columns) == list(PLAN_COLUMNS)
    units = normalise_candidates(run.candidates).drop_duplicates(["scene", "camera", "config_key"])
    n = len(units)
    assert len(plan) == 4 * n and plan["order"].tolist() == list(range(4 * n))
    unit_set = set(zip(units["camera"], units["config_key"]))
    for r, g in plan.groupby("round"):
        assert set(zip(g["camera"], g["config_key"])) == unit_set and len(g) == n
    # a multiset permutation of repeats x units, reproducible, and the seed matters
    assert Counter(zip(plan["camera"], plan["config_key"])) == Counter({u: 4 for u in unit_set})
    pd.testing.assert_frame_equal(plan, measurement_plan(run.candidates, repeats=4, seed=3))
    other = measurement_plan(run.candidates, repeats=4, seed=4)
    assert not (other["config_key"].to_numpy() == plan["config_key"].to_numpy()).all()
    # rounds are not all in the same order (interleaving, not R copies of one order)
    firsts = [tuple(g["config_key"]) for _, g in plan.groupby("round")]
    assert len(set(firsts)) > 1
    # the candidates' row order does not change the plan
    shuffled = run.candidates.sample(frac=1.0, random_state=1)
    pd.testing.assert_frame_equal(plan, measurement_plan(shuffled, repeats=4, seed=3))


def test_zero_repeats_turns_the_stage_off(run):
    off = confirm(None, run.cameras, run.candidates, repeats=0)
    assert off.raw.empty and off.medians.empty and off.plan.empty
    assert list(off.medians.columns) == list(MEDIAN_COLUMNS)
    assert measurement_plan(run.candidates, repeats=0).empty
    with pytest.raises(ValueError, match="confirm.repeats"):
        measurement_plan(run.candidates, repeats=-1)


# -- the measurement -------------------------------------------------------------------------
def test_raw_repeats_follow_the_plan_and_duplicates_are_measured_once(run):
    plan, raw, med = run.result.plan, run.result.raw, run.result.medians
    assert list(raw.columns) == list(RAW_COLUMNS)
    assert raw["order"].tolist() == plan["order"].tolist()      # measured in the plan's order
    assert raw["feasible"].all() and (raw["build_s"] > 0).all() and (raw["render_s"] > 0).all()
    per_unit = raw.groupby(["camera", "config_key"]).size()
    assert (per_unit == REPEATS).all()
    # every unit once, though many candidates share one (the recommended start is each
    # camera's configuration under both objectives; predictions repeat across splits)
    assert len(per_unit) < len(run.candidates)
    shared = med.groupby(["camera", "config_key"])["label"].size()
    assert (med.set_index(["camera", "config_key"])["shared_by"].groupby(level=[0, 1]).first()
            == shared).all()
    # candidates that share a unit report the same repeats' medians (timings included)
    for _, g in med[med["objective"] == "render_time"].groupby(["camera", "config_key"]):
        assert g["confirmed_value"].nunique() == 1 and g["render_s"].nunique() == 1


def test_confirmed_render_cost_is_the_trace_value_exactly(run):
    med = _cost_rows(run.result.medians)
    assert len(med) == len(_cost_rows(normalise_candidates(run.candidates)))
    assert (med["confirmed_mad"] == 0).all() and (med["confirmed_iqr"] == 0).all()
    assert (med["repeats"] == REPEATS).all()
    traces = run.traces[run.traces["objective"] == "render_cost"]
    best = traces[traces["feasible"]].sort_values(["value", "iteration"]).groupby("camera").head(1)
    by_camera = med[med["label"] == "search_best"].set_index("camera")["confirmed_value"]
    assert by_camera.to_dict() == best.set_index("camera")["value"].to_dict()
    rec = run.recommended[run.recommended["objective"] == "render_cost"].set_index("camera")
    mine = med[med["label"] == "recommended"].set_index("camera")["confirmed_value"]
    assert mine.to_dict() == rec["value"].to_dict()
    preds = run.evaluation.predictions
    preds = preds[preds["objective"] == "render_cost"]
    merged = med.merge(preds.rename(columns={"predictor": "label"}),
                       on=["camera", "label", "split"])
    assert len(merged) == len(preds) and (merged["confirmed_value"] == merged["value"]).all()


def test_a_configuration_embree_cannot_build_is_tried_once(run):
    bad = BuildConfig(maxDepth=2, maxLeafSize=1)
    cand = pd.DataFrame([{"scene": SCENE, "camera": 0, "objective": "render_time",
                          "label": "odd", "split": 0, **bad.to_dict()},
                         {"scene": SCENE, "camera": 0, "objective": "render_time",
                          "label": "recommended", "split": NO_SPLIT, **RECOMMENDED.to_dict()}])
    result = confirm(run.session, run.cameras, cand, repeats=2, seed=0)
    odd = result.raw[result.raw["feasible"] == False]  # noqa: E712
    assert len(odd) == 1 and odd["error"].iloc[0]
    row = result.medians.set_index("label").loc["odd"]
    assert not row["feasible"] and np.isnan(row["confirmed_value"]) and row["repeats"] == 0
    assert result.medians.set_index("label").loc["recommended", "repeats"] == 2


def test_confirmation_input_errors(run):
    with pytest.raises(ValueError, match="lacks"):
        measurement_plan(run.candidates.drop(columns="label"))
    twice = pd.concat([run.candidates.iloc[:1]] * 2)
    with pytest.raises(ValueError, match="twice"):
        measurement_plan(twice)
    other = run.candidates.assign(scene="sponza")
    with pytest.raises(ValueError, match="render session renders"):
        confirm(run.session, run.cameras, other, repeats=1)
    with pytest.raises(ValueError, match="was not measured"):
        confirmed_medians(run.candidates, run.result.raw.iloc[:0])


# -- drift -----------------------------------------------------------------------------------
def test_drift_of_render_cost_is_exactly_one_and_never_flagged(run):
    with DriftMonitor(run.session, run.cameras[0], job="tune_box_0", scene=SCENE,
                      camera_index=0, objectives=("render_cost", "render_time"),
                      repeats=2) as monitor:
        run.session.measure(RECOMMENDED, run.cameras[1])
    table = monitor.table
    assert list(table["objective"]) == ["render_cost", "render_time"]
    cost = table.set_index("objective").loc["render_cost"]
    assert cost["ratio"] == 1.0 and cost["start_value"] == cost["end_value"]
    assert cost["elapsed_s"] > 0
    assert table.set_index("objective").loc["render_time", "ratio"] > 0
    flagged = flag_drift(table, run.result.medians)
    assert (flagged["spread_source"] == "camera").all()
    assert not flagged.set_index("objective").loc["render_cost", "exceeds_spread"]


def test_drift_flags_against_the_confirmed_spread(run):
    start = drift_probe(run.session, run.cameras[0], repeats=1)
    end = dict(start, render_repeats=[2.0 * start["render_repeats"][0]])
    table = drift_record(start, end, job="j", scene=SCENE, camera=0, objectives=["render_time"])
    assert table["ratio"].iloc[0] == pytest.approx(2.0)
    med = run.result.medians.copy()
    rec = (med["label"] == "recommended") & (med["objective"] == "render_time")
    med.loc[rec, "confirmed_iqr"] = 0.01 * med.loc[rec, "confirmed_value"]
    assert flag_drift(table, med)["exceeds_spread"].iloc[0]
    med.loc[rec, "confirmed_iqr"] = 1.5 * med.loc[rec, "confirmed_value"]
    assert not flag_drift(table, med)["exceeds_spread"].iloc[0]
    # another camera of the scene: the scene's median spread
    assert flag_drift(table.assign(camera=99), med)["spread_source"].iloc[0] == "scene"
    assert flag_drift(table.assign(scene="x"), med)["spread_source"].iloc[0] == "none"
    with pytest.raises(RuntimeError, match="not deterministic"):
        drift_record(start, dict(end, node_visits=end["node_visits"] + 1), job="j", scene=SCENE,
                     camera=0)
    with pytest.raises(ValueError, match="spread"):
        flag_drift(table, med, spread="sd")


def test_drift_sessions_probe_the_first_session_made(run, tmp_path):
    made = []

    def make(scene, settings):
        made.append(scene.name)
        return run.session

    sessions = DriftSessions(job="reduced_box", cameras=lambda name: run.cameras,
                             camera_index=lambda name: 2, repeats=1, make=make,
                             objectives=("render_cost", "render_time"))
    assert sessions.finish().empty and list(sessions.finish().columns) == list(DRIFT_COLUMNS)
    settings = MeasurementSettings(width=16, height=12)
    # one session per scene name, the probe started by the first one
    assert sessions(run.scene, settings) is run.session
    assert sessions(run.scene, settings) is run.session and made == [SCENE]
    table = sessions.write(tmp_path / "drift.csv")
    assert list(table["objective"]) == ["render_time"]  # render_cost's drift is 1 by definition
    assert table["camera"].tolist() == [2] and table["job"].tolist() == ["reduced_box"]
    assert sessions.finish() is table  # the end probe is taken once
    assert pd.read_csv(tmp_path / "drift.csv")["ratio"].iloc[0] == table["ratio"].iloc[0]
    assert drift_objectives(["render_cost"]) == ("render_cost",)  # the deterministic twin
    assert drift_objectives(["total_time", "render_cost", "total_time"]) == ("total_time",)


# -- metrics from confirmed values -------------------------------------------------------------
def test_confirmed_metrics_of_render_cost_equal_the_single_metrics(run):
    ev = run.evaluation
    conf = confirmed_predictor_metrics(ev.predictions, ev.searches, ev.recommended,
                                       run.result.medians)
    single = predictor_metrics(ev.predictions, ev.searches, ev.recommended)
    assert list(conf.columns[:len(single.columns)]) == list(single.columns)
    pd.testing.assert_frame_equal(single_view(conf), single)
    cost = conf["objective"] == "render_cost"
    for column in PREDICTOR_SUBSTITUTED:
        a, b = conf.loc[cost, column], conf.loc[cost, f"{column}_single"]
        assert a.equals(b) or np.allclose(a.astype(float), b.astype(float), equal_nan=True,
                                          rtol=0, atol=0), column
    # render_time: the confirmed values are the medians of the confirmation's repeats
    timed = conf[~cost]
    best = run.result.medians[(run.result.medians["label"] == "search_best")
                              & (run.result.medians["objective"] == "render_time")]
    merged = timed.merge(best, on=["scene", "camera"])
    assert (merged["roofline_value"] == merged["confirmed_value"]).all()
    # the search's frames at the confirmation's speed: T times confirmed t_rec / single t_rec
    scale = (timed["recommended_value"] / timed["recommended_value_single"]).to_numpy()
    assert np.array_equal(timed["search_scale"].to_numpy(), scale)
    assert np.allclose(timed["search_time"], single.loc[~cost, "search_time"].to_numpy() * scale,
                       rtol=1e-15, atol=0)
    assert np.allclose(timed["speedup_over_search"], timed["search_time"]
                       / (timed["n_iterations"] * timed["predicted_value"]), rtol=1e-15, atol=0)
    assert (conf.loc[cost, "search_scale"] == 1.0).all()
    both = summary_both(conf)
    assert {"geomean_roofline_fraction", "geomean_roofline_fraction_single"} <= set(both.columns)
    cost_rows = both[both["objective"] == "render_cost"]
    assert np.allclose(cost_rows["geomean_roofline_fraction"],
                       cost_rows["geomean_roofline_fraction_single"], rtol=0, atol=0)
    # intervals of either column set
    iv = predictor_intervals(conf, n_resamples=50)
    iv_single = predictor_intervals(conf, n_resamples=50, suffix="_single")
    c = iv["objective"] == "render_cost"
    pd.testing.assert_frame_equal(iv[c], iv_single[c])


def test_confirmed_fig4_of_render_cost_equals_the_single_fig4(run):
    ev = run.evaluation
    conf = confirmed_converged_speedups(ev.searches, ev.recommended, run.result.medians)
    single = converged_speedups(ev.searches, ev.recommended)
    pd.testing.assert_frame_equal(single_view(conf), single)
    cost = conf[conf["objective"] == "render_cost"]
    assert (cost["speedup"] == cost["speedup_single"]).all()
    both = converged_summary_both(conf)
    assert {"median_speedup", "median_speedup_single"} <= set(both.columns)


def test_a_missing_or_stale_confirmation_is_an_error(run):
    ev = run.evaluation
    med = run.result.medians
    drop = med[~((med["label"] == "search_best") & (med["camera"] == 2))]
    with pytest.raises(ValueError, match="camera 2.*search_best is not in the confirmation"):
        confirmed_converged_speedups(ev.searches, ev.recommended, drop)
    stale = med.copy()
    stale.loc[stale["label"] == "nearest", "config_key"] = "0" * 16
    with pytest.raises(ValueError, match="nearest, split .* stale confirmation"):
        confirmed_predictor_metrics(ev.predictions, ev.searches, ev.recommended, stale)


# -- the measured trades ---------------------------------------------------------------------
def test_repeats_trade_costs_grow_and_render_cost_has_no_width(run):
    raw = run.result.raw
    trade = repeats_trade(raw, ["render_cost", "render_time"], repeats=[1, 2, 3], n_resamples=200)
    for objective, g in trade.groupby("objective"):
        assert g["repeats"].tolist() == [1, 2, 3]
        assert (np.diff(g["cost_s"]) > 0).all() and g["relative_cost"].iloc[0] == 1.0
        assert g["measurements"].tolist() == [len(raw) // 3 * r for r in (1, 2, 3)]
    assert (trade.loc[trade["objective"] == "render_cost", "median_relative_width"] == 0).all()
    assert (trade.loc[trade["objective"] == "render_time", "median_relative_width"] >= 0).all()
    with pytest.raises(ValueError, match="9 repeats asked for; the confirmation measured 3"):
        repeats_trade(raw, ["render_time"])
    assert len(prefix_rounds(raw, 1)) == len(raw) // 3


def test_repeats_trade_width_shrinks_with_every_repeat_count():
    # nine distinct repeats per configuration: the percentiles of the medians of 1 and of 3
    # draws are both the smallest and largest repeat, so only a standard error tells R = 3
    # from R = 1 (confirm_repeats' docstring)
    rng = np.random.default_rng(5)
    rows = []
    for unit in range(4):
        render = rng.lognormal(np.log(0.004), 0.3, size=9)
        for round_ in range(9):
            rows.append({"scene": "car", "camera": unit, "config_key": f"{unit:016x}",
                         "round": round_, "order": round_, "feasible": True, "build_s": 0.01,
                         "render_s": float(render[round_]), "node_visits": 100,
                         "triangle_tests": 50, "rays": 10, "error": ""})
    raw = pd.DataFrame(rows)
    trade = repeats_trade(raw, ["render_time", "render_cost"], n_resamples=2000)
    widths = trade[trade["objective"] == "render_time"].set_index("repeats")
    width = widths["median_relative_width"]
    assert list(width.index) == [1, 3, 5, 9]
    assert (np.diff(width.to_numpy()) < 0).all() and (width > 0).all()
    # the median of nine repeats: about 1.25 / sqrt(9) of one repeat's spread; far below R = 1
    assert width[9] < 0.6 * width[1]
    assert (trade.loc[trade["objective"] == "render_cost", "median_relative_width"] == 0).all()
    with pytest.raises(ValueError, match="confidence"):
        repeats_trade(raw, ["render_time"], confidence=1.0)


def test_headline_widths_of_render_cost_do_not_change_with_repeats(run):
    ev = run.evaluation

    def headline(medians):
        conf = confirmed_predictor_metrics(ev.predictions, ev.searches, ev.recommended, medians)
        return predictor_intervals(conf[conf["objective"] == "render_cost"], n_resamples=100)

    widths = headline_widths(run.result.raw, run.candidates, headline, repeats=[1, 3])
    one, three = (widths[widths["repeats"] == r].reset_index(drop=True) for r in (1, 3))
    assert len(one) == len(three) > 0
    assert np.array_equal(one["width"].to_numpy(), three["width"].to_numpy(), equal_nan=True)


def test_frame_size_agreement_ranks_render_cost(run):
    same = RenderSession(run.scene, 16, 12, max_bounces=3, seed=0)
    larger = RenderSession(run.scene, 24, 18, max_bounces=3, seed=0)
    raw, med, agreement = frame_size_agreement(
        run.traces, [run.session, larger], run.cameras, [0, 3], objectives=["render_cost"],
        top_k=4, repeats=1)
    assert set(agreement["camera"]) == {0, 3} and (agreement["size_a"] == "16x12").all()
    assert (agreement["size_b"] == "24x18").all()
    assert agreement["kendall_tau"].between(-1, 1).all()
    # at the baseline's own size the confirmed ranking is the search's (render_cost)
    assert (agreement["tau_a_vs_search"] == 1.0).all()
    _, _, twin = frame_size_agreement(run.traces, [run.session, same], run.cameras, [0],
                                      objectives=["render_cost"], top_k=4, repeats=1)
    assert (twin["kendall_tau"] == 1.0).all() and twin["same_best"].all()
    with pytest.raises(ValueError, match="two frame sizes"):
        frame_size_agreement(run.traces, [run.session], run.cameras, [0],
                             objectives=["render_cost"])


def test_two_confirmations_of_render_cost_agree_on_every_deterministic_column(run):
    cost = run.candidates[run.candidates["objective"] == "render_cost"]
    a = confirm(run.session, run.cameras, cost, repeats=2, seed=5, warmup=0)
    b = confirm(run.session, run.cameras, cost, repeats=2, seed=5)
    pd.testing.assert_frame_equal(a.plan, b.plan)
    timing = ["build_s", "render_s"]
    pd.testing.assert_frame_equal(a.raw.drop(columns=timing), b.raw.drop(columns=timing))
    pd.testing.assert_frame_equal(a.medians.drop(columns=timing), b.medians.drop(columns=timing))
    with pytest.raises(ValueError, match="warmup"):
        confirm(run.session, run.cameras, cost, repeats=1, warmup=-1)
