"""Studies 2-4 and the ``bvhtune tradeoff`` commands on real baselines: two real scenes
(CornellBox-Original and CornellBox-Sphere, read by trimesh), four cameras each, 12-iteration
Nelder-Mead searches measured by the real renderer at 16 x 12 pixels through the measurement
cache.  Cost assertions use ``render_cost`` (node visits + triangle tests), which is
deterministic; the timing objective is only checked for structure, never for values."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED, BuildConfig
from bvhtune.cli.main import main
from bvhtune.evaluate.measure import CachedRenderMeasure, trace_settings
from bvhtune.evaluate.protocol import best_configurations, load_traces, make_splits, run_protocol
from bvhtune.evaluate.tradeoff.hybrid_run import run_hybrid_paths, summarise_hybrid_run
from bvhtune.evaluate.tradeoff.model_size import (
    run_model_size,
    subsample_training,
    summarise_model_size,
)
from bvhtune.evaluate.tradeoff.repeats import (
    path_cameras,
    repeat_stability,
    summarise_repeats,
    top_configurations,
)
from bvhtune.scene import camera_path, load_scene, write_cameras
from bvhtune.tune.baseline import camera_seed, run_baseline, trace_search_seeds
from bvhtune.tune.nelder_mead import NelderMeadTuner
from bvhtune.tune.objectives import objective_value
from bvhtune.tune.space import config_key
from bvhtune.tune.store import MeasurementSettings, iter_trace_files

SCENES = ("CornellBox-Original", "CornellBox-Sphere")
N_CAMERAS = 4
ITERATIONS = 12
SMALL_RBF = {"n_features": 12, "n_epochs": 3}


@pytest.fixture(scope="module")
def baseline(tmp_path_factory, mesh_dir):
    out = tmp_path_factory.mktemp("tradeoff")
    scene_paths, camera_paths = {}, {}
    for name in SCENES:
        path = mesh_dir / f"{name}.obj"
        scene = load_scene(path)
        cameras = out / f"{scene.name}_cameras.csv"
        write_cameras(camera_path(scene, N_CAMERAS), cameras)
        run_baseline(path, cameras, out, objectives=("render_cost", "render_time"),
                     iterations=ITERATIONS, seed=0,
                     settings=MeasurementSettings(width=16, height=12), writer="test-tune")
        scene_paths[scene.name], camera_paths[scene.name] = path, cameras
    traces, recommended, paths = load_traces(out / "traces")
    return SimpleNamespace(out=out, traces=traces, recommended=recommended,
                           settings=trace_settings(paths), scene_paths=scene_paths,
                           camera_paths=camera_paths)


def _measure(baseline, writer="test"):
    return CachedRenderMeasure(baseline.scene_paths, baseline.camera_paths, baseline.settings,
                               baseline.out / "cache", writer=writer)


# -- study 2: the hybrid tuner along the camera paths ----------------------------------------
@pytest.fixture(scope="module")
def hybrid(baseline):
    measure = _measure(baseline, "test-hybrid")
    try:
        result = run_hybrid_paths(baseline.traces, baseline.recommended, measure,
                                  objectives=["render_cost"], epsilons=[0.5, 1.0], runs=1,
                                  seed=3, rbf_params=SMALL_RBF)
    finally:
        measure.close()
    return result


def test_hybrid_run_visits_every_camera_of_every_path_in_order(hybrid):
    t = hybrid.table
    # 2 scenes x 4 cameras x ε in {0 (always added), 0.5, 1} x 2 starts x 2 predictors
    assert len(t) == 2 * N_CAMERAS * 3 * 2 * 2 == hybrid.n_steps
    for _, run in t.groupby(["scene", "start", "predictor", "epsilon", "run"]):
        assert run["path_position"].tolist() == list(range(N_CAMERAS))
        assert run["camera"].tolist() == sorted(run["camera"])
        np.testing.assert_allclose(run["path_hybrid_time"], np.cumsum(run["hybrid_time"]))
    assert set(t.loc[t["epsilon"] == 1.0, "mode"]) == {"explore"}
    assert set(t.loc[t["epsilon"] == 0.0, "mode"]) == {"exploit"}
    assert (t["n_frames"] == ITERATIONS).all()
    assert np.isfinite(t[["hybrid_time", "kept_value", "extrapolated_time"]].to_numpy()).all()


def test_starts_and_predictors_share_their_random_choices(hybrid):
    """Common random numbers: one scene, ε and run explore the same cameras with the same
    searches whatever the start and the predictor."""
    t = hybrid.table
    for _, group in t.groupby(["scene", "epsilon", "run"]):
        modes = {k: tuple(g["mode"]) for k, g in group.groupby(["start", "predictor"])}
        seeds = {k: tuple(g["search_seed"].fillna(-1)) for k, g in group.groupby(["start", "predictor"])}
        assert len(set(modes.values())) == 1 and len(set(seeds.values())) == 1
        explored = group[group["mode"] == "explore"]
        for _, same in explored.groupby("camera"):
            assert same["hybrid_time"].nunique() == 1  # the same search, the same frames


def test_an_exploration_is_charged_its_searchs_frames(hybrid, baseline):
    """Replays one exploration's Nelder-Mead search from its recorded seed with the cached
    measurements: its N values sum to the camera's hybrid time, its best is what is kept."""
    t = hybrid.table
    row = t[(t["mode"] == "explore") & (t["start"] == "empty")].iloc[0]
    measure = _measure(baseline, "test-replay")
    try:
        search = NelderMeadTuner(seed=int(row["search_seed"]))
        values = []
        for _ in range(ITERATIONS):
            config = search.ask()
            value = objective_value("render_cost", measure(row["scene"], int(row["camera"]), config))
            search.tell(value)
            values.append(value)
        assert measure.n_rendered == 0  # every configuration is in the cache already
    finally:
        measure.close()
    assert row["hybrid_time"] == pytest.approx(sum(values))
    assert row["kept_value"] == min(values)
    assert row["kept_config_key"] == config_key(search.best_config)
    # the search starts at the recommended configuration, so it keeps nothing worse
    assert row["kept_value"] <= row["recommended_time"] / ITERATIONS


