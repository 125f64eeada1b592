"""Faults of the measurement cache (issue 14, items 4 and 9): every damaged line is named
by file and line, a line altered after it was written is caught by its checksum, a torn
last line is repaired once, and segments written before the checksums still read."""

from __future__ import annotations

import json
import warnings

import pytest

from bvhtune.bvh.config import RECOMMENDED
from bvhtune.tune.store import (
    CACHE_SCHEMA_VERSION,
    MeasurementSettings,
    MeasurementStore,
    StoreError,
)

SETTINGS = MeasurementSettings(width=16, height=16)


def fields(render=0.02):
    return {"build_s": 0.01, "render_s": render, "build_repeats": [0.01],
            "render_repeats": [render], "node_visits": 100, "triangle_tests": 50, "rays": 256}


def a_segment(directory, n=3):
    with MeasurementStore(directory, writer="job") as store:
        for camera in range(n):
            store.put("s", camera, RECOMMENDED, SETTINGS, measurement=fields(0.02 + camera))
    return store.segment_path


def test_every_line_carries_a_checksum(tmp_path):
    path = a_segment(tmp_path)
    for line in path.read_text().splitlines():
        record = json.loads(line)
        assert record["schema_version"] == CACHE_SCHEMA_VERSION
        assert len(record["checksum"]) == 16
        assert line.endswith(f'"checksum":"{record["checksum"]}"}}')


def test_bytes_that_are_not_utf8_are_named_by_file_and_line(tmp_path):
    path = a_segment(tmp_path)
    lines = path.read_bytes().split(b"\n")
    lines[1] = lines[1][:20] + b"\xff" + lines[1][21:]
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(StoreError, match=rf"{path.name}, line 2: not UTF-8 .*0xff"):
        MeasurementStore(tmp_path)


def test_altered_digits_are_caught_by_the_checksum(tmp_path):
    path = a_segment(tmp_path)
    lines = path.read_text().split("\n")
    assert '"render_s":2.02' in lines[2]
    lines[2] = lines[2].replace('"render_s":2.02', '"render_s":2.03')  # still valid JSON
    json.loads(lines[2])
    path.write_text("\n".join(lines))
    with pytest.raises(StoreError, match=rf"{path.name}, line 3: checksum mismatch"):
        MeasurementStore(tmp_path)


def test_a_line_without_its_checksum_is_an_error(tmp_path):
    path = a_segment(tmp_path, n=1)
    record = json.loads(path.read_text())
    del record["checksum"]
    path.write_text(json.dumps(record, separators=(",", ":")) + "\n")
    with pytest.raises(StoreError, match=rf"{path.name}, line 1: .*checksum"):
        MeasurementStore(tmp_path)


def test_segments_from_before_the_checksums_are_read_with_a_warning(tmp_path):
    """Schema version 1 (no checksums) is accepted, unverified, saying so once per file:
    rejecting it would throw away hours of measurements that pass every other check."""
    path = a_segment(tmp_path)
    legacy = []
    for line in path.read_text().splitlines():
        record = json.loads(line)
        del record["checksum"]
        record["schema_version"] = 1
        legacy.append(json.dumps(record, separators=(",", ":")))
    path.write_text("\n".join(legacy) + "\n")
    with pytest.warns(RuntimeWarning, match=rf"{path.name}: 3 line\(s\) of cache schema_version 1"):
        store = MeasurementStore(tmp_path)
    assert store.get("s", 2, RECOMMENDED, SETTINGS).measurement["render_s"] == 2.02


def test_a_torn_last_line_is_repaired_once(tmp_path):
    path = a_segment(tmp_path)
    complete = path.read_text()
    path.write_text(complete + complete.splitlines()[0][:40])  # a writer killed mid-line
    with pytest.warns(RuntimeWarning, match=rf"{path.name}: the last line is incomplete.*cut back"):
        store = MeasurementStore(tmp_path)
    assert len(store) == 3
    assert path.read_text() == complete  # the complete lines, byte for byte
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning any more
        assert len(MeasurementStore(tmp_path)) == 3


def test_a_live_writers_segment_is_never_cut(tmp_path):
    """A segment whose writer still holds it open (and locked) may be mid-write: readers
    warn and skip its last piece, but leave the file alone."""
    with MeasurementStore(tmp_path, writer="live") as writer:
        writer.put("s", 0, RECOMMENDED, SETTINGS, measurement=fields())
        with open(writer.segment_path, "a", encoding="utf-8") as fh:
            fh.write('{"schema_version":2,"sce')
        before = writer.segment_path.read_text()
        with pytest.warns(RuntimeWarning, match="incomplete") as record:
            MeasurementStore(tmp_path)
        assert "cut back" not in str(record[0].message)
        assert writer.segment_path.read_text() == before
