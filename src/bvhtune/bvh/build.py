"""Build a BVH with Embree's builder API (``rtcBuildBVH``) for one Table 1 configuration.

Paper §3.2: the tuner changes Embree's build parameters and rebuilds the acceleration
structure every iteration (Figure 1, "Build BVH").  Embree's builders are multithreaded and
call back into user code for every node and leaf, so the callbacks are numba ``@cfunc``
functions writing into memory from ``rtcThreadLocalAlloc``.  After the build, the pointer
tree is flattened into arrays (:class:`~bvhtune.bvh.flat.FlatBVH`); the flattening counts as
build time.

Node records written by the callbacks (in Embree-owned memory, freed with the RTCBVH),
sized by the node's own child count ``n``:

* inner: ``int32 tag = 1, int32 n``, ``int64 child[n]`` (bytes 8..8 + 8n),
  ``float32 bounds[n][6]`` (the next 24n bytes): 72 bytes for a BVH2 node, where a record
  sized for eight children took 264 and spread each node over twice the cache lines;
* leaf: ``int32 tag = 2, int32 n``, ``int32 primID[n]``.

Quality 3 (spatial splits) passes a real ``splitPrimitive`` that clips the triangle at the
plane, and a primitive array with twice the capacity, since Embree otherwise silently falls
back to binned SAH (embree-notes.md).
"""

from __future__ import annotations

import ctypes
import threading

import numpy as np
from numba import cfunc, njit, prange, types

from .allocator import fix_malloc_thresholds
from .config import MAX_LEAF_SIZE_LIMIT, RECOMMENDED, BuildConfig
from .embree_api import RTCBuildArguments, get_device, thread_local_alloc_address
from .errors import EmbreeBuildError
from .flat import (
    BLOCK_LANES,
    CODE_ROW,
    LEAF_COUNT_BITS,
    NODE_ROWS,
    REF_ROW,
    FlatBVH,
    aligned_empty,
    check_leaf_encoding,
    coordinate_bound,
    fill_blocks,
    leaf_codes,
    node_dtype,
    pack_blocks,
    root_record,
)
from .pointers import (
    as_float32_ptr,
    as_int32_ptr,
    as_int64_ptr,
    call_thread_local_alloc,
)

__all__ = ["build_bvh", "MAX_TREE_DEPTH", "SPATIAL_SPLIT_CAPACITY"]

# every process that builds measures in malloc's steady state from its first build
# (bvhtune.bvh.allocator: before, a job's early builds paid page faults its late ones did not)
fix_malloc_thresholds()

#: deepest tree the traversal stack is sized for (Table 1's maxDepth range ends here)
MAX_TREE_DEPTH = 64
#: primitive array capacity, as a multiple of the triangle count, for spatial splits
SPATIAL_SPLIT_CAPACITY = 2.0

_TAG_INNER = 1
_TAG_LEAF = 2
_CHILD_WORD = 1         # int64 index of child[0]

# user data shared with the callbacks: int64 words
_CTX_ALLOC_FN = 0
_CTX_VERTICES = 1
_CTX_TRIANGLES = 2
_CTX_ERROR = 3          # set to 1 by a callback given a child count its node was not made for
_CTX_WORDS = 4


@njit(cache=True)
def _inner_bytes(n):
    """Bytes of an inner node record with ``n`` children (header, child pointers, boxes)."""
    return 8 + 8 * n + 24 * n


@njit(cache=True)
def _bounds_float(n):
    """float32 index of ``bounds[0][0]`` in an inner node record with ``n`` children."""
    return 2 + 2 * n


# --- build callbacks (called by Embree from several threads at once) -------------------------

@cfunc(types.voidptr(types.voidptr, types.uint32, types.voidptr), cache=True, nopython=True)
def _create_node(allocator, child_count, user_ptr):
    ctx = as_int64_ptr(user_ptr)
    mem = call_thread_local_alloc(ctx[_CTX_ALLOC_FN], allocator,
                                  np.int64(_inner_bytes(np.int64(child_count))), np.int64(16))
    head = as_int32_ptr(mem)
    head[0] = _TAG_INNER
    head[1] = np.int32(child_count)
    return mem


@cfunc(types.void(types.voidptr, types.CPointer(types.int64), types.uint32, types.voidptr),
       cache=True, nopython=True)
