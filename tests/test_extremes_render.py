"""Numerical stability at the extremes: rendered images stay finite (the real §3.1 renderer,
16 x 16 pixels, on the real CornellBox files).

Already covered elsewhere (not repeated here): tests/test_bvh_traverse.py::
test_extreme_coordinates_give_defined_results (traversal of an icosphere at 1e-4 and 1e5
scale) and ::test_grazing_rays_and_degenerate_triangles_are_defined (in-plane rays, zero-area
triangles), ::test_robust_rays_through_shared_edges_and_vertices_never_slip_through (a camera
inside a closed mesh, traversal only); tests/test_render_integrator.py furnace tests (a
camera inside a closed emitting enclosure).

Added here, for whole rendered frames: the scene at 1e-4 and 1e5 times its size gives the
same image as at its own size (the renderer's ray offsets scale with the scene), and cameras
inside a glass sphere, inside a mirror sphere, inside a wall, exactly on the floor, grazing
the floor and in the plane of the area light give finite, non-negative images, for the
recommended configuration and a Morton/robust/wide one.
"""

from __future__ import annotations

import numpy as np
import pytest

from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.render.session import RenderSession
from bvhtune.scene import Camera, load_scene
from bvhtune.scene.model import Scene

SIZE = 16
CONFIGS = {"recommended": RECOMMENDED,
           "morton-robust-wide": BuildConfig(quality=1, robust=True, branchingFactor=8,
                                             maxLeafSize=4)}


def _scaled(scene: Scene, scale: float) -> Scene:
    return Scene(f"{scene.name}_x{scale:g}", scene.vertices.astype(np.float64) * scale,
                 scene.triangles, scene.triangle_mesh, scene.triangle_material,
                 scene.mesh_names, scene.materials, scene.environment)


@pytest.fixture(scope="module")
def box(mesh_dir):
    return load_scene(mesh_dir / "CornellBox-Original.obj")


@pytest.fixture(scope="module")
def spheres(mesh_dir):
    scene = load_scene(mesh_dir / "CornellBox-Sphere.obj")
    return scene, RenderSession(scene, SIZE, SIZE)


@pytest.fixture(scope="module")
def unit_images(box):
    session = RenderSession(box, SIZE, SIZE)
    return {name: session.render_progressive(config, box.camera_points[0], spp=2).image
            for name, config in CONFIGS.items()}


@pytest.mark.parametrize("scale", [1e-4, 1e5])
@pytest.mark.parametrize("config_name", list(CONFIGS))
def test_the_image_does_not_depend_on_the_scenes_scale(box, unit_images, scale, config_name):
    scene = _scaled(box, scale)
    camera = box.camera_points[0]
    camera = Camera(camera.position * scale, camera.target * scale, camera.vertical_fov)
    image = RenderSession(scene, SIZE, SIZE).render_progressive(
        CONFIGS[config_name], camera, spp=2).image
    unit = unit_images[config_name]
    assert np.isfinite(image).all() and image.min() >= 0.0
    assert unit.mean() > 0  # the unit-scale image sees the lit box
    # float32 vertices at 1e5 keep 7 digits: the same paths, the same radiance
    np.testing.assert_allclose(image, unit, rtol=1e-4, atol=1e-5)


#: where the camera sits in CornellBox-Sphere (the box spans x, z in [-1, 1], y in [0, 1.59];
#: the glass sphere's centre is near (0.45, 0.33, 0.38), the mirror sphere's near
#: (-0.42, 0.33, -0.28); the light is the quad at y = 1.58)
CAMERAS = {
    "inside the glass sphere": Camera((0.446, 0.332, 0.377), (0.0, 0.8, 0.0), 60.0),
    "inside the mirror sphere": Camera((-0.421, 0.332, -0.28), (0.0, 0.8, 0.0), 60.0),
    "inside the left wall": Camera((-1.005, 0.8, 0.0), (1.0, 0.8, 0.0), 60.0),
    "exactly on the floor": Camera((0.0, 0.0, 0.9), (0.0, 0.0, -1.0), 60.0),
    "grazing the floor": Camera((0.0, 1e-7, 0.9), (0.0, 1e-7, -1.0), 60.0),
    "in the plane of the light": Camera((0.0, 1.58, 0.0), (0.0, 1.58, -1.0), 90.0),
}


@pytest.mark.parametrize("where", list(CAMERAS))
@pytest.mark.parametrize("config_name", list(CONFIGS))
def test_cameras_inside_geometry_and_grazing_rays_give_finite_images(spheres, where, config_name):
    scene, session = spheres
    result = session.render_progressive(CONFIGS[config_name], CAMERAS[where], spp=2)
    assert np.isfinite(result.image).all()
    assert result.image.min() >= 0.0
    assert result.variance is not None and np.isfinite(result.variance).all()
    # every frame cast its primary rays and counted its work
    assert all(f.rays >= SIZE * SIZE for f in result.frames)
    m = session.measure(CONFIGS[config_name], CAMERAS[where])
    assert np.isfinite(session.last_image).all()
    assert m.node_visits > 0 and np.isfinite(m.render_s)