def test_explorations_given_the_baseline_seeds_repeat_the_baseline_searches(baseline, hybrid):
    """Common random numbers with pure search: an exploration runs the camera's baseline
    search again (same seed, same start, values from the cache), so it costs exactly the
    search's time and keeps its best; ε = 1 is pure search.  The choices between the modes
    are the tuner's own draws, the same as without the seeds."""
    seeds = trace_search_seeds(iter_trace_files(baseline.out / "traces"))
    assert len(seeds) == len(SCENES) * N_CAMERAS * 2  # two objectives
    for (scene, objective, camera), seed in seeds.items():
        expected = camera_seed(0, camera)
        assert (seed.entropy, seed.spawn_key) == (expected.entropy, expected.spawn_key)
    measure = _measure(baseline, "test-crn")
    try:
        crn = run_hybrid_paths(baseline.traces, baseline.recommended, measure,
                               objectives=["render_cost"], epsilons=[0.5, 1.0], runs=1,
                               seed=3, rbf_params=SMALL_RBF, search_seeds=seeds)
    finally:
        measure.close()
    t = crn.table
    explored = t[t["mode"] == "explore"]
    assert len(explored) and (explored["search"] == "baseline").all()
    assert explored["search_seed"].isna().all()
    assert t.loc[t["mode"] == "exploit", "search"].isna().all()
    assert (explored["hybrid_time"] == explored["search_time"]).all()
    assert (explored["kept_value"] == explored["roofline_value"]).all()
    assert (explored["rendered"] == 0).all()  # the baseline measured every configuration
    ones = t[t["epsilon"] == 1.0]
    assert (ones["path_hybrid_time"] == ones["path_search_time"]).all()
    key = ["scene", "start", "predictor", "epsilon", "camera"]
    mine, drawn = t.set_index(key).sort_index(), hybrid.table.set_index(key).sort_index()
    assert (mine["mode"] == drawn["mode"]).all()
    assert set(drawn.loc[drawn["mode"] == "explore", "search"]) == {"drawn"}
    # exploitation alone (ε = 0) never searches: the same run either way
    pd.testing.assert_frame_equal(
        t[t["epsilon"] == 0.0].drop(columns="rendered").reset_index(drop=True),
        hybrid.table[hybrid.table["epsilon"] == 0.0].drop(columns="rendered")
        .reset_index(drop=True))


