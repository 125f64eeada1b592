"""The repository stands alone: what its tests, scenes and pipeline read is inside it, the README's
commands are the ones CI runs, and every reference document is reachable from the README."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
STAGE_FOLDERS = ["src", "tests", "scenes", "config", "workflow"]
TEXT_SUFFIXES = {".py", ".smk", ".yaml", ".yml", ".md", ".rst", ".toml", ".cfg", ".txt", ".json"}


def readme_commands() -> list[str]:
    """The README's fenced bash blocks, in order (the first two are the run and the test command)."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    return [block.strip() for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S)]


def text_files(folder: str):
    for path in sorted((REPO / folder).rglob("*")):
        if path.is_file() and path.suffix in TEXT_SUFFIXES and "__pycache__" not in path.parts \
                and not any(part.endswith(".egg-info") for part in path.parts):
            yield path


def test_ci_runs_the_readme_test_command_in_a_fresh_clone():
    commands = readme_commands()
    assert len(commands) >= 2, "the README must start with the run command and the test command"
    run_command, test_command = commands[0], commands[1]
    assert "snakemake --cores 2" in run_command and "pytest" in test_command
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8")
    assert test_command in ci.splitlines(), ".ci/run must run the README's test command verbatim"
    # ... in a clone made in an empty temporary folder, not in the checkout itself
    assert re.search(r"mktemp -d", ci) and re.search(r"git clone\b.*\$scratch/x", ci)
    clone_at = next(i for i, line in enumerate(ci.splitlines()) if line.startswith("git clone"))
    test_at = ci.splitlines().index(test_command)
    assert clone_at < test_at


@pytest.mark.parametrize("folder", STAGE_FOLDERS)
def test_no_file_refers_to_a_folder_beside_the_clone(folder):
    offenders = []
    for path in text_files(folder):
        if path == Path(__file__).resolve():
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            # "../shared", an absolute /work/shared, or a path built as ... / "shared" / ...
            if re.search(r"(\.\./)+shared\b|/work/shared|shared/scenes|/ *[\"']shared[\"']", line):
                offenders.append(f"{path.relative_to(REPO)}:{number}: {line.strip()}")
    assert not offenders, "paths that leave the repository:\n" + "\n".join(offenders)


def test_every_scene_mesh_file_lies_inside_the_repository():
    checked = 0
    for scene_file in sorted((REPO / "scenes").glob("*.yaml")):
        spec = yaml.safe_load(scene_file.read_text(encoding="utf-8"))
        for i, mesh in enumerate(spec.get("meshes") or []):
            target = (scene_file.parent / mesh["file"]).resolve()
            assert target.is_relative_to(REPO), f"{scene_file.name}: meshes[{i}].file leaves the repository"
            assert target.is_file(), f"{scene_file.name}: meshes[{i}].file {mesh['file']} does not exist"
            checked += 1
    assert checked >= 1  # cornell_box.yaml is a mesh scene


@pytest.mark.parametrize("profile", sorted(p.name for p in (REPO / "config").glob("*.yaml")))
def test_profile_paths_stay_inside_the_repository(profile):
    config = yaml.safe_load((REPO / "config" / profile).read_text(encoding="utf-8"))
    for key in ("results", "scene_dir"):
        if key in config:
            assert (REPO / config[key]).resolve().is_relative_to(REPO), f"{profile}: {key} leaves the repository"


def test_the_test_meshes_and_their_sources_are_committed(mesh_dir):
    names = {"bunny.obj", "CornellBox-Original.obj", "CornellBox-Original.mtl", "CornellBox-Sphere.obj",
             "CornellBox-Sphere.mtl"}
    assert names <= {p.name for p in mesh_dir.iterdir()}
    sources = (mesh_dir / "SOURCES.md").read_text(encoding="utf-8")
    for name in names - {"CornellBox-Original.mtl", "CornellBox-Sphere.mtl"}:
        assert f"`{name}`" in sources or name in sources, f"SOURCES.md does not say where {name} comes from"
    assert "licence" in sources.lower()


def test_readme_is_short_and_links_every_reference_document():
    readme = REPO / "README.md"
    assert readme.stat().st_size <= 12 * 1024, f"README.md is {readme.stat().st_size} bytes (at most 12 kB)"
    text = readme.read_text(encoding="utf-8")
    for doc in sorted((REPO / "docs").glob("*.md")):
        assert f"(docs/{doc.name})" in text, f"docs/{doc.name} is not linked from the README"


@pytest.mark.parametrize("document", ["README.md"] + sorted(f"docs/{p.name}" for p in (REPO / "docs").glob("*.md")))
def test_relative_links_resolve(document):
    path = REPO / document
    text = path.read_text(encoding="utf-8")
    broken = []
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://", target) or target.startswith("#"):
            continue
        file_part = target.split("#", 1)[0]
        resolved = (path.parent / file_part).resolve()
        if not resolved.exists() or not resolved.is_relative_to(REPO):
            broken.append(target)
    assert not broken, f"{document}: links that do not resolve inside the repository: {broken}"
