"""Same-process A/B (module copies build_old, build_new; build_ab.py says how to make them) on
the configurations the searches used: per scene, the recommended tree and, of a run's best
configurations per camera, the one of median build time for each objective.  15 rounds in
random order, detail 0.3, two threads.

usage (from the repository root): PYTHONPATH=COPIES .venv/bin/python
docs/benchmarks/build-2026-12-25/converged_ab.py results/traces.csv
"""
import importlib, json, sys, time, numpy as np, pandas as pd
from bvhtune.scene.loader import load_scene
from bvhtune.bvh.config import BuildConfig, RECOMMENDED
from bvhtune.tune.space import PARAMETER_NAMES
names = ["build_old", "build_new"]
mods = {n: importlib.import_module(n) for n in names}
t = pd.read_csv(sys.argv[1])
best = t.loc[t.groupby(["scene", "camera", "objective"])["value"].idxmin()]
rng = np.random.default_rng(0)
raw = {}
def cfg(row):
    d = {p: row[p] for p in PARAMETER_NAMES}
    for k in ("static", "compact", "robust"):
        d[k] = bool(d[k])
    for k in ("quality", "branchingFactor", "maxDepth", "sahBlockSize", "minLeafSize", "maxLeafSize"):
        d[k] = int(d[k])
    return BuildConfig(**d)
for scene, g in best.groupby("scene"):
    s = load_scene(f"scenes/{scene}.yaml", detail=0.3)
    configs = {"recommended": RECOMMENDED}
    for obj in ("total_time", "render_time"):
        rows = g[g.objective == obj].sort_values("build_s")
        configs[f"best_{obj}_median"] = cfg(rows.iloc[len(rows) // 2])
    for cn, c in configs.items():
        for n in names:
            mods[n].build_bvh(s.vertices, s.triangles, c)
        ts = {n: [] for n in names}
        for _ in range(15):
            for n in rng.permutation(names):
                t0 = time.perf_counter(); mods[n].build_bvh(s.vertices, s.triangles, c); ts[n].append(time.perf_counter() - t0)
        raw[f"{scene}/{cn}"] = {"config": c.to_dict(), **ts}
        m = {n: np.median(v) * 1e3 for n, v in ts.items()}
        print(f"{scene:15s} {cn:24s} old {m['build_old']:6.2f} new {m['build_new']:6.2f} old/new {m['build_old']/m['build_new']:.2f}  "
              f"q{c.quality} w{c.branchingFactor} leaf {c.minLeafSize}-{c.maxLeafSize} blk {c.sahBlockSize}", flush=True)
json.dump(raw, open("converged_ab_raw.json", "w"), default=str)
