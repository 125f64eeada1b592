"""Usage: split_rays.py SCENE.yaml[,SCENE.yaml...] [CONFIG-JSON]

Closest-hit and shadow rays of one frame timed apart: ours (trace_closest / trace_any) over
embreex (rtcIntersect1 / rtcOccluded1), one thread, 9 interleaved rounds, process CPU time."""
import sys, time, statistics as st, numpy as np, numba, json
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh
from bvhtune.scene.loader import load_scene
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.traverse import trace_any, trace_closest
from bvhtune.render.bench import record_frame_rays
from bvhtune.render.preview import first_camera
from bvhtune.render.session import RenderSession
from bvhtune.bvh.gc_pause import timed
numba.set_num_threads(1)
cfg = BuildConfig.from_dict(json.loads(sys.argv[2]) if len(sys.argv) > 2 else {})
for path in sys.argv[1].split(","):
    scene = load_scene(path)
    s = RenderSession(scene, 128, 128, max_bounces=3, seed=0, threads=1)
    cam = first_camera(scene)
    bvh, _ = s.build(cfg)
    rays = record_frame_rays(s, bvh, cam)
    c, sh = rays["closest"], rays["shadow"]
    o32 = rays["origins"].astype(np.float32); d32 = rays["directions"].astype(np.float32)
    es = rtcore_scene.EmbreeScene()
    TriangleMesh(es, np.ascontiguousarray(scene.vertices[scene.triangles], np.float32))
    oc, dc, os_, ds, tm = o32[c], d32[c], o32[sh], d32[sh], rays["tmax"][sh].astype(np.float32)
    oc64, dc64, os64, ds64, tm64 = rays["origins"][c], rays["directions"][c], rays["origins"][sh], rays["directions"][sh], rays["tmax"][sh]
    R = {"emb_c": lambda: es.run(oc, dc, query="INTERSECT", output=1),
         "our_c": lambda: trace_closest(bvh, oc64, dc64),
         "emb_s": lambda: es.run(os_, ds, dists=tm, query="OCCLUDED"),
         "our_s": lambda: trace_any(bvh, os64, ds64, tmax=tm64)}
    for f in R.values(): f()
    T = {k: [] for k in R}
    names = list(R)
    for rep in range(9):
        for k in names[rep % 4:] + names[:rep % 4]:
            _, (t,) = timed(R[k], (time.process_time,))
            T[k].append(t)
    m = {k: st.median(v) for k, v in T.items()}
    nc, ns = int(c.sum()), int(sh.sum())
    oc_ = trace_any(bvh, os64, ds64, tmax=tm64)
    print(f"{scene.name:16s} closest {nc:6d} rays: ratio {m['emb_c']/m['our_c']:.2f} ({1e9*m['our_c']/nc:.0f} vs {1e9*m['emb_c']/nc:.0f} ns/ray)   "
          f"shadow {ns:6d}: ratio {m['emb_s']/m['our_s']:.2f} ({1e9*m['our_s']/ns:.0f} vs {1e9*m['emb_s']/ns:.0f} ns/ray), occluded {oc_['hit'].mean():.2f}, visits/ray {oc_['node_visits']/ns:.1f}")
