"""How much of bench-trace's ratio comes from huge pages (docs/bvh.md, "Where Embree is still
faster").

numpy asks the kernel for transparent huge pages (``madvise``) on every large array, so our
BVH arrays get 2 MB pages on this machine (THP mode ``madvise``); Embree's own scene memory,
as embreex creates its device, does not. This runs ``bench_trace`` in one process per setting,
on the bunny subdivided once:

    .venv/bin/python docs/benchmarks/hugepages-2026-12-24/hugepages.py on|off CONFIG_JSON

``off`` turns numpy's madvise off before anything is allocated, so both sides run on 4 KB pages.
Printed: the record's ratio, kernel_ratio (cold and warm) and our / embreex's Mrays/s.
"""
import json
import sys

from numpy._core.multiarray import _set_madvise_hugepage

_set_madvise_hugepage(sys.argv[1] == "on")

from bvhtune.bvh.bench import bench_trace  # noqa: E402
from bvhtune.bvh.config import BuildConfig  # noqa: E402
from bvhtune.cli.bvh_commands import _load_mesh  # noqa: E402

vertices, triangles = _load_mesh("scenes/meshes/bunny.obj", 1)
config = BuildConfig(**json.loads(sys.argv[2]))
r = bench_trace(vertices, triangles, config, repeats=9)
print(json.dumps({"hugepages": sys.argv[1], "config": sys.argv[2],
                  **{k: round(r[k], 3) for k in ("ratio", "ratio_warm", "kernel_ratio",
                                                 "kernel_ratio_warm", "ours_mrays_per_s",
                                                 "ours_embree_like_mrays_per_s",
                                                 "embree_mrays_per_s")}}))
