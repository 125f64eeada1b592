"""Issue 12, 2026-12-21: the compile time of each render of the render session's warm-up.

Run from the repository root with an empty cache, so that everything compiles::

    rm -rf /tmp/nbcache && NUMBA_CACHE_DIR=/tmp/nbcache .venv/bin/python \
        docs/benchmarks/traversal-2026-12-21/compile_times.py scenes/fireplace_room.yaml 0.3

Replays RenderSession._warm_up step by step (the same builds and renders) and prints the wall
time of each; the first render of a width is its compile.
"""
import time, sys, numpy as np
t0 = time.perf_counter()
from bvhtune.scene.loader import load_scene
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig, RECOMMENDED
from bvhtune.render import session as S
from bvhtune.render.integrator import render_frame
tile_count = S.tile_count
print(f"imports {time.perf_counter() - t0:.1f} s", flush=True)
scene = load_scene(sys.argv[1], detail=float(sys.argv[2]) if len(sys.argv) > 2 else None)
def timed_warm_up(self):
    self._use_threads()
    few = self.scene.triangles[:S._WARMUP_TRIANGLES]
    trees = []
    for config in S._WARMUP_CONFIGS + (RECOMMENDED,):
        t = time.perf_counter()
        tris = few if config is not RECOMMENDED else self.scene.triangles
        trees.append(build_bvh(self.scene.vertices, tris, config, threads=self.threads))
        print(f"build {config.to_dict() if hasattr(config, 'to_dict') else config} {time.perf_counter() - t:.1f} s", flush=True)
    size = S._WARMUP_SIZE
    cam = np.array([0, 0, 0, 0, 0, -1, 1, 0, 0, 0, 1, 0], np.float64)
    image = np.zeros((size, size, 3)); counters = np.zeros((tile_count(size, size), S.N_COUNTERS), np.int64)
    n = size * size * S.rays_per_path(self.max_bounces)
    record = (np.empty((n, 8)), np.empty(n, np.int8))
    for bvh, rec in [(tree, None) for tree in trees] + [(trees[-1], record)]:
        t = time.perf_counter()
        render_frame(bvh, self.materials, self.lights, self.triangle_material, cam, size, size, seed=0, frame=0,
                     max_bounces=self.max_bounces, mode=self._mode_code, scene_scale=self.scene_scale, image=image,
                     tile_counters=counters, record=rec, **self._texture_arguments())
        print(f"render width {bvh.width} record {rec is not None}: {time.perf_counter() - t:.1f} s", flush=True)
S.RenderSession._warm_up = timed_warm_up
t = time.perf_counter()
s = S.RenderSession(scene, 64, 48)
print(f"session total {time.perf_counter() - t:.1f} s, compile_s {s.compile_s:.1f}")
