"""The README's results table, generated from a run's ``summary.md`` (never typed by hand).

``python -m bvhtune.plots.readme --summary results/summary.md --readme README.md
[--figure results/figures/fig4.png --figure-out docs/figures/fig4_default.png]`` replaces the block
between ``<!-- results:begin -->`` and ``<!-- results:end -->`` in the README with the run's size (N,
cameras, splits: the summary's comparison table, "Our numbers beside the paper's") and its headline
numbers with their 95% intervals (the summary's "Intervals and the paper": confirmed medians and
single frames, ≠ where the paper's value lies outside), the Fig. 4 rows folded into one range per
objective so that the README stays short, and copies the figure the README shows.  A summary without
intervals (an older run) gives the comparison table alone. Both files are
written atomically, so an interrupted update leaves the old README in place.
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
from pathlib import Path

from bvhtune.atomic import atomic_path, write_text_atomic

BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
COMPARISON_HEADING = "## Our numbers beside the paper's"
INTERVALS_HEADING = "## Intervals and the paper"
_FIG4_INTERVAL_PREFIX = "Fig. 4 median speedup, "
_FIG4_PREFIX = "Fig. 4 median speedup of the converged configuration over the recommended one, "


class SummaryFormatError(ValueError):
    """The summary does not hold the table this module reads; the message names the file."""


def _table(markdown: str, heading: str, source: str) -> list[list[str]]:
    """The header and body rows of the first table after ``heading``, as lists of cell texts."""
    at = markdown.find(heading)
    if at < 0:
        raise SummaryFormatError(f"{source}: no section {heading!r}")
    rows = []
    for line in markdown[at + len(heading):].lstrip("\n").splitlines():
        if not rows and not line.startswith("|"):
            continue  # the section's introduction
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip().strip("|").split("|")])
    if len(rows) < 3:
        raise SummaryFormatError(f"{source}: the table under {heading!r} has no rows")
    return [rows[0], *rows[2:]]  # without the rule


def _table_rows(markdown: str, heading: str, source: str) -> list[list[str]]:
    """The body rows of the first table after ``heading``."""
    return _table(markdown, heading, source)[1:]


def _fig4_interval_range(cells: list[str]) -> str:
    """'1.27 [0.83–1.42]', '1.28 [0.85–1.34] ≠' ... -> '1.27–1.28, paper outside 1 of 2'."""
    estimates = [float(m.group(1)) for cell in cells
                 if (m := re.match(r"\s*([0-9.eE+-]+)\s*\[", cell))]
    if not estimates:
        return "n/a"
    outside = sum("≠" in cell for cell in cells)
    return (f"{min(estimates):.3g}–{max(estimates):.3g} (paper outside {outside} of "
            f"{len(estimates)})")


def _interval_block(summary_text: str, source: str, size: list[list[str]]) -> list[str]:
    """The README table from the summary's interval table (module docstring)."""
    header, *rows = _table(summary_text, INTERVALS_HEADING, source)
    ours = header[2:]
    out = ["| result | paper | " + " | ".join(h.lower() for h in ours) + " |",
           "|---|---|" + "---|" * len(ours)]
    out += [f"| {_short(r[0])} | {r[2]} | " + " | ".join([r[3]] + [""] * (len(ours) - 1)) + " |"
            for r in size]
    fig4: dict[str, list[list[str]]] = {}
    for r in rows:
        if r[0].startswith(_FIG4_INTERVAL_PREFIX):
            objective = r[0].rsplit(", ", 1)[-1]
            fig4.setdefault(objective, []).append(r)
    for objective, group in fig4.items():
        scenes = f"{len(group)} scene" + ("s" if len(group) > 1 else "")
        out.append(f"| Fig. 4 median speedup, {objective}, range over {scenes} | "
                   f"sponza 1.11, others 1.02–1.04 | "
                   + " | ".join(_fig4_interval_range([r[2 + j] for r in group])
                                for j in range(len(ours))) + " |")
    for r in rows:
        if not r[0].startswith(_FIG4_INTERVAL_PREFIX):
            # a cell's "(scene)" repeats the row's own scene
            scene = f" ({r[0].rsplit(', ', 1)[-1]})"
            cells = [c[:-len(scene)] if c.endswith(scene) else c for c in r[1:]]
            out.append(f"| {_short(r[0])} | {' | '.join(cells)} |")
    return out


def _fig4_range(values: list[str]) -> str:
    """'1.27 (render time) / 5.45 (total time)' per scene -> '1.27–1.96 (render time) / ...'."""
    per_objective: dict[str, list[float]] = {}
    for text in values:
        for number, objective in re.findall(r"([0-9.eE+-]+|n/a) \(([^)]+)\)", text):
            if number != "n/a":
                per_objective.setdefault(objective, []).append(float(number))
    return " / ".join(f"{min(v):.3g}–{max(v):.3g} ({objective})" for objective, v in per_objective.items())


