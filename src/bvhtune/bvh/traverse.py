"""Ray traversal of the flattened BVH: closest hit and any hit (shadow rays).

``ray_closest_hit`` and ``ray_any_hit`` are numba device functions for other kernels (the
path tracer calls them for every ray); ``trace_closest`` and ``trace_any`` are the Python
wrappers over arrays of rays, parallel across threads over chunks of rays, each chunk traced
by a serial kernel.

The kernels follow the design of Embree's single-ray traversal (``BVHNIntersector1``), as
the paper's renderer (§3.1) traverses Embree's BVH4/BVH8 with it:

* the node width is a compile-time constant: the node records' type carries it
  (:func:`~bvhtune.bvh.flat.node_dtype`), so numba compiles one specialisation per branching
  factor (Table 1 ``branchingFactor``);
* one inner node's boxes are tested together by explicit SIMD code (``_box_hits``, LLVM
  vector IR): per plane one float32 FMA ``t = b * (1/d) - o * (1/d)`` with ``o * (1/d)``
  precomputed per ray, the near and far planes chosen once per ray from the direction's
  signs, min/max, and one compare that yields the hit lanes as a bit mask;
* the bit mask is walked with count-trailing-zeros, in Embree's order: one child hit, descend
  without touching the stack; two, push the far one and descend into the near one; more,
  push them and sort only the new entries by distance, then continue with the nearest.  At
  width 2 (Table 1's recommended BVH2) whether one child is hit or both is decided without
  a branch (the far child is written to the stack always, the stack pointer moves by 0 or
  1): that branch was close to a coin toss and often mispredicted (without it frames run
  1.17-1.34x faster, bench-trace's incoherent rays 1.5-1.6x with the prefetch below; the
  same at width 4 and 8 measured slower, docs/benchmarks/branchless-2026-12-24/).  Which
  child is the near one is written as a select too, but LLVM's x86 cmov converter turns it
  into a branch, and that is faster (most likely: a predicted branch starts the next
  node's loads before the distance compare is done).  With the converter off (a real
  cmov) frames ran 0.78-0.97x as fast (docs/benchmarks/cmov-2026-12-25/);
* node records are 64-byte aligned, bounds and child references together
  (:mod:`bvhtune.bvh.flat`); a leaf's reference in the record (row ``CODE_ROW``) holds its
  first block (or prim_ref entry) and its triangle count, so that entering a leaf reads no
  other array before the triangles (``leaf_count`` and ``leaf_block`` were a dependent,
  mostly missing load per leaf: removing them gave +13–16% on the bunny, same-run A/B);
* precomputed leaves (``compact=False``) are tested as structure-of-arrays blocks of four
  triangles (Embree's Triangle4, :func:`~bvhtune.bvh.flat.pack_blocks`), all four lanes at
  once in float64 vector code, branch-free, with the hit lanes as a bit mask (measured
  faster than one triangle at a time even for leaves of one triangle); index-only leaves
  (``compact=True``) gather and test one triangle at a time.
  Both forms do the same float64 arithmetic in the same order (Möller–Trumbore, or the
  watertight test in robust mode), so they return the same hits: float64 because the hits
  must equal a float64 brute force (tests/naive.py) to 1e-12.  A float32 Triangle4 test in
  front of it, as a conservative filter with a rigorous error bound (hits bitwise the same),
  measured no faster: the leaves are bound by memory latency, not arithmetic (docs/bvh.md,
  docs/benchmarks/float32-filter-2026-12-20.patch);
* in closest-hit traversal, the children the box test finds are prefetched
  (``_prefetch_child``; the first two in lane order, the rest measured no faster) before the
  traversal gets to them: a leaf's first block, or an inner node's record and the lines
  after it, the address chosen by a select (a leaf block alone gave +2-6% on the bunny's
  BVH4/BVH8 trees and +1% on BVH2; inner records too, +3-7% more at BVH4/BVH8; in any-hit
  traversal it measured no faster in frames and is not used);
* ``trace_closest`` computes the geometric normal from the hit's leaf block (the same
  float32 vertices, so the same normal), which the test has just read, instead of gathering
  the triangle's indices and vertices (two dependent cache misses per hit ray: +6–21%);
* the kernels read the BVH through data pointers (``_view``), taken once per chunk of rays
  or image tile: numba takes a reference (two atomic operations) on every array it binds,
  which per ray cost about a third of the traversal time;
* the two traversal bodies (``_closest_hit``, ``_any_hit``) are ordinary numba functions,
  called from their wrappers, not inlined into each at numba's IR level
  (``inline="always"``): numba copies and retypes an inlined body at every call site, which
  for these two took 28 of the renderer's 82 s of first compile (three widths), and the
  frames measured the same either way (docs/bvh.md, 2026-12-24).

The float32 box test is *conservative*: each slab distance is moved outwards by a per-ray
bound on its rounding error (``_BOX_ERROR``, see ``_ray_constants``), the query interval is
rounded outwards to float32, and the closest hit so far is rounded up before boxes are
clipped against it.  So rounding never culls a box the ray really touches before the
closest hit, and the closest hit (float64 triangle test, ties broken by the smaller triangle
id) does not depend on the tree: every configuration with the same ``robust`` flag returns
the same hits.

Deterministic cost measure: every kernel increments ``counters[0]`` by the number of nodes
visited (the root box, each inner node whose lanes were tested, each leaf) and
``counters[1]`` by the number of ray/triangle tests.  These counts depend on the tree (and
so on the Table 1 configuration) but not on timing noise.

Two intersection modes (Table 1 ``robust``), which differ only in the triangle test:

* plain: Möller–Trumbore (float64, no back-face culling);
* robust: the watertight ray/triangle test of Woop, Benthin and Wald (JCGT 2013), which
  never lets a ray slip between triangles sharing an edge.

The box test is the same conservative float32 test in both modes, so ``robust`` changes
neither the tree nor the traversal order: only which triangle a ray hits at an edge or a
vertex, and the last bits of the hit distances (and through them, rarely, which boxes lie
beyond the closest hit so far, so the counters).

Ties (two triangles at exactly the same distance, e.g. at a shared edge) are broken by the
smaller triangle id, so the closest hit does not depend on the order nodes are visited in:
the image does not depend on the tree.

Alpha cut-outs (issue 17; MTL ``map_d``): the ``_masked`` kernels take an
:class:`AlphaMask` (a texture per triangle, -1 for opaque ones, the per-vertex texture
coordinates and the packed texels).  A hit candidate that the kernel would accept (inside
the query interval and, for closest hit, nearer than the best so far) on a masked triangle
has its mask sampled at the hit's texture coordinates (bilinear, repeat wrap,
:func:`texture_alpha`); below :data:`ALPHA_THRESHOLD` the candidate is skipped and traversal
goes on.  Each such lookup increments ``counters[COUNTER_ALPHA_TESTS]`` (= 2) and each skip
``counters[COUNTER_ALPHA_SKIPPED]`` (= 3): alpha tests are traversal work.  The test is
compiled in only where a mask is passed: with ``alpha=None`` (``_alpha_rejects``'s
overload for ``None`` is the constant False) the kernels are the plain ones, touch only
``counters[0]`` and ``counters[1]``, and return the same hits.  The closest hit is then the
nearest candidate (ties: smallest id) among those not cut away, whatever the tree.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from llvmlite import ir
from numba import carray, njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic, overload

from .flat import (BLOCK_ID_ROW, BLOCK_LANES, BLOCK_ROWS, CODE_ROW, LEAF_COUNT_BITS, NODE_ROWS,
                   FlatBVH)
from .pointers import stack_buffer_float32, stack_buffer_float64, stack_buffer_int32

__all__ = ["ray_closest_hit", "ray_any_hit", "bvh_view", "ray_closest_hit_view", "ray_any_hit_view",
           "ray_closest_hit_masked_view", "ray_closest_hit_slot_masked_view", "hit_vertices_view",
           "ray_any_hit_masked_view", "alpha_view", "AlphaMask",
           "make_alpha_mask", "texel_footprint", "texture_alpha", "ALPHA_THRESHOLD",
           "COUNTER_ALPHA_TESTS", "COUNTER_ALPHA_SKIPPED", "trace_closest", "trace_any",
           "STACK_SIZE"]

#: traversal stack entries: depth 64 with up to 7 siblings pushed per level, plus the root
STACK_SIZE = 7 * 64 + 8
_TINY = 1e-30
#: bound on the rounding error of one float32 slab distance, in units of
#: |1/d| * (max|b| + |o|) per axis: 1/d and o/d rounded to float32 (one unit each) and the
#: FMA's single rounding (one unit), plus a unit of slack; see ``_ray_constants``
_BOX_ERROR = 4.0 * 2.0**-24
_NO_HIT = -1
_LEAF_COUNT_MASK = (1 << LEAF_COUNT_BITS) - 1
_FLT_MAX = np.float32(3.4028234663852886e38)
#: counter slots of the masked kernels (0 and 1: node visits, triangle tests)
COUNTER_ALPHA_TESTS = 2
COUNTER_ALPHA_SKIPPED = 3
#: a hit whose cut-out alpha is below this is skipped (bvhtune.scene.textures)
ALPHA_THRESHOLD = 0.5


# --- SIMD building blocks (LLVM IR through numba intrinsics) --------------------------------

@intrinsic
def _cttz(typingctx, x):
    """Count trailing zeros of a non-zero integer (one ``tzcnt``): the lowest set lane."""
    if not isinstance(x, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        return builder.cttz(args[0], ir.Constant(ir.IntType(1), 1))

    return x(x), codegen


@intrinsic
def _data_pointer(typingctx, array):
    """Pointer to a C-contiguous array's first element, with no reference taken.

    The per-ray kernels read the BVH through such pointers: binding an array to a variable
    costs numba an atomic reference increment and decrement, which per ray (a dozen arrays)
    took a third of the traversal time.  The caller keeps the arrays alive.
    """
    if not (isinstance(array, types.Array) and array.layout == "C"):
        return None

    def codegen(context, builder, signature, args):
        return context.make_array(signature.args[0])(context, builder, args[0]).data

    return types.CPointer(array.dtype)(array), codegen


def _node_width(record):
    bounds = record.typeof("bounds")
    if bounds.dtype != types.float32 or len(bounds.shape) != 2 or bounds.shape[0] != 6:
        return None
    return bounds.shape[1]


@intrinsic
def _width(typingctx, nodes):
    """The node width W of the records ``nodes`` points to, as a compile-time constant (so
    that ``if _width(nodes) == 2:`` costs nothing: LLVM folds it and drops the other path)."""
    if not (isinstance(nodes, types.CPointer) and isinstance(nodes.dtype, types.Record)):
        return None
    width = _node_width(nodes.dtype)
    if width is None:
        return None

    def codegen(context, builder, signature, args):
        return ir.Constant(ir.IntType(64), width)

    return types.int64(nodes), codegen


@intrinsic
def _child(typingctx, nodes, node, lane):
    """Kernel reference ``lane`` of node record ``node`` (int32, row CODE_ROW)."""
    if not (isinstance(nodes, types.CPointer) and isinstance(nodes.dtype, types.Record)
            and isinstance(node, types.Integer) and isinstance(lane, types.Integer)):
        return None
    width = _node_width(nodes.dtype)
    if width is None:
        return None

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        words = builder.bitcast(args[0], ir.IntType(32).as_pointer())
        at = builder.add(
            builder.mul(context.cast(builder, args[1], signature.args[1], types.int64),
                        ir.Constant(i64, NODE_ROWS * width)),
            builder.add(ir.Constant(i64, CODE_ROW * width),
                        context.cast(builder, args[2], signature.args[2], types.int64)))
        return builder.load(builder.gep(words, [at]))

    return types.int32(nodes, node, lane), codegen


@intrinsic
def _prefetch_child(typingctx, nodes, blocks, code):
    """Prefetch what child reference ``code`` (as in ``_child``) points to: a leaf's first
    Triangle4 block (three cache lines), or an inner node's record and what follows it.

    Issued for the first two children the box test finds (at width 2 for both children,
    branch-free; prefetching the further ones a sort pushes measured no faster), so that
    its lines, often a miss to L3 or memory, are on their way while the traversal gets to
    it.  The address is chosen by a select, not a branch: whether a
    child is a leaf is as hard to predict as which children are hit.  At least three
    lines are fetched either way; for a BVH2 record (one line) that takes in the next two
    records, in depth-first order the child's own first descendants, which measured
    faster than the record alone (docs/bvh.md).  A prefetch never faults and changes no
    result.
    """
    if not (isinstance(nodes, types.CPointer) and isinstance(blocks, types.CPointer)
            and isinstance(code, types.Integer)):
        return None
    width = _node_width(nodes.dtype)
    if width is None:
        return None

    def codegen(context, builder, signature, args):
        i8p = ir.IntType(8).as_pointer()
        i32, i64 = ir.IntType(32), ir.IntType(64)
        ref = context.cast(builder, args[2], signature.args[2], types.int64)
        first = builder.ashr(builder.sub(ir.Constant(i64, -1), ref),
                             ir.Constant(i64, LEAF_COUNT_BITS))
        block_at = builder.gep(builder.bitcast(args[1], i8p),
                               [builder.mul(first, ir.Constant(i64, BLOCK_ROWS * BLOCK_LANES * 4))])
        record_at = builder.gep(builder.bitcast(args[0], i8p),
                                [builder.mul(ref, ir.Constant(i64, NODE_ROWS * width * 4))])
        is_leaf = builder.icmp_signed("<", ref, ir.Constant(i64, 0))
        data = builder.select(is_leaf, block_at, record_at)
        prefetch = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
            "llvm.prefetch.p0")
        block_lines = BLOCK_ROWS * BLOCK_LANES * 4 // 64
        for line in range(max(block_lines, NODE_ROWS * width * 4 // 64)):
            offset = ir.Constant(i64, 64 * line)
            if line < block_lines:
                address = builder.gep(data, [offset])
            else:  # the rest of a wide record (a leaf's block is complete: repeat its first)
                address = builder.select(is_leaf, data, builder.gep(record_at, [offset]))
            # read, keep in all cache levels, data cache
            builder.call(prefetch, [address, ir.Constant(i32, 0), ir.Constant(i32, 3),
                                    ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return types.none(nodes, blocks, code), codegen


@intrinsic
def _box_hits(typingctx, nodes, node, rows, ray, tnear, tfar, dist):
    """Slab test of the W child boxes of one node record, as vector code.

    ``nodes`` points to the node records (float32 (NODE_ROWS, W) each), ``rows`` the 6 rows
    (near x, y, z; far x, y, z) picked once per ray from the direction's signs, ``ray`` the
    9 float32 constants of ``_ray_constants`` (1/d, then the near and far offsets), and
    ``[tnear, tfar]`` the query interval.  Emits 6 FMAs, min/max and one compare over a
    ``<W x float>`` vector; stores the W entry distances to ``dist`` and returns the hit
    lanes as a bit mask.  Written out because numba's loop auto-vectorisation falls back to
    scalar code at some widths.
    """
    if not (isinstance(nodes, types.CPointer) and isinstance(nodes.dtype, types.Record)
            and isinstance(node, types.Integer)
            and isinstance(rows, types.UniTuple) and rows.count == 6
            and isinstance(ray, types.UniTuple) and ray.count == 9 and ray.dtype == types.float32
            and tnear == types.float32 and tfar == types.float32
            and isinstance(dist, types.CPointer) and dist.dtype == types.float32):
        return None
    width = _node_width(nodes.dtype)
    if width is None:
        return None
    sig = types.int64(nodes, node, rows, ray, tnear, tfar, dist)

    def codegen(context, builder, signature, args):
        nodes_v, node_v, rows_v, ray_v, tnear_v, tfar_v, dist_v = args
        data = builder.bitcast(nodes_v, ir.FloatType().as_pointer())
        i32, i64 = ir.IntType(32), ir.IntType(64)
        vec = ir.VectorType(ir.FloatType(), width)
        broadcast = ir.Constant(ir.VectorType(i32, width), [0] * width)

        def splat(x):
            v = builder.insert_element(ir.Constant(vec, ir.Undefined), x, ir.Constant(i32, 0))
            return builder.shuffle_vector(v, ir.Constant(vec, ir.Undefined), broadcast)

        base = builder.mul(context.cast(builder, node_v, signature.args[1], types.int64),
                           ir.Constant(i64, NODE_ROWS * width))
        planes = []
        for k in range(6):
            row = context.cast(builder, builder.extract_value(rows_v, k), rows.dtype, types.int64)
            at = builder.add(base, builder.mul(row, ir.Constant(i64, width)))
            planes.append(builder.load(builder.bitcast(builder.gep(data, [at]), vec.as_pointer()),
                                       align=4))
        consts = [splat(builder.extract_value(ray_v, k)) for k in range(9)]
        fma = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(vec, [vec, vec, vec]), f"llvm.fma.v{width}f32")
        # t = plane * (1/d) + offset: near planes with the near offsets, far with the far ones
        t = [builder.call(fma, [planes[k], consts[k % 3], consts[3 + k]]) for k in range(6)]

        def vmax(a, b):
            return builder.select(builder.fcmp_ordered(">", a, b), a, b)

        def vmin(a, b):
            return builder.select(builder.fcmp_ordered("<", a, b), a, b)

        entry = vmax(vmax(t[0], t[1]), vmax(t[2], splat(tnear_v)))
        leave = vmin(vmin(t[3], t[4]), vmin(t[5], splat(tfar_v)))
        hit = builder.fcmp_ordered("<=", entry, leave)
        builder.store(entry, builder.bitcast(dist_v, vec.as_pointer()), align=4)
        return builder.zext(builder.bitcast(hit, ir.IntType(width)), i64)

    return sig, codegen


# --- per-ray constants -----------------------------------------------------------------------

@njit(cache=True, inline="always")
def _safe_inverse(d):
    # Avoid 0 * inf = NaN in the slab test for axis-parallel rays
    if abs(d) < _TINY:
        d = _TINY if d >= 0.0 else -_TINY
    return 1.0 / d


@njit(cache=True, inline="always")
def _float32_up(x):
    """The smallest float32 >= x, but at most the largest finite float32.

    The clip keeps padding lanes (boxes at +inf, entered at t = +inf) out of the query
    interval of unbounded rays.
    """
    y = np.float32(x)
    if y < x:
        # at least one float32 step up (two at most): conservative is all that matters
        y = y + (abs(y) * np.float32(2.0**-22) + np.float32(1e-45))
    return min(y, _FLT_MAX)


@njit(cache=True, inline="always")
def _float32_down(x):
    """The largest float32 <= x."""
    y = np.float32(x)
    if y > x:
        y = y - (abs(y) * np.float32(2.0**-22) + np.float32(1e-45))
    return y


@njit(cache=True, inline="always")
def _ray_constants(bound_x, bound_y, bound_z, ox, oy, oz, dx, dy, dz):
    """Record rows and float32 constants of the conservative box test for one ray.

    Per axis, the box test computes ``t = fma(b, f32(1/d), c)`` with ``c = -(o/d)`` rounded
    to float32.  Against the exact ``(b - o) / d``, the three roundings (1/d, c, the FMA)
    each err by at most one float32 unit of ``|1/d| (|b| + |o|)``, and ``|b| <= bound``
    for every box of the tree.  So the near planes use ``c = -(o/d + E)`` and the far planes
    ``c = -(o/d - E)`` with ``E = _BOX_ERROR |1/d| (bound + |o|)``: the computed entry is
    never later, the computed exit never earlier than the exact one.
    """
    ix, iy, iz = _safe_inverse(dx), _safe_inverse(dy), _safe_inverse(dz)
    ex = _BOX_ERROR * abs(ix) * (bound_x + abs(ox))
    ey = _BOX_ERROR * abs(iy) * (bound_y + abs(oy))
    ez = _BOX_ERROR * abs(iz) * (bound_z + abs(oz))
    ray = (np.float32(ix), np.float32(iy), np.float32(iz),
           np.float32(-(ox * ix + ex)), np.float32(-(oy * iy + ey)), np.float32(-(oz * iz + ez)),
           np.float32(-(ox * ix - ex)), np.float32(-(oy * iy - ey)), np.float32(-(oz * iz - ez)))
    # near plane: lo for a positive direction, hi for a negative one (rows 0..2 / 3..5)
    nx = 0 if ix >= 0.0 else 3
    ny = 1 if iy >= 0.0 else 4
    nz = 2 if iz >= 0.0 else 5
    rows = (nx, ny, nz, (nx + 3) % 6, (ny + 3) % 6, (nz + 3) % 6)
    return rows, ray


# --- triangle tests (float64) ---------------------------------------------------------------

@njit(cache=True, inline="always")
def _triangle_vertices(prim_ref, tris, vs, ref):
    """The 9 coordinates of the triangle of leaf reference ``ref`` of an index-only leaf
    (``compact``), gathered through the scene's arrays.

    The arrays are data pointers (see ``_view``): ``tris`` 3 indices per triangle, ``vs`` 3
    floats per vertex.
    """
    t = 3 * np.int64(prim_ref[ref])
    a, b, c = 3 * np.int64(tris[t]), 3 * np.int64(tris[t + 1]), 3 * np.int64(tris[t + 2])
    return (vs[a], vs[a + 1], vs[a + 2], vs[b], vs[b + 1], vs[b + 2], vs[c], vs[c + 1],
            vs[c + 2])


@njit(cache=True, inline="always")
def _moller_trumbore(v, ox, oy, oz, dx, dy, dz):
    """Returns (t, u, v) or t = +inf on a miss; no back-face culling, as Embree."""
    ax, ay, az = np.float64(v[0]), np.float64(v[1]), np.float64(v[2])
    e1x, e1y, e1z = v[3] - ax, v[4] - ay, v[5] - az
    e2x, e2y, e2z = v[6] - ax, v[7] - ay, v[8] - az
    px = dy * e2z - dz * e2y
    py = dz * e2x - dx * e2z
    pz = dx * e2y - dy * e2x
    det = e1x * px + e1y * py + e1z * pz
    if det == 0.0:
        return np.inf, 0.0, 0.0
    inv = 1.0 / det
    sx, sy, sz = ox - ax, oy - ay, oz - az
    u = (sx * px + sy * py + sz * pz) * inv
    if u < 0.0 or u > 1.0:
        return np.inf, 0.0, 0.0
    qx = sy * e1z - sz * e1y
    qy = sz * e1x - sx * e1z
    qz = sx * e1y - sy * e1x
    w = (dx * qx + dy * qy + dz * qz) * inv
    if w < 0.0 or u + w > 1.0:
        return np.inf, 0.0, 0.0
    t = (e2x * qx + e2y * qy + e2z * qz) * inv
    return t, u, w


@njit(cache=True, inline="always")
def _watertight(v, ox, oy, oz, kx, ky, kz, sx, sy, sz):
    """Woop et al. 2013: shear the triangle into ray space; edge functions decide the hit."""
    o = (ox, oy, oz)
    okx, oky, okz = o[kx], o[ky], o[kz]
    ax = v[kx] - okx
    ay = v[ky] - oky
    az = v[kz] - okz
    bx = v[3 + kx] - okx
    by = v[3 + ky] - oky
    bz = v[3 + kz] - okz
    cx = v[6 + kx] - okx
    cy = v[6 + ky] - oky
    cz = v[6 + kz] - okz
    ax, ay = ax - sx * az, ay - sy * az
    bx, by = bx - sx * bz, by - sy * bz
    cx, cy = cx - sx * cz, cy - sy * cz
    e0 = cx * by - cy * bx  # weight of vertex a
    e1 = ax * cy - ay * cx  # weight of vertex b
    e2 = bx * ay - by * ax  # weight of vertex c
    if (e0 < 0.0 or e1 < 0.0 or e2 < 0.0) and (e0 > 0.0 or e1 > 0.0 or e2 > 0.0):
        return np.inf, 0.0, 0.0
    det = e0 + e1 + e2
    if det == 0.0:
        return np.inf, 0.0, 0.0
    t_scaled = (e0 * az + e1 * bz + e2 * cz) * sz
    t = t_scaled / det
    return t, e1 / det, e2 / det


@njit(cache=True, inline="always")
def _ray_space(dx, dy, dz):
    """Permutation and shear constants of the watertight test for one ray direction."""
    adx, ady, adz = abs(dx), abs(dy), abs(dz)
    kz = 0
    if ady > adx and ady >= adz:
        kz = 1
    elif adz > adx and adz > ady:
        kz = 2
    kx = (kz + 1) % 3
    ky = (kx + 1) % 3
    d = (dx, dy, dz)
    if d[kz] < 0.0:  # keep the winding so that edge signs stay consistent
        kx, ky = ky, kx
    dkz = d[kz]
    if dkz == 0.0:
        dkz = _TINY
    return kx, ky, kz, d[kx] / dkz, d[ky] / dkz, 1.0 / dkz


@njit(cache=True, inline="always")
def _intersect(robust, prim_ref, tris, vs, ref, ox, oy, oz, dx, dy, dz, kx, ky, kz, sx, sy, sz):
    """The triangle test of one index-only leaf reference (its vertices gathered)."""
    v = _triangle_vertices(prim_ref, tris, vs, ref)
    if robust:
        return _watertight(v, ox, oy, oz, kx, ky, kz, sx, sy, sz)
    return _moller_trumbore(v, ox, oy, oz, dx, dy, dz)


@njit(cache=True, inline="always")
def _block_moller_trumbore(blocks, block, ox, oy, oz, dx, dy, dz, lt, lu, lv):
    """Möller–Trumbore on the four triangles of a leaf block at once (Triangle4 form).

    The same float64 arithmetic, in the same order, as ``_moller_trumbore``, so the same
    hits; without its early exits (every lane is computed, a bit mask says which hit).
    Stores t, u, v per lane in ``lt``, ``lu``, ``lv``.
    """
    base = block * (BLOCK_ROWS * BLOCK_LANES)
    mask = 0
    for lane in range(BLOCK_LANES):
        k = base + lane
        ax = np.float64(blocks[k])
        ay = np.float64(blocks[k + 4])
        az = np.float64(blocks[k + 8])
        e1x, e1y, e1z = blocks[k + 12] - ax, blocks[k + 16] - ay, blocks[k + 20] - az
        e2x, e2y, e2z = blocks[k + 24] - ax, blocks[k + 28] - ay, blocks[k + 32] - az
        px = dy * e2z - dz * e2y
        py = dz * e2x - dx * e2z
        pz = dx * e2y - dy * e2x
        det = e1x * px + e1y * py + e1z * pz
        inv = 1.0 / det if det != 0.0 else 0.0
        sx, sy, sz = ox - ax, oy - ay, oz - az
        u = (sx * px + sy * py + sz * pz) * inv
        qx = sy * e1z - sz * e1y
        qy = sz * e1x - sx * e1z
        qz = sx * e1y - sy * e1x
        w = (dx * qx + dy * qy + dz * qz) * inv
        lt[lane] = (e2x * qx + e2y * qy + e2z * qz) * inv
        lu[lane] = u
        lv[lane] = w
        ok = (det != 0.0) & (u >= 0.0) & (u <= 1.0) & (w >= 0.0) & (u + w <= 1.0)
        mask |= np.int64(ok) << lane
    return mask


@njit(cache=True, inline="always")
def _block_watertight(blocks, block, ox, oy, oz, kx, ky, kz, sx, sy, sz, lt, lu, lv):
    """The watertight test (``_watertight``, same arithmetic) on a leaf block's four lanes."""
    base = block * (BLOCK_ROWS * BLOCK_LANES)
    o = (ox, oy, oz)
    okx, oky, okz = o[kx], o[ky], o[kz]
    rx, ry, rz = kx * BLOCK_LANES, ky * BLOCK_LANES, kz * BLOCK_LANES
    mask = 0
    for lane in range(BLOCK_LANES):
        k = base + lane
        ax = blocks[k + rx] - okx
        ay = blocks[k + ry] - oky
        az = blocks[k + rz] - okz
        bx = blocks[k + 12 + rx] - okx
        by = blocks[k + 12 + ry] - oky
        bz = blocks[k + 12 + rz] - okz
        cx = blocks[k + 24 + rx] - okx
        cy = blocks[k + 24 + ry] - oky
        cz = blocks[k + 24 + rz] - okz
        ax, ay = ax - sx * az, ay - sy * az
        bx, by = bx - sx * bz, by - sy * bz
        cx, cy = cx - sx * cz, cy - sy * cz
        e0 = cx * by - cy * bx
        e1 = ax * cy - ay * cx
        e2 = bx * ay - by * ax
        mixed = ((e0 < 0.0) | (e1 < 0.0) | (e2 < 0.0)) & ((e0 > 0.0) | (e1 > 0.0) | (e2 > 0.0))
        det = e0 + e1 + e2
        safe = det if det != 0.0 else 1.0
        lt[lane] = ((e0 * az + e1 * bz + e2 * cz) * sz) / safe
        lu[lane] = e1 / safe
        lv[lane] = e2 / safe
        mask |= np.int64(~mixed & (det != 0.0)) << lane
    return mask



