"""bench-trace's runners timed cold (as bench-trace does: each right after another runner's
different data) and warm (the same call again at once), interleaved rounds, one thread.

    .venv/bin/python docs/benchmarks/cold-cache-2026-12-24/warm_cold.py bunny|car

ratio = embreex robust time / ours (Table 1's tree), kernel = the same on the embree-like tree;
warm/cold = how much faster the second, warm call is.
"""
import time, sys, numpy as np, numba
numba.set_num_threads(1)
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.bench import incoherent_rays, EMBREE_LIKE
from bvhtune.bvh.traverse import trace_closest
from bvhtune.cli.bvh_commands import _load_mesh, _scene_mesh
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh
mesh = sys.argv[1]
v, f = _load_mesh("scenes/meshes/bunny.obj", 1) if mesh == "bunny" else _scene_mesh("scenes/car.yaml", 0)
o, d = incoherent_rays(v, 100_000, 0)
o32, d32 = o.astype(np.float32), d.astype(np.float32)
sc = {r: rtcore_scene.EmbreeScene(robust=r) for r in (True, False)}
for s in sc.values(): TriangleMesh(s, v[f])
for cfg in ({}, {"branchingFactor": 4, "maxLeafSize": 4}, {"branchingFactor": 8, "maxLeafSize": 4}):
    c = BuildConfig(**cfg); el = BuildConfig(**{**EMBREE_LIKE, "branchingFactor": c.branchingFactor})
    b, bl = build_bvh(v, f, c, threads=1), build_bvh(v, f, el, threads=1)
    runs = {"embree_robust": lambda: sc[True].run(o32, d32, query="INTERSECT", output=1),
            "embree_nonrobust": lambda: sc[False].run(o32, d32, query="INTERSECT", output=1),
            "ours": lambda: trace_closest(b, o, d), "ours_embree_like": lambda: trace_closest(bl, o, d)}
    for fn in runs.values(): fn()
    names = list(runs); cold = {k: [] for k in names}; warm = {k: [] for k in names}
    for rep in range(9):
        for k in names[rep % 4:] + names[:rep % 4]:
            t = time.process_time(); runs[k](); cold[k].append(time.process_time() - t)
            t = time.process_time(); runs[k](); warm[k].append(time.process_time() - t)
    mc = {k: np.median(x) for k, x in cold.items()}; mw = {k: np.median(x) for k, x in warm.items()}
    print(mesh, cfg, "cold: ratio %.3f kernel %.3f | warm: ratio %.3f kernel %.3f | warm/cold speed ours %.2f like %.2f embree %.2f" % (
        mc["embree_robust"] / mc["ours"], mc["embree_robust"] / mc["ours_embree_like"],
        mw["embree_robust"] / mw["ours"], mw["embree_robust"] / mw["ours_embree_like"],
        mc["ours"] / mw["ours"], mc["ours_embree_like"] / mw["ours_embree_like"], mc["embree_robust"] / mw["embree_robust"]), flush=True)