def test_search_seeds_skip_reduced_searches_and_name_a_bad_seed(baseline, tmp_path):
    path = next(iter(iter_trace_files(baseline.out / "traces")))
    document = json.loads(path.read_text())
    reduced = dict(document, run={**document["run"], "parameters": ["quality"], "k": 1})
    (tmp_path / "reduced.json").write_text(json.dumps(reduced))
    assert trace_search_seeds([tmp_path / "reduced.json"]) == {}
    other = dict(document, run={**document["run"], "start": {"quality": 1}})
    (tmp_path / "other.json").write_text(json.dumps(other))
    assert trace_search_seeds([tmp_path / "other.json"]) == {}
    bad = dict(document, run={**document["run"], "seed": "zero"})
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(ValueError, match=r"bad\.json: run\.seed 'zero'"):
        trace_search_seeds([tmp_path / "bad.json"])


def test_empty_models_exploit_the_recommended_configuration(hybrid):
    t = hybrid.table
    empty = t[(t["start"] == "empty") & (t["epsilon"] == 0.0)]
    assert (empty["kept_config_key"] == config_key(RECOMMENDED)).all()
    np.testing.assert_array_equal(empty["hybrid_time"], empty["recommended_time"])


def test_the_warm_start_knows_only_the_other_scenes(hybrid, baseline):
    """Exploiting the warm-started table without exploring returns a configuration some
    other scene's search judged best."""
    best = best_configurations(baseline.traces, "render_cost")
    keys = {s: {config_key(BuildConfig.from_dict({n: r[n] for n in PARAMETER_NAMES}))
                for r in g.to_dict("records")} for s, g in best.groupby("scene")}
    t = hybrid.table
    warm = t[(t["start"] == "warm") & (t["predictor"] == "nearest") & (t["epsilon"] == 0.0)]
    for row in warm.itertuples(index=False):
        other = set().union(*(keys[s] for s in keys if s != row.scene))
        assert row.kept_config_key in other


def test_extrapolation_mixes_search_and_the_exploit_only_run(hybrid):
    t = hybrid.table
    exploit = t[t["epsilon"] == 0.0].set_index(["scene", "start", "predictor", "camera"])
    for row in t[t["epsilon"] == 0.5].itertuples(index=False):
        c0 = exploit.loc[(row.scene, row.start, row.predictor, row.camera), "hybrid_time"]
        assert row.extrapolated_time == pytest.approx(0.5 * row.search_time + 0.5 * c0)


def test_hybrid_summary_totals_and_ratios(hybrid):
    t = hybrid.table
    s = summarise_hybrid_run(t)
    assert set(s["scene"]) == {*SCENES, "all"}
    for row in s[s["scene"] != "all"].itertuples(index=False):
        part = t[(t["scene"] == row.scene) & (t["start"] == row.start)
                 & (t["predictor"] == row.predictor) & (t["epsilon"] == row.epsilon)]
        assert row.hybrid_time == pytest.approx(part["hybrid_time"].sum())
        assert row.hybrid_over_search == pytest.approx(row.hybrid_time / row.search_time)
    pooled = s[s["scene"] == "all"].set_index(["start", "predictor", "epsilon"])
    per_scene = s[s["scene"] != "all"].groupby(["start", "predictor", "epsilon"])[
        "hybrid_time"].sum()
    np.testing.assert_allclose(pooled.loc[per_scene.index, "hybrid_time"], per_scene)


def test_a_repeated_run_renders_nothing(baseline, hybrid):
    measure = _measure(baseline, "test-again")
    try:
        again = run_hybrid_paths(baseline.traces, baseline.recommended, measure,
                                 objectives=["render_cost"], epsilons=[0.5, 1.0], runs=1,
                                 seed=3, rbf_params=SMALL_RBF)
    finally:
        measure.close()
    assert again.n_rendered == 0 and measure.n_cached == again.n_measurements > 0
    assert (again.table["rendered"] == 0).all() and hybrid.table["rendered"].sum() > 0
    pd.testing.assert_frame_equal(again.table.drop(columns="rendered"),
                                  hybrid.table.drop(columns="rendered"))


