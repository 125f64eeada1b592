"""``bench-render``: frame time of the §3.1 path tracer, and its rays against Embree's.

For one scene at the tuner's setting (128 x 128, one sample per pixel, three bounces, the
recommended configuration, the scene's first camera) this measures, in one process:

* the frame time (the parallel tile kernel, median of repeats, raw repeats kept) with all
  threads and with one thread, and the build time;
* the renderer's rays per second: rays cast by the frame (camera, bounce and shadow rays)
  divided by the frame time, shading and sampling included;
* Embree (embreex ``EmbreeScene.run``: one thread, ``rtcIntersect1`` / ``rtcOccluded1``
  per ray) intersecting exactly the rays the frame cast, recorded during a frame, closest
  hits for path rays and occlusion for shadow rays;
* our traversal alone on the same rays (``trace_closest`` / ``trace_any``, one thread),
  which separates traversal speed from shading cost;
* how often Embree's answer differs from ours on those rays (float32 vs float64 edge
  cases), as a sanity check that the same work is compared.

JIT compilation and warm-up happen before any timing (the RenderSession constructor, and
one untimed run of every kernel).  The one-thread comparisons (the frame, Embree, our
traversal) are interleaved in rounds, in a rotated order each round, and timed by this
process's CPU time (``time.process_time``: one thread each side, so other processes' time
slices on the shared machine are not counted); medians are quoted, raw repeats kept, wall
times too.  Each call is also made a second time at once (``*_warm``: its data still in the
caches), as ``bench-trace`` does: in the rounds every call follows another runner's, and a
cold call is slower by different amounts for Embree and for us (docs/bvh.md, "Cold and warm
caches").
"""

from __future__ import annotations

import statistics
import time

import numba
import numpy as np

from bvhtune.bvh.gc_pause import timed
from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.bvh.traverse import trace_any, trace_closest

from .integrator import RAY_CLOSEST, RAY_SHADOW, rays_per_path
from .preview import first_camera
from .session import RenderSession

__all__ = ["record_frame_rays", "bench_render"]


def record_frame_rays(session: RenderSession, bvh, camera, frame: int = 0) -> dict:
    """Every ray one frame casts: ``origins``, ``directions`` (N, 3), ``tmax`` (N,) and
    ``shadow`` (bool (N,)) in the order the paths cast them."""
    n = session.width * session.height * rays_per_path(session.max_bounces)
    rays = np.empty((n, 8), np.float64)
    kind = np.empty(n, np.int8)
    session.render(bvh, camera, frame, record=(rays, kind))
    used = kind >= 0
    rays, kind = rays[used], kind[used]
    return {"origins": rays[:, 0:3].copy(), "directions": rays[:, 3:6].copy(),
            "tmin": rays[:, 6].copy(), "tmax": rays[:, 7].copy(),
            "shadow": kind == RAY_SHADOW, "closest": kind == RAY_CLOSEST}


def _median(values) -> float:
    return float(statistics.median(values))


