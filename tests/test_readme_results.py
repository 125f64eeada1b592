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