def _set_node_children(node, children, child_count, user_ptr):
    # The record was sized for the count given to createNode: never write past it
    if as_int32_ptr(node)[1] != np.int32(child_count):
        as_int64_ptr(user_ptr)[_CTX_ERROR] = 1
        return
    words = as_int64_ptr(node)
    for i in range(child_count):
        words[_CHILD_WORD + i] = children[i]


@cfunc(types.void(types.voidptr, types.CPointer(types.int64), types.uint32, types.voidptr),
       cache=True, nopython=True)
def _set_node_bounds(node, bounds, child_count, user_ptr):
    n = as_int32_ptr(node)[1]
    if n != np.int32(child_count):
        as_int64_ptr(user_ptr)[_CTX_ERROR] = 1
        return
    out = as_float32_ptr(node)
    first = _bounds_float(np.int64(n))
    for i in range(child_count):
        b = as_float32_ptr(bounds[i])  # RTCBounds: lower xyz, pad, upper xyz, pad
        base = first + 6 * i
        out[base + 0] = b[0]
        out[base + 1] = b[1]
        out[base + 2] = b[2]
        out[base + 3] = b[4]
        out[base + 4] = b[5]
        out[base + 5] = b[6]


@cfunc(types.voidptr(types.voidptr, types.CPointer(types.int32), types.uint64, types.voidptr),
       cache=True, nopython=True)
def _create_leaf(allocator, prims, count, user_ptr):
    ctx = as_int64_ptr(user_ptr)
    n = np.int64(count)
    mem = call_thread_local_alloc(ctx[_CTX_ALLOC_FN], allocator, 8 + 4 * n, np.int64(8))
    leaf = as_int32_ptr(mem)
    leaf[0] = _TAG_LEAF
    leaf[1] = np.int32(n)
    for i in range(n):
        leaf[2 + i] = prims[8 * i + 7]  # RTCBuildPrimitive.primID
    return mem


@njit(cache=True, inline="always")
def _extend(lo, hi, x, y, z):
    """A box (``lo``, ``hi``: float32 triples) grown to hold the point (x, y, z)."""
    return ((min(lo[0], x), min(lo[1], y), min(lo[2], z)),
            (max(hi[0], x), max(hi[1], y), max(hi[2], z)))


@njit(cache=True, inline="always")
def _coordinate(x, y, z, dim):
    """The point's coordinate on axis ``dim`` (0, 1, 2)."""
    return x if dim == 0 else (y if dim == 1 else z)


@njit(cache=True, inline="always")
def _split_edge(ax, ay, az, bx, by, bz, dim, pos, left_lo, left_hi, right_lo, right_hi):
    """One edge a -> b of the triangle (Embree's splitTriangle): a joins the side(s) it lies
    on; an edge crossing the plane adds its crossing point to both."""
    da = _coordinate(ax, ay, az, dim)
    db = _coordinate(bx, by, bz, dim)
    if da <= pos:
        left_lo, left_hi = _extend(left_lo, left_hi, ax, ay, az)
    if da >= pos:
        right_lo, right_hi = _extend(right_lo, right_hi, ax, ay, az)
    # Edge crossing the plane: its intersection point belongs to both sides
    if (da < pos < db) or (db < pos < da):
        s = (pos - da) / (db - da)
        cx = pos if dim == 0 else ax + s * (bx - ax)
        cy = pos if dim == 1 else ay + s * (by - ay)
        cz = pos if dim == 2 else az + s * (bz - az)
        left_lo, left_hi = _extend(left_lo, left_hi, cx, cy, cz)
        right_lo, right_hi = _extend(right_lo, right_hi, cx, cy, cz)
    return left_lo, left_hi, right_lo, right_hi


@njit(cache=True, inline="always")
def _clip_axis(lo, hi, low, high, on_plane, plane_side_left, pos):
    """One axis of a side's box clipped to the reference's bounds [low, high] and, on the
    split axis, to its side of the plane; a side that kept no part of the triangle gets a
    flat box on the plane, never an inverted one (Embree would propagate it into node
    bounds)."""
    lo = max(lo, low)
    hi = min(hi, high)
    if on_plane:
        if plane_side_left:
            hi = min(hi, pos)
        else:
            lo = max(lo, pos)
    if lo > hi:
        lo = hi = pos if on_plane else min(max(lo, low), high)
    return lo, hi


