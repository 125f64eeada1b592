"""The sensitivity study (issue 18): Morris through SALib on the real renderer (Cornell box,
16 x 16 pixels, the deterministic render_cost), Sobol indices on a random-forest surrogate
(synthetic functions with known indices, and the box's own samples), and the figures."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
from conftest import write_box_scene

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED
from bvhtune.evaluate.sensitivity import (INDEX_COLUMNS, PAIR_COLUMNS, TOP_SET_COLUMNS,
                                          fit_surrogate, path_changes, rank_parameters,
                                          scene_sensitivity, snap_points, sobol_on_model,
                                          summary_lines, surrogate_samples, top_pairs,
                                          top_sets)
from bvhtune.plots.sensitivity import (draw_importance_path, draw_interactions,
                                       draw_morris_heatmap)
from bvhtune.plots.style import save_figure
from bvhtune.render.session import RenderSession
from bvhtune.scene import load_scene, read_cameras
from bvhtune.tune.sensitivity import (ANALYSIS_COLUMNS, SAMPLE_COLUMNS, analyse_morris,
                                      morris_camera, morris_design, path_cameras, run_morris,
                                      unique_configurations)
from bvhtune.tune.space import MORTON_UNUSED, config_key, decode, encode
from bvhtune.tune.store import MeasurementStore

TIMING = ["build_s", "render_s"]
NAMES = [f"x{i}" for i in range(11)]


@pytest.fixture(scope="module")
def box(mesh_dir, tmp_path_factory):
    scene_file, cameras_file = write_box_scene(tmp_path_factory.mktemp("box"), mesh_dir, 3)
    scene = load_scene(scene_file)
    session = RenderSession(scene, width=16, height=16, threads=1)
    return scene_file, cameras_file, session, read_cameras(cameras_file)


class Counting:
    """The real session's measure, counting the configurations it is asked to build."""

    def __init__(self, session, camera):
        self.session, self.camera, self.calls = session, camera, []

    def __call__(self, config):
        self.calls.append(config)
        return self.session.measure(config, self.camera)


@pytest.fixture(scope="module")
def study(box):
    """Three cameras of the box, four trajectories, render_cost (shared by several tests)."""
    scene_file, cameras_file, session, _ = box
    return run_morris(scene_file, cameras_file, trajectories=4, seed=1,
                      objectives=["render_cost"],
                      session_factory=lambda scene, settings: session,
                      settings=_settings())


def _settings():
    from bvhtune.tune.store import MeasurementSettings
    return MeasurementSettings(width=16, height=16, threads=1)


# -- Morris -------------------------------------------------------------------------------------
def test_morton_leaves_its_unused_parameters_with_exactly_zero_effect(box):
    _, _, session, cameras = box
    samples, analysis = morris_camera(Counting(session, cameras[0]), trajectories=5, seed=2,
                                      fixed={"quality": 1}, objectives=["render_cost"])
    assert list(analysis.columns) == list(ANALYSIS_COLUMNS)
    by_name = analysis.set_index("parameter")
    assert "quality" not in by_name.index and len(by_name) == 10
    for name in MORTON_UNUSED:
        assert by_name.loc[name, "mu"] == 0.0
        assert by_name.loc[name, "mu_star"] == 0.0
        assert by_name.loc[name, "sigma"] == 0.0
    # the screening is not trivially zero: the leaf size changes the traversal work
    assert by_name.loc["maxLeafSize", "mu_star"] > 0
    assert (samples.loc[samples["trajectory"] >= 0, "quality"] == 1).all()
    assert by_name["n_trajectories"].eq(5).all()


def test_the_full_space_samples_are_canonical_and_cell_centred():
    problem, X, U, configs = morris_design(trajectories=3, levels=4, seed=0)
    assert problem["names"] == list(PARAMETER_NAMES)
    assert X.shape == (3 * 12, 11) and U.shape == X.shape
    # SALib's levels at the centres of four equal cells: never on a cell boundary
    assert set(np.round(np.unique(X), 12)) <= {0.125, 0.375, 0.625, 0.875}
    for u, config in zip(U, configs):
        assert decode(u) == config
        if config.quality == 1:
            assert all(getattr(config, n) == getattr(RECOMMENDED, n) for n in MORTON_UNUSED)


