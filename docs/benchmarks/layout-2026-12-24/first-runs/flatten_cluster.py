import numpy as np
from numba import njit
from bvhtune.bvh.pointers import as_int32_ptr, as_int64_ptr, as_float32_ptr
from bvhtune.bvh.build import _TAG_LEAF, _BOUNDS_FLOAT, _CHILD_WORD, _write_leaf

@njit
def flatten_cluster(root, child_bounds, child_ref, leaf_offset, leaf_count, prim_ref, a, b):
    """DFS, but a node's inner children get consecutive numbers when the node is processed."""
    head = as_int32_ptr(root)
    if head[0] == _TAG_LEAF:
        _write_leaf(root, 0, 0, leaf_offset, leaf_count, prim_ref)
        return
    n_inner = child_ref.shape[0]
    work_ptr = np.empty(n_inner, np.int64)
    work_id = np.empty(n_inner, np.int64)
    top = 1
    work_ptr[0] = root
    work_id[0] = 0
    next_inner = 1
    next_leaf = 0
    next_ref = 0
    while top > 0:
        top -= 1
        ptr = work_ptr[top]
        node = work_id[top]
        head = as_int32_ptr(ptr)
        words = as_int64_ptr(ptr)
        fl = as_float32_ptr(ptr)
        n = head[1]
        ids = np.empty(8, np.int64)
        for lane in range(n):
            bb = _BOUNDS_FLOAT + 6 * lane
            for k in range(6):
                child_bounds[node, k, lane] = fl[bb + k]
            child = words[_CHILD_WORD + lane]
            if as_int32_ptr(child)[0] == _TAG_LEAF:
                child_ref[node, lane] = -1 - next_leaf
                next_ref = _write_leaf(child, next_leaf, next_ref, leaf_offset, leaf_count, prim_ref)
                next_leaf += 1
                ids[lane] = -1
            else:
                child_ref[node, lane] = next_inner
                ids[lane] = next_inner
                next_inner += 1
        for step in range(n):
            lane = n - 1 - step
            if ids[lane] >= 0:
                work_ptr[top] = words[_CHILD_WORD + lane]
                work_id[top] = ids[lane]
                top += 1