@njit(cache=True, inline="always")
def _write_side(out, lo, hi, prim, dim, pos, left):
    """Store one side's box (RTCBounds: lower xyz, pad, upper xyz, pad) clipped by
    ``_clip_axis``; the pad words are Embree's and stay untouched."""
    for k in range(3):
        out[k], out[4 + k] = _clip_axis(lo[k], hi[k], prim[k], prim[4 + k], k == dim, left, pos)


@cfunc(types.void(types.CPointer(types.float32), types.uint32, types.float32,
                  types.CPointer(types.float32), types.CPointer(types.float32), types.voidptr),
       cache=True, nopython=True)
def _split_primitive(prim, dim, pos, left, right, user_ptr):
    """Clip the triangle at the plane ``x[dim] = pos`` (quality 3, spatial splits).

    The bounds of each side are those of the triangle's vertices on that side plus the points
    where its edges cross the plane, intersected with the reference's current bounds (it may
    already be a fragment of an earlier split).  Embree calls this for every bin boundary a
    reference spans, on each axis (3.4 million calls per build of sponza at detail 0.3, 126 per
    triangle), so it is about half of a spatial-split build.  The boxes are kept in registers
    (tuples) and stored once: stores through ``left`` and ``right``, which might alias the
    vertices, had forced a reload after each one.  That made spatial-split builds 1.04-1.41x
    faster (median 1.22) with bitwise the same boxes; a branch-free version, with selects
    instead of the side tests, was slower (docs/benchmarks/split-2026-12-25/).
    """
    ctx = as_int64_ptr(user_ptr)
    vertices = as_float32_ptr(ctx[_CTX_VERTICES])
    triangles = as_int32_ptr(ctx[_CTX_TRIANGLES])
    dim = np.int64(dim)
    first = 3 * np.int64(as_int32_ptr(prim)[7])
    a = 3 * np.int64(triangles[first])
    b = 3 * np.int64(triangles[first + 1])
    c = 3 * np.int64(triangles[first + 2])
    ax, ay, az = vertices[a], vertices[a + 1], vertices[a + 2]
    bx, by, bz = vertices[b], vertices[b + 1], vertices[b + 2]
    cx, cy, cz = vertices[c], vertices[c + 1], vertices[c + 2]
    # start both sides empty: lower = +inf, upper = -inf
    inf = np.float32(np.inf)
    left_lo = (inf, inf, inf)
    left_hi = (-inf, -inf, -inf)
    right_lo = left_lo
    right_hi = left_hi
    left_lo, left_hi, right_lo, right_hi = _split_edge(
        ax, ay, az, bx, by, bz, dim, pos, left_lo, left_hi, right_lo, right_hi)
    left_lo, left_hi, right_lo, right_hi = _split_edge(
        bx, by, bz, cx, cy, cz, dim, pos, left_lo, left_hi, right_lo, right_hi)
    left_lo, left_hi, right_lo, right_hi = _split_edge(
        cx, cy, cz, ax, ay, az, dim, pos, left_lo, left_hi, right_lo, right_hi)
    # Clip to the reference's current bounds, which may already be a fragment
    _write_side(left, left_lo, left_hi, prim, dim, pos, True)
    _write_side(right, right_lo, right_hi, prim, dim, pos, False)


# --- primitives and flattening ---------------------------------------------------------------

@njit(cache=True, parallel=True)
def _fill_build_primitives(vertices, triangles, prim_f32, prim_i32):
    """RTCBuildPrimitive per triangle: bounds, geomID 0, primID = triangle index."""
    for t in prange(triangles.shape[0]):
        for k in range(3):
            a = vertices[triangles[t, 0], k]
            b = vertices[triangles[t, 1], k]
            c = vertices[triangles[t, 2], k]
            prim_f32[t, k] = min(a, min(b, c))
            prim_f32[t, 4 + k] = max(a, max(b, c))
        prim_i32[t, 3] = 0
        prim_i32[t, 7] = t


@njit(cache=True)
def _root_bounds(prims, n):
    out = np.empty(6, np.float32)
    for k in range(3):
        out[k] = np.inf
        out[3 + k] = -np.inf
    for i in range(n):
        for k in range(3):
            out[k] = min(out[k], prims[i, k])
            out[3 + k] = max(out[3 + k], prims[i, 4 + k])
    return out


