"""Which sources the render kernels' numba cache stamp fingerprints
(bvhtune.render._kernel_cache.DEPENDENCIES).

A cached kernel must be recompiled when code it compiles in changes (else an edited traversal
would be timed through the old one), and need not be when only its Python callers change
(editing session.py used to recompile all three widths, about 34 s here)."""
import ast
from pathlib import Path

from bvhtune.render import _kernel_cache

RENDER = Path(_kernel_cache.__file__).resolve().parent
BVH = RENDER.parent / "bvh"
LISTED = {p.resolve() for p in _kernel_cache.DEPENDENCIES}


def _imported_modules(path: Path) -> set[Path]:
    """bvhtune.render and bvhtune.bvh modules that ``path`` imports from."""
    package = path.parent
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1:
                names = [node.module] if node.module else [a.name for a in node.names]
                found |= {package / f"{name}.py" for name in names}
            elif node.module and node.module.split(".")[:2] in (["bvhtune", "render"],
                                                                 ["bvhtune", "bvh"]):
                parts = node.module.split(".")
                base = RENDER if parts[1] == "render" else BVH
                names = parts[2:3] or [a.name for a in node.names]
                found |= {base / f"{name}.py" for name in names}
    return {p.resolve() for p in found if p.exists()}


def test_every_render_module_with_numba_code_is_fingerprinted():
    for path in RENDER.glob("*.py"):
        assert (path.resolve() in LISTED) == _kernel_cache.defines_numba_code(path), path.name
    assert (RENDER / "integrator.py").resolve() in LISTED
    assert {(BVH / n).resolve() for n in ("traverse.py", "pointers.py", "flat.py")} <= LISTED


def test_the_kernels_callers_are_not_fingerprinted():
    for name in ("session.py", "bench.py", "preview.py", "film.py"):
        assert (RENDER / name).resolve() not in LISTED, name


def test_fingerprinted_modules_import_only_fingerprinted_code():
    # the kernels' modules take code only from each other; _kernel_cache is imported for the
    # binding itself, bvh's cache_lock only serialises numba's cache writes, and gc_pause
    # (no numba code) only wraps render_frame's timed call in Python
    allowed = LISTED | {(RENDER / "_kernel_cache.py").resolve(), (BVH / "cache_lock.py").resolve(),
                        (BVH / "gc_pause.py").resolve()}
    assert not _kernel_cache.defines_numba_code(BVH / "gc_pause.py")
    for path in LISTED:
        imported = _imported_modules(path)
        assert imported <= allowed, (path.name, sorted(p.name for p in imported - allowed))
    # and the parser does see the imports it checks
    assert (BVH / "traverse.py").resolve() in _imported_modules(RENDER / "integrator.py")
    assert (RENDER / "sampling.py").resolve() in _imported_modules(RENDER / "lights.py")
