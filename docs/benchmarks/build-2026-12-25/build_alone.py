"""Median build_bvh time of the bvhtune on PYTHONPATH: scenes x configurations, 15 builds each.

usage: PYTHONPATH=CHECKOUT/src .venv/bin/python docs/benchmarks/build-2026-12-25/build_alone.py
SCENE...  (one process per version, run alternately; raw seconds to build_alone_raw.json)
"""
import sys, time, json, numpy as np
from bvhtune.scene.loader import load_scene
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig, RECOMMENDED
cfgs = {"rec": RECOMMENDED, "morton": BuildConfig(quality=1), "bvh4l4": BuildConfig(branchingFactor=4, maxLeafSize=4),
        "bvh8l4": BuildConfig(branchingFactor=8, maxLeafSize=4), "spatial8": BuildConfig(quality=3, branchingFactor=8),
        "embreelike8": BuildConfig(branchingFactor=8, sahBlockSize=4, minLeafSize=4, maxLeafSize=16)}
out = {}
for name in sys.argv[1:]:
    s = load_scene(f"scenes/{name}.yaml", detail=0.3)
    for cn, c in cfgs.items():
        build_bvh(s.vertices, s.triangles, c)
        ts = []
        for _ in range(15):
            t = time.perf_counter(); build_bvh(s.vertices, s.triangles, c); ts.append(time.perf_counter() - t)
        out[f"{name}/{cn}"] = ts
        print(f"{name:10s} {cn:12s} {np.median(ts)*1e3:7.2f} ms", flush=True)
json.dump(out, open("build_alone_raw.json", "w"))
