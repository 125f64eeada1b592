"""Same-process A/B of the spatial-split callback: two copies of build.py, rounds interleaved.

usage (from the repository root):
    PYTHONPATH=COPIES .venv/bin/python docs/benchmarks/split-2026-12-25/split_ab.py ROUNDS SCENE...

COPIES holds build_old.py (4939540's src/bvhtune/bvh/build.py) and build_new.py (this change's),
each with its relative imports made absolute
(``sed 's/^from \\.\\([a-z_]*\\) import/from bvhtune.bvh.\\1 import/'``).  Per scene (detail 0.3,
the default profile's) and configuration, each copy builds once to compile and warm up, then
ROUNDS times in random order, at one thread and at two (the timing jobs' setting).  Prints the
medians and old / new; the raw seconds go to split_ab_raw.json in the working directory.
``sah8`` (quality 2, no splitPrimitive) is the control: it runs the same code in both copies.
"""
import importlib
import json
import sys
import time

import numpy as np

from bvhtune.bvh.config import BuildConfig
from bvhtune.scene.loader import load_scene

names = ["build_old", "build_new"]
mods = {n: importlib.import_module(n) for n in names}
configs = {"spatial2": BuildConfig(quality=3), "spatial4": BuildConfig(quality=3, branchingFactor=4),
           "spatial8": BuildConfig(quality=3, branchingFactor=8),
           "sah8": BuildConfig(quality=2, branchingFactor=8)}
rng = np.random.default_rng(0)
raw = {}
rounds = int(sys.argv[1])
for scene in sys.argv[2:]:
    s = load_scene(f"scenes/{scene}.yaml", detail=0.3)
    for threads in (1, 2):
        for cname, config in configs.items():
            for n in names:
                mods[n].build_bvh(s.vertices, s.triangles, config, threads=threads)
            times = {n: [] for n in names}
            for _ in range(rounds):
                for n in rng.permutation(names):
                    start = time.perf_counter()
                    mods[n].build_bvh(s.vertices, s.triangles, config, threads=threads)
                    times[n].append(time.perf_counter() - start)
            raw[f"{scene}/{threads}/{cname}"] = times
            med = {n: float(np.median(v)) * 1e3 for n, v in times.items()}
            print(f"{scene:15s} threads {threads} {cname:9s} old {med['build_old']:7.2f} ms  "
                  f"new {med['build_new']:7.2f} ms  old/new {med['build_old'] / med['build_new']:.2f}",
                  flush=True)
json.dump(raw, open("split_ab_raw.json", "w"))
