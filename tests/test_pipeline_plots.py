"""The figures, the summary and the run-time estimate on small tables whose contents are
known, checked on what was drawn (the artists' data) and on hand-computed numbers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from bvhtune.plots import break_even, converged, estimate, example, speedup, style, summary
from bvhtune.plots.paper import PAPER_NUMBERS, paper_number
from bvhtune.tune.store import write_trace


# -- synthetic tables ---------------------------------------------------------------------
def _predictor_metrics() -> pd.DataFrame:
    """Two scenes, two validation cameras, two predictors, one split, render time."""
    rows = []
    for scene, base in (("sponza", 10.0), ("car", 20.0)):
        for camera in (3, 7):
            for predictor, factor in (("nearest", 1.0), ("rbf", 1.25)):
                t_roof = base / 1000
                t_p = factor * t_roof * (1 + 0.1 * (camera == 7))
                rows.append({"scene": scene, "split": 0, "camera": camera,
                             "predictor": predictor, "objective": "render_time",
                             "n_iterations": 4, "search_time": 4 * 1.5 * t_roof,
                             "recommended_value": 1.2 * t_roof, "roofline_value": t_roof,
                             "predicted_value": t_p,
                             "speedup_over_search": (4 * 1.5 * t_roof) / (4 * t_p),
                             "roofline_fraction": t_roof / t_p})
    table = pd.DataFrame(rows)
    table["break_even"] = [50.0, 120.0, np.inf, -3.0, 80.0, 300.0, 20.0, 40.0]
    table["break_even_class"] = ["break_even", "break_even", "parallel", "predictor_better",
                                 "break_even", "break_even", "break_even", "break_even"]
    return table


def _searches() -> pd.DataFrame:
    values = [0.012, 0.015, 0.009, 0.010]
    return pd.DataFrame({"scene": "car", "camera": 3, "objective": "render_time",
                         "iteration": range(4), "feasible": [True, True, False, True],
                         "value": values})


# -- style ---------------------------------------------------------------------------------
def test_save_figure_writes_each_format_and_a_reproducible_pdf(tmp_path):
    fig = converged.draw_converged_speedups(pd.DataFrame({
        "scene": ["a", "a", "b", "b"], "camera": [0, 1, 0, 1],
        "objective": ["render_time", "total_time"] * 2, "speedup": [1.0, 1.2, 1.1, 1.3]}))
    png, pdf = style.save_figure(fig, [tmp_path / "f.png", tmp_path / "f.pdf"])
    assert png.read_bytes().startswith(b"\x89PNG") and pdf.read_bytes().startswith(b"%PDF")
    fig = converged.draw_converged_speedups(pd.DataFrame({
        "scene": ["a", "a", "b", "b"], "camera": [0, 1, 0, 1],
        "objective": ["render_time", "total_time"] * 2, "speedup": [1.0, 1.2, 1.1, 1.3]}))
    style.save_figure(fig, [tmp_path / "g.pdf"])
    assert (tmp_path / "g.pdf").read_bytes() == pdf.read_bytes()
    assert not list(tmp_path.glob(".*"))  # no temporary files left behind


def test_save_figure_refuses_an_unknown_format(tmp_path):
    fig, _ = style.new_figure()
    with pytest.raises(ValueError, match=r"f\.jpeg"):
        style.save_figure(fig, [tmp_path / "f.jpeg"])


def test_scene_order_names_a_missing_scene():
    assert style.scene_order(["b", "a"]) == ["a", "b"]
    assert style.scene_order(["b", "a"], ["b", "a"]) == ["b", "a"]
    with pytest.raises(ValueError, match="gallery"):
        style.scene_order(["a"], ["a", "gallery"])


# -- figures ------------------------------------------------------------------------------
def test_fig4_draws_one_box_per_scene_and_objective_with_the_median():
    table = pd.DataFrame({"scene": ["s"] * 3 + ["t"] * 3 + ["s"] * 3 + ["t"] * 3,
                          "camera": list(range(3)) * 4,
                          "objective": ["render_time"] * 6 + ["total_time"] * 6,
                          "speedup": [1.0, 1.1, 1.5, 1.2, 1.2, 1.3, 2.0, 2.5, 3.0, 1.0, 1.0, 1.4]})
    fig = converged.draw_converged_speedups(table, scenes=["t", "s"])
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["t", "s"]
    medians = {objective: [round(float(m.get_ydata()[0]), 6) for m in parts["medians"]]
               for objective, (_, parts) in fig.boxes.items()}
    # scene order t, s: render time medians 1.2 (t), 1.1 (s); total time 1.0 (t), 2.5 (s)
    assert medians == {"render_time": [1.2, 1.1], "total_time": [1.0, 2.5]}


def _legend_clear_of_the_plot(fig):
    """The figure's legend lies inside the figure and nowhere over its axes, whose data
    may fill any corner."""
    fig.canvas.draw()
    legend = fig.legends[0].get_window_extent()
    for ax in fig.axes:
        assert not legend.overlaps(ax.get_window_extent()), (legend, ax)
    assert fig.bbox.x0 <= legend.x0 and legend.x1 <= fig.bbox.x1 and \
        fig.bbox.y0 <= legend.y0 and legend.y1 <= fig.bbox.y1, (legend, fig.bbox)
    return legend


def test_box_plot_legends_leave_the_boxes_clear():
    from bvhtune.plots import roofline

    # the last scenes' total-time whiskers reach the top right, as buddha's and car's did
    spread = np.exp(np.linspace(-0.3, 0.3, 20))
    rows = []
    for k, scene in enumerate("abcdefg"):
        for objective, centre in (("render_time", 1.1), ("total_time", 3.3 + 3.0 * (k > 4))):
            for camera in range(20):
                rows.append({"scene": scene, "camera": camera, "objective": objective,
                             "speedup": centre * spread[camera]})
    fig = converged.draw_converged_speedups(pd.DataFrame(rows))
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts == ["minimising render time", "minimising total time (build + render)"]
    _legend_clear_of_the_plot(fig)
    metrics = _predictor_metrics()
    _legend_clear_of_the_plot(speedup.draw_speedup_over_search(metrics, "render_time"))
    _legend_clear_of_the_plot(roofline.draw_roofline_fraction(metrics, "render_time"))
    _legend_clear_of_the_plot(break_even.draw_break_even(metrics, "render_time", bins=10))


def test_fig2_marks_each_search_s_unbuildable_iterations_apart():
    from bvhtune.plots.traces import draw_tuning_traces
    rows = []
    for objective, failed in (("render_time", {1, 3}), ("total_time", {1})):
        for i in range(5):
            rows.append({"scene": "car", "camera": 0, "objective": objective, "iteration": i,
                         "feasible": i not in failed, "build_s": 0.01, "render_s": 0.002})
    recommended = pd.DataFrame([{**rows[0], "iteration": -1, "feasible": True,
                                 "objective": o} for o in ("render_time", "total_time")])
    fig = draw_tuning_traces(pd.DataFrame(rows), recommended, "car", 0)
    for ax in fig.axes:
        marks = [line for line in ax.lines if line.get_marker() == "x" and len(line.get_xdata())]
        # iteration 1 failed in both searches: two marks, at two heights, both visible
        assert sorted(tuple(line.get_xdata()) for line in marks) == [(1,), (1, 3)]
        assert len({float(line.get_ydata()[0]) for line in marks}) == 2
    _legend_clear_of_the_plot(fig)


def test_fig5_lines_are_the_predictions_and_the_roofline():
    metrics = _predictor_metrics()
    fig = example.draw_example_trace(_searches(), metrics, "car", "render_time", 0, camera=3)
    ax = fig.axes[0]
    horizontal = {round(float(line.get_ydata()[0]), 9) for line in ax.lines
                  if len(set(np.atleast_1d(line.get_ydata()))) == 1}
    rows = metrics[(metrics["scene"] == "car") & (metrics["camera"] == 3)]
    expected = {round(1e3 * v, 9) for v in rows["predicted_value"]}
    expected.add(round(1e3 * rows["roofline_value"].iloc[0], 9))
    assert expected <= horizontal
    search = [line for line in ax.lines if len(line.get_ydata()) == 4][0]
    # the infeasible iteration is drawn at the recommended configuration's value
    recommended = 1e3 * rows["recommended_value"].iloc[0]
    assert np.allclose(search.get_ydata(), [12.0, 15.0, recommended, 10.0])
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "time saved by not searching" in labels and "missed potential gain" in labels
    _legend_clear_of_the_plot(fig)


def _confirmed(metrics: pd.DataFrame, scale: float = 1.5) -> pd.DataFrame:
    """The synthetic table as bvhtune.evaluate.confirmed makes it: the single values kept as
    <name>_single, the confirmed ones under <name> (here 0.9 of the predictions, the
    roofline 1.1 of the single best, the recommended scale times its single value)."""
    from bvhtune.evaluate.confirmed import PREDICTOR_SUBSTITUTED
    out = metrics.copy()
    for c in PREDICTOR_SUBSTITUTED:
        if c in out.columns:
            out[f"{c}_single"] = out[c]
    out["predicted_value"] = 0.9 * out["predicted_value_single"]
    out["roofline_value"] = 1.1 * out["roofline_value_single"]
    out["recommended_value"] = scale * out["recommended_value_single"]
    out["search_scale"] = scale
    return out


def test_fig5_draws_one_kind_of_value_confirmed_or_single():
    single = _predictor_metrics()
    table = _confirmed(single)
    rows = table[(table["scene"] == "car") & (table["camera"] == 3)]

    def lines(fig):
        ax = fig.axes[0]
        flat = {round(float(line.get_ydata()[0]), 9) for line in ax.lines
                if len(set(np.atleast_1d(line.get_ydata()))) == 1}
        curve = [line for line in ax.lines if len(line.get_ydata()) == 4][0].get_ydata()
        return flat, np.asarray(curve), ax.get_title()

    # a confirmed table draws confirmed lines and the frames at the confirmation's speed
    flat, curve, title = lines(example.draw_example_trace(_searches(), table, "car", camera=3))
    expected = {round(1e3 * v, 9) for v in rows["predicted_value"]}
    expected.add(round(1e3 * rows["roofline_value"].iloc[0], 9))
    assert expected <= flat and "confirmed values" in title
    recommended = 1e3 * rows["recommended_value_single"].iloc[0]
    assert np.allclose(curve, 1.5 * np.array([12.0, 15.0, recommended, 10.0]))
    # the infeasible frame is the recommended configuration's confirmed value
    assert np.isclose(curve[2], 1e3 * rows["recommended_value"].iloc[0])
    # the same table drawn single: the single lines and the frames as measured
    flat, curve, title = lines(example.draw_example_trace(_searches(), table, "car", camera=3,
                                                          values="single"))
    expected = {round(1e3 * v, 9) for v in rows["predicted_value_single"]}
    expected.add(round(1e3 * rows["roofline_value_single"].iloc[0], 9))
    assert expected <= flat and "single values" in title
    assert not {round(1e3 * v, 9) for v in rows["predicted_value"]} & flat
    assert np.allclose(curve, [12.0, 15.0, recommended, 10.0])
    with pytest.raises(ValueError, match="confirmed predictor metrics table"):
        example.draw_example_trace(_searches(), single, "car", camera=3, values="confirmed")
    with pytest.raises(ValueError, match="values must be one of"):
        example.draw_example_trace(_searches(), table, "car", camera=3, values="both")


def test_fig5_names_the_validation_cameras_when_the_camera_is_not_one():
    with pytest.raises(ValueError, match=r"\[3, 7\]"):
        example.draw_example_trace(_searches(), _predictor_metrics(), "car", camera=5)


def test_fig6_legend_gives_the_geometric_mean():
    metrics = _predictor_metrics()
    fig = speedup.draw_speedup_over_search(metrics, "render_time", scenes=["sponza", "car"])
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    for predictor in ("nearest", "rbf"):
        values = metrics.loc[metrics["predictor"] == predictor, "speedup_over_search"]
        geo = float(np.exp(np.log(values).mean()))
        assert any(f"geo-mean {geo:.3f}" in label for label in labels), (predictor, labels)


def test_figs_6_7_8_draw_the_bounded_step_beside_the_two_predictors():
    from bvhtune.plots import roofline

    metrics = _predictor_metrics()
    bounded = metrics[metrics["predictor"] == "rbf"].assign(predictor="rbf_bounded")
    bounded["speedup_over_search"] *= 0.9
    metrics = pd.concat([metrics, bounded], ignore_index=True)
    fig = speedup.draw_speedup_over_search(metrics, "render_time", scenes=["sponza", "car"])
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert len(labels) == 3 and any("bounded step" in label for label in labels)
    fig = roofline.draw_roofline_fraction(metrics, "render_time", ["sponza", "car"])
    assert len(fig.legends[0].get_texts()) == 3
    break_even.draw_break_even(metrics, "render_time", bins=10)


def test_fig8_plots_only_break_even_points_and_states_the_excluded():
    metrics = _predictor_metrics()
    counts = break_even.break_even_counts(metrics, "render_time").set_index("predictor")
    # rows alternate nearest, rbf: nearest 50, inf (parallel), 80, 20; rbf 120, -3 (better),
    # 300, 40
    assert counts.loc["nearest", "plotted"] == 3 and counts.loc["rbf", "plotted"] == 3
    assert counts.loc["nearest", "parallel"] == 1 and counts.loc["nearest", "predictor_better"] == 0
    assert counts.loc["rbf", "parallel"] == 0 and counts.loc["rbf", "predictor_better"] == 1
    assert counts.loc["nearest", "mean"] == pytest.approx((50 + 80 + 20) / 3)
    assert counts.loc["rbf", "mean"] == pytest.approx((120 + 300 + 40) / 3)
    fig = break_even.draw_break_even(metrics, "render_time", bins=10)
    ax = fig.axes[0]
    heights = sum(p.get_height() for p in ax.patches)
    assert heights == 6  # the six break_even points, nothing excluded is drawn
    legend = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    assert "0 negative (predictor better), 1 beyond 10000" in legend  # nearest
    assert "1 negative (predictor better), 0 beyond 10000" in legend  # rbf


# -- summary --------------------------------------------------------------------------------
def _summary_table() -> pd.DataFrame:
    rows = []
    for objective in ("render_time", "total_time"):
        for predictor, speed in (("nearest", 1.07), ("rbf", 0.98)):
            for scene, reduction in (("sponza", 0.6), ("car", 0.8), ("all", 0.7)):
                rows.append({"objective": objective, "predictor": predictor, "scene": scene,
                             "n": 10, "geomean_speedup_over_search": speed,
                             "geomean_roofline_fraction": 0.9,
                             "geomean_overhead_reduction": reduction,
                             "break_even_mean": 250.0, "n_break_even": 6,
                             "n_predictor_better": 3, "n_parallel": 1})
    return pd.DataFrame(rows)


def _converged_table() -> pd.DataFrame:
    return pd.DataFrame({"objective": ["render_time", "total_time"] * 3,
                         "scene": ["sponza", "sponza", "car", "car", "all", "all"],
                         "n": 5, "median_speedup": [1.2, 1.05, 1.01, 1.3, 1.1, 1.2]})


def test_comparison_rows_put_ours_beside_every_paper_number():
    rows = summary.comparison_rows(_summary_table(), _converged_table())
    by_result = {r["result"]: r for r in rows}
    sponza = by_result["Fig. 4 median speedup of the converged configuration over the "
                       "recommended one, sponza"]
    assert sponza["paper"] == "1.11" and sponza["ours"] == "1.2 (render time) / 1.05 (total time)"
    car = by_result["Fig. 4 median speedup of the converged configuration over the "
                    "recommended one, car"]
    assert car["paper"] == "1.02–1.04"
    nn = by_result["Geo-mean speedup over the search, nearest neighbour, render time"]
    assert (nn["paper"], nn["ours"]) == ("1.05", "1.07")
    best = by_result["Best geo-mean overhead reduction over the scenes, "
                     "1 − (G(1+o_p) − 1)/(G(1+o_s) − 1), RBF, total time (paper: gallery)"]
    assert (best["paper"], best["ours"]) == ("53.4%", "80.0% (car)")  # the best scene, not "all"
    excluded = [r for r in rows if r["result"].startswith("Fig. 8 points excluded")][0]
    assert excluded["ours"] == "8 = 6 + 2 (of 20)"
    # every paper number except the Fig. 4 range (one row per scene) has exactly one row
    assert len(rows) == len(PAPER_NUMBERS) - 2 + 2
    assert not any(r["ours"].endswith(("†", "‡")) for r in rows)  # no run given, no marks


def test_comparison_table_says_what_it_compares():
    table = _summary_table()
    table["median_overhead_reduction"] = 0.25
    ours = {"iterations": 40, "cameras": 20, "splits": 5}
    rows = summary.comparison_rows(table, _converged_table(), ours)
    assert [(r["result"], r["paper"], r["ours"]) for r in rows[:3]] == [
        ("Iterations per search N", "80", "40"), ("Cameras per scene", "100", "20"),
        ("Random 80/20 splits", "15", "5")]
    by_result = {r["result"]: r for r in rows}
    # N differs: what depends on N directly is marked †, through the roofline ‡
    assert by_result["Geo-mean speedup over the search, nearest neighbour, render time"][
        "ours"] == "1.07 †"
    assert by_result["Geo-mean fraction of the roofline, RBF, total time"]["ours"] == "90.0% ‡"
    best = [r for r in rows if r["result"].startswith("Best geo-mean overhead reduction")
            and "RBF, total time" in r["result"]][0]
    assert "1 − (G(1+o_p) − 1)/(G(1+o_s) − 1)" in best["result"]
    assert best["ours"] == "80.0% (car); per-row median there 25.0% †"
    assert all(r["ours"].endswith(("†", "‡")) for r in rows[3:])
    # the paper's N: the same numbers, unmarked
    same = summary.comparison_rows(table, _converged_table(), {**ours, "iterations": 80})
    assert not any(r["ours"].endswith(("†", "‡")) for r in same)
    assert same[0]["ours"] == "80"


def test_run_size_and_convergence_line_from_the_metrics_tables():
    speedups = pd.DataFrame({"scene": ["a"] * 4 + ["b"] * 4, "camera": [0, 1, 2, 3] * 2,
                             "objective": "render_time", "n_iterations": 20,
                             "best_iteration": [19, 18, 17, 3, 0, 5, 10, 19]})
    assert summary.run_size(speedups, {"splits": 7}) == {"iterations": 20, "cameras": 4,
                                                         "splits": 7}
    # the last 10% of 20 iterations are 18 and 19: 3 of 8 searches
    line = summary.convergence_line(speedups)
    assert "37.5% of the render time searches (3 of 8)" in line and "last 10%" in line
    uneven = speedups.copy()
    uneven.loc[0, "n_iterations"] = 30
    assert summary.run_size(uneven.iloc[1:], {})["cameras"] == "3–4"
    assert summary.run_size(uneven, {})["iterations"] == "20–30"


def test_paper_numbers_are_the_papers():
    assert paper_number("mean_break_even", objective="render_time", predictor="rbf").value == 362
    assert paper_number("geomean_speedup_over_search", objective="total_time",
                        predictor="nearest").value == 1.12
    assert paper_number("best_overhead_reduction", objective="render_time",
                        predictor="nearest", scene="sponza").value == 0.875
    with pytest.raises(KeyError):
        paper_number("mean_break_even", objective="total_time", predictor="rbf")


def test_every_measuring_job_s_benchmark_gets_its_stage(tmp_path):
    stems = {"probe_fireplace_room": "probe", "tune_vokselia_spawn_0": "tune",
             "evaluate": "evaluate", "evaluate_table2": "evaluate, the other camera normalisations",
             "confirm_trade": "confirmation: what a repeat is worth",
             "confirm_frame_size": "confirmation: the frame size",
             "confirm_fireplace_room": "confirmation",
             "sensitivity_morris_car": "sensitivity: Morris",
             "reduced_car": "sensitivity: reduced searches",
             "tradeoff_repeats": "trade-off studies", "unknown_job": "unknown"}
    files = []
    for i, stem in enumerate(stems):
        files.append(tmp_path / f"{stem}.tsv")
        files[-1].write_text(f"s\th:m:s\n{1.5 + i}\t0:00:01\n")
    table = summary.read_benchmarks(files)
    assert dict(zip(table["job"], table["stage"])) == stems
    assert table["wall_s"].tolist() == [1.5 + i for i in range(len(stems))]
    (tmp_path / "bad.tsv").write_text("x\n")
    with pytest.raises(ValueError, match=r"bad\.tsv: a Snakemake benchmark file"):
        summary.read_benchmarks([tmp_path / "bad.tsv"])


def test_run_time_names_only_the_rows_the_estimate_covers():
    estimate = "# Estimated run time\n\nbaselines 1 min\n"
    jobs = ["probe_car", "tune_car_0", "evaluate", "reduced_car"]
    table = pd.DataFrame({"job": jobs, "stage": [summary.benchmark_stage(j) for j in jobs],
                          "wall_s": [1.0, 2.0, 3.0, 4.0]})
    text = "\n".join(summary.run_time_section(table, estimate))
    # the confirmation is off: no confirmation row, so the sentence does not name one
    assert "covers the tune and evaluate rows:" in text and "confirmation" not in text
    assert "| all of them | 4 | 10.0 s |" in text and "### Estimated run time" in text
    on = pd.concat([table, pd.DataFrame({"job": ["confirm_car"], "stage": ["confirmation"],
                                         "wall_s": [5.0]})])
    assert "covers the tune, evaluate and confirmation rows:" in \
        "\n".join(summary.run_time_section(on, estimate))
    assert "covers" not in "\n".join(summary.run_time_section(table, None))


def test_summary_records_machine_and_versions():
    versions = summary.software_versions()
    for name in ("python", "embree", "numba", "numpy", "embreex", "scikit-learn"):
        assert versions[name] and versions[name] != "not installed", name
    assert versions["embree"].startswith("4.")  # Embree's own version, read from the library
    machine = summary.machine_info()
    assert machine["logical_cores"] >= 1 and machine["cpu"]


# -- estimate -------------------------------------------------------------------------------
def _probe_trace(path, scene, objective, wall, fresh, tuner, compile_s=0.0):
    row = {"iteration": 0, "feasible": True, "measured": True, "build_s": 0.03,
           "render_s": 0.05}
    write_trace(path, {"scene": scene, "camera": 0, "objective": objective,
                       "run": {"iterations": 1}, "indicators": {},
                       "recommended": {**row, "iteration": -1}, "rows": [row],
                       "best": {"iteration": 0, "value": 0.05, "config": None},
                       "overhead": {"measure_wall_s": wall, "fresh_measurements": fresh,
                                    "tuner_s": tuner, "jit_compile_s": compile_s}})
    return path


def test_fresh_samples_share_the_initial_simplex():
    assert estimate.SIMPLEX_VERTICES == 12  # eleven Table 1 parameters + 1
    assert estimate.fresh_samples_per_camera(80, 2) == 80 + 68
    assert estimate.fresh_samples_per_camera(80, 1) == 80
    assert estimate.fresh_samples_per_camera(10, 2) == 10


def test_estimate_multiplies_measured_costs_out(tmp_path):
    probes = [_probe_trace(tmp_path / "a.json", "sponza", "render_time", 1.5, 15, 0.3),
              _probe_trace(tmp_path / "b.json", "sponza", "total_time", 0.5, 5, 0.2)]
    bench = tmp_path / "probe_sponza.tsv"
    bench.write_text("s\th:m:s\n5.0\t0:00:05\n")
    plan = estimate.PlannedRun(cameras=10, iterations=30, objectives=("render_time", "total_time"),
                               cameras_per_job=4, splits=3, train_fraction=0.8)
    row = estimate.estimate_runtime(probes, [bench], plan).iloc[0]
    assert row["sample_s"] == pytest.approx(2.0 / 20)  # measurement wall / fresh
    assert row["job_s"] == pytest.approx(5.0 - 2.0 - 0.5)  # job minus measuring, tuner
    assert row["jobs"] == 3  # ceil(10 / 4)
    assert row["fresh_samples"] == 10 * (30 + 18)
    assert row["baseline_s"] == pytest.approx(10 * 48 * 0.1 + 3 * 2.5)
    # 3 splits x 2 predictors x 2 objectives x 2 validation cameras, one sample each
    assert row["evaluation_max_s"] == pytest.approx(24 * 0.1)
    text = estimate.estimate_markdown(estimate.estimate_runtime(probes, [bench], plan), plan,
                                      profile="paper")
    assert "# Run-time estimate: profile paper" in text and "| sponza |" in text
    assert "N = 2: " in text


def test_wall_time_on_nodes_spreads_the_jobs_and_adds_the_evaluation():
    table = pd.DataFrame([{"scene": "a", "sample_s": 1.0, "job_s": 2.0, "evaluation_max_s": 5.0},
                          {"scene": "b", "sample_s": 3.0, "job_s": 0.0, "evaluation_max_s": 1.0}])
    plan = estimate.PlannedRun(cameras=5, iterations=4, objectives=("render_time",),
                               cameras_per_job=2)  # chunks of 2, 2, 1 cameras; 4 samples each
    jobs = estimate.job_durations(table, plan)
    assert sorted(jobs) == sorted([8 + 2, 8 + 2, 4 + 2, 24, 24, 12])
    evaluation = 6.0
    assert estimate.wall_time_on_nodes(table, plan, 1) == pytest.approx(sum(jobs) + evaluation)
    # LPT on 2 nodes: 24 | 24; 12 -> 36 | 24; 10 -> 36 | 34; 10 -> 36 | 44; 6 -> 42 | 44
    assert estimate.wall_time_on_nodes(table, plan, 2) == pytest.approx(44 + evaluation)
    # as many nodes as jobs: the longest job, then the evaluation; more nodes change nothing
    assert estimate.wall_time_on_nodes(table, plan, 6) == pytest.approx(24 + evaluation)
    assert estimate.wall_time_on_nodes(table, plan, 100) == pytest.approx(24 + evaluation)
    with pytest.raises(ValueError, match="nodes"):
        estimate.wall_time_on_nodes(table, plan, 0)


def test_the_jit_compile_is_reported_once_not_per_job(tmp_path):
    """The first probe after an install compiles the kernels: 70 s of its job's 75 s."""
    plan = estimate.PlannedRun(cameras=10, iterations=30, objectives=("render_time",),
                               cameras_per_job=5)
    probes, benches = [], []
    for scene, compile_s in (("sponza", 70.0), ("car", 0.0)):
        probes.append(_probe_trace(tmp_path / f"{scene}.json", scene, "render_time", 2.0, 20,
                                   0.5, compile_s))
        benches.append(tmp_path / f"probe_{scene}.tsv")
        benches[-1].write_text(f"s\th:m:s\n{2.5 + 2.5 + compile_s}\t0:01:15\n")
    table = estimate.estimate_runtime(probes, benches, plan).set_index("scene")
    assert table.loc["sponza", "job_s"] == pytest.approx(2.5)  # 75 - 2 - 0.5 - 70
    assert table.loc["car", "job_s"] == pytest.approx(2.5)
    assert table.loc["sponza", "baseline_s"] == pytest.approx(table.loc["car", "baseline_s"])
    text = estimate.estimate_markdown(table.reset_index(), plan)
    assert "1 min 10 s in the probe of sponza" in text and "probe of car" not in text


def test_compile_seconds_count_the_outermost_compiles():
    from numba.core.event import Event, EventStatus

    from bvhtune.render.session import compile_seconds

    def ev(status):
        return Event("numba:compile", status)

    start, end = EventStatus.START, EventStatus.END
    # a kernel compiling a callee (nested), then another kernel
    events = [(10.0, ev(start)), (10.5, ev(start)), (11.0, ev(end)), (12.0, ev(end)),
              (20.0, ev(start)), (20.25, ev(end))]
    assert compile_seconds(events) == pytest.approx(2.25)
    assert compile_seconds([]) == 0.0


def test_the_confirmation_is_estimated_from_its_units(tmp_path):
    probes = [_probe_trace(tmp_path / "a.json", "sponza", "render_time", 2.0, 20, 0.0)]
    bench = tmp_path / "probe_sponza.tsv"
    bench.write_text("s\th:m:s\n3.0\t0:00:03\n")
    off = estimate.PlannedRun(cameras=10, iterations=30, objectives=("render_time", "total_time"),
                              splits=5, train_fraction=0.8)
    on = dataclasses.replace(off, confirm_repeats=5, drift_repeats=3)
    # per camera: the recommended one, and per objective the best and one per predictor in
    # each of the 5 x 2 / 10 = 1 splits that validate it: 1 + 2 x (1 + 2 x 1) = 7 units;
    # 7 x 5 repeats x 10 cameras, and two drift probes of 3 repeats
    assert on.confirmation_samples == 7 * 5 * 10 + 6
    assert off.confirmation_samples == 0
    row_on = estimate.estimate_runtime(probes, [bench], on).iloc[0]
    row_off = estimate.estimate_runtime(probes, [bench], off).iloc[0]
    assert row_on["confirmation_max_s"] == pytest.approx(356 * 0.1 + 1.0)  # + one job's cost
    assert row_off["confirmation_max_s"] == 0.0
    table = estimate.estimate_runtime(probes, [bench], on)
    assert estimate.wall_time_on_nodes(table, on, 1) == pytest.approx(
        estimate.wall_time_on_nodes(estimate.estimate_runtime(probes, [bench], off), off, 1)
        + row_on["confirmation_max_s"])
    assert "confirmation (5 repeats) at most" in estimate.estimate_markdown(table, on)
    assert "confirmation" not in estimate.estimate_markdown(
        estimate.estimate_runtime(probes, [bench], off), off).split("**")[1]
    with pytest.raises(ValueError, match="confirm_repeats"):
        dataclasses.replace(off, confirm_repeats=-1)


def test_estimate_rejects_a_misnamed_benchmark(tmp_path):
    probe = _probe_trace(tmp_path / "a.json", "car", "render_time", 1.0, 10, 0.1)
    bench = tmp_path / "tune_car.tsv"
    bench.write_text("s\n1.0\n")
    plan = estimate.PlannedRun(cameras=10, iterations=5, objectives=("render_time",))
    with pytest.raises(ValueError, match="tune_car.tsv"):
        estimate.estimate_runtime([probe], [bench], plan)


def test_planned_run_checks_its_fields():
    with pytest.raises(ValueError, match="cameras"):
        estimate.PlannedRun(cameras=0, iterations=5, objectives=("render_time",))
    with pytest.raises(ValueError, match="train_fraction"):
        estimate.PlannedRun(cameras=5, iterations=5, objectives=("render_time",),
                            train_fraction=1.0)


def test_each_camera_normalisation_gets_its_rows():
    main = _summary_table()
    other = _summary_table()
    other["geomean_speedup_over_search"] = 1.5
    rows = summary.normalisation_rows(
        (main, {"camera_normalisation": "scene", "rendered": 3}),
        [(other, {"camera_normalisation": "table2", "rendered": 40})])
    assert len(rows) == 2 * 2 * 2  # readings x objectives x predictors, pooled rows only
    by = rows.set_index(["camera_normalisation", "objective", "predictor"])
    assert by.loc[("scene (profile)", "render_time", "nearest"), "geomean_speedup_over_search"] == 1.07
    assert by.loc[("table2", "total_time", "rbf"), "geomean_speedup_over_search"] == 1.5
    assert by.loc[("table2", "total_time", "rbf"), "rendered"] == 40
