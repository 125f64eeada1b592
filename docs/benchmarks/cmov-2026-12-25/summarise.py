"""Median ratio_1thread (renderer / embreex on the frame's own rays) per stand-in and variant
of ab.sh's output; checks that every variant has the same node-visit and triangle-test
counts (the option changes machine code, not the traversal)."""
import glob
import json
import os
import statistics as st
import sys
from collections import defaultdict

tag = sys.argv[1]
out = os.environ.get("OUT", "/tmp/cmov-ab")
runs = defaultdict(lambda: defaultdict(list))
for path in sorted(glob.glob(f"{out}/{tag}_r*_v*.json")):
    variant = path.rsplit("_v", 1)[1][0]
    for s in json.load(open(path))["scenes"]:
        runs[s["scene"]][variant].append(s)
print(f"{'scene':16s} ratio v0 / v1 / v2 (medians)   v1/v0  v2/v0   traversal alone v0 v1 v2")
gains, controls = [], []
for scene, by in runs.items():
    assert len({(s["node_visits"], s["triangle_tests"]) for v in by for s in by[v]}) == 1, scene
    r = {v: st.median(s["ratio_1thread"] for s in by[v]) for v in by}
    t = {v: st.median(s["traversal_ratio_1thread"] for s in by[v]) for v in by}
    gains.append(r["1"] / r["0"])
    if "2" in r:
        controls.append(r["2"] / r["0"])
    print(f"{scene:16s} {r['0']:.3f} / {r['1']:.3f} / {r.get('2', float('nan')):.3f}"
          f"   {r['1'] / r['0']:.3f}  {r.get('2', float('nan')) / r['0']:.3f}"
          f"   {t['0']:.2f} {t['1']:.2f} {t.get('2', float('nan')):.2f}")
print(f"median over stand-ins: v1/v0 {st.median(gains):.3f}"
      + (f", control v2/v0 {st.median(controls):.3f}" if controls else ""))
