"""One BLAS thread in every process that measures: idle BLAS workers took the build's cores.

numpy and scipy each ship an OpenBLAS that starts a pool of worker threads, one per core, on
its first large call. After a call the workers spin for a while before they sleep. A build
right after a BLAS call shares the two cores with them: on the car stand-in, one ``np.dot``
of 200,000 elements made the next three builds of the recommended configuration 25-50%
slower (25.2-37.1 ms against 18.4-19.8 ms; docs/benchmarks/blas-threads-2026-12-25).

The timing jobs make such calls just before they measure. A search computes its camera's
indicators (``np.dot`` in :func:`bvhtune.scene.indicators.scene_indicators`, once per scene
and process), so the recommended configuration of each scene's first camera was measured
at 1.21-1.57x the build time of the other cameras' (medians over the scenes of three fresh
runs). The evaluation and the hybrid run query
their predictors right before measuring what they predict.

:func:`limit_blas_threads` caps every BLAS library loaded in the process at one thread
(``threadpoolctl``), and sets ``OPENBLAS_NUM_THREADS=1`` for any loaded later. The
project's matrices are small (at most a few hundred rows), so one thread costs nothing.
:class:`~bvhtune.render.session.RenderSession` calls it before its warm-up, and so does
``bench-trace``.
"""

from __future__ import annotations

import os

__all__ = ["limit_blas_threads"]


def limit_blas_threads() -> None:
    """Cap every BLAS library of the process at one thread.

    Cheap to call again: each call scans the loaded libraries afresh (one scan), so one
    loaded since the last call is capped too.
    """
    from threadpoolctl import threadpool_limits

    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    threadpool_limits(limits=1, user_api="blas")