def test_hybrid_run_input_errors(baseline):
    with pytest.raises(ValueError, match="not in the traces"):
        run_hybrid_paths(baseline.traces, baseline.recommended, None, scenes=["nowhere"])
    with pytest.raises(ValueError, match="epsilon"):
        run_hybrid_paths(baseline.traces, baseline.recommended, None, epsilons=[2.0])
    one = baseline.traces[baseline.traces["scene"] == SCENES[0]]
    with pytest.raises(ValueError, match="other scenes"):
        run_hybrid_paths(one, baseline.recommended, None, starts=["warm"])
    with pytest.raises(ValueError, match="predictors must be among"):
        run_hybrid_paths(baseline.traces, baseline.recommended, None, predictors=["oracle"])


def test_the_run_offers_exactly_the_models_the_hybrid_tuner_exploits():
    """The run and its CLI check predictors against the evaluation's PREDICTORS (light to
    import); the tuner checks them against its own EXPLOIT_MODELS: the two must agree."""
    from bvhtune.evaluate.protocol import PREDICTORS
    from bvhtune.predict.hybrid import EXPLOIT_MODELS

    assert tuple(PREDICTORS) == tuple(EXPLOIT_MODELS)


# -- study 3: model size -------------------------------------------------------------------
def test_table_subsampling_is_nested_and_keeps_one_camera_per_scene(baseline):
    cameras = baseline.traces.loc[:, ["scene", "camera"]].drop_duplicates()
    splits = make_splits(cameras, 2, 0.75, seed=1)
    previous = None
    for fraction in (0.1, 0.5, 1.0):
        sub = subsample_training(splits, fraction, seed=4)
        pd.testing.assert_frame_equal(sub[sub["role"] == "validation"],
                                      splits[splits["role"] == "validation"])
        train = sub[sub["role"] == "train"]
        per_scene = train.groupby(["split", "scene"]).size()
        expected = max(1, round(fraction * 3))  # 3 of the 4 cameras train
        assert (per_scene == expected).all()
        keys = set(map(tuple, train[["split", "scene", "camera"]].to_numpy().tolist()))
        if previous is not None:
            assert previous <= keys
        previous = keys
    with pytest.raises(ValueError, match="table fractions"):
        subsample_training(splits, 0.0)


def test_model_size_variants_reproduce_the_protocol_and_grow(baseline):
    cameras = baseline.traces.loc[:, ["scene", "camera"]].drop_duplicates()
    splits = make_splits(cameras, 2, 0.75, seed=1)
    measure = _measure(baseline, "test-size")
    try:
        result = run_model_size(baseline.traces, baseline.recommended, splits, measure,
                                objectives=["render_cost"], rbf_features=[6, 12],
                                table_fractions=[0.3, 1.0], rbf_params=SMALL_RBF)
        # every prediction not in the traces went through the cache or the renderer
        assert measure.n_rendered + measure.n_cached == result.n_measured > 0
        reference = run_protocol(baseline.traces, baseline.recommended, splits,
                                 objectives=["render_cost"], measure=measure,
                                 rbf_params=SMALL_RBF)
    finally:
        measure.close()
    m = result.metrics
    for predictor, variant in (("rbf", m["n_features"] == 12), ("nearest", m["n_features"].isna())):
        mine = m[(m["predictor"] == predictor) & variant & (m["table_fraction"] == 1.0)]
        ref = reference.predictions[reference.predictions["predictor"] == predictor]
        order = ["scene", "split", "camera"]
        assert mine.sort_values(order)["config_key"].tolist() == \
            ref.sort_values(order)["config_key"].tolist()
    models = result.models
    rbf = models[(models["predictor"] == "rbf") & (models["table_fraction"] == 1.0)]
    by_features = rbf.groupby("n_features")["memory_bytes"].median()
    assert by_features.loc[12] > by_features.loc[6]
    nn = models[models["predictor"] == "nearest"].groupby("table_fraction")
    assert nn["entries"].max().loc[0.3] == 2 * 1 < nn["entries"].max().loc[1.0] == 2 * 3
    assert nn["memory_bytes"].max().loc[0.3] < nn["memory_bytes"].max().loc[1.0]
    assert (models["query_s"] > 0).all()
    assert np.isfinite(models[["geomean_roofline_fraction",
                               "geomean_speedup_over_search"]].to_numpy(dtype=float)).all()
    summary = summarise_model_size(models, m)
    # variants: rbf 6, rbf 12 (full), rbf 12 at 0.3, nearest at 0.3 and 1 -> x (2 scenes + all)
    assert len(summary) == 5 * 3
    assert (summary.groupby("scene")["n_predictions"].sum().drop("all") > 0).all()


