"""The README's results table is generated from a summary.md (bvhtune.plots.readme)."""

from __future__ import annotations

import pytest

from bvhtune.plots.readme import BEGIN, END, SummaryFormatError, main, results_block, update_readme

SUMMARY = """# Reproduction summary: profile `default`

*Hybrid ...* Generated 2026-01-01 10:00 UTC on Some CPU (2 logical cores).  Speedups are ratios.

## Our numbers beside the paper's

| Result | Paper § | Paper | Ours |
|---|---|---|---|
| Iterations per search N | §5.2.1 | 80 | 40 |
| Fig. 4 median speedup of the converged configuration over the recommended one, sponza | §5.1, Fig. 4 | 1.11 | 1.53 (render time) / 3.33 (total time) ‡ |
| Fig. 4 median speedup of the converged configuration over the recommended one, car | §5.1, Fig. 4 | 1.02–1.04 | 1.83 (render time) / 7.79 (total time) |
| Fig. 4 median speedup of the converged configuration over the recommended one, buddha | §5.1, Fig. 4 | 1.02–1.04 | 1.27 (render time) / n/a (total time) |
| Geo-mean speedup over the search, RBF, render time | §5.2.2, Fig. 6 | 1.04 | 1.03 |

The paper measured on ...

## Per scene
"""


def test_fig4_rows_fold_into_one_range_per_objective_and_other_rows_stay():
    block = results_block(SUMMARY)
    lines = block.splitlines()
    assert lines[0] == ("*Reproduction summary: profile `default`, generated 2026-01-01 10:00 UTC on "
                        "Some CPU (2 logical cores); speedups and fractions are geometric means*")
    fig4 = next(line for line in lines if line.startswith("| Fig. 4"))
    assert "range over 3 scenes" in fig4 and "sponza 1.11, others 1.02–1.04" in fig4
    assert "1.27–1.83 (render time) / 3.33–7.79 (total time)" in fig4  # n/a is left out of the range
    assert "| Speedup over search, RBF, render time | §5.2.2, Fig. 6 | 1.04 | 1.03 |" in lines
    assert sum(line.startswith("| Fig. 4") for line in lines) == 1
    # the run's size first, the marks kept and explained
    table = [line for line in lines if line.startswith("| ")]
    assert table[1] == "| Iterations per search N | §5.2.1 | 80 | 40 |"
    assert table[2].startswith("| Fig. 4") and table[2].endswith("(total time) ‡ |")
    assert lines[-1].startswith("† depends on the number of iterations N directly")


def test_update_replaces_only_the_marked_block(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{BEGIN}\nold table\n{END}\nafter\n", encoding="utf-8")
    summary = tmp_path / "summary.md"
    summary.write_text(SUMMARY, encoding="utf-8")
    update_readme(readme, summary)
    text = readme.read_text(encoding="utf-8")
    assert text.startswith("intro\n" + BEGIN + "\n*Reproduction summary") and text.endswith(END + "\nafter\n")
    assert "old table" not in text
    update_readme(readme, summary)  # idempotent
    assert readme.read_text(encoding="utf-8") == text


def test_a_summary_without_the_comparison_names_the_file(tmp_path):
    summary = tmp_path / "summary.md"
    summary.write_text("# Reproduction summary\n\nnothing here\n", encoding="utf-8")
    with pytest.raises(SummaryFormatError, match=str(summary)):
        results_block(summary.read_text(), source=str(summary))
    readme = tmp_path / "README.md"
    readme.write_text(f"{BEGIN}\n{END}\n", encoding="utf-8")
    assert main(["--summary", str(summary), "--readme", str(readme)]) == 2
    assert readme.read_text(encoding="utf-8") == f"{BEGIN}\n{END}\n"  # untouched


def test_a_readme_without_markers_is_refused(tmp_path):
    summary = tmp_path / "summary.md"
    summary.write_text(SUMMARY, encoding="utf-8")
    readme = tmp_path / "README.md"
    readme.write_text("no markers\n", encoding="utf-8")
    with pytest.raises(SummaryFormatError, match="README.md: needs exactly one"):
        update_readme(readme, summary)


def test_missing_files_are_named_by_option(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--summary", str(tmp_path / "nope.md")])
    assert exit_info.value.code == 2
    assert "--summary" in capsys.readouterr().err


INTERVALS = """
## Intervals and the paper

Percentile bootstrap intervals (...). ≠ marks a paper value outside our interval.

| Headline number | Paper | Ours, confirmed [95% interval] | Ours, single [95% interval] |
|---|---|---|---|
| Fig. 4 median speedup, sponza, render time | 1.11 | 1.27 [0.83–1.42] | 1.43 [1.27–1.48] ≠ |
| Fig. 4 median speedup, car, render time | 1.02–1.04 | 1.83 [1.6–2.1] ≠ | 1.33 [1.14–1.37] ≠ |
| Fig. 4 median speedup, car, total time | 1.02–1.04 | 7.79 [4.67–9.1] ≠ | 4.51 [4.34–5.16] ≠ |
| Geo-mean speedup over the search, RBF, render time | 1.04 | 1.26 [0.952–1.62] | 1.31 [1.09–1.63] ≠ |
| Geo-mean overhead reduction, RBF, render time, car | 79.2% | 65.9% [32.3%–93.6%] (car) | 39.6% [8.5%–66.7%] ≠ (sponza) |

Against the paper ...
"""


def test_with_intervals_the_headline_rows_carry_them_and_fig4_folds_per_objective():
    text = SUMMARY.replace("## Per scene", INTERVALS + "\n## Per scene")
    lines = results_block(text).splitlines()
    table = [line for line in lines if line.startswith("| ")]
    assert table[0] == ("| result | paper | ours, confirmed [95% interval] | "
                        "ours, single [95% interval] |")
    assert table[1] == "| Iterations per search N | 80 | 40 |  |"
    assert ("| Fig. 4 median speedup, render time, range over 2 scenes | sponza 1.11, others "
            "1.02–1.04 | 1.27–1.83 (paper outside 1 of 2) | 1.33–1.43 (paper outside 2 of 2) |"
            in table)
    assert any(line.startswith("| Fig. 4 median speedup, total time, range over 1 scene | ")
               and "7.79–7.79 (paper outside 1 of 1)" in line for line in table)
    assert ("| Speedup over search, RBF, render time | 1.04 | 1.26 [0.952–1.62] | "
            "1.31 [1.09–1.63] ≠ |" in table)
    # a cell names its scene only where it is not the row's
    assert ("| Overhead reduction, RBF, render time, car | 79.2% | 65.9% [32.3%–93.6%] | "
            "39.6% [8.5%–66.7%] ≠ (sponza) |" in table)
    # the comparison table's single values are not repeated beside the intervals
    assert not any("| 1.03 |" in line for line in table)
    assert "≠: the paper's value lies outside" in lines[-1]
