"""Every Table 1 parameter changes the built tree where it should, and the hits do not change."""

import numpy as np
import pytest

from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.bvh.flat import FlatBVH, bvh_nbytes, bvh_stats
from bvhtune.bvh.traverse import trace_closest

from bvh_meshes import load, random_rays


@pytest.fixture(scope="module")
def bunny():
    vertices, triangles = load("bunny.obj")
    origins, directions = random_rays(vertices, 5000, seed=2)
    reference = trace_closest(build_bvh(vertices, triangles), origins, directions)
    return vertices, triangles, origins, directions, reference


def build_and_check(mesh, config):
    """Build, check the hits equal the recommended configuration's, return the tree stats."""
    vertices, triangles, origins, directions, reference = mesh
    bvh = build_bvh(vertices, triangles, config)
    ours = trace_closest(bvh, origins, directions)
    np.testing.assert_array_equal(ours["prim"], reference["prim"])
    np.testing.assert_allclose(ours["t"], reference["t"], rtol=1e-9)
    return bvh, bvh_stats(bvh)


def leaf_sizes(stats):
    h = stats["leaf_size_histogram"]
    return np.repeat(list(h), list(h.values()))


def test_every_tree_is_well_formed(bunny):
    vertices, triangles = bunny[:2]
    for config in (RECOMMENDED, BuildConfig(quality=1, branchingFactor=8),
                   BuildConfig(quality=3, branchingFactor=4, static=True)):
        bvh = build_bvh(vertices, triangles, config)
        assert bvh.width == config.branchingFactor == bvh.child_ref.shape[1]
        # each triangle is referenced at least once; leaves tile prim_ref without gaps
        assert set(np.unique(bvh.prim_ref)) == set(range(len(triangles)))
        order = np.argsort(bvh.leaf_offset)
        ends = bvh.leaf_offset[order] + bvh.leaf_count[order]
        assert bvh.leaf_offset[order][0] == 0 and (ends[:-1] == bvh.leaf_offset[order][1:]).all()
        assert ends[-1] == len(bvh.prim_ref)
        lanes = np.isfinite(bvh.child_bounds[:, 0, :])
        refs = bvh.child_ref[lanes]
        # every inner node but the root and every leaf is referenced exactly once
        assert sorted(refs[refs >= 0]) == list(range(1, len(bvh.child_ref)))
        assert sorted(-1 - refs[refs < 0]) == list(range(len(bvh.leaf_count)))
        # a child's lanes lie inside the box its parent stores for it
        for parent in range(min(len(bvh.child_ref), 500)):
            for lane in np.flatnonzero(lanes[parent]):
                child = bvh.child_ref[parent, lane]
                box = bvh.child_bounds[parent, :, lane]
                if child >= 0:
                    inner = bvh.child_bounds[child][:, lanes[child]]
                    assert (inner[:3] >= box[:3, None] - 1e-6).all()
                    assert (inner[3:] <= box[3:, None] + 1e-6).all()
        assert (bvh.root_bounds[:3] <= vertices.min(axis=0)).all()
        assert (bvh.root_bounds[3:] >= vertices.max(axis=0)).all()


def test_quality_selects_the_builder(bunny):
    _, morton = build_and_check(bunny, BuildConfig(quality=1))
    _, sah = build_and_check(bunny, BuildConfig(quality=2))
    assert morton["sah_cost"] > sah["sah_cost"]  # Morton codes give a worse tree
    assert morton["nodes"] != sah["nodes"]


def test_quality_3_really_splits_primitives():
    vertices, triangles = load("slivers")
    origins, directions = random_rays(vertices, 3000, seed=3)
    mesh = (vertices, triangles, origins, directions,
            trace_closest(build_bvh(vertices, triangles), origins, directions))
    _, binned = build_and_check(mesh, BuildConfig(quality=2))
    _, split = build_and_check(mesh, BuildConfig(quality=3))
    assert binned["references"] == len(triangles)
    assert split["references"] > 1.2 * len(triangles)  # not the silent fallback to binned SAH
    assert split["sah_cost"] < binned["sah_cost"]


def _clipped_bounds(triangle, dim, pos, keep_below):
    """Oracle: the box of the part of ``triangle`` on one side of the plane x[dim] = pos,
    clipped as a polygon (Sutherland-Hodgman) in float64; None when nothing is left."""
    inside = (lambda p: p[dim] <= pos) if keep_below else (lambda p: p[dim] >= pos)
    points = []
    for a, b in zip(triangle, np.roll(triangle, -1, axis=0)):
        if inside(a):
            points.append(a)
        if (a[dim] - pos) * (b[dim] - pos) < 0:  # the edge crosses the plane
            crossing = a + (pos - a[dim]) / (b[dim] - a[dim]) * (b - a)
            crossing[dim] = pos
            points.append(crossing)
    return np.array(points) if points else None


