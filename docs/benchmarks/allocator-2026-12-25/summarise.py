"""Summarise state_ab.jsonl: per scene and version, the medians (first of each series left
out) of build and render time before and after the large build, their ratio after / before,
and the page faults per measurement."""
import json
import statistics
import sys
from collections import defaultdict

rows = [json.loads(line) for line in open(sys.argv[1])]
cells = defaultdict(list)
for r in rows:
    d = r["data"]
    med = {}
    for part in ("before", "after"):
        s = d[part][1:]
        med[part] = {k: statistics.median(m[k] for m in s) for k in ("build_s", "render_s", "faults")}
    cells[(r["scene"], r["version"])].append(med)
print("| scene | version | rounds | build before [ms] | build after [ms] | after / before (per round) | faults before / after | render after / before |")
print("|---|---|---|---|---|---|---|---|")
for (scene, version), meds in sorted(cells.items()):
    ratios = [m["after"]["build_s"] / m["before"]["build_s"] for m in meds]
    rr = [m["after"]["render_s"] / m["before"]["render_s"] for m in meds]
    print(f"| {scene} | {version} | {len(meds)} | "
          f"{1e3 * statistics.median(m['before']['build_s'] for m in meds):.1f} | "
          f"{1e3 * statistics.median(m['after']['build_s'] for m in meds):.1f} | "
          f"{statistics.median(ratios):.2f} ({', '.join(f'{x:.2f}' for x in ratios)}) | "
          f"{statistics.median(m['before']['faults'] for m in meds):.0f} / "
          f"{statistics.median(m['after']['faults'] for m in meds):.0f} | "
          f"{statistics.median(rr):.2f} |")
