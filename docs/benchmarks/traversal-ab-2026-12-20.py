"""Issue 12, 2026-12-20: this session's kernels against the previous ones (commit 924f190) and
embreex, in one process, on the same trees and rays (run from the repository root with the
project's virtualenv: ``.venv/bin/python docs/benchmarks/traversal-ab-2026-12-20.py``).

The previous ``bvhtune.bvh`` package is extracted from git into a temporary directory and
imported under another name; both kernels trace the tree built once by today's builder (the
previous FlatBVH is made from the same builder arrays).  One thread each side; the three
runners are interleaved in rounds, in a rotated order, timed by process CPU time; medians of
9 rounds.  Every ray's hit (t, prim, u, v, Ng) and both counters must be identical.
"""

import importlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import trimesh
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from bvhtune.bvh.bench import EMBREE_LIKE, incoherent_rays
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.traverse import trace_closest
from bvhtune.scene.loader import load_scene

PREVIOUS = "924f190"
ROUNDS = 9


def previous_package():
    root = Path(tempfile.mkdtemp(prefix="bvh_prev_"))
    package = root / "bvh_prev"
    package.mkdir()
    names = subprocess.run(["git", "ls-tree", "--name-only", PREVIOUS, "src/bvhtune/bvh/"],
                           check=True, capture_output=True, text=True).stdout.split()
    for name in names:
        if name.endswith(".py"):
            text = subprocess.run(["git", "show", f"{PREVIOUS}:{name}"], check=True,
                                  capture_output=True, text=True).stdout
            (package / Path(name).name).write_text(text)
    sys.path.insert(0, str(root))
    return (importlib.import_module("bvh_prev.traverse"), importlib.import_module("bvh_prev.flat"))


def meshes():
    bunny = trimesh.load("scenes/meshes/bunny.obj", force="mesh", process=False).subdivide()
    yield "bunny", np.asarray(bunny.vertices, np.float32), np.asarray(bunny.faces, np.int32)
    car = load_scene("scenes/car.yaml")
    yield "car", np.asarray(car.vertices, np.float32), np.asarray(car.triangles, np.int32)


def main():
    numba.set_num_threads(1)
    prev_traverse, prev_flat = previous_package()
    configs = [{}, {"branchingFactor": 4, "maxLeafSize": 4},
               {"branchingFactor": 8, "maxLeafSize": 4},
               {"branchingFactor": 4, **EMBREE_LIKE}, {"branchingFactor": 8, **EMBREE_LIKE}]
    for mesh, vertices, triangles in meshes():
        origins, directions = incoherent_rays(vertices, 100_000, seed=0)
        scene = rtcore_scene.EmbreeScene(robust=True)
        TriangleMesh(scene, vertices[triangles])
        o32, d32 = origins.astype(np.float32), directions.astype(np.float32)
        for cfg in configs:
            bvh = build_bvh(vertices, triangles, BuildConfig(**cfg), threads=1)
            old = prev_flat.FlatBVH(*bvh[:13])
            runners = {"embree": lambda: scene.run(o32, d32, query="INTERSECT", output=1),
                       "previous": lambda: prev_traverse.trace_closest(old, origins, directions),
                       "now": lambda: trace_closest(bvh, origins, directions)}
            out = {name: run() for name, run in runners.items()}
            same = all(np.array_equal(out["previous"][k], out["now"][k]) for k in out["now"])
            times = {name: [] for name in runners}
            names = list(runners)
            for r in range(ROUNDS):
                for name in names[r % 3:] + names[:r % 3]:
                    start = time.process_time()
                    runners[name]()
                    times[name].append(time.process_time() - start)
            med = {name: float(np.median(t)) for name, t in times.items()}
            print(json.dumps({"mesh": mesh, "config": cfg, "identical": bool(same),
                              "now_over_embree": med["embree"] / med["now"],
                              "previous_over_embree": med["embree"] / med["previous"],
                              "now_over_previous": med["previous"] / med["now"],
                              "median_s": med, "raw_s": times,
                              "loadavg": open("/proc/loadavg").read().split()[:3]}), flush=True)


if __name__ == "__main__":
    main()
