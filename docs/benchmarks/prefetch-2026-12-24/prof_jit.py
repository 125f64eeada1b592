"""Instruction-level profile of trace_closest's JIT code (docs/bvh.md; results.txt, last part).

numba emits no symbols for perf, so this writes a perf map (/tmp/perf-PID.map) naming the
compiled ``_trace_closest`` and dumps 256 KB of machine code from its entry point to
/tmp/jit_code.bin (base address in /tmp/jit_base.txt), then loops for 8 s.  profile_jit.sh runs it
under ``perf record`` and sorts the samples by instruction and by 128-byte region.
"""
import os, sys, time, ctypes, numpy as np, numba
numba.set_num_threads(1)
from bvhtune.bvh.build import build_bvh
from bvhtune.bvh.config import BuildConfig
from bvhtune.bvh.bench import incoherent_rays
from bvhtune.bvh import traverse as T
from bvhtune.cli.bvh_commands import _load_mesh
cfg = {"el8": dict(branchingFactor=8, sahBlockSize=4, minLeafSize=4, maxLeafSize=16), "rec": {}}[sys.argv[1]]
v, f = _load_mesh("scenes/meshes/bunny.obj", 1)
o, d = incoherent_rays(v, 100_000, 0)
b = build_bvh(v, f, BuildConfig(**cfg), threads=1)
T.trace_closest(b, o, d)
# every compiled function of the module's dispatchers involved: entry points into a perf map
entries = []
for name in ("_trace_closest", "_closest_chunk", "_closest_hit"):
    disp = getattr(T, name)
    for sig, cres in disp.overloads.items():
        lib = cres.library
        addr = lib.get_pointer_to_function(cres.fndesc.llvm_func_name)
        entries.append((addr, name))
print(entries)
entries.sort()
with open(f"/tmp/perf-{os.getpid()}.map", "w") as fh:
    for i, (addr, name) in enumerate(entries):
        size = 0x20000
        fh.write(f"{addr:x} {size:x} {name}\n")
base = min(a for a, _ in entries)
open("/tmp/jit_code.bin", "wb").write(ctypes.string_at(base, 0x40000))
open("/tmp/jit_base.txt", "w").write(f"{base:x}\n" + "\n".join(f"{a:x} {n}" for a, n in entries))
t = time.time()
while time.time() - t < 8:
    T.trace_closest(b, o, d)
