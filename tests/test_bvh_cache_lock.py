"""numba's cache writes serialised across processes (bvhtune.bvh.cache_lock).

Two processes compile different signatures of one cached function into one empty cache at
the same moment (as two previews of a fresh install do with the renderer); a third then
loads every signature: with the lock, each is a cache hit and computes the right value.
Without it, numba's read-number-write of the index loses entries (seen here in 2 of 3
runs of this test with ``mode="plain"``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

KERNEL = '''
from numba import njit


@njit(cache=True)
def affine(x):
    return x * 2 + 1
'''

WORKER = '''
import sys
import time

import numpy as np

mode, folder, start, dtypes, task = sys.argv[1:]
if mode == "locked":
    import bvhtune.bvh.cache_lock  # noqa: F401
sys.path.insert(0, folder)
import kern

while time.time() < float(start):  # both writers start together
    time.sleep(0.001)
wrong = 0
for name in dtypes.split(","):
    for shape in ((), (3,), (2, 2)):
        value = np.full(shape, 3, dtype=name) if shape else np.dtype(name).type(3)
        wrong += int(not np.all(kern.affine(value) == 7))
if task == "check":
    print(sum(kern.affine.stats.cache_hits.values()),
          sum(kern.affine.stats.cache_misses.values()), wrong)
'''

FIRST = "int8,int16,int32,int64,uint8,uint16"
SECOND = "uint32,uint64,float32,float64,complex64,complex128"


def _fill_then_load(tmp_path, mode):
    (tmp_path / "kern.py").write_text(KERNEL)
    worker = tmp_path / "worker.py"
    worker.write_text(WORKER)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    start = str(time.time() + 5.0)  # after both interpreters have imported numba
    writers = [subprocess.Popen([sys.executable, str(worker), mode, str(tmp_path), start,
                                 dtypes, "fill"], env=env)
               for dtypes in (FIRST, SECOND)]
    assert [w.wait(timeout=300) for w in writers] == [0, 0]
    out = subprocess.run([sys.executable, str(worker), mode, str(tmp_path), "0",
                          f"{FIRST},{SECOND}", "check"], env=env, capture_output=True,
                         text=True, check=True, timeout=300).stdout
    hits, misses, wrong = (int(v) for v in out.split())
    return hits, misses, wrong


def test_importing_a_kernel_module_installs_the_lock():
    code = ("import bvhtune.bvh.traverse, bvhtune.render.integrator, bvhtune.predict.rbf;"
            "from bvhtune.bvh import cache_lock; print(cache_lock.installed())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "True"


@pytest.mark.slow
def test_concurrent_writers_lose_no_cache_entry(tmp_path):
    hits, misses, wrong = _fill_then_load(tmp_path, "locked")
    assert (hits, misses, wrong) == (36, 0, 0)