# --- alpha cut-outs ---------------------------------------------------------------------------

class AlphaMask(NamedTuple):
    """Cut-out masks for the ``_masked`` kernels (see the module docstring); build it with
    :func:`make_alpha_mask`.  The texel layout is :mod:`bvhtune.scene.textures`' (RGBA
    bytes, row 0 the image's top; channel 3 the mask)."""

    triangle_texture: np.ndarray  # int32 (T,) mask texture of each triangle, -1 opaque
    uvs: np.ndarray               # float32 (V, 2) texture coordinates per vertex
    texels: np.ndarray            # uint8 (N, 4) every texture's texels, one after another
    offset: np.ndarray            # int64 (K,) first texel of each texture
    width: np.ndarray             # int32 (K,)
    height: np.ndarray            # int32 (K,)


def make_alpha_mask(triangle_texture, uvs, texels, offset, width, height) -> AlphaMask:
    """Check and pack the arrays of an :class:`AlphaMask` (contiguous, the kernels' types)."""
    mask = AlphaMask(np.ascontiguousarray(triangle_texture, np.int32),
                     np.ascontiguousarray(uvs, np.float32),
                     np.ascontiguousarray(np.asarray(texels).reshape(-1, 4), np.uint8),
                     np.ascontiguousarray(offset, np.int64), np.ascontiguousarray(width, np.int32),
                     np.ascontiguousarray(height, np.int32))
    k = len(mask.offset)
    if mask.width.shape != (k,) or mask.height.shape != (k,) or \
            np.any(mask.width < 1) or np.any(mask.height < 1):
        raise ValueError("alpha mask: offset, width and height need one positive entry per "
                         "texture")
    if k and np.any(mask.offset + mask.width.astype(np.int64) * mask.height > len(mask.texels)):
        raise ValueError("alpha mask: a texture runs past the end of the texels")
    if mask.uvs.ndim != 2 or mask.uvs.shape[1] != 2 or not np.all(np.isfinite(mask.uvs)):
        raise ValueError("alpha mask: uvs must be finite, shape (V, 2)")
    if mask.triangle_texture.ndim != 1 or (len(mask.triangle_texture) and (
            mask.triangle_texture.min() < -1 or mask.triangle_texture.max() >= k)):
        raise ValueError(f"alpha mask: triangle_texture must be -1 or a texture index "
                         f"(0..{k - 1})")
    return mask


