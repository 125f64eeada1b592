"""Reference-count calls numba compiled into an integrator copy's kernels.

    .venv/bin/python docs/benchmarks/shading-2026-12-24/refcounts.py INTEGRATOR.py FUNC...

Compiles the copy afresh (a temporary NUMBA_CACHE_DIR, so the optimised LLVM IR can be
inspected) on the Cornell box and prints, per function named, how many ``NRT_incref`` and
``NRT_decref`` call sites its optimised IR holds, and the argument names the increfs at its
entry take.  Each executed incref or decref is an atomic read-modify-write.
"""
import os
import re
import sys
import tempfile

os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="refcounts_cache_")
import importlib  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402

numba.set_num_threads(1)
sys.path.insert(0, os.path.dirname(__file__))
from copies import make_copy  # noqa: E402

from bvhtune.bvh.config import RECOMMENDED  # noqa: E402
from bvhtune.render.preview import first_camera  # noqa: E402
from bvhtune.render.session import RenderSession  # noqa: E402
from bvhtune.scene.loader import load_scene  # noqa: E402

make_copy(open(sys.argv[1]).read(), "integ_ir", tempfile.mkdtemp(prefix="refcounts_"))
mod = importlib.import_module("integ_ir")
scene = load_scene("scenes/cornell_box.yaml")
s = RenderSession(scene, 32, 32, max_bounces=3, seed=0, threads=1)
bvh, _ = s.build(RECOMMENDED)
img, tc = np.zeros_like(s._image), np.zeros_like(s._tile_counters)
mod.render_frame(bvh, s.materials, s.lights, s.triangle_material, s._camera(first_camera(scene)),
                 32, 32, seed=0, frame=0, max_bounces=3, mode=s._mode_code,
                 scene_scale=s.scene_scale, image=img, tile_counters=tc,
                 **s._texture_arguments())
for func in sys.argv[2:]:
    ir = next(iter(getattr(mod, func).inspect_llvm().values()))
    body = ir[ir.index("define"):]
    body = body[:body.index("\n}\n")]   # the function itself, not its callees
    args = sorted(set(re.findall(r"NRT_incref\(ptr %arg\.([a-z_]+)", body)))
    print(f"{func}: {body.count('@NRT_incref(')} incref and {body.count('@NRT_decref(')} decref "
          f"call sites; the increfs take the arguments {', '.join(args)}")
