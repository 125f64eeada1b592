"""glibc's malloc thresholds fixed by bvhtune.bvh.allocator (imported with the builder).

Counts page faults, not time: a freed 8 MB block must be reused by the next request of
that size, without the kernel faulting its pages in again. A control process without the
setting shows that glibc's default does fault them in again, so the test can fail.
"""

import platform
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.skipif(platform.libc_ver()[0] != "glibc",
                                reason="the thresholds are glibc's (mallopt)")

_SECOND_TOUCH = textwrap.dedent("""
    import ctypes, resource, sys
    if sys.argv[1] == "tuned":
        import bvhtune.bvh.build  # noqa: F401  (sets the thresholds on import)
    libc = ctypes.CDLL("libc.so.6")
    libc.malloc.restype = ctypes.c_void_p
    libc.malloc.argtypes = (ctypes.c_size_t,)
    libc.free.argtypes = (ctypes.c_void_p,)
    size = 8 << 20
    def touch():
        p = libc.malloc(size)
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        ctypes.memset(p, 1, size)
        faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
        libc.free(p)
        return faults
    touch()
    print(touch())
""")


def _second_touch_faults(mode: str) -> int:
    out = subprocess.run([sys.executable, "-c", _SECOND_TOUCH, mode], check=True,
                         capture_output=True, text=True)
    return int(out.stdout.split()[-1])


def test_the_builder_sets_both_thresholds():
    from bvhtune.bvh.allocator import MMAP_THRESHOLDS, TRIM_THRESHOLD, fix_malloc_thresholds

    applied = fix_malloc_thresholds()
    assert applied["mmap_threshold"] in MMAP_THRESHOLDS
    assert applied["trim_threshold"] == TRIM_THRESHOLD


def test_a_freed_block_is_reused_without_page_faults():
    pages = (8 << 20) // 4096
    control = _second_touch_faults("default")
    if control < pages // 2:
        pytest.skip(f"this glibc reuses the freed block by itself ({control} faults)")
    assert _second_touch_faults("tuned") < pages // 20
