"""Keep numba's on-disk cache of the renderer's kernels in step with the code they inline.

numba (``cache=True``) marks a cached kernel stale only when the file that *defines* it
changes.  The tile kernel in :mod:`~bvhtune.render.integrator` inlines code from the other
render modules and from the BVH traversal (:mod:`bvhtune.bvh.traverse`), so after an edit
there a stale kernel would silently run the old traversal, and time and count it.  Here
each render kernel's cache stamp is extended by a fingerprint of the contents of all
those files, so numba's own freshness check recompiles whenever any of them changes.

This touches numba's private ``Dispatcher._cache._cache_file._source_stamp``; if that
layout changes in a future numba, the binding is skipped and numba's default behaviour
remains (a warning says so).
"""

from __future__ import annotations

import functools
import hashlib
import warnings
from pathlib import Path

from numba.core.registry import CPUDispatcher

from bvhtune.bvh import cache_lock  # noqa: F401  (numba's cache writes serialised)

_RENDER_DIR = Path(__file__).resolve().parent
_BVH_DIR = _RENDER_DIR.parent / "bvh"
#: files whose code the render kernels compile in
DEPENDENCIES = tuple(sorted(_RENDER_DIR.glob("*.py"))) + tuple(
    _BVH_DIR / name for name in ("traverse.py", "pointers.py", "flat.py"))


@functools.lru_cache(maxsize=1)
def sources_fingerprint() -> str:
    h = hashlib.sha256()
    for path in DEPENDENCIES:
        h.update(path.name.encode())
        try:
            h.update(path.read_bytes())
        except OSError:
            h.update(b"<missing>")
    return h.hexdigest()


def bind(namespace: dict) -> None:
    """Extend the cache stamp of every cached numba kernel defined in ``namespace``."""
    module = namespace.get("__name__")
    for obj in list(namespace.values()):
        if not isinstance(obj, CPUDispatcher) or obj.py_func.__module__ != module:
            continue
        cache = getattr(obj, "_cache", None)
        cache_file = getattr(cache, "_cache_file", None)
        if cache_file is None or not hasattr(cache_file, "_source_stamp"):
            if getattr(obj, "_cache", None) is not None and type(cache).__name__ != "NullCache":
                warnings.warn(f"cannot bind numba's cache of {module}.{obj.__name__} to its "
                              f"dependencies (numba internals changed)", RuntimeWarning)
            continue
        stamp = cache_file._source_stamp
        if not (isinstance(stamp, tuple) and len(stamp) == 2 and stamp[0] == "bvhtune"):
            cache_file._source_stamp = ("bvhtune", (stamp, sources_fingerprint()))
