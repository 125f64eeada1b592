"""Meshes and rays shared by the BVH tests (real files via trimesh, and procedural ones)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import trimesh

#: the real test meshes, inside the repository (scenes/meshes/SOURCES.md)
MESHES = Path(__file__).resolve().parents[1] / "scenes" / "meshes"


@lru_cache(maxsize=None)
def load(name: str):
    """(vertices float32, triangles int32) of a named test mesh."""
    if name == "icosphere":
        mesh = trimesh.creation.icosphere(subdivisions=3)
        return np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.int32)
    if name == "soup":
        # large and small triangles mixed, as sponza mixes walls and details (§5)
        rng = np.random.default_rng(7)
        centres = rng.random((3000, 1, 3)) * 10.0
        sizes = np.where(rng.random((3000, 1, 1)) < 0.05, 4.0, 0.05)
        vertices = (centres + rng.normal(size=(3000, 3, 3)) * sizes).reshape(-1, 3)
        return vertices.astype(np.float32), np.arange(9000, dtype=np.int32).reshape(-1, 3)
    if name == "slivers":
        # long thin diagonal triangles: spatial splits (quality 3) pay off here
        rng = np.random.default_rng(3)
        a = rng.random((400, 3)) * 10.0
        b = a + np.array([8.0, 8.0, 8.0]) * rng.choice([-1, 1], (400, 1))
        c = a + rng.normal(size=(400, 3)) * 0.05
        vertices = np.stack([a, b, c], axis=1).reshape(-1, 3)
        return vertices.astype(np.float32), np.arange(1200, dtype=np.int32).reshape(-1, 3)
    mesh = trimesh.load(MESHES / name, force="mesh", process=False)
    return np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.int32)


def random_rays(vertices, n, seed=0):
    """Incoherent rays: random origins in the (slightly enlarged) box, random directions."""
    rng = np.random.default_rng(seed)
    lo = vertices.min(axis=0).astype(np.float64)
    hi = vertices.max(axis=0).astype(np.float64)
    pad = 0.1 * (hi - lo)
    origins = lo - pad + rng.random((n, 3)) * (hi - lo + 2 * pad)
    directions = rng.normal(size=(n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return origins, directions


@lru_cache(maxsize=None)
def embree_reference(name: str, n: int, seed: int = 0):
    """Embree's own closest hits (embreex, rtcIntersect1) for the named mesh's random rays."""
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    vertices, triangles = load(name)
    origins, directions = random_rays(vertices, n, seed)
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, vertices[triangles])
    out = scene.run(origins.astype(np.float32), directions.astype(np.float32),
                    query="INTERSECT", output=1)
    prim = np.asarray(out["primID"]).astype(np.int64)
    prim[prim == 2**32 - 1] = -1
    t = np.where(prim >= 0, np.asarray(out["tfar"], np.float64), np.inf)
    return origins, directions, t, prim
