"""A page of every scene's preview render, so a reader sees what is being tuned.

The previews are rendered by ``bvhtune render`` (the §3.1 path tracer with the
recommended configuration); the page labels each with the scene's triangle, mesh and
light counts from ``bvhtune scene-info --json`` at the level of detail the profile
measures.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Sequence

import matplotlib.image as mpimg

from bvhtune.plots.style import panel_grid

__all__ = ["draw_previews", "read_scene_info"]


def read_scene_info(path: str | os.PathLike) -> dict:
    """The JSON object of ``bvhtune scene-info --json``; errors name the file."""
    path = Path(path)
    try:
        info = json.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"scene summary not found: {path}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not a JSON scene summary ({exc.msg})") from None
    for key in ("name", "triangles", "meshes", "lights"):
        if key not in info:
            raise ValueError(f"{path}: the scene summary lacks {key!r}")
    return info


def _count(n: int, noun: str) -> str:
    plural = noun + ("es" if noun.endswith("sh") else "s")
    return f"{n:,} {noun if n == 1 else plural}"


def draw_previews(images: Sequence[str | os.PathLike],
                  infos: Sequence[str | os.PathLike] | None = None, columns: int = 4):
    """A grid of the preview images, titled by scene (and its sizes when ``infos`` is
    given, one scene-info file per image in the same order)."""
    if not images:
        raise ValueError("no preview images given")
    if infos is not None and len(infos) != len(images):
        raise ValueError(f"{len(images)} preview images but {len(infos)} scene summaries")
    columns = min(columns, len(images))
    fig, axes = panel_grid(len(images), columns, 3.2 * columns, 2.8)
    for k, ax in enumerate(axes):
        ax.axis("off")
        path = Path(images[k])
        if not path.is_file():
            raise FileNotFoundError(f"preview image not found: {path}")
        ax.imshow(mpimg.imread(path), interpolation="nearest")
        if infos is not None:
            info = read_scene_info(infos[k])
            ax.set_title(f"{info['name']}\n{_count(info['triangles'], 'triangle')}, "
                         f"{_count(info['meshes'], 'mesh')}, {_count(info['lights'], 'light')}",
                         fontsize="small")
        else:
            ax.set_title(path.parent.name, fontsize="small")
    fig.suptitle("Preview renders (recommended configuration)", fontsize="medium")
    return fig