# -- study 4: repeats ----------------------------------------------------------------------
def test_path_cameras_are_spread_along_the_path():
    assert path_cameras(range(10), 1) == [5]
    assert path_cameras(range(10), 3) == [0, 4, 9]  # round(4.5) is 4: numpy rounds to even
    assert path_cameras(range(4), 9) == [0, 1, 2, 3]


def test_top_configurations_are_the_searchs_best_distinct_ones(baseline):
    top = top_configurations(baseline.traces, SCENES[1], 2, "render_cost", 5)
    assert top["rank"].tolist() == list(range(len(top))) and 2 <= len(top) <= 5
    assert top["config_key"].is_unique
    assert top["search_value"].is_monotonic_increasing
    search = baseline.traces[(baseline.traces["scene"] == SCENES[1])
                             & (baseline.traces["camera"] == 2)
                             & (baseline.traces["objective"] == "render_cost")]
    assert top["search_value"].iloc[0] == search["value"].min()


def test_stability_metrics_by_hand():
    """Three configurations, two trials, three repeats; values chosen so every metric is known."""
    candidates = pd.DataFrame({"scene": "s", "camera": 0, "objective": "render_time",
                               "rank": [0, 1, 2], "config_key": ["a", "b", "c"],
                               "search_value": [1.0, 2.0, 3.0]})
    renders = {  # (trial, config) -> three render repeats
        (0, "a"): [5.0, 1.0, 1.0], (0, "b"): [2.0, 2.0, 2.0], (0, "c"): [3.0, 3.0, 3.0],
        (1, "a"): [1.0, 1.0, 1.0], (1, "b"): [2.0, 2.0, 2.0], (1, "c"): [0.5, 9.0, 9.0],
    }
    raw = pd.DataFrame([{"scene": "s", "camera": 0, "trial": t, "order": 0, "config_key": k,
                         "repeat": r, "build_s": 0.25, "render_s": v}
                        for (t, k), values in renders.items() for r, v in enumerate(values)])
    stability, retest = repeat_stability(raw, candidates, [1, 3])
    s = stability.set_index(["repeats", "trial"])
    # one repeat: trial 0 values (5, 2, 3): the best is b; trial 1 (1, 2, 0.5): c
    assert not s.loc[(1, 0), "best_stays_best"] and not s.loc[(1, 1), "best_stays_best"]
    assert s.loc[(1, 0), "kendall_tau_vs_search"] == pytest.approx(-1 / 3)
    # three repeats (medians): trial 0 (1, 2, 3), trial 1 (1, 2, 9): the search's order
    assert s.loc[(3, 0), "best_stays_best"] and s.loc[(3, 1), "best_stays_best"]
    assert s.loc[(3, 0), "kendall_tau_vs_search"] == pytest.approx(1.0)
    # cost: r builds (0.25 s) and r renders per configuration
    assert s.loc[(1, 0), "cost_s"] == pytest.approx(3 * 0.25 + 5 + 2 + 3)
    assert s.loc[(3, 1), "cost_s"] == pytest.approx(9 * 0.25 + 3 + 6 + 18.5)
    assert s.loc[(3, 1), "ratio_to_search"] == pytest.approx(1.0)  # median of 1, 1, 3
    r = retest.set_index("repeats")
    assert not r.loc[1, "retest_same_best"] and r.loc[3, "retest_same_best"]
    assert r.loc[3, "retest_tau"] == pytest.approx(1.0)
    summary = summarise_repeats(stability, retest)
    pooled = summary[summary["scene"] == "all"].set_index("repeats")
    assert pooled.loc[1, "best_stays_best"] == 0.0 and pooled.loc[3, "best_stays_best"] == 1.0
    assert pooled.loc[1, "relative_cost"] == 1.0
    with pytest.raises(ValueError, match="5 repeats asked for"):
        repeat_stability(raw, candidates, [5])
    # render_cost (the deterministic twin) is the counters: without them in the raw table
    # it cannot be valued; with them every repeat gives the count, so R changes nothing
    with pytest.raises(ValueError, match="needs the counters"):
        repeat_stability(raw, candidates.assign(objective="render_cost"), [1])
    keys = sorted(raw["config_key"].unique())
    counted = raw.assign(node_visits=raw["config_key"].map({k: 10 * i for i, k in enumerate(keys)}),
                         triangle_tests=1)
    cost, _ = repeat_stability(counted, candidates.assign(objective="render_cost"), [1, 3])
    first = candidates.sort_values("rank")["config_key"].iloc[0]
    stays = keys.index(first) == 0  # the lowest count is the first key's
    assert (cost["best_stays_best"] == stays).all()
    assert cost.groupby("trial")["kendall_tau_vs_search"].nunique().eq(1).all()


