"""The flattened BVH: plain arrays that numba kernels traverse.

The layout follows Embree's own wide nodes (BVH4/BVH8): an inner node stores the boxes of
its children side by side, structure-of-arrays, so that the traversal tests all of a node's
children with one SIMD instruction per plane.  Each inner node is one 64-byte-aligned record
of ``8 x width`` 32-bit words (``nodes``, a numpy record array; the record type carries the
width, so that numba compiles one specialisation of every kernel per branching factor, with
the lane count a compile-time constant)::

    nodes["bounds"][node, k, lane]  k = lo_x, lo_y, lo_z, hi_x, hi_y, hi_z   (float32)
    nodes["refs"][node, lane]       the child reference: >= 0 an inner node, < 0 the leaf
                                    number -1 - ref (int32)
    nodes["code"][node, lane]       the reference the kernels follow: an inner node as in refs, a
                                    leaf as -1 - (start << 6 | count) (start: its first block,
                                    or for compact leaves its first prim_ref entry)

The kernels read the references through ``node_refs``, an int32 view of the whole record
array (``node_refs[node, REF_ROW, lane]``).  ``child_bounds`` (inner nodes, 6, width) and
``child_ref`` (inner nodes, width) are views of the ``bounds`` and ``refs`` fields.
``width`` is the configuration's branching factor; a node with fewer children pads its
remaining lanes with a box at +infinity, which no ray enters (reference 0, never followed).
Inner nodes are numbered in depth-first preorder (``build._flatten``): node 0 is the root, a
node's first inner child is the next record, and leaves are numbered in the order their
parents are written.

Leaf ``i`` holds the ``leaf_count[i]`` triangle references ``prim_ref[leaf_offset[i]:...]``;
with spatial splits (quality 3) a triangle can be referenced from several leaves.
Precomputed leaves (``compact=False``) hold their triangles' vertices in Triangle4 blocks
(``blocks``, :func:`pack_blocks`), the only copy the kernels read; index-only leaves
(``compact=True``) have no blocks, and their vertices are gathered through ``triangles`` and
``vertices`` at hit time.  ``root`` is the reference of the root (0, or -1 when the whole
tree is one leaf), ``root_bounds`` its box, ``root_node`` a one-record node holding that box
in lane 0 (so the root box is tested by the same code as any other box) and ``coord_bound``
the largest coordinate magnitude per axis, which bounds the rounding error of the float32
box test.

:func:`~bvhtune.bvh.build.build_bvh` writes the records, leaf codes and leaf arrays in its one
walk over Embree's tree, then the blocks (:func:`fill_blocks`), so all of it counts as build time
(flattening).  :class:`FlatBVH` also packs the same fields from plain builder arrays
(:func:`pack_nodes`, :func:`pack_blocks`, :func:`leaf_codes`): another builder's tree, or a test's.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from . import cache_lock  # noqa: F401  (numba's cache writes serialised across processes)

__all__ = ["FlatBVH", "bvh_stats", "bvh_nbytes", "leaf_of", "leaf_codes", "node_dtype", "pack_nodes",
           "pack_blocks", "fill_blocks", "block_starts", "aligned_empty", "root_record",
           "coordinate_bound", "check_leaf_encoding",
           "NODE_ROWS", "REF_ROW", "CODE_ROW", "LEAF_COUNT_BITS"]

#: 32-bit words per lane of a node record: 6 bound planes, the child reference, padding
NODE_ROWS = 8
#: row of a node record holding the child references
REF_ROW = 6
#: row of a node record holding the references the kernels follow (``leaf_code``): an inner
#: child as in REF_ROW, a leaf as ``-1 - (start << LEAF_COUNT_BITS | count)``, with start its
#: first Triangle4 block (or, compact, its first prim_ref entry), so that the kernels read
#: neither leaf_count nor leaf_block/leaf_offset (a dependent load per leaf)
CODE_ROW = 7
LEAF_COUNT_BITS = 6
#: triangles per leaf block (Embree's Triangle4), and the rows of a block: v0, v1, v2
#: (x, y, z each, float32), the triangle ids (int32), two rows of padding (192 bytes)
BLOCK_LANES = 4
BLOCK_ROWS = 12
BLOCK_ID_ROW = 9
_ALIGN = 64


class _FlatBVHFields(NamedTuple):
    child_bounds: np.ndarray    # float32 (inner nodes, 6, width), a view of nodes["bounds"]
    child_ref: np.ndarray       # int32 (inner nodes, width), a view of nodes["refs"]
    leaf_offset: np.ndarray     # int32 (leaves,) first entry of prim_ref
    leaf_count: np.ndarray      # int32 (leaves,) number of references
    prim_ref: np.ndarray        # int32 (P,) triangle ids in leaf order
    root_bounds: np.ndarray     # float32 (6,)
    vertices: np.ndarray        # float32 (V, 3) the scene's vertices
    triangles: np.ndarray       # int32 (T, 3) the scene's triangles
    width: int                  # lanes per inner node (the branching factor)
    root: int                   # 0 (inner node 0) or -1 (leaf 0)
    robust: int                 # 1: watertight triangle test
    compact: int                # 1: index-only leaves
    nodes: np.ndarray           # node_dtype(width) (inner nodes,), 64-byte aligned records
    node_refs: np.ndarray       # int32 (inner nodes, NODE_ROWS, width) view of nodes
    root_node: np.ndarray       # node_dtype(width) (1,): the root box in lane 0
    coord_bound: np.ndarray     # float64 (3,) max |coordinate| per axis over all boxes
    blocks: np.ndarray          # float32 (B, BLOCK_ROWS, 4) Triangle4 blocks, (0, ...) if compact
    block_prims: np.ndarray     # int32 view of blocks (row BLOCK_ID_ROW: the triangle ids)
    leaf_block: np.ndarray      # int32 (leaves,) first block of each leaf (empty if compact)


def aligned_empty(shape, dtype, align=_ALIGN):
    """Uninitialised array whose data pointer is aligned to ``align`` bytes."""
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape)) * dtype.itemsize
    raw = np.empty(nbytes + align, np.uint8)
    start = (-raw.ctypes.data) % align
    return raw[start:start + nbytes].view(dtype).reshape(shape)


def node_dtype(width: int) -> np.dtype:
    """The record of one inner node (see the module docstring): NODE_ROWS x width words."""
    width = int(width)
    return np.dtype([("bounds", np.float32, (6, width)), ("refs", np.int32, (width,)),
                     ("code", np.int32, (width,))])


def pack_nodes(child_bounds: np.ndarray, child_ref: np.ndarray) -> np.ndarray:
    """One 64-byte-aligned record per inner node: bounds in rows 0..5, refs in row 6.

    Padding lanes keep their +inf boxes and get reference 0 (never followed: no ray enters
    a box at +inf).  The kernels' references (row CODE_ROW) are written by
    ``_encode_leaves``, which needs the leaves' blocks: until then they are unset.
    """
    n, _, width = child_bounds.shape
    nodes = aligned_empty((n,), node_dtype(width))
    nodes["bounds"] = child_bounds
    nodes["refs"] = np.where(np.isfinite(child_bounds[:, 0]), child_ref, 0)
    return nodes


def check_leaf_encoding(largest_count: int, largest_start: int) -> None:
    """Raise ValueError unless leaves of up to ``largest_count`` triangles starting at up to
    ``largest_start`` fit the leaf code's two fields."""
    if largest_count >= 1 << LEAF_COUNT_BITS or largest_start >= 1 << (31 - LEAF_COUNT_BITS):
        raise ValueError(f"leaves too large or too many to encode: at most "
                         f"{(1 << LEAF_COUNT_BITS) - 1} triangles and "
                         f"{1 << (31 - LEAF_COUNT_BITS)} blocks")


