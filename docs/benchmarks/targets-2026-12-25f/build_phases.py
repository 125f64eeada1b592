"""Usage: build_phases.py [THREADS]

Phases of build_bvh (bunny x1) against rtcCommitScene: medians of 15 rounds, wall time."""
import time, statistics as st, numpy as np, sys, gc
import bvhtune.bvh.build as B
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.bench import _embree_commit
from bvhtune.cli.bvh_commands import _load_mesh
v, f = _load_mesh("scenes/meshes/bunny.obj", 1)
v = np.ascontiguousarray(v, np.float32); f = np.ascontiguousarray(f, np.int32)
threads = int(sys.argv[1]) if len(sys.argv) > 1 else 1
P = {}
def wrap(name):
    fn = getattr(B, name)
    def w(*a, **k):
        t = time.perf_counter(); r = fn(*a, **k); P.setdefault(name, []).append(time.perf_counter() - t); return r
    setattr(B, name, w)
for n in ["_fill_build_primitives", "_root_bounds", "_flat_tree", "_flat_bvh", "_flatten"]:
    wrap(n)
# rtcBuildBVH: wrap through the device lib
dev = B.get_device(threads)
class LibProxy:
    def __init__(s, lib): s._lib = lib
    def __getattr__(s, a):
        x = getattr(s._lib, a)
        if a != "rtcBuildBVH": return x
        def w(*args):
            t = time.perf_counter(); r = x(*args); P.setdefault("rtcBuildBVH", []).append(time.perf_counter() - t); return r
        return w
dev.lib = LibProxy(dev.lib)
for cfg in [{"branchingFactor": 4, "sahBlockSize": 4, "minLeafSize": 4, "maxLeafSize": 16},
            {"branchingFactor": 8, "sahBlockSize": 4, "minLeafSize": 4, "maxLeafSize": 16}, {}]:
    c = BuildConfig.from_dict(cfg)
    for _ in range(3): B.build_bvh(v, f, c, threads=threads); _embree_commit(v, f, c, threads, (time.perf_counter,))
    P.clear(); tot = []; com = []
    gc.disable()
    for _ in range(15):
        t = time.perf_counter(); B.build_bvh(v, f, c, threads=threads); tot.append(time.perf_counter() - t)
        com.append(_embree_commit(v, f, c, threads, (time.perf_counter,))[0])
    gc.enable()
    m = {k: st.median(x) * 1e3 for k, x in P.items()}
    T = st.median(tot) * 1e3; C = st.median(com) * 1e3
    print(cfg, f"threads {threads}: build_bvh {T:.1f} ms, commit {C:.1f} ms, ratio {T/C:.2f}; rtcBuildBVH alone {m['rtcBuildBVH']:.1f} ({m['rtcBuildBVH']/C:.2f}x commit)")
    print("   ", ", ".join(f"{k} {x:.2f}" for k, x in m.items()), f"rest {T - sum(m[k] for k in m if k != '_flatten'):.2f}")
