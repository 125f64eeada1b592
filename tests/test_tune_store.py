"""Measurement cache segments and trace files (bvhtune.tune.store), on real files."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.tune.objectives import objective_value
from bvhtune.tune.store import (
    SCHEMA_VERSION,
    MeasurementSettings,
    MeasurementStore,
    StoreError,
    MEASURING_PACKAGES,
    TraceFileError,
    code_digest,
    measuring_code_digest,
    read_trace,
    write_trace,
)

SETTINGS = MeasurementSettings(width=16, height=16)


def fields(build=0.01, render=0.02, visits=100, tests=50):
    return {"build_s": build, "render_s": render, "build_repeats": [build],
            "render_repeats": [render], "node_visits": visits, "triangle_tests": tests, "rays": 256}


def test_objectives_read_measurement_fields():
    m = fields(build=0.25, render=0.5, visits=7, tests=3)
    assert objective_value("render_time", m) == 0.5
    assert objective_value("total_time", m) == 0.75
    assert objective_value("render_cost", m) == 10.0
    with pytest.raises(ValueError, match="unknown objective 'speed'"):
        objective_value("speed", m)


def test_cache_round_trips_through_segments(tmp_path):
    a = BuildConfig(quality=2, maxLeafSize=8)
    with MeasurementStore(tmp_path, writer="job1") as store:
        store.put("cornell", 3, a, SETTINGS, measurement=fields())
        store.put("cornell", 3, BuildConfig(maxDepth=2), SETTINGS, error="depth limit reached")
    segments = list(tmp_path.glob("segment-job1-*.jsonl"))
    assert len(segments) == 1

    reader = MeasurementStore(tmp_path)
    assert len(reader) == 2
    hit = reader.get("cornell", 3, a, SETTINGS)
    assert hit.feasible and hit.measurement == fields()
    miss = reader.get("cornell", 3, BuildConfig(maxDepth=2), SETTINGS)
    assert not miss.feasible and miss.error == "depth limit reached" and miss.measurement is None
    # other camera, scene or settings: not the same measurement
    assert reader.get("cornell", 4, a, SETTINGS) is None
    assert reader.get("bunny", 3, a, SETTINGS) is None
    assert reader.get("cornell", 3, a, MeasurementSettings(width=32, height=16)) is None
    reader.close()
    # a reader writes nothing until it measures
    assert len(list(tmp_path.glob("*.jsonl"))) == 1


def test_measurements_of_other_measuring_code_are_not_served(tmp_path):
    """A measurement taken by other code (another ``code`` fingerprint) is another cache
    entry: after an edit of a kernel nothing measured before it is replayed."""
    before = MeasurementSettings(width=16, height=16, code="0123456789abcdef")
    after = MeasurementSettings(width=16, height=16, code=measuring_code_digest())
    with MeasurementStore(tmp_path) as store:
        store.put("cornell", 0, RECOMMENDED, before, measurement=fields())
    reader = MeasurementStore(tmp_path)
    assert reader.get("cornell", 0, RECOMMENDED, before) is not None
    assert reader.get("cornell", 0, RECOMMENDED, after) is None
    reader.close()


def test_the_measuring_code_fingerprint_follows_the_sources_contents(tmp_path):
    """The fingerprint changes with any edit of the builder's, traversal's or renderer's
    sources and with nothing else: not with a file's date, not with other packages."""
    package = Path(__file__).resolve().parents[1] / "src" / "bvhtune"
    copy = tmp_path / "bvhtune"
    for name in MEASURING_PACKAGES:
        shutil.copytree(package / name, copy / name, ignore=shutil.ignore_patterns("__pycache__"))
    assert code_digest(copy) == code_digest(package) == measuring_code_digest()
    kernel = copy / "bvh" / "traverse.py"
    os.utime(kernel, (1.0, 1.0))  # an old date, the same contents
    (copy / "predict").mkdir()
    (copy / "predict" / "rbf.py").write_text("# a predictor is not measuring code\n")
    assert code_digest(copy) == measuring_code_digest()
    kernel.write_text(kernel.read_text() + "\n# an edit\n")
    edited = code_digest(copy)
    assert len(edited) == 16 and edited != measuring_code_digest()


def test_cache_key_is_the_canonical_configuration(tmp_path):
    store = MeasurementStore(tmp_path)
    morton = BuildConfig(quality=1, sahBlockSize=8, travcost=3.0)
    store.put("s", 0, morton, SETTINGS, measurement=fields())
    # sahBlockSize/travcost/intcost do not exist for Morton builds (§3.2): same entry
    same = BuildConfig(quality=1, sahBlockSize=2, intcost=9.0)
    assert store.get("s", 0, same, SETTINGS) is not None
    # a second put of the same canonical configuration keeps the first measurement
    kept = store.put("s", 0, same, SETTINGS, measurement=fields(render=9.0))
    assert kept.measurement["render_s"] == 0.02
    store.close()
    assert sum(1 for _ in open(store.segment_path)) == 1


def test_each_writer_has_its_own_segment_and_readers_see_all(tmp_path):
    one, two = MeasurementStore(tmp_path, writer="a"), MeasurementStore(tmp_path, writer="a")
    one.put("s", 0, RECOMMENDED, SETTINGS, measurement=fields(render=1.0))
    two.put("s", 1, RECOMMENDED, SETTINGS, measurement=fields(render=2.0))
    one.close(), two.close()
    assert one.segment_path != two.segment_path
    reader = MeasurementStore(tmp_path)
    assert reader.get("s", 0, RECOMMENDED, SETTINGS).measurement["render_s"] == 1.0
    assert reader.get("s", 1, RECOMMENDED, SETTINGS).measurement["render_s"] == 2.0