def leaf_codes(leaf_start, leaf_count) -> np.ndarray:
    """The kernels' reference of every leaf: ``-1 - (start << LEAF_COUNT_BITS | count)``."""
    start = np.asarray(leaf_start, np.int64)
    count = np.asarray(leaf_count, np.int64)
    if len(count):
        check_leaf_encoding(int(count.max()), int(start.max()))
    return (-1 - ((start << LEAF_COUNT_BITS) | count)).astype(np.int32)


def _encode_leaves(nodes, codes):
    """Write the leaves' kernel references into the CODE_ROW of every record."""
    width = nodes.dtype["refs"].shape[0]
    _fill_codes(nodes.view(np.int32).reshape(len(nodes), NODE_ROWS, width), codes)


@njit(cache=True)
def _fill_codes(words, codes):
    for node in range(words.shape[0]):
        for lane in range(words.shape[2]):
            ref = words[node, REF_ROW, lane]
            words[node, CODE_ROW, lane] = codes[-1 - ref] if ref < 0 else ref


@njit(cache=True, parallel=True)
def _gather_references(prim_ref, vertices, triangles, out):
    """The three vertices of every leaf reference, in leaf order (pack_blocks' first pass)."""
    for r in prange(prim_ref.shape[0]):
        t = prim_ref[r]
        for c in range(3):
            v = triangles[t, c]
            for k in range(3):
                out[r, 3 * c + k] = vertices[v, k]


