"""A copy of the traversal module whose closest-hit chunk keeps several rays in flight, the
step body written out once per slot, its state in registers (README, "State in registers").

    python3 gen_registers.py OLD.py a,b,c,d 1 /tmp/exp/copy_u.py   # 4 slots, with the prefetch

``OLD.py`` is the module before the change with absolute imports (README, "Scripts");
``pair_code.txt`` beside this file gives the node prefetch and the hit writer.
"""
import sys
from pathlib import Path

_PAIR = Path(__file__).with_name("pair_code.txt").read_text()
# keep _prefetch_node and _write_hit from pair_code
PRE = _PAIR[:_PAIR.index('@njit(cache=True, inline="always")\ndef _step(')]
WRITE_HIT = _PAIR[_PAIR.index('@njit(cache=True, inline="always")\ndef _write_hit('):
                  _PAIR.index('@njit(cache=True, error_model="numpy")\ndef _closest_chunk(')]

STEP = '''
done_X = False
while True:
    visits_X += 1
    if node_X >= 0:
        mask = _box_hits(nodes, node_X, rows_X, ray_X, _float32_down(tmin_X), far32_X, dist_p_X)
        if mask != 0:
            lane0 = _cttz(mask)
            mask &= mask - 1
            child0 = _child(nodes, node_X, lane0)
            if child0 < 0 and not compact:
                _prefetch_block(blocks, child0)
            if mask == 0:
                node_X = child0
                break
            lane1 = _cttz(mask)
            mask &= mask - 1
            child1 = _child(nodes, node_X, lane1)
            if child1 < 0 and not compact:
                _prefetch_block(blocks, child1)
            d0 = dist_X[lane0]
            d1 = dist_X[lane1]
            if mask == 0:
                if d0 <= d1:
                    stack_ref_X[top_X] = child1
                    stack_t_X[top_X] = d1
                    node_X = child0
                else:
                    stack_ref_X[top_X] = child0
                    stack_t_X[top_X] = d0
                    node_X = child1
                top_X += 1
                break
            base = top_X
            stack_ref_X[top_X] = child0
            stack_t_X[top_X] = d0
            top_X += 1
            te = d1
            child = child1
            while True:
                j = top_X
                while j > base and stack_t_X[j - 1] < te:
                    stack_t_X[j] = stack_t_X[j - 1]
                    stack_ref_X[j] = stack_ref_X[j - 1]
                    j -= 1
                stack_t_X[j] = te
                stack_ref_X[j] = child
                top_X += 1
                if mask == 0:
                    break
                lane = _cttz(mask)
                mask &= mask - 1
                te = dist_X[lane]
                child = _child(nodes, node_X, lane)
            top_X -= 1
            node_X = stack_ref_X[top_X]
            break
    else:
        code = -1 - node_X
        cnt = code & _LEAF_COUNT_MASK
        first = code >> LEAF_COUNT_BITS
        tests_X += cnt
        if compact:
            for r in range(first, first + cnt):
                t, u, v = _intersect(robust, compact, prim_ref, leaf_triangles, tris, vs, r,
                                     ox_X, oy_X, oz_X, dx_X, dy_X, dz_X, kx_X, ky_X, kz_X, sx_X, sy_X, sz_X)
                if t > tmin_X and t <= best_t_X and t < np.inf:
                    prim = prim_ref[r]
                    if t < best_t_X or best_prim_X == _NO_HIT or prim < best_prim_X:
                        if _alpha_rejects(mask_view, tris, prim, u, v, count):
                            continue
                        best_t_X, best_prim_X, best_u_X, best_v_X = t, prim, u, v
                        far32_X = _float32_up(best_t_X)
        else:
            for block in range(first, first + (cnt + BLOCK_LANES - 1) // BLOCK_LANES):
                if robust:
                    hits = _block_watertight(blocks, block, ox_X, oy_X, oz_X, kx_X, ky_X, kz_X, sx_X, sy_X,
                                             sz_X, lt_X, lu_X, lv_X)
                else:
                    hits = _block_moller_trumbore(blocks, block, ox_X, oy_X, oz_X, dx_X, dy_X, dz_X,
                                                  lt_X, lu_X, lv_X)
                while hits != 0:
                    lane = _cttz(hits)
                    hits &= hits - 1
                    t = lt_X[lane]
                    if t > tmin_X and t <= best_t_X and t < np.inf:
                        prim = block_prims[(block * BLOCK_ROWS + BLOCK_ID_ROW) * BLOCK_LANES + lane]
                        if t < best_t_X or best_prim_X == _NO_HIT or prim < best_prim_X:
                            if _alpha_rejects(mask_view, tris, prim, lu_X[lane], lv_X[lane], count):
                                continue
                            best_t_X, best_prim_X, best_u_X, best_v_X = t, prim, lu_X[lane], lv_X[lane]
                            best_at_X = block * BLOCK_LANES + lane
                            far32_X = _float32_up(best_t_X)
    found = False
    while top_X > 0:
        top_X -= 1
        if stack_t_X[top_X] <= far32_X:
            node_X = stack_ref_X[top_X]
            found = True
            break
    if not found:
        done_X = True
    break
'''

