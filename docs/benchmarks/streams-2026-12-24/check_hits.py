"""Hits and counters of the stream kernels (streams.patch applied) against the module before it.

    /tmp/exp/copy_a.py: HEAD's src/bvhtune/bvh/traverse.py with absolute imports (README)
    git apply docs/benchmarks/streams-2026-12-24/streams.patch
    PYTHONPATH=/tmp/exp .venv/bin/python docs/benchmarks/streams-2026-12-24/check_hits.py

Bunny subdivided once, 20k incoherent rays: t, prim, u, v, Ng, node visits and triangle tests
of trace_closest on five trees, and trace_any's hits and counts on three, at two tmax.
"""
import numpy as np, numba, sys, importlib
numba.set_num_threads(1)
sys.path.insert(0, '/tmp/exp')
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.bench import incoherent_rays
from bvhtune.cli.bvh_commands import _load_mesh
import copy_a; import bvhtune.bvh.traverse as copy_p
v, f = _load_mesh("scenes/meshes/bunny.obj", 1)
o, d = incoherent_rays(v, 20000, 0)
for c in [{}, dict(branchingFactor=4, maxLeafSize=4), dict(branchingFactor=8, maxLeafSize=4), dict(robust=True), dict(compact=True, branchingFactor=4)]:
    b = build_bvh(v, f, BuildConfig(**c), threads=1)
    ra = copy_a.trace_closest(b, o, d); rp = copy_p.trace_closest(b, o, d)
    ok = all(np.array_equal(ra[k], rp[k]) for k in ra if isinstance(ra[k], np.ndarray))
    print(c, ok, ra["node_visits"], rp["node_visits"], ra["triangle_tests"], rp["triangle_tests"])
o2, d2 = incoherent_rays(v, 20000, 1)
for c in [{}, dict(branchingFactor=8, maxLeafSize=4), dict(robust=True, compact=True)]:
    b = build_bvh(v, f, BuildConfig(**c), threads=1)
    for tmax in (np.inf, 0.05):
        ra = copy_a.trace_any(b, o2, d2, tmax=tmax); rp = copy_p.trace_any(b, o2, d2, tmax=tmax)
        print("any", c, tmax, np.array_equal(ra["hit"], rp["hit"]), ra["hit"].mean(), ra["node_visits"], rp["node_visits"], ra["triangle_tests"], rp["triangle_tests"])
