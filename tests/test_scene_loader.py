"""Scene files and real meshes: the OBJ files in scenes/meshes, other formats, and every error."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

from bvhtune.scene import SceneFileError, SceneWarning, load_scene
from bvhtune.scene.loader import material_from_mtl

SCENES = Path(__file__).resolve().parents[1] / "scenes"


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# ------------------------------------------------------------------ the real files in scenes/meshes
def test_bunny_loads_with_a_warning_about_its_missing_mtl(mesh_dir):
    with pytest.warns(SceneWarning, match=r"bunny\.mtl not found"):
        scene = load_scene(mesh_dir / "bunny.obj")
    assert scene.num_triangles == 28576
    assert [m.name for m in scene.materials] == ["default"]
    assert scene.materials[0].kind == "diffuse"
    assert scene.num_meshes == 1


def shoelace(points_xz):
    x, z = np.asarray(points_xz, dtype=float).T
    return 0.5 * abs(np.dot(x, np.roll(z, 1)) - np.dot(z, np.roll(x, 1)))


def test_cornell_box_geometry_materials_and_light(mesh_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing dropped, nothing defaulted
        scene = load_scene(mesh_dir / "CornellBox-Original.obj")
    assert scene.num_triangles == 36 and scene.num_meshes == 8
    kinds = {m.name: m.kind for m in scene.materials}
    assert kinds["light"] == "emissive" and kinds["leftWall"] == "diffuse"
    light = scene.materials[scene.material_index("light")]
    np.testing.assert_allclose(light.emission, (17, 12, 4))
    np.testing.assert_allclose(scene.materials[scene.material_index("leftWall")].albedo,
                               (0.63, 0.065, 0.05))
    # the floor quad of the file (relative indices, tab-separated vertices in places)
    floor = scene.mesh_names.index(next(n for n in scene.mesh_names if n.endswith("floor")))
    expected = shoelace([(-1.01, 0.99), (1.00, 0.99), (1.00, -1.04), (-0.99, -1.04)])
    assert scene.triangle_areas[scene.triangle_mesh == floor].sum() == pytest.approx(expected,
                                                                                     rel=1e-5)
    lights = scene.light_triangles
    assert len(lights) == 2
    assert scene.triangle_areas[lights].sum() == pytest.approx(0.47 * 0.38, rel=1e-5)
    np.testing.assert_allclose(scene.vertices[scene.triangles[lights]][..., 1], 1.98, atol=1e-6)


def test_cornell_box_sphere_has_a_mirror_and_a_glass_sphere(mesh_dir):
    scene = load_scene(mesh_dir / "CornellBox-Sphere.obj")
    by_name = {m.name: m for m in scene.materials}
    assert by_name["leftSphere"].kind == "specular"
    np.testing.assert_allclose(by_name["leftSphere"].albedo, 0.95)
    assert by_name["rightSphere"].kind == "dielectric"
    assert by_name["rightSphere"].ior == pytest.approx(2.5)
    assert by_name["light"].kind == "emissive"
    assert scene.material_kinds()["specular"] == 1088 == scene.material_kinds()["dielectric"]


def test_cornell_box_scene_file_references_the_mesh_inside_the_repository(mesh_dir):
    scene = load_scene(SCENES / "cornell_box.yaml")
    assert scene.num_triangles == 36 and len(scene.light_triangles) == 2
    assert len(scene.camera_points) == 2


def test_yaml_material_replaces_the_file_material_of_that_name(tmp_path, mesh_dir):
    f = write(tmp_path / "s.yaml", f"""
meshes:
  - file: {mesh_dir / 'CornellBox-Original.obj'}
materials:
  leftWall: {{kind: specular, albedo: 0.9}}
