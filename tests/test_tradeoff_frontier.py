"""Study 1, the tuning frontier (bvhtune.evaluate.tradeoff.frontier), on small synthetic
evaluation tables whose cumulative times, overheads and roofline fractions are computed by
hand (the definitions are in bvhtune.evaluate.tradeoff.common)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from bvhtune.evaluate.tradeoff.common import cumulative_search_time, iteration_caps, search_frames
from bvhtune.evaluate.tradeoff.frontier import FRONTIER_COLUMNS, frontier_rows, summarise_frontier
from bvhtune.plots.tradeoffs import draw_frontier
from bvhtune.plots.style import save_figure


def _measurement(render_s, feasible=True):
    return {"feasible": feasible, "build_s": 0.5 if feasible else np.nan,
            "render_s": render_s if feasible else np.nan, "node_visits": 1,
            "triangle_tests": 1, "rays": 1}


@pytest.fixture
def tables():
    """Camera 0: frames 10, 8, (infeasible), 6 with t_rec = 10, so T = 34 and t_roof = 6.
    Camera 1: four frames of 5 (t_rec = 5).  Split 0 validates camera 0, split 1 camera 1."""
    searches = []
    for camera, values in ((0, [10.0, 8.0, None, 6.0]), (1, [5.0, 5.0, 5.0, 5.0])):
        for i, v in enumerate(values):
            searches.append({"scene": "a", "camera": camera, "objective": "render_time",
                             "iteration": i, **_measurement(v, v is not None),
                             "value": np.nan if v is None else v})
    recommended = pd.DataFrame([{"scene": "a", "camera": 0, **_measurement(10.0)},
                                {"scene": "a", "camera": 1, **_measurement(5.0)}])
    predictions = pd.DataFrame([
        {"scene": "a", "split": 0, "camera": 0, "objective": "render_time",
         "predictor": "nearest", "feasible": True, "value": 7.0},
        {"scene": "a", "split": 0, "camera": 0, "objective": "render_time",
         "predictor": "rbf", "feasible": False, "value": np.nan},
        {"scene": "a", "split": 1, "camera": 1, "objective": "render_time",
         "predictor": "nearest", "feasible": True, "value": 4.0},
        {"scene": "a", "split": 1, "camera": 1, "objective": "render_time",
         "predictor": "rbf", "feasible": True, "value": 5.0},
    ])
    return pd.DataFrame(searches), recommended, predictions


def _row(table, **where):
    mask = np.ones(len(table), dtype=bool)
    for key, value in where.items():
        mask &= (table[key] == value).fillna(False).to_numpy(dtype=bool)
    rows = table[mask]
    assert len(rows) == 1, (where, len(rows))
    return rows.iloc[0]


def test_iteration_caps_adapt_to_the_configured_search_length():
    assert iteration_caps((10, 20, 40, 80), 80) == [10, 20, 40, 80]
    assert iteration_caps((10, 20, 40, 80), 25) == [10, 20, 25]
    assert iteration_caps((10, 20, 40, 80), 5) == [5]
    assert iteration_caps((40, 10, 10), 100) == [10, 40, 100]
    with pytest.raises(ValueError, match="iteration caps"):
        iteration_caps((0, 10), 20)
    with pytest.raises(ValueError, match="iteration caps"):
        iteration_caps((), 20)


def test_search_stopped_after_k_iterations_by_hand():
    times = [10.0, 8.0, 10.0, 6.0]          # the infeasible third frame costs t_rec = 10
    values = [10.0, 8.0, np.nan, 6.0]
    assert cumulative_search_time(times, values, 1, 4, 10.0) == (40.0, 10.0)
    assert cumulative_search_time(times, values, 2, 4, 10.0) == (34.0, 8.0)
    assert cumulative_search_time(times, values, 3, 4, 10.0) == (36.0, 8.0)
    assert cumulative_search_time(times, values, 4, 4, 10.0) == (34.0, 6.0)  # C_N = T
    # nothing feasible yet: the recommended configuration is kept
    assert cumulative_search_time([10.0, 10.0], [np.nan, np.nan], 1, 5, 10.0) == (50.0, 10.0)
    with pytest.raises(ValueError, match="cannot be stopped after 5"):
        cumulative_search_time(times, values, 5, 4, 10.0)


def test_search_frames_charge_the_recommended_time_for_infeasible_iterations(tables):
    searches, recommended, _ = tables
    frames = search_frames(searches, recommended).set_index("camera")
    np.testing.assert_array_equal(frames.loc[0, "frame_times"], [10.0, 8.0, 10.0, 6.0])
    assert frames.loc[0, "search_time"] == 34.0 and frames.loc[0, "roofline_value"] == 6.0
    assert frames.loc[1, "search_time"] == 20.0 and frames.loc[1, "roofline_value"] == 5.0
    with pytest.raises(ValueError, match="fallback"):
        search_frames(searches, recommended[recommended["camera"] == 1])


def test_every_strategy_by_hand(tables):
    searches, recommended, predictions = tables
    f = frontier_rows(searches, recommended, predictions, caps=(2, 3, 10),
                      epsilons=(0.0, 0.25, 1.0))
    assert list(f.columns) == list(FRONTIER_COLUMNS)
    cam0 = f[f["camera"] == 0]
    # N = 4, N t_roof = 24 on camera 0
    r = _row(cam0, strategy="recommended")
    assert r["cumulative_time"] == 40.0 and r["roofline_fraction"] == pytest.approx(0.6)
    assert r["overhead"] == pytest.approx(40 / 24 - 1) and r["overhead_s"] == pytest.approx(16.0)
    assert r["split"] == 0  # split-independent strategies sit on the validation rows
    for k, c, b in ((2, 34.0, 8.0), (3, 36.0, 8.0), (4, 34.0, 6.0)):
        r = _row(cam0, strategy="search", iterations=k)
        assert r["cumulative_time"] == c and r["reached_value"] == b
        assert r["overhead"] == pytest.approx(c / 24 - 1)
        assert r["roofline_fraction"] == pytest.approx(6.0 / b)
    assert set(f.loc[f["strategy"] == "search", "iterations"]) == {2, 3, 4}  # 10 > N dropped
    r = _row(cam0, strategy="prediction", predictor="nearest")
    assert r["cumulative_time"] == 28.0 and r["roofline_fraction"] == pytest.approx(6 / 7)
    r = _row(cam0, strategy="prediction", predictor="rbf")  # infeasible: valued t_rec
    assert r["cumulative_time"] == 40.0 and r["roofline_fraction"] == pytest.approx(0.6)
    r = _row(cam0, strategy="hybrid_extrapolated", predictor="nearest", epsilon=0.25)
    assert r["cumulative_time"] == pytest.approx(0.25 * 34 + 0.75 * 28)
    assert r["roofline_fraction"] == pytest.approx(6 / (0.25 * 6 + 0.75 * 7))
    # the extrapolation's ends are the two modes
    assert _row(cam0, strategy="hybrid_extrapolated", predictor="nearest", epsilon=0.0)[
        "cumulative_time"] == 28.0
    assert _row(cam0, strategy="hybrid_extrapolated", predictor="nearest", epsilon=1.0)[
        "cumulative_time"] == 34.0
    # a prediction that beats the roofline has a negative overhead and a fraction above 1
    r = _row(f[f["camera"] == 1], strategy="prediction", predictor="nearest")
    assert r["overhead"] == pytest.approx(16 / 20 - 1) and r["roofline_fraction"] == 1.25


def test_real_hybrid_run_joins_on_the_validation_rows(tables):
    searches, recommended, predictions = tables
    run = pd.DataFrame([{"objective": "render_time", "scene": "a", "camera": c,
                         "start": "warm", "predictor": "nearest", "epsilon": 0.5, "run": 0,
                         "n_frames": 4, "hybrid_time": t, "kept_value": v}
                        for c, t, v in ((0, 30.0, 6.5), (1, 20.0, 5.0))])
    f = frontier_rows(searches, recommended, predictions, run, caps=(2,), epsilons=(0.5,))
    r = _row(f, strategy="hybrid_run", camera=0)
    assert r["split"] == 0 and r["start"] == "warm" and r["run"] == 0
    assert r["overhead"] == pytest.approx(30 / 24 - 1)
    assert r["roofline_fraction"] == pytest.approx(6 / 6.5)
    bad = run.assign(n_frames=5)
    with pytest.raises(ValueError, match="same traces"):
        frontier_rows(searches, recommended, predictions, bad)
    with pytest.raises(ValueError, match="hybrid_time"):
        frontier_rows(searches, recommended, predictions, run.drop(columns="hybrid_time"))


def test_summary_takes_geometric_means_per_scene_and_pooled(tables, tmp_path):
    searches, recommended, predictions = tables
    f = frontier_rows(searches, recommended, predictions, caps=(2,), epsilons=(0.5,))
    s = summarise_frontier(f)
    rec = s[(s["strategy"] == "recommended")]
    assert set(rec["scene"]) == {"a", "all"}
    pooled = _row(s, strategy="recommended", scene="all")
    # camera 0: fraction 0.6, 1 + overhead = 40/24; camera 1: both 1
    assert pooled["n"] == 2 and pooled["cameras"] == 2
    assert pooled["geomean_roofline_fraction"] == pytest.approx(math.sqrt(0.6))
    assert pooled["geomean_overhead"] == pytest.approx(math.sqrt(40 / 24) - 1)
    nearest = _row(s, strategy="prediction", predictor="nearest", scene="all")
    assert nearest["geomean_roofline_fraction"] == pytest.approx(math.sqrt(6 / 7 * 1.25))
    # and the figure draws from the summary alone
    paths = save_figure(draw_frontier(s), [tmp_path / "f.png", tmp_path / "f.pdf"])
    assert all(p.stat().st_size > 1000 for p in paths)
    with pytest.raises(ValueError, match="no rows for scene"):
        draw_frontier(s, scenes=["b"])


def test_bad_input_is_named(tables):
    searches, recommended, predictions = tables
    with pytest.raises(ValueError, match="epsilon"):
        frontier_rows(searches, recommended, predictions, epsilons=(1.5,))
    with pytest.raises(ValueError, match="prediction table lacks"):
        frontier_rows(searches, recommended, predictions.drop(columns="value"))
    with pytest.raises(ValueError, match="search table lacks"):
        frontier_rows(searches.drop(columns="iteration"), recommended, predictions)


def test_the_figure_places_the_reduced_searches_and_predictions(tables):
    searches, recommended, predictions = tables
    s = summarise_frontier(frontier_rows(searches, recommended, predictions, caps=(2,),
                                         epsilons=(0.5,)))
    search = s[s["strategy"] == "search"].iloc[[0]]
    extra = [search.assign(strategy="reduced_search", k=k, geomean_roofline_fraction=0.5 + k / 100)
             for k in (2, 4)]
    extra.append(search.assign(strategy="reduced_prediction", predictor="rbf_reduced", k=4,
                               iterations=1, geomean_roofline_fraction=0.7))
    fig = draw_frontier(pd.concat([s, *extra], ignore_index=True))
    labels = {line.get_label() for ax in fig.axes for line in ax.get_lines()}
    assert {"Nelder–Mead over the top 2", "Nelder–Mead over the top 4",
            "RBF over the top 4"} <= labels
    assert "RBF over the top 2" not in labels
