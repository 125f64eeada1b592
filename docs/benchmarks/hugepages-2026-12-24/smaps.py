"""Huge pages the process holds after building the bunny's {} tree (on: numpy's madvise, off:
turned off first), from /proc/self/smaps: checks that hugepages.py's setting takes effect.

    .venv/bin/python docs/benchmarks/hugepages-2026-12-24/smaps.py on|off
"""
import sys

from numpy._core.multiarray import _set_madvise_hugepage

_set_madvise_hugepage(sys.argv[1] == "on")

from bvhtune.bvh.build import build_bvh  # noqa: E402
from bvhtune.bvh.config import BuildConfig  # noqa: E402
from bvhtune.cli.bvh_commands import _load_mesh  # noqa: E402

vertices, triangles = _load_mesh("scenes/meshes/bunny.obj", 1)
bvh = build_bvh(vertices, triangles, BuildConfig(), threads=1)
huge_kb = sum(int(line.split()[1]) for line in open("/proc/self/smaps")
              if line.startswith("AnonHugePages:"))
print(f"madvise {sys.argv[1]}: AnonHugePages {huge_kb} kB; the tree's nodes and blocks "
      f"{(bvh.nodes.nbytes + bvh.blocks.nbytes) // 1024} kB")