@njit(cache=True)
def _count_tree(root):
    """Inner nodes, leaves, leaf references and depth of the pointer tree (depth-first walk).

    Stops early (returning a depth above MAX_TREE_DEPTH) if the tree is deeper than the
    traversal stack is sized for.
    """
    stack = np.empty(8 * (MAX_TREE_DEPTH + 2), np.int64)
    depths = np.empty(8 * (MAX_TREE_DEPTH + 2), np.int64)
    stack[0] = root
    depths[0] = 1
    top = 1
    n_inner = 0
    n_leaves = 0
    n_refs = 0
    max_depth = 0
    while top > 0:
        top -= 1
        ptr = stack[top]
        depth = depths[top]
        max_depth = max(max_depth, depth)
        head = as_int32_ptr(ptr)
        if head[0] == _TAG_LEAF:
            n_leaves += 1
            n_refs += head[1]
            continue
        n_inner += 1
        if depth >= MAX_TREE_DEPTH:
            return n_inner, n_leaves, n_refs, depth + 1
        words = as_int64_ptr(ptr)
        for i in range(head[1]):
            stack[top] = words[_CHILD_WORD + i]
            depths[top] = depth + 1
            top += 1
    return n_inner, n_leaves, n_refs, max_depth


@njit(cache=True)
def _flatten(root, words_f32, words_i32, leaf_offset, leaf_count, leaf_block, prim_ref,
             sort_lanes, compact):
    """Copy the pointer tree into the node records and leaf arrays in one depth-first walk.

    Writes, for every inner node, its whole record (:mod:`bvhtune.bvh.flat`): the children's
    boxes in rows 0..5 (``words_f32``), the references in REF_ROW and the kernels' leaf codes
    in CODE_ROW (``words_i32``), padding lanes as boxes at +inf with reference 0; and for every
    leaf its offset, count and first Triangle4 block (``leaf_block``; for ``compact`` leaves
    the code holds the offset instead).  The arrays are sized by the caller from an upper
    bound; returns ``(inner nodes, leaves, references, blocks, depth, status)`` with status 0,
    or 1 when a capacity would be exceeded (nothing was written past any array's end, and the
    caller retries with the exact counts of :func:`_count_tree`).

    Inner nodes are numbered in depth-first preorder, so a node's first inner child is the
    next record and a subtree stays together in memory: a ray descending the tree mostly
    reads neighbouring records.  Against the breadth-first numbering used until 2026-12-24
    that made traversal 1.13-1.35x faster on the bunny's BVH2 tree and 1.05-1.17x on its
    BVH4 trees (the same kernel in one process, cold and warm caches; docs/bvh.md), with the
    same hits and the same visits.  Leaves are numbered as their parents are written, so a
    node's leaf blocks are neighbours too.

    ``sort_lanes`` (static scenes) orders each node's children by decreasing surface area,
    so shadow rays try the largest child first; otherwise the lanes keep the builder's
    order.  One walk instead of a counting walk, a copy into temporary arrays and a repack
    into records (until 2026-12-25): the pointer tree is read once, and nothing is written
    twice.
    """
    cap_inner = words_i32.shape[0]
    cap_leaves = leaf_count.shape[0]
    cap_refs = prim_ref.shape[0]
    width = words_i32.shape[2]
    head = as_int32_ptr(root)
    if head[0] == _TAG_LEAF:  # the whole tree is one leaf
        n = head[1]
        if cap_leaves < 1 or n > cap_refs:
            return 0, 0, 0, 0, 1, 1
        leaf_offset[0] = 0
        leaf_count[0] = n
        leaf_block[0] = 0
        for i in range(n):
            prim_ref[i] = head[2 + i]
        return 0, 1, n, (n + BLOCK_LANES - 1) // BLOCK_LANES, 1, 0
    # work stack of (pointer, parent node, parent lane, depth)
    work_ptr = np.empty(cap_inner, np.int64)
    work_parent = np.empty(cap_inner, np.int64)
    work_lane = np.empty(cap_inner, np.int64)
    work_depth = np.empty(cap_inner, np.int64)
    top = 1
    work_ptr[0] = root
    work_parent[0] = -1
    work_lane[0] = 0
    work_depth[0] = 1
    next_inner = 0
    next_leaf = 0
    next_ref = 0
    next_block = 0
    max_depth = 0
    order = np.empty(8, np.int64)
    areas = np.empty(8, np.float64)
    while top > 0:
        top -= 1
        if next_inner >= cap_inner:
            return next_inner, next_leaf, next_ref, next_block, max_depth, 1
        ptr = work_ptr[top]
        depth = work_depth[top]
        max_depth = max(max_depth, depth)
        node = next_inner
        next_inner += 1
        if work_parent[top] >= 0:
            words_i32[work_parent[top], REF_ROW, work_lane[top]] = node
            words_i32[work_parent[top], CODE_ROW, work_lane[top]] = node
        head = as_int32_ptr(ptr)
        words = as_int64_ptr(ptr)
        fl = as_float32_ptr(ptr)
        n = head[1]
        if n > width:
            return next_inner, next_leaf, next_ref, next_block, max_depth, 1
        first_bound = _bounds_float(np.int64(n))
        for i in range(n):
            order[i] = i
            if sort_lanes:
                b = first_bound + 6 * i
                ex = fl[b + 3] - fl[b + 0]
                ey = fl[b + 4] - fl[b + 1]
                ez = fl[b + 5] - fl[b + 2]
                areas[i] = ex * ey + ey * ez + ez * ex
        if sort_lanes:
            # insertion sort of the lanes by decreasing area (n <= 8)
            for i in range(1, n):
                j = i
                while j > 0 and areas[order[j]] > areas[order[j - 1]]:
                    tmp = order[j]
                    order[j] = order[j - 1]
                    order[j - 1] = tmp
                    j -= 1
        for lane in range(n):
            i = order[lane]
            b = first_bound + 6 * i
            for k in range(6):
                words_f32[node, k, lane] = fl[b + k]
            child = words[_CHILD_WORD + i]
            leaf = as_int32_ptr(child)
            if leaf[0] == _TAG_LEAF:
                count = leaf[1]
                if next_leaf >= cap_leaves or next_ref + count > cap_refs:
                    return next_inner, next_leaf, next_ref, next_block, max_depth, 1
                leaf_offset[next_leaf] = next_ref
                leaf_count[next_leaf] = count
                leaf_block[next_leaf] = next_block
                start = next_ref if compact else next_block
                words_i32[node, REF_ROW, lane] = -1 - next_leaf
                words_i32[node, CODE_ROW, lane] = -1 - ((start << LEAF_COUNT_BITS) | count)
                for r in range(count):
                    prim_ref[next_ref + r] = leaf[2 + r]
                next_ref += count
                next_block += (count + BLOCK_LANES - 1) // BLOCK_LANES
                next_leaf += 1
        for lane in range(n, width):  # padding lanes: a box at +inf, never followed
            for k in range(6):
                words_f32[node, k, lane] = np.inf
            words_i32[node, REF_ROW, lane] = 0
            words_i32[node, CODE_ROW, lane] = 0
        # push the inner children in reverse, so that lane 0's comes next
        for step in range(n):
            lane = n - 1 - step
            child = words[_CHILD_WORD + order[lane]]
            if as_int32_ptr(child)[0] != _TAG_LEAF:
                if top >= cap_inner:
                    return next_inner, next_leaf, next_ref, next_block, max_depth, 1
                work_ptr[top] = child
                work_parent[top] = node
                work_lane[top] = lane
                work_depth[top] = depth + 1
                top += 1
    return next_inner, next_leaf, next_ref, next_block, max_depth + 1, 0


