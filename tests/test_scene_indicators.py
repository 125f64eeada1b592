"""The 17 Table 2 indicators against hand-computed values, and the §4.2 normalisation."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import trimesh

from bvhtune.scene.cameras import Camera
from bvhtune.scene.indicators import (BOUNDS_NAMES, CAMERA_NORMALISATIONS, CLIPPED_NAMES,
                                      DEFAULT_CAMERA_NORMALISATION, INDICATOR_NAMES,
                                      INDICATOR_RANGES, NORM_NAMES, compute_indicators,
                                      indicator_table, normalise_indicators, scene_bounds,
                                      scene_indicators)
from bvhtune.scene.model import Environment, Material, Scene

CAMERA = Camera((1.0, 2.0, 3.0), (4.0, 5.0, 6.0), 30.0)


def unit_cube(environment=Environment()) -> Scene:
    box = trimesh.creation.box(extents=(1, 1, 1))  # a real 12-triangle unit cube
    return Scene("cube", box.vertices, box.faces, np.zeros(12, int), np.zeros(12, int),
                 ["cube"], [Material("white")], environment)


def two_meshes() -> Scene:
    """Mesh A: triangles of area 0.5 and 2 (glossy, alpha 0.25 x 0.64); mesh B: a 3 x 3
    square at z = 4 (two triangles of 4.5, emissive).  Bounding box (0,0,0)-(3,3,4)."""
    vertices = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (2, 0, 0), (0, 2, 0),
                (0, 0, 4), (3, 0, 4), (3, 3, 4), (0, 3, 4)]
    triangles = [(0, 1, 2), (0, 3, 4), (5, 6, 7), (5, 7, 8)]
    materials = [Material("brushed", "glossy", 0.9, roughness=(0.25, 0.64)),
                 Material("lamp", "emissive", 0.8, emission=(5, 5, 5))]
    return Scene("two", vertices, triangles, [0, 0, 1, 1], [0, 0, 1, 1], ["A", "B"], materials,
                 Environment(top=(1, 1, 1)))


def test_indicator_names_are_table_2_in_order():
    assert len(INDICATOR_NAMES) == 17 == len(set(INDICATOR_NAMES))
    assert INDICATOR_NAMES[:3] == ("num_meshes", "num_triangles", "num_lights")
    assert INDICATOR_NAMES[-2:] == ("var_tri_size_mean", "var_tri_size_var")
    assert set(INDICATOR_RANGES) == set(INDICATOR_NAMES)


def test_unit_cube_by_hand():
    values = compute_indicators(unit_cube(), CAMERA)
    assert list(values) == list(INDICATOR_NAMES)
    assert values["num_meshes"] == 1
    assert values["num_triangles"] == 12
    assert values["num_lights"] == 0  # no emissive triangles, black environment
    assert values["extent"] == pytest.approx(math.sqrt(3))
    assert values["total_area"] == pytest.approx(6 / 3)  # area 6 / diagonal^2 3
    assert values["area_per_mesh"] == pytest.approx(2.0)
    assert values["light_area"] == 0
    assert values["diffuse_ratio"] == pytest.approx(1.0)
    assert values["var_tri_size_mean"] == pytest.approx(0.0, abs=1e-15)  # all areas 0.5
    assert values["var_tri_size_var"] == pytest.approx(0.0, abs=1e-15)


def test_environment_counts_as_a_light_when_it_emits():
    assert compute_indicators(unit_cube(Environment(top=(0, 0, 0), bottom=(0.1, 0, 0))),
                              CAMERA)["num_lights"] == 1


def test_two_meshes_of_known_areas_by_hand():
    values = compute_indicators(two_meshes(), CAMERA)
    d2 = 3 ** 2 + 3 ** 2 + 4 ** 2  # 34
    assert values["extent"] == pytest.approx(math.sqrt(d2))
    assert values["num_meshes"] == 2 and values["num_triangles"] == 4
    assert values["num_lights"] == 2  # mesh B and the environment
    assert values["total_area"] == pytest.approx(11.5 / d2)
    assert values["light_area"] == pytest.approx(9 / d2)
    assert values["area_per_mesh"] == pytest.approx(11.5 / d2 / 2)
    # VarTriSize_A = var(0.5, 2) / d2^2 = 0.75^2 / d2^2, VarTriSize_B = 0
    var_a = 0.75 ** 2 / d2 ** 2
    assert values["var_tri_size_mean"] == pytest.approx(var_a / 2)
    assert values["var_tri_size_var"] == pytest.approx((var_a / 2) ** 2)
    # glossy share sqrt(0.25 * 0.64) = 0.4 on area 2.5, emissive 1 on area 9
    assert values["diffuse_ratio"] == pytest.approx((2.5 * 0.4 + 9 * 1.0) / 11.5)


def test_camera_at_a_known_place():
    values = compute_indicators(unit_cube(), CAMERA)
    assert [values[n] for n in ("camera_x", "camera_y", "camera_z")] == [1, 2, 3]
    assert [values[n] for n in ("target_x", "target_y", "target_z")] == [4, 5, 6]
    assert values["vertical_fov"] == 30
    norm = normalise_indicators(values, "section4.2")
    assert norm["norm_camera_x"] == pytest.approx((1 + 1e4) / 2e4)
    assert norm["norm_target_z"] == pytest.approx((6 + 1e4) / 2e4)
    assert norm["norm_vertical_fov"] == pytest.approx(30 / 180)
    assert norm["norm_num_triangles"] == pytest.approx(12 / 1e7)
    assert not any(norm[n] for n in CLIPPED_NAMES)


def test_mirrors_and_glass_have_zero_diffuse_ratio():
    box = trimesh.creation.box()
    for kind in ("specular", "dielectric"):
        scene = Scene("m", box.vertices, box.faces, np.zeros(12, int), np.zeros(12, int), ["m"],
                      [Material("m", kind)])
        assert compute_indicators(scene, CAMERA)["diffuse_ratio"] == 0.0


def test_normalisation_clips_and_flags_values_outside_the_ranges():
    raw = compute_indicators(unit_cube(), CAMERA)
    raw.update(num_triangles=2e7, camera_x=-2e4, camera_y=0.0, var_tri_size_mean=5e-3,
               total_area=12.0)
    norm = normalise_indicators(raw, "section4.2")
    assert norm["norm_num_triangles"] == 1.0 and norm["clipped_num_triangles"]
    assert norm["norm_camera_x"] == 0.0 and norm["clipped_camera_x"]
    assert norm["norm_camera_y"] == pytest.approx(0.5) and not norm["clipped_camera_y"]
    assert norm["norm_var_tri_size_mean"] == pytest.approx(0.5)
    assert norm["norm_total_area"] == 1.0 and norm["clipped_total_area"]
    assert all(0.0 <= norm[n] <= 1.0 for n in NORM_NAMES)
    # exactly at the maxima: not clipped
    raw.update(num_triangles=1e7, camera_x=1e4)
    norm = normalise_indicators(raw, "section4.2")
    assert norm["norm_num_triangles"] == 1.0 and not norm["clipped_num_triangles"]
    assert norm["norm_camera_x"] == 1.0 and not norm["clipped_camera_x"]


def test_normalisation_rejects_missing_and_non_finite_values():
    raw = compute_indicators(unit_cube(), CAMERA)
    with pytest.raises(ValueError, match="extent"):
        normalise_indicators({k: v for k, v in raw.items() if k != "extent"}, "section4.2")
    with pytest.raises(ValueError, match="diffuse_ratio"):
        normalise_indicators({**raw, "diffuse_ratio": float("nan")}, "section4.2")


def test_dataframe_normalisation_matches_the_mapping_one():
    scene = two_meshes()
    cams = [CAMERA, Camera((-3e4, 0, 0), (0, 0, 0), 90.0)]
    table = indicator_table(scene, cams, "section4.2")
    assert list(table.columns) == ["camera", *INDICATOR_NAMES, *BOUNDS_NAMES,
                                   "camera_normalisation", *NORM_NAMES, *CLIPPED_NAMES]
    assert table["camera"].tolist() == [0, 1]
    assert set(table["camera_normalisation"]) == {"section4.2"}
    for i, cam in enumerate(cams):
        norm = normalise_indicators(compute_indicators(scene, cam), "section4.2")
        for name, value in norm.items():
            assert table.loc[i, name] == value, name
    assert bool(table.loc[1, "clipped_camera_x"]) and not bool(table.loc[0, "clipped_camera_x"])
    assert isinstance(normalise_indicators(table[list(INDICATOR_NAMES)], "section4.2"), pd.DataFrame)


def test_scene_part_is_cached_on_the_scene():
    scene = two_meshes()
    first = scene_indicators(scene)
    assert scene._derived["scene_indicators"] == first
    first["num_meshes"] = -1.0  # callers get a copy; the cache is not theirs to change
    assert scene_indicators(scene)["num_meshes"] == 2
    with pytest.raises(ValueError):  # the arrays the cache depends on are read-only
        scene.vertices[0, 0] = 7.0


def test_var_tri_size_uses_areas_normalised_by_the_squared_diagonal():
    # the same shape at 1000 x the scale has the same normalised indicators
    small = two_meshes()
    big = Scene("big", small.vertices * 1000.0, small.triangles, small.triangle_mesh,
                small.triangle_material, small.mesh_names, small.materials, small.environment)
    a, b = scene_indicators(small), scene_indicators(big)
    for name in ("total_area", "light_area", "area_per_mesh", "var_tri_size_mean",
                 "var_tri_size_var"):
        assert b[name] == pytest.approx(a[name], rel=1e-6), name
    assert b["extent"] == pytest.approx(1000 * a["extent"])


# -- the camera normalisation: Table 2's -10..10, §4.2's 1e4, or the scene's bounding box ----
def test_table2_reading_maps_minus_ten_to_ten():
    raw = compute_indicators(unit_cube(), CAMERA)  # camera (1, 2, 3), target (4, 5, 6)
    norm = normalise_indicators(raw, "table2")
    assert norm["norm_camera_x"] == pytest.approx(11 / 20)
    assert norm["norm_target_z"] == pytest.approx(16 / 20)
    assert not norm["clipped_camera_x"]
    norm = normalise_indicators({**raw, "camera_x": -10.5, "target_y": 10.0}, "table2")
    assert norm["norm_camera_x"] == 0.0 and norm["clipped_camera_x"]
    assert norm["norm_target_y"] == 1.0 and not norm["clipped_target_y"]
    # the other indicators do not depend on the camera reading
    for name in INDICATOR_NAMES:
        if not name.startswith(("camera_", "target_")):
            assert norm[f"norm_{name}"] == normalise_indicators(raw, "section4.2")[f"norm_{name}"]


def test_scene_reading_is_the_box_centre_plus_minus_half_its_diagonal():
    scene = two_meshes()  # bounding box (0,0,0)-(3,3,4): centre (1.5, 1.5, 2), diagonal sqrt(34)
    d = math.sqrt(34)
    assert scene_bounds(scene) == dict(zip(BOUNDS_NAMES, (0.0, 0.0, 0.0, 3.0, 3.0, 4.0)))
    raw = {**compute_indicators(scene, CAMERA), **scene_bounds(scene)}
    norm = normalise_indicators(raw, "scene")
    assert norm["norm_camera_x"] == pytest.approx(0.5 + (1 - 1.5) / d)
    assert norm["norm_camera_z"] == pytest.approx(0.5 + (3 - 2) / d)
    assert norm["norm_target_x"] == pytest.approx(0.5 + (4 - 1.5) / d)
    assert not norm["clipped_target_x"]
    assert norm["norm_target_y"] == 1.0 and norm["clipped_target_y"]  # 3.5 > d / 2 above
    # the box's corners are inside; a camera a diagonal away is clipped
    corner = normalise_indicators({**raw, "camera_x": 0.0, "camera_z": 4.0}, "scene")
    assert 0.0 < corner["norm_camera_x"] < corner["norm_camera_z"] < 1.0
    far = normalise_indicators({**raw, "camera_x": 1.5 + d}, "scene")
    assert far["norm_camera_x"] == 1.0 and far["clipped_camera_x"]
    # the box may also be given apart from the indicators
    alone = normalise_indicators(compute_indicators(scene, CAMERA), "scene",
                                 bounds=[[0, 0, 0], [3, 3, 4]])
    assert alone == norm


def test_only_the_scene_reading_does_not_depend_on_the_units():
    metres = two_meshes()
    millimetres = Scene("mm", metres.vertices * 1000.0, metres.triangles, metres.triangle_mesh,
                        metres.triangle_material, metres.mesh_names, metres.materials,
                        metres.environment)
    camera_mm = Camera(np.asarray(CAMERA.position) * 1000, np.asarray(CAMERA.target) * 1000,
                       CAMERA.vertical_fov)
    positions = [f"norm_{a}_{x}" for a in ("camera", "target") for x in "xyz"]
    for reading in CAMERA_NORMALISATIONS:
        m = indicator_table(metres, [CAMERA], reading).loc[0, positions].to_numpy(dtype=float)
        mm = indicator_table(millimetres, [camera_mm], reading).loc[0, positions].to_numpy(dtype=float)
        if reading == "scene":
            np.testing.assert_allclose(mm, m, rtol=1e-12)
        else:
            assert not np.allclose(mm, m, rtol=1e-3), reading


def test_the_table_and_mapping_agree_under_every_reading():
    scene = two_meshes()
    cams = [CAMERA, Camera((-30.0, 0, 0), (0, 0, 0), 90.0)]
    for reading in CAMERA_NORMALISATIONS:
        table = indicator_table(scene, cams, reading)
        assert set(table["camera_normalisation"]) == {reading}
        again = normalise_indicators(table, reading)  # bounds read from the table's columns
        for i, cam in enumerate(cams):
            norm = normalise_indicators({**compute_indicators(scene, cam), **scene_bounds(scene)},
                                        reading)
            for name, value in norm.items():
                assert table.loc[i, name] == value == again.loc[i, name], (reading, name)
    assert set(indicator_table(scene, cams)["camera_normalisation"]) == \
        {DEFAULT_CAMERA_NORMALISATION}


def test_camera_normalisation_errors_name_the_problem():
    raw = compute_indicators(two_meshes(), CAMERA)
    with pytest.raises(ValueError, match="bounding box"):
        normalise_indicators(raw, "scene")
    with pytest.raises(ValueError, match="table2, section4.2, scene"):
        normalise_indicators(raw, "metres")
    with pytest.raises(ValueError, match="table2, section4.2, scene"):
        indicator_table(two_meshes(), [CAMERA], "metres")
    with pytest.raises(ValueError, match="positive size"):
        normalise_indicators(raw, "scene", bounds=[[1, 1, 1], [1, 1, 1]])
    with pytest.raises(ValueError, match="min <= max"):
        normalise_indicators(raw, "scene", bounds=[[1, 1, 1], [0, 0, 0]])
