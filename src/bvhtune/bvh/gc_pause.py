"""Timed regions without Python's cyclic garbage collector (as ``timeit`` times them).

A build or a frame is native code (Embree, numba), but the Python around it allocates, and
an allocation that crosses the collector's threshold runs a collection wherever it falls.
In a tune job (gallery, 20 cameras, both objectives) collections took 0.1-0.3 ms in the
young generation and 68 ms in the oldest; one inside a timed build or frame would be
measured as part of it: a few per cent on a 3.5 ms frame, several times a 10 ms build.
:func:`gc_paused` keeps them out: the collector is off from just before the clock starts
to just after it stops, and a collection that came due runs after the region, untimed.
It sits with the BVH stage's other measurement hygiene (``allocator``, ``blas_threads``), so
the measurement cache's code fingerprint covers it (``tune.store.measuring_code_digest``).
Only the standard library is imported.
"""

from __future__ import annotations

import gc
from contextlib import contextmanager
from typing import Iterator

__all__ = ["gc_paused"]


@contextmanager
def gc_paused() -> Iterator[None]:
    """Disable the cyclic garbage collector inside the block; on leaving it (also by an
    exception) re-enable it if it was enabled before.  Nested blocks leave it off until the
    outermost one ends."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