""")
    scene = load_scene(f)
    assert scene.materials[scene.material_index("leftWall")].kind == "specular"


# ------------------------------------------------------------------------ MTL mapping
@pytest.mark.parametrize("kwargs, kind", [
    ({"kd": [0.5, 0.5, 0.5]}, "diffuse"),
    ({"kd": [0.1] * 3, "ks": [0.8] * 3, "ns": 50.0}, "glossy"),
    ({"kd": [0.5] * 3, "ks": [0.2] * 3, "ns": 50.0, "illum": ["2"]}, "diffuse"),
    ({"ks": [0.9] * 3, "illum": ["3"]}, "specular"),
    ({"ni": ["1.3"], "illum": ["4"], "d": ["0.5"]}, "dielectric"),
    ({"ni": ["1.3"], "illum": ["7"], "tf": ["0.1", "0.1", "0.1"]}, "dielectric"),
    # illum is a hint: glass modes with d = 1 and the exporters' Tf 1 1 1 (or none) are opaque
    ({"kd": [0.5] * 3, "illum": ["4"]}, "diffuse"),
    ({"kd": [0.5] * 3, "illum": ["4"], "d": ["1"], "tf": ["1", "1", "1"]}, "diffuse"),
    ({"kd": [0.5] * 3, "illum": ["6"], "tf": ["0", "0", "0"]}, "diffuse"),
    # a filter under a non-transparent illumination model passes nothing
    ({"kd": [0.5] * 3, "illum": ["2"], "tf": ["0.1", "0.1", "0.1"]}, "diffuse"),
    # a mirror mode without a specular colour would be black: not a mirror
    ({"kd": [0.5] * 3, "ks": [0.0] * 3, "illum": ["3"]}, "diffuse"),
    ({"d": ["0.5"]}, "dielectric"),
    ({"tr": ["0.25"]}, "dielectric"),
    ({"kd": [0.5] * 3, "ke": ["1", "2", "3"]}, "emissive"),
])
def test_mtl_rules(kwargs, kind):
    assert material_from_mtl("m", kwargs).kind == kind


def test_mtl_glossy_roughness_follows_the_phong_exponent():
    m = material_from_mtl("m", {"kd": [0.0] * 3, "ks": [0.9] * 3, "ns": 98.0})
    assert m.roughness == pytest.approx((math.sqrt(2 / 100), math.sqrt(2 / 100)))


# --------------------------------------------------------------------- other formats
@pytest.mark.parametrize("suffix", [".ply", ".stl", ".glb"])
def test_other_formats_load_through_trimesh(tmp_path, suffix):
    box = trimesh.creation.box(extents=(2, 2, 2))
    path = tmp_path / f"box{suffix}"
    box.export(path)
    scene = load_scene(path)
    assert scene.num_triangles == 12
    assert scene.triangle_areas.sum() == pytest.approx(24.0)
    assert scene.diagonal == pytest.approx(math.sqrt(12))


def test_glb_pbr_material_and_node_transform(tmp_path):
    box = trimesh.creation.box()
    box.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(
        baseColorFactor=[230, 230, 230, 255], metallicFactor=1.0, roughnessFactor=0.0))
    tscene = trimesh.Scene()
    tscene.add_geometry(box, transform=trimesh.transformations.translation_matrix((10, 0, 0)))
    path = tmp_path / "chrome.glb"
    tscene.export(path)
    scene = load_scene(path)
    assert [m.kind for m in scene.materials] == ["specular"]
    np.testing.assert_allclose(scene.bounds, [[9.5, -0.5, -0.5], [10.5, 0.5, 0.5]], atol=1e-6)


def test_mesh_transform_scale_rotate_translate(tmp_path):
    trimesh.creation.box(extents=(1, 2, 3)).export(tmp_path / "b.ply")
    f = write(tmp_path / "t.yaml", """
meshes:
  - file: b.ply
    transform: {scale: 2, rotate: [0, 90, 0], translate: [5, 0, 0]}
  - file: b.ply
    transform:
      matrix: [[1, 0, 0, 0], [0, 1, 0, 100], [0, 0, 1, 0], [0, 0, 0, 1]]