# --- public entry point ----------------------------------------------------------------------

_BUILD_LOCK = threading.Lock()  # one build per device at a time (the RTCBVH is reused)
_CALLBACKS = None


def _callback_addresses():
    global _CALLBACKS
    if _CALLBACKS is None:
        _CALLBACKS = (_create_node.address, _set_node_children.address, _set_node_bounds.address,
                      _create_leaf.address, _split_primitive.address)
    return _CALLBACKS


def _check_mesh(vertices, triangles):
    vertices = np.ascontiguousarray(vertices, dtype=np.float32)
    triangles = np.ascontiguousarray(triangles, dtype=np.int32)
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise ValueError(f"vertices must have shape (V, 3), got {vertices.shape}")
    if triangles.ndim != 2 or triangles.shape[1] != 3:
        raise ValueError(f"triangles must have shape (T, 3), got {triangles.shape}")
    if len(triangles) == 0:
        raise ValueError("cannot build a BVH over zero triangles")
    if triangles.min() < 0 or triangles.max() >= len(vertices):
        raise ValueError(
            f"triangle indices must lie in [0, {len(vertices) - 1}], got "
            f"[{triangles.min()}, {triangles.max()}]")
    if not np.isfinite(vertices).all():
        raise ValueError("vertices contain NaN or infinite coordinates")
    return vertices, triangles