START = '''
i_X = -1
while nxt < stop:
    i_X = nxt
    nxt += 1
    ox_X, oy_X, oz_X = origins[i_X, 0], origins[i_X, 1], origins[i_X, 2]
    dx_X, dy_X, dz_X = directions[i_X, 0], directions[i_X, 1], directions[i_X, 2]
    tmin_X = tmin[i_X]
    rows_X, ray_X = _ray_constants(bound_x, bound_y, bound_z, ox_X, oy_X, oz_X, dx_X, dy_X, dz_X)
    if robust:
        kx_X, ky_X, kz_X, sx_X, sy_X, sz_X = _ray_space(dx_X, dy_X, dz_X)
    far32_X = _float32_up(tmax[i_X])
    if (_box_hits(root_node, 0, rows_X, ray_X, _float32_down(tmin_X), far32_X, dist_p_X) & 1) == 0:
        count[0] += 1
        _write_hit(bvh, i_X, np.inf, _NO_HIT, 0.0, 0.0, -1, t_out, prim_out, uv_out, ng_out)
        i_X = -1
        continue
    node_X, top_X, best_t_X, best_prim_X, best_u_X, best_v_X, best_at_X, visits_X, tests_X = root, 0, tmax[i_X], _NO_HIT, 0.0, 0.0, np.int64(-1), 1, 0
    break
'''

FINISH = '''
if done_X:
    count[0] += visits_X
    count[1] += tests_X
    if best_prim_X == _NO_HIT:
        _write_hit(bvh, i_X, np.inf, _NO_HIT, 0.0, 0.0, -1, t_out, prim_out, uv_out, ng_out)
    else:
        _write_hit(bvh, i_X, best_t_X, best_prim_X, best_u_X, best_v_X, best_at_X, t_out, prim_out, uv_out, ng_out)
'''
PREF = '''
elif node_X >= 0:
    _prefetch_node(nodes, node_X)
'''

def ind(text, n):
    return "\n".join((" " * n + l) if l.strip() else l for l in text.strip("\n").split("\n")) + "\n"

def slot(text, s):
    return text.replace("_X", "_" + s)

INIT = '''
ox_X = oy_X = oz_X = dx_X = dy_X = dz_X = tmin_X = 0.0
rows_X, ray_X = _ray_constants(bound_x, bound_y, bound_z, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0)
kx_X, ky_X, kz_X, sx_X, sy_X, sz_X = 0, 1, 2, 0.0, 0.0, 1.0
far32_X = np.float32(0.0)
node_X = root
top_X = 0
best_t_X = 0.0
best_prim_X = _NO_HIT
best_u_X = best_v_X = 0.0
best_at_X = np.int64(-1)
visits_X = tests_X = 0
dist_p_X = _stack_buffer_float32(8)
dist_X = carray(dist_p_X, 8)
stack_ref_X = carray(stack_buffer_int32(STACK_SIZE), STACK_SIZE)
stack_t_X = carray(_stack_buffer_float32(STACK_SIZE), STACK_SIZE)
lt_X = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
lu_X = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
lv_X = carray(stack_buffer_float64(BLOCK_LANES), BLOCK_LANES)
'''

def chunk(slots, prefetch):
    body = '''@njit(cache=True, error_model="numpy")
def _closest_chunk(bvh, alpha, origins, directions, tmin, tmax, start, stop, t_out, prim_out,
                   uv_out, ng_out, counters):
    view = _view(bvh)
    (nodes, root_node, root, bound_x, bound_y, bound_z, leaf_offset, leaf_count, prim_ref,
     leaf_triangles, tris, vs, robust, compact, blocks, block_prims, leaf_block) = view
    mask_view = _alpha_view_of(alpha)
    count = _data_pointer(counters)
    nxt = start
'''
    for s in slots:
        body += ind(slot(INIT, s), 4)
    for s in slots:
        body += ind(slot(START, s), 4)
    body += "    while " + " or ".join(f"i_{s} >= 0" for s in slots) + ":\n"
    for s in slots:
        body += f"        if i_{s} >= 0:\n"
        body += ind(slot(STEP, s), 12)
        body += ind(slot(FINISH, s), 12)
        body += ind(slot(START, s), 16)
        if prefetch:
            body += ind(slot(PREF, s), 12)
    return body

def replace_chunk(src, chunk_source):
    """``src`` (the old module) with its ``_closest_chunk`` replaced by ``chunk_source``."""
    start = src.index('@njit(cache=True, error_model="numpy")\ndef _closest_chunk(')
    end = src.index('@njit(cache=True, error_model="numpy")\ndef _any_chunk(')
    return src[:start] + PRE + WRITE_HIT + chunk_source + "\n\n" + src[end:]


if __name__ == "__main__":
    old, slots, prefetch, out = sys.argv[1], sys.argv[2].split(","), sys.argv[3] == "1", sys.argv[4]
    Path(out).write_text(replace_chunk(Path(old).read_text(), chunk(slots, prefetch)))
