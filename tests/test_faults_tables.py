"""NaN never reaches the predictors or the metrics (issue 14, item 5): a trace file with a
non-finite indicator, or a feasible row of an evaluation table without a finite
measurement, is an error naming the file and the camera."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from bvhtune.bvh.config import RECOMMENDED
from bvhtune.cli.main import main
from bvhtune.contracts import columns
from bvhtune.evaluate.tables import EVALUATION_TABLES, read_table
from bvhtune.tune.store import TraceFileError, read_trace, write_trace


def a_trace(camera=3):
    rows = [{"iteration": i, "value": float(i + 1), "best_value": 1.0} for i in range(2)]
    return {"scene": "s", "camera": camera, "objective": "render_cost",
            "run": {"iterations": 2, "seed": 1},
            "indicators": {"extent": 2.0, "norm_extent": 0.5},
            "recommended": {"iteration": -1, "value": 5.0}, "rows": rows,
            "best": {"iteration": 0, "value": 1.0, "config": RECOMMENDED.to_dict()}}


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "null"])
def test_a_non_finite_indicator_is_named(literal, tmp_path):
    path = tmp_path / "traces" / "s" / "render_cost" / "camera_0003.json"
    write_trace(path, a_trace())
    document = path.read_text().replace('"norm_extent": 0.5', f'"norm_extent": {literal}')
    assert literal in document
    path.write_text(document)
    with pytest.raises(TraceFileError, match=r"camera_0003\.json: indicator 'norm_extent' "
                                             r"of camera 3 is"):
        read_trace(path)


def test_collect_traces_refuses_a_nan_indicator_naming_the_file(tmp_path, capsys):
    path = tmp_path / "traces" / "s" / "render_cost" / "camera_0003.json"
    write_trace(path, a_trace())
    path.write_text(path.read_text().replace('"extent": 2.0', '"extent": NaN'))
    code = main(["collect-traces", str(tmp_path / "traces"), "--traces", str(tmp_path / "t.csv"),
                 "--recommended", str(tmp_path / "r.csv")])
    err = capsys.readouterr().err
    assert code == 2
    assert "camera_0003.json: indicator 'extent' of camera 3 is nan" in err
    assert not (tmp_path / "t.csv").exists()


def _evaluation(folder, value):
    """Minimal evaluation tables: one validation camera whose prediction has ``value``."""
    folder.mkdir()
    measured = {"build_s": 0.1, "render_s": 0.2, "node_visits": 10, "triangle_tests": 5,
                "rays": 64}
    pd.DataFrame([{"split": 0, "split_seed": 1, "scene": "s", "camera": 3,
                   "role": "validation"}]).to_csv(folder / "splits.csv", index=False)
    pd.DataFrame([{"scene": "s", "split": 0, "camera": 3, "objective": "render_time",
                   "predictor": "rbf", "config_key": "k", "source": "trace",
                   **RECOMMENDED.to_dict(), "feasible": True, **measured, "value": value}]
                 ).to_csv(folder / "predictions.csv", index=False)
    for name in ("searches.csv", "recommended.csv", "models.csv"):
        pd.DataFrame(columns=columns(EVALUATION_TABLES[name])).to_csv(folder / name, index=False)


def test_read_table_refuses_a_feasible_row_without_a_value(tmp_path):
    _evaluation(tmp_path / "ev", float("nan"))
    path = tmp_path / "ev" / "predictions.csv"
    with pytest.raises(ValueError, match=r"predictions\.csv, line 2 \(scene s, camera 3, "
                                         r"objective render_time, predictor rbf, split 0\): "
                                         r"a feasible row with value nan"):
        read_table(path, EVALUATION_TABLES["predictions.csv"])
    # an infeasible row has no measurement, and that is fine
    table = pd.read_csv(path)
    table["feasible"] = False
    table.to_csv(path, index=False)
    assert len(read_table(path, EVALUATION_TABLES["predictions.csv"])) == 1


def test_metrics_refuses_a_nan_prediction_naming_the_file_and_camera(tmp_path, capsys):
    _evaluation(tmp_path / "ev", float("nan"))
    code = main(["metrics", "--evaluation", str(tmp_path / "ev"), "--out", str(tmp_path / "m")])
    err = capsys.readouterr().err
    assert code == 2
    assert "predictions.csv, line 2" in err and "camera 3" in err
    assert not (tmp_path / "m").exists()  # nothing written from a NaN
