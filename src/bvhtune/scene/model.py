"""The in-memory scene: triangles, meshes, materials, environment and camera control points.

A :class:`Scene` is what every later stage reads (docs/ARCHITECTURE.md, "bvhtune.scene"):
flat triangle arrays that go straight to the BVH builder (float32 vertices, int32 indices),
a mesh id and a material id per triangle, the material list, the environment and the
control points of the scene's camera spline (§5.2.1).

The arrays are made read-only when a scene is created, so values derived from them (the
triangle areas, the bounding box, the camera-independent Table 2 indicators) can be computed
once and cached on the scene without going stale.

Lights (§3.1, Table 2 "Number of lights"): an *area light* is a triangle whose material has
non-zero emission (``kind == "emissive"``); the environment is a light when it emits.

Textures (issue 17): a material may carry a colour map (``Material.texture``, MTL
``map_Kd``, which replaces ``albedo`` where the surface has texture coordinates) and a
cut-out mask (``Material.alpha_texture``, MTL ``map_d``: a hit where the mask is below 0.5
is no hit).  ``Scene.uvs`` holds one texture coordinate per vertex; a per-vertex UV is a
per-corner UV, because vertices are never merged: the OBJ reader makes every distinct
``v/vt`` pair its own vertex, so a UV seam is two vertices at one position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
import numpy as np

from bvhtune.scene.cameras import Camera
from bvhtune.scene.textures import Texture

__all__ = ["MATERIAL_KINDS", "Material", "Environment", "Scene", "diffuse_fraction",
           "triangle_areas"]

#: the renderer's material models (§3.1): Lambertian, ideal mirror, Fresnel dielectric,
#: anisotropic GGX, and Lambertian emitter (area light)
MATERIAL_KINDS = ("diffuse", "specular", "dielectric", "glossy", "emissive")


def _vector3(value, what: str, *, nonnegative: bool = False) -> np.ndarray:
    """Return ``value`` as a read-only float64 (3,) array; a scalar is broadcast."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise ValueError(f"{what} must be 3 numbers, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite, got {value!r}")
    if nonnegative and np.any(arr < 0):
        raise ValueError(f"{what} must be non-negative, got {value!r}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Material:
    """One surface material of the §3.1 path tracer.

    ``kind`` is one of :data:`MATERIAL_KINDS`.  ``albedo`` is the reflectance (diffuse
    colour, mirror/GGX tint, or the transmission tint of a dielectric), ``emission`` the
    radiance of an emitter (non-zero exactly when ``kind == "emissive"``), ``ior`` the index
    of refraction (dielectrics, and the Fresnel term of glossy surfaces) and ``roughness``
    the GGX ``(alpha_x, alpha_y)`` of glossy surfaces (anisotropic when they differ).

    ``texture`` (a :class:`~bvhtune.scene.textures.Texture` or None) is the colour map of a
    diffuse or emissive surface: where the surface has texture coordinates it replaces
    ``albedo``, which then holds the map's mean linear colour (what the class decision and
    the ``diffuse_ratio`` indicator use).  ``alpha_texture`` is the cut-out mask of any kind.
    """

    name: str
    kind: str = "diffuse"
    albedo: np.ndarray = (0.8, 0.8, 0.8)
    emission: np.ndarray = (0.0, 0.0, 0.0)
    ior: float = 1.5
    roughness: tuple[float, float] = (0.2, 0.2)
    texture: Texture | None = None
    alpha_texture: Texture | None = None

    def __post_init__(self):
        where = f"material {self.name!r}"
        for key in ("texture", "alpha_texture"):
            value = getattr(self, key)
            if value is not None and not isinstance(value, Texture):
                raise ValueError(f"{where}: {key} must be a Texture or None, got {value!r}")
        if self.texture is not None and self.kind not in ("diffuse", "emissive"):
            raise ValueError(f"{where}: only diffuse and emissive materials take a colour "
                             f"texture (kind {self.kind!r})")
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"material name must be a non-empty string, got {self.name!r}")
        if self.kind not in MATERIAL_KINDS:
            raise ValueError(f"{where}: kind must be one of {', '.join(MATERIAL_KINDS)}, "
                             f"got {self.kind!r}")
        albedo = _vector3(self.albedo, f"{where}: albedo", nonnegative=True)
        if np.any(albedo > 1.0):
            raise ValueError(f"{where}: albedo must be in [0, 1], got {albedo.tolist()}")
        emission = _vector3(self.emission, f"{where}: emission", nonnegative=True)
        emits = bool(np.any(emission > 0))
        if self.kind == "emissive" and not emits:
            raise ValueError(f"{where}: kind 'emissive' needs a positive emission")
        if self.kind != "emissive" and emits:
            raise ValueError(f"{where}: only kind 'emissive' may have emission "
                             f"(got kind {self.kind!r} with emission {emission.tolist()})")
        ior = float(self.ior)
        if not math.isfinite(ior) or ior < 1.0:
            raise ValueError(f"{where}: ior must be a finite number >= 1, got {self.ior!r}")
        rough = np.asarray(self.roughness, dtype=np.float64).reshape(-1)
        if rough.size == 1:
            rough = np.repeat(rough, 2)
        if rough.shape != (2,) or not np.all(np.isfinite(rough)) or np.any(rough <= 0) \
                or np.any(rough > 1):
            raise ValueError(f"{where}: roughness must be one or two numbers in (0, 1] "
                             f"(GGX alpha_x, alpha_y), got {self.roughness!r}")
        object.__setattr__(self, "albedo", albedo)
        object.__setattr__(self, "emission", emission)
        object.__setattr__(self, "ior", ior)
        object.__setattr__(self, "roughness", (float(rough[0]), float(rough[1])))

    @property
    def emits(self) -> bool:
        return self.kind == "emissive"

    def __eq__(self, other):
        if not isinstance(other, Material):
            return NotImplemented
        return (self.name, self.kind, self.ior, self.roughness, self.texture,
                self.alpha_texture) == \
            (other.name, other.kind, other.ior, other.roughness, other.texture,
             other.alpha_texture) \
            and np.array_equal(self.albedo, other.albedo) \
            and np.array_equal(self.emission, other.emission)

    __hash__ = None


