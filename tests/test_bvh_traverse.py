"""Traversal kernels against Embree's own kernels (embreex) and brute force (tests/naive.py)."""

import itertools

import numba
import numpy as np
import pytest
import trimesh

from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.flat import BLOCK_ID_ROW, BLOCK_LANES
from bvhtune.bvh.traverse import (bvh_view, hit_vertices_view, ray_closest_hit,
                                   ray_closest_hit_slot_masked_view, trace_any, trace_closest)

from bvh_meshes import embree_reference, load, random_rays
from naive import brute_force_closest, closest_hit_steps

COMBINATIONS = [
    BuildConfig(quality=q, branchingFactor=b, compact=c, robust=r,
                maxLeafSize=8 if b == 8 else 32)
    for q, b, c, r in itertools.product((1, 2, 3), (2, 4, 8), (False, True), (False, True))
]
MESH_RAYS = {
    "bunny.obj": 100_000,
    "CornellBox-Original.obj": 100_000,
    "CornellBox-Sphere.obj": 100_000,
    "soup": 100_000,
}


def agreement(ours, t_ref, prim_ref, vertices, triangles, origins, directions):
    """Fraction of rays where the hit agrees with Embree's: same triangle and t within 1e-4
    relative, or a tie -- a different triangle at the same t that Embree's triangle also
    reaches there (coplanar duplicates, as the Cornell box's floor has)."""
    same = ours["prim"] == prim_ref
    both_hit = (ours["prim"] >= 0) & (prim_ref >= 0)
    t_close = np.zeros_like(same)
    t_close[both_hit] = np.isclose(ours["t"][both_hit], t_ref[both_hit], rtol=1e-4, atol=0)
    tie = ~same & t_close
    for i in np.flatnonzero(tie):  # check that the ray really hits both triangles at that t
        t_other, _ = brute_force_closest(vertices, triangles[[prim_ref[i]]], origins[i:i + 1],
                                         directions[i:i + 1])
        tie[i] = np.isclose(t_other[0], ours["t"][i], rtol=1e-4)
    agree = (same & (t_close | (prim_ref < 0))) | tie
    return float(agree.mean())


@pytest.mark.parametrize("mesh", list(MESH_RAYS))
def test_hits_agree_with_embree_for_every_combination(mesh):
    """quality x branchingFactor x compact x robust: >= 99.9% of rays agree with Embree."""
    vertices, triangles = load(mesh)
    origins, directions, t_ref, prim_ref = embree_reference(mesh, MESH_RAYS[mesh])
    assert (prim_ref >= 0).mean() > 0.2, "the rays should hit the mesh often"
    failures = {}
    for config in COMBINATIONS:
        ours = trace_closest(build_bvh(vertices, triangles, config), origins, directions)
        score = agreement(ours, t_ref, prim_ref, vertices, triangles, origins, directions)
        if score < 0.999:
            failures[config.to_json()] = score
    assert not failures


@pytest.mark.parametrize("mesh", ["icosphere", "CornellBox-Sphere.obj", "slivers"])
@pytest.mark.parametrize("robust", [False, True])
def test_hits_equal_brute_force_on_small_meshes(mesh, robust):
    vertices, triangles = load(mesh)
    origins, directions = random_rays(vertices, 1500, seed=1)
    t_bf, prim_bf = brute_force_closest(vertices, triangles, origins, directions, robust=robust)
    for config in (BuildConfig(robust=robust), BuildConfig(quality=3, branchingFactor=4, robust=robust),
                   BuildConfig(quality=1, branchingFactor=8, maxLeafSize=4, compact=True, robust=robust)):
        ours = trace_closest(build_bvh(vertices, triangles, config), origins, directions)
        np.testing.assert_array_equal(ours["prim"], prim_bf)
        np.testing.assert_allclose(ours["t"], t_bf, rtol=1e-12)


def test_robust_rays_through_shared_edges_and_vertices_never_slip_through():
    """A closed mesh seen from inside: every ray aimed at an edge or vertex must hit it."""
    mesh = trimesh.creation.icosphere(subdivisions=2)
    vertices = np.asarray(mesh.vertices, np.float32)
    triangles = np.asarray(mesh.faces, np.int32)
    edges = mesh.edges_unique
    targets = np.concatenate([vertices.astype(np.float64),
                              vertices[edges].astype(np.float64).mean(axis=1)])
    for origin in ([0.0, 0.0, 0.0], [0.1, -0.2, 0.05], [1e-3, 2e-3, -3e-3]):
        origins = np.tile(origin, (len(targets), 1))
        directions = targets - origins
        for config in (BuildConfig(robust=True), BuildConfig(robust=True, quality=3, branchingFactor=8,
                                                             maxLeafSize=4, compact=True)):
            ours = trace_closest(build_bvh(vertices, triangles, config), origins, directions)
            assert (ours["prim"] >= 0).all()


