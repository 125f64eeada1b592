"""``cameras: auto``: paths generated from the geometry (bvhtune.scene.autopath)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from bvhtune.scene import load_scene
from bvhtune.scene.autopath import _closest_on_triangles, auto_camera_points, distance_to_triangles
from bvhtune.scene.cameras import camera_path
from bvhtune.scene.loader import SceneFileError

from conftest import REPO


def stand_in(tmp_path, name: str, cameras, detail: float = 0.1):
    spec = yaml.safe_load((REPO / "scenes" / f"{name}.yaml").read_text())
    spec["cameras"] = cameras
    spec["generator"]["detail"] = detail
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_closest_point_on_a_triangle_agrees_with_a_dense_search():
    rng = np.random.default_rng(7)
    for _ in range(30):
        tri = rng.normal(size=(3, 3))
        p = rng.normal(size=3) * 2
        exact = _closest_on_triangles(p, tri[None, 0], tri[None, 1], tri[None, 2])[0]
        u, v = np.meshgrid(np.linspace(0, 1, 301), np.linspace(0, 1, 301))
        keep = u + v <= 1
        samples = tri[0] + u[keep, None] * (tri[1] - tri[0]) + v[keep, None] * (tri[2] - tri[0])
        dense = np.min(np.linalg.norm(samples - p, axis=1))
        exact_distance = np.linalg.norm(exact - p)
        assert exact_distance <= dense + 1e-12          # never farther than any point of it
        assert exact_distance == pytest.approx(dense, abs=0.02)


@pytest.mark.parametrize("name", ["sponza", "fireplace_room"])
def test_a_walk_stays_inside_and_never_comes_closer_to_a_wall_than_its_margin(tmp_path, name):
    scene = load_scene(stand_in(tmp_path, name, {"kind": "walk", "n": 5}))
    lo, hi = scene.vertices.min(axis=0), scene.vertices.max(axis=0)
    margin = 0.05 * np.linalg.norm(hi - lo)
    for count in (20, 100, 257):  # the pipeline's camera counts and an odd one
        positions = np.array([c.position for c in camera_path(scene, count)])
        assert np.all(positions >= lo) and np.all(positions <= hi)
        nearest = distance_to_triangles(positions, scene.vertices, scene.triangles)
        assert nearest.min() >= margin
    cams = camera_path(scene, 100)
    steps = np.diff([c.position for c in cams], axis=0)
    forward = np.array([c.forward for c in cams[:-1]])
    moving = np.linalg.norm(steps, axis=1) > 1e-9
    # the cameras look along the path: forwards, except briefly where the tour turns round a
    # waypoint (the look-at point swings round before the camera does)
    along = np.einsum("ij,ij->i", forward[moving], steps[moving]) / np.linalg.norm(steps[moving], axis=1)
    assert np.median(along) > 0.9 and np.mean(along > 0.5) >= 0.9


def test_an_explicit_margin_is_kept(tmp_path):
    scene = load_scene(stand_in(tmp_path, "sponza", {"kind": "walk", "margin": 1.0}))
    positions = np.array([c.position for c in camera_path(scene, 100)])
    assert distance_to_triangles(positions, scene.vertices, scene.triangles).min() >= 1.0


def test_an_orbit_rings_the_object_and_looks_at_its_centre(mesh_dir):
    import trimesh
    bunny = trimesh.load(mesh_dir / "bunny.obj", force="mesh", process=False)
    points = auto_camera_points(bunny.vertices, bunny.faces, kind="orbit", n=8)
    lo, hi = bunny.vertices.min(axis=0), bunny.vertices.max(axis=0)
    centre = 0.5 * (lo + hi)
    assert len(points) == 8
    for cam in points:
        np.testing.assert_allclose(cam.target, centre)
        assert np.linalg.norm(cam.position - centre) > np.linalg.norm(hi - lo)  # outside the box


def test_auto_chooses_walk_inside_an_interior_and_orbit_around_an_object(tmp_path, mesh_dir):
    import trimesh
    bunny = trimesh.load(mesh_dir / "bunny.obj", force="mesh", process=False)
    assert len(auto_camera_points(bunny.vertices, bunny.faces)) == 6  # an orbit of n = 6
    scene = load_scene(stand_in(tmp_path, "fireplace_room", "auto"))
    lo, hi = scene.vertices.min(axis=0), scene.vertices.max(axis=0)
    assert all(np.all(c.position > lo) and np.all(c.position < hi) for c in scene.camera_points)


def test_bad_settings_name_their_key(tmp_path):
    with pytest.raises(SceneFileError, match=r"cameras\.kind"):
        load_scene(stand_in(tmp_path, "sponza", {"kind": "fly"}))
    with pytest.raises(SceneFileError, match=r"cameras\.n"):
        load_scene(stand_in(tmp_path, "sponza", {"n": 1}))
    with pytest.raises(SceneFileError, match=r"cameras\.margin"):
        load_scene(stand_in(tmp_path, "sponza", {"margin": -1}))
    with pytest.raises(SceneFileError, match=r"cameras: must be a list of control points, 'auto'"):
        load_scene(stand_in(tmp_path, "sponza", "orbit"))
    with pytest.raises(SceneFileError, match=r"cameras\.speed"):
        load_scene(stand_in(tmp_path, "sponza", {"speed": 2}))
    # a margin no interior point has: a clear error, not a path through the walls
    with pytest.raises(SceneFileError, match=r"cameras: no walk"):
        load_scene(stand_in(tmp_path, "sponza", {"kind": "walk", "margin": 50.0}))


def test_the_walk_is_deterministic(tmp_path):
    a = load_scene(stand_in(tmp_path, "sponza", {"kind": "walk"})).camera_points
    b = load_scene(stand_in(tmp_path, "sponza", {"kind": "walk"})).camera_points
    assert [c.as_row() for c in a] == [c.as_row() for c in b]


def test_preview_contact_sheet_of_chosen_cameras(tmp_path, capsys):
    import json

    from PIL import Image

    from bvhtune.cli.main import main

    out = tmp_path / "sheet.png"
    scene = str(REPO / "scenes" / "cornell_box.yaml")
    assert main(["preview", "--scene", scene, "--cameras", "0,5,9", "--n-cameras", "10",
                 "--width", "16", "--height", "12", "--spp", "1", "--out", str(out), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert [c["label"] for c in record["cameras"]] == ["camera 0", "camera 5", "camera 9"]
    with Image.open(out) as image:  # three frames in a row, 4 px gaps, 14 px captions
        assert image.size == (3 * (16 + 4) + 4, 12 + 14 + 2 * 4)
    assert main(["preview", "--scene", scene, "--cameras", "0,10", "--n-cameras", "10",
                 "--out", str(tmp_path / "x.png")]) == 2
    assert "--cameras [10] out of range" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        main(["preview", "--scene", scene, "--cameras", "0,,3", "--out", str(tmp_path / "y.png")])
    assert exit_info.value.code == 2
