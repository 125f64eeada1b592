"""Node layout A/B (docs/bvh.md, "Node layout"): breadth-first against depth-first numbering.

The same compiled kernels in one process, on trees that differ only in the order of their
records (every timed call follows another tree or embreex, so all are equally cold; the warm
check is ``layout_warm.py``): ``bfs`` numbers the inner nodes breadth-first (the layout of
``static=False`` until 2026-12-24, rebuilt here by ``_flatten_bfs``), ``dfs`` is the
package's ``_flatten`` (depth-first preorder, lanes in builder order).  Prints, per tree,
embreex's time over ours for both layouts and checks that hits, counters and images are the
same.  Raw CPU times of every round go to ``layout_ab.json`` beside this file.

    .venv/bin/python docs/benchmarks/layout-2026-12-24/layout_ab.py trace bunny car
    .venv/bin/python docs/benchmarks/layout-2026-12-24/layout_ab.py render car sponza ...
"""

import hashlib
import json
import sys
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit

from bvhtune.bvh import build as B
from bvhtune.bvh.bench import EMBREE_LIKE, incoherent_rays
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.pointers import as_float32_ptr, as_int32_ptr, as_int64_ptr
from bvhtune.bvh.traverse import trace_closest
from bvhtune.cli.bvh_commands import _load_mesh, _scene_mesh

ROUNDS = 9
OUT = Path(__file__).with_name("layout_ab.json")


@njit
def _flatten_bfs(root, child_bounds, child_ref, leaf_offset, leaf_count, prim_ref, sort_lanes):
    """The breadth-first numbering (a queue; lanes in builder order)."""
    head = as_int32_ptr(root)
    if head[0] == B._TAG_LEAF:
        B._write_leaf(root, 0, 0, leaf_offset, leaf_count, prim_ref)
        return
    n_inner = child_ref.shape[0]
    work_ptr = np.empty(n_inner, np.int64)
    work_parent = np.empty(n_inner, np.int64)
    work_lane = np.empty(n_inner, np.int64)
    work_ptr[0], work_parent[0], work_lane[0] = root, -1, 0
    head_i, tail_i, next_leaf, next_ref = 0, 1, 0, 0
    while tail_i > head_i:
        at = head_i
        head_i += 1
        node = at  # numbered in queue order
        if work_parent[at] >= 0:
            child_ref[work_parent[at], work_lane[at]] = node
        ptr = work_ptr[at]
        words = as_int64_ptr(ptr)
        fl = as_float32_ptr(ptr)
        for lane in range(as_int32_ptr(ptr)[1]):
            for k in range(6):
                child_bounds[node, k, lane] = fl[B._BOUNDS_FLOAT + 6 * lane + k]
            child = words[B._CHILD_WORD + lane]
            if as_int32_ptr(child)[0] == B._TAG_LEAF:
                child_ref[node, lane] = -1 - next_leaf
                next_ref = B._write_leaf(child, next_leaf, next_ref, leaf_offset, leaf_count,
                                         prim_ref)
                next_leaf += 1
            else:
                work_ptr[tail_i], work_parent[tail_i], work_lane[tail_i] = child, node, lane
                tail_i += 1


def _build(vertices, triangles, config, layout):
    package = B._flatten
    B._flatten = _flatten_bfs if layout == "bfs" else package
    try:
        return B.build_bvh(vertices, triangles, config, threads=1)
    finally:
        B._flatten = package


def _rounds(runs):
    """CPU seconds of every runner, ROUNDS interleaved rounds (first runner rotating)."""
    names = list(runs)
    times = {name: [] for name in names}
    for rep in range(ROUNDS):
        for name in names[rep % len(names):] + names[:rep % len(names)]:
            start = time.process_time()
            runs[name]()
            times[name].append(time.process_time() - start)
    return times


CONFIGS = {"{}": {}, "BVH4 leaf 4": {"branchingFactor": 4, "maxLeafSize": 4},
           "BVH8 leaf 4": {"branchingFactor": 8, "maxLeafSize": 4},
           "BVH2 embree-like": {**EMBREE_LIKE, "branchingFactor": 2},
           "BVH4 embree-like": {**EMBREE_LIKE, "branchingFactor": 4},
           "BVH8 embree-like": {**EMBREE_LIKE, "branchingFactor": 8}}


