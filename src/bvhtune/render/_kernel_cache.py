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

:func:`compile_in_turns` lets processes that warm up at the same moment (a fresh install:
the workflow's first two jobs, the tests' two workers) split the compilation of the render
kernel's specialisations between them instead of each compiling all of them; a process
that needs only some of them (a preview) leaves the others to whoever compiles them.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import os
import re
import warnings
from pathlib import Path

from numba.core.registry import CPUDispatcher

from bvhtune.bvh import cache_lock  # noqa: F401  (numba's cache writes serialised)

_RENDER_DIR = Path(__file__).resolve().parent
_BVH_DIR = _RENDER_DIR.parent / "bvh"
#: a line opening with one of numba's decorators: the module defines numba code, which the
#: kernels may compile in
_NUMBA_DECORATOR = re.compile(r"^@(?:numba\.)?(?:njit|jit|intrinsic|overload\w*|generated_jit)\b",
                              re.M)


def defines_numba_code(path: Path) -> bool:
    try:
        text = path.read_text()
    except OSError:
        return True  # cannot tell: keep it in the fingerprint
    return _NUMBA_DECORATOR.search(text) is not None


#: files whose code the render kernels compile in: the render modules that define numba code
#: (not ``session.py``, ``bench.py``, ``preview.py``, ``film.py``, which only call the kernels,
#: so editing them does not recompile the renderer) and the traversal's modules.  A test
#: checks that no module listed here imports from a render module left out.
DEPENDENCIES = tuple(p for p in sorted(_RENDER_DIR.glob("*.py")) if defines_numba_code(p)) + \
    tuple(_BVH_DIR / name for name in ("traverse.py", "pointers.py", "flat.py"))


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


def turn_lock_prefix(dispatcher) -> str | None:
    """Path prefix of the compile-turn locks of ``dispatcher``'s specialisations: beside
    numba's index file of its on-disk cache.  None when the kernel is not cached (no
    cache directory, or numba's internals changed): then there is nothing to share."""
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    index = getattr(cache_file, "_index_path", None)
    return f"{index}.compile-" if isinstance(index, str) else None


def compile_in_turns(tasks, lock_prefix: str | None, optional=frozenset()) -> list:
    """Run ``tasks``, ``(key, call)`` pairs, each holding the lock ``lock_prefix + key``.

    ``key`` names what ``call`` may compile (here one specialisation of the render kernel:
    a branching factor, with or without cut-outs).  A task whose lock another process holds
    (it is compiling the same specialisation) is put off, and the next one taken; once all
    others have run, each put-off task waits for its lock and runs, and numba then loads
    the kernel the other process compiled and cached.  Two processes starting together so
    compile each specialisation once between them.  A put-off task whose key is in
    ``optional`` is dropped instead of waited for: the caller does not need that kernel now,
    and the process compiling it will have cached it for whoever does.  Locks are ``flock``
    locks, released when ``call`` returns or raises, or when the process dies.  Without
    ``lock_prefix``, or when a lock file cannot be opened, the tasks just run in order.
    Returns the keys of the tasks that were put off, in order (those in ``optional`` did
    not run).
    """
    put_off = []
    for key, call in tasks:
        fd = _open_lock(lock_prefix, key)
        if fd is None:
            call()
            continue
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                put_off.append((key, call))
                continue
            call()
        finally:
            os.close(fd)  # closing releases the lock
    for key, call in put_off:
        if key in optional:
            continue
        fd = _open_lock(lock_prefix, key)
        try:
            if fd is not None:
                fcntl.flock(fd, fcntl.LOCK_EX)
            call()
        finally:
            if fd is not None:
                os.close(fd)
    return [key for key, _ in put_off]


def _open_lock(prefix: str | None, key: str) -> int | None:
    if prefix is None:
        return None
    try:
        return os.open(prefix + key + ".lock", os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:
        return None  # an unwritable cache directory: numba cannot save there either