@njit(cache=True, inline="always")
def texel_footprint(width, height, s, t):
    """The four texels and weights of a bilinear lookup at texture coordinates (s, t).

    Repeat wrap; t = 0 is the image's bottom row (OBJ ``vt``), texel centres at half-integer
    positions.  Returns ``(i0, i1, j0, j1, fx, fy)``: columns i0, i1 = i0 + 1 and rows j0,
    j1 = j0 + 1 (wrapped), blended by ``(1 - fx, fx)`` and ``(1 - fy, fy)``.
    """
    x = s * width - 0.5
    y = (1.0 - t) * height - 0.5
    x0 = math.floor(x)
    y0 = math.floor(y)
    i0 = np.int64(x0) % width
    j0 = np.int64(y0) % height
    return i0, (i0 + 1) % width, j0, (j0 + 1) % height, x - x0, y - y0


@njit(cache=True, inline="always")
def texture_alpha(texels, offset, width, height, tex, s, t):
    """Bilinear mask value (channel 3, texel / 255) of texture ``tex`` at (s, t).

    The arrays may be data pointers (``alpha_view``) or arrays: ``texels`` flat bytes."""
    w = np.int64(width[tex])
    i0, i1, j0, j1, fx, fy = texel_footprint(w, np.int64(height[tex]), s, t)
    base = np.int64(offset[tex])
    a00 = np.float64(texels[4 * (base + j0 * w + i0) + 3])
    a10 = np.float64(texels[4 * (base + j0 * w + i1) + 3])
    a01 = np.float64(texels[4 * (base + j1 * w + i0) + 3])
    a11 = np.float64(texels[4 * (base + j1 * w + i1) + 3])
    top = a00 + fx * (a10 - a00)
    bottom = a01 + fx * (a11 - a01)
    return (top + fy * (bottom - top)) * (1.0 / 255.0)