def trace(mesh):
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    if mesh == "bunny":
        vertices, triangles = _load_mesh("scenes/meshes/bunny.obj", 1)
    else:
        vertices, triangles = _scene_mesh(f"scenes/{mesh}.yaml", 0)
    origins, directions = incoherent_rays(vertices, 100_000, 0)
    o32, d32 = origins.astype(np.float32), directions.astype(np.float32)
    scene = rtcore_scene.EmbreeScene(robust=True)
    TriangleMesh(scene, vertices[triangles])
    runs = {"embree": lambda: scene.run(o32, d32, query="INTERSECT", output=1)}
    for name, extra in CONFIGS.items():
        config = BuildConfig(**{**BuildConfig().to_dict(), **extra})
        for layout in ("bfs", "dfs"):
            bvh = _build(vertices, triangles, config, layout)
            runs[f"{name}|{layout}"] = lambda bvh=bvh: trace_closest(bvh, origins, directions)
    first = {name: run() for name, run in runs.items()}  # warm-up, and the hits compared
    times = _rounds(runs)
    med = {name: float(np.median(t)) for name, t in times.items()}
    for name in CONFIGS:
        a, b = first[f"{name}|bfs"], first[f"{name}|dfs"]
        same = (np.array_equal(a["prim"], b["prim"]) and np.array_equal(a["t"], b["t"])
                and a["node_visits"] == b["node_visits"])
        bfs, dfs = med["embree"] / med[f"{name}|bfs"], med["embree"] / med[f"{name}|dfs"]
        print(f"trace {mesh:8s} {name:17s} ratio bfs {bfs:.3f} dfs {dfs:.3f} dfs/bfs "
              f"{dfs / bfs:.3f} visits/ray {b['node_visits'] / len(origins):.2f}"
              f"{'' if same else '  HITS DIFFER'}", flush=True)
    return times


def render(scene_name):
    from bvhtune.render.preview import first_camera
    from bvhtune.render.session import RenderSession
    from bvhtune.scene.loader import load_scene

    scene = load_scene(f"scenes/{scene_name}.yaml")
    session = RenderSession(scene, 128, 128, max_bounces=3, seed=0, threads=1)
    camera = first_camera(scene)
    runs, first = {}, {}
    for name in ("{}", "BVH4 leaf 4", "BVH8 leaf 4"):
        config = BuildConfig(**{**BuildConfig().to_dict(), **CONFIGS[name]})
        for layout in ("bfs", "dfs"):
            bvh = _build(scene.vertices, scene.triangles, config, layout)
            _, counters = session.render(bvh, camera, 0)
            first[f"{name}|{layout}"] = (counters, hashlib.sha1(session.last_image).hexdigest())
            runs[f"{name}|{layout}"] = lambda bvh=bvh: session.render(bvh, camera, 0)
    times = _rounds(runs)
    med = {name: float(np.median(t)) for name, t in times.items()}
    for name in ("{}", "BVH4 leaf 4", "BVH8 leaf 4"):
        same = first[f"{name}|bfs"] == first[f"{name}|dfs"]
        bfs, dfs = med[f"{name}|bfs"] * 1e3, med[f"{name}|dfs"] * 1e3
        print(f"render {scene_name:15s} {name:12s} frame bfs {bfs:.1f} ms dfs {dfs:.1f} ms "
              f"speed dfs/bfs {bfs / dfs:.3f}{'' if same else '  IMAGES DIFFER'}", flush=True)
    return times


if __name__ == "__main__":
    numba.set_num_threads(1)
    what, names = sys.argv[1], sys.argv[2:]
    print(f"load {open('/proc/loadavg').read().split()[0]}", flush=True)
    raw = json.loads(OUT.read_text()) if OUT.exists() else {}
    for name in names:
        raw[f"{what} {name}"] = trace(name) if what == "trace" else render(name)
    OUT.write_text(json.dumps(raw))
    print(f"load {open('/proc/loadavg').read().split()[0]}")