def test_morris_is_reproducible_under_a_seed(box):
    _, _, session, cameras = box
    one = morris_design(4, seed=7)[1]
    assert np.array_equal(one, morris_design(4, seed=7)[1])
    assert not np.array_equal(one, morris_design(4, seed=8)[1])
    a = morris_camera(Counting(session, cameras[1]), trajectories=3, seed=7,
                      objectives=["render_cost"])
    b = morris_camera(Counting(session, cameras[1]), trajectories=3, seed=7,
                      objectives=["render_cost"])
    pd.testing.assert_frame_equal(a[0].drop(columns=TIMING), b[0].drop(columns=TIMING))
    pd.testing.assert_frame_equal(a[1], b[1])


def test_identical_canonical_configurations_are_measured_once(box):
    _, _, session, cameras = box
    measure = Counting(session, cameras[0])
    store = MeasurementStore()
    samples, _ = morris_camera(measure, trajectories=6, seed=3, store=store,
                               objectives=["render_cost", "render_time", "total_time"])
    keys = [config_key(c) for c in measure.calls]
    assert len(keys) == len(set(keys))                     # no configuration twice
    points = samples[(samples["objective"] == "render_cost")]
    assert len(points) == 1 + 6 * 12
    assert len(keys) == unique_configurations(points) < len(points)
    assert points["measured"].sum() == len(keys)
    # one measurement serves the three objectives
    assert set(samples["objective"]) == {"render_cost", "render_time", "total_time"}
    # a second study through the same cache measures nothing
    again = Counting(session, cameras[0])
    morris_camera(again, trajectories=6, seed=3, store=store, objectives=["render_cost"])
    assert again.calls == []


def test_infeasible_points_take_the_recommended_value(box):
    _, _, session, cameras = box
    samples, analysis = morris_camera(Counting(session, cameras[0]), trajectories=3, seed=0,
                                      fixed={"maxDepth": 2}, objectives=["render_cost"])
    rec = samples.loc[samples["trajectory"] == -1, "value"].item()
    bad = samples[~samples["feasible"]]
    assert len(bad) > 0                                    # depth 2 cannot hold small leaves
    assert bad["imputed"].all() and (bad["value"] == rec).all()
    assert analysis["n_trajectories"].eq(3).all()


def test_the_study_runs_at_the_path_positions_and_reanalyses_from_its_table(study):
    samples, analysis = study
    assert list(samples.columns) == list(SAMPLE_COLUMNS)
    assert path_cameras(3) == {"start": 0, "middle": 1, "end": 2}
    assert path_cameras(20) == {"start": 0, "middle": 9, "end": 19}
    assert sorted(analysis["camera"].unique()) == [0, 1, 2]
    shares = analysis.groupby("camera")["mu_star_share"].sum()
    assert np.allclose(shares, 1.0)
    pd.testing.assert_frame_equal(analyse_morris(samples, seed=1), analysis)


def test_one_trajectory_reports_no_spread_and_no_warning(study):
    samples, analysis = study
    one = samples[samples["trajectory"] <= 0]              # trajectory 0 and the recommended
    with warnings.catch_warnings():
        warnings.simplefilter("error")                     # numpy's ddof warning included
        table = analyse_morris(one, seed=1)
    assert table["n_trajectories"].eq(1).all() and len(table) == len(analysis) > 0
    # one elementary effect per parameter: no σ, and no confidence (not a confidence of 0)
    assert table["sigma"].isna().all() and table["mu_star_conf"].isna().all()
    assert (table["mu_star"] == table["mu"].abs()).all()
    assert np.isfinite(table["mu_star_share"]).all()
    # four trajectories have both spreads
    assert analysis["n_trajectories"].eq(4).all()
    assert np.isfinite(analysis["sigma"]).all() and np.isfinite(analysis["mu_star_conf"]).all()


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="even"):
        morris_design(levels=5)
    with pytest.raises(ValueError, match="trajectories"):
        morris_design(trajectories=0)
    with pytest.raises(ValueError, match="qualty"):
        morris_design(fixed={"qualty": 1})
    with pytest.raises(ValueError, match="quality"):
        morris_design(fixed={"quality": 4})
    with pytest.raises(ValueError, match="position"):
        path_cameras(5, ["start", "centre"])


