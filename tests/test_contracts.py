"""The registry of every artifact (bvhtune.contracts): paths, columns, one error shape, the
generated section of docs/ARCHITECTURE.md, and what the workflow takes from it."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from bvhtune import contracts
from bvhtune.contracts import Artifact, ContractError

REPO = Path(__file__).resolve().parents[1]


def test_architecture_md_holds_the_generated_registry():
    text = (REPO / "docs" / "ARCHITECTURE.md").read_text(encoding="utf-8")
    assert contracts.markdown() in text, (
        "docs/ARCHITECTURE.md is out of date: python -m bvhtune.contracts --write "
        "docs/ARCHITECTURE.md")
    assert contracts.update_markdown(text) == text


def test_paths_fill_their_wildcards_and_keep_the_others():
    assert contracts.path("cameras", "results", scene="car") == "results/car/cameras.csv"
    assert contracts.path("trace", "r", scene="s", objective="render_cost", camera="0007") \
        == "r/traces/s/render_cost/camera_0007.json"
    assert contracts.path("indicators", "r") == "r/{scene}/indicators.csv"
    with pytest.raises(KeyError, match="no artifact 'nope'"):
        contracts.path("nope")


def test_every_stage_module_exists():
    """A module renamed or removed would silently stop rerunning what depends on it."""
    package = REPO / "src" / "bvhtune"
    for stage, modules in contracts.STAGES.items():
        for module in modules:
            assert (package / module).exists(), (stage, module)
        assert contracts.stage_code(stage, package), stage
    for a in contracts.REGISTRY.values():
        assert a.stage in contracts.STAGES, a.name


def test_the_trace_table_columns_are_the_tune_stage_s():
    from bvhtune.tune.baseline import trace_columns

    columns = contracts.columns("traces")
    assert trace_columns() == columns
    assert columns[:4] == ["scene", "camera", "objective", "iteration"]
    assert len(columns) == 4 + 11 + 6 + 2 + 17 + 17
    assert contracts.MEASUREMENT_COLUMNS == ("feasible", "build_s", "render_s", "node_visits",
                                             "triangle_tests", "rays")


def test_a_missing_column_names_the_file_and_the_column(tmp_path):
    path = tmp_path / "splits.csv"
    pd.DataFrame({"split": [0], "scene": ["s"], "camera": [1], "role": ["train"]}
                 ).to_csv(path, index=False)
    with pytest.raises(ContractError, match=r"splits\.csv: the split table lacks the "
                                            r"column\(s\) \['split_seed'\]"):
        contracts.read_table(path, "splits")


def test_a_wrong_dtype_names_the_file_and_the_column(tmp_path):
    path = tmp_path / "splits.csv"
    pd.DataFrame({"split": ["a"], "split_seed": [1], "scene": ["s"], "camera": [1],
                  "role": ["train"]}).to_csv(path, index=False)
    with pytest.raises(ContractError, match=r"splits\.csv: column 'split' of the split table "
                                            r"must be int, found "):
        contracts.read_table(path, "splits")


def test_a_writer_that_lost_a_column_fails_before_writing(tmp_path):
    path = tmp_path / "splits.csv"
    with pytest.raises(ContractError, match="lacks the column"):
        contracts.write_table(pd.DataFrame({"split": [0]}), path, "splits")
    assert not path.exists()
    table = pd.DataFrame({"split": [0], "split_seed": [3], "scene": ["s"], "camera": [1],
                          "role": ["train"], "extra": [1.5]})
    contracts.write_table(table, path, "splits")
    assert contracts.read_table(path, "splits").equals(table)  # extra columns are allowed


def test_a_new_stage_registers_its_artifacts():
    with pytest.raises(ValueError, match="stage 'nowhere' is not in STAGES"):
        contracts.register(Artifact("x_table", "x/x.csv", "nowhere", columns=("a:int",)))
    with pytest.raises(ValueError, match="needs a dtype"):
        Artifact("x_table", "x/x.csv", "metrics", columns=("a",))
    with pytest.raises(ValueError, match="registered twice"):
        contracts.register(Artifact("splits", "elsewhere.csv", "evaluate"))


def test_the_module_needs_only_the_standard_library():
    """The workflow loads it by path in Snakemake's own process (common.smk)."""
    import subprocess
    import sys

    code = ("import sys, importlib.util as u; s = u.spec_from_file_location('c', sys.argv[1]); "
            "m = u.module_from_spec(s); sys.modules['c'] = m; s.loader.exec_module(m); "
            "assert m.path('cameras', 'r', scene='x') == 'r/x/cameras.csv'; "
            "assert not {'numpy', 'pandas', 'bvhtune'} & set(sys.modules)")
    for module in ("contracts.py", "scene/detail.py", "atomic.py"):
        subprocess.run([sys.executable, "-c", code if module == "contracts.py" else
                        code.split("; assert")[0] + "; assert not {'numpy', 'pandas'} & "
                        "set(sys.modules)", str(REPO / "src" / "bvhtune" / module)],
                       check=True, timeout=60)


def test_paper_detail_is_resolved_from_the_scene_file(tmp_path):
    from bvhtune.scene.detail import profile_detail, resolve_detail

    scene = tmp_path / "s.yaml"
    scene.write_text("name: s\ngenerator: {name: sponza, detail: 0.5, paper_detail: 2.0}\n")
    meshes = tmp_path / "m.yaml"
    meshes.write_text("name: m\nmeshes: [{file: m.obj}]\n")
    assert resolve_detail(scene, "paper") == 2.0
    assert resolve_detail(scene, 0.25) == 0.25 and resolve_detail(scene, None) is None
    assert profile_detail(scene, {"s": "paper"}, "s") == 2.0
    assert profile_detail(meshes, 0.5, "m") is None  # no effect on a scene of meshes
    scene.write_text("name: s\ngenerator: {name: sponza, paper_detail: -1}\n")
    with pytest.raises(ValueError, match=r"s\.yaml: generator\.paper_detail must be a "
                                         r"positive number"):
        resolve_detail(scene, "paper")
