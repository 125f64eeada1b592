"""``bench-trace``: our builder and traversal against Embree's own, measured in the same run.

Speed is shown as ratios against references measured in the same process on the same rays.
The machine is shared and noisy, so:

* JIT compilation and a warm-up run of every runner happen before any timing;
* the runners (embreex robust, embreex non-robust, our kernel on the configuration's tree,
  our kernel on the embree-like tree) are interleaved in rounds, in a rotated order each
  round, so that a load change hits all of them alike;
* each call is timed by the CPU time of this process (``time.process_time``; one thread
  each side, so other processes' time slices are not counted) and by wall time; medians of
  the rounds are quoted and every raw repeat is kept.

Records:

* ``ratio``: embreex (its default scene, robust mode, ``rtcIntersect1`` per ray, one
  thread) over ``trace_closest`` on the configuration's tree (one numba thread), same rays;
  ``ratio_nonrobust`` the same against embreex's non-robust scene;
* ``kernel_ratio``: the same, with our kernel on the *embree-like* tree at the same
  branching factor (``EMBREE_LIKE``: leaves of about four triangles, as Embree's own scene
  builder makes), which separates the kernel's speed from the tree's;
* ``ratio_warm``, ``kernel_ratio_warm``: the same from a second call made at once after each
  timed one.  In the rounds every call follows another runner's data structure, which has
  pushed part of its own out of the caches; on a tree of several MB that first call is
  1.1-1.3x slower than the warm one, and by different amounts for Embree and for us
  (docs/bvh.md, "Cold and warm caches"), so both are reported;
* ``tie_fraction``: rays where we hit another triangle than Embree at the same distance
  (coplanar duplicates, shared edges), ``disagree_fraction`` every other difference (a
  different triangle or distance, or a hit against a miss); distances are the same within
  1e-4 relative plus the float32 rounding of the rays given to Embree (``compare_hits``);
* build: ``build_bvh`` (rtcBuildBVH with numba callbacks + flattening + node packing)
  against Embree's own ``rtcCommitScene`` at the same build quality, on a device with the
  same thread count, for the configuration and for the embree-like tree.

Rays (:func:`incoherent_rays`) start anywhere in the mesh's bounding box grown by a tenth of
its diagonal on every side, so that a flat mesh is not traced by rays lying in its plane.
"""

from __future__ import annotations

import time

import numpy as np

from .blas_threads import limit_blas_threads
from .build import build_bvh
from .config import BuildConfig
from .embree_api import (
    RTC_BUFFER_TYPE_INDEX,
    RTC_BUFFER_TYPE_VERTEX,
    RTC_FORMAT_FLOAT3,
    RTC_FORMAT_UINT3,
    RTC_GEOMETRY_TYPE_TRIANGLE,
    RTC_SCENE_FLAG_COMPACT,
    RTC_SCENE_FLAG_ROBUST,
    get_device,
)
from .flat import bvh_nbytes, bvh_stats
from .gc_pause import timed
from .traverse import trace_closest

__all__ = ["EMBREE_LIKE", "incoherent_rays", "embree_commit_seconds", "compare_hits",
           "bench_trace"]

#: the tree Embree's own scene builder makes (leaves of about four triangles), at any width
EMBREE_LIKE = {"sahBlockSize": 4, "minLeafSize": 4, "maxLeafSize": 16}
#: relative distance within which two hits count as at the same place (same triangle: an
#: agreement; another triangle: a tie)
TIE_RTOL = 1e-4
#: and the absolute part, in float32 units of the coordinates' magnitude: Embree is given
#: the rays in float32, which moves a ray by that much (it matters for hits just in front
#: of the origin, where a relative tolerance alone called them different)
TIE_ATOL_ULPS = 16
#: the ray origins' box is the mesh's grown by this fraction of its diagonal on every side
RAY_BOX_MARGIN = 0.1


