"""The §5.2.1 protocol on synthetic traces in the tidy trace-table schema."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED, BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.evaluate.protocol import (
    best_configurations,
    make_splits,
    objective_values,
    run_protocol,
    state_columns,
)
from bvhtune.scene.indicators import INDICATOR_NAMES
from bvhtune.tune.baseline import trace_columns
from bvhtune.tune.objectives import objective_value
from bvhtune.tune.space import config_key, decode, encode

SCENES = ("alpha", "beta")
N_CAMERAS = 10
INFEASIBLE = RECOMMENDED.replace(maxDepth=2)  # "depth limit reached" on every camera here


class World:
    """Deterministic measurements of a configuration on a camera: the cost is lowest at the
    configuration the camera's state points to (its first 11 normalised indicators)."""

    def __init__(self, seed=0, twins=True):
        rng = np.random.default_rng(seed)
        self.states = {}
        for s, scene in enumerate(SCENES):
            for camera in range(N_CAMERAS):
                if camera % 2 == 0 or not twins:
                    state = rng.random(17)
                else:  # odd cameras are near twins of the even camera before them
                    state = np.clip(self.states[(scene, camera - 1)] + 1e-3, 0, 1)
                self.states[(scene, camera)] = state
        self.calls = []

    def target(self, scene, camera) -> np.ndarray:
        """The unit-cube point of the camera's best configuration: buildable (maxDepth >= 33)
        and exactly representable (a canonical configuration's encoding)."""
        target = self.states[(scene, camera)][:11].copy()
        target[2] = 0.5 + 0.5 * target[2]
        return encode(decode(target))

    def own_best(self, scene, camera) -> BuildConfig:
        return decode(self.target(scene, camera))

    def measurement(self, scene, camera, config):
        if config.maxDepth < 4:
            raise EmbreeBuildError("depth limit reached")
        target = self.target(scene, camera)
        cost = 1000.0 * (1.0 + float(np.sum((encode(config) - target) ** 2)))
        return {"build_s": 0.001 * (1 + config.quality), "render_s": cost * 1e-5,
                "node_visits": int(cost), "triangle_tests": int(cost) // 2, "rays": 256}

    def __call__(self, scene, camera, config):
        self.calls.append((scene, camera, config_key(config)))
        return self.measurement(scene, camera, config)


def _generic_configs():
    rng = np.random.default_rng(99)
    return [decode(rng.random(11)) for _ in range(4)]


def synthetic_traces(world: World, objectives=("render_cost", "render_time"), twins=True):
    """Searches of 7 iterations per camera and objective: the recommended configuration,
    three shared ones, one infeasible, the twin camera's best (or, with ``twins=False``, a
    fourth shared one) and the camera's own best.  Use ``twins=False`` with
    ``World(twins=False)``, where no two cameras are near each other."""
    columns = trace_columns()
    rows, recommended = [], []
    generic = _generic_configs()
    for (scene, camera), state in world.states.items():
        twin = camera + 1 if camera % 2 == 0 else camera - 1
        visits = [RECOMMENDED, *generic[:3], INFEASIBLE,
                  world.own_best(scene, twin) if twins else generic[3],
                  world.own_best(scene, camera)]
        indicators = {name: 10.0 * state[i] for i, name in enumerate(INDICATOR_NAMES)}
        indicators.update({f"norm_{name}": state[i] for i, name in enumerate(INDICATOR_NAMES)})
        for objective in objectives:
            best = np.inf
            for iteration, config in enumerate([RECOMMENDED] + visits[1:]):
                row = {"scene": scene, "camera": camera, "objective": objective,
                       "iteration": iteration, **config.to_dict(), **indicators}
                try:
                    m = world.measurement(scene, camera, config)
                except EmbreeBuildError:
                    row.update(feasible=False, build_s=np.nan, render_s=np.nan,
                               node_visits=pd.NA, triangle_tests=pd.NA, rays=pd.NA,
                               value=np.nan)
                else:
                    value = objective_value(objective, m)
                    best = min(best, value)
                    row.update(feasible=True, value=value, **m)
                row["best_value"] = best
                rows.append(row)
            rec = dict(rows[-len(visits)])
            rec["iteration"] = -1
            recommended.append(rec)
    traces = pd.DataFrame(rows, columns=columns)
    for name in ("node_visits", "triangle_tests", "rays"):
        traces[name] = traces[name].astype("Int64")
    return traces, pd.DataFrame(recommended, columns=columns)


def _cameras():
    return pd.DataFrame([(s, c) for s in SCENES for c in range(N_CAMERAS)],
                        columns=["scene", "camera"])


# -- splits -----------------------------------------------------------------------------------
def test_splits_are_80_20_per_scene_and_reproducible_from_their_seeds():
    splits = make_splits(_cameras(), n_splits=15, train_fraction=0.8, seed=4)
    assert sorted(splits["split"].unique()) == list(range(15))
    for (split, scene), g in splits.groupby(["split", "scene"]):
        assert sorted(g["camera"]) == list(range(N_CAMERAS))  # every camera once
        assert (g["role"] == "train").sum() == 8
        assert (g["role"] == "validation").sum() == 2
    # every split is reproducible from its recorded seed alone
    for split, g in splits.groupby("split"):
        rng = np.random.default_rng(int(g["split_seed"].iloc[0]))
        for scene in SCENES:
            order = rng.permutation(N_CAMERAS)
            train = set(order[:8].tolist())
            got = set(g[(g["scene"] == scene) & (g["role"] == "train")]["camera"])
            assert got == train
    assert splits.equals(make_splits(_cameras(), 15, 0.8, seed=4))
    other = make_splits(_cameras(), 15, 0.8, seed=5)
    assert not splits["role"].equals(other["role"])
    validation_sets = {tuple(g[g["role"] == "validation"]["camera"]) for _, g in splits.groupby("split")}
    assert len(validation_sets) > 1  # the splits differ from each other


def test_bad_split_parameters_are_named():
    with pytest.raises(ValueError, match="train-fraction"):
        make_splits(_cameras(), train_fraction=1.0)
    with pytest.raises(ValueError, match="splits"):
        make_splits(_cameras(), n_splits=0)
    tiny = pd.DataFrame({"scene": ["a", "a"], "camera": [0, 1]})
    with pytest.raises(ValueError, match="scene 'a' has 2 cameras"):
        make_splits(tiny, train_fraction=0.8)


# -- tables the protocol relies on ---------------------------------------------------------------
def test_best_configuration_is_the_lowest_feasible_value_earliest_first():
    world = World()
    traces, _ = synthetic_traces(world, objectives=("render_cost",))
    best = best_configurations(traces, "render_cost")
    assert len(best) == len(SCENES) * N_CAMERAS
    for _, row in best.iterrows():
        search = traces[(traces["scene"] == row["scene"]) & (traces["camera"] == row["camera"])]
        values = objective_values(search, "render_cost")
        first_min = int(search["iteration"].to_numpy()[np.nanargmin(values)])
        assert row["iteration"] == first_min


def test_objective_values_use_the_tuning_stage_definitions():
    world = World()
    traces, _ = synthetic_traces(world, objectives=("render_time",))
    feasible = traces[traces["feasible"]].head(5)
    for objective in ("render_time", "total_time", "render_cost"):
        expected = [objective_value(objective, r) for r in feasible.itertuples()]
        np.testing.assert_allclose(objective_values(feasible, objective), expected)
    assert np.isnan(objective_values(traces[~traces["feasible"]], "render_cost")).all()


# -- the protocol -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def evaluation():
    world = World()
    traces, recommended = synthetic_traces(world)
    splits = make_splits(_cameras(), n_splits=3, train_fraction=0.8, seed=1)
    result = run_protocol(traces, recommended, splits, measure=world,
                          rbf_params={"n_features": 30, "n_epochs": 5})
    return world, traces, recommended, splits, result


def test_one_prediction_per_validation_camera_split_objective_and_predictor(evaluation):
    world, traces, _, splits, result = evaluation
    p = result.predictions
    assert len(p) == 3 * 2 * 2 * (2 * len(SCENES))  # splits × objectives × predictors × cameras
    assert not p.duplicated(["scene", "split", "camera", "objective", "predictor"]).any()
    validation = splits[splits["role"] == "validation"]
    got = set(zip(p["split"], p["scene"], p["camera"]))
    assert got == set(zip(validation["split"], validation["scene"], validation["camera"]))


def test_nearest_neighbour_predicts_the_pooled_nearest_training_cameras_best(evaluation):
    world, traces, _, splits, result = evaluation
    states = state_columns()
    for objective in ("render_cost", "render_time"):
        best = best_configurations(traces[traces["objective"] == objective], objective)
        best = best.set_index(["scene", "camera"])
        for split, g in splits.groupby("split"):
            train = g[g["role"] == "train"]
            train_keys = list(zip(train["scene"], train["camera"]))
            train_states = np.array([best.loc[k, states].to_numpy(dtype=float) for k in train_keys])
            rows = result.predictions[(result.predictions["split"] == split)
                                      & (result.predictions["objective"] == objective)
                                      & (result.predictions["predictor"] == "nearest")]
            for _, row in rows.iterrows():
                state = world.states[(row["scene"], row["camera"])]
                nearest = train_keys[int(np.argmin(np.linalg.norm(train_states - state, axis=1)))]
                expected = BuildConfig.from_dict(best.loc[nearest, list(PARAMETER_NAMES)].to_dict())
                assert row["config_key"] == config_key(expected)


def test_rbf_predicts_one_of_the_training_searches_best_configurations(evaluation):
    _, traces, _, splits, result = evaluation
    for (split, objective), rows in result.predictions[result.predictions["predictor"] == "rbf"] \
            .groupby(["split", "objective"]):
        best = best_configurations(traces[traces["objective"] == objective], objective)
        train = splits[(splits["split"] == split) & (splits["role"] == "train")]
        best = best.merge(train[["scene", "camera"]], on=["scene", "camera"])
        keys = {config_key(BuildConfig.from_dict(r)) for r in
                best.loc[:, list(PARAMETER_NAMES)].to_dict("records")}
        assert set(rows["config_key"]) <= keys


def test_models_are_pooled_over_scenes_and_learn_every_feasible_training_sample(evaluation):
    _, traces, _, splits, result = evaluation
    models = result.models.set_index(["split", "objective", "predictor"])
    n_train = 8 * len(SCENES)
    for split in range(3):
        train = splits[(splits["split"] == split) & (splits["role"] == "train")]
        for objective in ("render_cost", "render_time"):
            assert models.loc[(split, objective, "nearest"), "entries"] == n_train
            rows = traces[traces["objective"] == objective].merge(train[["scene", "camera"]])
            assert len(rows) == n_train * 7
            # every search has the infeasible configuration; the RBF model learns the rest
            assert (~rows["feasible"]).sum() >= n_train
            assert models.loc[(split, objective, "rbf"), "training_samples"] == rows["feasible"].sum()
            assert models.loc[(split, objective, "rbf"), "memory_bytes"] > 0
            agreement = models.loc[(split, objective, "rbf"), "oracle_agreement"]
            assert 0.0 <= agreement <= 1.0


def test_predictions_come_from_the_traces_when_measured_there_and_are_measured_once(evaluation):
    world, traces, _, _, result = evaluation
    known = {}
    for row in traces.itertuples():
        config = BuildConfig.from_dict({n: getattr(row, n) for n in PARAMETER_NAMES})
        known.setdefault((row.scene, row.camera), set()).add(config_key(config))
    p = result.predictions
    in_trace = [k in known[(s, c)] for s, c, k in zip(p["scene"], p["camera"], p["config_key"])]
    assert list(p["source"] == "trace") == in_trace
    assert (p["source"] == "trace").any() and (p["source"] == "measured").any()
    # what was not in the traces was measured exactly once per (scene, camera, configuration)
    assert len(world.calls) == len(set(world.calls)) == result.n_measured
    measured = set(zip(p.loc[p["source"] == "measured", "scene"],
                       p.loc[p["source"] == "measured", "camera"],
                       p.loc[p["source"] == "measured", "config_key"]))
    assert set(world.calls) == measured
    # and every value is the world's measurement of that configuration on that camera
    for _, row in p.iterrows():
        config = BuildConfig.from_dict({n: row[n] for n in PARAMETER_NAMES})
        m = world.measurement(row["scene"], row["camera"], config)
        assert row["value"] == pytest.approx(objective_value(row["objective"], m))


def test_evaluation_tables_keep_the_searches_and_the_recommended_measurements(evaluation):
    _, traces, _, _, result = evaluation
    assert len(result.searches) == len(traces)
    assert len(result.recommended) == len(SCENES) * N_CAMERAS
    rc = result.searches[result.searches["objective"] == "render_cost"]
    np.testing.assert_allclose(rc["value"], objective_values(rc, "render_cost"))


def test_infeasible_predictions_are_recorded_not_fatal():
    world = World(twins=False)
    # without twins no camera's search tried another camera's best: every prediction is new
    traces, recommended = synthetic_traces(world, objectives=("render_cost",), twins=False)
    splits = make_splits(_cameras(), n_splits=1, seed=2)

    def refuse(scene, camera, config):
        raise EmbreeBuildError("depth limit reached")

    result = run_protocol(traces, recommended, splits, measure=refuse,
                          rbf_params={"n_features": 20, "n_epochs": 2})
    measured = result.predictions[result.predictions["source"] == "measured"]
    assert len(measured) == len(result.predictions) == 2 * 2 * len(SCENES)
    assert not measured["feasible"].any()
    assert measured["value"].isna().all()


def test_missing_columns_and_measurements_are_reported():
    world = World(twins=False)
    traces, recommended = synthetic_traces(world, objectives=("render_cost",), twins=False)
    splits = make_splits(_cameras(), n_splits=1, seed=2)
    with pytest.raises(ValueError, match="norm_extent"):
        run_protocol(traces.drop(columns="norm_extent"), recommended, splits, measure=world)
    with pytest.raises(ValueError, match="never measured and no measurement function"):
        run_protocol(traces, recommended, splits, measure=None,
                     rbf_params={"n_features": 10, "n_epochs": 1})
    with pytest.raises(ValueError, match="bad RBF model parameter"):
        run_protocol(traces, recommended, splits, measure=world, rbf_params={"colour": 1})


def test_an_rbf_variant_is_evaluated_in_the_same_pass_without_changing_the_others():
    world = World()
    traces, recommended = synthetic_traces(world)
    splits = make_splits(_cameras(), n_splits=2, seed=2)
    params = {"n_features": 12, "n_epochs": 3, "learning_rate": 0.5}
    alone = run_protocol(traces, recommended, splits, objectives=["render_cost"],
                         measure=world, rbf_params=params)
    both = run_protocol(traces, recommended, splits, objectives=["render_cost"], measure=world,
                        rbf_params=params, rbf_variants={"rbf_bounded": {"step": "bounded"}})
    keys = ["split", "scene", "camera", "predictor"]
    assert set(both.predictions["predictor"]) == {"nearest", "rbf", "rbf_bounded"}
    paper = both.predictions[both.predictions["predictor"] != "rbf_bounded"]
    pd.testing.assert_frame_equal(paper.sort_values(keys).reset_index(drop=True),
                                  alone.predictions.sort_values(keys).reset_index(drop=True))
    variant = both.predictions[both.predictions["predictor"] == "rbf_bounded"]
    assert len(variant) == len(alone.predictions) // 2
    assert set(both.models["predictor"]) == {"nearest", "rbf", "rbf_bounded"}
    with pytest.raises(ValueError, match="'nearest'"):
        run_protocol(traces, recommended, splits, measure=world, rbf_params=params,
                     rbf_variants={"nearest": {"step": "bounded"}})
    with pytest.raises(ValueError, match="step"):
        run_protocol(traces, recommended, splits, measure=world, rbf_params=params,
                     rbf_variants={"rbf_x": {"step": "literal"}})
