"""search.remeasure_repeats: a repeated configuration renders a new frame every iteration
(§5.2.1, "Each search iteration builds the acceleration structure and renders one spp")."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED, BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.render.session import Measurement
from bvhtune.tune.baseline import search_camera
from bvhtune.tune.space import canonicalise, config_key, encode
from bvhtune.tune.store import MeasurementStore

TARGET = np.linspace(0.2, 0.8, 11)


class Frames:
    """measure(config): deterministic work (lowest near TARGET), and a frame time that is
    the work plus the frame's serial number, so two frames of one configuration differ."""

    def __init__(self):
        self.calls: list[str] = []
        self.serial = itertools.count()

    def __call__(self, config: BuildConfig) -> Measurement:
        if config.maxDepth < 8:
            raise EmbreeBuildError("depth limit reached")
        self.calls.append(config_key(canonicalise(config)))
        work = 1000 + int(1e4 * float(np.sum((encode(config) - TARGET) ** 2)))
        frame = next(self.serial)
        return Measurement(build_s=1e-3, render_s=work * 1e-6 + frame * 1e-9,
                           build_repeats=[1e-3], render_repeats=[work * 1e-6 + frame * 1e-9],
                           node_visits=work, triangle_tests=work // 2, rays=100)


def _key(row) -> str:
    return config_key(canonicalise(BuildConfig.from_dict({k: row[k] for k in PARAMETER_NAMES})))


def _search(remeasure, store=None, iterations=60):
    frames = Frames()
    trace = search_camera(frames, "render_cost", iterations=iterations, seed=3,
                          remeasure_repeats=remeasure, store=store)
    return frames, trace


def test_without_it_a_repeat_reuses_the_first_measurement():
    frames, trace = _search(False)
    keys = [_key(r) for r in [trace["recommended"], *trace["rows"]]]
    assert len(frames.calls) == len(set(frames.calls))  # every configuration measured once
    assert len(set(keys)) < len(keys)  # the search does repeat configurations
    assert "remeasure_repeats" not in trace["run"] and trace["overhead"]["remeasured"] == 0


def test_with_it_every_feasible_iteration_renders_a_frame():
    frames, trace = _search(True)
    rows = trace["rows"]
    feasible = [r for r in [trace["recommended"], *rows] if r["feasible"]]
    # the recommended configuration (iteration -1) and one frame per feasible iteration
    assert len(frames.calls) == len(feasible)
    assert all(r["measured"] for r in feasible)
    assert trace["run"]["remeasure_repeats"] is True
    keys = [_key(r) for r in feasible]
    assert keys[1] == keys[0] == config_key(canonicalise(RECOMMENDED))  # iteration 0 repeats -1
    assert trace["overhead"]["remeasured"] == len(keys) - len(set(keys)) > 0
    # a repeat is a new frame: same deterministic work, another frame time
    by_key: dict[str, list[dict]] = {}
    for key, row in zip(keys, feasible):
        by_key.setdefault(key, []).append(row)
    repeated = [group for group in by_key.values() if len(group) > 1]
    assert repeated
    for group in repeated:
        assert len({r["node_visits"] for r in group}) == 1
        assert len({r["render_s"] for r in group}) == len(group)


def test_the_deterministic_search_path_is_the_same_either_way():
    """With a deterministic objective the re-measured values equal the first ones, so the
    search visits the same configurations; only the frames differ."""
    _, off = _search(False)
    _, on = _search(True)
    strip = lambda rows: [(r["iteration"], r["value"], r["best_value"], r["step"]) for r in rows]
    assert strip(on["rows"]) == strip(off["rows"])


def test_re_measurements_stay_out_of_the_cache(tmp_path):
    store = MeasurementStore(tmp_path / "cache", writer="t")
    try:
        frames, trace = _search(True, store=store)
        infeasible = {_key(r) for r in trace["rows"] if not r["feasible"]}
        assert len(store) == len(set(frames.calls)) + len(infeasible)  # first visits only
        assert len(set(frames.calls)) < len(frames.calls)
    finally:
        store.close()
    # a second search on that cache renders the repeats only
    again = MeasurementStore(tmp_path / "cache", writer="u")
    try:
        frames2, trace2 = _search(True, store=again)
        assert len(frames2.calls) == trace2["overhead"]["remeasured"] \
            == trace["overhead"]["remeasured"]
    finally:
        again.close()
