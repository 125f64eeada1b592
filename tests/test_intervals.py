"""Bootstrap intervals of the headline numbers (bvhtune.evaluate.intervals): the weighted
statistics against the repeated sample, the estimates against bvhtune.evaluate.metrics, coverage
on synthetic data with a known answer, scipy.stats.bootstrap as the one-level oracle, shrinking
with more cameras, seeded reproducibility, degenerate and bad inputs, and the verdicts."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import bootstrap

from bvhtune.evaluate.intervals import (
    OUTSIDE_MARK,
    Resampler,
    converged_intervals,
    paper_verdict,
    predictor_intervals,
    weighted_geometric_mean,
    weighted_mean,
    weighted_median,
)
from bvhtune.evaluate.metrics import break_even_class, geometric_mean, summarise, \
    summarise_converged


def _speedups(rng, scenes=3, cameras=30, mu=(0.1, 0.0, 0.2), sigma=0.1):
    rows = []
    for s in range(scenes):
        for c in range(cameras):
            rows.append({"scene": f"s{s}", "camera": c, "objective": "render_time",
                         "speedup": float(np.exp(rng.normal(mu[s % len(mu)], sigma)))})
    return pd.DataFrame(rows)


def _metrics(rng, scenes=2, cameras=20, splits=4, split_sigma=0.0, constant=None):
    """A predictor-metrics table: each split takes a random 20% of every scene's cameras for
    validation; values = camera effect x split effect."""
    cam_effect = {(s, c): rng.normal(0, 0.1) for s in range(scenes) for c in range(cameras)}
    split_effect = rng.normal(0, split_sigma, size=splits) if split_sigma else np.zeros(splits)
    rows = []
    for k in range(splits):
        for s in range(scenes):
            valid = rng.choice(cameras, size=max(1, cameras // 5), replace=False)
            for c in valid:
                for predictor in ("nearest", "rbf"):
                    e = cam_effect[(s, c)] + split_effect[k]
                    t_roof = 1.0
                    t_p = 1.0 * np.exp(abs(e)) if constant is None else constant
                    T = 20 * 1.3 * np.exp(e) if constant is None else 20 * 1.3
                    t_star = min(t_roof, t_p)
                    rows.append({"scene": f"s{s}", "split": k, "camera": int(c),
                                 "predictor": predictor, "objective": "render_time",
                                 "n_iterations": 20, "speedup_over_search": T / (20 * t_p),
                                 "roofline_fraction": t_roof / t_p,
                                 "search_overhead": T / (20 * t_star) - 1,
                                 "predictor_overhead": t_p / t_star - 1,
                                 "overhead_reduction": np.nan,
                                 "break_even": (T - 20 * t_roof) / (t_p - t_roof)
                                 if t_p != t_roof else np.inf,
                                 "prediction_feasible": True})
    m = pd.DataFrame(rows)
    m["break_even_class"] = break_even_class(np.ones(len(m)), 1 / m["roofline_fraction"],
                                             m["break_even"])
    return m


def test_weighted_statistics_are_those_of_the_repeated_sample():
    rng = np.random.default_rng(1)
    x = rng.lognormal(size=9)
    w = rng.integers(0, 4, size=(50, 9))
    w[0] = 0
    w[0, 3] = 2
    for b in range(50):
        sample = np.repeat(x, w[b])
        assert weighted_median(x, w)[b] == np.median(sample)
        assert weighted_geometric_mean(x, w)[b] == pytest.approx(geometric_mean(sample), rel=1e-12)
        assert weighted_mean(x, w)[b] == pytest.approx(sample.mean(), rel=1e-12)
    assert np.isnan(weighted_mean(x, np.zeros((1, 9))))[0]


def test_resampler_draws_cameras_within_scenes_and_splits():
    units = pd.DataFrame({"scene": ["a"] * 3 + ["b"] * 5, "camera": [0, 1, 2, 0, 1, 2, 3, 4]})
    r = Resampler(units, splits=[0, 1, 2, 3], n_resamples=200, random_state=3)
    counts = r.camera_counts
    a = (r.units["scene"] == "a").to_numpy()
    assert (counts[:, a].sum(axis=1) == 3).all() and (counts[:, ~a].sum(axis=1) == 5).all()
    assert (r.split_counts.sum(axis=1) == 4).all()
    rows = pd.DataFrame({"scene": ["b", "b"], "camera": [4, 4], "split": [0, 2]})
    w = r.weights(rows)
    b4 = int(np.flatnonzero((r.units["scene"] == "b") & (r.units["camera"] == 4))[0])
    assert np.array_equal(w[:, 0], counts[:, b4] * r.split_counts[:, 0])
    assert np.array_equal(w[:, 1], counts[:, b4] * r.split_counts[:, 2])


def test_estimates_are_the_metrics_summaries():
    rng = np.random.default_rng(2)
    m = _metrics(rng)
    iv = predictor_intervals(m, n_resamples=50)
    summary = summarise(m)
    for r in summary.to_dict("records"):
        mine = iv[(iv["objective"] == r["objective"]) & (iv["predictor"] == r["predictor"])
                  & (iv["scene"] == r["scene"])].set_index("statistic")["estimate"]
        for statistic in ("geomean_speedup_over_search", "geomean_roofline_fraction",
                          "geomean_overhead_reduction", "break_even_mean"):
            assert mine[statistic] == pytest.approx(r[statistic], rel=1e-12, nan_ok=True)
    s = _speedups(rng)
    civ = converged_intervals(s, n_resamples=50)
    for r in summarise_converged(s).to_dict("records"):
        mine = civ[(civ["objective"] == r["objective"]) & (civ["scene"] == r["scene"])] \
            .set_index("statistic")["estimate"]
        assert mine["median_speedup"] == r["median_speedup"]
        assert mine["geomean_speedup"] == pytest.approx(r["geomean_speedup"], rel=1e-12)


def test_coverage_of_a_known_geometric_mean():
    # three scenes of 30 cameras, log-speedups normal around known means: the population's
    # pooled geo-mean is exp(mean of the scene means) (equal camera counts)
    mu = (0.1, 0.0, 0.2)
    truth = float(np.exp(np.mean(mu)))
    rng = np.random.default_rng(11)
    hits = []
    for k in range(150):
        s = _speedups(rng, mu=mu, sigma=0.15)
        iv = converged_intervals(s, n_resamples=300, random_state=k)
        row = iv[(iv["scene"] == "all") & (iv["statistic"] == "geomean_speedup")].iloc[0]
        hits.append(row["low"] <= truth <= row["high"])
    coverage = float(np.mean(hits))
    # nominal 95%; the percentile bootstrap of a mean of 90 runs slightly under it
    assert 0.87 <= coverage <= 0.99, coverage


def test_one_level_interval_is_scipys_percentile_interval():
    rng = np.random.default_rng(5)
    s = _speedups(rng, scenes=1, cameras=40, sigma=0.2)
    iv = converged_intervals(s, n_resamples=20000, random_state=1)
    row = iv[(iv["scene"] == "s0") & (iv["statistic"] == "geomean_speedup")].iloc[0]
    ref = bootstrap((s["speedup"].to_numpy(),), geometric_mean_axis, n_resamples=20000,
                    method="percentile", random_state=2, vectorized=True).confidence_interval
    width = ref.high - ref.low
    assert abs(row["low"] - ref.low) < 0.05 * width
    assert abs(row["high"] - ref.high) < 0.05 * width


def geometric_mean_axis(x, axis=-1):
    return np.exp(np.mean(np.log(x), axis=axis))


def test_interval_shrinks_with_more_cameras():
    widths = []
    for n in (10, 160):
        s = _speedups(np.random.default_rng(7), cameras=n, sigma=0.2)
        iv = converged_intervals(s, n_resamples=500)
        row = iv[(iv["scene"] == "all") & (iv["statistic"] == "geomean_speedup")].iloc[0]
        widths.append(row["high"] - row["low"])
    assert widths[1] < 0.5 * widths[0]


def test_resampling_the_splits_widens_the_interval_when_splits_matter():
    m = _metrics(np.random.default_rng(3), splits=6, split_sigma=0.3)
    both = predictor_intervals(m, n_resamples=500)
    cams = predictor_intervals(m, n_resamples=500, resample_splits=False)
    pick = (both["scene"] == "all") & (both["statistic"] == "geomean_speedup_over_search")
    w_both = (both.loc[pick, "high"] - both.loc[pick, "low"]).to_numpy()
    w_cams = (cams.loc[pick, "high"] - cams.loc[pick, "low"]).to_numpy()
    assert (w_both > w_cams).all()


def test_seeded_reproducibility():
    m = _metrics(np.random.default_rng(4))
    a = predictor_intervals(m, n_resamples=200, random_state=9)
    b = predictor_intervals(m, n_resamples=200, random_state=9)
    c = predictor_intervals(m, n_resamples=200, random_state=10)
    pd.testing.assert_frame_equal(a, b)
    assert not np.allclose(a["low"].to_numpy(), c["low"].to_numpy(), equal_nan=True)
    # the order of the table's rows does not change the draws
    d = predictor_intervals(m.sample(frac=1.0, random_state=0), n_resamples=200, random_state=9)
    pd.testing.assert_frame_equal(a, d)


def test_a_constant_input_gives_a_zero_width_interval():
    m = _metrics(np.random.default_rng(6), constant=1.2)
    iv = predictor_intervals(m, n_resamples=200)
    finite = iv[np.isfinite(iv["estimate"])]
    assert set(finite["statistic"]) == {"geomean_speedup_over_search", "geomean_roofline_fraction",
                                        "geomean_overhead_reduction", "break_even_mean"}
    assert (finite["low"] == finite["estimate"]).all() and (finite["high"] == finite["estimate"]).all()
    s = _speedups(np.random.default_rng(6))
    s["speedup"] = 1.07
    civ = converged_intervals(s, n_resamples=200)
    assert (civ["low"] == 1.07).all() and (civ["high"] == 1.07).all()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -1.0, 0.0])
def test_bad_values_are_rejected_naming_the_row(bad):
    s = _speedups(np.random.default_rng(8))
    s.loc[5, "speedup"] = bad
    with pytest.raises(ValueError, match=r"column 'speedup' holds .* scene s0.* camera 5"):
        converged_intervals(s, n_resamples=10)
    m = _metrics(np.random.default_rng(8))
    m.loc[3, "roofline_fraction"] = bad
    with pytest.raises(ValueError, match="roofline_fraction"):
        predictor_intervals(m, n_resamples=10)


def test_bad_parameters_are_rejected():
    s = _speedups(np.random.default_rng(8))
    with pytest.raises(ValueError, match="confidence"):
        converged_intervals(s, confidence=95)
    with pytest.raises(ValueError, match="n_resamples"):
        converged_intervals(s, n_resamples=0)
    with pytest.raises(ValueError, match="lacks"):
        converged_intervals(s.drop(columns="speedup"))


def test_paper_verdicts():
    agree = paper_verdict(1.05, 1.02, 1.08, 1.04, what="Geo-mean speedup")
    assert not agree["outside"] and agree["mark"] == ""
    assert agree["sentence"].endswith("agrees with the paper within its interval (paper: 1.04).")
    above = paper_verdict(1.10, 1.07, 1.12, 1.04, what="Geo-mean speedup")
    assert above["outside"] and above["mark"] == OUTSIDE_MARK and above["direction"] == "above"
    assert "is above the paper's 1.04." in above["sentence"]
    below = paper_verdict(0.70, 0.66, 0.74, 0.95, bound=">", percent=True)
    assert below["direction"] == "below" and "below the paper's > 95.0%" in below["sentence"]
    # "above 95%" is compatible with an interval reaching above it
    assert not paper_verdict(0.94, 0.90, 0.97, 0.95, bound=">")["outside"]
    assert paper_verdict(1.03, 1.01, 1.05, 1.0, bound="<=")["direction"] == "above"
    assert not paper_verdict(0.99, 0.97, 1.01, 1.0, bound="<=")["outside"]
    assert paper_verdict(1.06, 1.05, 1.07, (1.02, 1.04), bound="range")["direction"] == "above"
    assert not paper_verdict(1.03, 1.035, 1.05, (1.02, 1.04), bound="range")["outside"]
    assert not paper_verdict(np.nan, np.nan, np.nan, 1.0)["outside"]
    with pytest.raises(ValueError, match="bound"):
        paper_verdict(1, 1, 1, 1, bound="~")


def test_headline_verdicts_map_the_paper_numbers_to_intervals():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bvhtune.plots.intervals import draw_interval, headline_verdicts, interval_text

    rng = np.random.default_rng(12)
    m = _metrics(rng, scenes=2)
    m["scene"] = m["scene"].map({"s0": "sponza", "s1": "car"})
    m2 = m.assign(objective="total_time")
    metrics = pd.concat([m, m2], ignore_index=True)
    piv = predictor_intervals(metrics, n_resamples=100)
    s = _speedups(rng, scenes=2)
    s["scene"] = s["scene"].map({"s0": "sponza", "s1": "car"})
    civ = converged_intervals(s, n_resamples=100)
    v = headline_verdicts(piv, civ)
    keys = set(v["key"])
    assert keys == {"converged_median_speedup", "geomean_speedup_over_search",
                    "geomean_roofline_fraction", "best_overhead_reduction", "mean_break_even"}
    fig4 = v[v["key"] == "converged_median_speedup"]
    assert set(fig4["scene"]) == {"sponza", "car"} and set(fig4["paper"]) == {"1.11", "1.02–1.04"}
    # the paper's scene for the overhead reduction is used when the run has it, else our best
    red = v[v["key"] == "best_overhead_reduction"].set_index(["objective", "predictor"])
    assert red.loc[("render_time", "nearest"), "scene"] == "sponza"
    gallery = piv[(piv["statistic"] == "geomean_overhead_reduction") & (piv["scene"] != "all")
                  & (piv["objective"] == "render_time") & (piv["predictor"] == "rbf")]
    assert red.loc[("render_time", "rbf"), "scene"] == gallery.loc[gallery["estimate"].idxmax(), "scene"]
    for r in v.to_dict("records"):
        assert r["mark"] == (OUTSIDE_MARK if r["outside"] else "")
        assert r["sentence"].endswith("within its interval (paper: " + r["paper"] + ").") or \
            f"the paper's {r['paper']}." in r["sentence"]
    assert interval_text(1.05, 1.02, 1.08) == "1.05 [1.02–1.08]"
    assert interval_text(0.951, 0.93, 0.972, percent=True) == "95.1% [93.0%–97.2%]"
    fig, ax = plt.subplots()
    bars = draw_interval(ax, [0, 1], [1.0, 2.0], [0.9, 1.5], [1.2, 2.5])
    assert np.allclose(bars.lines[0].get_ydata(), [1.0, 2.0])
    plt.close(fig)


def test_interval_overlap_of_two_runs():
    from bvhtune.evaluate.intervals import interval_overlap
    from bvhtune.plots.intervals import headline_verdicts, verdict_markdown

    a = predictor_intervals(_metrics(np.random.default_rng(20)), n_resamples=200)
    b = predictor_intervals(_metrics(np.random.default_rng(20)), n_resamples=200, random_state=1)
    same = interval_overlap(a, b)
    assert len(same) == len(a) and same["overlap"][np.isfinite(same["low_a"])].all()
    shifted = a.copy()
    shifted[["estimate", "low", "high"]] = shifted[["estimate", "low", "high"]] * 10
    apart = interval_overlap(a, shifted)
    finite = apart[apart["statistic"].isin(["geomean_speedup_over_search",
                                            "geomean_roofline_fraction"])]
    assert not finite["overlap"].any() and np.allclose(finite["estimate_ratio"], 10)
    civ = converged_intervals(_speedups(np.random.default_rng(3)), n_resamples=50)
    text = verdict_markdown(headline_verdicts(a, civ))
    assert text.startswith("- ") and "§5.2.2" in text