def test_refresh_picks_up_segments_written_later(tmp_path):
    reader = MeasurementStore(tmp_path)
    assert reader.get("s", 0, RECOMMENDED, SETTINGS) is None
    with MeasurementStore(tmp_path) as writer:
        writer.put("s", 0, RECOMMENDED, SETTINGS, measurement=fields())
    assert reader.refresh() == 1
    assert reader.get("s", 0, RECOMMENDED, SETTINGS) is not None


def test_interrupted_last_line_is_skipped_with_a_warning(tmp_path):
    with MeasurementStore(tmp_path) as store:
        store.put("s", 0, RECOMMENDED, SETTINGS, measurement=fields())
        store.put("s", 1, RECOMMENDED, SETTINGS, measurement=fields())
    path = store.segment_path
    text = path.read_text()
    path.write_text(text[: len(text) - 20])  # the writer died during its last write
    with pytest.warns(RuntimeWarning, match=path.name):
        reader = MeasurementStore(tmp_path)
    assert reader.get("s", 0, RECOMMENDED, SETTINGS) is not None
    assert reader.get("s", 1, RECOMMENDED, SETTINGS) is None


def test_corrupt_or_foreign_segment_lines_name_the_file(tmp_path):
    with MeasurementStore(tmp_path) as store:
        store.put("s", 0, RECOMMENDED, SETTINGS, measurement=fields())
    path = store.segment_path
    good = path.read_text()
    path.write_text("{not json\n" + good)
    with pytest.raises(StoreError, match=rf"{path.name}, line 1"):
        MeasurementStore(tmp_path)
    record = json.loads(good)
    record["schema_version"] = 99
    path.write_text(good + json.dumps(record) + "\n")
    with pytest.raises(StoreError, match=rf"{path.name}, line 2: cache schema_version 99"):
        MeasurementStore(tmp_path)


def test_memory_store_writes_nothing(tmp_path):
    store = MeasurementStore()
    store.put("s", 0, RECOMMENDED, SETTINGS, measurement=fields())
    assert store.get("s", 0, RECOMMENDED, SETTINGS) is not None
    assert store.segment_path is None


@pytest.mark.parametrize("bad", [{"width": 0}, {"repeats": 1.5}, {"threads": 0}, {"frame": -1}])
def test_bad_settings_name_the_setting(bad):
    with pytest.raises(ValueError, match=repr(next(iter(bad)))):
        MeasurementSettings(**bad)


# -- trace files ----------------------------------------------------------------------------
def a_trace(iterations=2):
    rows = [{"iteration": i, "value": float(i), "best_value": 0.0} for i in range(iterations)]
    return {"scene": "s", "camera": 0, "objective": "render_cost",
            "run": {"iterations": iterations, "seed": 1}, "indicators": {"extent": 2.0},
            "recommended": {"iteration": -1, "value": 5.0}, "rows": rows,
            "best": {"iteration": 0, "value": 0.0, "config": RECOMMENDED.to_dict()},
            "overhead": {"fraction": float("nan")}}


def test_trace_round_trip_is_atomic(tmp_path):
    path = tmp_path / "traces" / "camera_0000.json"
    write_trace(path, a_trace())
    document = read_trace(path)
    assert document["schema_version"] == SCHEMA_VERSION
    assert document["rows"] == a_trace()["rows"]
    assert document["overhead"]["fraction"] is None  # NaN is not JSON: stored as null
    # no temp files are left behind
    assert [p.name for p in path.parent.iterdir()] == ["camera_0000.json"]


def test_a_trace_measured_by_other_code_is_an_error_naming_it(tmp_path):
    """Later stages measure against the traces (predictions, confirmation): a trace whose
    measuring code differs from this installation's is not comparable with them."""
    from bvhtune.evaluate.measure import trace_settings

    mine = tmp_path / "mine.json"
    write_trace(mine, {**a_trace(), "run": {"settings": MeasurementSettings(
        width=16, height=16, code=measuring_code_digest()).to_dict()}})
    assert trace_settings([mine])["s"].code == measuring_code_digest()
    old = tmp_path / "old.json"
    write_trace(old, {**a_trace(), "run": {"settings": MeasurementSettings(
        width=16, height=16, code="0123456789abcdef").to_dict()}})
    with pytest.raises(TraceFileError, match="old.json: measured by other code"):
        trace_settings([mine, old])


def test_truncated_trace_is_reported_by_name(tmp_path):
    path = tmp_path / "camera_0001.json"
    write_trace(path, a_trace())
    text = path.read_text()
    path.write_text(text[: len(text) // 2])
    with pytest.raises(TraceFileError, match=r"camera_0001\.json: truncated or malformed"):
        read_trace(path)


def test_wrong_schema_is_reported_by_name(tmp_path):
    path = tmp_path / "camera_0002.json"
    write_trace(path, a_trace())
    document = json.loads(path.read_text())
    document["schema_version"] = SCHEMA_VERSION + 1
    path.write_text(json.dumps(document))
    with pytest.raises(TraceFileError, match=r"camera_0002\.json: trace schema_version"):
        read_trace(path)
    path.write_text(json.dumps({"rows": []}))
    with pytest.raises(TraceFileError, match=r"camera_0002\.json: not a bvhtune trace"):
        read_trace(path)


def test_incomplete_trace_is_reported(tmp_path):
    path = tmp_path / "camera_0003.json"
    trace = a_trace(3)
    trace["rows"] = trace["rows"][:2]
    write_trace(path, trace)
    with pytest.raises(TraceFileError, match="holds 2 iterations, its run says 3"):
        read_trace(path)
