import time, collections
from numba.core import event as ev
tot = collections.defaultdict(float); starts = {}
class L(ev.Listener):
    def on_start(self, e): starts[(e.kind, id(e.data) if e.data is not None else 0)] = time.perf_counter(); self.depth = getattr(self,'depth',{}); self.depth[e.kind]=self.depth.get(e.kind,0)+1
    def on_end(self, e):
        k=(e.kind, id(e.data) if e.data is not None else 0); self.depth[e.kind]-=1
        if self.depth[e.kind]==0 and k in starts: tot[e.kind]+=time.perf_counter()-starts.pop(k)
l = L()
for kind in ["numba:compile", "numba:llvm_lock", "numba:compiler_lock"]: ev.register(kind, l)
t0=time.perf_counter()
from bvhtune.scene.loader import load_scene
from bvhtune.render.session import RenderSession
scene = load_scene("scenes/car.yaml", detail=0.3)
t1=time.perf_counter()
s = RenderSession(scene, 64, 48)
t2=time.perf_counter()
print(f"import+load {t1-t0:.1f} session {t2-t1:.1f} compile_s {s.compile_s:.1f}", dict(tot))
