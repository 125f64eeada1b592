"""Facts about the machine this runs on, read without side effects (Linux /proc)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["meminfo_bytes"]


def meminfo_bytes(field: str) -> int | None:
    """A field of /proc/meminfo (``MemTotal``, ``MemAvailable``, ...) in bytes, or None
    where it cannot be read."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith(f"{field}:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None
