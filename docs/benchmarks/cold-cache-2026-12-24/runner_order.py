"""Is a module copy "slower" because of where numba put its code, or because of what ran before it?

The 2026-12-21 experiments (``traversal-2026-12-21/ab_copies.py``) found the package's
traversal module 10-20% slower than identical copies of it in the same rounds, and read that as
numba's code placement.  Here the package's module (``base``) and two identical copies run on
the same trees and rays (bunny subdivided once, one thread), in rounds whose cyclic order puts
embreex (a different data structure of ~10 MB) before one of them; medians of 9 rounds of
thread CPU time.  The copies are written to a temporary folder from ``src/bvhtune/bvh/traverse.py``.

    .venv/bin/python docs/benchmarks/cold-cache-2026-12-24/runner_order.py base,copy_a,copy_b,embree
    .venv/bin/python docs/benchmarks/cold-cache-2026-12-24/runner_order.py copy_b,base,embree,copy_a
"""
import importlib
import re
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from bvhtune.bvh.bench import incoherent_rays
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig
from bvhtune.cli.bvh_commands import _load_mesh

numba.set_num_threads(1)
order = sys.argv[1].split(",")
source = Path("src/bvhtune/bvh/traverse.py").read_text()
copies = Path(tempfile.mkdtemp())
sys.path.insert(0, str(copies))
modules = {}
for name in order:
    if name.startswith("copy_"):
        (copies / f"{name}.py").write_text(re.sub(r"^from \.(\w*) import", r"from bvhtune.bvh.\1 import",
                                                  source, flags=re.M).replace("bvhtune.bvh. import",
                                                                              "bvhtune.bvh import"))
        modules[name] = importlib.import_module(name).trace_closest
    elif name == "base":
        modules[name] = importlib.import_module("bvhtune.bvh.traverse").trace_closest
vertices, triangles = _load_mesh("scenes/meshes/bunny.obj", 1)
origins, directions = incoherent_rays(vertices, 100_000, 0)
if "embree" in order:
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene(robust=True)
    TriangleMesh(scene, vertices[triangles])
    o32, d32 = origins.astype(np.float32), directions.astype(np.float32)
    modules["embree"] = lambda bvh, o, d: scene.run(o32, d32, query="INTERSECT", output=1)
configs = {"BVH8 embree-like": dict(branchingFactor=8, sahBlockSize=4, minLeafSize=4, maxLeafSize=16),
           "BVH4 leaf 4": dict(branchingFactor=4, maxLeafSize=4), "{}": {}}
trees = {k: build_bvh(vertices, triangles, BuildConfig(**c), threads=1) for k, c in configs.items()}
for name in order:  # compile or load, outside the timing
    for bvh in trees.values():
        modules[name](bvh, origins, directions)
print("cyclic order:", " -> ".join(order), "(each runner follows the one before it)")
for key, bvh in trees.items():
    cpu = {n: [] for n in order}
    for r in range(9):
        for n in order[r % len(order):] + order[:r % len(order)]:
            start = time.thread_time()
            modules[n](bvh, origins, directions)
            cpu[n].append(time.thread_time() - start)
    med = {n: float(np.median(x)) for n, x in cpu.items()}
    fastest = min(v for n, v in med.items() if n != "embree")
    print(f"{key:17s} " + "  ".join(f"{n} {med[n] * 1e3:.1f} ms" + ("" if n == "embree" else f" ({med[n] / fastest:.2f})")
                                    for n in order), flush=True)