def diffuse_fraction(material: Material) -> float:
    """The share of diffuse reflection of one material, for Table 2's "Diffuse Ratio".

    §3.2: the diffuse ratio is "a measure of the average specularity of the surfaces using
    material properties", between zero and one, and zero for transparent or mirror-like
    surfaces.  Here: diffuse and emissive (Lambertian emitters) surfaces count 1, mirrors
    and dielectrics 0, and a glossy GGX surface ``sqrt(alpha_x * alpha_y)``, which goes from
    0 for a mirror-like lobe to 1 for the widest lobe GGX allows here (alpha = 1).
    """
    if material.kind in ("diffuse", "emissive"):
        return 1.0
    if material.kind in ("specular", "dielectric"):
        return 0.0
    ax, ay = material.roughness
    return float(min(1.0, math.sqrt(ax * ay)))


def triangle_areas(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Areas (float64) of the triangles (T,3) over the vertices (V,3), computed in float64
    component by component (faster than ``np.cross`` on (T,3) arrays)."""
    v = np.asarray(vertices, dtype=np.float64)
    a = v[triangles[:, 0]]
    e1 = v[triangles[:, 1]] - a
    e2 = v[triangles[:, 2]] - a
    cx = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    cy = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    cz = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz)


@dataclass(frozen=True, eq=False)
class Environment:
    """Environment radiance: ``top`` towards +y, ``bottom`` towards -y, blended linearly by
    the direction's y component (uniform when the two are equal).  Black emits nothing."""

    top: np.ndarray = (0.0, 0.0, 0.0)
    bottom: np.ndarray = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "top", _vector3(self.top, "environment top", nonnegative=True))
        object.__setattr__(self, "bottom",
                           _vector3(self.bottom, "environment bottom", nonnegative=True))

    @property
    def emits(self) -> bool:
        """True when the environment is a light source (Table 2 counts it as one)."""
        return bool(np.any(self.top > 0) or np.any(self.bottom > 0))

    def radiance(self, directions: np.ndarray) -> np.ndarray:
        """Radiance (N,3) seen along unit ``directions`` (N,3)."""
        d = np.asarray(directions, dtype=np.float64)
        w = 0.5 * (np.clip(d[..., 1], -1.0, 1.0) + 1.0)
        return self.bottom + w[..., None] * (self.top - self.bottom)

    def __eq__(self, other):
        if not isinstance(other, Environment):
            return NotImplemented
        return np.array_equal(self.top, other.top) and np.array_equal(self.bottom, other.bottom)

    __hash__ = None