def incoherent_rays(vertices: np.ndarray, n: int, seed: int = 0):
    """Rays from random points in the mesh's bounding box, grown by ``RAY_BOX_MARGIN`` of
    its diagonal on every side (so never all in the plane of a flat mesh), in uniformly
    random directions."""
    rng = np.random.default_rng(seed)
    lo = vertices.min(axis=0).astype(np.float64)
    hi = vertices.max(axis=0).astype(np.float64)
    margin = RAY_BOX_MARGIN * float(np.linalg.norm(hi - lo))
    if margin == 0.0:  # a single point: any positive scale
        margin = RAY_BOX_MARGIN * max(1.0, float(np.abs(lo).max()))
    lo, hi = lo - margin, hi + margin
    origins = lo + rng.random((n, 3)) * (hi - lo)
    directions = rng.normal(size=(n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return origins, directions


def embree_commit_seconds(vertices, triangles, config: BuildConfig, threads=None) -> float:
    """Wall time of Embree's own scene build (rtcCommitScene) at the configuration's quality."""
    return _embree_commit(vertices, triangles, config, threads, (time.perf_counter,))[0]


def _embree_commit(vertices, triangles, config: BuildConfig, threads, clocks) -> list:
    """rtcCommitScene at the configuration's quality and flags, timed by each of ``clocks``."""
    device = get_device(threads)
    lib = device.lib
    vertices = np.ascontiguousarray(vertices, np.float32)
    # Embree reads vertex buffers 16 bytes at a time: pad with one spare vertex
    padded = np.zeros((len(vertices) + 1, 3), np.float32)
    padded[:-1] = vertices
    indices = np.ascontiguousarray(triangles, np.uint32)
    scene = lib.rtcNewScene(device.handle)
    flags = (RTC_SCENE_FLAG_ROBUST if config.robust else 0) | (RTC_SCENE_FLAG_COMPACT if config.compact else 0)
    lib.rtcSetSceneFlags(scene, flags)
    lib.rtcSetSceneBuildQuality(scene, config.embree_quality)
    geom = lib.rtcNewGeometry(device.handle, RTC_GEOMETRY_TYPE_TRIANGLE)
    lib.rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                   padded.ctypes.data, 0, 12, len(vertices))
    lib.rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                   indices.ctypes.data, 0, 12, len(indices))
    lib.rtcSetGeometryBuildQuality(geom, config.embree_quality)
    lib.rtcCommitGeometry(geom)
    lib.rtcAttachGeometry(scene, geom)
    lib.rtcReleaseGeometry(geom)
    _, elapsed = timed(lambda: lib.rtcCommitScene(scene), clocks)  # as ours: gc paused
    lib.rtcReleaseScene(scene)
    device.raise_if_error("rtcCommitScene")
    return elapsed


def compare_hits(ours: dict, ref_prim, ref_t, scale: float = 0.0) -> dict:
    """Split the rays where our closest hit differs from Embree's into ties and the rest.

    Two distances are the same when they differ by at most ``TIE_RTOL`` relative plus
    ``TIE_ATOL_ULPS`` float32 units of ``scale`` (the largest coordinate magnitude of the
    rays' origins and the mesh).  A ray agrees when both miss, or both hit the same triangle
    at the same distance; it is a tie when both hit different triangles at the same distance;
    every other ray disagrees.
    """
    ref_prim = np.asarray(ref_prim).astype(np.int64)
    ref_prim[ref_prim == 2**32 - 1] = -1
    ref_t = np.asarray(ref_t, np.float64)
    prim = np.asarray(ours["prim"], np.int64)
    both = (prim >= 0) & (ref_prim >= 0)
    close = np.zeros(len(prim), bool)
    atol = TIE_ATOL_ULPS * 2.0**-24 * float(scale)
    close[both] = np.isclose(np.asarray(ours["t"])[both], ref_t[both], rtol=TIE_RTOL, atol=atol)
    agree = (prim == ref_prim) & (close | (prim < 0))
    tie = (prim != ref_prim) & close
    n = max(1, len(prim))
    return {"mismatch_fraction": float((~agree).sum() / n), "tie_fraction": float(tie.sum() / n),
            "disagree_fraction": float((~agree & ~tie).sum() / n),
            "hit_fraction": float((ref_prim >= 0).sum() / n)}