def test_split_primitive_bounds_the_clipped_triangle_on_each_side():
    """Quality 3's splitPrimitive callback, called through its C address as Embree calls it,
    against polygon clipping in float64: each side's box holds its part of the triangle (also
    of an earlier fragment's box) within float32 rounding and is never inverted."""
    import ctypes

    from bvhtune.bvh import build

    rng = np.random.default_rng(11)
    vertices = rng.normal(size=(300, 3)).astype(np.float32)
    vertices[:100] = np.round(vertices[:100] * 2) / 2  # vertices on the split planes
    triangles = rng.integers(0, 300, size=(400, 3)).astype(np.int32)
    ctx = np.zeros(build._CTX_WORDS, np.int64)
    ctx[build._CTX_VERTICES] = vertices.ctypes.data
    ctx[build._CTX_TRIANGLES] = triangles.ctypes.data
    split = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_uint32, ctypes.c_float,
                             ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)(
        build._split_primitive.address)
    eps = 1e-5
    for trial in range(3000):
        t = trial % len(triangles)
        triangle = vertices[triangles[t]].astype(np.float64)
        lo, hi = triangle.min(axis=0), triangle.max(axis=0)
        if trial % 3 == 0:  # a fragment of an earlier split: a sub-box of the triangle's box
            lo, hi = np.sort(rng.uniform(lo, hi, size=(2, 3)), axis=0)
        prim = np.zeros(8, np.float32)
        prim[:3], prim[4:7] = lo, hi
        prim.view(np.int32)[7] = t
        dim = int(rng.integers(3))
        # Embree splits a reference only inside its box (at the bin boundaries it spans);
        # a quarter of the planes go through a vertex, clamped into the box
        pos = np.float32(np.clip(triangle[rng.integers(3), dim], lo[dim], hi[dim])
                         if trial % 4 == 0 else rng.uniform(lo[dim], hi[dim]))
        left, right = np.full(8, np.nan, np.float32), np.full(8, np.nan, np.float32)
        split(prim.ctypes.data, dim, float(pos), left.ctypes.data, right.ctypes.data,
              ctx.ctypes.data)
        fragment = (prim[:3].astype(np.float64), prim[4:7].astype(np.float64))
        for side, keep_below in ((left, True), (right, False)):
            box_lo, box_hi = side[:3].astype(np.float64), side[4:7].astype(np.float64)
            assert (box_lo <= box_hi).all(), (trial, side)
            # inside the fragment's box, and on its own side of the plane
            assert (box_lo >= fragment[0] - eps).all() and (box_hi <= fragment[1] + eps).all()
            assert (box_hi[dim] <= pos + eps) if keep_below else (box_lo[dim] >= pos - eps)
            part = _clipped_bounds(triangle, dim, float(pos), keep_below)
            if part is None:
                continue
            want_lo = np.maximum(part.min(axis=0), fragment[0])
            want_hi = np.minimum(part.max(axis=0), fragment[1])
            if (want_lo > want_hi).any():
                continue  # the triangle's part lies outside this fragment
            # the box holds the clipped part, and is no larger than it (float32 rounding)
            np.testing.assert_allclose(box_lo, want_lo, atol=eps, err_msg=str(trial))
            np.testing.assert_allclose(box_hi, want_hi, atol=eps, err_msg=str(trial))


@pytest.mark.parametrize("quality", [1, 2, 3])
def test_branching_factor_sets_the_node_width(bunny, quality):
    depths = []
    for width in (2, 4, 8):
        _, stats = build_and_check(bunny, BuildConfig(quality=quality, branchingFactor=width))
        assert stats["max_children"] == width
        depths.append(stats["depth"])
    assert depths[0] > depths[1] > depths[2]


def test_max_depth_limits_the_tree_or_fails_with_embrees_message(bunny):
    _, stats = build_and_check(bunny, BuildConfig(maxDepth=14))
    assert stats["depth"] <= 14
    with pytest.raises(EmbreeBuildError, match="depth limit") as err:
        build_bvh(*bunny[:2], BuildConfig(maxDepth=4))
    assert err.value.config == BuildConfig(maxDepth=4)
    # the device recovers: the next build succeeds
    build_and_check(bunny, RECOMMENDED)


def test_leaf_sizes(bunny):
    _, small = build_and_check(bunny, BuildConfig(maxLeafSize=4))
    assert leaf_sizes(small).max() <= 4
    _, default = build_and_check(bunny, RECOMMENDED)
    _, large_min = build_and_check(bunny, BuildConfig(minLeafSize=8))
    assert leaf_sizes(large_min).mean() > leaf_sizes(default).mean()
    assert large_min["leaves"] < default["leaves"]


