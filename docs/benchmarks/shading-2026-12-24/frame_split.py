"""A frame's time split into traversal and shading, at one thread.

    .venv/bin/python docs/benchmarks/shading-2026-12-24/frame_split.py INTEGRATOR.py

For every scene's first camera (128 x 128, 1 spp, 3 bounces, Table 1's recommended tree):

* ``frame``: the integrator copy's frame;
* ``replay``: the frame's recorded rays, in the order the paths cast them, through the same
  single-ray kernels the frame calls (``ray_closest_hit_masked_view`` /
  ``ray_any_hit_masked_view`` on one ``bvh_view``), nothing else;
* ``shade``: the frame with every traversal call replaced by a read of the replay's answer
  (copies.shade_only), i.e. camera rays, sampling, materials, lights and film alone; its
  image must equal the frame's (checked).

15 interleaved rounds, thread CPU time, medians.  frame ~ replay + shade says the split holds.
"""
import os
import sys
import tempfile
import time
import importlib

import numba
import numpy as np
from numba import njit

numba.set_num_threads(1)
sys.path.insert(0, os.path.dirname(__file__))
from copies import first_frames, make_copy, shade_only  # noqa: E402

from bvhtune.bvh.traverse import (bvh_view, ray_any_hit_masked_view,  # noqa: E402
                                   ray_closest_hit_masked_view)
from bvhtune.render.integrator import rays_per_path  # noqa: E402

here = tempfile.mkdtemp(prefix="frame_split_")
text = open(sys.argv[1]).read()
make_copy(text, "integ_frame", here)
make_copy(shade_only(text), "integ_shade", here)
frame_mod = importlib.import_module("integ_frame")
shade_mod = importlib.import_module("integ_shade")


@njit
def replay(bvh, rays, kind, answers, counters):
    view = bvh_view(bvh)
    for i in range(rays.shape[0]):
        o, d = rays[i, 0:3], rays[i, 3:6]
        if kind[i] == 0:
            t, prim, u, v = ray_closest_hit_masked_view(view, None, o[0], o[1], o[2], d[0], d[1],
                                                        d[2], rays[i, 6], rays[i, 7], counters)
            answers[i, 0], answers[i, 1], answers[i, 2], answers[i, 3] = t, prim, u, v
        elif kind[i] == 1:
            hit = ray_any_hit_masked_view(view, None, o[0], o[1], o[2], d[0], d[1], d[2],
                                          rays[i, 6], rays[i, 7], counters)
            answers[i, 0] = 1.0 if hit else 0.0


print(f"load {os.getloadavg()}")
for name, scene, s, bvh, cam in first_frames():
    n = 128 * 128 * rays_per_path(3)
    rays, kind = np.empty((n, 8)), np.empty(n, np.int8)
    answers, counters = np.zeros((n, 8)), np.zeros(2, np.int64)

    def call(m, record):
        img, tc = np.zeros_like(s._image), np.zeros_like(s._tile_counters)
        m.render_frame(bvh, s.materials, s.lights, s.triangle_material, cam, 128, 128, seed=0,
                       frame=0, max_bounces=3, mode=s._mode_code, scene_scale=s.scene_scale,
                       image=img, tile_counters=tc, record=record, **s._texture_arguments())
        return img
    image = call(frame_mod, (rays, kind))
    replay(bvh, rays, kind, answers, counters)
    runs = {"frame": lambda: call(frame_mod, None),
            "replay": lambda: replay(bvh, rays, kind, answers, counters),
            "shade": lambda: call(shade_mod, (answers, np.empty(n, np.int8)))}
    assert np.array_equal(runs["shade"](), image) and np.array_equal(runs["frame"](), image)
    times = {k: [] for k in runs}
    keys = list(runs)
    for rep in range(15):
        for k in keys[rep % 3:] + keys[:rep % 3]:
            t = time.thread_time(); runs[k](); times[k].append(time.thread_time() - t)
    m = {k: np.median(v) * 1e3 for k, v in times.items()}
    rays_cast = int((kind >= 0).sum())
    print(f"{name:15s} rays {rays_cast:6d}  frame {m['frame']:5.1f} ms  replay {m['replay']:5.1f}"
          f"  shade {m['shade']:5.1f}  (replay + shade {m['replay'] + m['shade']:5.1f}; shading "
          f"{m['shade'] / (m['replay'] + m['shade']):.2f} of it, "
          f"{m['shade'] * 1e6 / rays_cast:.0f} ns per ray)", flush=True)