class _Builder:
    """Holds the Embree BVH handle of a device (re-used by dynamic builds) and user data."""

    def __init__(self, device):
        self.device = device
        self.dynamic_handle = None


_BUILDERS: dict[int, _Builder] = {}


def build_bvh(vertices, triangles, config: BuildConfig = RECOMMENDED, threads: int | None = None) -> FlatBVH:
    """Build and flatten a BVH over a triangle mesh with Embree's builder for ``config``.

    Parameters
    ----------
    vertices : float32 array (V, 3)
    triangles : int32 array (T, 3)
    config : BuildConfig
        The Table 1 configuration (validated on construction).
    threads : int, optional
        Embree's build threads (default: all cores).

    Raises
    ------
    ValueError
        for malformed meshes or parameters (``maxLeafSize > 32`` is refused before Embree
        is called: its Morton builder would overflow a fixed 32-entry leaf array).
    EmbreeBuildError
        when Embree fails (e.g. "depth limit reached" for a ``maxDepth`` too small for the
        mesh) or returns no tree.  Never returns an empty BVH.
    """
    if not isinstance(config, BuildConfig):
        raise TypeError(f"config must be a BuildConfig, got {type(config).__name__}")
    if config.maxLeafSize > MAX_LEAF_SIZE_LIMIT:  # BuildConfig already enforces this
        raise ValueError(f"BVH parameter 'maxLeafSize' = {config.maxLeafSize} exceeds {MAX_LEAF_SIZE_LIMIT}")
    vertices, triangles = _check_mesh(vertices, triangles)
    n = len(triangles)
    spatial = config.quality == 3
    capacity = int(np.ceil(SPATIAL_SPLIT_CAPACITY * n)) if spatial else n

    device = get_device(threads)
    lib = device.lib
    # RTC_ALIGN(32) primitives; every word of the first n is written, the spare capacity
    # (Embree's room for split fragments) is zeroed
    prims = aligned_empty((capacity, 8), np.float32)
    prims[n:] = 0
    _fill_build_primitives(vertices, triangles, prims, prims.view(np.int32))
    root_bounds = _root_bounds(prims, n)

    ctx = np.zeros(_CTX_WORDS, np.int64)
    ctx[_CTX_ALLOC_FN] = thread_local_alloc_address()
    ctx[_CTX_VERTICES] = vertices.ctypes.data
    ctx[_CTX_TRIANGLES] = triangles.ctypes.data
    create_node, set_children, set_bounds, create_leaf, split = _callback_addresses()

    with _BUILD_LOCK:
        builder = _BUILDERS.setdefault(id(device), _Builder(device))
        # Dynamic scenes keep one RTCBVH (and Embree's allocator) alive across rebuilds;
        # static builds use a fresh one, released after flattening.
        if config.static or builder.dynamic_handle is None:
            handle = lib.rtcNewBVH(device.handle)
            if not handle:
                device.raise_if_error("rtcNewBVH", config, failed=True)
            if not config.static:
                builder.dynamic_handle = handle
        else:
            handle = builder.dynamic_handle
        args = RTCBuildArguments(
            byteSize=ctypes.sizeof(RTCBuildArguments),
            buildQuality=config.embree_quality,
            buildFlags=config.embree_build_flags,
            maxBranchingFactor=config.branchingFactor,
            maxDepth=config.maxDepth,
            sahBlockSize=config.sahBlockSize,
            minLeafSize=config.minLeafSize,
            maxLeafSize=config.maxLeafSize,
            traversalCost=config.travcost,
            intersectionCost=config.intcost,
            bvh=handle,
            primitives=prims.ctypes.data,
            primitiveCount=n,
            primitiveArrayCapacity=capacity,
            createNode=create_node,
            setNodeChildren=set_children,
            setNodeBounds=set_bounds,
            createLeaf=create_leaf,
            splitPrimitive=split if spatial else None,
            buildProgress=None,
            userPtr=ctx.ctypes.data,
        )
        try:
            device.clear_errors()
            root = lib.rtcBuildBVH(ctypes.byref(args))
            device.raise_if_error("rtcBuildBVH", config, failed=not root)
            if ctx[_CTX_ERROR]:
                raise EmbreeBuildError(
                    "rtcBuildBVH set a node's children or bounds with another child count "
                    "than it created the node with", 0, config)
            tree = _flat_tree(root, capacity, config)
        finally:
            if config.static:
                lib.rtcReleaseBVH(handle)
    return _flat_bvh(tree, root_bounds, vertices, triangles, config)


