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


def write_box_scene(folder: Path, mesh_dir: Path, n_cameras: int) -> tuple[Path, Path]:
    """A scene file on the Cornell box with two control points, and ``n_cameras`` cameras
    along its path: the inputs of the tune-stage tests."""
    from bvhtune.scene import camera_path, load_scene, write_cameras

    scene_file = folder / "box.yaml"
    scene_file.write_text(
        "name: box\n"
        f"meshes:\n  - file: {mesh_dir / 'CornellBox-Original.obj'}\n"
        "cameras:\n"
        "  - {position: [0, 1, 3.4], target: [0, 1, 0], vertical_fov: 40}\n"
        "  - {position: [0.6, 1.3, 2.6], target: [0, 0.9, 0], vertical_fov: 45}\n"
    )
    cameras_file = folder / "cams.csv"
    write_cameras(camera_path(load_scene(scene_file), n=n_cameras), cameras_file)
    return scene_file, cameras_file
