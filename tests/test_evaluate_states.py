"""The evaluation's states from the indicators stage's tables, under each camera
normalisation (Table 2's -10..10, §4.2's 1e4, the scene's bounding box)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from bvhtune.evaluate.protocol import restate, run_protocol, make_splits, state_columns
from bvhtune.predict.nearest import NearestNeighbourPredictor
from bvhtune.scene.indicators import (BOUNDS_NAMES, CAMERA_NORMALISATIONS, INDICATOR_NAMES,
                                      normalise_indicators)

from test_evaluate_protocol import SCENES, World, synthetic_traces

#: the scenes' bounding boxes (metres): alpha 40 m wide, beta 4 m
BOXES = {"alpha": (-20.0, 0.0, -10.0, 20.0, 15.0, 10.0), "beta": (-2.0, 0.0, -2.0, 2.0, 3.0, 2.0)}


def indicator_tables(traces: pd.DataFrame, reading: str) -> pd.DataFrame:
    """What `bvhtune indicators` writes for the traces' cameras, with a scene column."""
    table = traces.sort_values("iteration").drop_duplicates(["scene", "camera"]) \
        .loc[:, ["scene", "camera", *INDICATOR_NAMES]].reset_index(drop=True)
    for i, name in enumerate(BOUNDS_NAMES):
        table[name] = table["scene"].map(lambda s: BOXES[s][i])
    table["camera_normalisation"] = reading
    return pd.concat([table, normalise_indicators(table, reading)], axis=1)


@pytest.fixture(scope="module")
def world_traces():
    world = World()
    return world, *synthetic_traces(world)


def test_states_come_from_the_tables_as_written(world_traces):
    _, traces, _ = world_traces
    table = indicator_tables(traces, "table2")
    out, used = restate(traces, table)
    assert used == "table2"
    expected = traces.loc[:, ["scene", "camera"]].merge(table, on=["scene", "camera"])
    np.testing.assert_array_equal(out[state_columns()].to_numpy(),
                                  expected[state_columns()].to_numpy())
    assert not np.allclose(out[state_columns()].to_numpy(), traces[state_columns()].to_numpy())
    # everything but the states is the traces' own
    others = [c for c in traces.columns if c not in state_columns()]
    pd.testing.assert_frame_equal(out[others], traces[others])


@pytest.mark.parametrize("reading", CAMERA_NORMALISATIONS)
def test_a_reading_renormalises_the_raw_indicators(world_traces, reading):
    _, traces, _ = world_traces
    written = indicator_tables(traces, "section4.2")
    out, used = restate(traces, written, reading)
    assert used == reading
    again = indicator_tables(traces, reading)
    expected = traces.loc[:, ["scene", "camera"]].merge(again, on=["scene", "camera"])
    np.testing.assert_allclose(out[state_columns()].to_numpy(),
                               expected[state_columns()].to_numpy(), rtol=0, atol=0)


def test_a_stale_or_incomplete_table_is_named(world_traces):
    _, traces, _ = world_traces
    table = indicator_tables(traces, "scene")
    stale = table.copy()
    stale.loc[(stale["scene"] == "beta") & (stale["camera"] == 3), "camera_y"] += 0.5
    with pytest.raises(ValueError, match=r"scene 'beta' disagrees .* camera 3: camera_y"):
        restate(traces, stale)
    with pytest.raises(ValueError, match=r"no row for scene 'alpha', camera 0"):
        restate(traces, table[~((table["scene"] == "alpha") & (table["camera"] == 0))])
    mixed = table.copy()
    mixed.loc[mixed["scene"] == "beta", "camera_normalisation"] = "table2"
    with pytest.raises(ValueError, match="normalised differently"):
        restate(traces, mixed)
    restate(traces, mixed, "table2")  # a reading given: the written one does not matter
    with pytest.raises(ValueError, match="bounds_min_x"):
        restate(traces, table.drop(columns=list(BOUNDS_NAMES)), "scene")
    with pytest.raises(ValueError, match="camera_normalisation"):
        restate(traces, table.drop(columns="camera_normalisation"))


def test_the_protocol_runs_on_restated_traces(world_traces):
    world, traces, recommended = world_traces
    cameras = traces.loc[:, ["scene", "camera"]].drop_duplicates()
    splits = make_splits(cameras, n_splits=2, seed=1)
    restated, _ = restate(traces, indicator_tables(traces, "scene"))
    result = run_protocol(restated, recommended, splits, objectives=["render_cost"],
                          measure=world, rbf_params={"n_features": 10, "n_epochs": 2})
    assert len(result.predictions) == 2 * 2 * 2 * len(SCENES)


def _metres_raw(position, target, fov):
    """A sponza-like camera in metres: only the camera differs between rows."""
    raw = {name: 1.0 for name in INDICATOR_NAMES}
    raw.update(dict(zip(("camera_x", "camera_y", "camera_z"), position)))
    raw.update(dict(zip(("target_x", "target_y", "target_z"), target)))
    raw.update(vertical_fov=fov, diffuse_ratio=0.5, extent=41.4, num_meshes=74.0)
    raw.update(dict(zip(BOUNDS_NAMES, BOXES["alpha"])))
    return raw


def test_with_the_section_4_2_range_the_nearest_neighbour_matches_on_field_of_view():
    """Issue 16: in metres, ±1e4 hides the camera; the other readings see it."""
    query = _metres_raw((-15.0, 2.0, 0.0), (0.0, 3.0, 0.0), 60.0)
    near_in_place = _metres_raw((-14.0, 2.0, 0.5), (0.5, 3.0, 0.0), 40.0)  # 20° of FoV off
    same_fov = _metres_raw((15.0, 2.0, 0.0), (0.0, 3.0, 5.0), 62.0)     # the other end
    rows = pd.DataFrame([near_in_place, same_fov])
    choice = {}
    for reading in CAMERA_NORMALISATIONS:
        states = normalise_indicators(rows, reading)[state_columns()].to_numpy()
        model = NearestNeighbourPredictor().fit(states, np.array([[0.0], [1.0]]))
        q = normalise_indicators(pd.DataFrame([query]), reading)[state_columns()].to_numpy()
        choice[reading] = float(model.predict(q)[0, 0])
    assert choice == {"section4.2": 1.0, "table2": 0.0, "scene": 0.0}
