"""Oracles for the traversal kernels (as stumpy tests against tests/naive.py).

Written independently of bvhtune.bvh.traverse: brute force, vectorised over triangles with
numpy, float64; and ``closest_hit_steps``, a pure-Python walk of a FlatBVH in the order the
kernels document, which gives each ray's node visits and triangle tests (the deterministic
cost measure) as well as its hit.
"""

from __future__ import annotations

import numpy as np


def _moller_trumbore_all(tri, o, d):
    """t, u, v of one ray against every triangle (t = inf where missed)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    e1 = b - a
    e2 = c - a
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = o - a
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        v = (q @ d) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        ok = (det != 0) & (u >= 0) & (u <= 1) & (v >= 0) & (u + v <= 1)
    return np.where(ok, t, np.inf), u, v


def _watertight_all(tri, o, d):
    """Woop, Benthin, Wald 2013, for one ray against every triangle."""
    kz = int(np.argmax(np.abs(d)))
    kx = (kz + 1) % 3
    ky = (kx + 1) % 3
    if d[kz] < 0:
        kx, ky = ky, kx
    sx, sy, sz = d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]
    rel = tri - o
    A, B, C = rel[:, 0], rel[:, 1], rel[:, 2]
    ax, ay = A[:, kx] - sx * A[:, kz], A[:, ky] - sy * A[:, kz]
    bx, by = B[:, kx] - sx * B[:, kz], B[:, ky] - sy * B[:, kz]
    cx, cy = C[:, kx] - sx * C[:, kz], C[:, ky] - sy * C[:, kz]
    U = cx * by - cy * bx
    V = ax * cy - ay * cx
    W = bx * ay - by * ax
    mixed = ((U < 0) | (V < 0) | (W < 0)) & ((U > 0) | (V > 0) | (W > 0))
    det = U + V + W
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (U * A[:, kz] + V * B[:, kz] + W * C[:, kz]) * sz / det
        u, v = V / det, W / det
    return np.where(~mixed & (det != 0), t, np.inf), u, v


def brute_force_closest(vertices, triangles, origins, directions, robust=False, tmin=0.0):
    """(t, prim) of the closest hit with t > tmin for each ray; ties go to the smaller id."""
    tri = vertices[triangles].astype(np.float64)
    n = len(origins)
    t_out = np.full(n, np.inf)
    prim_out = np.full(n, -1, np.int64)
    test = _watertight_all if robust else _moller_trumbore_all
    for i in range(n):
        t, _, _ = test(tri, origins[i].astype(np.float64), directions[i].astype(np.float64))
        t = np.where(t > tmin, t, np.inf)
        j = int(np.argmin(t))  # argmin returns the first (smallest id) of equal minima
        if np.isfinite(t[j]):
            t_out[i] = t[j]
            prim_out[i] = j
    return t_out, prim_out


# --- the kernels' traversal order and counters, step by step ---------------------------------

_BOX_ERROR = 4.0 * 2.0**-24  # the kernels' documented bound (bvhtune.bvh.traverse._BOX_ERROR)
_FLT_MAX = float(np.finfo(np.float32).max)


def _round_f32(x: "Fraction") -> float:
    """The float32 nearest to the exact rational ``x`` (ties to even): one rounding, as an FMA."""
    from fractions import Fraction

    guess = float(np.float32(float(x)))
    if not np.isfinite(guess):
        return guess
    best = None
    for c in (np.nextafter(np.float32(guess), np.float32(-np.inf)), np.float32(guess),
              np.nextafter(np.float32(guess), np.float32(np.inf))):
        c = float(c)
        if not np.isfinite(c):
            continue
        key = (abs(Fraction(c) - x), int(np.float32(c).view(np.int32)) & 1)
        if best is None or key < best[0]:
            best = (key, c)
    return best[1]


def _fma_f32(a: float, b: float, c: float) -> float:
    """float32 fused multiply-add, exactly rounded (inf and NaN as IEEE arithmetic gives)."""
    from fractions import Fraction

    if not (np.isfinite(a) and np.isfinite(b) and np.isfinite(c)):
        with np.errstate(invalid="ignore", over="ignore"):
            return float(np.float32(np.float64(a) * np.float64(b) + np.float64(c)))
    return _round_f32(Fraction(a) * Fraction(b) + Fraction(c))


def _f32_up(x: float) -> float:
    """The kernels' _float32_up, in float32 arithmetic."""
    y = np.float32(x)
    if y < x:
        y = np.float32(y + (np.float32(abs(y)) * np.float32(2.0**-22) + np.float32(1e-45)))
    return float(min(y, np.float32(_FLT_MAX)))