# -- the command line: every study and figure from real files ---------------------------------
def test_tradeoff_commands_end_to_end(baseline, tmp_path, capsys):
    out, b = tmp_path, baseline
    traces = str(b.out / "traces")
    scene_path = str(next(iter(b.scene_paths.values())).parent / "{scene}.obj")
    cameras_path = str(b.out / "{scene}_cameras.csv")
    rendering = ["--traces", traces, "--scene-path", scene_path, "--cameras-path", cameras_path]
    rbf = ["--rbf-features", "12", "--epochs", "3"]
    # without a camera table the evaluation's drift probe has no camera: refused up front
    assert main(["evaluate", "--traces", traces, "--drift", str(out / "no.csv"),
                 "--out", str(out / "no")]) == 2
    assert "--drift needs --cameras-path" in capsys.readouterr().err
    assert not (out / "no.csv").exists()
    assert main(["evaluate", *rendering, "--splits", "2", "--train-fraction", "0.75",
                 "--objectives", "render_time", "--cache", str(b.out / "cache"), *rbf,
                 "--out", str(out / "evaluation"),
                 "--drift", str(out / "drift" / "evaluate.csv"), "--drift-repeats", "1"]) == 0
    assert main(["tradeoff", "hybrid-run", *rendering, "--cache", str(b.out / "cache"),
                 "--objectives", "render_time", "--epsilons", "0", "1", "--predictors",
                 "nearest", *rbf, "--out", str(out / "t"),
                 "--drift", str(out / "drift" / "hybrid.csv"), "--drift-repeats", "1"]) == 0
    assert main(["tradeoff", "frontier", "--evaluation", str(out / "evaluation"),
                 "--hybrid-run", str(out / "t" / "hybrid_run.csv"), "--caps", "5", "80",
                 "--out", str(out / "t")]) == 0
    assert main(["tradeoff", "model-size", *rendering, "--cache", str(b.out / "cache"),
                 "--splits", str(out / "evaluation" / "splits.csv"), "--objectives",
                 "render_time", "--features", "6", "12", "--table-fractions", "0.5", "1",
                 *rbf, "--out", str(out / "t"),
                 "--drift", str(out / "drift" / "model_size.csv"), "--drift-repeats", "1"]) == 0
    assert main(["tradeoff", "repeats", *rendering, "--objectives", "render_time",
                 "--scenes", SCENES[0], "--top-k", "3", "--repeats", "1", "2", "--trials",
                 "2", "--out", str(out / "t"), "--drift", str(out / "drift" / "repeats.csv"),
                 "--drift-repeats", "1"]) == 0
    t = out / "t"
    # the command's explorations repeat the baseline searches: ε = 1 is pure search
    run = pd.read_csv(t / "hybrid_run.csv")
    ones = run[run["epsilon"] == 1.0]
    assert len(ones) and set(ones["search"]) == {"baseline"}
    assert (ones["hybrid_time"] == ones["search_time"]).all()
    # issue 15: each measuring study's drift (a study that rendered nothing has none)
    for name, job in (("evaluate", "evaluate"), ("hybrid", "tradeoff_hybrid_run"),
                      ("model_size", "tradeoff_model_size"), ("repeats", "tradeoff_repeats")):
        drift = pd.read_csv(out / "drift" / f"{name}.csv")
        assert set(drift["job"]) <= {job}, name
        if len(drift):
            assert list(drift["objective"]) == ["render_time"], name
            assert set(drift["camera"]) == {0} and set(drift["scene"]) <= set(SCENES), name
    assert len(pd.read_csv(out / "drift" / "repeats.csv")) == 1  # it always measures
    # the evaluation probes only when it renders a prediction
    meta = json.loads((out / "evaluation" / "evaluation.json").read_text())
    assert len(pd.read_csv(out / "drift" / "evaluate.csv")) == (1 if meta["rendered"] else 0)
    frontier = pd.read_csv(t / "frontier_summary.csv")
    caps = set(frontier.loc[frontier["strategy"] == "search", "iterations"])
    assert caps == {5, ITERATIONS}  # 80 exceeds the searches' 12 iterations
    assert {"recommended", "prediction", "search", "hybrid_extrapolated",
            "hybrid_run"} == set(frontier["strategy"])
    assert np.isfinite(frontier[["geomean_roofline_fraction", "geomean_overhead"]]).all().all()
    raw = pd.read_csv(t / "repeats_raw.csv")
    meta = json.loads((t / "repeats.json").read_text())
    assert len(raw) == meta["measurements"] * 2 and set(raw["scene"]) == {SCENES[0]}
    assert meta["environment_before"]["cpu_count"] >= 1
    capsys.readouterr()
    for figure, table in (("frontier", "frontier_summary"), ("hybrid-run", "hybrid_run_summary"),
                          ("model-size", "model_size_summary"), ("repeats", "repeats_summary")):
        files = [str(t / f"{table}.png"), str(t / f"{table}.pdf")]
        assert main(["tradeoff", "plot", figure, "--table", str(t / f"{table}.csv"),
                     "--out", *files]) == 0
        for name in files:
            assert (t / name).stat().st_size > 1000
    # a wrong table for a figure is a clear error, not a traceback
    assert main(["tradeoff", "plot", "repeats", "--table", str(t / "frontier_summary.csv"),
                 "--out", str(t / "x.png")]) == 2
    assert "repeats summary table lacks" in capsys.readouterr().err


def test_the_studies_take_their_states_from_the_indicator_tables(baseline, tmp_path, capsys):
    b = baseline
    for scene, path in b.scene_paths.items():
        assert main(["indicators", "--scene", str(path), "--cameras",
                     str(b.out / f"{scene}_cameras.csv"),
                     "--out", str(tmp_path / f"{scene}_indicators.csv")]) == 0
    scene = sorted(b.scene_paths)[0]
    stale = pd.read_csv(tmp_path / f"{scene}_indicators.csv")
    stale.loc[1, "vertical_fov"] += 5.0
    stale.to_csv(tmp_path / f"{scene}_indicators.csv", index=False)
    capsys.readouterr()
    rendering = ["--traces", str(b.out / "traces"),
                 "--scene-path", str(next(iter(b.scene_paths.values())).parent / "{scene}.obj"),
                 "--cameras-path", str(b.out / "{scene}_cameras.csv"),
                 "--indicators", str(tmp_path / "{scene}_indicators.csv")]
    assert main(["tradeoff", "hybrid-run", *rendering, "--objectives", "render_time",
                 "--epsilons", "0", "--predictors", "nearest", "--out", str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err
    assert f"{scene}_indicators.csv" in err and "camera 1: vertical_fov" in err
