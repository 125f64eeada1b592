"""The §5.1–5.2 metrics on small synthetic evaluations whose values are computed by hand."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from bvhtune.evaluate.metrics import (
    BREAK_EVEN_LIMIT,
    break_even,
    break_even_class,
    break_even_on_curve,
    converged_speedups,
    derived_metrics,
    geometric_mean,
    late_best_share,
    predictor_metrics,
    summarise,
    summarise_converged,
    summarise_models,
)


def _measurement(build_s, render_s, feasible=True):
    if not feasible:
        return {"feasible": False, "build_s": np.nan, "render_s": np.nan, "node_visits": np.nan,
                "triangle_tests": np.nan, "rays": np.nan}
    return {"feasible": True, "build_s": build_s, "render_s": render_s, "node_visits": 100,
            "triangle_tests": 50, "rays": 64}


def _search(scene, camera, objective, measurements):
    rows = []
    for i, m in enumerate(measurements):
        row = {"scene": scene, "camera": camera, "objective": objective, "iteration": i, **m}
        if not m["feasible"]:
            row["value"] = np.nan
        elif objective == "render_time":
            row["value"] = m["render_s"]
        else:
            row["value"] = m["build_s"] + m["render_s"]
        rows.append(row)
    return rows


def _prediction(split, predictor, objective, m, scene="s", camera=0):
    value = np.nan
    if m["feasible"]:
        value = m["render_s"] if objective == "render_time" else m["build_s"] + m["render_s"]
    return {"scene": scene, "split": split, "camera": camera, "objective": objective,
            "predictor": predictor, "source": "measured", **m, "value": value}


@pytest.fixture
def render_time_case():
    """One camera, render time.  Search renders 10, 12, 8, 8 (builds 3, 1, 2, 5 are not
    charged); recommended renders 10.  Predictions: split 0 NN 9, RBF 7; split 1 NN 8, RBF
    infeasible (falls back to the recommended 10)."""
    searches = pd.DataFrame(_search("s", 0, "render_time", [
        _measurement(3.0, 10.0), _measurement(1.0, 12.0), _measurement(2.0, 8.0),
        _measurement(5.0, 8.0)]))
    recommended = pd.DataFrame([{"scene": "s", "camera": 0, **_measurement(3.0, 10.0)}])
    predictions = pd.DataFrame([
        _prediction(0, "nearest", "render_time", _measurement(4.0, 9.0)),
        _prediction(0, "rbf", "render_time", _measurement(4.0, 7.0)),
        _prediction(1, "nearest", "render_time", _measurement(4.0, 8.0)),
        _prediction(1, "rbf", "render_time", _measurement(0, 0, feasible=False)),
    ])
    return predictions, searches, recommended


def test_converged_speedup_is_recommended_over_best_found(render_time_case):
    _, searches, recommended = render_time_case
    fig4 = converged_speedups(searches, recommended)
    assert len(fig4) == 1
    row = fig4.iloc[0]
    assert row["recommended_value"] == 10.0
    assert row["converged_value"] == 8.0
    assert row["speedup"] == pytest.approx(10.0 / 8.0)


def test_every_metric_of_every_prediction_by_hand(render_time_case):
    m = predictor_metrics(*render_time_case).set_index(["split", "predictor"])
    N, T, t_roof, t_star = 4, 38.0, 8.0, 7.0  # T = 10 + 12 + 8 + 8; t* = best of all = RBF's 7
    o_s = T / (N * t_star) - 1  # = 10/28
    expected = {
        # t_p, speedup, roofline fraction, predictor overhead, reduction, break-even, class
        (0, "nearest"): (9.0, T / 36, 8 / 9, 2 / 7, 0.2, 6.0, "break_even"),
        (0, "rbf"): (7.0, T / 28, 8 / 7, 0.0, 1.0, -6.0, "predictor_better"),
        (1, "nearest"): (8.0, T / 32, 1.0, 1 / 7, 0.6, math.inf, "parallel"),
        (1, "rbf"): (10.0, T / 40, 0.8, 3 / 7, -0.2, 3.0, "break_even"),
    }
    for key, (t_p, speedup, roof, o_p, reduction, n_star, cls) in expected.items():
        row = m.loc[key]
        assert row["n_iterations"] == N
        assert row["search_time"] == pytest.approx(T)
        assert row["roofline_value"] == t_roof
        assert row["predicted_value"] == t_p
        assert row["predictor_time"] == pytest.approx(N * t_p)
        assert row["speedup_over_search"] == pytest.approx(speedup)
        assert row["roofline_fraction"] == pytest.approx(roof)
        assert row["virtual_best_value"] == t_star
        assert row["search_overhead"] == pytest.approx(o_s)
        assert row["predictor_overhead"] == pytest.approx(o_p, abs=1e-15)
        assert row["overhead_reduction"] == pytest.approx(reduction)
        assert row["break_even"] == pytest.approx(n_star)
        assert row["break_even_class"] == cls
    assert not m.loc[(1, "rbf"), "prediction_feasible"]
    assert m.loc[(0, "rbf"), "prediction_feasible"]


def test_overheads_are_never_negative(render_time_case):
    m = predictor_metrics(*render_time_case)
    assert (m["search_overhead"] >= 0).all() and (m["predictor_overhead"] >= 0).all()


def test_summary_by_hand(render_time_case):
    summary = summarise(predictor_metrics(*render_time_case))
    by = summary.set_index(["predictor", "scene"])
    assert set(by.index) == {("nearest", "s"), ("nearest", "all"), ("rbf", "s"), ("rbf", "all")}
    nn = by.loc[("nearest", "all")]
    assert nn["n"] == 2
    assert nn["geomean_speedup_over_search"] == pytest.approx(math.sqrt(38 / 36 * 38 / 32))
    assert nn["geomean_roofline_fraction"] == pytest.approx(math.sqrt(8 / 9 * 1.0))
    # reduction of the geo-mean overheads: G(1 + o_s) = 38/28, G(1 + o_p) = sqrt(9/7 * 8/7)
    g_p = math.sqrt(9 / 7 * 8 / 7)
    assert nn["geomean_overhead_reduction"] == pytest.approx(1 - (g_p - 1) / (38 / 28 - 1))
    assert nn["median_overhead_reduction"] == pytest.approx(0.4)
    assert nn["break_even_mean"] == 6.0 and nn["n_break_even"] == 1
    assert nn["n_parallel"] == 1 and nn["n_predictor_better"] == 0
    assert nn["fraction_faster_than_search"] == 1.0
    rbf = by.loc[("rbf", "all")]
    assert rbf["n_predictor_better"] == 1 and rbf["n_break_even"] == 1
    assert rbf["break_even_mean"] == 3.0
    assert rbf["n_infeasible_predictions"] == 1
    assert rbf["fraction_faster_than_search"] == 0.5


def test_total_time_charges_every_build_and_falls_back_on_infeasible_iterations():
    """Search: (build, render) = (1, 9), infeasible, (2, 5), (1, 6) -> 10, t_rec, 7, 7 with
    t_rec = 1 + 9 = 10, so T = 34.  Prediction: 1.5 + 6 = 7.5."""
    searches = pd.DataFrame(_search("s", 3, "total_time", [
        _measurement(1.0, 9.0), _measurement(0, 0, feasible=False), _measurement(2.0, 5.0),
        _measurement(1.0, 6.0)]))
    recommended = pd.DataFrame([{"scene": "s", "camera": 3, **_measurement(1.0, 9.0)}])
    predictions = pd.DataFrame([_prediction(0, "nearest", "total_time",
                                            _measurement(1.5, 6.0), camera=3)])
    fig4 = converged_speedups(searches, recommended).iloc[0]
    assert fig4["speedup"] == pytest.approx(10 / 7)
    row = predictor_metrics(predictions, searches, recommended).iloc[0]
    assert row["search_infeasible"] == 1
    assert row["search_time"] == pytest.approx(34.0)
    assert row["speedup_over_search"] == pytest.approx(34 / 30)
    assert row["roofline_fraction"] == pytest.approx(7 / 7.5)
    assert row["break_even"] == pytest.approx((34 - 28) / 0.5)
    # the virtual best is the roofline here (7 < 7.5)
    assert row["overhead_reduction"] == pytest.approx(1 - (7.5 / 7 - 1) / (34 / 28 - 1))


def test_break_even_is_where_the_cumulative_curves_cross():
    T, N, t_roof, t_p = 38.0, 4, 8.0, 9.0
    n = float(break_even(T, N, t_roof, t_p))
    # the search continuing with its best configuration meets the predictor's line there
    assert T + (n - N) * t_roof == pytest.approx(n * t_p)
    nearly_parallel = float(break_even(T, N, t_roof, t_roof + 6 / 15000))
    assert nearly_parallel == pytest.approx(15000)
    classes = break_even_class([8, 8, 8, 8], [9, 7, 8, 8 + 6 / 15000],
                               break_even([T] * 4, [N] * 4, [8] * 4, [9, 7, 8, 8 + 6 / 15000]))
    assert list(classes) == ["break_even", "predictor_better", "parallel", "parallel"]
    assert BREAK_EVEN_LIMIT == 10000


def test_geometric_mean():
    assert geometric_mean([1, 4, 16]) == pytest.approx(4.0)
    assert math.isnan(geometric_mean([]))
    assert math.isnan(geometric_mean([1.0, 0.0]))


def test_converged_summary_uses_the_median_per_scene():
    """Each search starts at the recommended 10·v and then finds 10: speedup v."""
    rows = []
    for scene, values in (("a", [1.0, 1.1, 1.5]), ("b", [1.2, 1.0])):
        for cam, v in enumerate(values):
            rows += _search(scene, cam, "render_time", [_measurement(1, 10 * v),
                                                        _measurement(1, 10.0)])
    searches = pd.DataFrame(rows)
    recommended = searches[searches["iteration"] == 0].loc[:, ["scene", "camera", "feasible",
                                                               "build_s", "render_s",
                                                               "node_visits", "triangle_tests",
                                                               "rays"]]
    summary = summarise_converged(converged_speedups(searches, recommended)).set_index("scene")
    assert summary.loc["a", "median_speedup"] == pytest.approx(1.1)
    assert summary.loc["b", "median_speedup"] == pytest.approx(1.1)
    assert summary.loc["all", "median_speedup"] == pytest.approx(1.1)
    assert summary.loc["all", "min_speedup"] == pytest.approx(1.0)
    assert summary.loc["all", "n"] == 5


def test_a_prediction_without_its_search_is_an_error(render_time_case):
    predictions, searches, recommended = render_time_case
    predictions = predictions.assign(camera=5)
    with pytest.raises(ValueError, match="no search for scene 's', camera 5"):
        predictor_metrics(predictions, searches, recommended)


def test_model_summary():
    models = pd.DataFrame([
        {"split": s, "objective": "render_time", "predictor": p, "entries": 10 + s,
         "memory_bytes": 100 * (s + 1), "train_s": 0.1, "query_s": 1e-4,
         "oracle_agreement": a}
        for s, (p, a) in enumerate([("rbf", 0.8), ("rbf", 0.9), ("nearest", np.nan)])
    ])
    summary = summarise_models(models).set_index("predictor")
    assert summary.loc["rbf", "oracle_agreement"] == pytest.approx(0.85)
    assert summary.loc["rbf", "splits"] == 2
    assert summary.loc["nearest", "memory_bytes"] == 300


@pytest.fixture
def cheaper_search_case():
    """Search renders 10, 8, 8, 12 (T = 38, roofline 8); recommended 10.  Predictions: NN
    10 (the curves cross during the search), RBF 9 (T > N t_p: after N)."""
    searches = pd.DataFrame(_search("s", 0, "render_time", [
        _measurement(1.0, 10.0), _measurement(1.0, 8.0), _measurement(1.0, 8.0),
        _measurement(1.0, 12.0)]))
    recommended = pd.DataFrame([{"scene": "s", "camera": 0, **_measurement(1.0, 10.0)}])
    predictions = pd.DataFrame([
        _prediction(0, "nearest", "render_time", _measurement(1.0, 10.0)),
        _prediction(0, "rbf", "render_time", _measurement(1.0, 9.0)),
    ])
    return predictions, searches, recommended


def test_a_search_cheaper_than_the_predictor_breaks_even_on_its_real_curve(cheaper_search_case):
    """Search renders 10, 8, 8, 12 (T = 38, roofline 8) against a prediction of 10: the
    extrapolation would say n* = (38 - 32) / (10 - 8) = 3, but the real cumulative curves
    (0, 10, 18, 26, 38 against 0, 10, 20, 30, 40) last met at iteration 1."""
    m = predictor_metrics(*cheaper_search_case).set_index("predictor")
    assert float(break_even(38.0, 4, 8.0, 10.0)) == pytest.approx(3.0)
    assert m.loc["nearest", "break_even"] == pytest.approx(1.0)
    assert m.loc["nearest", "break_even_method"] == "search"
    assert m.loc["nearest", "break_even_class"] == "break_even"
    assert m.loc["rbf", "break_even"] == pytest.approx((38 - 32) / (9 - 8))
    assert m.loc["rbf", "break_even_method"] == "extrapolated"


def test_scaling_the_search_with_the_compared_values_changes_no_ratio(cheaper_search_case):
    """``search_scale`` (the confirmation's drift correction) multiplies T and the search's
    curve alike: with t_p and t_roof scaled by the same factor every ratio, the overheads
    and both break-even methods (on the curve and extrapolated) are unchanged, and T is
    written back scaled."""
    predictions, searches, recommended = cheaper_search_case
    single = predictor_metrics(predictions, searches, recommended)
    assert set(single["break_even_method"]) == {"search", "extrapolated"}
    base = single.loc[:, ["scene", "split", "camera", "predictor", "objective", "n_iterations",
                          "search_time", "predicted_value", "roofline_value"]]
    scaled = base.copy()
    scaled[["predicted_value", "roofline_value"]] *= 0.25
    scaled = derived_metrics(scaled, searches, recommended, search_scale=np.full(2, 0.25))
    assert np.allclose(scaled["search_time"], 0.25 * single["search_time"], rtol=1e-15, atol=0)
    for column in ("speedup_over_search", "roofline_fraction", "search_overhead",
                   "predictor_overhead", "overhead_reduction", "break_even"):
        assert np.allclose(scaled[column], single[column], rtol=1e-12, atol=0), column
    assert scaled["break_even_method"].tolist() == single["break_even_method"].tolist()
    # the search alone at half the cost: the prediction's speedup over it halves
    half = derived_metrics(base.copy(), searches, recommended, search_scale=np.full(2, 0.5))
    assert np.allclose(half["speedup_over_search"], 0.5 * single["speedup_over_search"],
                       rtol=1e-15, atol=0)


def test_the_crossing_on_the_curve_is_interpolated_and_is_the_last():
    # 0, 10, 30, 38, 44 against 0, 12, 24, 36, 48: ahead from 3 on; crossing in (3, 4)
    assert break_even_on_curve([10, 20, 8, 6], 12.0) == pytest.approx(3 + 2 / (2 + 4))
    # a search below the predictor from its first iteration breaks even at 0
    assert break_even_on_curve([5, 5, 5], 6.0) == 0.0
    # a search that ends above the predictor: the crossing is after N
    assert break_even_on_curve([10, 10], 9.0) == 2.0
    rng = np.random.default_rng(5)
    for _ in range(200):
        times = rng.uniform(1, 3, size=12)
        t_p = rng.uniform(times.min(), times.mean())
        if times.sum() >= 12 * t_p:
            continue
        n = break_even_on_curve(times, t_p)
        k = int(np.floor(n))
        cumulative = np.concatenate([[0.0], np.cumsum(times)])
        at_n = cumulative[k] + (n - k) * (times[k] if k < 12 else 0.0)
        assert at_n == pytest.approx(n * t_p)  # on both curves
        later = np.arange(k + 1, 13)
        assert np.all(cumulative[later] < later * t_p)  # and the search stays ahead after


def test_convergence_counts_the_searches_whose_best_came_last():
    """Two 10-iteration searches: one finds its best (2) at iteration 3 and repeats it, the
    other at iteration 9, the last 10%; ties go to the first occurrence."""
    first = [_measurement(1.0, v) for v in (5, 4, 3, 2, 2, 2, 2, 2, 2, 2)]
    last = [_measurement(1.0, v) for v in (5, 4, 4, 4, 4, 4, 4, 4, 4, 1)]
    searches = pd.DataFrame(_search("s", 0, "render_time", first) + _search("s", 1, "render_time", last))
    recommended = pd.DataFrame([{"scene": "s", "camera": c, **_measurement(1.0, 5.0)} for c in (0, 1)])
    fig4 = converged_speedups(searches, recommended).set_index("camera")
    assert fig4.loc[0, "best_iteration"] == 3 and fig4.loc[1, "best_iteration"] == 9
    share = late_best_share(fig4.reset_index()).iloc[0]
    assert (share["searches"], share["late"], share["share"]) == (2, 1, 0.5)
    # the last quarter: round(2.5) = 2 iterations (8 and 9), so still one
    assert late_best_share(fig4.reset_index(), 0.25).iloc[0]["late"] == 1
    assert late_best_share(fig4.reset_index(), 0.7).iloc[0]["late"] == 2


def test_a_variant_does_not_move_the_two_predictors_virtual_baseline(render_time_case):
    predictions, searches, recommended = render_time_case
    before = predictor_metrics(predictions, searches, recommended)
    variant = predictions.iloc[[0]].copy()
    variant["predictor"] = "rbf_bounded"
    variant["render_s"] = variant["value"] = 6.0  # better than everything else
    after = predictor_metrics(pd.concat([predictions, variant], ignore_index=True), searches,
                              recommended)
    paper = after[after["predictor"] != "rbf_bounded"].reset_index(drop=True)
    pd.testing.assert_frame_equal(paper, before)
    row = after[after["predictor"] == "rbf_bounded"].iloc[0]
    assert row["virtual_best_value"] == 6.0 and row["predictor_overhead"] == 0.0
    assert row["search_overhead"] == pytest.approx(38 / (4 * 6.0) - 1)