@pytest.mark.parametrize("scale", [1e-4, 1.0, 1e5])
@pytest.mark.parametrize("robust", [False, True])
def test_extreme_coordinates_give_defined_results(scale, robust):
    vertices, triangles = load("icosphere")
    vertices = (vertices * scale + np.float32(3 * scale)).astype(np.float32)
    origins, directions = random_rays(vertices, 2000, seed=4)
    ours = trace_closest(build_bvh(vertices, triangles, BuildConfig(robust=robust)), origins, directions)
    assert not np.isnan(ours["t"]).any()
    hit = ours["prim"] >= 0
    assert hit.mean() > 0.2 and np.isfinite(ours["t"][hit]).all() and (ours["t"][hit] > 0).all()
    t_bf, prim_bf = brute_force_closest(vertices, triangles, origins, directions, robust=robust)
    assert (ours["prim"] == prim_bf).mean() >= 0.999


def test_grazing_rays_and_degenerate_triangles_are_defined():
    # a unit square in the z = 0 plane, plus zero-area triangles (repeated and collinear vertices)
    vertices = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 2, 2], [3, 3, 3], [4, 4, 4]],
                        np.float32)
    triangles = np.array([[0, 1, 2], [0, 2, 3], [4, 4, 4], [4, 5, 6], [0, 0, 1]], np.int32)
    rng = np.random.default_rng(0)
    n = 4000
    origins = np.column_stack([rng.uniform(-1, 2, n), rng.uniform(-1, 2, n), np.zeros(n)])
    directions = np.column_stack([rng.normal(size=n), rng.normal(size=n), np.zeros(n)])  # in-plane
    origins = np.concatenate([origins, [[0.5, 0.5, 1.0], [3.5, 3.5, 0.0]]])
    directions = np.concatenate([directions, [[0, 0, -1.0], [-1.0, -1.0, -1.0]]])
    for robust in (False, True):
        ours = trace_closest(build_bvh(vertices, triangles, BuildConfig(robust=robust)), origins, directions)
        assert not np.isnan(ours["t"]).any()
        assert set(np.unique(ours["prim"])) <= {-1, 0, 1}, "degenerate triangles are never hit"
        assert ours["prim"][-2] in (0, 1) and ours["t"][-2] == pytest.approx(1.0)
        t_bf, prim_bf = brute_force_closest(vertices, triangles, origins, directions, robust=robust)
        np.testing.assert_array_equal(ours["prim"], prim_bf)


def test_any_hit_agrees_with_closest_hit():
    vertices, triangles = load("bunny.obj")
    origins, directions = random_rays(vertices, 20_000, seed=5)
    tmax = np.random.default_rng(5).uniform(0.0, 0.2, len(origins))
    for config in (BuildConfig(), BuildConfig(static=True, branchingFactor=4), BuildConfig(robust=True, compact=True)):
        bvh = build_bvh(vertices, triangles, config)
        closest = trace_closest(bvh, origins, directions)
        occluded = trace_any(bvh, origins, directions, tmax=tmax)
        np.testing.assert_array_equal(occluded["hit"], closest["t"] < tmax)


def test_counters_are_deterministic_and_thread_independent():
    vertices, triangles = load("bunny.obj")
    origins, directions = random_rays(vertices, 10_000, seed=6)
    bvh = build_bvh(vertices, triangles, BuildConfig(branchingFactor=4))
    previous = numba.get_num_threads()
    results = []
    try:
        for threads in (1, numba.config.NUMBA_NUM_THREADS):
            numba.set_num_threads(threads)
            results.append(trace_closest(bvh, origins, directions))
    finally:
        numba.set_num_threads(previous)
    a, b = results
    assert a["node_visits"] == b["node_visits"] > len(origins)
    assert a["triangle_tests"] == b["triangle_tests"] > 0
    np.testing.assert_array_equal(a["prim"], b["prim"])


