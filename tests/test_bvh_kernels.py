"""The traversal kernels' design: node records, the conservative float32 box test, hits that
do not depend on the configuration, and bench-trace's rays and hit comparison."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bvhtune.bvh.bench import bench_trace, compare_hits, incoherent_rays
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.bvh.flat import CODE_ROW, LEAF_COUNT_BITS, NODE_ROWS, REF_ROW, bvh_nbytes
from bvhtune.bvh.traverse import trace_any, trace_closest

from naive import brute_force_closest

WIDTHS = (2, 4, 8)


def room(n=6):
    """Axis-aligned unit quads on a grid of walls: many boxes of zero thickness whose faces
    hold the hits, and edges shared by neighbouring quads."""
    vertices, triangles = [], []
    for axis in range(3):
        for i in range(n):
            for j in range(n):
                p = np.zeros((4, 3))
                u, v = (axis + 1) % 3, (axis + 2) % 3
                for k, (a, b) in enumerate(((0, 0), (1, 0), (1, 1), (0, 1))):
                    p[k, u] = i + a
                    p[k, v] = j + b
                    p[k, axis] = 0.0 if (i + j) % 2 else n
                base = len(vertices)
                vertices.extend(p)
                triangles += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return np.asarray(vertices, np.float32), np.asarray(triangles, np.int32)


def test_nodes_are_64_byte_records_holding_the_builders_tree():
    vertices, triangles = room()
    for width in WIDTHS:
        bvh = build_bvh(vertices, triangles, BuildConfig(branchingFactor=width))
        assert bvh.nodes.ctypes.data % 64 == 0
        assert bvh.nodes.dtype.itemsize == NODE_ROWS * width * 4
        assert (bvh.nodes.dtype.itemsize * len(bvh.nodes)) % 64 == 0
        # the views the rest of the project reads are the records' fields
        assert np.shares_memory(bvh.child_bounds, bvh.nodes)
        lanes = np.isfinite(bvh.child_bounds[:, 0, :])
        np.testing.assert_array_equal(bvh.node_refs[:, REF_ROW, :][lanes], bvh.child_ref[lanes])
        assert (bvh.node_refs[:, REF_ROW, :][~lanes] == 0).all()
        assert bvh_nbytes(bvh) >= bvh.nodes.nbytes + bvh.prim_ref.nbytes


@pytest.mark.parametrize("compact", [False, True])
def test_leaf_codes_hold_each_leafs_first_block_and_count(compact):
    """The kernels follow row CODE_ROW: inner children as in REF_ROW, a leaf as
    -1 - (start << LEAF_COUNT_BITS | count), start its first block (compact: prim_ref entry);
    and the normal trace_closest takes from the hit's block is the scene's triangle's."""
    vertices, triangles = room()
    rng = np.random.default_rng(5)
    for width in WIDTHS:
        for cfg in ({}, {"maxLeafSize": 4}, {"sahBlockSize": 4, "minLeafSize": 4,
                                             "maxLeafSize": 16}):
            bvh = build_bvh(vertices, triangles,
                            BuildConfig(branchingFactor=width, compact=compact, **cfg))
            lanes = np.isfinite(bvh.child_bounds[:, 0, :])
            refs = bvh.node_refs[:, REF_ROW, :]
            codes = bvh.node_refs[:, CODE_ROW, :]
            inner = lanes & (refs >= 0)
            np.testing.assert_array_equal(codes[inner], refs[inner])
            leaf = -1 - refs[lanes & (refs < 0)]
            code = -1 - codes[lanes & (refs < 0)].astype(np.int64)
            start = bvh.leaf_offset if compact else bvh.leaf_block
            np.testing.assert_array_equal(code >> LEAF_COUNT_BITS, start[leaf])
            np.testing.assert_array_equal(code & ((1 << LEAF_COUNT_BITS) - 1),
                                          bvh.leaf_count[leaf])
            origins = rng.uniform(-1.0, 7.0, (2000, 3))
            directions = rng.normal(size=(2000, 3))
            hits = trace_closest(bvh, origins, directions)
            ok = hits["prim"] >= 0
            v = vertices[triangles[hits["prim"][ok]]]  # float32, as the blocks hold them
            ng = np.cross((v[:, 1] - v[:, 0]).astype(np.float64),
                          (v[:, 2] - v[:, 0]).astype(np.float64))
            ng = ng / np.linalg.norm(ng, axis=1, keepdims=True)
            np.testing.assert_allclose(hits["Ng"][ok], ng, atol=1e-12)
            assert ok.sum() > 500


@pytest.mark.parametrize("width", WIDTHS)
def test_hits_on_zero_thickness_boxes_match_brute_force(width):
    """Every hit lies on the face of a box of zero thickness (a wall), where float32 rounding
    of the slab distances would cull the box if the test were not conservative; a third of
    the rays are axis-parallel (1/d clamped on two axes)."""
    vertices, triangles = room()
    rng = np.random.default_rng(width)
    n = 1500
    targets = rng.uniform(0, 6, (n, 3))
    axis = rng.integers(0, 3, n)
    targets[np.arange(n), axis] = rng.choice([0.0, 6.0], n)   # a point on a wall
    origins = rng.uniform(-3, 9, (n, 3))
    k = n // 3
    origins[:k] = targets[:k]
    origins[np.arange(k), axis[:k]] = rng.uniform(-3, 9, k)   # straight at the wall
    directions = targets - origins
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    t_bf, prim_bf = brute_force_closest(vertices, triangles, origins, directions)
    assert (prim_bf >= 0).mean() > 0.5   # the walls are checkerboards: half the cells are holes
    for config in (BuildConfig(branchingFactor=width), BuildConfig(branchingFactor=width, quality=1),
                   BuildConfig(branchingFactor=width, quality=3, maxLeafSize=1)):
        bvh = build_bvh(vertices, triangles, config)
        ours = trace_closest(bvh, origins, directions)
        np.testing.assert_array_equal(ours["prim"], prim_bf)
        np.testing.assert_allclose(ours["t"], t_bf, rtol=1e-12)
        occluded = trace_any(bvh, origins, directions)
        np.testing.assert_array_equal(occluded["hit"], prim_bf >= 0)


