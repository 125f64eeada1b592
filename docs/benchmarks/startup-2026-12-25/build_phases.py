"""Usage: build_phases.py SCENE TRACES_CSV

Where a pipeline build's time goes: the scene at the default profile's detail (0.3), 60
feasible configurations drawn (seed 0) from a run's ``results/traces.csv``, each built three
times with two threads after five untimed builds.  Mean milliseconds per build of
``build_bvh`` and of its phases (rtcBuildBVH, with Embree calling our callbacks, and our own
steps around it), wall time."""
import sys
import time

import pandas as pd

import bvhtune.bvh.build as B
from bvhtune.bvh.config import BuildConfig
from bvhtune.scene import load_scene

FIELDS = ["quality", "branchingFactor", "maxDepth", "sahBlockSize", "minLeafSize",
          "maxLeafSize", "travcost", "intcost", "static", "compact", "robust"]
scene_name, traces = sys.argv[1], sys.argv[2]
scene = load_scene(f"scenes/{scene_name}.yaml", detail=0.3)
table = pd.read_csv(traces)
table = table[(table.scene == scene_name) & table.feasible.astype(bool)]
configs = []
for row in table.sample(60, random_state=0)[FIELDS].to_dict("records"):
    configs.append(BuildConfig.from_dict({
        k: bool(v) if k in ("static", "compact", "robust")
        else float(v) if k in ("travcost", "intcost") else int(v) for k, v in row.items()}))
spent = {}


def timed(name, fn):
    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        out = fn(*args, **kwargs)
        spent[name] = spent.get(name, 0.0) + time.perf_counter() - start
        return out
    return wrapper


for name in ("_fill_build_primitives", "_root_bounds", "_flat_tree", "_flat_bvh", "_check_mesh"):
    setattr(B, name, timed(name, getattr(B, name)))
device = B.get_device(2)


class TimedLib:
    def __init__(self, lib):
        self._lib = lib

    def __getattr__(self, name):
        attr = getattr(self._lib, name)
        return timed("rtcBuildBVH", attr) if name == "rtcBuildBVH" else attr


device.lib = TimedLib(device.lib)
for config in configs[:5]:
    B.build_bvh(scene.vertices, scene.triangles, config, threads=2)
spent.clear()
total = 0.0
for _ in range(3):
    for config in configs:
        start = time.perf_counter()
        B.build_bvh(scene.vertices, scene.triangles, config, threads=2)
        total += time.perf_counter() - start
n = 3 * len(configs)
parts = " ".join(f"{k} {1e3 * v / n:.2f}" for k, v in sorted(spent.items(), key=lambda kv: -kv[1]))
print(f"{scene_name} triangles {len(scene.triangles)}  ms per build: build_bvh {1e3 * total / n:.2f}"
      f"  {parts}  rest {1e3 * (total - sum(spent.values())) / n:.2f}")
