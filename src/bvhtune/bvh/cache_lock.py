"""Serialise the writes to numba's on-disk cache (``cache=True``) across processes.

numba saves a newly compiled overload by reading the function's index file, numbering the
new entry after those it found, and writing the index and the data file back
(``numba.core.caching.IndexDataCacheFile.save``).  Each file is replaced atomically, but the
read-number-write sequence is not: two processes saving overloads of one function at the
same moment read the same index and both take number 1, so one entry is lost and the index
can name a data file that the other process wrote, compiled for other argument types.

That happens here: the workflow runs two non-timing jobs side by side (two previews, in a
fresh install, compile the renderer together), and the tests run two workers on one cache.
So every save takes an exclusive ``flock`` on a lock file beside the index, and numba's own
``save`` then reads the index under it.  Importing this module installs the lock (once per
process); every module that defines cached kernels imports it, directly (``flat``,
``predict.rbf``) or through ``flat`` (the other BVH modules) or ``render._kernel_cache``
(the render modules), so the lock is in place before any of them compiles.  Not imported by
the package itself: jobs that never compile (figures, metrics) do not pay numba's import.
If numba's internals change so that there is no ``IndexDataCacheFile.save``, nothing is
patched and a warning says so.
"""

from __future__ import annotations

import fcntl
import functools
import os
import warnings

from numba.core import caching

__all__ = ["install", "installed"]

_MARK = "_bvhtune_locked"


def _locked(save):
    @functools.wraps(save)
    def locked_save(self, key, data):
        try:
            fd = os.open(self._index_path + ".lock", os.O_RDWR | os.O_CREAT, 0o666)
        except OSError:
            # an unwritable cache directory: numba's own save fails or skips just the same
            return save(self, key, data)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            return save(self, key, data)
        finally:
            os.close(fd)  # closing releases the lock

    setattr(locked_save, _MARK, True)
    return locked_save


def installed() -> bool:
    """True when numba's cache writes in this process take the lock."""
    cls = getattr(caching, "IndexDataCacheFile", None)
    return bool(getattr(getattr(cls, "save", None), _MARK, False))


def install() -> None:
    """Make numba's cache writes take the lock (idempotent)."""
    cls = getattr(caching, "IndexDataCacheFile", None)
    save = getattr(cls, "save", None)
    if save is None or not hasattr(cls, "_load_index"):
        warnings.warn("numba's cache internals changed: its cache writes are not serialised "
                      "across processes", RuntimeWarning)
        return
    if not getattr(save, _MARK, False):
        cls.save = _locked(save)


install()