def test_sah_costs_and_block_size_shape_the_sah_tree(bunny):
    _, default = build_and_check(bunny, RECOMMENDED)
    _, cheap_traversal = build_and_check(bunny, BuildConfig(travcost=0.1))
    _, dear_traversal = build_and_check(bunny, BuildConfig(travcost=20.0))
    _, dear_intersection = build_and_check(bunny, BuildConfig(intcost=20.0, maxLeafSize=32))
    assert leaf_sizes(dear_traversal).mean() > leaf_sizes(default).mean()
    assert leaf_sizes(dear_intersection).mean() < leaf_sizes(dear_traversal).mean()
    assert leaf_sizes(cheap_traversal).mean() <= leaf_sizes(default).mean()
    _, blocks = build_and_check(bunny, BuildConfig(sahBlockSize=8))
    assert blocks["leaf_size_histogram"] != default["leaf_size_histogram"]


def test_morton_ignores_the_sah_parameters(bunny):
    """§3.2: with Morton codes sahBlockSize, travcost and intcost are not used."""
    base, _ = build_and_check(bunny, BuildConfig(quality=1))
    other, _ = build_and_check(bunny, BuildConfig(quality=1, sahBlockSize=16, travcost=7.5, intcost=0.5))
    for a, b in zip(base, other):
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)


def preorder(bvh):
    """The inner nodes in depth-first preorder, children in lane order (iterative walk)."""
    lanes = np.isfinite(bvh.child_bounds[:, 0, :])
    order, stack = [], [0]
    while stack:
        node = stack.pop()
        order.append(node)
        stack.extend(int(r) for r in bvh.child_ref[node][lanes[node]][::-1] if r >= 0)
    return order


def lane_areas(bvh):
    lanes = np.isfinite(bvh.child_bounds[:, 0, :])
    boxes = np.where(lanes[:, None, :], bvh.child_bounds, 0.0).astype(np.float64)
    ext = np.moveaxis(boxes[:, 3:] - boxes[:, :3], 1, 2)
    return lanes, ext[..., 0] * ext[..., 1] + ext[..., 1] * ext[..., 2] + ext[..., 2] * ext[..., 0]


def test_static_changes_the_child_order_not_the_tree(bunny):
    dynamic, d_stats = build_and_check(bunny, BuildConfig(branchingFactor=4))
    static, s_stats = build_and_check(bunny, BuildConfig(branchingFactor=4, static=True))
    assert d_stats["nodes"] == s_stats["nodes"] and d_stats["sah_cost"] == pytest.approx(s_stats["sah_cost"])
    assert not np.array_equal(dynamic.child_ref, static.child_ref)
    # static: the lanes of every node are ordered by decreasing surface area; dynamic keeps
    # the builder's order, which is not that order everywhere
    unsorted = 0
    for bvh in (static, dynamic):
        lanes, area = lane_areas(bvh)
        for node in range(len(bvh.child_ref)):
            a = area[node][lanes[node]]
            if bvh is static:
                assert (np.diff(a) <= 1e-6 * a[0]).all()
            else:
                unsorted += not (np.diff(a) <= 1e-6 * a[0]).all()
    assert unsorted > 0
    # both are laid out in depth-first preorder: node numbers are the order of a depth-first
    # walk, so a node's first inner child is the next record and a subtree is one range
    for bvh in (dynamic, static):
        assert preorder(bvh) == list(range(len(bvh.child_ref)))