@pytest.mark.parametrize("config", [
    BuildConfig(),                                          # Table 1's BVH2: the select path
    BuildConfig(branchingFactor=4, maxLeafSize=4),
    BuildConfig(branchingFactor=8, maxLeafSize=4, quality=3),  # spatial splits: shared prims
    BuildConfig(branchingFactor=8, quality=1, static=True),
], ids=["bvh2", "bvh4-leaf4", "bvh8-splits", "bvh8-morton-static"])
def test_each_ray_takes_the_documented_steps(config):
    """The node visits and triangle tests of every ray equal a step-by-step Python walk of
    the same tree in the documented order (tests/naive.py): the counters are the
    deterministic cost measure, so the order of the BVH2 selects, the push order and the
    culling against the closest hit are checked, not only the hits."""
    vertices, triangles = load("bunny.obj")
    origins, directions = random_rays(vertices, 120, seed=11)
    bvh = build_bvh(vertices, triangles, config)
    for o, d in zip(origins, directions):
        counters = np.zeros(2, np.int64)
        t, prim, _, _ = ray_closest_hit(bvh, *o, *d, 0.0, np.inf, counters)
        assert (t, prim, *counters) == closest_hit_steps(bvh, o, d), (o, d)


@numba.njit
def _slot_hits(bvh, origins, directions):
    """Per ray: the slot kernel's (t, prim, slot) and the vertices hit_vertices_view reads."""
    view = bvh_view(bvh)
    counters = np.zeros(2, np.int64)
    n = origins.shape[0]
    t_out = np.empty(n)
    prim_out = np.empty(n, np.int64)
    slot_out = np.empty(n, np.int64)
    vertices_out = np.zeros((n, 9))
    for i in range(n):
        t, prim, _, _, slot = ray_closest_hit_slot_masked_view(
            view, None, origins[i, 0], origins[i, 1], origins[i, 2], directions[i, 0],
            directions[i, 1], directions[i, 2], 0.0, np.inf, counters)
        t_out[i], prim_out[i], slot_out[i] = t, prim, slot
        if prim >= 0:
            vertices_out[i] = np.array(hit_vertices_view(view, prim, slot))
    return t_out, prim_out, slot_out, vertices_out


@pytest.mark.parametrize("config", [BuildConfig(), BuildConfig(branchingFactor=8, quality=3),
                                    BuildConfig(branchingFactor=4, compact=True)],
                         ids=["bvh2", "bvh8-splits", "bvh4-compact"])
def test_hit_slot_locates_the_hit_triangle_and_its_vertices(config):
    """The renderer reads the hit triangle's vertices through the slot the kernel returns:
    the slot's block lane holds that triangle (compact leaves, which have no blocks: -1),
    and the vertices read there are the mesh's own, so the hit's normal does not depend
    on where they were read."""
    vertices, triangles = load("bunny.obj")
    origins, directions = random_rays(vertices, 3000, seed=12)
    bvh = build_bvh(vertices, triangles, config)
    t, prim, slot, hit_vertices = _slot_hits(bvh, origins, directions)
    closest = trace_closest(bvh, origins, directions)
    np.testing.assert_array_equal(prim, closest["prim"])
    np.testing.assert_array_equal(t, closest["t"])
    hit = prim >= 0
    assert hit.mean() > 0.2
    np.testing.assert_array_equal(slot[~hit], -1)
    if config.compact:
        np.testing.assert_array_equal(slot, -1)
    else:
        assert (slot[hit] >= 0).all()
        ids = bvh.block_prims[slot[hit] // BLOCK_LANES, BLOCK_ID_ROW, slot[hit] % BLOCK_LANES]
        np.testing.assert_array_equal(ids, prim[hit])
    expected = vertices[triangles[prim[hit]]].reshape(-1, 9).astype(np.float64)
    np.testing.assert_array_equal(hit_vertices[hit], expected)


def test_wrapper_validates_rays():
    vertices, triangles = load("icosphere")
    bvh = build_bvh(vertices, triangles)
    with pytest.raises(ValueError, match="shape"):
        trace_closest(bvh, np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="finite"):
        trace_closest(bvh, np.full((1, 3), np.nan), np.ones((1, 3)))
    with pytest.raises(TypeError, match="FlatBVH"):
        trace_any("not a bvh", np.zeros((1, 3)), np.ones((1, 3)))