def _flat_tree(root, capacity: int, config: BuildConfig):
    """Flatten the pointer tree (``_flatten``) into arrays sized from an upper bound.

    Every inner node has at least two children and every leaf a reference, so a tree over
    ``capacity`` references has fewer inner nodes and leaves than that: one walk fills
    arrays of that size and keeps their used part.  Should a tree break the bound,
    ``_flatten`` stops before writing past an end and the exact counts are taken.
    """
    width = config.branchingFactor
    for attempt in range(2):
        if attempt == 0:
            cap_inner = cap_leaves = cap_refs = max(int(capacity), 1)
        else:
            n_inner, n_leaves, n_refs, depth = _count_tree(root)
            if depth > MAX_TREE_DEPTH:
                break
            cap_inner, cap_leaves, cap_refs = max(n_inner, 1), max(n_leaves, 1), max(n_refs, 1)
        nodes = aligned_empty((cap_inner,), node_dtype(width))
        words_f32 = nodes.view(np.float32).reshape(cap_inner, NODE_ROWS, width)
        words_i32 = nodes.view(np.int32).reshape(cap_inner, NODE_ROWS, width)
        leaf_offset = np.empty(cap_leaves, np.int32)
        leaf_count = np.empty(cap_leaves, np.int32)
        leaf_block = np.empty(cap_leaves, np.int32)
        prim_ref = np.empty(cap_refs, np.int32)
        n_inner, n_leaves, n_refs, n_blocks, depth, status = _flatten(
            root, words_f32, words_i32, leaf_offset, leaf_count, leaf_block, prim_ref,
            config.static, config.compact)
        if status == 0:
            break
    else:
        raise EmbreeBuildError("rtcBuildBVH returned a tree its own counts do not describe",
                               0, config)
    if depth > MAX_TREE_DEPTH:
        raise EmbreeBuildError(
            f"rtcBuildBVH returned a tree deeper than {MAX_TREE_DEPTH} levels", 0, config)
    if n_leaves:  # the leaf codes' fields (starts grow leaf by leaf: the last is the largest)
        check_leaf_encoding(int(leaf_count[:n_leaves].max()),
                            int((leaf_offset if config.compact else leaf_block)[n_leaves - 1]))
    return (nodes[:n_inner], leaf_offset[:n_leaves], leaf_count[:n_leaves],
            leaf_block[:n_leaves], prim_ref[:n_refs], n_blocks)


def _flat_bvh(tree, root_bounds, vertices, triangles, config: BuildConfig) -> FlatBVH:
    """The FlatBVH of a flattened tree: the root record, the coordinate bound and the
    Triangle4 blocks (none for compact leaves)."""
    nodes, leaf_offset, leaf_count, leaf_block, prim_ref, n_blocks = tree
    width = config.branchingFactor
    root = 0 if len(nodes) else -1
    # a one-leaf tree's leaf starts at block (or reference) 0
    root_node = root_record(root_bounds, root, width,
                            leaf_codes([0], leaf_count[:1])[0] if root < 0 else 0)
    if config.compact:
        blocks, leaf_block = pack_blocks(leaf_offset, leaf_count, prim_ref, vertices,
                                         triangles, True)
    else:
        blocks = fill_blocks(leaf_offset, leaf_count, leaf_block, prim_ref, vertices,
                             triangles, n_blocks)
    return FlatBVH(nodes["bounds"], nodes["refs"], leaf_offset, leaf_count, prim_ref,
                   root_bounds, vertices, triangles, width, root, int(config.robust),
                   int(config.compact), nodes=nodes,
                   node_refs=nodes.view(np.int32).reshape(-1, NODE_ROWS, width),
                   root_node=root_node, coord_bound=coordinate_bound(root_bounds), blocks=blocks,
                   block_prims=blocks.view(np.int32), leaf_block=leaf_block)
