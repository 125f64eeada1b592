"""Issue 12, 2026-12-21: does the order in which the widths' kernels are compiled or loaded
bias their comparison?  One process: the first call of each width in the given order (which
compiles or loads that width's specialisation), then 11 rounds interleaving the three trees
(bunny x1, leaves of at most 4) on the same 100k rays; median process CPU times and their
ratios.  From the repository root, e.g.::

    rm -rf /tmp/c; NUMBA_CACHE_DIR=/tmp/c .venv/bin/python docs/benchmarks/traversal-2026-12-21/width_order.py 8,4,2
"""
import sys, time, json, numpy as np, numba, trimesh
numba.set_num_threads(1)
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.bench import incoherent_rays
from bvhtune.bvh.traverse import trace_closest
order = [int(w) for w in sys.argv[1].split(",")]
m = trimesh.load("scenes/meshes/bunny.obj", force="mesh", process=False).subdivide()
v = np.asarray(m.vertices, np.float32); f = np.asarray(m.faces, np.int32)
o, d = incoherent_rays(v, 100_000, 0)
trees = {w: build_bvh(v, f, BuildConfig(branchingFactor=w, maxLeafSize=4), threads=1) for w in (2, 4, 8)}
for w in order:
    trace_closest(trees[w], o, d)
ts = {w: [] for w in trees}
ws = list(trees)
for r in range(11):
    for w in ws[r % 3:] + ws[:r % 3]:
        t = time.process_time(); trace_closest(trees[w], o, d); ts[w].append(time.process_time() - t)
med = {w: float(np.median(x)) for w, x in ts.items()}
print(json.dumps({"order": order, "ms": {w: round(1e3 * t, 2) for w, t in med.items()},
                  "w4_over_w2": round(med[4] / med[2], 4), "w8_over_w2": round(med[8] / med[2], 4),
                  "w8_over_w4": round(med[8] / med[4], 4)}))