# -- Sobol on a surrogate ---------------------------------------------------------------------
def test_surrogate_sobol_recovers_an_additive_function_of_two_inputs():
    rng = np.random.default_rng(0)
    X = rng.random((1500, 11))
    y = 4 * X[:, 6] + 2 * X[:, 7]          # S1 = ST: 16/20 and 4/20, the others 0
    model, r2 = fit_surrogate(X, y, seed=0, n_estimators=100)
    assert r2 > 0.95
    indices, pairs = sobol_on_model(model.predict, NAMES, base_samples=512, seed=0)
    s = indices.set_index("parameter")
    assert s.loc["x6", "S1"] == pytest.approx(0.8, abs=0.08)
    assert s.loc["x7", "S1"] == pytest.approx(0.2, abs=0.08)
    assert s.loc["x6", "ST"] == pytest.approx(0.8, abs=0.08)
    others = s.drop(index=["x6", "x7"])
    assert (others["ST"].abs() < 0.03).all() and (others["S1"].abs() < 0.03).all()
    assert (pairs["S2"].abs() < 0.1).all()


def test_the_most_interacting_pair_is_found():
    rng = np.random.default_rng(1)
    X = rng.random((2000, 11))
    y = X[:, 0] + X[:, 1] + 6 * (X[:, 2] - 0.5) * (X[:, 3] - 0.5)
    model, _ = fit_surrogate(X, y, seed=1, n_estimators=60)
    # S2 needs a larger design than S1 and ST: at N = 512 the pairs of x2 with inputs
    # that do nothing come out near 0.09 +- 0.07
    _, pairs = sobol_on_model(model.predict, NAMES, base_samples=2048, seed=1)
    ranked = pairs.sort_values("S2")
    best, second = ranked.iloc[-1], ranked.iloc[-2]
    assert (best["parameter_1"], best["parameter_2"]) == ("x2", "x3")
    # analytically 0.25 / (1/6 + 0.25) = 0.6; the forest smooths the saddle, so only a
    # clear lead is asserted
    assert best["S2"] > 0.1 and best["S2"] > 3 * second["S2"]
    assert best["S2"] > best["S2_conf"] and not second["S2"] > second["S2_conf"]


def test_noise_gives_a_poor_r2_and_unreliable_indices(study):
    rng = np.random.default_rng(2)
    X = rng.random((400, 11))
    _, r2 = fit_surrogate(X, rng.random(400), seed=0, n_estimators=50)
    assert r2 < 0.5
    samples, _ = study
    # the box's samples with the render cost replaced by noise: marked unreliable
    noisy = samples.copy()
    noisy["node_visits"] = rng.integers(1, 10**6, len(noisy))
    result = scene_sensitivity(noisy, objectives=["render_cost"], base_samples=64,
                               n_estimators=30)
    assert not result.surrogates["reliable"].any()
    assert not result.indices["reliable"].any() and not result.top_sets["reliable"].any()
    assert any("unreliable" in line for line in summary_lines(result.top_sets))


