"""Shared fixtures: paths to the real test meshes in ``scenes/meshes`` (see its SOURCES.md)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TEST_MESHES = REPO / "scenes" / "meshes"


@pytest.fixture(scope="session")
def mesh_dir() -> Path:
    if not TEST_MESHES.is_dir():
        pytest.fail(f"test meshes not found: {TEST_MESHES} (they are part of the repository)")
    return TEST_MESHES


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO
