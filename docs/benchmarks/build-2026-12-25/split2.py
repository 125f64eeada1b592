"""build_bvh's steps timed on one scene (detail 0.3, two threads, 15 builds): usage
.venv/bin/python docs/benchmarks/build-2026-12-25/split2.py SCENE"""
import time, numpy as np, sys
from bvhtune.scene.loader import load_scene
from bvhtune.bvh import build as B
from bvhtune.bvh.config import BuildConfig, RECOMMENDED
acc = {}
def timed(name, f):
    def g(*a, **k):
        t = time.perf_counter(); r = f(*a, **k); acc[name] = acc.get(name, 0) + time.perf_counter() - t; return r
    return g
for n in ("_flatten", "_flat_bvh", "_fill_build_primitives", "_root_bounds", "fill_blocks", "_check_mesh"):
    setattr(B, n, timed(n, getattr(B, n)))
s = load_scene(f"scenes/{sys.argv[1]}.yaml", detail=0.3)
for cn, c in {"rec": RECOMMENDED, "morton": BuildConfig(quality=1), "bvh8l4": BuildConfig(branchingFactor=8, maxLeafSize=4)}.items():
    B.build_bvh(s.vertices, s.triangles, c); acc.clear(); ts = []
    for _ in range(15):
        t = time.perf_counter(); B.build_bvh(s.vertices, s.triangles, c); ts.append(time.perf_counter() - t)
    print(f"{cn:7s} total {np.median(ts)*1e3:6.2f} ms  " + " ".join(f"{k} {v/15*1e3:5.2f}" for k, v in acc.items()))