def test_scene_sensitivity_on_the_box(study):
    samples, _ = study
    positions = {"start": 0, "middle": 1, "end": 2}
    result = scene_sensitivity(samples, objectives=["render_cost"], positions=positions,
                               base_samples=128, n_estimators=50, seed=0)
    assert list(result.indices.columns) == list(INDEX_COLUMNS)
    assert list(result.pairs.columns) == list(PAIR_COLUMNS)
    assert list(result.top_sets.columns) == list(TOP_SET_COLUMNS)
    assert set(result.indices["position"]) == {"path", "start", "middle", "end"}
    path = result.indices[result.indices["position"] == "path"]
    assert set(path["parameter"]) == {*PARAMETER_NAMES, "camera"}
    # render_cost does not depend on compact or robust (the same tree, the same tests);
    # the forest's bootstrap may still split on them by chance, so near zero, not zero
    assert (result.indices.set_index("parameter").loc[["compact", "robust"], "ST"].abs()
            < 0.005).all()
    ranking = rank_parameters(result.indices, "box", "render_cost")
    assert sorted(ranking) == sorted(PARAMETER_NAMES)
    assert ranking[0] in result.top_sets.query("position == 'path'")["parameters"].item()
    # reproducible
    again = scene_sensitivity(samples, objectives=["render_cost"], positions=positions,
                              base_samples=128, n_estimators=50, seed=0)
    pd.testing.assert_frame_equal(result.indices, again.indices)
    assert len(summary_lines(result.top_sets)) == 1
    assert top_pairs(result.pairs, n=2)["significant"].all()
    top = top_pairs(result.pairs.assign(significant=True), n=2)
    path_pairs = result.pairs[result.pairs["position"] == "path"]
    assert list(top["S2"]) == sorted(path_pairs["S2"], reverse=True)[:2]
    # without S2 (the reduced searches' ranking): the same ST from the same base matrices,
    # on half the design; no pairs.  (S1 moves within its noise: SALib centres the outputs
    # on the mean of the whole design, which the BA matrices are no longer part of, and
    # the S1 estimator is not shift-invariant; ST is.  The bootstrap draws other resamples.)
    first = scene_sensitivity(samples, objectives=["render_cost"], positions=positions,
                              base_samples=128, n_estimators=50, seed=0, second_order=False)
    assert first.pairs.empty and list(first.pairs.columns) == list(PAIR_COLUMNS)
    np.testing.assert_allclose(first.indices["ST"], result.indices["ST"], atol=1e-12)
    assert (np.abs(first.indices["S1"] - result.indices["S1"])
            <= result.indices["S1_conf"] + 1e-12).all()
    assert np.isfinite(first.indices[["S1_conf", "ST_conf"]]).all().all()
    assert rank_parameters(first.indices, "box", "render_cost") == ranking


def test_the_gain_target_sees_only_improvements_over_the_recommended(study):
    samples, _ = study
    data = surrogate_samples(samples, "render_cost")
    # the recommended configuration's own value on each sample's camera
    rec = samples[samples["trajectory"] == -1].set_index("camera")["value"]
    assert np.array_equal(data["recommended_value"], rec.loc[data["camera"]].to_numpy())
    result = scene_sensitivity(samples, objectives=["render_cost"], target="gain",
                               base_samples=64, n_estimators=30)
    assert set(result.indices["target"]) == {"gain"}
    with pytest.raises(ValueError, match="target"):
        scene_sensitivity(samples, objectives=["render_cost"], target="ratio")
    # where nothing beats the recommended configuration the model is constant: no input
    # carries variance (rather than SALib's 0 / 0)
    indices, pairs = sobol_on_model(lambda x: np.zeros(len(x)), NAMES, base_samples=16)
    assert (indices[["S1", "ST"]] == 0).all().all() and (pairs["S2"] == 0).all()


def test_surrogate_samples_are_one_per_camera_and_configuration(study):
    samples, _ = study
    both = pd.concat([samples, samples], ignore_index=True)    # e.g. two objectives' rows
    data = surrogate_samples(both, "render_cost")
    assert len(data) == unique_configurations(samples)
    assert data[[f"u_{n}" for n in PARAMETER_NAMES]].to_numpy().min() > 0