@njit(cache=True)
def _fill_blocks(leaf_offset, leaf_count, leaf_block, prim_ref, gathered, blocks, ids):
    """Write every block whole (lanes past a leaf's end: zero triangles, id -1) in one pass."""
    for leaf in range(leaf_count.shape[0]):
        b = leaf_block[leaf]
        first = leaf_offset[leaf]
        count = leaf_count[leaf]
        for k in range(0, count, BLOCK_LANES):
            for lane in range(BLOCK_LANES):
                if k + lane < count:
                    r = first + k + lane
                    for row in range(9):
                        blocks[b, row, lane] = gathered[r, row]
                    ids[b, BLOCK_ID_ROW, lane] = prim_ref[r]
                else:
                    for row in range(9):
                        blocks[b, row, lane] = 0.0
                    ids[b, BLOCK_ID_ROW, lane] = -1
                for row in range(BLOCK_ID_ROW + 1, BLOCK_ROWS):
                    ids[b, row, lane] = 0
            b += 1


def block_starts(leaf_count) -> tuple[np.ndarray, int]:
    """Each leaf's first Triangle4 block (leaves in order, ``ceil(count / 4)`` blocks each)
    and the number of blocks."""
    per_leaf = (np.asarray(leaf_count, np.int64) + BLOCK_LANES - 1) // BLOCK_LANES
    starts = np.zeros(len(per_leaf), np.int32)
    np.cumsum(per_leaf[:-1], out=starts[1:])
    return starts, int(per_leaf.sum())


def fill_blocks(leaf_offset, leaf_count, leaf_block, prim_ref, vertices, triangles,
                n_blocks: int) -> np.ndarray:
    """The Triangle4 blocks of leaves whose first blocks (``leaf_block``) are known."""
    blocks = aligned_empty((n_blocks, BLOCK_ROWS, BLOCK_LANES), np.float32)
    # two passes (gather the references' vertices, then copy them into the blocks) measured
    # 1.5-2.5x faster than gathering straight into the blocks; the gathered copy is dropped
    gathered = np.empty((len(prim_ref), 9), np.float32)
    _gather_references(prim_ref, vertices, triangles, gathered)
    _fill_blocks(leaf_offset, leaf_count, leaf_block, prim_ref, gathered, blocks,
                 blocks.view(np.int32))
    return blocks


def pack_blocks(leaf_offset, leaf_count, prim_ref, vertices, triangles, compact: bool):
    """Leaves as SoA blocks of four triangles (Embree's Triangle4), 64-byte aligned.

    ``blocks[b, row, lane]``: rows 0..8 the vertices v0, v1, v2 (float32, exactly the mesh's),
    row BLOCK_ID_ROW the triangle id (int32 bits).  Leaf ``i`` occupies blocks
    ``leaf_block[i] ..`` (``ceil(leaf_count[i] / 4)`` of them); unused lanes are zero
    triangles, which no ray hits.  ``compact`` leaves keep only the references: no blocks.
    """
    if compact:
        return (aligned_empty((0, BLOCK_ROWS, BLOCK_LANES), np.float32),
                np.zeros(0, np.int32))
    leaf_block, n_blocks = block_starts(leaf_count)
    return (fill_blocks(leaf_offset, leaf_count, leaf_block, prim_ref, vertices, triangles,
                        n_blocks), leaf_block)


def root_record(root_bounds, root: int, width: int, first_leaf_code: int) -> np.ndarray:
    """The one-record node holding the root's box in lane 0 (the other lanes at +inf): its
    reference is ``root``, and so is its code, or ``first_leaf_code`` when the whole tree is
    one leaf (``root`` -1)."""
    node = pack_nodes(np.where(np.arange(width) == 0, root_bounds[None, :, None],
                               np.float32(np.inf)).reshape(1, 6, width),
                      np.full((1, width), root, np.int32))
    words = node.view(np.int32).reshape(1, NODE_ROWS, width)
    words[0, CODE_ROW] = words[0, REF_ROW]
    if root < 0:
        words[0, CODE_ROW, 0] = first_leaf_code
    return node


def coordinate_bound(root_bounds) -> np.ndarray:
    """The largest coordinate magnitude per axis over the root's box (float64 (3,))."""
    lo, hi = root_bounds[:3].astype(np.float64), root_bounds[3:].astype(np.float64)
    return np.maximum(np.abs(lo), np.abs(hi))


