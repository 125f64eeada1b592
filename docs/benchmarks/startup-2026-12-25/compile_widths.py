"""Usage: compile_widths.py SCENE   (run with NUMBA_CACHE_DIR set to an empty folder)

The render session's warm-up in a fresh install, task by task (one specialisation of the
render kernel per branching factor), then numba's own timers of every compiled dispatcher of
the integrator: ``compiler_lock`` is the whole compile (callees included), ``llvm_lock`` the
part inside LLVM."""
import os
import sys
import time

if not os.environ.get("NUMBA_CACHE_DIR"):
    sys.exit("set NUMBA_CACHE_DIR to an empty folder: this measures a fresh compile")
import bvhtune.render.session as session_module  # noqa: E402
from bvhtune.render import integrator  # noqa: E402
from bvhtune.scene import load_scene  # noqa: E402
from bvhtune.tune.store import MeasurementSettings  # noqa: E402


def tasks_in_order(tasks, prefix, optional=frozenset()):
    for key, call in tasks:
        start = time.perf_counter()
        call()
        print(f"task {key}: {time.perf_counter() - start:.2f} s", flush=True)
    return []


session_module.compile_in_turns = tasks_in_order
scene = load_scene(f"scenes/{sys.argv[1]}.yaml", detail=0.3)
start = time.perf_counter()
MeasurementSettings(width=64, height=48, max_bounces=3, detail=0.3).session(scene)
print(f"session {time.perf_counter() - start:.2f} s")
rows = []
for name in dir(integrator):
    dispatcher = getattr(integrator, name)
    for cres in getattr(dispatcher, "overloads", {}).values():
        timers = (getattr(cres, "metadata", None) or {}).get("timers", {})
        if timers:
            rows.append((timers.get("compiler_lock", 0.0), timers.get("llvm_lock", 0.0), name))
for whole, llvm, name in sorted(rows):
    print(f"{name:40s} compile {whole:6.2f} s  llvm {llvm:6.2f} s")