def test_snapping_is_encode_of_decode():
    rng = np.random.default_rng(4)
    points = rng.random((3000, 11))
    points[:500] = np.round(points[:500] * 6) / 6          # on and near cell boundaries
    points[500:600, 0] = 0.1                               # Morton
    points[600:700, 4], points[600:700, 5] = 0.9, 0.1      # minLeafSize > maxLeafSize
    expected = np.stack([encode(decode(u)) for u in points])
    assert np.allclose(snap_points(points), expected, rtol=0, atol=1e-12)


def test_snapping_canonicalises_morton_points():
    u = np.full((1, 11), 0.3)
    u[0, 0] = 0.1                                          # quality 1: Morton
    v = u.copy()
    v[0, 3] = 0.9                                          # another sahBlockSize
    v[0, 6] = 0.95                                         # another travcost
    assert np.array_equal(snap_points(u), snap_points(v))


def test_top_sets_carry_ninety_percent_of_the_total_order_variance():
    rows = [{"scene": "s", "objective": "render_cost", "position": p, "camera": c,
             "parameter": name, "S1": 0.0, "S1_conf": 0.0, "ST": st, "ST_conf": 0.0,
             "r2": 0.9, "reliable": True, "n_samples": 100, "target": "log"}
            for p, c, values in (("start", 0, {"maxLeafSize": 0.6, "quality": 0.3}),
                                 ("end", 4, {"maxLeafSize": 0.5, "static": 0.45}),
                                 ("path", None, {"maxLeafSize": 0.6, "quality": 0.3,
                                                 "camera": 5.0}))
            for name in [*PARAMETER_NAMES, *(["camera"] if p == "path" else [])]
            for st in [values.get(name, 0.1 / 9 if name not in values else 0)]]
    indices = pd.DataFrame(rows)
    sets = top_sets(indices).set_index("position")
    assert sets.loc["start", "parameters"] == "maxLeafSize,quality"
    assert sets.loc["end", "parameters"] == "maxLeafSize,static"
    # the camera of the path analysis is not a parameter
    assert sets.loc["path", "parameters"] == "maxLeafSize,quality"
    change = path_changes(top_sets(indices)).iloc[0]
    assert change["stable"] == "maxLeafSize" and change["changes"]
    assert set(change["varying"].split(",")) == {"quality", "static"}
    (line,) = summary_lines(top_sets(indices))
    assert "maxLeafSize, quality" in line and "varying" in line


# -- figures -------------------------------------------------------------------------------------
def test_the_figures_are_written(study, tmp_path):
    samples, analysis = study
    result = scene_sensitivity(samples, objectives=["render_cost"],
                               positions={"start": 0, "middle": 1, "end": 2},
                               base_samples=64, n_estimators=30)
    figures = {
        "heatmap.png": draw_morris_heatmap(analysis, "render_cost"),
        "path.png": draw_importance_path(result.indices, "render_cost"),
        "path_morris.pdf": draw_importance_path(analysis, "render_cost", value="mu_star"),
        "pairs.svg": draw_interactions(result.pairs, "render_cost", top=4),
    }
    heat = figures["heatmap.png"].matrices["mu_star"]
    assert np.nanmax(heat) == 1.0                           # relative to the largest μ*
    for name, fig in figures.items():
        (path,) = save_figure(fig, [tmp_path / name])
        assert path.stat().st_size > 1000
    with pytest.raises(ValueError, match="objective"):
        draw_morris_heatmap(analysis, "total_time")
    # seven scenes' pairs: a grid of three panels per row, one panel per scene, in order
    pairs = pd.concat([result.pairs.assign(scene=f"s{i}") for i in range(7)])
    fig = draw_interactions(pairs, "render_cost", top=4, scenes=[f"s{i}" for i in range(7)])
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title().split(" ")[0] for ax in shown] == [f"s{i}" for i in range(7)]
    assert len({round(ax.get_position().x0, 3) for ax in shown}) == 3
    assert all(len(ax.patches) == 4 for ax in shown)
