"""Copies of the traversal module against each other, one process, each call timed cold (after
the previous runner, on the same tree) and warm (repeated at once); no embreex in the rounds, so
no runner starts after another data structure (docs/bvh.md, "Cold and warm caches").

Copies, from the repository root (``old``: the module before a change, e.g. ``git show
HEAD~1:src/bvhtune/bvh/traverse.py``; ``new``: after it)::

    mkdir -p /tmp/exp && for i in a b; do git show HEAD~1:src/bvhtune/bvh/traverse.py | sed \\
        's/^from \\.flat import/from bvhtune.bvh.flat import/; s/^from \\.pointers import/from bvhtune.bvh.pointers import/' \\
        > /tmp/exp/copy_$i.py; done
    for i in n1 n2; do sed 's/^from \\.flat import/from bvhtune.bvh.flat import/; s/^from \\.pointers import/from bvhtune.bvh.pointers import/' \\
        src/bvhtune/bvh/traverse.py > /tmp/exp/copy_$i.py; done
    FN=trace_closest PYTHONPATH=/tmp/exp .venv/bin/python docs/benchmarks/prefetch-2026-12-24/ab_warm.py copy_a,copy_n1,copy_b,copy_n2

Bunny subdivided once, 100k incoherent rays, one thread, 25 rounds; printed: the first runner's
median time over each other runner's (> 1: faster than the first), cold and warm.  Every runner
must return the same arrays and counters as the first (checked).
"""
import sys, time, importlib, numpy as np, numba
numba.set_num_threads(1)
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.bench import incoherent_rays
from bvhtune.cli.bvh_commands import _load_mesh
names = sys.argv[1].split(","); import os; FN = os.environ.get("FN", "trace_closest")
mods = {n: importlib.import_module(n) for n in names}
v, f = _load_mesh("scenes/meshes/bunny.obj", 1)
o, d = incoherent_rays(v, 100_000, 0)
cfgs = {"BVH8 el": dict(branchingFactor=8, sahBlockSize=4, minLeafSize=4, maxLeafSize=16),
        "BVH8 leaf4": dict(branchingFactor=8, maxLeafSize=4),
        "BVH4 el": dict(branchingFactor=4, sahBlockSize=4, minLeafSize=4, maxLeafSize=16), "{}": {}}
for k, c in cfgs.items():
    b = build_bvh(v, f, BuildConfig(**c), threads=1)
    ref = None
    for n in names:
        r = getattr(mods[n], FN)(b, o, d)
        if ref is None: ref = r
        assert all(np.array_equal(r[k], ref[k]) for k in r if isinstance(r[k], np.ndarray)) and r["node_visits"] == ref["node_visits"]
    cold = {n: [] for n in names}; warm = {n: [] for n in names}
    for rep in range(25):
        for n in names[rep % len(names):] + names[:rep % len(names)]:
            t = time.thread_time(); getattr(mods[n], FN)(b, o, d); cold[n].append(time.thread_time() - t)
            t = time.thread_time(); getattr(mods[n], FN)(b, o, d); warm[n].append(time.thread_time() - t)
    base = names[0]
    mc = {n: np.median(x) for n, x in cold.items()}; mw = {n: np.median(x) for n, x in warm.items()}
    print(f"{k:10s} " + "  ".join(f"{n} cold {mc[base]/mc[n]:.3f} warm {mw[base]/mw[n]:.3f}" for n in names[1:]), flush=True)