def test_compact_trades_memory_for_gathers(bunny):
    fast, _ = build_and_check(bunny, BuildConfig(compact=False))
    small, _ = build_and_check(bunny, BuildConfig(compact=True))
    # precomputed leaves cost their vertices once, as Triangle4 blocks of 4 x 12 words (192
    # bytes) per started group of four, and a first-block index per leaf; the rest of the
    # structure is the same
    blocks = int(((fast.leaf_count + 3) // 4).sum())
    assert fast.blocks.shape == (blocks, 12, 4) and small.blocks.shape[0] == 0
    assert bvh_nbytes(fast) - bvh_nbytes(small) == 192 * blocks + 4 * len(fast.leaf_count)
    # each reference's lane holds exactly the scene's float32 vertices of its triangle
    for leaf in range(0, len(fast.leaf_count), 97):
        for k in range(fast.leaf_count[leaf]):
            r = fast.leaf_offset[leaf] + k
            block, lane = fast.leaf_block[leaf] + k // 4, k % 4
            tri = fast.prim_ref[r]
            assert fast.block_prims[block, 9, lane] == tri
            assert np.array_equal(fast.blocks[block, :9, lane],
                                  fast.vertices[fast.triangles[tri]].reshape(9))
    assert small.compact == 1 and fast.compact == 0


def test_robust_switches_the_intersection_algorithm(bunny):
    vertices, triangles, origins, directions, reference = bunny
    bvh = build_bvh(vertices, triangles, BuildConfig(robust=True))
    assert bvh.robust == 1
    ours = trace_closest(bvh, origins, directions)
    assert (ours["prim"] == reference["prim"]).mean() >= 0.999
    np.testing.assert_allclose(ours["t"][ours["prim"] >= 0], reference["t"][ours["prim"] >= 0], rtol=1e-5)


def test_bad_meshes_are_refused_before_embree():
    vertices, triangles = load("icosphere")
    with pytest.raises(ValueError, match="zero triangles"):
        build_bvh(vertices, triangles[:0])
    bad = vertices.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        build_bvh(bad, triangles)
    with pytest.raises(ValueError, match="indices"):
        build_bvh(vertices, triangles + len(vertices))
    with pytest.raises(ValueError, match="shape"):
        build_bvh(vertices[:, :2], triangles)
    with pytest.raises(TypeError, match="BuildConfig"):
        build_bvh(vertices, triangles, {"quality": 2})


def test_single_triangle_and_tiny_meshes():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    for config in (RECOMMENDED, BuildConfig(quality=1), BuildConfig(quality=3, branchingFactor=8)):
        bvh = build_bvh(vertices, np.array([[0, 1, 2]], np.int32), config)
        hit = trace_closest(bvh, [[0.2, 0.2, 1.0]], [[0, 0, -1.0]])
        assert hit["prim"][0] == 0 and hit["t"][0] == pytest.approx(1.0)


def _fields_equal(a, b):
    for name, x, y in zip(a._fields, a, b):
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, name
            assert np.ascontiguousarray(x).tobytes() == np.ascontiguousarray(y).tobytes(), name
        else:
            assert x == y, name


def _repacked(bvh):
    """The same tree through FlatBVH's array constructor (pack_nodes, pack_blocks, leaf codes)."""
    return FlatBVH(*bvh[:12])


@pytest.mark.parametrize("config", [
    RECOMMENDED, BuildConfig(quality=1), BuildConfig(quality=3, branchingFactor=8),
    BuildConfig(branchingFactor=4, maxLeafSize=4, static=True),
    BuildConfig(branchingFactor=8, compact=True, robust=True)],
    ids=["recommended", "morton", "spatial-bvh8", "bvh4-static", "bvh8-compact"])
def test_one_walk_flattening_equals_packing_the_builders_arrays(bunny, config):
    """build_bvh writes the records, leaf codes and blocks in one walk of Embree's tree; the
    array constructor packs them from plain arrays in separate passes: byte for byte the same."""
    bvh = build_bvh(*bunny[:2], config)
    _fields_equal(bvh, _repacked(bvh))
    one = build_bvh(bunny[0], bunny[1][:1], config)  # the whole tree one leaf
    assert one.root == -1 and len(one.nodes) == 0
    _fields_equal(one, _repacked(one))


def test_flattening_retries_with_exact_counts_when_a_bound_is_too_small(bunny, monkeypatch):
    """Should a tree outgrow the arrays sized from the reference count, the walk stops before
    their ends and the exact counts are used: the same tree as without the retry."""
    from bvhtune.bvh import build as build_module
    config = BuildConfig(branchingFactor=4, maxLeafSize=4)
    expected = build_bvh(*bunny[:2], config)
    real = build_module._flatten
    statuses = []

    def first_call_short(root, words_f32, words_i32, leaf_offset, leaf_count, leaf_block,
                         prim_ref, sort_lanes, compact):
        if not statuses:  # give the first walk 10 records only
            words_f32, words_i32 = words_f32[:10], words_i32[:10]
        result = real(root, words_f32, words_i32, leaf_offset, leaf_count, leaf_block,
                      prim_ref, sort_lanes, compact)
        statuses.append(result[-1])
        return result

    monkeypatch.setattr(build_module, "_flatten", first_call_short)
    _fields_equal(build_bvh(*bunny[:2], config), expected)
    assert statuses == [1, 0]


def test_leaves_beyond_the_leaf_codes_fields_are_refused():
    """The one check both the builder's walk and ``leaf_codes`` use: a count or a start
    that does not fit its field of the leaf code raises, naming both limits."""
    from bvhtune.bvh.flat import LEAF_COUNT_BITS, check_leaf_encoding, leaf_codes

    largest_count, largest_start = (1 << LEAF_COUNT_BITS) - 1, (1 << (31 - LEAF_COUNT_BITS)) - 1
    check_leaf_encoding(largest_count, largest_start)  # the largest that fit
    assert leaf_codes([largest_start], [largest_count])[0] < 0
    for count, start in ((largest_count + 1, 0), (1, largest_start + 1)):
        with pytest.raises(ValueError, match="too large or too many to encode"):
            check_leaf_encoding(count, start)
        with pytest.raises(ValueError, match="too large or too many to encode"):
            leaf_codes([start], [count])
