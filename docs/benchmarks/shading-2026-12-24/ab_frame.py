"""Two versions of the integrator against each other: frame time in one process.

    .venv/bin/python docs/benchmarks/shading-2026-12-24/ab_frame.py OLD.py NEW.py [THREADS]

e.g. ``OLD.py`` from ``git show 7b26da6:src/bvhtune/render/integrator.py > /tmp/old.py`` and
``NEW.py`` the working tree's ``src/bvhtune/render/integrator.py``.  Each version is loaded
twice (a1, a2 = OLD; b1, b2 = NEW), so the spread between identical copies is printed beside
the difference.  Every scene's first camera, 128 x 128, 1 spp, 3 bounces, Table 1's
recommended tree (or the configuration in the environment variable ``CFG``, JSON, e.g.
``CFG='{"branchingFactor": 8, "maxLeafSize": 4}'``), each scene file's detail (or ``DETAIL``,
e.g. ``DETAIL=paper``); 15 interleaved rounds (``ROUNDS``)
in a rotated order, each frame timed right after another copy's frame (cold) and again at
once (warm); thread CPU time at one thread, wall time otherwise.  Every copy must give the
first copy's image and counters bit for bit (checked).  Printed: OLD a1's median time over
each other copy's (> 1: faster than a1).
"""
import os
import sys
import tempfile
import time
import importlib
import json

import numba
import numpy as np

threads = int(sys.argv[3]) if len(sys.argv) > 3 else 1
numba.set_num_threads(threads)
sys.path.insert(0, os.path.dirname(__file__))
from copies import first_frames, make_copy  # noqa: E402

from bvhtune.bvh.config import BuildConfig  # noqa: E402

# DETAIL: the stand-ins' detail ("paper", or a number; default: each scene file's own)
detail = os.environ.get("DETAIL") or None
if detail is not None and detail != "paper":
    detail = float(detail)
here = tempfile.mkdtemp(prefix="ab_frame_")
names = []
for path, tag in ((sys.argv[1], "a"), (sys.argv[2], "b")):
    for k in (1, 2):
        make_copy(open(path).read(), f"integ_{tag}{k}", here)
        names.append(f"integ_{tag}{k}")
names = [names[0], names[2], names[1], names[3]]   # a1, b1, a2, b2
mods = {n: importlib.import_module(n) for n in names}
clock = time.thread_time if threads == 1 else time.perf_counter
print(f"threads {threads}, clock {clock.__name__}; load {os.getloadavg()}")
config = BuildConfig(**json.loads(os.environ["CFG"])) if "CFG" in os.environ else None
for name, scene, s, bvh, cam in first_frames(threads, config, detail):

    def run(m):
        img, tc = np.zeros_like(s._image), np.zeros_like(s._tile_counters)
        m.render_frame(bvh, s.materials, s.lights, s.triangle_material, cam, 128, 128, seed=0,
                       frame=0, max_bounces=3, mode=s._mode_code, scene_scale=s.scene_scale,
                       image=img, tile_counters=tc, **s._texture_arguments())
        return img, tc
    ref = run(mods[names[0]])
    for n in names[1:]:
        img, tc = run(mods[n])
        assert np.array_equal(img, ref[0]) and np.array_equal(tc, ref[1]), (name, n)
    cold = {n: [] for n in names}
    warm = {n: [] for n in names}
    for rep in range(int(os.environ.get("ROUNDS", "15"))):
        for n in names[rep % 4:] + names[:rep % 4]:
            t = clock(); run(mods[n]); cold[n].append(clock() - t)
            t = clock(); run(mods[n]); warm[n].append(clock() - t)
    mc = {n: np.median(x) for n, x in cold.items()}
    mw = {n: np.median(x) for n, x in warm.items()}
    a1 = names[0]
    print(f"{name:15s} a1 {mc[a1] * 1e3:5.1f} ms  " + "  ".join(
        f"{n[-2:]} cold {mc[a1] / mc[n]:.3f} warm {mw[a1] / mw[n]:.3f}" for n in names[1:]),
        flush=True)
