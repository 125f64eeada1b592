import time, collections
from numba.core import event as ev
stack = []; excl = collections.defaultdict(float); cnt = collections.Counter()
class L(ev.Listener):
    def on_start(self, e):
        now = time.perf_counter()
        if stack: excl[stack[-1][0]] += now - stack[-1][1]
        name = e.data["dispatcher"].py_func.__qualname__ if e.data and "dispatcher" in e.data else "?"
        stack.append([name, now])
    def on_end(self, e):
        now = time.perf_counter(); name, t = stack.pop(); excl[name] += now - t; cnt[name] += 1
        if stack: stack[-1][1] = now
ev.register("numba:compile", L())
from bvhtune.scene.loader import load_scene
from bvhtune.render.session import RenderSession
scene = load_scene("scenes/car.yaml", detail=0.3)
t=time.perf_counter(); s = RenderSession(scene, 64, 48); print("session", round(time.perf_counter()-t,1))
for k in sorted(excl, key=excl.get, reverse=True)[:15]: print(f"{excl[k]:7.2f} s {cnt[k]:3d}x {k}")