""")
    scene = load_scene(f)
    assert scene.num_meshes == 2  # the same file placed twice: two meshes
    first = scene.vertices[scene.triangles[scene.triangle_mesh == 0].reshape(-1)]
    # scaled to 2 x 4 x 6, then turned 90 degrees about y: x and z extents swap
    np.testing.assert_allclose(first.min(axis=0), [5 - 3, -2, -1], atol=1e-5)
    np.testing.assert_allclose(first.max(axis=0), [5 + 3, 2, 1], atol=1e-5)
    second = scene.vertices[scene.triangles[scene.triangle_mesh == 1].reshape(-1)]
    np.testing.assert_allclose(second.min(axis=0), [-0.5, 99, -1.5], atol=1e-5)


def test_lights_section_adds_an_emissive_quad(tmp_path):
    trimesh.creation.box().export(tmp_path / "b.stl")
    f = write(tmp_path / "l.yaml", """
meshes: [{file: b.stl}]
materials:
  lamp: {kind: emissive, emission: 10}
lights:
  - corners: [[0, 2, 0], [1, 2, 0], [1, 2, 1], [0, 2, 1]]
    material: lamp
environment: {top: 1e-1}
""")
    scene = load_scene(f)
    assert scene.mesh_names[-1] == "light_0"
    assert len(scene.light_triangles) == 2
    assert scene.triangle_areas[scene.light_triangles].sum() == pytest.approx(1.0)
    np.testing.assert_allclose(scene.environment.top, 0.1)  # "1e-1" read as a number


# --------------------------------------------------------------------------- detail
def test_detail_override_and_paper_detail(tmp_path):
    f = write(tmp_path / "b.yaml", """
generator: {name: buddha, detail: 0.05, paper_detail: 0.2}
materials: {statue: {}, stone: {}, ground: {}}
""")
    small, override, paper = load_scene(f), load_scene(f, detail=0.1), load_scene(f, "paper")
    assert small.num_triangles < override.num_triangles < paper.num_triangles
    assert paper.num_triangles == load_scene(f, detail=0.2).num_triangles
    assert len(small.camera_points) == 4  # no cameras given: the default orbit
    with pytest.raises(ValueError, match="detail"):
        load_scene(f, detail=-1)


# --------------------------------------------------------------------------- errors
def test_unknown_keys_are_named_with_the_file(tmp_path):
    f = write(tmp_path / "bad.yaml", "generator: {name: buddha}\ncolour: red\n")
    with pytest.raises(SceneFileError, match=r"bad\.yaml.*unknown key 'colour'"):
        load_scene(f)
    f = write(tmp_path / "bad2.yaml", """
generator: {name: buddha}
materials: {statue: {colour: red}, stone: {}, ground: {}}
""")
    with pytest.raises(SceneFileError, match=r"bad2\.yaml.*'materials\.statue\.colour'"):
        load_scene(f)
    f = write(tmp_path / "bad3.yaml", """
generator: {name: sponza, settings: {pillars: 3}}
""")
    with pytest.raises(SceneFileError, match=r"bad3\.yaml.*'generator\.settings\.pillars'"):
        load_scene(f)
    f = write(tmp_path / "bad4.yaml", """
meshes: [{file: x.obj, transfrom: {}}]
""")
    with pytest.raises(SceneFileError, match=r"bad4\.yaml.*'meshes\[0\]\.transfrom'"):
        load_scene(f)


def test_wrong_values_are_named_with_the_file(tmp_path):
    f = write(tmp_path / "v.yaml", """
generator: {name: buddha}
materials: {statue: {albedo: [1, 2]}, stone: {}, ground: {}}
""")
    with pytest.raises(SceneFileError, match=r"v\.yaml.*materials\.statue\.albedo"):
        load_scene(f)
    f = write(tmp_path / "g.yaml", "generator: {name: teapot}\n")
    with pytest.raises(SceneFileError, match=r"g\.yaml.*generator\.name.*teapot"):
        load_scene(f)
    f = write(tmp_path / "both.yaml", "generator: {name: buddha}\nmeshes: []\n")
    with pytest.raises(SceneFileError, match=r"both\.yaml.*exactly one"):
        load_scene(f)
    f = write(tmp_path / "cam.yaml", """
