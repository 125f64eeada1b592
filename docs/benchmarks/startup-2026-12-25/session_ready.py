"""Usage: session_ready.py SCENE seq|bg

What a timing job pays before its first measurement (one process, wall time): the imports
of a render session, the scene load, the session's warm-up (every kernel loaded from numba's
cache), then the import of scipy.stats that the search's Latin hypercube needs, either after
the rest (``seq``, as the jobs do it) or in a background thread started first (``bg``)."""
import importlib
import sys
import threading
import time

t0 = time.perf_counter()
background = sys.argv[2] == "bg"
if background:
    worker = threading.Thread(target=importlib.import_module, args=("scipy.stats",), daemon=True)
    worker.start()
from bvhtune.tune.store import MeasurementSettings  # noqa: E402
import bvhtune.render.session  # noqa: E402,F401
t_import = time.perf_counter()
from bvhtune.scene import load_scene  # noqa: E402
scene = load_scene(f"scenes/{sys.argv[1]}.yaml", detail=0.3)
t_scene = time.perf_counter()
MeasurementSettings(width=64, height=48, max_bounces=3, detail=0.3).session(scene)
t_session = time.perf_counter()
if background:
    worker.join()
else:
    importlib.import_module("scipy.stats")
t_ready = time.perf_counter()
print(f"{sys.argv[1]} {sys.argv[2]} imports {t_import - t0:.3f} scene {t_scene - t_import:.3f} "
      f"session {t_session - t_scene:.3f} ready {t_ready - t0:.3f}")
