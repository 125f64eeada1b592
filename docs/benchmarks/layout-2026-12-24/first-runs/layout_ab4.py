"""Same kernel, same process: node layouts bfs / dfs (builder lane order) / dfs sorted (static)."""
import sys, time, json
import numpy as np, numba
from bvhtune.cli.bvh_commands import _load_mesh, _scene_mesh
from bvhtune.bvh import build as B
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.bench import EMBREE_LIKE, incoherent_rays
from bvhtune.bvh.traverse import trace_closest
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh
numba.set_num_threads(1)
which = sys.argv[1]
V, T = _load_mesh("scenes/meshes/bunny.obj", 1) if which == "bunny" else _scene_mesh("scenes/car.yaml", 0)
o, d = incoherent_rays(V, 100_000, 0)
sc = rtcore_scene.EmbreeScene(robust=False); TriangleMesh(sc, V[T])
o32, d32 = o.astype(np.float32), d.astype(np.float32)
runs = {"embree": lambda: sc.run(o32, d32, query="INTERSECT", output=1)}
orig = B._flatten
def forced(df, so):
    def f(root, cb, cr, lo, lc, pr, _df, _so):
        return orig(root, cb, cr, lo, lc, pr, df, so)
    return f
import sys; sys.path.insert(0, "/work/runs")
from flatten_cluster import flatten_cluster
LAYOUTS = {"bfs": (False, False), "dfs": (True, False), "cluster": None}
for w in (2, 4, 8):
    for name, extra in (("like", EMBREE_LIKE), ("leaf4", {"maxLeafSize": 4}) if w > 2 else ("rec", {})):
        cfg = BuildConfig(**{**BuildConfig().to_dict(), **extra, "branchingFactor": w})
        for lay, flags in LAYOUTS.items():
            B._flatten = forced(*flags) if flags else flatten_cluster
            b = B.build_bvh(V, T, cfg, threads=1)
            runs[f"bvh{w}_{name}|{lay}"] = (lambda b=b: trace_closest(b, o, d))
B._flatten = orig
res = {k: f() for k, f in runs.items()}
times = {k: [] for k in runs}
names = list(runs)
for rep in range(int(sys.argv[2]) if len(sys.argv) > 2 else 9):
    for k in names[rep % len(names):] + names[:rep % len(names)]:
        t = time.process_time(); runs[k](); times[k].append(time.process_time() - t)
med = {k: float(np.median(v)) for k, v in times.items()}
print(which, "load", open("/proc/loadavg").read().split()[0], "(ratio = embreex time / ours)")
for k in names[1:]:
    if k.endswith("|bfs"):
        c = k[:-4]
        r = {lay: med['embree'] / med[f"{c}|{lay}"] for lay in LAYOUTS}
        v = [res[f"{c}|{lay}"]["node_visits"] for lay in LAYOUTS]
        same = all(np.array_equal(res[f"{c}|bfs"]["prim"], res[f"{c}|{lay}"]["prim"]) for lay in LAYOUTS)
        print(f"  {c:12s} " + "  ".join(f"{lay} {x:.3f}" for lay, x in r.items())
              + f"  dfs/bfs {r['dfs']/r['bfs']:.3f}  visits {v}  same hits {same}")
json.dump(times, open(f"/work/runs/layout4_{which}.json", "w"))