generator: {name: buddha}
materials: {statue: {}, stone: {}, ground: {}}
cameras: [{position: [0, 1, 0], target: [0, 1, 0]}]
""")
    with pytest.raises(SceneFileError, match=r"cam\.yaml.*cameras\[0\]"):
        load_scene(f)


def test_missing_mesh_file(tmp_path):
    f = write(tmp_path / "m.yaml", "meshes: [{file: nowhere.obj}]\n")
    with pytest.raises(SceneFileError, match=r"m\.yaml.*meshes\[0\]\.file.*nowhere\.obj"):
        load_scene(f)


def test_undefined_material_names(tmp_path):
    trimesh.creation.box().export(tmp_path / "b.ply")
    f = write(tmp_path / "u.yaml", "meshes: [{file: b.ply, material: marble}]\n")
    with pytest.raises(SceneFileError, match=r"u\.yaml.*meshes\[0\]\.material.*'marble'"):
        load_scene(f)
    f = write(tmp_path / "slot.yaml", "generator: {name: buddha}\nmaterials: {statue: {}}\n")
    with pytest.raises(SceneFileError, match=r"slot\.yaml.*'stone', 'ground'"):
        load_scene(f)
    f = write(tmp_path / "light.yaml", """
meshes: [{file: b.ply}]
lights: [{corners: [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], material: sun}]
""")
    with pytest.raises(SceneFileError, match=r"light\.yaml.*lights\[0\]\.material.*'sun'"):
        load_scene(f)


def test_nan_vertices_and_empty_meshes(tmp_path):
    nan = write(tmp_path / "nan.obj", "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(SceneFileError, match=r"nan\.obj.*NaN or infinite"):
        load_scene(nan)
    inf = write(tmp_path / "inf.obj", "v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(SceneFileError, match=r"inf\.obj.*NaN or infinite"):
        load_scene(inf)
    empty = write(tmp_path / "empty.obj", "v 0 0 0\nv 1 0 0\n")  # a point cloud to trimesh
    with pytest.warns(SceneWarning, match="skipped 1 non-triangle"), \
            pytest.raises(SceneFileError, match=r"empty\.obj.*no triangles"):
        load_scene(empty)
    f = write(tmp_path / "e.yaml", "meshes: [{file: empty.obj}]\n")
    with pytest.warns(SceneWarning), pytest.raises(SceneFileError, match=r"e\.yaml.*no triangles"):
        load_scene(f)


def test_degenerate_triangles_are_dropped_with_their_count(tmp_path):
    obj = write(tmp_path / "deg.obj", """v 0 0 0
v 1 0 0
v 0 1 0
v 2 0 0
v 9 9 9
f 1 2 3
f 1 2 4
f 1 1 3
""")  # triangle 2 is collinear (zero area), triangle 3 repeats a vertex
    with pytest.warns(SceneWarning, match=r"deg\.obj.*dropped 2 degenerate"):
        scene = load_scene(obj)
    assert scene.num_triangles == 1
    assert len(scene.vertices) == 3  # unused vertices (4 and 5) dropped: bbox is honest
    np.testing.assert_allclose(scene.bounds, [[0, 0, 0], [1, 1, 0]])
    only = write(tmp_path / "only.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    with pytest.warns(SceneWarning), pytest.raises(SceneFileError, match="no triangles"):
        load_scene(only)


def test_not_a_scene_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.yaml"):
        load_scene(tmp_path / "missing.yaml")
    f = write(tmp_path / "s.txt", "hello")
    with pytest.raises(SceneFileError, match=r"s\.txt"):
        load_scene(f)
    f = write(tmp_path / "broken.yaml", "generator: [unclosed\n")
    with pytest.raises(SceneFileError, match=r"broken\.yaml.*YAML"):
        load_scene(f)
