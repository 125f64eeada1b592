"""Real scenes as users bring them: MTL read as its specification means it, a ground quad, and
messages that name the scene file, the ``meshes[i]`` key and the mesh file (issue 17).

The OBJ/MTL files are in tests/data/mtl (see its README)."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from bvhtune.scene import load_scene
from bvhtune.scene.cameras import Camera
from bvhtune.scene.loader import SceneFileError, SceneWarning

DATA = Path(__file__).resolve().parent / "data" / "mtl"

# the glass-mode file's one warning is checked in its own test; elsewhere it is expected noise
pytestmark = pytest.mark.filterwarnings("ignore:.*illum is a hint:bvhtune.scene.loader.SceneWarning")


def scene_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scene.yaml"
    path.write_text(text.replace("DATA", str(DATA)), encoding="utf-8")
    return path


def kinds(scene) -> dict[str, str]:
    return {m.name: m.kind for m in scene.materials}


def test_glass_modes_with_d_1_are_opaque_and_summed_up_in_one_warning(tmp_path):
    path = scene_file(tmp_path, "meshes:\n  - file: DATA/exporter_glass_modes.obj\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_scene(path)
    assert kinds(scene) == {"wall": "diffuse", "floor": "diffuse", "shelf": "diffuse",
                            "window": "dielectric", "lamp": "emissive", "chrome": "diffuse"}
    window = scene.materials[scene.material_index("window")]
    assert window.ior == pytest.approx(1.45)
    mtl_warnings = [str(w.message) for w in caught
                    if issubclass(w.category, SceneWarning) and "illum" in str(w.message)]
    assert len(mtl_warnings) == 1, mtl_warnings  # one per file, not one per material
    message = mtl_warnings[0]
    assert str(path) in message and "meshes[0]" in message and "exporter_glass_modes.obj" in message
    assert "2 materials have illum 4 but d = 1" in message  # wall, floor (window has d 0.2)
    assert "1 material has illum 9" in message              # shelf
    assert "1 material has illum 3 (mirror) but Ks = 0" in message  # chrome


def test_the_emitter_keeps_its_emission(tmp_path):
    scene = load_scene(scene_file(tmp_path, "meshes:\n  - file: DATA/exporter_glass_modes.obj\n"))
    lamp = scene.materials[scene.material_index("lamp")]
    np.testing.assert_allclose(lamp.emission, [5, 5, 4])
    assert len(scene.light_triangles) == 2


@pytest.mark.parametrize("mesh, problem", [("empty.obj", "no triangles"),
                                           ("nan_vertex.obj", "NaN or infinite")])
def test_a_bad_mesh_beside_another_is_an_error_naming_all_three(tmp_path, mesh, problem):
    # an empty OBJ used to vanish without a word; a NaN named only the mesh file
    path = scene_file(tmp_path, "meshes:\n  - file: DATA/exporter_glass_modes.obj\n"
                                f"  - file: DATA/{mesh}\n")
    with pytest.raises(SceneFileError) as error:
        load_scene(path)
    message = str(error.value)
    assert str(path) in message and "meshes[1]" in message and mesh in message
    assert problem in message


def test_the_degenerate_triangle_warning_names_the_mesh_file(tmp_path):
    path = scene_file(tmp_path, "meshes:\n  - file: DATA/exporter_glass_modes.obj\n"
                                "  - file: DATA/one_degenerate.obj\n")
    with pytest.warns(SceneWarning, match=r"meshes\[1\] \(mesh file .*one_degenerate\.obj\): "
                                          r"dropped 1 degenerate"):
        scene = load_scene(path)
    assert scene.num_triangles == 12 + 1


def test_a_camera_along_the_up_vector_fails_at_load_naming_its_key(tmp_path):
    path = scene_file(tmp_path, "meshes:\n  - file: DATA/exporter_glass_modes.obj\n"
                                "cameras:\n  - {position: [0, 1, 5], target: [0, 0, 0]}\n"
                                "  - {position: [0, 5, 0], target: [0, 0, 0]}\n")
    with pytest.raises(SceneFileError, match=re.escape(f"{path}: cameras[1]") + ".*up vector"):
        load_scene(path)
    # nearly vertical is still a camera
    Camera(np.array([0.0, 5.0, 0.0]), np.array([1e-3, 0.0, 0.0]), 45.0)
    with pytest.raises(ValueError, match="up vector"):
        Camera(np.array([0.0, -5.0, 0.0]), np.array([0.0, 0.0, 0.0]), 45.0)


def test_ground_adds_an_upward_quad_under_the_geometry(tmp_path):
    path = scene_file(tmp_path, "meshes:\n  - file: DATA/exporter_glass_modes.obj\n"
                                "materials: {grass: {albedo: [0.2, 0.5, 0.1]}}\n"
                                "ground: {material: grass}\n")
    scene = load_scene(path)
    ground = scene.mesh_names.index("ground")
    triangles = scene.triangles[scene.triangle_mesh == ground]
    assert len(triangles) == 2
    v = scene.vertices[triangles]
    assert np.all(v[..., 1] == 0.0)  # the lowest y of the quads
    normals = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    assert np.all(normals[:, 1] > 0) and np.allclose(normals[:, [0, 2]], 0)
    side = float(v[..., 0].max() - v[..., 0].min())
    # 4 x the diagonal of the quads' box (x 0..11, y 0..1, z 0)
    assert side == pytest.approx(4 * np.sqrt(11 ** 2 + 1), rel=1e-6)
    assert scene.materials[scene.triangle_material[scene.triangle_mesh == ground][0]].name == "grass"


def test_ground_checks_its_values(tmp_path):
    base = "meshes:\n  - file: DATA/exporter_glass_modes.obj\n"
    with pytest.raises(SceneFileError, match=r"ground\.material"):
        load_scene(scene_file(tmp_path, base + "ground: {material: nothing}\n"))
    with pytest.raises(SceneFileError, match=r"ground\.size"):
        load_scene(scene_file(tmp_path, base + "ground: {size: -1}\n"))
    with pytest.raises(SceneFileError, match=r"ground"):
        load_scene(scene_file(tmp_path, base + "ground: {colour: red}\n"))
    scene = load_scene(scene_file(tmp_path, base + "ground: {height: -2, size: 10}\n"))
    ground = scene.mesh_names.index("ground")
    v = scene.vertices[scene.triangles[scene.triangle_mesh == ground]]
    assert np.all(v[..., 1] == -2.0) and float(v[..., 2].max() - v[..., 2].min()) == 10.0


def test_render_json_carries_the_loader_warnings(tmp_path, capsys):
    from bvhtune.cli.main import main

    path = scene_file(tmp_path, "meshes:\n  - file: DATA/exporter_glass_modes.obj\n"
                                "  - file: DATA/one_degenerate.obj\n")
    out = tmp_path / "frame.png"
    assert main(["render", "--scene", str(path), "--width", "8", "--height", "6", "--spp", "1",
                 "--out", str(out), "--json"]) == 0
    import json
    record = json.loads(capsys.readouterr().out)
    assert any("illum is a hint" in w for w in record["warnings"])
    assert any("one_degenerate.obj" in w and "dropped 1 degenerate" in w for w in record["warnings"])
    # without --json the same warnings go to stderr
    assert main(["render", "--scene", str(path), "--width", "8", "--height", "6", "--spp", "1",
                 "--out", str(out)]) == 0
    assert "warning: " in capsys.readouterr().err


def test_scene_info_says_where_the_geometry_comes_from(tmp_path):
    from conftest import REPO

    assert load_scene(REPO / "scenes" / "cornell_box.yaml").summary()["origin"] == "meshes"
    import yaml
    spec = yaml.safe_load((REPO / "scenes" / "sponza.yaml").read_text())
    spec["generator"]["detail"] = 0.02
    path = tmp_path / "sponza.yaml"
    path.write_text(yaml.safe_dump(spec))
    assert load_scene(path).origin == "stand-in sponza"
