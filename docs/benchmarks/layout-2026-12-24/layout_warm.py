"""The layout A/B of ``layout_ab.py`` (bunny, one thread), each call timed cold (right after the
other layout's tree) and warm (the same call again at once): docs/bvh.md, "Cold and warm caches".

    .venv/bin/python docs/benchmarks/layout-2026-12-24/layout_warm.py
"""
import sys, time, numpy as np, numba
sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
import layout_ab as L
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.traverse import trace_closest
from bvhtune.bvh.bench import incoherent_rays
numba.set_num_threads(1)
v, f = L._load_mesh("scenes/meshes/bunny.obj", 1)
o, d = incoherent_rays(v, 100_000, 0)
for name in ("{}", "BVH4 leaf 4", "BVH8 leaf 4"):
    c = BuildConfig(**{**BuildConfig().to_dict(), **L.CONFIGS[name]})
    t = {lay: L._build(v, f, c, lay) for lay in ("bfs", "dfs")}
    for b in t.values(): trace_closest(b, o, d)
    warm = {lay: [] for lay in t}; cold = {lay: [] for lay in t}
    for r in range(9):
        for lay in (("bfs", "dfs") if r % 2 else ("dfs", "bfs")):
            s = time.process_time(); trace_closest(t[lay], o, d); cold[lay].append(time.process_time() - s)
            s = time.process_time(); trace_closest(t[lay], o, d); warm[lay].append(time.process_time() - s)
    m = lambda x: np.median(x)
    print(name, "dfs/bfs speed cold %.3f warm %.3f" % (m(cold["bfs"]) / m(cold["dfs"]), m(warm["bfs"]) / m(warm["dfs"])))