@pytest.mark.parametrize("distance", [1e2, 1e4, 1e6])
def test_far_origins_do_not_lose_hits_to_rounding(distance):
    """Origins far from a small mesh: the rounding of o/d in float32 is large against the
    distances across a box (the box test's error bound grows with |o|)."""
    vertices, triangles = room(3)
    rng = np.random.default_rng(int(distance))
    n = 1000
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    targets = rng.uniform(0, 3, (n, 3))
    origins = targets - distance * direction
    t_bf, prim_bf = brute_force_closest(vertices, triangles, origins, direction)
    assert (prim_bf >= 0).mean() > 0.3
    for width in WIDTHS:
        ours = trace_closest(build_bvh(vertices, triangles, BuildConfig(branchingFactor=width)),
                             origins, direction)
        np.testing.assert_array_equal(ours["prim"], prim_bf)


def test_car_image_is_identical_under_every_non_robust_configuration(repo_root):
    """Issue 12: 64x48, 2 spp, seed 3 of the car stand-in, {} against {"quality": 1} (it
    differed in 1-2 pixels before the box test was made conservative), and a BVH8."""
    from bvhtune.render.session import RenderSession
    from bvhtune.scene import load_scene
    from bvhtune.scene.cameras import camera_path

    scene = load_scene(repo_root / "scenes" / "car.yaml")
    camera = camera_path(scene, 100)[0]
    session = RenderSession(scene, 64, 48, seed=3)
    images, work = [], set()
    for config in (RECOMMENDED, BuildConfig(quality=1), BuildConfig(branchingFactor=8, maxLeafSize=4)):
        result = session.render_progressive(config, camera, 2)
        images.append(result.image)
        work.add((result.node_visits, result.triangle_tests))
    assert len(work) == 3  # three different trees
    for image in images[1:]:
        assert np.array_equal(image, images[0])


def test_incoherent_rays_leave_the_plane_of_a_flat_mesh():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    origins, directions = incoherent_rays(vertices, 2000, seed=1)
    assert np.abs(origins[:, 2]).min() > 0.0 and np.ptp(origins[:, 2]) > 0.2
    assert np.allclose(np.linalg.norm(directions, axis=1), 1.0)


def test_bench_trace_on_a_single_triangle_compares_real_hits():
    """Issue 14: rays in the plane of a flat mesh made the mismatch meaningless (0.512)."""
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    record = bench_trace(vertices, np.array([[0, 1, 2]], np.int32), RECOMMENDED, n_rays=4000,
                         repeats=1)
    assert record["hit_fraction"] > 0.05
    assert record["tie_fraction"] == 0.0  # one triangle: nothing to tie with
    assert record["disagree_fraction"] <= 1e-3
    for key in ("ratio", "ratio_nonrobust", "kernel_ratio", "kernel_ratio_nonrobust",
                "ratio_warm", "kernel_ratio_warm", "build_ratio", "build_ratio_embree_like"):
        assert record[key] > 0 and np.isfinite(record[key])
    assert record["embree_like_config"]["sahBlockSize"] == 4
    # every round times each runner twice: the interleaved (cold) call and a warm repeat
    for clock in ("cpu", "cpu_warm", "wall_warm"):
        assert len(record["raw_seconds"][clock]["ours"]) == 1
        assert set(record["raw_seconds"][clock]) == set(record["raw_seconds"]["cpu"])


def test_compare_hits_separates_ties_from_disagreements():
    ours = {"prim": np.array([0, 1, 2, -1, 4, 5]), "t": np.array([1.0, 2.0, 3.0, np.inf, 5.0, 6.0])}
    ref_prim = np.array([0, 7, 2, 3, 2**32 - 1, 5], np.uint32)
    ref_t = np.array([1.0, 2.0, 3.5, 4.0, np.inf, 6.0])
    split = compare_hits(ours, ref_prim, ref_t)
    # ray 1: a tie; ray 2: same triangle, other distance; rays 3, 4: hit against miss
    assert split["tie_fraction"] == pytest.approx(1 / 6)
    assert split["disagree_fraction"] == pytest.approx(3 / 6)
    assert split["mismatch_fraction"] == pytest.approx(4 / 6)
    # a hit just in front of the origin: Embree's float32 rays move it by float32 rounding
    near = {"prim": np.array([3]), "t": np.array([2e-6])}
    assert compare_hits(near, np.array([3]), np.array([2.3e-6]))["disagree_fraction"] == 1.0
    assert compare_hits(near, np.array([3]), np.array([2.3e-6]), scale=1.0)["mismatch_fraction"] == 0


def test_bench_trace_reads_a_scene_file(repo_root, capsys):
    from bvhtune.cli.main import main

    code = main(["bench-trace", "--scene", str(repo_root / "scenes" / "cornell_box.yaml"),
                 "--rays", "500", "--repeats", "1", "--compact-json"])
    assert code == 0
    record = json.loads(capsys.readouterr().out)
    assert record["scene"].endswith("cornell_box.yaml") and record["triangles"] > 10
    assert record["disagree_fraction"] <= 0.01
