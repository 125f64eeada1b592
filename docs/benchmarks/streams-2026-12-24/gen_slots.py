"""A copy of the traversal module whose closest-hit chunk keeps K rays in flight, their state in
small slot arrays, one step body (gen_registers.py's) in a loop over the slots (README, "State
in slot arrays").

    python3 gen_slots.py OLD.py 8 /tmp/exp/copy_k8.py

``OLD.py`` as for gen_registers.py, which this script imports (run it from this folder).
"""
import sys
from pathlib import Path

from gen_registers import FINISH, STEP, ind, replace_chunk

OLD, K, OUT = sys.argv[1], int(sys.argv[2]), sys.argv[3]
step = (STEP.replace("stack_ref_X[", "sref[sb + ").replace("stack_t_X[", "stt[sb + ")
        .replace("dist_p_X", "dist_p").replace("dist_X", "dist").replace("lt_X", "lt")
        .replace("lu_X", "lu").replace("lv_X", "lv").replace("_X", ""))

START = '''
s_ray[s] = -1
while nxt < stop:
    i = nxt
    nxt += 1
    ox, oy, oz = origins[i, 0], origins[i, 1], origins[i, 2]
    dx, dy, dz = directions[i, 0], directions[i, 1], directions[i, 2]
    rows, ray = _ray_constants(bound_x, bound_y, bound_z, ox, oy, oz, dx, dy, dz)
    far32 = _float32_up(tmax[i])
    if (_box_hits(root_node, 0, rows, ray, _float32_down(tmin[i]), far32, dist_p) & 1) == 0:
        count[0] += 1
        _write_hit(bvh, i, np.inf, _NO_HIT, 0.0, 0.0, -1, t_out, prim_out, uv_out, ng_out)
        continue
    s_ray[s] = i
    for k in range(6):
        s_rows[6 * s + k] = rows[k]
    for k in range(9):
        s_c[9 * s + k] = ray[k]
    s_far[s] = far32
    s_node[s] = root
    s_top[s] = 0
    s_bt[s] = tmax[i]
    s_bp[s] = _NO_HIT
    s_bu[s] = 0.0
    s_bv[s] = 0.0
    s_ba[s] = -1
    s_vis[s] = 1
    s_tst[s] = 0
    live += 1
    break
'''
body = f'''@njit(cache=True, error_model="numpy")
def _closest_chunk(bvh, alpha, origins, directions, tmin, tmax, start, stop, t_out, prim_out,
                   uv_out, ng_out, counters):
    view = _view(bvh)
    (nodes, root_node, root, bound_x, bound_y, bound_z, leaf_offset, leaf_count, prim_ref,
     leaf_triangles, tris, vs, robust, compact, blocks, block_prims, leaf_block) = view
    mask_view = _alpha_view_of(alpha)
    count = _data_pointer(counters)
    K = {K}
    dist_p = _stack_buffer_float32(8)
    dist = carray(dist_p, 8)
    lt = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
    lu = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
    lv = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
    sref = carray(stack_buffer_int32({K * 456}), {K * 456})
    stt = carray(_stack_buffer_float32({K * 456}), {K * 456})
    s_ray = carray(stack_buffer_int64({K}), {K})
    s_rows = carray(stack_buffer_int64({6*K}), {6*K})
    s_c = carray(_stack_buffer_float32({9*K}), {9*K})
    s_far = carray(_stack_buffer_float32({K}), {K})
    s_node = carray(stack_buffer_int32({K}), {K})
    s_top = carray(stack_buffer_int64({K}), {K})
    s_bt = carray(stack_buffer_float64({K}), {K})
    s_bp = carray(stack_buffer_int64({K}), {K})
    s_bu = carray(stack_buffer_float64({K}), {K})
    s_bv = carray(stack_buffer_float64({K}), {K})
    s_ba = carray(stack_buffer_int64({K}), {K})
    s_vis = carray(stack_buffer_int64({K}), {K})
    s_tst = carray(stack_buffer_int64({K}), {K})
    kx, ky, kz, sx, sy, sz = 0, 1, 2, 0.0, 0.0, 1.0
    nxt = start
    live = 0
    for s in range(K):
{ind(START, 8)}
    while live > 0:
        for s in range(K):
            i = s_ray[s]
            if i < 0:
                continue
            sb = s * STACK_SIZE
            ox, oy, oz = origins[i, 0], origins[i, 1], origins[i, 2]
            dx, dy, dz = directions[i, 0], directions[i, 1], directions[i, 2]
            tmin_ = tmin[i]
            if robust:
                kx, ky, kz, sx, sy, sz = _ray_space(dx, dy, dz)
            r6 = 6 * s
            rows = (s_rows[r6], s_rows[r6 + 1], s_rows[r6 + 2], s_rows[r6 + 3], s_rows[r6 + 4], s_rows[r6 + 5])
            c9 = 9 * s
            ray = (s_c[c9], s_c[c9 + 1], s_c[c9 + 2], s_c[c9 + 3], s_c[c9 + 4], s_c[c9 + 5], s_c[c9 + 6], s_c[c9 + 7], s_c[c9 + 8])
            node, top, best_t, best_prim = s_node[s], s_top[s], s_bt[s], s_bp[s]
            best_u, best_v, best_at, far32 = s_bu[s], s_bv[s], s_ba[s], s_far[s]
            visits, tests = s_vis[s], s_tst[s]
{ind(step.replace("tmin)", "tmin_)").replace("t > tmin ", "t > tmin_ "), 12)}
{ind(FINISH.replace("_X", ""), 12)}                live -= 1
{ind(START, 16)}
            else:
                if node >= 0:
                    _prefetch_node(nodes, node)
                s_node[s], s_top[s], s_bt[s], s_bp[s] = node, top, best_t, best_prim
                s_bu[s], s_bv[s], s_ba[s], s_far[s] = best_u, best_v, best_at, far32
                s_vis[s], s_tst[s] = visits, tests
'''
new = replace_chunk(Path(OLD).read_text(), body)
new = new.replace("from bvhtune.bvh.pointers import stack_buffer_float64, stack_buffer_int32",
                  "from bvhtune.bvh.pointers import stack_buffer_float64, stack_buffer_int32, _make_stack_buffer\nstack_buffer_int64 = _make_stack_buffer(types.int64)")
Path(OUT).write_text(new)
