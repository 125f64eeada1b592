"""Light transport of the §3.1 path tracer: furnaces with known answers, three estimators
that must agree on the Cornell box, and images that depend neither on the thread count nor
on the BVH configuration."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
import trimesh

from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.traverse import trace_closest
from bvhtune.render.camera import generate_rays
from bvhtune.render.session import RenderSession
from bvhtune.scene import load_scene
from bvhtune.scene.cameras import Camera
from bvhtune.scene.model import Environment, Material, Scene

# ---------------------------------------------------------------------------- scenes


def make_scene(parts, materials, environment=None, name="test"):
    """A Scene from (vertices, faces, material index) parts."""
    verts, tris, mat = [], [], []
    offset = 0
    for v, f, m in parts:
        verts.append(np.asarray(v, float))
        tris.append(np.asarray(f) + offset)
        mat.append(np.full(len(f), m))
        offset += len(v)
    mat = np.concatenate(mat)
    return Scene(name, np.concatenate(verts), np.concatenate(tris), mat, mat,
                 [f"mesh{k}" for k in range(len(materials))], materials,
                 environment or Environment())


def quad(p0, p1, p3):
    """Two triangles p0-p1-p2-p3 (p2 = p1 + p3 - p0); front face = (p1 - p0) x (p3 - p0)."""
    p0, p1, p3 = (np.asarray(p, float) for p in (p0, p1, p3))
    return np.array([p0, p1, p1 + p3 - p0, p3]), np.array([[0, 1, 2], [0, 2, 3]])


def mixed_scene():
    """Every material kind, an area light and a gradient sky: floor, anisotropic glossy
    wall, mirror ball, glass ball, diffuse box, a light facing down."""
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.6)
    box = trimesh.creation.box(extents=(0.8, 1.2, 0.8))
    parts = [(*quad((-3, 0, 3), (3, 0, 3), (-3, 0, -3)), 0),
             (*quad((-3, 0, -2), (3, 0, -2), (-3, 3, -2)), 1),
             (ball.vertices + (-1.0, 0.6, 0.0), ball.faces, 2),
             (ball.vertices + (0.4, 0.6, 0.6), ball.faces, 3),
             (box.vertices + (1.5, 0.6, -0.8), box.faces, 4),
             (*quad((-0.5, 2.5, -0.5), (0.5, 2.5, -0.5), (-0.5, 2.5, 0.5)), 5)]
    materials = [Material("floor", "diffuse", albedo=(0.7, 0.7, 0.65)),
                 Material("wall", "glossy", albedo=(0.9, 0.6, 0.3), roughness=(0.05, 0.4)),
                 Material("mirror", "specular", albedo=0.9),
                 Material("glass", "dielectric", albedo=1.0, ior=1.5),
                 Material("box", "diffuse", albedo=(0.2, 0.4, 0.8)),
                 Material("light", "emissive", albedo=0.5, emission=(8, 7, 6))]
    return make_scene(parts, materials, Environment(top=(0.3, 0.4, 0.6), bottom=0.05), "mixed")


MIXED_CAMERA = Camera((0.0, 1.4, 4.0), (0.0, 0.8, 0.0), 50.0)


def region_means(result, block):
    """Means of block x block pixel regions and their standard errors, from the per-pixel
    sample variance (pixels are independent, so variances add)."""
    h, w, _ = result.image.shape
    spp = len(result.frames)
    img = result.image.reshape(h // block, block, w // block, block, 3)
    var = result.variance.reshape(h // block, block, w // block, block, 3)
    n = block * block
    return img.mean(axis=(1, 3)), np.sqrt(var.sum(axis=(1, 3)) / spp) / n


def covered_pixels(bvh, camera, width, height):
    """Pixels all of whose four corner rays hit the mesh (the pixel sees only the object)."""
    hit = np.ones(width * height, bool)
    for jx, jy in ((0, 0), (1 - 1e-9, 0), (0, 1 - 1e-9), (1 - 1e-9, 1 - 1e-9)):
        o, d = generate_rays(camera, width, height, np.tile([jx, jy], (width * height, 1)))
        hit &= trace_closest(bvh, o, d)["prim"] >= 0
    return hit.reshape(height, width)


# ---------------------------------------------------------------------------- furnaces

L_ENV = np.array([0.6, 0.9, 1.2])


@pytest.mark.parametrize("bounces", [0, 1, 3])
def test_furnace_convex_diffuse_object(bounces):
    """Diffuse convex polyhedron of albedo rho in a uniform environment of radiance L.

    Derivation: a ray leaving a face of a convex polyhedron lies in the open half-space in
    front of that face's plane, which the polyhedron does not reach, so every bounce ray
    escapes.  With cosine sampling the sample weight is exactly rho, so every path seen on
    the object returns rho * L (for any bounce limit >= 1; 0 with no bounce: the object
    does not emit), and every path that misses it returns L.  No noise: exact equality.
    """
    rho = np.array([0.3, 0.5, 0.8])
    ball = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    scene = make_scene([(ball.vertices, ball.faces, 0)], [Material("d", "diffuse", albedo=rho)],
                       Environment(top=L_ENV, bottom=L_ENV))
    camera = Camera((0.0, 0.5, 4.0), (0.0, 0.0, 0.0), 40.0)
    session = RenderSession(scene, 24, 24, max_bounces=bounces, seed=3)
    result = session.render_progressive(RECOMMENDED, camera, 4)
    covered = covered_pixels(build_bvh(scene.vertices, scene.triangles), camera, 24, 24)
    assert 50 < covered.sum() < 24 * 24 - 100
    expected = rho * L_ENV if bounces > 0 else np.zeros(3)
    assert np.allclose(result.image[covered], expected, rtol=1e-12, atol=1e-15)
    # the rest lies between (pixels partly covered) or is L (background)
    lo, hi = np.minimum(expected, L_ENV), np.maximum(expected, L_ENV)
    assert np.all(result.image >= lo - 1e-12) and np.all(result.image <= hi + 1e-12)
    assert np.sum(np.all(np.isclose(result.image, L_ENV), axis=2)) > 100


@pytest.mark.parametrize("bounces", [1, 2, 3])
def test_furnace_hemispherical_bowl_bounce_series(bounces):
    """Camera at the centre of a diffuse hemispherical bowl (albedo rho) under a uniform
    environment L: a non-convex object, so the bounce series shows.

    Derivation: inside a sphere the form factor from any surface element to any other is
    dA' / (4 pi R^2), so a cosine-distributed ray leaving a point of the bowl hits the bowl
    with probability f = (bowl area) / (sphere area) = 1/2, at a point uniformly distributed
    over it, and escapes otherwise (a ray leaving a sphere never re-enters it).  With R(b)
    the radiance seen on the bowl with b bounces left, R(0) = 0 (no emission) and
    R(b) = rho ((1 - f) L + f R(b - 1)), so
        R(B) = rho (1 - f) L (1 + rho f + ... + (rho f)^(B - 1)):
    0.4 L, 0.56 L, 0.624 L for rho = 0.8 and B = 1, 2, 3.  The camera rays from the centre
    also meet the bowl uniformly.  Tolerance: 4 standard errors of the region mean (from
    the per-pixel sample variance) plus 0.3 % for the 32 x 64 tessellation, whose facets
    are chords of the sphere (measured against 96 x 192 and 2048 spp: below 0.1 %).
    """
    rho, f = 0.8, 0.5
    sphere = trimesh.creation.uv_sphere(radius=1.0, count=[32, 64])
    bowl = sphere.faces[sphere.triangles_center[:, 1] < 0.0]
    env = np.full(3, 1.0)
    scene = make_scene([(sphere.vertices, bowl, 0)], [Material("w", "diffuse", albedo=rho)],
                       Environment(top=env, bottom=env))
    camera = Camera((0.0, 0.0, 0.0), (0.0, -1.0, 0.7), 60.0)
    session = RenderSession(scene, 32, 32, max_bounces=bounces, seed=11)
    result = session.render_progressive(RECOMMENDED, camera, 48)
    covered = covered_pixels(build_bvh(scene.vertices, scene.triangles), camera, 32, 32)
    assert covered.sum() > 300
    expected = rho * (1 - f) * sum((rho * f) ** k for k in range(bounces))
    pixels = result.image[covered][:, 0]
    mean = pixels.mean()
    stderr = math.sqrt(result.variance[covered][:, 0].sum() / len(result.frames)) / len(pixels)
    assert abs(mean - expected) < 4 * stderr + 0.003 * expected
    # the series really grows with the bounce count: distinct from the one-bounce answer
    if bounces > 1:
        assert mean - rho * (1 - f) > 10 * stderr


@pytest.mark.parametrize("mode", ["mis", "light", "bsdf"])
def test_furnace_closed_emitting_enclosure(mode):
    """Camera inside a closed polyhedron whose faces all emit Le towards the inside and
    reflect diffusely with albedo rho.

    Derivation: every ray from inside hits a face, whose outgoing radiance with b bounces
    left is the same everywhere, R(b) = Le + rho R(b - 1), R(0) = Le, so
        R(B) = Le (1 + rho + rho^2 + rho^3) for B = 3
    in every pixel, whatever the shape.  This exercises next-event estimation, MIS weights
    and BSDF-sampled emitter hits: BSDF sampling alone gives it without noise (every path
    is the full series), light sampling alone and MIS give it in expectation (tolerance: 4
    standard errors of the image mean).
    """
    rho = np.array([0.5, 0.3, 0.8])
    le = np.array([1.0, 2.0, 0.5])
    ball = trimesh.creation.icosphere(subdivisions=2, radius=2.0)
    inward = ball.faces[:, ::-1]
    scene = make_scene([(ball.vertices, inward, 0)],
                       [Material("wall", "emissive", albedo=rho, emission=le)])
    camera = Camera((0.3, -0.2, 0.1), (0.0, 0.0, -1.0), 70.0)
    session = RenderSession(scene, 16, 16, max_bounces=3, seed=5, mode=mode)
    result = session.render_progressive(RECOMMENDED, camera, 32)
    expected = le * (1 + rho + rho ** 2 + rho ** 3)
    if mode == "bsdf":
        assert np.allclose(result.image, expected, rtol=1e-12)
        assert all(f.rays == 16 * 16 * 4 for f in result.frames)   # no shadow rays
    else:
        mean = result.image.reshape(-1, 3).mean(axis=0)
        stderr = np.sqrt(result.variance.reshape(-1, 3).sum(axis=0) / 32) / (16 * 16)
        assert np.all(np.abs(mean - expected) < 4 * stderr)
        assert np.all(stderr < 0.02 * expected)   # the check has power
        assert all(16 * 16 * 4 < f.rays <= 16 * 16 * 7 for f in result.frames)


def test_furnace_bounce_limit_truncates_the_series():
    """Same enclosure, BSDF sampling: the bounce limit B keeps exactly B + 1 terms."""
    rho, le = 0.5, 1.0
    ball = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    scene = make_scene([(ball.vertices, ball.faces[:, ::-1], 0)],
                       [Material("wall", "emissive", albedo=rho, emission=le)])
    camera = Camera((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 60.0)
    for bounces in range(5):
        session = RenderSession(scene, 8, 8, max_bounces=bounces, mode="bsdf")
        session.measure(RECOMMENDED, camera)
        assert np.allclose(session.last_image, le * sum(rho ** k for k in range(bounces + 1)))


def _directional_albedo_range(material, n=20_000):
    """min and max over view angles of the BSDF's directional albedo E(mu) (mean sample
    weight, validated against direct integration in test_render_materials)."""
    from bvhtune.render.materials import sample_bsdf
    from bvhtune.render.sampling import uniform

    u = np.stack([uniform(9, np.arange(n), 0, d) for d in range(3)], axis=1)
    values = []
    for mu in np.linspace(0.02, 1.0, 25):
        wo = np.tile([math.sqrt(1 - mu * mu), 0.0, mu], (n, 1))
        s = sample_bsdf(material, wo, u)
        values.append(np.where(s["ok"], s["weight"][:, 0], 0.0).mean())
    return min(values), max(values)


@pytest.mark.parametrize("kind,extra", [("specular", {}), ("glossy", {"roughness": (0.1, 0.4)}),
                                        ("glossy", {"roughness": 0.8}),
                                        ("dielectric", {"ior": 1.5})])
def test_furnace_white_glossy_specular_dielectric_gain_no_energy(kind, extra):
    """White (albedo 1) non-diffuse convex objects in a uniform environment L.

    Energy conservation: no pixel may exceed L (no sample weight exceeds 1 for these
    BSDFs, and every escaping path sees L).  A convex mirror returns exactly L.  On a convex
    glossy object every path scatters once and escapes, so a pixel's expected value is
    L E(mu), E the directional albedo of single-scattering GGX at the view angle mu; the
    object's mean must lie within [min E, max E] (4 standard errors of slack).  A clear
    dielectric conserves energy except for paths still inside after the last bounce, which
    end dark: more bounces (12) lose less than three.
    """
    ball = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    material = Material("white", kind, albedo=1.0, **extra)
    scene = make_scene([(ball.vertices, ball.faces, 0)], [material],
                       Environment(top=L_ENV, bottom=L_ENV))
    camera = Camera((0.0, 0.3, 3.5), (0.0, 0.0, 0.0), 40.0)
    covered = covered_pixels(build_bvh(scene.vertices, scene.triangles), camera, 24, 24)
    means, errors = {}, {}
    for bounces in (3, 12):
        session = RenderSession(scene, 24, 24, max_bounces=bounces, seed=1)
        result = session.render_progressive(RECOMMENDED, camera, 16)
        assert np.all(result.image <= L_ENV * (1 + 1e-12))
        means[bounces] = result.image[covered][:, 0].mean() / L_ENV[0]
        errors[bounces] = math.sqrt(result.variance[covered][:, 0].sum() / 16) \
            / covered.sum() / L_ENV[0]
    if kind == "specular":
        assert means[3] == pytest.approx(1.0, rel=1e-12)
    elif kind == "glossy":
        lo, hi = _directional_albedo_range(material)
        assert lo - 4 * errors[3] <= means[3] <= hi + 4 * errors[3]
        assert means[12] == means[3]   # convex: the bounce limit does not matter
    else:
        assert 0.5 < means[3] < means[12] <= 1.0


# ---------------------------------------------------------------------------- Cornell box


@pytest.fixture(scope="module")
def cornell(mesh_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_scene(mesh_dir / "CornellBox-Original.obj")


def test_cornell_box_three_estimators_agree(cornell):
    """Light sampling alone, BSDF sampling alone and MIS estimate the same image.

    Compared on 12 x 12 pixel regions of a 48 x 48 image and on the whole image (all
    emission here is the area light: the environment is black).  For each pair of
    independent renders (different seeds) the difference of the region means is divided by
    its standard error, from the per-pixel sample variances; every |z| must stay below 4.5
    (16 regions x 3 pairs: a false alarm has probability ~3e-4 for a correct renderer).
    BSDF sampling alone rarely finds the small light, so it gets 4x the samples; the
    checks below make sure the comparison has the power to see a few-per-cent error.
    """
    camera = cornell.camera_points[0]
    results = {}
    for seed, (mode, spp) in enumerate((("light", 48), ("bsdf", 192), ("mis", 48))):
        session = RenderSession(cornell, 48, 48, max_bounces=3, seed=100 + seed, mode=mode)
        result = session.render_progressive(RECOMMENDED, camera, spp)
        results[mode] = region_means(result, 12) + region_means(result, 48)
    for a, b in (("light", "bsdf"), ("light", "mis"), ("bsdf", "mis")):
        (ma, sa, ga, gsa), (mb, sb, gb, gsb) = results[a], results[b]
        z = (ma - mb) / np.sqrt(sa ** 2 + sb ** 2 + 1e-300)
        assert np.abs(z).max() < 4.5, f"{a} vs {b}: max |z| = {np.abs(z).max():.2f}"
        z_all = (ga - gb) / np.sqrt(gsa ** 2 + gsb ** 2)
        assert np.abs(z_all).max() < 4.5, f"{a} vs {b}, whole image: z = {z_all}"
    # the comparison has power: most regions are lit and their relative errors small
    means, errors = results["mis"][0], results["mis"][1]
    lit = means.mean(axis=2) > 0.01
    assert lit.mean() >= 0.5
    for mode, limit in (("mis", 0.03), ("light", 0.03), ("bsdf", 0.15)):
        m, e = results[mode][0], results[mode][1]
        assert np.median((e / np.maximum(m, 1e-12))[lit]) < limit, mode
        assert (results[mode][3] / results[mode][2]).max() < limit / 3, mode   # whole image
    assert errors.mean() < results["bsdf"][1].mean()


# ---------------------------------------------------------------------------- invariance


def test_same_image_for_one_and_two_threads():
    scene = mixed_scene()
    images, counters = [], []
    for threads in (1, 2):
        session = RenderSession(scene, 40, 30, seed=7, threads=threads)
        m = session.measure(RECOMMENDED, MIXED_CAMERA, frame=3)
        images.append(session.last_image)
        counters.append((m.node_visits, m.triangle_tests, m.rays))
    assert np.array_equal(images[0], images[1])
    assert counters[0] == counters[1]


CONFIGS = [
    BuildConfig(quality=1),
    BuildConfig(quality=3),
    BuildConfig(branchingFactor=4),
    BuildConfig(branchingFactor=8, quality=1),
    BuildConfig(compact=True),
    BuildConfig(static=True, branchingFactor=4),
    BuildConfig(minLeafSize=4, maxLeafSize=8, sahBlockSize=4),
    BuildConfig(maxLeafSize=1, maxDepth=64),
    BuildConfig(travcost=10.0, intcost=0.5, quality=3, branchingFactor=8),
    BuildConfig(robust=True),
    BuildConfig(robust=True, compact=True, quality=3, branchingFactor=4, maxLeafSize=4),
]


def test_image_does_not_depend_on_the_configuration():
    """Every configuration renders the default configuration's image; only the counters
    (the work) change.

    Non-robust configurations run the same Möller–Trumbore arithmetic on the same
    triangles and break ties by triangle id, so their images are bitwise identical.  The
    watertight test of ``robust`` computes the same hit distances with different rounding
    (float64), so a robust image may differ in the last bits (measured: 2e-15 at most):
    tolerance 1e-12 relative, and at most 1 % of the pixels may differ by more (a path that
    grazes an edge could take another way).
    """
    scene = mixed_scene()
    session = RenderSession(scene, 32, 24, seed=2)
    reference = session.render_progressive(RECOMMENDED, MIXED_CAMERA, 2)
    work = {(reference.node_visits, reference.triangle_tests)}
    tree_work = {_tree(RECOMMENDED): {(reference.node_visits, reference.triangle_tests)}}
    for config in CONFIGS:
        result = session.render_progressive(config, MIXED_CAMERA, 2)
        assert result.rays == reference.rays or config.robust, config
        if not config.robust:
            assert np.array_equal(result.image, reference.image), config
        else:
            close = np.isclose(result.image, reference.image, rtol=1e-12, atol=1e-14)
            assert np.mean(~close.all(axis=2)) <= 0.01, config
        work.add((result.node_visits, result.triangle_tests))
        tree_work.setdefault(_tree(config), set()).add((result.node_visits, result.triangle_tests))
    # robust changes only the triangle test and compact only the leaf storage: the same tree
    # is traversed the same way (the box test is the same conservative test in both modes)
    assert all(len(w) == 1 for w in tree_work.values()), tree_work
    # the trees really differ (quality 3 splits nothing here, and leaves of <= 4 triangles
    # are what BVH4 builds anyway)
    assert len(work) >= len(tree_work) - 2


def _tree(config):
    """The configuration without the flags that do not change the tree."""
    return json.dumps({**config.to_dict(), "robust": False, "compact": False}, sort_keys=True)