def _mt_block_lane(a, b, c, o, d):
    """The kernels' Triangle4 Möller–Trumbore on one lane, in the same float64 order.

    Written out scalar rather than calling ``_moller_trumbore_all``: the step oracle needs
    the kernel's t to the last bit (it decides the culling, so the counters), and numpy's
    ``einsum`` and ``@`` may sum the three products in another order or fuse them.  Nor does
    it call the kernel's ``_block_moller_trumbore``, which it has the shape of: an oracle
    running the code under test would agree with any mistake in it."""
    ox, oy, oz = o
    dx, dy, dz = d
    ax, ay, az = a
    e1x, e1y, e1z = b[0] - ax, b[1] - ay, b[2] - az
    e2x, e2y, e2z = c[0] - ax, c[1] - ay, c[2] - az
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
    t = (e2x * qx + e2y * qy + e2z * qz) * inv
    ok = det != 0.0 and 0.0 <= u <= 1.0 and w >= 0.0 and u + w <= 1.0
    return t if ok else None


def closest_hit_steps(bvh, origin, direction):
    """(t, prim, node visits, triangle tests) of one ray (tmin 0, tmax inf, plain mode,
    precomputed leaves), walking ``bvh``'s arrays in the order bvhtune.bvh.traverse documents:
    the conservative float32 box test (its constants from the documented error bound, each
    plane an exactly rounded float32 FMA); one child hit, descend; two, push the far one
    (the lower lane is near on a tie); more, push every hit child in lane order, each new
    entry sorted in above the farther ones (so the nearest, and of equal ones the later
    lane, is taken first); pop the nearest entry not beyond the closest hit so far (rounded
    up to float32); ties between triangles go to the smaller id.  Pure Python: for a few
    hundred rays."""
    o = [float(x) for x in origin]
    d = [float(x) for x in direction]
    inv = [1.0 / (x if abs(x) >= 1e-30 else (1e-30 if x >= 0.0 else -1e-30)) for x in d]
    err = [_BOX_ERROR * abs(inv[k]) * (float(bvh.coord_bound[k]) + abs(o[k])) for k in range(3)]
    inv32 = [float(np.float32(x)) for x in inv]
    near_c = [float(np.float32(-(o[k] * inv[k] + err[k]))) for k in range(3)]
    far_c = [float(np.float32(-(o[k] * inv[k] - err[k]))) for k in range(3)]
    near_row = [k if inv[k] >= 0.0 else k + 3 for k in range(3)]
    far_row = [(r + 3) % 6 for r in near_row]

    def boxes(bounds, tfar):
        """(hit lanes, entry distances) of a node's (6, W) float32 bounds."""
        lanes, dist = [], []
        for lane in range(bounds.shape[1]):
            t_near = [_fma_f32(float(bounds[near_row[k], lane]), inv32[k], near_c[k])
                      for k in range(3)]
            t_far = [_fma_f32(float(bounds[far_row[k], lane]), inv32[k], far_c[k])
                     for k in range(3)]
            entry, leave = 0.0, tfar
            for t in t_near:
                entry = t if t > entry else entry
            for t in t_far:
                leave = t if t < leave else leave
            dist.append(entry)
            if entry <= leave:
                lanes.append(lane)
        return lanes, dist

    far32 = _f32_up(np.inf)
    root_lanes, _ = boxes(bvh.root_bounds.reshape(6, 1), far32)
    if not root_lanes:
        return np.inf, -1, 1, 0
    visits, tests = 1, 0
    best_t, best_prim = np.inf, -1
    stack = []  # (reference, entry distance); the top is the end
    node = int(bvh.root)
    while True:
        visits += 1
        if node >= 0:
            lanes, dist = boxes(bvh.child_bounds[node], far32)
            refs = [int(bvh.child_ref[node, lane]) for lane in lanes]
            if len(lanes) == 1:
                node = refs[0]
                continue
            if len(lanes) == 2:
                (r0, r1), (d0, d1) = refs, (dist[lanes[0]], dist[lanes[1]])
                stack.append((r1, d1) if d0 <= d1 else (r0, d0))
                node = r0 if d0 <= d1 else r1
                continue
            if len(lanes) > 2:
                base = len(stack)
                for ref, lane in zip(refs, lanes):
                    j = len(stack)
                    while j > base and stack[j - 1][1] < dist[lane]:
                        j -= 1
                    stack.insert(j, (ref, dist[lane]))
                node = stack.pop()[0]
                continue
        else:
            leaf = -1 - node
            start, count = int(bvh.leaf_offset[leaf]), int(bvh.leaf_count[leaf])
            tests += count
            for prim in bvh.prim_ref[start:start + count]:
                a, b, c = (bvh.vertices[i].astype(np.float64) for i in bvh.triangles[prim])
                t = _mt_block_lane(a, b, c, o, d)
                if t is not None and 0.0 < t <= best_t and t < np.inf and \
                        (t < best_t or best_prim == -1 or prim < best_prim):
                    best_t, best_prim = t, int(prim)
                    far32 = _f32_up(best_t)
        while stack and stack[-1][1] > far32:
            stack.pop()
        if not stack:
            break
        node = stack.pop()[0]
    return best_t, best_prim, visits, tests
