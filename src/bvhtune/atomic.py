"""Atomic file writes: a temporary file in the target's folder, then ``os.replace``.

Every artifact of the pipeline is written this way, so an interrupted run never leaves a
half-written file behind: readers see the old file or the new one, nothing in between.
The file gets the mode a plain ``open(path, "w")`` would give it (0666 minus the umask),
not the 0600 of ``tempfile.mkstemp``.  Only the standard library is imported: the workflow
writes its resolved configuration with this module too (workflow/rules/common.smk).
"""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator

if TYPE_CHECKING:  # only for the annotation: the workflow loads this module by path in
    import pandas as pd  # Snakemake's own process, which need not have pandas

__all__ = ["current_umask", "atomic_path", "write_atomic", "write_text_atomic", "write_csv_atomic",
           "write_json_atomic"]


#: the mode of a new file before the umask (that of ``open(path, "w")``)
NEW_FILE_MODE = 0o666


def current_umask() -> int:
    """The process's umask.

    ``os.umask`` can only read it by setting it, which would race with other threads
    creating files; on Linux, /proc/self/status reports it without changing it.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[str]:
    """Yield a temporary file name beside ``path``; on success it replaces ``path``.

    On any error (or interruption) the temporary file is removed and ``path`` is untouched.
    ``suffix`` lets writers that choose their format by file name (matplotlib) see one.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=directory)
    try:
        # mkstemp makes the file 0600; give it the mode open() would (0666 minus the
        # umask), so that results on a shared file system are readable by whoever the
        # umask allows, like every other file the pipeline writes
        os.fchmod(fd, NEW_FILE_MODE & ~current_umask())
    finally:
        os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_atomic(path: str | os.PathLike, write: Callable[[Any], None], mode: str = "w",
                 fsync: bool = False) -> Path:
    """Open a temporary file in ``mode``, call ``write(file)``, then move it onto ``path``."""
    encoding = None if "b" in mode else "utf-8"
    with atomic_path(path) as tmp:
        with open(tmp, mode, encoding=encoding, newline="" if encoding else None) as fh:
            write(fh)
            if fsync:
                fh.flush()
                os.fsync(fh.fileno())
    return Path(path)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    return write_atomic(path, lambda fh: fh.write(text))


def write_csv_atomic(table: pd.DataFrame, path: str | os.PathLike,
                     float_format: str | None = "%.17g") -> Path:
    """CSV without the index; ``%.17g`` floats read back to the same numbers."""
    return write_atomic(path, lambda fh: table.to_csv(fh, index=False, float_format=float_format))


def write_json_atomic(path: str | os.PathLike, document: Any, indent: int | None = 1) -> Path:
    """JSON (NaN and infinities refused), flushed to disk before the rename."""
    text = json.dumps(document, indent=indent, allow_nan=False) + "\n"
    return write_atomic(path, lambda fh: fh.write(text), fsync=True)