@njit(cache=True, inline="always")
def _hit_uv(tris, uvs, prim, u, v):
    """Texture coordinates at barycentrics (u, v) of triangle ``prim`` (data pointers)."""
    k = 3 * np.int64(prim)
    a, b, c = 2 * np.int64(tris[k]), 2 * np.int64(tris[k + 1]), 2 * np.int64(tris[k + 2])
    w = 1.0 - u - v
    return (w * uvs[a] + u * uvs[b] + v * uvs[c],
            w * uvs[a + 1] + u * uvs[b + 1] + v * uvs[c + 1])


def _alpha_rejects(alpha, tris, prim, u, v, counters):
    """True when the hit (prim, u, v) is cut away by the mask (numba only: see overload)."""
    raise NotImplementedError


@overload(_alpha_rejects, inline="always")
def _alpha_rejects_impl(alpha, tris, prim, u, v, counters):
    if isinstance(alpha, types.NoneType):
        # no mask: a constant, so the plain kernels carry no trace of the test
        return lambda alpha, tris, prim, u, v, counters: False

    def impl(alpha, tris, prim, u, v, counters):
        tri_texture, uvs, texels, offset, width, height = alpha
        tex = tri_texture[prim]
        if tex < 0:
            return False
        counters[COUNTER_ALPHA_TESTS] += 1
        s, t = _hit_uv(tris, uvs, prim, u, v)
        if texture_alpha(texels, offset, width, height, tex, s, t) < ALPHA_THRESHOLD:
            counters[COUNTER_ALPHA_SKIPPED] += 1
            return True
        return False

    return impl


