"""The scene stage's sub-commands: scene-info, cameras, indicators.

They run through ``bvhtune.cli.main.main`` (the real command line) and, so that a broken
sibling stage module cannot hide them, also directly through the parser this module builds.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bvhtune.cli import scene_commands
from bvhtune.scene import load_scene, read_cameras
from bvhtune.scene.indicators import BOUNDS_NAMES, CLIPPED_NAMES, DEFAULT_CAMERA_NORMALISATION, \
    INDICATOR_NAMES, NORM_NAMES, compute_indicators

SCENES = Path(__file__).resolve().parents[1] / "scenes"
BUDDHA = str(SCENES / "buddha.yaml")


def run_direct(argv: list[str]) -> int:
    """Parse and run with only this stage's commands registered."""
    parser = argparse.ArgumentParser(prog="bvhtune")
    scene_commands.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def run_main(argv: list[str]) -> int:
    try:
        from bvhtune.cli.main import main
    except Exception as exc:  # pragma: no cover - another stage mid-edit
        pytest.skip(f"bvhtune.cli.main does not import: {exc}")
    return main(argv)


@pytest.mark.parametrize("runner", [run_direct, run_main])
def test_scene_info_json(runner, capsys):
    assert runner(["scene-info", "--scene", BUDDHA, "--detail", "0.05", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    scene = load_scene(BUDDHA, detail=0.05)
    assert info["triangles"] == scene.num_triangles
    assert info["meshes"] == 3 and info["lights"] == 1 and info["environment_light"]
    assert info["triangles_by_material_kind"]["glossy"] == scene.material_kinds()["glossy"]
    assert info["materials_by_kind"] == {"diffuse": 2, "specular": 0, "dielectric": 0,
                                         "glossy": 1, "emissive": 0}
    assert info["extent"] == pytest.approx(scene.diagonal)
    assert info["load_s"] > 0


def test_scene_info_text(capsys):
    assert run_direct(["scene-info", "--scene", BUDDHA, "--detail", "0.05"]) == 0
    assert "triangles" in capsys.readouterr().out


@pytest.mark.parametrize("runner", [run_direct, run_main])
def test_cameras_then_indicators(runner, tmp_path, capsys):
    cams = tmp_path / "cams.csv"
    assert runner(["cameras", "--scene", BUDDHA, "--n", "12", "--out", str(cams)]) == 0
    cameras = read_cameras(cams)
    assert len(cameras) == 12
    out = tmp_path / "ind.csv"
    assert runner(["indicators", "--scene", BUDDHA, "--detail", "0.05", "--cameras", str(cams),
                   "--out", str(out)]) == 0
    table = pd.read_csv(out)
    assert list(table.columns) == ["camera", *INDICATOR_NAMES, *BOUNDS_NAMES,
                                   "camera_normalisation", *NORM_NAMES, *CLIPPED_NAMES]
    assert set(table["camera_normalisation"]) == {DEFAULT_CAMERA_NORMALISATION}
    assert len(table) == 12
    expected = compute_indicators(load_scene(BUDDHA, detail=0.05), cameras[5])
    for name, value in expected.items():
        assert table.loc[5, name] == pytest.approx(value, rel=1e-12), name
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["cameras"] == 12 and report["clipped"] == {}
    # the option reaches the table: Table 2's reading of the same cameras
    assert runner(["indicators", "--scene", BUDDHA, "--detail", "0.05", "--cameras", str(cams),
                   "--camera-normalisation", "table2", "--out", str(out)]) == 0
    table2 = pd.read_csv(out)
    assert set(table2["camera_normalisation"]) == {"table2"}
    assert table2.loc[5, "norm_camera_x"] == pytest.approx((expected["camera_x"] + 10) / 20) \
        or table2.loc[5, "clipped_camera_x"]
    assert not np.allclose(table2["norm_camera_z"], table["norm_camera_z"])


def test_errors_reach_the_user_with_the_file_name(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("generator: {name: buddha}\nextra: 1\n")
    assert run_main(["scene-info", "--scene", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "extra" in err
    assert run_main(["indicators", "--scene", BUDDHA, "--cameras", str(tmp_path / "no.csv"),
                     "--out", str(tmp_path / "o.csv")]) == 2
    assert "no.csv" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        run_direct(["cameras", "--scene", BUDDHA, "--n", "0", "--out", "x.csv"])
    with pytest.raises(SystemExit) as exit_:
        run_main(["indicators", "--scene", BUDDHA, "--cameras", str(tmp_path / "no.csv"),
                  "--camera-normalisation", "metres", "--out", str(tmp_path / "o.csv")])
    assert exit_.value.code == 2
    assert "--camera-normalisation" in capsys.readouterr().err
