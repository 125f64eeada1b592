"""Frames through the same compiled renderer, BFS vs DFS node layout, one process."""
import sys, time, json, hashlib
import numpy as np
from bvhtune.scene.loader import load_scene
from bvhtune.bvh import build as B
from bvhtune.bvh.config import BuildConfig
from bvhtune.render.session import RenderSession
from bvhtune.render.preview import first_camera
orig = B._flatten
def forced(df):
    return lambda root, cb, cr, lo, lc, pr, _df, so: orig(root, cb, cr, lo, lc, pr, df, so)
out = {}
for name in sys.argv[1:]:
    scene = load_scene(f"scenes/{name}.yaml")
    s = RenderSession(scene, 128, 128, max_bounces=3, seed=0, threads=1)
    cam = first_camera(scene)
    runs = {}
    for cname, extra in (("rec", {}), ("bvh4_leaf4", {"branchingFactor": 4, "maxLeafSize": 4}),
                         ("bvh8_leaf4", {"branchingFactor": 8, "maxLeafSize": 4})):
        cfg = BuildConfig(**{**BuildConfig().to_dict(), **extra})
        for lay in ("bfs", "dfs"):
            B._flatten = forced(lay == "dfs")
            bvh = B.build_bvh(scene.vertices, scene.triangles, cfg, threads=1)
            runs[f"{cname}|{lay}"] = bvh
    B._flatten = orig
    counts, hashes = {}, {}
    for k, bvh in runs.items():
        _, counts[k] = s.render(bvh, cam, 0); hashes[k] = hashlib.sha1(s.last_image.tobytes()).hexdigest()
    times = {k: [] for k in runs}
    names = list(runs)
    for rep in range(7):
        for k in names[rep % len(names):] + names[:rep % len(names)]:
            t = time.process_time(); s.render(runs[k], cam, 0); times[k].append(time.process_time() - t)
    med = {k: float(np.median(v)) for k, v in times.items()}
    line = [f"{name:15s} load {open('/proc/loadavg').read().split()[0]}"]
    for k in names:
        if k.endswith("|bfs"):
            c = k[:-4]
            line.append(f"{c} {med[k]*1e3:.1f}->{med[c+'|dfs']*1e3:.1f} ms x{med[k]/med[c+'|dfs']:.3f}"
                        f"{'' if counts[k]==counts[c+'|dfs'] and hashes[k]==hashes[c+'|dfs'] else ' DIFFERENT'}")
    print("  ".join(line), flush=True)
    out[name] = times
json.dump(out, open("/work/runs/layout_render.json", "w"))