def bench_render(scene, config: BuildConfig = RECOMMENDED, *, width: int = 128,
                 height: int = 128, max_bounces: int = 3, seed: int = 0, repeats: int = 5,
                 threads: int | None = None, camera=None) -> dict:
    """Benchmark record (JSON-ready) for one scene; see the module docstring."""
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    camera = camera if camera is not None else first_camera(scene)
    all_threads = threads or numba.config.NUMBA_NUM_THREADS
    session = RenderSession(scene, width, height, max_bounces=max_bounces, seed=seed,
                            threads=all_threads)
    measured = session.measure(config, camera, frame=0, repeats=repeats)
    single = RenderSession(scene, width, height, max_bounces=max_bounces, seed=seed, threads=1)
    measured_1 = single.measure(config, camera, frame=0, repeats=repeats)

    bvh, _ = session.build(config)
    rays = record_frame_rays(session, bvh, camera)
    if len(rays["origins"]) != measured.rays:
        raise RuntimeError("the recorded frame cast a different number of rays than measured")
    closest, shadow = rays["closest"], rays["shadow"]
    o32 = rays["origins"].astype(np.float32)
    d32 = rays["directions"].astype(np.float32)
    tmax32 = rays["tmax"][shadow].astype(np.float32)

    embree_scene = rtcore_scene.EmbreeScene()
    TriangleMesh(embree_scene, np.ascontiguousarray(scene.vertices[scene.triangles], np.float32))
    oc, dc, os_, ds = o32[closest], d32[closest], o32[shadow], d32[shadow]

    def embree_run():
        hits = embree_scene.run(oc, dc, query="INTERSECT", output=1)
        occluded = embree_scene.run(os_, ds, dists=tmax32, query="OCCLUDED") if len(os_) \
            else np.zeros(0, np.int32)
        return hits, occluded

    def ours_run():
        hits = trace_closest(bvh, rays["origins"][closest], rays["directions"][closest])
        occluded = trace_any(bvh, rays["origins"][shadow], rays["directions"][shadow],
                             tmax=rays["tmax"][shadow])
        return hits, occluded

    bvh_1, _ = single.build(config)

    def frame_run():
        return single.render(bvh_1, camera, 0)

    runners = {"frame": frame_run, "embree": embree_run, "traversal": ours_run}
    clocks = (time.process_time, time.perf_counter)
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        results = {name: run() for name, run in runners.items()}  # warm-up
        cpu = {name: [] for name in runners}
        wall = {name: [] for name in runners}
        cpu_warm = {name: [] for name in runners}
        wall_warm = {name: [] for name in runners}
        names = list(runners)
        for rep in range(repeats):
            for name in names[rep % len(names):] + names[:rep % len(names)]:
                numba.set_num_threads(1)
                for cpu_s, wall_s in ((cpu, wall), (cpu_warm, wall_warm)):  # cold, then warm
                    results[name], (c, w) = timed(runners[name], clocks)
                    cpu_s[name].append(c)
                    wall_s[name].append(w)
    finally:
        numba.set_num_threads(previous)
    ref_hits, ref_occluded = results["embree"]
    our_hits, our_occluded = results["traversal"]
    embree_s, ours_s = wall["embree"], wall["traversal"]

    ref_prim = np.asarray(ref_hits["primID"]).astype(np.int64)
    ref_prim[ref_prim == 2**32 - 1] = -1
    prim_mismatch = float(np.mean(ref_prim != our_hits["prim"])) if closest.any() else 0.0
    occ_ref = np.asarray(ref_occluded) != -1
    occ_mismatch = float(np.mean(occ_ref != our_occluded["hit"])) if shadow.any() else 0.0

    n_rays = measured.rays
    frame_s, frame_1_s = measured.render_s, measured_1.render_s
    embree_med, ours_med = _median(embree_s), _median(ours_s)
    return {
        "scene": scene.name,
        "triangles": scene.num_triangles,
        "width": width,
        "height": height,
        "spp": 1,
        "max_bounces": max_bounces,
        "config": config.to_dict(),
        "camera": {"position": list(map(float, camera.position)),
                   "target": list(map(float, camera.target)),
                   "vertical_fov": float(camera.vertical_fov)},
        "threads": all_threads,
        "build_s": measured.build_s,
        "frame_s": frame_s,
        "frame_s_1thread": frame_1_s,
        "rays": n_rays,
        "shadow_rays": int(shadow.sum()),
        "node_visits": measured.node_visits,
        "triangle_tests": measured.triangle_tests,
        "renderer_mrays_per_s": n_rays / frame_s / 1e6,
        "renderer_mrays_per_s_1thread": n_rays / frame_1_s / 1e6,
        "embree_mrays_per_s_1thread": n_rays / embree_med / 1e6,
        "traversal_mrays_per_s_1thread": n_rays / ours_med / 1e6,
        "ratio_1thread": _median(cpu["embree"]) / _median(cpu["frame"]),
        "ratio": embree_med / frame_s,
        "traversal_ratio_1thread": _median(cpu["embree"]) / _median(cpu["traversal"]),
        "ratio_1thread_warm": _median(cpu_warm["embree"]) / _median(cpu_warm["frame"]),
        "traversal_ratio_1thread_warm": (_median(cpu_warm["embree"])
                                         / _median(cpu_warm["traversal"])),
        "clock_1thread": "process CPU time, interleaved rounds (raw wall times kept)",
        "renderer_mrays_per_s_1thread_cpu": n_rays / _median(cpu["frame"]) / 1e6,
        "embree_mrays_per_s_1thread_cpu": n_rays / _median(cpu["embree"]) / 1e6,
        "traversal_mrays_per_s_1thread_cpu": n_rays / _median(cpu["traversal"]) / 1e6,
        "closest_mismatch_fraction": prim_mismatch,
        "shadow_mismatch_fraction": occ_mismatch,
        "raw_seconds": {"build": measured.build_repeats, "frame": measured.render_repeats,
                        "frame_1thread": measured_1.render_repeats, "embree": embree_s,
                        "traversal": ours_s, "cpu_1thread": cpu, "wall_1thread": wall,
                        "cpu_1thread_warm": cpu_warm, "wall_1thread_warm": wall_warm},
    }