class FlatBVH(_FlatBVHFields):
    """The flattened BVH (see the module docstring).

    Constructed from the builder's arrays (the first 12 fields); the node records and the
    derived fields are computed here unless given (``build_bvh`` and numba, when it boxes
    one, pass all fields).
    """

    __slots__ = ()

    def __new__(cls, child_bounds, child_ref, leaf_offset, leaf_count, prim_ref, root_bounds,
                vertices, triangles, width, root, robust, compact, nodes=None, node_refs=None,
                root_node=None, coord_bound=None, blocks=None, block_prims=None, leaf_block=None):
        width = int(width)
        if nodes is None:
            child_bounds = np.asarray(child_bounds, np.float32).reshape(-1, 6, width)
            child_ref = np.asarray(child_ref, np.int32).reshape(-1, width)
            nodes = pack_nodes(child_bounds, child_ref)
            node_refs = nodes.view(np.int32).reshape(-1, NODE_ROWS, width)
            child_bounds = nodes["bounds"]
            child_ref = nodes["refs"]
            root_bounds = np.asarray(root_bounds, np.float32)
            coord_bound = coordinate_bound(root_bounds)
            blocks, leaf_block = pack_blocks(leaf_offset, leaf_count, prim_ref, vertices,
                                             triangles, bool(compact))
            block_prims = blocks.view(np.int32)
            codes = leaf_codes(leaf_offset if compact else leaf_block, leaf_count)
            _encode_leaves(nodes, codes)
            root_node = root_record(root_bounds, root, width, codes[0] if len(codes) else 0)
        return super().__new__(cls, child_bounds, child_ref, leaf_offset, leaf_count, prim_ref,
                               root_bounds, vertices, triangles, width, root,
                               robust, compact, nodes, node_refs, root_node, coord_bound, blocks,
                               block_prims, leaf_block)


def leaf_of(ref: int) -> int:
    """Leaf number of a negative child reference."""
    return -1 - ref


def bvh_nbytes(bvh: FlatBVH) -> int:
    """Bytes of the acceleration structure itself (the scene's vertex and index arrays excluded)."""
    return int(sum(a.nbytes for a in (bvh.nodes, bvh.leaf_offset, bvh.leaf_count, bvh.prim_ref,
                                      bvh.blocks, bvh.leaf_block)))


def _area(boxes: np.ndarray) -> np.ndarray:
    ext = np.maximum(boxes[..., 3:] - boxes[..., :3], 0.0)
    return 2.0 * (ext[..., 0] * ext[..., 1] + ext[..., 1] * ext[..., 2] + ext[..., 2] * ext[..., 0])


def bvh_stats(bvh: FlatBVH) -> dict:
    """Structural facts: node, leaf and reference counts, depth, leaf sizes, SAH cost."""
    n_inner = len(bvh.child_ref)
    lanes = np.isfinite(bvh.child_bounds[:, 0, :])        # real children (padding is +inf)
    boxes = np.moveaxis(bvh.child_bounds, 1, 2).astype(np.float64)  # (inner, width, 6)
    depth = 1
    if n_inner:
        # inner nodes in index order: a child always comes after its parent (preorder)
        inner_depth = np.zeros(n_inner, np.int64)
        leaf_depth = np.zeros(len(bvh.leaf_count), np.int64)
        for node in range(n_inner):
            refs = bvh.child_ref[node][lanes[node]]
            inner_depth[refs[refs >= 0]] = inner_depth[node] + 1
            leaf_depth[-1 - refs[refs < 0]] = inner_depth[node] + 1
        depth = int(max(inner_depth.max(), leaf_depth.max())) + 1
    areas = np.where(lanes, _area(np.where(lanes[..., None], boxes, 0.0)), 0.0)
    root_area = float(_area(bvh.root_bounds.astype(np.float64))) or 1.0
    refs = bvh.child_ref
    leaf_cost = np.where(lanes & (refs < 0), bvh.leaf_count[np.where(refs < 0, -1 - refs, 0)], 0)
    inner_cost = (lanes & (refs >= 0)).astype(np.float64)
    sah = 1.0 + float((areas * (inner_cost + leaf_cost)).sum()) / root_area if n_inner else float(bvh.leaf_count[0])
    sizes = bvh.leaf_count
    return {
        "nodes": int(n_inner + len(sizes)),
        "inner_nodes": int(n_inner),
        "leaves": int(len(sizes)),
        "references": int(len(bvh.prim_ref)),
        "depth": depth,
        "width": int(bvh.width),
        "max_children": int(lanes.sum(axis=1).max()) if n_inner else 0,
        "leaf_size_histogram": {int(k): int(v) for k, v in zip(*np.unique(sizes, return_counts=True))},
        "sah_cost": sah,
        "bytes": bvh_nbytes(bvh),
    }
