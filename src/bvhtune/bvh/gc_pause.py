"""Timed calls without Python's cyclic garbage collector (as ``timeit`` times them).

A build or a frame is native code (Embree, numba), but the Python around it allocates, and
an allocation that crosses the collector's threshold runs a collection wherever it falls.
In a tune job (gallery, 20 cameras, both objectives) collections took 0.1-0.3 ms in the
young generation and 68 ms in the oldest; one inside a timed build or frame would be
measured as part of it: a few per cent on a 3.5 ms frame, several times a 10 ms build.
:func:`gc_paused` keeps them out: the collector is off from just before the clock starts
to just after it stops, and a collection that came due runs after the region, untimed.
:func:`timed` is the one timed call every measurement goes through: the build and the frame
of ``RenderSession``, and the benchmarks' runners and Embree's own commit.
It sits with the BVH stage's other measurement hygiene (``allocator``, ``blas_threads``), so
the measurement cache's code fingerprint covers it (``tune.store.measuring_code_digest``).
Only the standard library is imported.
"""

from __future__ import annotations

import gc
import time
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Sequence

__all__ = ["gc_paused", "timed"]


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


def timed(fn: Callable[[], Any], clocks: Sequence[Callable[[], float]] = (time.perf_counter,)
          ) -> tuple[Any, list[float]]:
    """``(fn(), [seconds by each of clocks])``: one call, timed by several clocks at once
    (wall time by default; the benchmarks add process CPU time), the garbage collector
    paused from before the first clock is read to after the last."""
    with gc_paused():
        starts = [clock() for clock in clocks]
        out = fn()
        ends = [clock() for clock in clocks]
    return out, [e - s for e, s in zip(ends, starts)]
