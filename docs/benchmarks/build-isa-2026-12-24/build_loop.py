"""60 builds of the bunny (subdivided once), embree-like BVH4, one thread: ours or Embree's.

    .venv/bin/python docs/benchmarks/build-isa-2026-12-24/build_loop.py ours|embree
Run under ``perf record`` (see README.md beside this file) to see where the time goes.
"""
import sys
import time

from bvhtune.bvh import build as B
from bvhtune.bvh.bench import EMBREE_LIKE, _embree_commit
from bvhtune.bvh.config import BuildConfig
from bvhtune.cli.bvh_commands import _load_mesh

vertices, triangles = _load_mesh("scenes/meshes/bunny.obj", 1)
config = BuildConfig(**{**BuildConfig().to_dict(), **EMBREE_LIKE, "branchingFactor": 4})
B.build_bvh(vertices, triangles, config, threads=1)  # compile, and Embree's first allocation
_embree_commit(vertices, triangles, config, 1, (time.process_time,))
what = sys.argv[1]
start = time.process_time()
for _ in range(60):
    if what == "ours":
        B.build_bvh(vertices, triangles, config, threads=1)
    else:
        _embree_commit(vertices, triangles, config, 1, (time.process_time,))
print(what, f"{(time.process_time() - start) / 60 * 1e3:.1f} ms CPU per build")
