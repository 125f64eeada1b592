"""What every figure shares: the non-interactive backend, colours, labels, and saving.

Colours follow the paper where it names them: Fig. 2 draws the search minimising render
time in red, the one minimising total time in green and the recommended configuration in
blue; Fig. 5 draws the search in black, the roofline in purple, the RBF prediction in
green, the time saved in orange and the missed potential in grey.

Figures are saved in the format their file name says (``.png``, ``.pdf``, ``.svg``),
atomically (temp file in the same directory + ``os.replace``), and without time stamps in
the PDF, so an unchanged table draws a byte-identical PDF.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Sequence

import matplotlib

matplotlib.use("Agg")  # files only; never a window (the workflow runs headless)

import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from bvhtune.atomic import atomic_path  # noqa: E402
from bvhtune.evaluate.tables import read_table  # noqa: E402

__all__ = [
    "FORMATS",
    "OBJECTIVE_COLOURS",
    "OBJECTIVE_LABELS",
    "PREDICTOR_COLOURS",
    "PREDICTOR_LABELS",
    "RECOMMENDED_COLOUR",
    "ROOFLINE_COLOUR",
    "SEARCH_COLOUR",
    "SAVED_COLOUR",
    "MISSED_COLOUR",
    "read_table",
    "save_figure",
    "scene_order",
    "value_scale",
    "new_figure",
    "require_rows",
]

#: file formats a figure can be saved in (by file-name suffix)
FORMATS = ("png", "pdf", "svg")

#: Fig. 2: "Red optimizes the rendering time only, whereas green targets the total time of
#: rendering and building the acceleration structure.  Blue is the configuration
#: recommended by the literature."
OBJECTIVE_COLOURS = {"render_time": "#d62728", "total_time": "#2ca02c", "render_cost": "#9467bd"}
RECOMMENDED_COLOUR = "#1f77b4"
OBJECTIVE_LABELS = {
    "render_time": "render time",
    "total_time": "total time (build + render)",
    "render_cost": "render cost (node visits + triangle tests)",
}

#: Fig. 5: black search, purple roofline, green RBF prediction, orange saved, grey missed
SEARCH_COLOUR = "black"
ROOFLINE_COLOUR = "#7b3294"
SAVED_COLOUR = "#fdae61"
MISSED_COLOUR = "#bdbdbd"
PREDICTOR_COLOURS = {"nearest": "#e6550d", "rbf": "#31a354", "rbf_bounded": "#756bb1",
                     "rbf_normalised": "#756bb1"}
#: rbf_<rule>: the RBF model with the other Greedy-GQ step rule, evaluated beside rbf
PREDICTOR_LABELS = {"nearest": "nearest neighbour (§4.1)", "rbf": "RBF model (§4.2)",
                    "rbf_bounded": "RBF model, bounded step",
                    "rbf_normalised": "RBF model, normalised step"}

#: figure width of a one-column figure in the paper's two-column layout, in inches
COLUMN_WIDTH = 6.4


def new_figure(width: float = COLUMN_WIDTH, height: float = 3.6, ncols: int = 1,
               sharey: bool = False):
    """A figure with ``ncols`` axes side by side (constrained layout)."""
    fig, axes = plt.subplots(1, ncols, figsize=(width, height), sharey=sharey,
                             layout="constrained", squeeze=False)
    return fig, list(axes[0])


def panel_grid(n: int, ncols: int, width: float, panel_height: float,
               extra_height: float = 0.0, sharey: bool = False):
    """``n`` axes in rows of at most ``ncols`` (constrained layout), ``panel_height`` inches
    per row plus ``extra_height`` for titles and legends; the grid's cells past the n-th are
    hidden.  Returns the figure and the ``n`` axes, row by row."""
    ncols = max(1, min(ncols, n))
    nrows = -(-n // ncols)
    fig, grid = plt.subplots(nrows, ncols, figsize=(width, panel_height * nrows + extra_height),
                             sharey=sharey, layout="constrained", squeeze=False)
    axes = list(grid.flat)
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def legend_below(ax, ncols: int = 1, fontsize: str = "small"):
    """The axes' legend under the plot, outside it (constrained layout makes the room): the
    data of a run can fill any corner of its axes, so a legend inside may hide some."""
    handles, labels = ax.get_legend_handles_labels()
    return ax.figure.legend(handles, labels, loc="outside lower center", ncols=ncols,
                            fontsize=fontsize, frameon=False)


def value_scale(objective: str) -> tuple[float, str]:
    """(factor, axis label) turning an objective's values into what the axis shows:
    milliseconds for the two timing objectives, raw counts for ``render_cost``."""
    if objective in ("render_time", "total_time"):
        return 1e3, f"{OBJECTIVE_LABELS[objective].capitalize()} [ms]"
    if objective == "render_cost":
        return 1.0, OBJECTIVE_LABELS[objective].capitalize()
    raise ValueError(f"unknown objective {objective!r}; the objectives are "
                     f"{sorted(OBJECTIVE_LABELS)}")


def scene_order(present: Iterable[str], scenes: Sequence[str] | None = None) -> list[str]:
    """The scenes to draw, in the configured order (``scenes``), else sorted.

    A configured scene missing from the table is an error naming it: a figure that
    silently drops a scene would misreport the evaluation.
    """
    present = sorted(set(str(s) for s in present))
    if scenes is None:
        return present
    missing = [s for s in scenes if s not in present]
    if missing:
        raise ValueError(f"the table holds no rows for scene(s) {missing} "
                         f"(it has {present})")
    return list(scenes)


def require_rows(table: pd.DataFrame, what: str) -> pd.DataFrame:
    """``table`` if it has rows, else a ValueError saying what is empty."""
    if table.empty:
        raise ValueError(f"no rows for {what}")
    return table


def save_figure(fig, paths: Iterable[str | os.PathLike]) -> list[Path]:
    """Save ``fig`` to every path in the format its suffix names, atomically; closes it."""
    written = []
    try:
        for path in paths:
            path = Path(path)
            fmt = path.suffix.lower().lstrip(".")
            if fmt not in FORMATS:
                raise ValueError(f"{path}: a figure is saved as {', '.join(FORMATS)} "
                                 f"(by file-name suffix), not {path.suffix or 'no suffix'!r}")
            with atomic_path(path, suffix=f".{fmt}") as tmp:
                # no creation date in the PDF: unchanged tables give an identical file
                metadata = {"CreationDate": None} if fmt == "pdf" else None
                fig.savefig(tmp, format=fmt, dpi=150, metadata=metadata)
            written.append(path)
    finally:
        plt.close(fig)
    return written
