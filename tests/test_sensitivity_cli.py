"""`bvhtune sensitivity ...` (issue 18): the commands run on the real renderer (Cornell box,
16 x 16) and bad input names the file and the field, with a non-zero exit."""

from __future__ import annotations

import pandas as pd
import pytest
from conftest import write_box_scene

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED
from bvhtune.cli.main import main
from bvhtune.contracts import read_table
from bvhtune.evaluate.sensitivity import TARGETS
from bvhtune.cli import sensitivity_commands

SMALL = ["--width", "16", "--height", "16", "--threads", "1"]


@pytest.fixture(scope="module")
def box(mesh_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("sens_cli")
    scene, cameras = write_box_scene(folder, mesh_dir, 4)
    return folder, scene, cameras


@pytest.fixture(scope="module")
def traces(box):
    """Baselines of the box's four cameras (render_cost searches: deterministic)."""
    folder, scene, cameras = box
    out = folder / "run"
    assert main(["tune", "--scene", str(scene), "--cameras", str(cameras), "--objective",
                 "render_time", "--objective", "total_time", "--iterations", "14", *SMALL,
                 "--out", str(out)]) == 0
    assert main(["collect-traces", str(out / "traces"), "--traces", str(out / "traces.csv"),
                 "--recommended", str(out / "recommended.csv")]) == 0
    return out


def test_the_targets_are_the_librarys():
    assert sensitivity_commands.TARGETS == TARGETS


def test_morris_sobol_reduced_and_metrics_run_and_write_their_tables(box, traces, capsys):
    folder, scene, cameras = box
    samples, analysis = folder / "samples.csv", folder / "analysis.csv"
    assert main(["sensitivity", "morris", "--scene", str(scene), "--cameras", str(cameras),
                 "--trajectories", "1", *SMALL, "--cache", str(traces / "cache"),
                 "--samples", str(samples), "--analysis", str(analysis),
                 "--drift", str(folder / "drift_morris.csv"), "--drift-repeats", "1",
                 "--job", "sensitivity_morris_box"]) == 0
    # issue 15: the timing job's drift, its first camera's recommended configuration, for
    # the timed objectives (render_cost's drift is 1 by construction)
    drift = read_table(folder / "drift_morris.csv", "drift")
    assert list(drift["objective"]) == ["render_time", "total_time"]
    assert set(drift["job"]) == {"sensitivity_morris_box"} and set(drift["camera"]) == {0}
    assert (drift["ratio"] > 0).all() and (drift["elapsed_s"] > 0).all()
    table = read_table(analysis, "morris_analysis")
    # start, middle, end of four cameras: 0, 1, 3; three objectives; eleven parameters
    assert sorted(table["camera"].unique()) == [0, 1, 3]
    assert set(table["objective"]) == {"render_time", "total_time", "render_cost"}
    assert len(table) == 3 * 3 * len(PARAMETER_NAMES)

    out = {n: folder / f"{n}.csv" for n in ("indices", "pairs", "top_sets", "surrogates",
                                            "ranking")}
    assert main(["sensitivity", "sobol", "--traces", str(traces / "traces.csv"), "--morris",
                 str(samples), "--cameras", str(cameras), "--scene", "box",
                 "--base-samples", "16", "--trees", "10", "--folds", "2",
                 "--rank-objective", "render_time", "--hold-out", "2",
                 *[a for n, p in out.items() for a in (f"--{n.replace('_', '-')}", str(p))]]) == 0
    ranking = read_table(out["ranking"], "ranking")
    assert sorted(ranking["parameter"]) == sorted(PARAMETER_NAMES)
    assert list(ranking["rank"]) == list(range(1, 12))
    assert set(ranking["held_out"].astype(str)) == {"2"}
    sets = read_table(out["top_sets"], "top_sets")
    assert {"path", "start", "middle", "end"} <= set(sets["position"])

    assert main(["sensitivity", "reduced", "--scene", str(scene), "--cameras", str(cameras),
                 "--ranking", str(out["ranking"]), "--k", "2", "--camera", "2",
                 "--objective", "render_time", "--iterations", "14", *SMALL,
                 "--cache", str(traces / "cache"), "--out", str(traces),
                 "--drift", str(folder / "drift_reduced.csv"), "--drift-repeats", "1"]) == 0
    drift = read_table(folder / "drift_reduced.csv", "drift")
    assert list(drift["objective"]) == ["render_time"] and set(drift["camera"]) == {2}
    assert set(drift["job"]) == {"reduced"}  # --job defaults to --writer
    # a resumed job measures nothing: no session, no drift
    assert main(["sensitivity", "reduced", "--scene", str(scene), "--cameras", str(cameras),
                 "--ranking", str(out["ranking"]), "--k", "2", "--camera", "2",
                 "--objective", "render_time", "--iterations", "14", *SMALL,
                 "--cache", str(traces / "cache"), "--out", str(traces),
                 "--drift", str(folder / "drift_resumed.csv")]) == 0
    assert read_table(folder / "drift_resumed.csv", "drift").empty
    reduced = sorted((traces / "reduced").rglob("camera_*.json"))
    assert [p.relative_to(traces).as_posix() for p in reduced] == [
        "reduced/box/render_time/k02/camera_0002.json"]
    top2 = list(ranking.sort_values("rank")["parameter"][:2])
    metrics = {n: folder / f"r_{n}.csv" for n in ("reduced-traces", "reduced-recommended",
                                                  "metrics", "summary")}
    assert main(["sensitivity", "reduced-metrics", "--reduced", *map(str, reduced),
                 "--traces", str(traces / "traces.csv"),
                 "--recommended", str(traces / "recommended.csv"), "--full-k",
                 *[a for n, p in metrics.items() for a in (f"--{n}", str(p))]]) == 0
    rows = read_table(metrics["reduced-traces"], "reduced_traces")
    held = [n for n in PARAMETER_NAMES if n not in top2]
    part = rows[rows["k"] == 2]
    assert len(part) == 14
    for name in held:
        assert (part[name] == getattr(RECOMMENDED, name)).all(), name
    m = read_table(metrics["metrics"], "reduced_metrics").set_index("k")
    assert sorted(m.index) == [2, 11]
    # k = 11 is the full search itself
    assert m.loc[11, "final_roofline_fraction"] == 1.0
    assert m.loc[11, "iterations_to_target"] == m.loc[11, "full_iterations_to_target"]

    figure = folder / "heatmap.png"
    assert main(["sensitivity", "plot", "heatmap", "--table", str(analysis), "--objective",
                 "render_cost", "--out", str(figure)]) == 0
    assert figure.stat().st_size > 0


def test_a_table_without_a_column_names_the_file_and_column(box, tmp_path, capsys):
    _, _, cameras = box
    bad = tmp_path / "traces.csv"
    pd.DataFrame({"scene": ["box"], "camera": [0]}).to_csv(bad, index=False)
    out = [a for n in ("indices", "pairs", "top-sets", "surrogates")
           for a in (f"--{n}", str(tmp_path / f"{n}.csv"))]
    code = main(["sensitivity", "sobol", "--traces", str(bad), "--cameras", str(cameras),
                 "--scene", "box", *out])
    assert code != 0
    err = capsys.readouterr().err
    assert str(bad) in err and "feasible" in err


def test_a_ranking_that_misses_a_parameter_names_the_file_and_field(box, tmp_path, capsys):
    _, scene, cameras = box
    ranking = tmp_path / "ranking.csv"
    names = list(PARAMETER_NAMES[:-1])
    pd.DataFrame({"scene": "box", "objective": "render_time", "rank": range(1, 11),
                  "parameter": names, "ST": 0.1, "r2": 0.9, "reliable": True,
                  "held_out": "1", "target": "log"}).to_csv(ranking, index=False)
    code = main(["sensitivity", "reduced", "--scene", str(scene), "--cameras", str(cameras),
                 "--ranking", str(ranking), "--k", "2", "--camera", "1", "--objective",
                 "render_time", *SMALL, "--out", str(tmp_path)])
    assert code != 0
    err = capsys.readouterr().err
    assert str(ranking) in err and "'parameter'" in err
    assert not (tmp_path / "reduced").exists()


def test_hold_out_outside_the_path_and_no_reduced_files_are_errors(box, traces, tmp_path,
                                                                    capsys):
    _, _, cameras = box
    out = [a for n in ("indices", "pairs", "top-sets", "surrogates", "ranking")
           for a in (f"--{n}", str(tmp_path / f"{n}.csv"))]
    assert main(["sensitivity", "sobol", "--traces", str(traces / "traces.csv"),
                 "--cameras", str(cameras), "--scene", "box", "--base-samples", "16",
                 "--trees", "5", "--folds", "2", "--objective", "render_cost",
                 "--rank-objective", "render_time", "--hold-out", "9", *out]) != 0
    assert "--hold-out [9]" in capsys.readouterr().err
    code = main(["sensitivity", "reduced-metrics", "--traces", str(traces / "traces.csv"),
                 "--recommended", str(traces / "recommended.csv"),
                 *[a for n in ("reduced-traces", "reduced-recommended", "metrics", "summary")
                   for a in (f"--{n}", str(tmp_path / f"{n}.csv"))]])
    assert code != 0
    assert "--reduced" in capsys.readouterr().err


def test_a_plot_of_the_wrong_table_names_the_file(box, traces, capsys):
    code = main(["sensitivity", "plot", "pairs", "--table", str(traces / "traces.csv"),
                 "--objective", "render_time", "--out", str(traces / "x.png")])
    assert code != 0
    err = capsys.readouterr().err
    assert str(traces / "traces.csv") in err and "S2" in err
