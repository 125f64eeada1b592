"""Memory checks made before a command allocates: an image or a stand-in scene too large
for this machine is an error naming the option and the memory it would take, instead of
a MemoryError (or the kernel's OOM killer) minutes later.

The per-pixel and per-triangle figures are measured peaks of ``bvhtune render`` (resident
memory against image size and stand-in detail), rounded up; they are estimates, so only a
request above the memory available is refused.
"""

from __future__ import annotations

import os
from pathlib import Path

#: peak bytes per pixel of a render (film sums, image, camera rays, tone mapping): about
#: 146 measured at 2048 x 2048
BYTES_PER_PIXEL = 150
#: peak bytes per triangle of a loaded, built and rendered scene: about 390 measured on the
#: sponza stand-in between detail 1 and 4
BYTES_PER_TRIANGLE = 400


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (MemAvailable), or None if unknown."""
    from bvhtune.machine import meminfo_bytes

    available = meminfo_bytes("MemAvailable")
    if available is not None:
        return available
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _gib(n: float) -> str:
    return f"{n / 2**30:.1f} GiB"


def check_memory(need: float, what: str) -> None:
    """Refuse ``need`` bytes if more than this machine has available."""
    from bvhtune.cli.main import UserError

    available = available_memory()
    if available is not None and need > available:
        raise UserError(f"{what} would take about {_gib(need)} of memory; this machine has "
                        f"{_gib(available)} available")


def check_image(width: int, height: int) -> None:
    """``--width`` x ``--height`` pixels."""
    check_memory(float(width) * float(height) * BYTES_PER_PIXEL,
                 f"--width {width} --height {height} ({width * height:,} pixels)")


def check_detail(scene_path, detail) -> None:
    """``--detail`` of a stand-in scene: its triangle count at detail 1 scaled up.

    Only a detail above 1 is checked (the stand-ins' triangle counts grow linearly with
    it; detail 1 is their modest default size), and only for generated scenes (a mesh
    file's size does not depend on it).
    """
    if detail is None or isinstance(detail, str) or detail <= 1.0:
        return
    import yaml

    path = Path(scene_path)
    try:
        document = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return  # not a scene file: loading it reports the problem
    if not isinstance(document, dict) or not isinstance(document.get("generator"), dict):
        return
    from bvhtune.scene.loader import load_scene

    triangles = len(load_scene(path, detail=1.0).triangles) * float(detail)
    check_memory(triangles * BYTES_PER_TRIANGLE,
                 f"--detail {detail:g} ({path.name}: about {triangles:,.0f} triangles)")