def _alpha_view_of(alpha):
    raise NotImplementedError


@overload(_alpha_view_of, inline="always")
def _alpha_view_of_impl(alpha):
    if isinstance(alpha, types.NoneType):
        return lambda alpha: None

    def impl(alpha):
        return (_data_pointer(alpha.triangle_texture), _data_pointer(alpha.uvs),
                _data_pointer(alpha.texels), _data_pointer(alpha.offset),
                _data_pointer(alpha.width), _data_pointer(alpha.height))

    return impl


@njit(cache=True)
def alpha_view(alpha):
    """Data pointers of an :class:`AlphaMask` for the ``_masked`` kernels (None for None);
    valid while ``alpha`` is alive, as :func:`bvh_view`."""
    return _alpha_view_of(alpha)


# --- single-ray kernels ----------------------------------------------------------------------

@njit(cache=True, inline="always")
def _view(bvh):
    """The BVH as the kernels read it: data pointers and scalars, no array references.

    Valid while ``bvh`` is alive (the caller holds it).
    """
    return (_data_pointer(bvh.nodes), _data_pointer(bvh.root_node),
            _child(_data_pointer(bvh.root_node), 0, 0),
            bvh.coord_bound[0], bvh.coord_bound[1], bvh.coord_bound[2],
            _data_pointer(bvh.leaf_offset), _data_pointer(bvh.leaf_count),
            _data_pointer(bvh.prim_ref), _data_pointer(bvh.triangles),
            _data_pointer(bvh.vertices), bvh.robust, bvh.compact,
            _data_pointer(bvh.blocks), _data_pointer(bvh.block_prims), _data_pointer(bvh.leaf_block))


