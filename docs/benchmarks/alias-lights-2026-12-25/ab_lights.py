"""The light selection by binary search of a CDF (OLD) against the alias table (NEW): frame
time in one process.

    .venv/bin/python docs/benchmarks/alias-lights-2026-12-25/ab_lights.py OLD_COMMIT

OLD_COMMIT's ``render/sampling.py``, ``render/lights.py`` and ``render/integrator.py`` are
loaded as modules beside the working tree's, twice each version (a1, a2 = OLD; b1, b2 =
NEW), as ``../shading-2026-12-24/ab_frame.py`` does for the integrator alone.  Every
stand-in's first camera, 128 x 128, 1 spp, 3 bounces, Table 1's recommended tree, one
thread, thread CPU time; 15 interleaved rounds (``ROUNDS``), each frame timed right after
another copy's (cold) and again at once (warm).  The two versions pick other light
triangles for the same random number, so only the copies of one version are checked to
give the same image and counters bit for bit.  The rays cast are printed for both (OLD /
NEW): they can differ in the shadow rays only.  Printed: a1's median over each copy's
(> 1: faster than a1).
"""
import importlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

numba.set_num_threads(1)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shading-2026-12-24"))
from copies import absolute, first_frames, make_copy  # noqa: E402

from bvhtune.render.integrator import COUNTER_RAYS  # noqa: E402

old = sys.argv[1]
here = tempfile.mkdtemp(prefix="ab_lights_")
sys.path.insert(0, here)
repo = Path(__file__).resolve().parents[3]


def show(path):
    return subprocess.run(["git", "show", f"{old}:{path}"], cwd=repo, check=True,
                          capture_output=True, text=True).stdout


names = []
for k in (1, 2):
    # OLD: its own sampling and lights modules under other names
    sampling = absolute(show("src/bvhtune/render/sampling.py"))
    lights = absolute(show("src/bvhtune/render/lights.py")).replace(
        "from bvhtune.render.sampling import", f"from old_sampling{k} import")
    integrator = absolute(show("src/bvhtune/render/integrator.py")).replace(
        "from bvhtune.render.lights import", f"from old_lights{k} import").replace(
        "from bvhtune.render.sampling import", f"from old_sampling{k} import")
    Path(here, f"old_sampling{k}.py").write_text(sampling)
    Path(here, f"old_lights{k}.py").write_text(lights)
    Path(here, f"integ_a{k}.py").write_text(integrator)
    make_copy((repo / "src/bvhtune/render/integrator.py").read_text(), f"integ_b{k}", here)
names = ["integ_a1", "integ_b1", "integ_a2", "integ_b2"]
mods = {n: importlib.import_module(n) for n in names}
old_lights = {n: importlib.import_module(f"old_lights{n[-1]}") for n in names if "_a" in n}
clock = time.thread_time
print(f"OLD {old}; threads 1, clock thread_time; load {os.getloadavg()}")
for name, scene, s, bvh, cam in first_frames():
    tables = {n: (old_lights[n].build_light_table(scene.vertices, scene.triangles,
                                                  scene.triangle_material, s.materials,
                                                  scene.environment)
                  if n in old_lights else s.lights) for n in names}

    def run(n):
        img, tc = np.zeros_like(s._image), np.zeros_like(s._tile_counters)
        mods[n].render_frame(bvh, s.materials, tables[n], s.triangle_material, cam, 128, 128,
                             seed=0, frame=0, max_bounces=3, mode=s._mode_code,
                             scene_scale=s.scene_scale, image=img, tile_counters=tc,
                             **s._texture_arguments())
        return img, tc
    results = {n: run(n) for n in names}
    for a, b in (("integ_a1", "integ_a2"), ("integ_b1", "integ_b2")):
        assert np.array_equal(results[a][0], results[b][0]), (name, a, b)
        assert np.array_equal(results[a][1], results[b][1]), (name, a, b)
    n_lights = len(s.lights.triangles)
    rays = {n: int(results[n][1][:, COUNTER_RAYS].sum()) for n in ("integ_a1", "integ_b1")}
    cold = {n: [] for n in names}
    warm = {n: [] for n in names}
    for rep in range(int(os.environ.get("ROUNDS", "15"))):
        for n in names[rep % 4:] + names[:rep % 4]:
            t = clock(); run(n); cold[n].append(clock() - t)
            t = clock(); run(n); warm[n].append(clock() - t)
    mc = {n: np.median(x) for n, x in cold.items()}
    mw = {n: np.median(x) for n, x in warm.items()}
    print(f"{name:15s} lights {n_lights:5d} rays {rays['integ_a1']}/{rays['integ_b1']}  a1 "
          f"{mc['integ_a1'] * 1e3:5.1f} ms  " + "  ".join(
              f"{n[-2:]} cold {mc['integ_a1'] / mc[n]:.3f} warm {mw['integ_a1'] / mw[n]:.3f}"
              for n in names[1:]), flush=True)
