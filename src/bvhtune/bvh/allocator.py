"""Fix glibc's malloc thresholds, so that a measurement costs the same early and late in a job.

glibc serves a request above its *mmap threshold* with a fresh ``mmap``. The kernel faults
in and zeroes every page of it on first touch, and ``free`` unmaps it again. The threshold
starts at 128 KiB and rises to the size of the largest such block freed so far. So a
measurement's large buffers cost page faults until the process has once freed a block at
least as large; after that they come from the heap, whose freed memory is kept up to the
*trim threshold*.

The timing jobs measured that (``docs/benchmarks/allocator-2026-12-25``): on the car
stand-in, each measurement of the recommended configuration took 2,108 minor page faults
(about 8 MB) until one larger build (BVH8 with spatial splits) had run in the process, and
none afterwards. Its build time after over before was 0.90 (0.79-0.98) on the car and 0.78
(0.65-0.82) on sponza, over six processes each. So a job's early measurements were slower
than its late ones, whatever the configuration. The drift probe at a job's start and end
reported that as drift: in fresh default runs, 70% of the total-time probes ended faster
than they started.

:func:`fix_malloc_thresholds` sets both thresholds once (``mallopt``). Large requests then
come from the heap, and freed memory stays in the process for the next measurement. The
process's peak memory is unchanged: it keeps what it once used until it exits. Importing
:mod:`bvhtune.bvh.build` calls it, so every process that builds a BVH measures in the
steady state from its first build. Outside glibc (``mallopt`` missing) nothing changes.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

__all__ = ["MMAP_THRESHOLDS", "TRIM_THRESHOLD", "fix_malloc_thresholds"]

# mallopt's parameter numbers (malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3

#: mmap thresholds tried in turn: glibc versions that cap the threshold reject the first
#: (the cap is 32 MiB on 64-bit systems there)
MMAP_THRESHOLDS = (1 << 30, 32 << 20)
#: freed memory at the heap's top kept up to this much
TRIM_THRESHOLD = 1 << 30


@functools.lru_cache(maxsize=1)
def fix_malloc_thresholds() -> dict[str, int]:
    """Set glibc's mmap and trim thresholds once per process.

    Returns the values set, ``{"mmap_threshold": ..., "trim_threshold": ...}``; a value
    that glibc refused, or every value where ``mallopt`` is unavailable, is left out.
    Setting the mmap threshold explicitly also stops glibc from moving it.
    """
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return {}
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    applied: dict[str, int] = {}
    for value in MMAP_THRESHOLDS:
        if mallopt(_M_MMAP_THRESHOLD, value) == 1:
            applied["mmap_threshold"] = value
            break
    if mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1:
        applied["trim_threshold"] = TRIM_THRESHOLD
    return applied
