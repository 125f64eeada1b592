"""Build a BVH with Embree's builder API (``rtcBuildBVH``) for one Table 1 configuration.

Paper §3.2: the tuner changes Embree's build parameters and rebuilds the acceleration
structure every iteration (Figure 1, "Build BVH").  Embree's builders are multithreaded and
call back into user code for every node and leaf, so the callbacks are numba ``@cfunc``
functions writing into memory from ``rtcThreadLocalAlloc``.  After the build, the pointer
tree is flattened into arrays (:class:`~bvhtune.bvh.flat.FlatBVH`); the flattening counts as
build time.

Node records written by the callbacks (in Embree-owned memory, freed with the RTCBVH):

* inner: ``int32 tag = 1, int32 n``, ``int64 child[8]`` (bytes 8..71),
  ``float32 bounds[8][6]`` (bytes 72..263);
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

from .config import MAX_LEAF_SIZE_LIMIT, RECOMMENDED, BuildConfig
from .embree_api import RTCBuildArguments, get_device, thread_local_alloc_address
from .errors import EmbreeBuildError
from .flat import FlatBVH
from .pointers import (
    as_float32_ptr,
    as_int32_ptr,
    as_int64_ptr,
    call_thread_local_alloc,
)

__all__ = ["build_bvh", "MAX_TREE_DEPTH", "SPATIAL_SPLIT_CAPACITY"]

#: deepest tree the traversal stack is sized for (Table 1's maxDepth range ends here)
MAX_TREE_DEPTH = 64
#: primitive array capacity, as a multiple of the triangle count, for spatial splits
SPATIAL_SPLIT_CAPACITY = 2.0

_TAG_INNER = 1
_TAG_LEAF = 2
_INNER_BYTES = 8 + 8 * 8 + 4 * 6 * 8
_CHILD_WORD = 1         # int64 index of child[0]
_BOUNDS_FLOAT = 18      # float32 index of bounds[0][0]

# user data shared with the callbacks: int64 words
_CTX_ALLOC_FN = 0
_CTX_VERTICES = 1
_CTX_TRIANGLES = 2
_CTX_WORDS = 4


# --- build callbacks (called by Embree from several threads at once) -------------------------

@cfunc(types.voidptr(types.voidptr, types.uint32, types.voidptr), cache=True, nopython=True)
def _create_node(allocator, child_count, user_ptr):
    ctx = as_int64_ptr(user_ptr)
    mem = call_thread_local_alloc(ctx[_CTX_ALLOC_FN], allocator, np.int64(_INNER_BYTES), np.int64(16))
    head = as_int32_ptr(mem)
    head[0] = _TAG_INNER
    head[1] = np.int32(child_count)
    return mem


@cfunc(types.void(types.voidptr, types.CPointer(types.int64), types.uint32, types.voidptr),
       cache=True, nopython=True)
def _set_node_children(node, children, child_count, user_ptr):
    words = as_int64_ptr(node)
    for i in range(child_count):
        words[_CHILD_WORD + i] = children[i]


@cfunc(types.void(types.voidptr, types.CPointer(types.int64), types.uint32, types.voidptr),
       cache=True, nopython=True)
def _set_node_bounds(node, bounds, child_count, user_ptr):
    out = as_float32_ptr(node)
    for i in range(child_count):
        b = as_float32_ptr(bounds[i])  # RTCBounds: lower xyz, pad, upper xyz, pad
        base = _BOUNDS_FLOAT + 6 * i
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


@cfunc(types.void(types.CPointer(types.float32), types.uint32, types.float32,
                  types.CPointer(types.float32), types.CPointer(types.float32), types.voidptr),
       cache=True, nopython=True)
def _split_primitive(prim, dim, pos, left, right, user_ptr):
    """Clip the triangle at the plane ``x[dim] = pos`` (quality 3, spatial splits).

    The bounds of each side are those of the triangle's vertices on that side plus the points
    where its edges cross the plane, intersected with the reference's current bounds (it may
    already be a fragment of an earlier split).
    """
    ctx = as_int64_ptr(user_ptr)
    vertices = as_float32_ptr(ctx[_CTX_VERTICES])
    triangles = as_int32_ptr(ctx[_CTX_TRIANGLES])
    prim_id = as_int32_ptr(prim)[7]
    # start both sides empty: lower = +inf, upper = -inf
    for k in range(3):
        left[k] = np.inf
        left[4 + k] = -np.inf
        right[k] = np.inf
        right[4 + k] = -np.inf
    for e in range(3):
        a = triangles[3 * prim_id + e]
        b = triangles[3 * prim_id + (e + 1) % 3]
        va = vertices[3 * a + dim]
        vb = vertices[3 * b + dim]
        for k in range(3):
            x = vertices[3 * a + k]
            if va <= pos:
                left[k] = min(left[k], x)
                left[4 + k] = max(left[4 + k], x)
            if va >= pos:
                right[k] = min(right[k], x)
                right[4 + k] = max(right[4 + k], x)
        # Edge crossing the plane: its intersection point belongs to both sides
        if (va < pos < vb) or (vb < pos < va):
            s = (pos - va) / (vb - va)
            for k in range(3):
                c = vertices[3 * a + k] + s * (vertices[3 * b + k] - vertices[3 * a + k])
                if k == dim:
                    c = pos
                left[k] = min(left[k], c)
                left[4 + k] = max(left[4 + k], c)
                right[k] = min(right[k], c)
                right[4 + k] = max(right[4 + k], c)
    # Clip to the reference's current bounds, which may already be a fragment
    for k in range(3):
        left[k] = max(left[k], prim[k])
        left[4 + k] = min(left[4 + k], prim[4 + k])
        right[k] = max(right[k], prim[k])
        right[4 + k] = min(right[4 + k], prim[4 + k])
    left[4 + dim] = min(left[4 + dim], pos)
    right[dim] = max(right[dim], pos)
    # A side that kept no part of the triangle gets a flat box on the plane, never an
    # inverted one (Embree would propagate it into node bounds)
    for k in range(3):
        if left[k] > left[4 + k]:
            left[4 + k] = left[k] = pos if k == dim else min(max(left[k], prim[k]), prim[4 + k])
        if right[k] > right[4 + k]:
            right[4 + k] = right[k] = pos if k == dim else min(max(right[k], prim[k]), prim[4 + k])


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
def _write_leaf(ptr, leaf, next_ref, leaf_offset, leaf_count, prim_ref):
    head = as_int32_ptr(ptr)
    leaf_offset[leaf] = next_ref
    leaf_count[leaf] = head[1]
    for i in range(head[1]):
        prim_ref[next_ref + i] = head[2 + i]
    return next_ref + head[1]


@njit(cache=True)
def _flatten(root, child_bounds, child_ref, leaf_offset, leaf_count, prim_ref, sort_lanes):
    """Copy the pointer tree into the wide-node arrays (see :mod:`bvhtune.bvh.flat`).

    Inner nodes are numbered in depth-first preorder, so a node's first inner child is the
    next record and a subtree stays together in memory: a ray descending the tree mostly
    reads neighbouring records.  Against the breadth-first numbering used until 2026-12-24
    that made traversal 1.13-1.35x faster on the bunny's BVH2 tree and 1.05-1.17x on its
    BVH4 trees (the same kernel in one process, cold and warm caches; docs/bvh.md), with the
    same hits and the same visits.  Leaves are numbered as their parents are written, so a
    node's leaf blocks are neighbours too.

    ``sort_lanes`` (static scenes) orders each node's children by decreasing surface area,
    so shadow rays try the largest child first; otherwise the lanes keep the builder's
    order.  ``child_bounds`` arrives filled with +inf, so unused lanes are boxes no ray
    enters.
    """
    head = as_int32_ptr(root)
    if head[0] == _TAG_LEAF:  # the whole tree is one leaf
        _write_leaf(root, 0, 0, leaf_offset, leaf_count, prim_ref)
        return
    n_inner = child_ref.shape[0]
    # work stack of (pointer, parent node, parent lane)
    work_ptr = np.empty(n_inner, np.int64)
    work_parent = np.empty(n_inner, np.int64)
    work_lane = np.empty(n_inner, np.int64)
    top = 1
    work_ptr[0] = root
    work_parent[0] = -1
    work_lane[0] = 0
    next_inner = 0
    next_leaf = 0
    next_ref = 0
    order = np.empty(8, np.int64)
    areas = np.empty(8, np.float64)
    while top > 0:
        top -= 1
        ptr = work_ptr[top]
        node = next_inner
        next_inner += 1
        if work_parent[top] >= 0:
            child_ref[work_parent[top], work_lane[top]] = node
        head = as_int32_ptr(ptr)
        words = as_int64_ptr(ptr)
        fl = as_float32_ptr(ptr)
        n = head[1]
        for i in range(n):
            order[i] = i
            if sort_lanes:
                b = _BOUNDS_FLOAT + 6 * i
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
            b = _BOUNDS_FLOAT + 6 * i
            for k in range(6):
                child_bounds[node, k, lane] = fl[b + k]
            child = words[_CHILD_WORD + i]
            if as_int32_ptr(child)[0] == _TAG_LEAF:
                child_ref[node, lane] = -1 - next_leaf
                next_ref = _write_leaf(child, next_leaf, next_ref, leaf_offset, leaf_count, prim_ref)
                next_leaf += 1
        # push the inner children in reverse, so that lane 0's comes next
        for step in range(n):
            lane = n - 1 - step
            child = words[_CHILD_WORD + order[lane]]
            if as_int32_ptr(child)[0] != _TAG_LEAF:
                work_ptr[top] = child
                work_parent[top] = node
                work_lane[top] = lane
                top += 1


# --- public entry point ----------------------------------------------------------------------

_BUILD_LOCK = threading.Lock()  # one build per device at a time (the RTCBVH is reused)
_CALLBACKS = None


def _callback_addresses():
    global _CALLBACKS
    if _CALLBACKS is None:
        _CALLBACKS = (_create_node.address, _set_node_children.address, _set_node_bounds.address,
                      _create_leaf.address, _split_primitive.address)
    return _CALLBACKS


def _aligned_zeros(shape, dtype, align=64):
    """Zeroed array whose data pointer is aligned to ``align`` bytes (RTC_ALIGN(32))."""
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape)) * dtype.itemsize
    raw = np.zeros(nbytes + align, np.uint8)
    start = (-raw.ctypes.data) % align
    return raw[start:start + nbytes].view(dtype).reshape(shape)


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
    prims = _aligned_zeros((capacity, 8), np.float32)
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
            n_inner, n_leaves, n_refs, depth = _count_tree(root)
            if depth > MAX_TREE_DEPTH:
                raise EmbreeBuildError(
                    f"rtcBuildBVH returned a tree deeper than {MAX_TREE_DEPTH} levels", 0, config)
            width = config.branchingFactor
            child_bounds = np.full((n_inner, 6, width), np.inf, np.float32)
            child_ref = np.zeros((n_inner, width), np.int32)
            leaf_offset = np.empty(n_leaves, np.int32)
            leaf_count = np.empty(n_leaves, np.int32)
            prim_ref = np.empty(n_refs, np.int32)
            _flatten(root, child_bounds, child_ref, leaf_offset, leaf_count, prim_ref, config.static)
        finally:
            if config.static:
                lib.rtcReleaseBVH(handle)
    return FlatBVH(child_bounds, child_ref, leaf_offset, leaf_count, prim_ref, root_bounds,
                   vertices, triangles, width, 0 if n_inner else -1, int(config.robust),
                   int(config.compact))
