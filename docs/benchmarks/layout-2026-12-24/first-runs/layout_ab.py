"""Same kernel, same process: dynamic (breadth-first) vs static (depth-first, area-sorted) layout."""
import sys, time, json
import numpy as np, numba
from bvhtune.cli.bvh_commands import _load_mesh, _scene_mesh
from bvhtune.bvh.build import build_bvh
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
for w in (2, 4, 8):
    for name, extra in (("like", EMBREE_LIKE), ("leaf4", {"maxLeafSize": 4}) if w > 2 else ("rec", {})):
        for static in (False, True):
            cfg = BuildConfig(**{**BuildConfig().to_dict(), **extra, "branchingFactor": w, "static": static})
            b = build_bvh(V, T, cfg, threads=1)
            runs[f"bvh{w}_{name}_{'static' if static else 'dyn'}"] = (lambda b=b: trace_closest(b, o, d))
res = {k: f() for k, f in runs.items()}
times = {k: [] for k in runs}
names = list(runs)
for rep in range(9):
    for k in names[rep % len(names):] + names[:rep % len(names)]:
        t = time.process_time(); runs[k](); times[k].append(time.process_time() - t)
med = {k: float(np.median(v)) for k, v in times.items()}
print(which, "load", open("/proc/loadavg").read().split()[0])
for k in names[1:]:
    if k.endswith("dyn"):
        s = k[:-3] + "static"
        print(f"  {k[:-4]:12s} dyn {med['embree']/med[k]:.3f}  static {med['embree']/med[s]:.3f}  static/dyn speed {med[k]/med[s]:.3f}  visits {res[k]['node_visits']} {res[s]['node_visits']}")
json.dump(times, open(f"/work/runs/layout_{which}.json", "w"))
