#!/usr/bin/env bash
# Instruction-level profile of trace_closest on the bunny (el8: embree-like BVH8, rec: {}).
# From the repository root: bash docs/benchmarks/prefetch-2026-12-24/profile_jit.sh el8
set -euo pipefail
here="$(dirname "$0")"
perf record -q -o /tmp/perf_jit.data .venv/bin/python "$here/prof_jit.py" "${1:-el8}"
perf script -i /tmp/perf_jit.data -F ip,sym 2>/dev/null | awk '$2=="_trace_closest"{print $1}' \
  | sort | uniq -c | sort -rn > /tmp/jit_ips.txt
base=$(head -1 /tmp/jit_base.txt)
objdump -D -b binary -m i386:x86-64 --adjust-vma=0x"$base" /tmp/jit_code.bin > /tmp/jit_code.s
python3 - <<'PY'
import collections, re
base = int(open("/tmp/jit_base.txt").readline(), 16)
counts = {int(ip, 16): int(c) for c, ip in (l.split() for l in open("/tmp/jit_ips.txt"))}
total = sum(counts.values())
code = {}
for line in open("/tmp/jit_code.s"):
    m = re.match(r"\s*([0-9a-f]+):\t(.*)", line)
    if m:
        code[int(m.group(1), 16)] = m.group(2).split("\t")[-1]
print(f"{total} samples in _trace_closest; hottest instructions (a sample lands just after the")
print("instruction that stalled):")
for ip, c in sorted(counts.items(), key=lambda x: -x[1])[:15]:
    print(f"  {c * 100 / total:5.1f}%  +{ip - base:05x}  {code.get(ip, '?')}")
regions = collections.Counter()
for ip, c in counts.items():
    regions[(ip - base) // 0x80 * 0x80] += c
print("128-byte regions with at least 1% of the samples:")
for r in sorted(regions):
    if regions[r] * 100 >= total:
        print(f"  +{r:05x}  {regions[r] * 100 / total:5.1f}%")
PY
