"""Sub-commands of the BVH stage: ``bench-trace`` and ``bvh-info``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from bvhtune.cli import arguments


def _load_mesh(path: str, subdivide: int):
    import trimesh

    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"mesh file not found: {file}")
    mesh = trimesh.load(file, force="mesh", process=False)
    if len(mesh.faces) == 0:
        raise ValueError(f"mesh file {file} has no triangles")
    for _ in range(subdivide):
        mesh = mesh.subdivide()
    return np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.int32)


def _config(text: str | None):
    from bvhtune.bvh.config import RECOMMENDED, BuildConfig

    return BuildConfig.from_json(text) if text else RECOMMENDED


def _scene_mesh(path: str, subdivide: int):
    """The triangles of a scene file (``--scene``: a stand-in's generated geometry too)."""
    import trimesh

    from bvhtune.scene.loader import load_scene

    scene = load_scene(path)
    vertices = np.asarray(scene.vertices, np.float32)
    triangles = np.asarray(scene.triangles, np.int32)
    if subdivide:
        mesh = trimesh.Trimesh(vertices, triangles, process=False)
        for _ in range(subdivide):
            mesh = mesh.subdivide()
        vertices = np.asarray(mesh.vertices, np.float32)
        triangles = np.asarray(mesh.faces, np.int32)
    return vertices, triangles


def _bench_trace(args) -> int:
    from bvhtune.bvh.bench import bench_trace

    if args.scene:
        vertices, triangles = _scene_mesh(args.scene, args.subdivide)
    else:
        vertices, triangles = _load_mesh(args.mesh, args.subdivide)
    record = bench_trace(vertices, triangles, _config(args.config), n_rays=args.rays,
                         threads=args.threads, seed=args.seed, repeats=args.repeats)
    record["mesh" if args.mesh else "scene"] = str(args.mesh or args.scene)
    record["subdivide"] = args.subdivide
    print(json.dumps(record, indent=None if args.compact_json else 2))
    return 0


def _bvh_info(args) -> int:
    import time

    from bvhtune.bvh.build import build_bvh
    from bvhtune.bvh.flat import bvh_stats

    vertices, triangles = _load_mesh(args.mesh, args.subdivide)
    config = _config(args.config)
    build_bvh(vertices, triangles, config)  # warm-up (JIT, Embree's thread pool)
    start = time.perf_counter()
    bvh = build_bvh(vertices, triangles, config)
    elapsed = time.perf_counter() - start
    print(json.dumps({"triangles": len(triangles), "config": config.to_dict(), "build_s": elapsed,
                      **bvh_stats(bvh)}, indent=2))
    return 0


def register(subparsers) -> None:
    """Add this stage's sub-commands to the ``bvhtune`` parser."""
    p = subparsers.add_parser(
        "bench-trace", help="rays/s and build time of the tuned BVH against Embree's own, same run")
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--mesh", help="mesh file (anything trimesh reads)")
    source.add_argument("--scene", help="scene file (scenes/*.yaml): its own triangles")
    p.add_argument("--subdivide", type=arguments.non_negative_int, default=0,
                   help="midpoint-subdivide the mesh K times (x4 triangles each)")
    p.add_argument("--rays", type=arguments.positive_int, default=100_000)
    p.add_argument("--threads", type=arguments.positive_int, default=1)
    p.add_argument("--seed", type=arguments.non_negative_int, default=0)
    p.add_argument("--repeats", type=arguments.positive_int, default=5)
    p.add_argument("--config", help="Table 1 configuration as JSON (default: recommended)")
    p.add_argument("--compact-json", action="store_true", help="print the JSON on one line")
    p.set_defaults(func=_bench_trace)

    p = subparsers.add_parser("bvh-info", help="build a BVH and print its structure")
    p.add_argument("--mesh", required=True)
    p.add_argument("--subdivide", type=arguments.non_negative_int, default=0)
    p.add_argument("--config", help="Table 1 configuration as JSON (default: recommended)")
    p.set_defaults(func=_bvh_info)