@dataclass(eq=False)
class Scene:
    """A triangle scene ready for the BVH builder and the renderer.

    ``vertices`` float32 (V,3); ``triangles`` int32 (T,3) into ``vertices``;
    ``triangle_mesh`` int32 (T,) into ``mesh_names``; ``triangle_material`` int32 (T,) into
    ``materials``; ``camera_points`` the control points of the camera spline (§5.2.1);
    ``source`` the file the scene came from (used in error messages).

    The arrays are read-only: derived values are cached on the scene (see the module
    docstring).  Build a new scene rather than editing one.
    """

    name: str
    vertices: np.ndarray
    triangles: np.ndarray
    triangle_mesh: np.ndarray
    triangle_material: np.ndarray
    mesh_names: list[str]
    materials: list[Material]
    environment: Environment = field(default_factory=Environment)
    camera_points: list[Camera] = field(default_factory=list)
    source: str = "<memory>"
    #: where the geometry comes from: "stand-in <generator>" (§5's scenes, generated) or
    #: "meshes" (real mesh files)
    origin: str = "meshes"
    #: texture coordinates, float32 (V, 2) per vertex (OBJ ``vt``: v = 0 is the image's
    #: bottom row), or None when no material has a texture
    uvs: np.ndarray | None = None
    #: values derived from the (read-only) arrays, filled on first use by the stages that
    #: need them (e.g. the camera-independent Table 2 indicators)
    _derived: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        where = f"scene {self.name!r} ({self.source})"
        vertices = np.ascontiguousarray(self.vertices, dtype=np.float32)
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise ValueError(f"{where}: vertices must have shape (V, 3), got {vertices.shape}")
        if not np.all(np.isfinite(vertices)):
            bad = int(np.count_nonzero(~np.all(np.isfinite(vertices), axis=1)))
            raise ValueError(f"{where}: {bad} vertices are NaN or infinite")
        triangles = np.asarray(self.triangles)
        if triangles.ndim != 2 or triangles.shape[1] != 3:
            raise ValueError(f"{where}: triangles must have shape (T, 3), got {triangles.shape}")
        if triangles.shape[0] == 0:
            raise ValueError(f"{where}: the scene has no triangles")
        if not np.issubdtype(triangles.dtype, np.integer):
            raise ValueError(f"{where}: triangle indices must be integers")
        if triangles.min() < 0 or triangles.max() >= len(vertices):
            raise ValueError(f"{where}: triangle indices must lie in [0, {len(vertices)})")
        if len(vertices) >= 2**31:
            raise ValueError(f"{where}: too many vertices for int32 indices")
        triangles = np.ascontiguousarray(triangles, dtype=np.int32)
        count = triangles.shape[0]
        mesh = self._index_array(self.triangle_mesh, count, len(self.mesh_names),
                                 "triangle_mesh", "mesh_names", where)
        material = self._index_array(self.triangle_material, count, len(self.materials),
                                     "triangle_material", "materials", where)
        self.mesh_names = [str(n) for n in self.mesh_names]
        self.materials = list(self.materials)
        for m in self.materials:
            if not isinstance(m, Material):
                raise ValueError(f"{where}: materials must be Material objects, got {m!r}")
        names = [m.name for m in self.materials]
        if len(set(names)) != len(names):
            raise ValueError(f"{where}: material names must be unique, got {names}")
        if not isinstance(self.environment, Environment):
            raise ValueError(f"{where}: environment must be an Environment")
        self.camera_points = list(self.camera_points)
        uvs = self.uvs
        if uvs is not None:
            uvs = np.ascontiguousarray(uvs, dtype=np.float32)
            if uvs.shape != (len(vertices), 2):
                raise ValueError(f"{where}: uvs must have shape ({len(vertices)}, 2), got "
                                 f"{uvs.shape}")
            if not np.all(np.isfinite(uvs)):
                raise ValueError(f"{where}: texture coordinates must be finite")
            uvs.setflags(write=False)
        elif any(m.texture is not None or m.alpha_texture is not None for m in self.materials):
            raise ValueError(f"{where}: textured materials need texture coordinates (uvs)")
        self.uvs = uvs
        for arr in (vertices, triangles, mesh, material):
            arr.setflags(write=False)
        self.vertices, self.triangles = vertices, triangles
        self.triangle_mesh, self.triangle_material = mesh, material

    @staticmethod
    def _index_array(values, count, limit, what, into, where) -> np.ndarray:
        arr = np.asarray(values)
        if arr.shape != (count,):
            raise ValueError(f"{where}: {what} must have shape ({count},), got {arr.shape}")
        if not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(f"{where}: {what} must be integers")
        if count and (arr.min() < 0 or arr.max() >= limit):
            raise ValueError(f"{where}: {what} must index {into} (0..{limit - 1})")
        return np.ascontiguousarray(arr, dtype=np.int32)

    # ----------------------------------------------------------------- derived values
    @property
    def num_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def num_meshes(self) -> int:
        return len(self.mesh_names)

    @cached_property
    def triangle_areas(self) -> np.ndarray:
        """Area of every triangle, float64 (T,), in scene units squared."""
        areas = triangle_areas(self.vertices, self.triangles)
        areas.setflags(write=False)
        return areas

    @cached_property
    def bounds(self) -> np.ndarray:
        """Axis-aligned bounding box (2,3) float64 of the vertices the triangles use."""
        used = np.zeros(len(self.vertices), dtype=bool)
        used[self.triangles.reshape(-1)] = True
        vertices = self.vertices if used.all() else self.vertices[used]
        box = np.stack([vertices.min(axis=0), vertices.max(axis=0)]).astype(np.float64)
        box.setflags(write=False)
        return box

    @property
    def diagonal(self) -> float:
        """Length of the bounding-box diagonal (Table 2 "Extent", §3.2)."""
        lo, hi = self.bounds
        return float(np.linalg.norm(hi - lo))

    @cached_property
    def emissive_materials(self) -> np.ndarray:
        """Bool (M,): which materials emit."""
        flags = np.array([m.emits for m in self.materials], dtype=bool)
        flags.setflags(write=False)
        return flags

    @cached_property
    def light_triangles(self) -> np.ndarray:
        """Indices (int64) of the area-light triangles (emissive material)."""
        idx = np.flatnonzero(self.emissive_materials[self.triangle_material])
        idx.setflags(write=False)
        return idx

    def material_kinds(self) -> dict[str, int]:
        """Triangle count per material kind (all five kinds, zero when absent)."""
        per_material = np.bincount(self.triangle_material, minlength=len(self.materials))
        counts = {kind: 0 for kind in MATERIAL_KINDS}
        for m, n in zip(self.materials, per_material):
            counts[m.kind] += int(n)
        return counts

    def material_index(self, name: str) -> int:
        for i, m in enumerate(self.materials):
            if m.name == name:
                return i
        raise KeyError(f"scene {self.name!r} has no material {name!r}")

    def summary(self) -> dict:
        """Plain-data description (for ``bvhtune scene-info``)."""
        lights = int(np.unique(self.triangle_mesh[self.light_triangles]).size)
        return {
            "name": self.name,
            "source": str(self.source),
            "origin": self.origin,
            "triangles": self.num_triangles,
            "vertices": int(self.vertices.shape[0]),
            "meshes": self.num_meshes,
            "area_lights": lights,
            "environment_light": self.environment.emits,
            "lights": lights + int(self.environment.emits),
            "materials": len(self.materials),
            "textures": len({t for m in self.materials for t in (m.texture, m.alpha_texture)
                             if t is not None}),
            "alpha_tested_triangles": int(np.count_nonzero(
                np.array([m.alpha_texture is not None for m in self.materials],
                         dtype=bool)[self.triangle_material])),
            "materials_by_kind": {kind: sum(m.kind == kind for m in self.materials)
                                  for kind in MATERIAL_KINDS},
            "triangles_by_material_kind": self.material_kinds(),
            "extent": self.diagonal,
            "bounds": self.bounds.tolist(),
            "camera_points": len(self.camera_points),
        }