def bench_trace(vertices, triangles, config: BuildConfig, n_rays=100_000, threads=1, seed=0,
                repeats=5) -> dict:
    """Measure rays/s and build time of ours and Embree's; returns the JSON-ready record."""
    import numba
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    if n_rays < 1 or repeats < 1 or threads < 1:
        raise ValueError(f"n_rays, repeats and threads must be >= 1, got {n_rays}, {repeats}, "
                         f"{threads}")
    vertices = np.ascontiguousarray(vertices, np.float32)
    triangles = np.ascontiguousarray(triangles, np.int32)
    origins, directions = incoherent_rays(vertices, n_rays, seed)
    o32 = origins.astype(np.float32)
    d32 = directions.astype(np.float32)
    embree_like = BuildConfig(**{**BuildConfig().to_dict(), **EMBREE_LIKE,
                                 "branchingFactor": config.branchingFactor})
    clocks = (time.process_time, time.perf_counter)

    limit_blas_threads()  # no idle BLAS workers on the cores measured (bvh.blas_threads)
    previous_threads = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        # Warm-up: compile every kernel and touch every code path before timing
        bvh = build_bvh(vertices, triangles, config, threads=threads)
        bvh_like = build_bvh(vertices, triangles, embree_like, threads=threads)
        scenes = {}
        for robust in (True, False):
            scenes[robust] = rtcore_scene.EmbreeScene(robust=robust)
            TriangleMesh(scenes[robust], vertices[triangles])
        runners = {
            "embree_robust": lambda: scenes[True].run(o32, d32, query="INTERSECT", output=1),
            "embree_nonrobust": lambda: scenes[False].run(o32, d32, query="INTERSECT", output=1),
            "ours": lambda: trace_closest(bvh, origins, directions),
            "ours_embree_like": lambda: trace_closest(bvh_like, origins, directions),
        }
        results = {name: run() for name, run in runners.items()}
        embree_commit_seconds(vertices, triangles, config, threads)

        names = list(runners)
        cpu = {name: [] for name in names}
        wall = {name: [] for name in names}
        # each runner also at once a second time: warm, its data still in the caches, where
        # the first call follows another runner's data structure (see ``bench_trace``)
        cpu_warm = {name: [] for name in names}
        wall_warm = {name: [] for name in names}
        builds = {"build": [], "build_embree_like": [], "embree_commit": [],
                  "embree_commit_embree_like": []}
        build_wall = {name: [] for name in builds}
        for rep in range(repeats):
            for name in names[rep % len(names):] + names[:rep % len(names)]:
                results[name], (c, w) = timed(runners[name], clocks)
                cpu[name].append(c)
                wall[name].append(w)
                _, (c, w) = timed(runners[name], clocks)
                cpu_warm[name].append(c)
                wall_warm[name].append(w)
            bvh, (c, w) = timed(lambda: build_bvh(vertices, triangles, config, threads=threads),
                                 clocks)
            builds["build"].append(c)
            build_wall["build"].append(w)
            bvh_like, (c, w) = timed(
                lambda: build_bvh(vertices, triangles, embree_like, threads=threads), clocks)
            builds["build_embree_like"].append(c)
            build_wall["build_embree_like"].append(w)
            for name, cfg in (("embree_commit", config), ("embree_commit_embree_like", embree_like)):
                c, w = _embree_commit(vertices, triangles, cfg, threads, clocks)
                builds[name].append(c)
                build_wall[name].append(w)
    finally:
        numba.set_num_threads(previous_threads)

    med = {name: float(np.median(x)) for name, x in cpu.items()}
    warm = {name: float(np.median(x)) for name, x in cpu_warm.items()}
    med_build = {name: float(np.median(x)) for name, x in builds.items()}
    ref = results["embree_robust"]
    ours = results["ours"]
    scale = max(float(np.abs(origins).max()), float(np.abs(vertices).max()))
    agreement = compare_hits(ours, ref["primID"], ref["tfar"], scale)
    agreement_like = compare_hits(results["ours_embree_like"], ref["primID"], ref["tfar"], scale)
    mrays = lambda name: n_rays / med[name] / 1e6  # noqa: E731
    return {
        "triangles": int(len(triangles)),
        "rays": int(n_rays),
        "threads": int(threads),
        "config": config.to_dict(),
        "embree_like_config": embree_like.to_dict(),
        "clock": "process CPU time (medians of interleaved rounds); raw wall times kept",
        "ours_mrays_per_s": mrays("ours"),
        "ours_embree_like_mrays_per_s": mrays("ours_embree_like"),
        "embree_mrays_per_s": mrays("embree_robust"),
        "embree_nonrobust_mrays_per_s": mrays("embree_nonrobust"),
        "ratio": med["embree_robust"] / med["ours"],
        "ratio_nonrobust": med["embree_nonrobust"] / med["ours"],
        "kernel_ratio": med["embree_robust"] / med["ours_embree_like"],
        "kernel_ratio_nonrobust": med["embree_nonrobust"] / med["ours_embree_like"],
        "ratio_warm": warm["embree_robust"] / warm["ours"],
        "kernel_ratio_warm": warm["embree_robust"] / warm["ours_embree_like"],
        **agreement,
        "embree_like_disagree_fraction": agreement_like["disagree_fraction"],
        "build_s": med_build["build"],
        "build_embree_like_s": med_build["build_embree_like"],
        "embree_commit_s": med_build["embree_commit"],
        "build_ratio": med_build["build"] / med_build["embree_commit"],
        "embree_commit_embree_like_s": med_build["embree_commit_embree_like"],
        "build_ratio_embree_like": (med_build["build_embree_like"]
                                    / med_build["embree_commit_embree_like"]),
        "bvh_bytes": bvh_nbytes(bvh),
        "node_visits_per_ray": ours["node_visits"] / n_rays,
        "triangle_tests_per_ray": ours["triangle_tests"] / n_rays,
        "tree": {k: v for k, v in bvh_stats(bvh).items() if k != "leaf_size_histogram"},
        "raw_seconds": {"cpu": cpu, "wall": wall, "cpu_warm": cpu_warm, "wall_warm": wall_warm,
                        "build_cpu": builds, "build_wall": build_wall},
    }
