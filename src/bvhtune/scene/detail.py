"""The level of detail a scene is measured at, resolved once (paper §5; docs/scenes.md).

A profile's ``detail`` (``config/*.yaml``) is a positive number, ``paper`` (each stand-in's
``generator.paper_detail``, falling back to its ``generator.detail``, then 1) or null (the
file's own).  The measurement settings, part of the measurement cache's key
(:class:`bvhtune.tune.store.MeasurementSettings`), record the *number*, so ``paper`` is
turned into it here, for ``bvhtune tune`` and for the workflow alike; the scene loader
applies the same rule when it builds the stand-in.

This module needs only the standard library and PyYAML: the workflow loads it by file
path in Snakemake's own process, which need not have bvhtune's other dependencies.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

__all__ = ["PAPER", "generator_of", "resolve_detail", "profile_detail"]

#: the spelling of "each stand-in's paper detail"
PAPER = "paper"


def generator_of(scene_path: str | os.PathLike) -> dict[str, Any] | None:
    """The ``generator`` section of a scene file (None: a scene of mesh files, or a bare
    mesh file, on which the level of detail has no effect)."""
    path = Path(scene_path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        return None
    import yaml

    with open(path, encoding="utf-8") as fh:
        document = yaml.safe_load(fh) or {}
    generator = document.get("generator") if isinstance(document, dict) else None
    return generator if isinstance(generator, dict) else None


def resolve_detail(scene_path: str | os.PathLike, detail: float | str | None) -> float | None:
    """``detail`` as the number it stands for: ``paper`` read from the scene file (None for
    a scene of meshes), a number as given, None as None.  Anything else is a ValueError
    naming the value."""
    if detail is None:
        return None
    if detail == PAPER:
        generator = generator_of(scene_path)
        if generator is None:
            return None
        detail = generator.get("paper_detail", generator.get("detail", 1.0))
        where = f"{scene_path}: generator.paper_detail"
    else:
        where = "detail"
    if isinstance(detail, bool) or not isinstance(detail, (int, float)) \
            or not math.isfinite(detail) or detail <= 0:
        raise ValueError(f"{where} must be a positive number or {PAPER!r}, got {detail!r}")
    return float(detail)


def profile_detail(scene_path: str | os.PathLike, detail: Any, scene: str) -> float | None:
    """The detail a profile's ``detail`` entry gives ``scene`` (a number, ``paper``, null
    or a mapping scene -> one of those), as ``bvhtune tune --detail`` records it: None for a
    scene of meshes, where it has no effect."""
    if isinstance(detail, dict):
        detail = detail.get(scene)
    if detail is None or generator_of(scene_path) is None:
        return None
    return resolve_detail(scene_path, detail)