@njit(cache=True, error_model="numpy")
def _closest_hit(view, alpha, ox, oy, oz, dx, dy, dz, tmin, tmax, counters):
    """Closest hit of one ray on a ``_view`` of the BVH; see :func:`ray_closest_hit`.

    ``counters`` is a pointer to the two int64 counters (four with a mask); ``alpha`` an
    ``alpha_view`` or None (the plain kernel).
    """
    (nodes, root_node, root, bound_x, bound_y, bound_z, leaf_offset, leaf_count, prim_ref, tris,
     vs, robust, compact, blocks, block_prims, leaf_block) = view
    rows, ray = _ray_constants(bound_x, bound_y, bound_z, ox, oy, oz, dx, dy, dz)
    kx, ky, kz, sx, sy, sz = _ray_space(dx, dy, dz) if robust else (0, 1, 2, 0.0, 0.0, 1.0)
    best_t = tmax
    best_prim = _NO_HIT
    best_u = 0.0
    best_v = 0.0
    best_at = np.int64(-1)  # the best hit's block * BLOCK_LANES + lane (-1: gathered, compact leaves)
    near32 = _float32_down(tmin)
    far32 = _float32_up(tmax)   # the query's end, then the closest hit so far, rounded up
    # lane entry distances, and the traversal stack, on the machine stack: no heap per ray
    dist_p = stack_buffer_float32(8)
    dist = carray(dist_p, 8)
    stack_ref = carray(stack_buffer_int32(STACK_SIZE), STACK_SIZE)
    stack_t = carray(stack_buffer_float32(STACK_SIZE), STACK_SIZE)
    lt = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)  # a leaf block's t, u, v
    lu = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
    lv = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
    if (_box_hits(root_node, 0, rows, ray, near32, far32, dist_p) & 1) == 0:
        counters[0] += 1
        return np.inf, _NO_HIT, 0.0, 0.0, -1
    visits = 1  # the root box
    tests = 0
    node = root
    top = 0
    while True:
        visits += 1
        if node >= 0:
            mask = _box_hits(nodes, node, rows, ray, near32, far32, dist_p)
            if _width(nodes) == 2 and mask != 0:
                # BVH2 (Table 1's recommended width): the same order as below. One hit
                # or both is decided without a branch, a coin toss for the predictor
                # (frames 1.17-1.34x faster, docs/bvh.md); near or far is left to LLVM,
                # which branches on it (faster than a cmov: module docstring)
                child0 = _child(nodes, node, 0)
                child1 = _child(nodes, node, 1)
                d0 = dist[0]
                d1 = dist[1]
                both = mask == 3
                second = (mask == 2) | (both & (d1 < d0))  # lane 1 is the nearer hit
                near = child1 if second else child0
                far = child0 if second else child1
                # write the far child always, keep it only when both are hit
                stack_ref[top] = far
                stack_t[top] = d0 if second else d1
                top += np.int64(both)
                if not compact:
                    # both children, a missed one too: cheaper than a branch on it
                    _prefetch_child(nodes, blocks, near)
                    _prefetch_child(nodes, blocks, far)
                node = near
                continue
            if mask != 0:
                # one child hit: descend without touching the stack
                lane0 = _cttz(mask)
                mask &= mask - 1
                child0 = _child(nodes, node, lane0)
                if not compact:
                    _prefetch_child(nodes, blocks, child0)
                if mask == 0:
                    node = child0
                    continue
                # two: push the far one, descend into the near one
                lane1 = _cttz(mask)
                mask &= mask - 1
                child1 = _child(nodes, node, lane1)
                if not compact:
                    _prefetch_child(nodes, blocks, child1)
                d0 = dist[lane0]
                d1 = dist[lane1]
                if mask == 0:
                    if d0 <= d1:
                        stack_ref[top] = child1
                        stack_t[top] = d1
                        node = child0
                    else:
                        stack_ref[top] = child0
                        stack_t[top] = d0
                        node = child1
                    top += 1
                    continue
                # more: push all, insertion-sort only the new entries (nearest on top)
                base = top
                stack_ref[top] = child0
                stack_t[top] = d0
                top += 1
                te = d1
                child = child1
                while True:
                    j = top
                    while j > base and stack_t[j - 1] < te:
                        stack_t[j] = stack_t[j - 1]
                        stack_ref[j] = stack_ref[j - 1]
                        j -= 1
                    stack_t[j] = te
                    stack_ref[j] = child
                    top += 1
                    if mask == 0:
                        break
                    lane = _cttz(mask)
                    mask &= mask - 1
                    te = dist[lane]
                    child = _child(nodes, node, lane)
                top -= 1
                node = stack_ref[top]
                continue
        else:
            code = -1 - node
            count = code & _LEAF_COUNT_MASK
            first = code >> LEAF_COUNT_BITS  # first block, or first prim_ref entry if compact
            tests += count
            if compact:
                # index-only leaves: gather each triangle's vertices, one at a time
                for r in range(first, first + count):
                    t, u, v = _intersect(robust, prim_ref, tris, vs, r, ox, oy, oz, dx, dy, dz,
                                         kx, ky, kz, sx, sy, sz)
                    if t > tmin and t <= best_t and t < np.inf:
                        prim = prim_ref[r]
                        if t < best_t or best_prim == _NO_HIT or prim < best_prim:
                            if _alpha_rejects(alpha, tris, prim, u, v, counters):
                                continue
                            best_t, best_prim, best_u, best_v = t, prim, u, v
                            far32 = _float32_up(best_t)
            else:
                # precomputed leaves: blocks of four triangles, tested lane-parallel
                for block in range(first, first + (count + BLOCK_LANES - 1) // BLOCK_LANES):
                    if robust:
                        hits = _block_watertight(blocks, block, ox, oy, oz, kx, ky, kz, sx, sy,
                                                 sz, lt, lu, lv)
                    else:
                        hits = _block_moller_trumbore(blocks, block, ox, oy, oz, dx, dy, dz,
                                                      lt, lu, lv)
                    while hits != 0:
                        lane = _cttz(hits)
                        hits &= hits - 1
                        t = lt[lane]
                        if t > tmin and t <= best_t and t < np.inf:
                            prim = block_prims[(block * BLOCK_ROWS + BLOCK_ID_ROW) * BLOCK_LANES
                                               + lane]
                            if t < best_t or best_prim == _NO_HIT or prim < best_prim:
                                if _alpha_rejects(alpha, tris, prim, lu[lane], lv[lane],
                                                  counters):
                                    continue
                                best_t, best_prim, best_u, best_v = t, prim, lu[lane], lv[lane]
                                best_at = block * BLOCK_LANES + lane
                                far32 = _float32_up(best_t)
        # pop the nearest entry that does not lie beyond the closest hit so far
        found = False
        while top > 0:
            top -= 1
            if stack_t[top] <= far32:
                node = stack_ref[top]
                found = True
                break
        if not found:
            break
    counters[0] += visits
    counters[1] += tests
    if best_prim == _NO_HIT:
        return np.inf, _NO_HIT, 0.0, 0.0, -1
    return best_t, best_prim, best_u, best_v, best_at


@njit(cache=True, error_model="numpy")
def _any_hit(view, alpha, ox, oy, oz, dx, dy, dz, tmin, tmax, counters):
    """Occlusion of one ray on a ``_view`` of the BVH; see :func:`ray_any_hit`."""
    (nodes, root_node, root, bound_x, bound_y, bound_z, leaf_offset, leaf_count, prim_ref, tris,
     vs, robust, compact, blocks, block_prims, leaf_block) = view
    rows, ray = _ray_constants(bound_x, bound_y, bound_z, ox, oy, oz, dx, dy, dz)
    kx, ky, kz, sx, sy, sz = _ray_space(dx, dy, dz) if robust else (0, 1, 2, 0.0, 0.0, 1.0)
    near32 = _float32_down(tmin)
    far32 = _float32_up(tmax)
    dist_p = stack_buffer_float32(8)
    stack_ref = carray(stack_buffer_int32(STACK_SIZE), STACK_SIZE)
    lt = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
    lu = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
    lv = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
    counters[0] += 1
    if (_box_hits(root_node, 0, rows, ray, near32, far32, dist_p) & 1) == 0:
        return False
    node = root
    top = 0
    visits = 0
    tests = 0
    hit = False
    while True:
        visits += 1
        if node >= 0:
            mask = _box_hits(nodes, node, rows, ray, near32, far32, dist_p)
            if _width(nodes) == 2 and mask != 0:
                # BVH2: the order below (the lower hit lane first), one hit or both
                # without a branch, as in _closest_hit (LLVM branches on which child)
                child1 = _child(nodes, node, 1)
                stack_ref[top] = child1
                top += np.int64(mask == 3)
                node = _child(nodes, node, 0) if mask & 1 else child1
                continue
            if mask != 0:
                lane0 = _cttz(mask)
                mask &= mask - 1
                # push the other hit lanes highest first, so the next lowest is popped next
                pushed = top
                while mask != 0:
                    lane = _cttz(mask)
                    mask &= mask - 1
                    stack_ref[top] = _child(nodes, node, lane)
                    top += 1
                i, j = pushed, top - 1
                while i < j:
                    stack_ref[i], stack_ref[j] = stack_ref[j], stack_ref[i]
                    i += 1
                    j -= 1
                node = _child(nodes, node, lane0)
                continue
        else:
            code = -1 - node
            count = code & _LEAF_COUNT_MASK
            first = code >> LEAF_COUNT_BITS
            if compact:
                for r in range(first, first + count):
                    tests += 1
                    t, u, v = _intersect(robust, prim_ref, tris, vs, r, ox, oy, oz, dx, dy, dz,
                                         kx, ky, kz, sx, sy, sz)
                    if t > tmin and t < tmax:
                        if _alpha_rejects(alpha, tris, prim_ref[r], u, v, counters):
                            continue
                        hit = True
                        break
            else:
                for block in range(first, first + (count + BLOCK_LANES - 1) // BLOCK_LANES):
                    if robust:
                        hits = _block_watertight(blocks, block, ox, oy, oz, kx, ky, kz, sx, sy,
                                                 sz, lt, lu, lv)
                    else:
                        hits = _block_moller_trumbore(blocks, block, ox, oy, oz, dx, dy, dz,
                                                      lt, lu, lv)
                    # the scalar loop's count: the block's triangles up to the first hit
                    done = min(count - (block - first) * BLOCK_LANES, BLOCK_LANES)
                    while hits != 0:
                        lane = _cttz(hits)
                        hits &= hits - 1
                        if lt[lane] > tmin and lt[lane] < tmax:
                            if _alpha_rejects(alpha, tris, block_prims[
                                    (block * BLOCK_ROWS + BLOCK_ID_ROW) * BLOCK_LANES + lane],
                                    lu[lane], lv[lane], counters):
                                continue
                            hit = True
                            done = lane + 1
                            break
                    tests += done
                    if hit:
                        break
            if hit:
                break
        if top == 0:
            break
        top -= 1
        node = stack_ref[top]
    counters[0] += visits
    counters[1] += tests
    return hit


@njit(cache=True, error_model="numpy")
def ray_closest_hit(bvh, ox, oy, oz, dx, dy, dz, tmin, tmax, counters):
    """Closest intersection of one ray with the BVH's triangles in (tmin, tmax).

    Returns ``(t, prim, u, v)`` with ``prim = -1`` on a miss; ``u, v`` are the barycentric
    weights of the triangle's second and third vertex (Embree's convention).  Counts every
    node visited (the root box, then each inner node and leaf entered) in ``counters[0]`` and
    every ray/triangle test in ``counters[1]``.  Kernels tracing many rays should take
    ``view = bvh_view(bvh)`` once and call :func:`ray_closest_hit_view` per ray.
    """
    return _closest_hit(_view(bvh), None, ox, oy, oz, dx, dy, dz, tmin, tmax,
                        _data_pointer(counters))[:4]


@njit(cache=True, error_model="numpy")
def ray_any_hit(bvh, ox, oy, oz, dx, dy, dz, tmin, tmax, counters):
    """True if any triangle intersects the ray in (tmin, tmax) (shadow rays).

    Children are taken in lane order (for static layouts lane 0 holds the largest child):
    the first hit lane is descended into, the others are pushed.
    """
    return _any_hit(_view(bvh), None, ox, oy, oz, dx, dy, dz, tmin, tmax,
                    _data_pointer(counters))


@njit(cache=True)
def bvh_view(bvh):
    """Data pointers and scalars of ``bvh`` for :func:`ray_closest_hit_view` and
    :func:`ray_any_hit_view`: taking it once per tile or chunk, rather than reading the
    FlatBVH per ray, saves the reference counting of a dozen arrays per ray.  Valid while
    ``bvh`` is alive."""
    return _view(bvh)


@njit(cache=True, error_model="numpy")
def ray_closest_hit_view(view, ox, oy, oz, dx, dy, dz, tmin, tmax, counters):
    """:func:`ray_closest_hit` on a :func:`bvh_view`."""
    return _closest_hit(view, None, ox, oy, oz, dx, dy, dz, tmin, tmax, _data_pointer(counters))[:4]


@njit(cache=True, error_model="numpy")
def ray_closest_hit_masked_view(view, alpha, ox, oy, oz, dx, dy, dz, tmin, tmax, counters):
    """:func:`ray_closest_hit_view` honouring the cut-outs of ``alpha`` (an
    :func:`alpha_view`, or None: then exactly the plain kernel).  With a mask, ``counters``
    needs four slots (see the module docstring)."""
    return _closest_hit(view, alpha, ox, oy, oz, dx, dy, dz, tmin, tmax,
                        _data_pointer(counters))[:4]


@njit(cache=True, error_model="numpy")
def ray_closest_hit_slot_masked_view(view, alpha, ox, oy, oz, dx, dy, dz, tmin, tmax, counters):
    """:func:`ray_closest_hit_masked_view` that also returns where the hit triangle lies:
    ``(t, prim, u, v, slot)`` with ``slot = block * BLOCK_LANES + lane`` of its Triangle4
    block, or -1 for a miss or a compact (index-only) leaf.  :func:`hit_vertices_view` reads
    the triangle from there."""
    return _closest_hit(view, alpha, ox, oy, oz, dx, dy, dz, tmin, tmax,
                        _data_pointer(counters))


@njit(cache=True, error_model="numpy")
def hit_vertices_view(view, prim, slot):
    """The three vertices of triangle ``prim`` as float64 ``(ax, ay, az, bx, by, bz, cx, cy,
    cz)``, for the ``slot`` that :func:`ray_closest_hit_slot_masked_view` returned with it.

    With ``slot >= 0`` they come from the hit's Triangle4 block, which the traversal has just
    tested, so they are in cache; the scene's arrays would cost a dependent load of the
    triangle's indices, then one per vertex.  With -1 (compact leaves) they come from those
    arrays.  The blocks hold the mesh's float32 vertices unchanged, so both give the same
    values.
    """
    (_, _, _, _, _, _, _, _, _, tris, vs, _, _, blocks, _, _) = view
    if slot >= 0:
        base = (slot // BLOCK_LANES) * BLOCK_ROWS * BLOCK_LANES + slot % BLOCK_LANES
        return (np.float64(blocks[base]), np.float64(blocks[base + BLOCK_LANES]),
                np.float64(blocks[base + 2 * BLOCK_LANES]),
                np.float64(blocks[base + 3 * BLOCK_LANES]),
                np.float64(blocks[base + 4 * BLOCK_LANES]),
                np.float64(blocks[base + 5 * BLOCK_LANES]),
                np.float64(blocks[base + 6 * BLOCK_LANES]),
                np.float64(blocks[base + 7 * BLOCK_LANES]),
                np.float64(blocks[base + 8 * BLOCK_LANES]))
    a, b, c = 3 * tris[3 * prim], 3 * tris[3 * prim + 1], 3 * tris[3 * prim + 2]
    return (np.float64(vs[a]), np.float64(vs[a + 1]), np.float64(vs[a + 2]),
            np.float64(vs[b]), np.float64(vs[b + 1]), np.float64(vs[b + 2]),
            np.float64(vs[c]), np.float64(vs[c + 1]), np.float64(vs[c + 2]))


@njit(cache=True, error_model="numpy")
def ray_any_hit_view(view, ox, oy, oz, dx, dy, dz, tmin, tmax, counters):
    """:func:`ray_any_hit` on a :func:`bvh_view`."""
    return _any_hit(view, None, ox, oy, oz, dx, dy, dz, tmin, tmax, _data_pointer(counters))


@njit(cache=True, error_model="numpy")
def ray_any_hit_masked_view(view, alpha, ox, oy, oz, dx, dy, dz, tmin, tmax, counters):
    """:func:`ray_any_hit_view` honouring the cut-outs of ``alpha`` (see
    :func:`ray_closest_hit_masked_view`)."""
    return _any_hit(view, alpha, ox, oy, oz, dx, dy, dz, tmin, tmax, _data_pointer(counters))


# --- array wrappers: prange over chunks, each traced by a serial kernel ----------------------

@njit(cache=True, error_model="numpy")
def _closest_chunk(bvh, alpha, origins, directions, tmin, tmax, start, stop, t_out, prim_out,
                   uv_out, ng_out, counters):
    """Closest hits of rays ``start:stop`` (serial), with the unit geometric normal."""
    view = _view(bvh)
    mask = _alpha_view_of(alpha)
    count = _data_pointer(counters)
    vs = bvh.vertices
    tris = bvh.triangles
    blocks = bvh.blocks
    for i in range(start, stop):
        t, prim, u, v, at = _closest_hit(
            view, mask, origins[i, 0], origins[i, 1], origins[i, 2],
            directions[i, 0], directions[i, 1], directions[i, 2], tmin[i], tmax[i], count)
        t_out[i] = t
        prim_out[i] = prim
        uv_out[i, 0] = u
        uv_out[i, 1] = v
        ng_out[i, 0] = ng_out[i, 1] = ng_out[i, 2] = 0.0
        if prim >= 0:
            # unit geometric normal cross(v1 - v0, v2 - v0), from the hit's leaf block (just
            # read, so in cache) or, for compact leaves, the scene's arrays: the same float32
            # vertices either way
            if at >= 0:
                blk, lane = at // BLOCK_LANES, at % BLOCK_LANES
                e1x = blocks[blk, 3, lane] - blocks[blk, 0, lane]
                e1y = blocks[blk, 4, lane] - blocks[blk, 1, lane]
                e1z = blocks[blk, 5, lane] - blocks[blk, 2, lane]
                e2x = blocks[blk, 6, lane] - blocks[blk, 0, lane]
                e2y = blocks[blk, 7, lane] - blocks[blk, 1, lane]
                e2z = blocks[blk, 8, lane] - blocks[blk, 2, lane]
            else:
                a, b, c = tris[prim, 0], tris[prim, 1], tris[prim, 2]
                e1x, e1y, e1z = vs[b, 0] - vs[a, 0], vs[b, 1] - vs[a, 1], vs[b, 2] - vs[a, 2]
                e2x, e2y, e2z = vs[c, 0] - vs[a, 0], vs[c, 1] - vs[a, 1], vs[c, 2] - vs[a, 2]
            nx = np.float64(e1y) * e2z - np.float64(e1z) * e2y
            ny = np.float64(e1z) * e2x - np.float64(e1x) * e2z
            nz = np.float64(e1x) * e2y - np.float64(e1y) * e2x
            length = np.sqrt(nx * nx + ny * ny + nz * nz)
            if length > 0.0:
                ng_out[i, 0] = nx / length
                ng_out[i, 1] = ny / length
                ng_out[i, 2] = nz / length


@njit(cache=True, error_model="numpy")
def _any_chunk(bvh, alpha, origins, directions, tmin, tmax, start, stop, hit_out, counters):
    view = _view(bvh)
    mask = _alpha_view_of(alpha)
    count = _data_pointer(counters)
    for i in range(start, stop):
        hit_out[i] = _any_hit(
            view, mask, origins[i, 0], origins[i, 1], origins[i, 2],
            directions[i, 0], directions[i, 1], directions[i, 2], tmin[i], tmax[i], count)


@njit(cache=True, parallel=True)
def _trace_closest(bvh, alpha, origins, directions, tmin, tmax, t_out, prim_out, uv_out, ng_out,
                   counters):
    # the per-ray loop lives in a separate serial function: inside a parfor body it compiled
    # to markedly slower code (measured at one thread)
    n = origins.shape[0]
    n_chunks = counters.shape[0]
    chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        _closest_chunk(bvh, alpha, origins, directions, tmin, tmax, c * chunk,
                       min(n, (c + 1) * chunk), t_out, prim_out, uv_out, ng_out, counters[c])


@njit(cache=True, parallel=True)
def _trace_any(bvh, alpha, origins, directions, tmin, tmax, hit_out, counters):
    n = origins.shape[0]
    n_chunks = counters.shape[0]
    chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        _any_chunk(bvh, alpha, origins, directions, tmin, tmax, c * chunk,
                   min(n, (c + 1) * chunk), hit_out, counters[c])


def _ray_arrays(bvh, origins, directions, tmin, tmax):
    if not isinstance(bvh, FlatBVH):
        raise TypeError(f"bvh must be a FlatBVH, got {type(bvh).__name__}")
    origins = np.ascontiguousarray(origins, dtype=np.float64)
    directions = np.ascontiguousarray(directions, dtype=np.float64)
    if origins.ndim != 2 or origins.shape[1] != 3 or directions.shape != origins.shape:
        raise ValueError(
            f"origins and directions must both have shape (N, 3), got {origins.shape} and "
            f"{directions.shape}")
    n = len(origins)
    tmin = np.broadcast_to(np.asarray(tmin, np.float64), (n,)).copy()
    tmax = np.broadcast_to(np.asarray(tmax, np.float64), (n,)).copy()
    if not (np.isfinite(origins).all() and np.isfinite(directions).all()):
        raise ValueError("ray origins and directions must be finite")
    return origins, directions, tmin, tmax


def _chunks(n: int) -> int:
    # a fixed chunk count (not the thread count) keeps per-chunk counters thread-independent
    return max(1, min(256, n // 64))


def _check_alpha(bvh: FlatBVH, alpha):
    if alpha is None:
        return 2
    if not isinstance(alpha, AlphaMask):
        raise TypeError(f"alpha must be an AlphaMask (make_alpha_mask) or None, got "
                        f"{type(alpha).__name__}")
    if alpha.triangle_texture.shape != (len(bvh.triangles),) or \
            alpha.uvs.shape != (len(bvh.vertices), 2):
        raise ValueError(f"alpha mask: needs one texture index per triangle "
                         f"({len(bvh.triangles)}) and one uv per vertex ({len(bvh.vertices)})")
    return 4


def _counter_totals(counters: np.ndarray) -> dict:
    totals = {"node_visits": int(counters[:, 0].sum()),
              "triangle_tests": int(counters[:, 1].sum())}
    if counters.shape[1] > 2:
        totals["alpha_tests"] = int(counters[:, COUNTER_ALPHA_TESTS].sum())
        totals["alpha_skipped"] = int(counters[:, COUNTER_ALPHA_SKIPPED].sum())
    return totals


def trace_closest(bvh: FlatBVH, origins, directions, tmin=0.0, tmax=np.inf, alpha=None) -> dict:
    """Closest hits for arrays of rays (N, 3).

    Returns a dict of ``t`` (inf on a miss), ``prim`` (-1 on a miss), ``u``, ``v``, the unit
    geometric normal ``Ng`` (cross(v1 - v0, v2 - v0), zero on a miss), and the totals
    ``node_visits`` and ``triangle_tests``; with an :class:`AlphaMask` ``alpha``, cut-outs
    are honoured and ``alpha_tests`` and ``alpha_skipped`` are counted too.
    """
    origins, directions, tmin, tmax = _ray_arrays(bvh, origins, directions, tmin, tmax)
    slots = _check_alpha(bvh, alpha)
    n = len(origins)
    t = np.empty(n, np.float64)
    prim = np.empty(n, np.int32)
    uv = np.empty((n, 2), np.float64)
    ng = np.empty((n, 3), np.float64)
    counters = np.zeros((_chunks(n), slots), np.int64)
    if n:
        _trace_closest(bvh, alpha, origins, directions, tmin, tmax, t, prim, uv, ng, counters)
    return {"t": t, "prim": prim, "u": uv[:, 0], "v": uv[:, 1], "Ng": ng,
            **_counter_totals(counters)}


def trace_any(bvh: FlatBVH, origins, directions, tmin=0.0, tmax=np.inf, alpha=None) -> dict:
    """Occlusion for arrays of rays: ``hit`` (bool per ray) and the counter totals (with
    ``alpha``, see :func:`trace_closest`)."""
    origins, directions, tmin, tmax = _ray_arrays(bvh, origins, directions, tmin, tmax)
    slots = _check_alpha(bvh, alpha)
    n = len(origins)
    hit = np.zeros(n, np.bool_)
    counters = np.zeros((_chunks(n), slots), np.int64)
    if n:
        _trace_any(bvh, alpha, origins, directions, tmin, tmax, hit, counters)
    return {"hit": hit, **_counter_totals(counters)}
