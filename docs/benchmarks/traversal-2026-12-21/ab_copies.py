"""Issue 12, 2026-12-21: the project's traversal module against copies of it, in one process.

Usage (from the repository root, the copies in a folder on PYTHONPATH)::

    mkdir -p /tmp/exp && for i in a b c; do
      sed 's/^from \.flat import/from bvhtune.bvh.flat import/; s/^from \.pointers import/from bvhtune.bvh.pointers import/' \
        src/bvhtune/bvh/traverse.py > /tmp/exp/copy_$i.py; done
    PYTHONPATH=/tmp/exp .venv/bin/python docs/benchmarks/traversal-2026-12-21/ab_copies.py copy_a,copy_b,copy_c

``base`` is the package's own module; every other runner is a copy (identical, or edited to
test one change).  Same trees, same 100k incoherent rays (bunny subdivided once), one
thread, embreex robust as the reference; rounds interleave all runners in a rotated order,
CPU time of the calling thread, medians of 9.  MODE=any times trace_any.

Note (2026-12-24): in these rounds ``base`` always runs right after embreex, i.e. with its tree
partly pushed out of the caches, and the copies after each other on the same tree; that, not
code placement, made ``base`` look 10-20% slower (docs/bvh.md, "Cold and warm caches").
"""
import sys, time, importlib, json
import numpy as np, numba, trimesh
numba.set_num_threads(1)
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.bench import incoherent_rays
from bvhtune.bvh import traverse as base
mods = {"base": base}
for name in sys.argv[1].split(","):
    mods[name] = importlib.import_module(name)
mesh = trimesh.load("scenes/meshes/bunny.obj", force="mesh", process=False).subdivide()
v = np.asarray(mesh.vertices, np.float32); f = np.asarray(mesh.faces, np.int32)
o, d = incoherent_rays(v, 100_000, 0)
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh
es = rtcore_scene.EmbreeScene(robust=True); TriangleMesh(es, v[f])
o32, d32 = o.astype(np.float32), d.astype(np.float32)
configs = {"BVH8 el": dict(branchingFactor=8, sahBlockSize=4, minLeafSize=4, maxLeafSize=16),
           "BVH4 el": dict(branchingFactor=4, sahBlockSize=4, minLeafSize=4, maxLeafSize=16),
           "BVH4 leaf4": dict(branchingFactor=4, maxLeafSize=4), "{}": {}}
if len(sys.argv) > 2: configs = {k: configs[k] for k in sys.argv[2].split(",")}
R = 9
import atexit; atexit.register(lambda: print("threading layer:", numba.threading_layer()))
import os
MODE = os.environ.get("MODE", "closest")
TR = (lambda m: m.trace_any) if MODE == "any" else (lambda m: m.trace_closest)
KW = {}
if MODE == "any": runners_q = "OCCLUDED"
for cname, cfg in configs.items():
    bvh = build_bvh(v, f, BuildConfig(**cfg), threads=1)
    ref = TR(base)(bvh, o, d, **KW)
    runners = {"embreex": lambda: es.run(o32, d32, query=("OCCLUDED" if MODE == "any" else "INTERSECT"), **({} if MODE == "any" else {"output": 1}))}
    for k, m in mods.items():
        out = TR(m)(bvh, o, d, **KW)
        same = (out["prim"] == ref["prim"]).mean() if MODE != "any" else (out["hit"] == ref["hit"]).mean(); dt = 0
        print(f"  {cname} {k}: same prim {same:.6f} max|dt| {dt:.3g} visits {out['node_visits']} tests {out['triangle_tests']} (base {ref['node_visits']} {ref['triangle_tests']})")
        runners[k] = (lambda m=m: TR(m)(bvh, o, d, **KW))
    for fn in runners.values(): fn()
    names = list(runners); cpu = {k: [] for k in names}
    for r in range(R):
        for k in names[r % len(names):] + names[:r % len(names)]:
            c0 = time.thread_time(); runners[k](); cpu[k].append(time.thread_time() - c0)
    med = {k: float(np.median(x)) for k, x in cpu.items()}
    print(cname, "  ".join(f"{k}: {med['embreex']/med[k]:.3f}" for k in names if k != "embreex"),
          " | vs base: " + "  ".join(f"{k}: {med['base']/med[k]:.3f}" for k in names if k not in ("embreex", "base")))
