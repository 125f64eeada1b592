"""Same-process A/B of build_bvh module copies: rounds interleave the copies in random order.

usage (from the repository root): PYTHONPATH=COPIES .venv/bin/python
docs/benchmarks/build-2026-12-25/build_ab.py SCENE...

COPIES holds three copies of src/bvhtune/bvh/build.py with their relative imports made absolute
(``sed 's/^from \.\([a-z_]*\) import/from bvhtune.bvh.\1 import/'``): build_old.py
(601aea8's), build_walk264.py (f432350's with ``_inner_bytes`` returning 8 + 8 * 8 + 24 * 8 and
``_bounds_float`` returning 18: the one walk over records sized for eight children) and
build_new.py (f432350's).  Each (scene, configuration) is built 15 times per copy at detail 0.3,
two threads; prints medians (ms) and ratios against build_old, the raw seconds to
build_ab_raw.json in the working directory.
"""
import importlib, json, sys, time, numpy as np
from bvhtune.scene.loader import load_scene
from bvhtune.bvh.config import BuildConfig, RECOMMENDED
names = ["build_old", "build_walk264", "build_new"]
mods = {n: importlib.import_module(n) for n in names}
cfgs = {"rec": RECOMMENDED, "morton": BuildConfig(quality=1), "bvh4l4": BuildConfig(branchingFactor=4, maxLeafSize=4),
        "bvh8l4": BuildConfig(branchingFactor=8, maxLeafSize=4),
        "embreelike8": BuildConfig(branchingFactor=8, sahBlockSize=4, minLeafSize=4, maxLeafSize=16),
        "spatial8": BuildConfig(quality=3, branchingFactor=8)}
rng = np.random.default_rng(0)
raw = {}
for scene in sys.argv[1:]:
    s = load_scene(f"scenes/{scene}.yaml", detail=0.3)
    for cn, c in cfgs.items():
        for n in names:
            mods[n].build_bvh(s.vertices, s.triangles, c)  # compile/load, warm
        ts = {n: [] for n in names}
        for _ in range(15):
            for n in rng.permutation(names):
                t = time.perf_counter(); mods[n].build_bvh(s.vertices, s.triangles, c); ts[n].append(time.perf_counter() - t)
        raw[f"{scene}/{cn}"] = ts
        med = {n: np.median(v) * 1e3 for n, v in ts.items()}
        print(f"{scene:10s} {cn:12s} " + "  ".join(f"{n[6:]} {med[n]:6.2f}" for n in names)
              + f"   old/walk264 {med['build_old']/med['build_walk264']:.2f}  old/new {med['build_old']/med['build_new']:.2f}", flush=True)
json.dump(raw, open("build_ab_raw.json", "w"))
