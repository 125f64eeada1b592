import time, collections, sys
from numba.core import inline_closurecall as ic
tot = collections.defaultdict(float); cnt = collections.Counter(); depth = [0]
orig = ic.InlineWorker.inline_function
def timed(self, caller_ir, block, i, function, arg_typs=None):
    t = time.perf_counter(); depth[0] += 1
    try: return orig(self, caller_ir, block, i, function, arg_typs)
    finally:
        depth[0] -= 1; dt = time.perf_counter() - t
        name = getattr(function, "__qualname__", str(function)); tot[(name, depth[0])] += dt; cnt[(name, depth[0])] += 1
ic.InlineWorker.inline_function = timed
origir = ic.InlineWorker.inline_ir
from bvhtune.scene.loader import load_scene
from bvhtune.render.session import RenderSession
scene = load_scene("scenes/car.yaml", detail=0.3)
t=time.perf_counter(); s = RenderSession(scene, 64, 48); print("session", time.perf_counter()-t)
for k in sorted(tot, key=tot.get, reverse=True)[:30]: print(f"{tot[k]:7.2f} s {cnt[k]:4d}x depth {k[1]} {k[0]}")
print("top-level total", sum(v for k, v in tot.items() if k[1] == 0))