#: shorter wording of the summary's row labels, so that the README stays short
_SHORTER = ((", 1 − (G(1+o_p) − 1)/(G(1+o_s) − 1)", ""),
            ("Geo-mean ", ""), ("geo-mean ", ""), ("nearest neighbour", "NN"),
            (" over the scenes", ""), (" (plotted points)", ""), ("over the search", "over search"))


def _short(label: str) -> str:
    for long, short in _SHORTER:
        label = label.replace(long, short)
    return label[:1].upper() + label[1:]


def results_block(summary_text: str, source: str = "summary.md") -> str:
    """The markdown that goes between the README's results markers."""
    rows = _table_rows(summary_text, COMPARISON_HEADING, source)
    fig4 = [row for row in rows if row[0].startswith(_FIG4_PREFIX)]
    # the run's size (N, cameras, splits) first, then Fig. 4, then the rest, in order
    first = [i for i, row in enumerate(rows) if row[0].startswith(_FIG4_PREFIX)]
    size = [row for i, row in enumerate(rows) if first and i < first[0]]
    others = [row for i, row in enumerate(rows) if row not in size and row not in fig4]
    if INTERVALS_HEADING in summary_text:
        out = _interval_block(summary_text, source, size)
        out += ["", "Values with 95% bootstrap intervals; ≠: the paper's value lies outside. "
                    "summary.md says which numbers depend on the number of iterations N."]
        return "\n".join([_note(summary_text), ""] + out)
    out = ["| result | paper § | paper | ours |", "|---|---|---|---|"]
    out += [f"| {_short(row[0])} | {' | '.join(row[1:])} |" for row in size]
    if fig4:
        scenes = [row[0][len(_FIG4_PREFIX):] for row in fig4]
        paper = "; ".join(f"{s} {row[2]}" for s, row in zip(scenes, fig4) if s == "sponza")
        marks = "".join(m for m in ("†", "‡") if any(m in row[3] for row in fig4))
        out.append(f"| Fig. 4 median speedup of the converged configuration, range over {len(fig4)} "
                   f"scenes | {fig4[0][1]} | {paper + ', ' if paper else ''}others 1.02–1.04 "
                   f"| {_fig4_range([row[3] for row in fig4])}{' ' + marks if marks else ''} |")
    out += [f"| {_short(row[0])} | {' | '.join(row[1:])} |" for row in others]
    if any("†" in line or "‡" in line for line in out):
        out += ["", "† depends on the number of iterations N directly, ‡ through the best "
                    "configuration found in N iterations (summary.md)."]
    return "\n".join([_note(summary_text), ""] + out)


def _note(summary_text: str) -> str:
    """The block's first line: the profile, when and where."""
    first_line = next((line for line in summary_text.splitlines() if line.startswith("# ")), "")
    generated = re.search(r"Generated (.+?)\.\s", summary_text)
    note = f"*{first_line.lstrip('# ').strip()}"
    note += f", generated {generated.group(1)}" if generated else ""
    return note + "; speedups and fractions are geometric means*"


def update_readme(readme: Path, summary: Path) -> str:
    """Replace the README's results block with the one generated from ``summary``."""
    text = readme.read_text(encoding="utf-8")
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise SummaryFormatError(f"{readme}: needs exactly one {BEGIN} ... {END} block")
    block = results_block(summary.read_text(encoding="utf-8"), source=str(summary))
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{BEGIN}\n{block}\n{END}{tail}"
    write_text_atomic(readme, new)
    return new


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bvhtune.plots.readme", description=__doc__.split("\n")[0])
    parser.add_argument("--summary", type=Path, required=True, help="a run's summary.md")
    parser.add_argument("--readme", type=Path, default=Path("README.md"))
    parser.add_argument("--figure", type=Path, help="a figure of the same run to show in the README")
    parser.add_argument("--figure-out", type=Path, help="where the README expects that figure")
    args = parser.parse_args(argv)
    for option, path in (("--summary", args.summary), ("--readme", args.readme), ("--figure", args.figure)):
        if path is not None and not path.is_file():
            parser.error(f"{option}: {path} does not exist")
    if (args.figure is None) != (args.figure_out is None):
        parser.error("--figure and --figure-out go together")
    try:
        update_readme(args.readme, args.summary)
    except SummaryFormatError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.figure is not None:
        with atomic_path(args.figure_out) as temporary:
            shutil.copyfile(args.figure, temporary)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
