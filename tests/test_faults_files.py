"""Files written by the atomic-write helper get the mode ``open()`` would give them (0666
minus the umask), not mkstemp's owner-only 0600 (issue 14, item 7)."""

from __future__ import annotations

import os
import stat

import pandas as pd
import pytest

from bvhtune.atomic import current_umask, write_csv_atomic, write_json_atomic, write_text_atomic


@pytest.fixture
def umask():
    """Set the umask for one test and restore it afterwards."""
    saved = os.umask(0o022)
    os.umask(saved)

    def set_mask(mask):
        os.umask(mask)
        return mask

    yield set_mask
    os.umask(saved)


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002, 0o077])
def test_atomic_writes_respect_the_umask(mask, umask, tmp_path):
    umask(mask)
    assert current_umask() == mask
    written = [
        write_text_atomic(tmp_path / "a.md", "text\n"),
        write_json_atomic(tmp_path / "b.json", {"x": 1}),
        write_csv_atomic(pd.DataFrame({"x": [1]}), tmp_path / "c.csv"),
    ]
    plain = tmp_path / "plain.txt"
    plain.write_text("reference")  # what open() gives under this umask
    for path in written:
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask, path
        assert stat.S_IMODE(path.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.md", "b.json", "c.csv",
                                                          "plain.txt"]
