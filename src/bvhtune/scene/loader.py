"""Scene files (YAML) and real meshes (through trimesh) -> :class:`~bvhtune.scene.model.Scene`.

A scene file says only what a scene has: its geometry (mesh files, or one of the seven
procedural stand-ins of §5 with its settings), its materials, its lights, its environment
and the control points of its camera path (§5.2.1).  Everything else has the one default
given below.  Relative paths are relative to the scene file.

Schema (``key: type = default``)::

    name: str = <file stem>
    generator:                      # a stand-in (bvhtune.scene.standins); or `meshes`
      name: str                     # required: sponza, gallery, vokselia_spawn, conference,
                                    #   fireplace_room, buddha or car
      seed: int = 0                 # seeds every random choice of the generator
      detail: number = 1.0          # scales the triangle count (~ linearly)
      paper_detail: number = <detail>   # the detail of the paper profile (detail="paper")
      settings: mapping = {}        # the generator's own keyword settings
    meshes:                         # real mesh files; or `generator` (exactly one of them)
      - file: path                  # required: .obj (+ .mtl), .ply, .stl, .glb, .gltf
        name: str = <file stem>     # prefix of the mesh names, "<name>/<part>"
        material: str = <the file's own materials, else "default">
                                    # one material for every triangle of the file
        transform:                  # = identity; applied as scale, then rotate, then translate
          scale: number | [x, y, z] = 1
          rotate: [x, y, z] = [0, 0, 0]      # degrees, about x, then y, then z
          translate: [x, y, z] = [0, 0, 0]
          matrix: 4 x 4 list                 # instead of the three above
    materials:                      # = {}; name -> material; a name the files also define
      <name>:                       #   replaces the file's material
        kind: str = diffuse         # diffuse, specular, dielectric, glossy or emissive
        albedo: [r, g, b] | number = 0.8
        emission: [r, g, b] | number = 0    # > 0 exactly for kind emissive
        ior: number = 1.5
        roughness: number | [alpha_x, alpha_y] = 0.2   # GGX alpha (glossy)
    lights:                         # = []; quad area lights, each its own mesh
      - corners: [p0, p1, p2, p3]   # required; triangles (p0 p1 p2), (p0 p2 p3); the light
                                    #   faces (p1 - p0) x (p2 - p0)
        material: str               # required: an emissive material
        name: str = light_<index>
    ground:                         # = none; a square floor quad, the mesh "ground", facing +y
      height: number = <lowest y of the scene's geometry>
      size: number = <4 x the bounding-box diagonal>   # side, centred under the box's centre
      material: str = default       # "default" or a material defined under materials
    environment:                    # = black (no environment light)
      top: [r, g, b] | number = 0   # radiance towards +y
      bottom: [r, g, b] | number = 0   # radiance towards -y (blended by direction y)
    cameras:                        # = a half orbit around the bounding box
      - position: [x, y, z]         # required           (cameras.default_camera_points)
        target: [x, y, z]           # required
        vertical_fov: number = 45   # degrees
    cameras: auto                   # or: generated from the geometry (bvhtune.scene.autopath)
    cameras:                        #   with settings:
      kind: orbit | walk = <walk if the geometry encloses its centre, else orbit>
      n: int = 6                    # control points
      margin: number = <5% of the bounding-box diagonal>   # walk: distance kept from triangles
      vertical_fov: number = 60

An unknown key, a missing required key, a value of the wrong type, a missing mesh file, a
material name that nothing defines, NaN or infinite vertices, and a scene without triangles
are errors (:class:`SceneFileError`, a ``ValueError``) that name the file and the key.

Decisions the paper leaves open:

* **Degenerate triangles** (a repeated vertex index, or an area at most 1e-14 times the
  squared bounding-box diagonal, i.e. zero within float32 precision) are *dropped* with a
  :class:`SceneWarning` giving their count: they cannot be hit, and an emissive one would
  break light sampling (its pdf divides by the area).  Vertices no triangle uses are
  dropped silently.
* **A missing .mtl** (``scenes/meshes/bunny.obj`` names one that does not exist) gives a
  warning, and the file's triangles get the ``default`` material (or the mesh's
  ``material``).
* **OBJ/MTL -> renderer materials**, read as the MTL specification means them (first rule
  that applies): ``Ke`` > 0 -> emissive (emission Ke, albedo Kd); light passes, i.e.
  dissolve ``d`` < 1 (or ``Tr`` > 0, ``Tr = 1 - d``), or a transparent ``illum`` (4, 6, 7, 9)
  with a transmission filter ``Tf`` that is neither the exporters' default ``1 1 1`` nor
  ``0 0 0`` (McGuire's glass sphere: ``illum 7``, ``Tf 0.1 0.1 0.1``, no ``d``) -> dielectric
  (ior Ni when > 1, else 1.5; clear glass: the filter colour is not applied); ``illum`` 3, 5 or 8 (ray-traced reflection) with ``Ks`` > 0 -> specular (albedo
  Ks); max Ks > max Kd with ``Ns`` > 0 -> glossy (albedo Ks, isotropic GGX alpha
  sqrt(2 / (Ns + 2)), the usual Phong-exponent conversion); otherwise diffuse (albedo Kd).
  ``illum`` is a hint, not a class: many exporters write ``illum 4`` (glass) or 6, 7, 9 on
  every opaque material beside ``d 1`` and ``Tf 1 1 1``, and those materials are read as
  opaque. Where ``illum`` asks for a class the other values contradict (transparency with
  ``d`` = 1 and no filter, a mirror with ``Ks`` = 0), one :class:`SceneWarning` per mesh file
  counts the materials read otherwise, e.g. "19 materials have illum 4 but d = 1 and no
  transmission filter Tf: read as opaque".
  Colours above 1 are clipped with a warning.
* **Textures** (``map_Kd``, ``map_d``; read by Pillow: PNG, JPEG, TGA, ...; the texel
  conventions are in :mod:`bvhtune.scene.textures`).  A texture file is found relative to
  the MTL file, with ``\\`` read as ``/`` and, failing an exact match, a case-insensitive
  one, then the bare file name next to the MTL (exports from Windows, or with the author's
  absolute paths).  ``map_Kd`` *replaces* ``Kd`` (as Blender's and most
  renderers' importers do; the specification multiplies the two, but exporters write
  ``Kd 0 0 0`` or arbitrary values beside a map): the map's mean linear colour stands in
  for ``Kd`` in the rules below, and a diffuse or emissive material samples the map by
  UV; glossy, mirror and glass materials do not use it (one warning per file counts them).
  ``map_d`` is a cut-out on any material: a hit where its scalar is below 0.5 is no hit,
  for camera, bounce and shadow rays alike.  The alpha comes only from ``map_d`` (the
  specification's dissolve map): the alpha channel of a ``map_Kd`` image is not a cut-out
  unless ``map_d`` names it.  Options other than ``-imfchan`` (``-s``, ``-o``, ``-clamp on``,
  ...) are not applied, with one warning per MTL file.  A **missing or unreadable texture
  file** is a :class:`SceneWarning` naming the MTL file and the texture file, once per
  file; the material keeps its ``Kd`` (and no cut-out).  So is a textured material on
  geometry without texture coordinates (``vt``).
* **UV seams**: every distinct ``v/vt`` pair of an OBJ face is its own vertex (trimesh's
  OBJ reader unmerges them, and ``process=False`` keeps anything from merging them
  again), so per-vertex texture coordinates are per-corner ones; nothing here merges
  vertices by position.
* **glTF/GLB PBR materials**: emissiveFactor > 0 -> emissive; base-colour alpha < 1 ->
  dielectric; metallicFactor >= 0.5 -> specular when the GGX alpha (roughness squared) is
  below 1e-3, else glossy; otherwise diffuse (albedo the base colour).
* PLY and STL files carry no materials: ``default`` (diffuse, albedo 0.8) unless the mesh
  names one.
* YAML numbers may be written like ``1e-3`` (YAML 1.1 reads that as a string; it is
  converted).
"""

from __future__ import annotations

import dataclasses
import io
import math
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bvhtune.scene import standins
from bvhtune.scene.cameras import Camera, default_camera_points
from bvhtune.scene.model import MATERIAL_KINDS, Environment, Material, Scene, triangle_areas
from bvhtune.scene.textures import (SCALAR_CHANNELS, Texture, TextureError,
                                    default_scalar_channel, read_texture)

__all__ = ["load_scene", "SceneFileError", "SceneWarning", "MESH_SUFFIXES",
           "material_from_mtl", "DEFAULT_MATERIAL"]

#: file types read through trimesh
MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb", ".gltf")

#: the material of triangles whose file defines none
DEFAULT_MATERIAL = Material("default", "diffuse", (0.8, 0.8, 0.8))

#: relative area below which a triangle counts as degenerate (see the module docstring)
DEGENERATE_RELATIVE_AREA = 1e-14


class SceneFileError(ValueError):
    """A scene file or a mesh file it names is invalid; the message names the file and key."""


class SceneWarning(UserWarning):
    """Something in a scene was repaired or defaulted (missing .mtl, dropped triangles)."""


_TOP_KEYS = {"name", "generator", "meshes", "materials", "lights", "ground", "environment",
             "cameras"}
_GROUND_KEYS = {"height", "size", "material"}
_GENERATOR_KEYS = {"name", "seed", "detail", "paper_detail", "settings"}
_MESH_KEYS = {"file", "name", "material", "transform"}
_TRANSFORM_KEYS = {"scale", "rotate", "translate", "matrix"}
_MATERIAL_KEYS = {"kind", "albedo", "emission", "ior", "roughness"}
_LIGHT_KEYS = {"corners", "material", "name"}
_ENVIRONMENT_KEYS = {"top", "bottom"}
_CAMERA_KEYS = {"position", "target", "vertical_fov"}
_AUTO_CAMERA_KEYS = {"kind", "n", "margin", "vertical_fov"}


@dataclasses.dataclass(frozen=True)
class _AutoCameras:
    """``cameras: auto``: control points generated once the geometry is known."""

    kind: str | None = None
    n: int = 6
    margin: float | None = None
    vertical_fov: float = 60.0


# ------------------------------------------------------------------------ value checks
class _Checker:
    """Validates parsed YAML values; every error names the file and the key path."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str, message: str):
        raise SceneFileError(f"{self.path}: {key}: {message}")

    def mapping(self, value, key: str, allowed: set[str], required: tuple[str, ...] = ()) -> dict:
        if not isinstance(value, dict):
            self.fail(key, f"must be a mapping, got {type(value).__name__}")
        for k in value:
            if k not in allowed:
                where = f"{key}." if key else ""
                raise SceneFileError(f"{self.path}: unknown key '{where}{k}' "
                                     f"(allowed: {', '.join(sorted(allowed))})")
        for k in required:
            if k not in value:
                self.fail(f"{key}.{k}" if key else k, "is required")
        return value

    def sequence(self, value, key: str, min_len: int = 0) -> list:
        if not isinstance(value, list):
            self.fail(key, f"must be a list, got {type(value).__name__}")
        if len(value) < min_len:
            self.fail(key, f"needs at least {min_len} entr{'y' if min_len == 1 else 'ies'}")
        return value

    def string(self, value, key: str) -> str:
        if not isinstance(value, str) or not value:
            self.fail(key, f"must be a non-empty string, got {value!r}")
        return value

    def number(self, value, key: str, positive: bool = False) -> float:
        if isinstance(value, str):  # YAML 1.1 reads 1e-3 as a string
            try:
                value = float(value)
            except ValueError:
                self.fail(key, f"must be a number, got {value!r}")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f"must be a number, got {value!r}")
        if not math.isfinite(value):
            self.fail(key, f"must be finite, got {value!r}")
        if positive and value <= 0:
            self.fail(key, f"must be positive, got {value!r}")
        return float(value)

    def integer(self, value, key: str, minimum: int = 0) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(key, f"must be an integer >= {minimum}, got {value!r}")
        return int(value)

    def vector(self, value, key: str, n: int = 3, scalar_ok: bool = False) -> np.ndarray:
        if scalar_ok and not isinstance(value, list):
            return np.full(n, self.number(value, key))
        if not isinstance(value, list) or len(value) != n:
            self.fail(key, f"must be a list of {n} numbers{' or a number' if scalar_ok else ''}"
                           f", got {value!r}")
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)])


# --------------------------------------------------------------------------- materials
def _mtl_vector(kwargs: dict, key: str, default) -> np.ndarray:
    value = kwargs.get(key)
    if value is None:
        return np.asarray(default, dtype=np.float64)
    arr = np.asarray(value if isinstance(value, (list, tuple)) else [value], dtype=np.float64)
    return np.full(3, arr[0]) if arr.size == 1 else arr[:3]


def _mtl_scalar(kwargs: dict, key: str, default: float) -> float:
    value = kwargs.get(key)
    if value is None:
        return default
    if isinstance(value, (list, tuple)):
        value = value[0]
    return float(value)


def _clip_colour(values: np.ndarray, what: str, source: str) -> np.ndarray:
    values = np.asarray(values, dtype=np.float64)
    if np.any(values > 1) or np.any(values < 0):
        warnings.warn(f"{source}: {what} {values.tolist()} clipped to [0, 1]", SceneWarning,
                      stacklevel=4)
    return np.clip(values, 0.0, 1.0)


#: illum values whose illumination model includes transparency (MTL specification)
_TRANSPARENT_ILLUM = (4, 6, 7, 9)
#: illum values of a ray-traced mirror without transparency
_MIRROR_ILLUM = (3, 5, 8)


def material_from_mtl(name: str, kwargs: dict, source: str = "<mtl>",
                      notes: dict[str, set[str]] | None = None, texture: Texture | None = None,
                      alpha_texture: Texture | None = None) -> Material:
    """Map one parsed MTL material (trimesh's ``SimpleMaterial.kwargs``: lower-case keys)
    onto a renderer material; the rules are in the module docstring.

    ``texture`` and ``alpha_texture`` are the material's ``map_Kd`` and ``map_d`` images,
    already read.  Where ``illum`` asks for a class the other values contradict, the
    material's name is added to ``notes[reason]`` (when given), so that the caller can warn
    once per file."""
    material = _material_from_mtl(name, kwargs, source, notes, texture)
    if texture is not None and material.texture is None and notes is not None:
        notes.setdefault(_UNUSED_MAP_KD, set()).add(name)
    if alpha_texture is not None:
        material = dataclasses.replace(material, alpha_texture=alpha_texture)
    return material


#: the note of a material whose class does not use its colour map
_UNUSED_MAP_KD = "map_Kd but is glossy, a mirror or glass: the colour map is not used"


def _material_from_mtl(name: str, kwargs: dict, source: str, notes, texture) -> Material:
    kd = _mtl_vector(kwargs, "kd", (0.8, 0.8, 0.8))
    if texture is not None:
        kd = np.array(texture.mean_linear_colour)   # map_Kd replaces Kd (module docstring)
    ks = _mtl_vector(kwargs, "ks", (0.0, 0.0, 0.0))
    ke = _mtl_vector(kwargs, "ke", (0.0, 0.0, 0.0))
    ns = _mtl_scalar(kwargs, "ns", 0.0)
    ni = _mtl_scalar(kwargs, "ni", 1.5)
    dissolve = _mtl_scalar(kwargs, "d", 1.0 - _mtl_scalar(kwargs, "tr", 0.0))
    illum = int(_mtl_scalar(kwargs, "illum", 2.0 if ks.max() > 0 else 1.0))
    where = f"{source}: material {name!r}"

    def note(reason: str) -> None:
        if notes is not None:
            notes.setdefault(reason, set()).add(name)

    if ke.max() > 0:
        return Material(name, "emissive", _clip_colour(kd, "Kd", where), np.maximum(ke, 0.0),
                        texture=texture)
    # Light passes only where d, Tr or Tf say so; illum is a hint (module docstring)
    tf = kwargs.get("tf")
    filtered = False
    if tf is not None:
        tf = _mtl_vector(kwargs, "tf", (1.0, 1.0, 1.0))
        filtered = illum in _TRANSPARENT_ILLUM and not np.all(tf >= 1.0) and tf.max() > 0.0
    if dissolve < 1.0 or filtered:
        return Material(name, "dielectric", (1.0, 1.0, 1.0), ior=ni if ni > 1.0 else 1.5)
    if illum in _TRANSPARENT_ILLUM:
        note(f"illum {illum} but d = 1 and no transmission filter Tf: read as opaque")
    if illum in _MIRROR_ILLUM:
        if ks.max() > 0:
            return Material(name, "specular", _clip_colour(ks, "Ks", where))
        note(f"illum {illum} (mirror) but Ks = 0: read as not a mirror")
    if ks.max() > kd.max() and ns > 0:
        alpha = float(np.clip(math.sqrt(2.0 / (ns + 2.0)), 1e-3, 1.0))
        return Material(name, "glossy", _clip_colour(ks, "Ks", where), roughness=(alpha, alpha))
    return Material(name, "diffuse", _clip_colour(kd, "Kd", where), texture=texture)


def _warn_material_notes(notes: dict[str, set[str]], where: str) -> None:
    """One warning per mesh file that sums up the MTL materials read against their illum,
    and one for colour maps the materials' classes do not use."""
    unused = notes.pop(_UNUSED_MAP_KD, None)
    if unused:
        warnings.warn(f"{where}: {len(unused)} material{'s' if len(unused) != 1 else ''} "
                      f"({', '.join(sorted(unused))}) {'have' if len(unused) != 1 else 'has'} "
                      f"{_UNUSED_MAP_KD}", SceneWarning, stacklevel=4)
    if notes:
        summary = "; ".join(f"{len(names)} material{'s' if len(names) != 1 else ''} "
                            f"{'have' if len(names) != 1 else 'has'} {reason}"
                            for reason, names in sorted(notes.items()))
        warnings.warn(f"{where}: {summary} (the MTL's d, Tr and Ks decide; illum is a hint)",
                      SceneWarning, stacklevel=4)


def _material_from_pbr(name: str, mat, source: str) -> Material:
    """Map a glTF PBR material (trimesh ``PBRMaterial``); rules in the module docstring."""
    colour = np.asarray(mat.baseColorFactor if mat.baseColorFactor is not None
                        else (255, 255, 255, 255), dtype=np.float64)
    if colour.max() > 1.0:  # trimesh stores colours as uint8
        colour = colour / 255.0
    if colour.size == 3:
        colour = np.append(colour, 1.0)
    emissive = np.asarray(mat.emissiveFactor if mat.emissiveFactor is not None else (0, 0, 0),
                          dtype=np.float64)
    metallic = float(mat.metallicFactor) if mat.metallicFactor is not None else 1.0
    rough = float(mat.roughnessFactor) if mat.roughnessFactor is not None else 1.0
    where = f"{source}: material {name!r}"
    if emissive.max() > 0:
        return Material(name, "emissive", _clip_colour(colour[:3], "baseColor", where), emissive)
    if colour[3] < 1.0:
        return Material(name, "dielectric", (1.0, 1.0, 1.0))
    if metallic >= 0.5:
        alpha = rough * rough
        if alpha < 1e-3:
            return Material(name, "specular", _clip_colour(colour[:3], "baseColor", where))
        return Material(name, "glossy", _clip_colour(colour[:3], "baseColor", where),
                        roughness=(min(alpha, 1.0), min(alpha, 1.0)))
    return Material(name, "diffuse", _clip_colour(colour[:3], "baseColor", where))


def _file_material(visual, source: str, notes: dict[str, set[str]] | None = None,
                   maps: "_TextureMaps | None" = None, has_uv: bool = False) -> Material | None:
    """The material of a trimesh geometry's visual, or None when it carries none.

    ``maps`` reads the MTL's ``map_Kd`` and ``map_d`` images; ``has_uv`` says whether the
    geometry has texture coordinates (without them a textured material keeps its Kd)."""
    mat = getattr(visual, "material", None)
    if mat is None:
        return None
    name = getattr(mat, "name", None) or "material"
    kwargs = getattr(mat, "kwargs", None)
    if kwargs:  # parsed from an MTL file
        texture = alpha = None
        if maps is not None:
            texture, alpha = maps.textures(name, has_uv)
        return material_from_mtl(name, kwargs, source, notes, texture, alpha)
    if type(mat).__name__ == "PBRMaterial":
        return _material_from_pbr(name, mat, source)
    return None


# ---------------------------------------------------------------------------- textures
_MTL_LINE = re.compile(r"^[ \t]*(newmtl|map_kd|map_d)[ \t]+(.+?)[ \t]*$",
                       re.MULTILINE | re.IGNORECASE)
#: arguments of the MTL texture options (-o, -s, -t take one to three numbers)
_MAP_OPTIONS = {"-blendu": 1, "-blendv": 1, "-boost": 1, "-cc": 1, "-clamp": 1,
                "-imfchan": 1, "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1, "-bm": 1,
                "-type": 1}
#: options that do not change what a colour map or a cut-out looks like here
_HARMLESS_OPTIONS = {"-imfchan", "-blendu", "-blendv", "-texres", "-bm", "-type"}


def _number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _parse_map_statement(rest: str) -> tuple[str, dict[str, list[str]]]:
    """The file name and the options of a ``map_*`` statement's arguments."""
    tokens = rest.split()
    options: dict[str, list[str]] = {}
    i = 0
    while i < len(tokens) and tokens[i].lower() in _MAP_OPTIONS:
        key = tokens[i].lower()
        i += 1
        values: list[str] = []
        while len(values) < _MAP_OPTIONS[key] and i < len(tokens) - 1:
            if key in ("-o", "-s", "-t") and values and not _number(tokens[i]):
                break
            values.append(tokens[i])
            i += 1
        options[key] = values
    return " ".join(tokens[i:]), options


def _mtl_texture_statements(obj_data: bytes, obj_path: Path) -> dict[str, dict]:
    """``material name -> {"mtl": Path, "map_kd": (file, options), "map_d": ...}`` from the
    MTL libraries an OBJ names (trimesh reads ``map_Kd`` without its options and drops
    unreadable images silently, so the statements are read here)."""
    statements: dict[str, dict] = {}
    for match in _MTLLIB.finditer(obj_data):
        mtl = obj_path.parent / match.group(1).decode("utf-8", "replace").strip()
        if not mtl.is_file():
            continue  # warned about as a missing material library
        current = None
        for line in _MTL_LINE.finditer(mtl.read_text(encoding="utf-8", errors="replace")):
            key, rest = line.group(1).lower(), line.group(2)
            if key == "newmtl":
                current = statements.setdefault(rest, {})
                current.clear()
                current["mtl"] = mtl
            elif current is not None:
                current[key] = _parse_map_statement(rest)
    return statements


def _find_texture(directory: Path, name: str) -> Path | None:
    """``name`` relative to ``directory``: as written with ``\\`` read as ``/``, else
    matched case-insensitively part by part, else its bare file name in ``directory``
    (exports that wrote the author's absolute paths); None when it is not there."""
    relative = Path(name.replace("\\", "/"))
    exact = relative if relative.is_absolute() else directory / relative
    if exact.is_file():
        return exact
    found = None if relative.is_absolute() else _find_case_insensitive(directory, relative)
    if found is None and len(relative.parts) > 1:
        found = _find_case_insensitive(directory, Path(relative.name))
    return found


def _find_case_insensitive(directory: Path, relative: Path) -> Path | None:
    here = directory
    for part in relative.parts:
        try:
            matches = [p for p in here.iterdir() if p.name.lower() == part.lower()]
        except OSError:
            return None
        if not matches:
            return None
        here = matches[0]
    return here if here.is_file() else None


class _TextureMaps:
    """Reads the ``map_Kd`` / ``map_d`` images of one OBJ's materials, each file once, and
    gathers what to warn about, so that each problem is one warning (:meth:`warn`)."""

    def __init__(self, obj_data: bytes, obj_path: Path, where: str,
                 cache: dict | None = None):
        self.statements = _mtl_texture_statements(obj_data, obj_path)
        self.where = where
        self.cache = cache if cache is not None else {}
        self.problems: dict[tuple[str, str], tuple[str, set[str]]] = {}
        self.ignored_options: dict[str, set[str]] = {}
        self.without_uv: set[str] = set()

    def _read(self, name: str, which: str) -> Texture | None:
        entry = self.statements.get(name, {})
        if which not in entry:
            return None
        mtl = entry["mtl"]
        file, options = entry[which]
        for option, values in options.items():
            if option in _HARMLESS_OPTIONS or (option in ("-clamp", "-cc")
                                               and values[:1] == ["off"]):
                continue
            self.ignored_options.setdefault(str(mtl), set()).add(option)
        if not file:
            self._problem(mtl, file or "(none)", "names no file", name)
            return None
        found = _find_texture(mtl.parent, file)
        if found is None:
            self._problem(mtl, file, f"not found (looked for {mtl.parent / file})", name)
            return None
        channel = None
        if which == "map_d":
            channel = (options.get("-imfchan") or [""])[0].lower()
            if channel not in SCALAR_CHANNELS:
                if channel:
                    self.ignored_options.setdefault(str(mtl), set()).add(f"-imfchan {channel}")
                channel = None
        key = (str(found.resolve()), which == "map_d", channel)
        if key not in self.cache:
            try:
                if which == "map_d" and channel is None:
                    channel = default_scalar_channel(found)
                self.cache[key] = read_texture(found, channel)
            except TextureError as exc:
                self.cache[key] = exc
        texture = self.cache[key]
        if isinstance(texture, TextureError):
            self._problem(mtl, file, f"cannot be read as an image ({texture.reason})", name)
            return None
        return texture

    def _problem(self, mtl: Path, file: str, what: str, material: str) -> None:
        self.problems.setdefault((str(mtl), file), (what, set()))[1].add(material)

    def textures(self, name: str, has_uv: bool) -> tuple[Texture | None, Texture | None]:
        """The material's colour map and cut-out mask (None where it has none or where the
        file could not be used)."""
        texture, alpha = self._read(name, "map_kd"), self._read(name, "map_d")
        if (texture is not None or alpha is not None) and not has_uv:
            self.without_uv.add(name)
            return None, None
        return texture, alpha

    def warn(self) -> None:
        for (mtl, file), (what, materials) in sorted(self.problems.items()):
            names = ", ".join(map(repr, sorted(materials)))
            warnings.warn(f"{self.where}: material library {mtl}: texture file {file} {what}; "
                          f"material{'s' if len(materials) != 1 else ''} {names} "
                          f"keep{'s' if len(materials) == 1 else ''} "
                          f"{'its' if len(materials) == 1 else 'their'} Kd",
                          SceneWarning, stacklevel=4)
        for mtl, options in sorted(self.ignored_options.items()):
            warnings.warn(f"{self.where}: material library {mtl}: texture options "
                          f"{', '.join(sorted(options))} are not supported and were ignored",
                          SceneWarning, stacklevel=4)
        if self.without_uv:
            names = ", ".join(map(repr, sorted(self.without_uv)))
            warnings.warn(f"{self.where}: textured material{'s' if len(self.without_uv) != 1 else ''} "
                          f"{names} on geometry without texture coordinates (vt): Kd is used",
                          SceneWarning, stacklevel=4)


# ------------------------------------------------------------------------------ meshes
_MTLLIB = re.compile(rb"^[ \t]*mtllib[ \t]+(.+?)[ \t]*$", re.MULTILINE)


def _missing_mtl_files(data: bytes, path: Path) -> list[str]:
    """MTL libraries an OBJ file (contents ``data``) names that do not exist next to it."""
    missing = []
    for match in _MTLLIB.finditer(data):
        name = match.group(1).decode("utf-8", "replace").strip()
        if not (path.parent / name).is_file():
            missing.append(name)
    return missing


_OBJ_TAB_AFTER_KEYWORD = re.compile(rb"^[ \t]*(?:v|vt|vn|f)\t", re.MULTILINE)
_OBJ_RELATIVE_INDEX = re.compile(rb"^[ \t]*f[ \t][^\n]*?(?<![\d.eE])-\d", re.MULTILINE)


def _normalised_obj(data: bytes) -> bytes | None:
    """Work around two OBJ-reader gaps in trimesh, or None when the file needs neither.

    trimesh skips vertex lines whose keyword is followed by a tab (``v\t-0.24 ...``) and
    resolves relative (negative) face indices against the file's final vertex count instead
    of the count at that line.  ``CornellBox-Original.obj`` has both; read as is, half its
    triangles collapse to zero area.  The fix: tabs become spaces, and negative indices
    become the absolute ones the OBJ format defines (count so far + 1 + index).
    """
    tabs = _OBJ_TAB_AFTER_KEYWORD.search(data) is not None
    relative = _OBJ_RELATIVE_INDEX.search(data) is not None
    if not (tabs or relative):
        return None
    if tabs:
        data = data.replace(b"\t", b" ")
    if not relative:
        return data
    counts = {b"v": 0, b"vt": 0, b"vn": 0}
    keys = (b"v", b"vt", b"vn")
    lines = data.splitlines()
    for n, line in enumerate(lines):
        fields = line.split()
        if not fields:
            continue
        if fields[0] in counts:
            counts[fields[0]] += 1
        elif fields[0] == b"f" and b"-" in line:
            rewritten = [b"f"]
            for token in fields[1:]:
                parts = token.split(b"/")
                for i, part in enumerate(parts[:3]):
                    if part.startswith(b"-"):
                        parts[i] = str(counts[keys[i]] + 1 + int(part)).encode()
                rewritten.append(b"/".join(parts))
            lines[n] = b" ".join(rewritten)
    return b"\n".join(lines)


def _transform_matrix(check: _Checker, spec, key: str) -> np.ndarray:
    """4 x 4 matrix of a mesh's ``transform`` (scale, then rotate x, y, z, then translate)."""
    if spec is None:
        return np.eye(4)
    spec = check.mapping(spec, key, _TRANSFORM_KEYS)
    if "matrix" in spec:
        if len(spec) > 1:
            check.fail(key, "matrix cannot be combined with scale, rotate or translate")
        rows = check.sequence(spec["matrix"], f"{key}.matrix")
        if len(rows) != 4:
            check.fail(f"{key}.matrix", "must be 4 rows of 4 numbers")
        m = np.stack([check.vector(r, f"{key}.matrix[{i}]", 4) for i, r in enumerate(rows)])
        if not np.allclose(m[3], (0, 0, 0, 1)) or abs(np.linalg.det(m[:3, :3])) < 1e-12:
            check.fail(f"{key}.matrix", "must be an invertible affine matrix (last row 0 0 0 1)")
        return m
    scale = check.vector(spec.get("scale", 1.0), f"{key}.scale", scalar_ok=True)
    if np.any(scale == 0):
        check.fail(f"{key}.scale", "must not be zero")
    rx, ry, rz = np.radians(check.vector(spec.get("rotate", [0, 0, 0]), f"{key}.rotate"))
    translate = check.vector(spec.get("translate", [0, 0, 0]), f"{key}.translate")
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), \
        math.cos(rz), math.sin(rz)
    rot_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    rot_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rot_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rot_z @ rot_y @ rot_x @ np.diag(scale)
    m[:3, 3] = translate
    return m


def _load_mesh_file(path: Path, prefix: str, transform: np.ndarray, where: str | None = None,
                    texture_cache: dict | None = None):
    """Read one mesh file through trimesh.  Returns a list of parts
    ``(mesh name, vertices (V,3) float64, triangles (T,3) int64, Material or None,
    texture coordinates (V,2) float64 or None)``.

    ``texture_cache`` (a dict) shares the texture images read among the mesh files of a scene.

    ``where`` starts every message: the scene file, the ``meshes[i]`` key and the mesh file
    (just the mesh file when it is loaded on its own)."""
    import trimesh  # imported here: trimesh is only needed for real mesh files

    where = where or str(path)
    source: Any = str(path)
    kwargs: dict[str, Any] = {}
    maps = None
    if path.suffix.lower() == ".obj":
        data = path.read_bytes()
        maps = _TextureMaps(data, path, where, texture_cache)
        for name in _missing_mtl_files(data, path):
            warnings.warn(f"{where}: material library {name} not found; its triangles get the "
                          f"default material", SceneWarning, stacklevel=3)
        fixed = _normalised_obj(data)
        if fixed is not None:
            source = io.BytesIO(fixed)
            kwargs = {"file_type": "obj",
                      "resolver": trimesh.resolvers.FilePathResolver(str(path))}
    try:
        loaded = trimesh.load(source, force="scene", process=False, **kwargs)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise SceneFileError(f"{where}: cannot read mesh file ({type(exc).__name__}: {exc})") \
            from None
    parts = []
    skipped = 0
    notes: dict[str, set[str]] = {}
    for node in loaded.graph.nodes_geometry:
        node_transform, geometry_name = loaded.graph[node]
        geometry = loaded.geometry[geometry_name]
        if not isinstance(geometry, trimesh.Trimesh):
            skipped += 1
            continue
        vertices = np.asarray(geometry.vertices, dtype=np.float64)
        faces = np.asarray(geometry.faces, dtype=np.int64).reshape(-1, 3)
        if not np.all(np.isfinite(vertices)):
            bad = int(np.count_nonzero(~np.all(np.isfinite(vertices), axis=1)))
            raise SceneFileError(f"{where}: {bad} vertices of {geometry_name!r} are NaN or "
                                 f"infinite")
        if len(faces) == 0:
            continue
        m = transform @ np.asarray(node_transform, dtype=np.float64)
        vertices = vertices @ m[:3, :3].T + m[:3, 3]
        uv = getattr(geometry.visual, "uv", None)
        if uv is not None:
            uv = np.asarray(uv, dtype=np.float64)
            if uv.ndim != 2 or uv.shape[0] != len(vertices) or uv.shape[1] < 2:
                uv = None
            else:
                uv = uv[:, :2]
                if not np.all(np.isfinite(uv)):
                    raise SceneFileError(f"{where}: texture coordinates of {geometry_name!r} "
                                         f"are NaN or infinite")
        material = _file_material(geometry.visual, str(path), notes, maps, uv is not None)
        if material is None or (material.texture is None and material.alpha_texture is None):
            uv = None   # texture coordinates only where a texture reads them
        mesh_name = f"{prefix}/{geometry_name}" if len(loaded.graph.nodes_geometry) > 1 or \
            geometry_name != path.name else prefix
        parts.append((mesh_name, vertices, faces, material, uv))
    _warn_material_notes(notes, where)
    if maps is not None:
        maps.warn()
    if skipped:
        warnings.warn(f"{where}: skipped {skipped} non-triangle geometries (points or lines)",
                      SceneWarning, stacklevel=3)
    if not parts:
        # an empty file beside other meshes would otherwise vanish without a word
        raise SceneFileError(f"{where}: the mesh file holds no triangles")
    return parts


# ------------------------------------------------------------------------------- scene
def _parse_materials(check: _Checker, spec) -> dict[str, Material]:
    if spec is None:
        return {}
    check.mapping(spec, "materials", set(spec) if isinstance(spec, dict) else set())
    materials = {}
    for name, props in spec.items():
        key = f"materials.{name}"
        if not isinstance(name, str) or not name:
            check.fail("materials", f"material names must be non-empty strings, got {name!r}")
        props = check.mapping(props if props is not None else {}, key, _MATERIAL_KEYS)
        kind = props.get("kind", "diffuse")
        if kind not in MATERIAL_KINDS:
            check.fail(f"{key}.kind", f"must be one of {', '.join(MATERIAL_KINDS)}, got {kind!r}")
        rough = props.get("roughness", 0.2)
        rough = check.vector(rough, f"{key}.roughness", 2, scalar_ok=True)
        try:
            materials[name] = Material(
                name, kind,
                albedo=check.vector(props.get("albedo", 0.8), f"{key}.albedo", scalar_ok=True),
                emission=check.vector(props.get("emission", 0.0), f"{key}.emission",
                                      scalar_ok=True),
                ior=check.number(props.get("ior", 1.5), f"{key}.ior"),
                roughness=tuple(rough))
        except ValueError as exc:
            check.fail(key, str(exc))
    return materials


def _parse_cameras(check: _Checker, spec) -> list[Camera] | _AutoCameras | None:
    if spec is None:
        return None
    if isinstance(spec, str) and spec != "auto":
        check.fail("cameras", f"must be a list of control points, 'auto', or auto settings "
                              f"such as {{kind: walk, n: 6}}, got {spec!r}")
    if spec == "auto" or isinstance(spec, dict):
        from bvhtune.scene.autopath import PATH_KINDS

        spec = check.mapping({} if spec == "auto" else spec, "cameras", _AUTO_CAMERA_KEYS)
        kind = spec.get("kind")
        if kind is not None and kind not in PATH_KINDS:
            check.fail("cameras.kind", f"must be one of {', '.join(PATH_KINDS)}, got {kind!r}")
        n = check.integer(spec.get("n", _AutoCameras.n), "cameras.n", minimum=2)
        margin = spec.get("margin")
        if margin is not None:
            margin = check.number(margin, "cameras.margin", positive=True)
        fov = check.number(spec.get("vertical_fov", _AutoCameras.vertical_fov),
                           "cameras.vertical_fov", positive=True)
        if not fov < 180.0:
            check.fail("cameras.vertical_fov", f"must be below 180 degrees, got {fov!r}")
        return _AutoCameras(kind, n, margin, fov)
    cams = []
    for i, c in enumerate(check.sequence(spec, "cameras", 1)):
        key = f"cameras[{i}]"
        c = check.mapping(c, key, _CAMERA_KEYS, ("position", "target"))
        try:
            cams.append(Camera(check.vector(c["position"], f"{key}.position"),
                               check.vector(c["target"], f"{key}.target"),
                               check.number(c.get("vertical_fov", 45.0), f"{key}.vertical_fov")))
        except ValueError as exc:
            if isinstance(exc, SceneFileError):
                raise
            check.fail(key, str(exc))
    return cams


def _parse_environment(check: _Checker, spec) -> Environment:
    if spec is None:
        return Environment()
    spec = check.mapping(spec, "environment", _ENVIRONMENT_KEYS)
    try:
        return Environment(
            check.vector(spec.get("top", 0.0), "environment.top", scalar_ok=True),
            check.vector(spec.get("bottom", 0.0), "environment.bottom", scalar_ok=True))
    except ValueError as exc:
        if isinstance(exc, SceneFileError):
            raise
        check.fail("environment", str(exc))


def _resolve_detail(check: _Checker, spec: dict, detail) -> float:
    default = check.number(spec.get("detail", 1.0), "generator.detail", positive=True)
    paper = check.number(spec.get("paper_detail", default), "generator.paper_detail",
                         positive=True)
    if detail is None:
        return default
    if detail == "paper":
        return paper
    return float(detail)


def load_scene(path, detail: float | str | None = None) -> Scene:
    """Load a scene file (``.yaml``/``.yml``) or a bare mesh file (``.obj``, ``.ply``,
    ``.stl``, ``.glb``, ``.gltf``, loaded with every default).

    ``detail`` overrides the stand-in's ``generator.detail``: a positive number, ``"paper"``
    for its ``paper_detail``, or None for the file's own value.  It has no effect on scenes
    made of mesh files.  Errors name the file and the key (:class:`SceneFileError`).
    """
    path = Path(path)
    if detail is not None and detail != "paper" and (
            isinstance(detail, bool) or not isinstance(detail, (int, float))
            or not math.isfinite(detail) or detail <= 0):
        raise ValueError(f"detail must be a positive number, 'paper' or None, got {detail!r}")
    if not path.is_file():
        raise FileNotFoundError(f"scene file not found: {path}")
    if path.suffix.lower() in MESH_SUFFIXES:
        spec: dict[str, Any] = {"meshes": [{"file": path.name}]}
    elif path.suffix.lower() in (".yaml", ".yml"):
        try:
            spec = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise SceneFileError(f"{path}: not valid YAML ({exc})") from None
        if spec is None:
            raise SceneFileError(f"{path}: the scene file is empty")
    else:
        raise SceneFileError(f"{path}: unknown scene file type {path.suffix!r} (a scene file "
                             f"is .yaml, or a mesh file {', '.join(MESH_SUFFIXES)})")
    check = _Checker(path)
    check.mapping(spec, "", _TOP_KEYS)
    name = check.string(spec.get("name", path.stem), "name")
    if ("generator" in spec) == ("meshes" in spec):
        raise SceneFileError(f"{path}: a scene needs exactly one of 'generator' (a stand-in) "
                             f"and 'meshes' (mesh files)")
    yaml_materials = _parse_materials(check, spec.get("materials"))
    environment = _parse_environment(check, spec.get("environment"))
    cameras = _parse_cameras(check, spec.get("cameras"))

    # parts: (mesh name, vertices, triangles, material name, defining Material or None, key)
    parts: list[tuple[str, np.ndarray, np.ndarray, str, Material | None, str]] = []
    sources: dict[str, str] = {}  # meshes[i] -> what its messages name
    if "generator" in spec:
        gen = check.mapping(spec["generator"], "generator", _GENERATOR_KEYS, ("name",))
        gen_name = check.string(gen["name"], "generator.name")
        if gen_name not in standins.GENERATORS:
            check.fail("generator.name", f"unknown generator {gen_name!r} "
                                         f"(known: {', '.join(standins.GENERATORS)})")
        seed = check.integer(gen.get("seed", 0), "generator.seed")
        settings = gen.get("settings", {}) or {}
        known = standins.generator_settings(gen_name)
        check.mapping(settings, "generator.settings", set(known))
        gen_detail = _resolve_detail(check, gen, detail)
        try:
            result = standins.generate(gen_name, seed, gen_detail, **settings)
        except ValueError as exc:
            check.fail("generator.settings", str(exc))
        missing = [s for s in result.slots if s not in yaml_materials]
        if missing:
            check.fail("materials", f"no material defined for {', '.join(map(repr, missing))} "
                                    f"(used by generator {gen_name!r})")
        parts.append(("", result.vertices, result.triangles, "", None, "generator", None))
        generated = result
        origin = f"stand-in {gen_name}"
    else:
        generated = None
        origin = "meshes"
        bare_mesh = path.suffix.lower() in MESH_SUFFIXES
        texture_cache: dict = {}
        for i, entry in enumerate(check.sequence(spec["meshes"], "meshes", 1)):
            key = f"meshes[{i}]"
            entry = check.mapping(entry, key, _MESH_KEYS, ("file",))
            file = path.parent / check.string(entry["file"], f"{key}.file")
            if not file.is_file():
                check.fail(f"{key}.file", f"mesh file not found: {file}")
            if file.suffix.lower() not in MESH_SUFFIXES:
                check.fail(f"{key}.file", f"unsupported mesh type {file.suffix!r} "
                                          f"(supported: {', '.join(MESH_SUFFIXES)})")
            prefix = check.string(entry.get("name", file.stem), f"{key}.name")
            override = entry.get("material")
            if override is not None:
                _defined_material(check, override, f"{key}.material", yaml_materials)
            transform = _transform_matrix(check, entry.get("transform"), f"{key}.transform")
            sources[key] = str(file) if bare_mesh else f"{path}: {key} (mesh file {file})"
            for mesh_name, v, t, mat, uv in _load_mesh_file(file, prefix, transform,
                                                            sources[key], texture_cache):
                if override is not None:
                    parts.append((mesh_name, v, t, override, None, key, None))
                elif mat is None:
                    parts.append((mesh_name, v, t, DEFAULT_MATERIAL.name, None, key, None))
                else:
                    parts.append((mesh_name, v, t, mat.name, mat, key, uv))
    for i, light in enumerate(check.sequence(spec.get("lights", []) or [], "lights")):
        key = f"lights[{i}]"
        light = check.mapping(light, key, _LIGHT_KEYS, ("corners", "material"))
        corners = check.sequence(light["corners"], f"{key}.corners")
        if len(corners) != 4:
            check.fail(f"{key}.corners", "must be 4 points")
        quad = np.stack([check.vector(p, f"{key}.corners[{j}]") for j, p in enumerate(corners)])
        mat = check.string(light["material"], f"{key}.material")
        if mat not in yaml_materials:
            check.fail(f"{key}.material", f"material {mat!r} is not defined under materials")
        if not yaml_materials[mat].emits:
            check.fail(f"{key}.material", f"material {mat!r} of a light must be emissive")
        light_name = check.string(light.get("name", f"light_{i}"), f"{key}.name")
        parts.append((light_name, quad, np.array([[0, 1, 2], [0, 2, 3]]), mat, None, key, None))

    if "ground" in spec:
        parts.append(_ground_part(check, spec.get("ground") or {}, parts, yaml_materials))
    return _assemble(path, name, parts, generated, yaml_materials, environment, cameras, sources,
                     origin)


def _defined_material(check: _Checker, value, key: str, yaml_materials) -> str:
    """A material name that a mesh or the ground uses: ``default`` or one under materials."""
    name = check.string(value, key)
    if name != DEFAULT_MATERIAL.name and name not in yaml_materials:
        check.fail(key, f"material {name!r} is not defined under materials")
    return name


def _ground_part(check: _Checker, spec, parts, yaml_materials):
    """The ``ground`` quad: many single objects need a floor to stand on (and to shadow)."""
    spec = check.mapping(spec, "ground", _GROUND_KEYS)
    vertices = np.concatenate([np.asarray(v, dtype=np.float64).reshape(-1, 3) for _, v, *_ in parts])
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    diagonal = float(np.linalg.norm(hi - lo)) or 1.0
    height = check.number(spec.get("height", float(lo[1])), "ground.height")
    size = check.number(spec.get("size", 4.0 * diagonal), "ground.size", positive=True)
    material = _defined_material(check, spec.get("material", DEFAULT_MATERIAL.name),
                                 "ground.material", yaml_materials)
    cx, cz, half = 0.5 * (lo[0] + hi[0]), 0.5 * (lo[2] + hi[2]), 0.5 * size
    # corners in this order make (p1 - p0) x (p2 - p0) point up (+y)
    quad = np.array([[cx - half, height, cz - half], [cx - half, height, cz + half],
                     [cx + half, height, cz + half], [cx + half, height, cz - half]])
    return ("ground", quad, np.array([[0, 1, 2], [0, 2, 3]]), material, None, "ground", None)


def _assemble(path, name, parts, generated, yaml_materials, environment, cameras,
              sources: dict[str, str] | None = None, origin: str = "meshes") -> Scene:
    """Merge the parts into one Scene: material table, degenerate-triangle removal,
    vertex compaction, validation."""
    materials: list[Material] = []
    material_ids: dict[str, int] = {}

    def material_id(mat_name: str, defined: Material | None, key: str, prefix: str = "") -> int:
        if mat_name in material_ids:
            existing = materials[material_ids[mat_name]]
            if defined is None or mat_name in yaml_materials or existing == defined:
                return material_ids[mat_name]
            # two mesh files define different materials of the same name: keep both
            renamed = dataclasses.replace(defined, name=f"{prefix}/{mat_name}")
            return material_id(renamed.name, renamed, key, prefix)
        if mat_name in yaml_materials:
            mat = yaml_materials[mat_name]  # the scene file wins over the mesh file
        elif defined is not None:
            mat = defined
        elif mat_name == DEFAULT_MATERIAL.name:
            mat = DEFAULT_MATERIAL
        else:
            raise SceneFileError(f"{path}: {key}: material {mat_name!r} is not defined")
        material_ids[mat_name] = len(materials)
        materials.append(mat)
        return material_ids[mat_name]

    vertex_blocks, triangle_blocks, mesh_blocks, material_blocks = [], [], [], []
    uv_blocks: list[np.ndarray | None] = []
    part_keys: list[str] = []  # the scene-file key of every triangle block
    mesh_names: list[str] = []
    mesh_ids: dict[str, int] = {}
    offset = 0
    for mesh_name, v, t, mat_name, defined, key, uv in parts:
        if generated is not None and key == "generator":
            slot_to_material = np.array([material_id(s, None, "materials")
                                         for s in generated.slots], dtype=np.int64)
            mesh_blocks.append(generated.triangle_mesh + len(mesh_names))
            mesh_names.extend(generated.mesh_names)
            material_blocks.append(slot_to_material[generated.triangle_slot])
        else:
            # meshes are per scene-file entry: the same file placed twice gives two meshes
            if (key, mesh_name) not in mesh_ids:
                unique, k = mesh_name, 2
                while unique in mesh_names:
                    unique, k = f"{mesh_name}#{k}", k + 1
                mesh_ids[(key, mesh_name)] = len(mesh_names)
                mesh_names.append(unique)
            mesh_blocks.append(np.full(len(t), mesh_ids[(key, mesh_name)], dtype=np.int64))
            prefix = mesh_name.split("/")[0]
            material_blocks.append(np.full(len(t), material_id(mat_name, defined, key, prefix),
                                           dtype=np.int64))
        vertex_blocks.append(np.asarray(v, dtype=np.float64))
        uv_blocks.append(uv)
        triangle_blocks.append(np.asarray(t, dtype=np.int64) + offset)
        part_keys.append(key)
        offset += len(v)
    if not triangle_blocks or sum(len(t) for t in triangle_blocks) == 0:
        raise SceneFileError(f"{path}: the scene has no triangles")
    vertices = np.concatenate(vertex_blocks)
    uvs = None
    if any(uv is not None for uv in uv_blocks):
        # parts without texture coordinates (no textured material) get (0, 0)
        uvs = np.concatenate([np.zeros((len(v), 2)) if uv is None else uv
                              for v, uv in zip(vertex_blocks, uv_blocks)])
    triangles = np.concatenate(triangle_blocks)
    tri_mesh = np.concatenate(mesh_blocks)
    tri_material = np.concatenate(material_blocks)
    if not np.all(np.isfinite(vertices)):
        raise SceneFileError(f"{path}: the scene has NaN or infinite vertices")
    if np.max(np.abs(vertices)) > np.finfo(np.float32).max:
        raise SceneFileError(f"{path}: vertex coordinates overflow float32")

    # areas as the Scene will see them (float32 vertices), computed once for both the
    # degenerate test and the Scene's cached triangle_areas
    areas = triangle_areas(vertices.astype(np.float32), triangles)
    keep = _non_degenerate(vertices, triangles, areas)
    dropped = int(len(triangles) - np.count_nonzero(keep))
    if dropped:
        # one warning per scene-file entry, naming its mesh file where it has one
        block_of = np.repeat(np.arange(len(triangle_blocks)), [len(t) for t in triangle_blocks])
        per_key: dict[str, int] = {}
        for block in block_of[~keep]:
            per_key[part_keys[block]] = per_key.get(part_keys[block], 0) + 1
        for key, count in per_key.items():
            where = (sources or {}).get(key, f"{path}: {key}" if key != "generator" else str(path))
            warnings.warn(f"{where}: dropped {count} degenerate (zero-area) triangle"
                          f"{'s' if count != 1 else ''}", SceneWarning, stacklevel=3)
        triangles, tri_mesh, tri_material = triangles[keep], tri_mesh[keep], tri_material[keep]
        areas = areas[keep]
        if len(triangles) == 0:
            raise SceneFileError(f"{path}: the scene has no triangles (all were degenerate)")
    # compact: keep only the vertices some triangle uses (keeps the bounding box honest)
    used = np.zeros(len(vertices), dtype=bool)
    used[triangles.reshape(-1)] = True
    if not used.all():
        new_index = np.cumsum(used) - 1
        vertices, triangles = vertices[used], new_index[triangles]
        if uvs is not None:
            uvs = uvs[used]
    # drop meshes and materials that lost all their triangles (or were never used)
    mesh_used = np.bincount(tri_mesh, minlength=len(mesh_names)) > 0
    material_used = np.bincount(tri_material, minlength=len(materials)) > 0
    if not mesh_used.all():
        tri_mesh = (np.cumsum(mesh_used) - 1)[tri_mesh]
        mesh_names = [n for n, u in zip(mesh_names, mesh_used) if u]
    if not material_used.all():
        tri_material = (np.cumsum(material_used) - 1)[tri_material]
        materials = [m for m, u in zip(materials, material_used) if u]
    if cameras is None:
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        cameras = default_camera_points(np.stack([lo, hi]))
    elif isinstance(cameras, _AutoCameras):
        from bvhtune.scene.autopath import auto_camera_points

        try:
            cameras = auto_camera_points(vertices, triangles, cameras.kind, cameras.n,
                                         cameras.margin, cameras.vertical_fov)
        except ValueError as exc:
            raise SceneFileError(f"{path}: cameras: {exc}") from None
    try:
        scene = Scene(name=name, vertices=vertices, triangles=triangles, triangle_mesh=tri_mesh,
                      triangle_material=tri_material, mesh_names=mesh_names,
                      materials=materials, environment=environment, camera_points=cameras,
                      source=str(path), origin=origin, uvs=uvs)
    except ValueError as exc:
        raise SceneFileError(f"{path}: {exc}") from None
    # seed the cached property (functools.cached_property keeps its value in the
    # instance __dict__) with the areas computed above from the same float32 vertices
    areas.setflags(write=False)
    scene.__dict__["triangle_areas"] = areas
    return scene


def _non_degenerate(vertices: np.ndarray, triangles: np.ndarray,
                    areas: np.ndarray) -> np.ndarray:
    """Bool mask of the triangles that are not degenerate (see the module docstring)."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    distinct = (a != b) & (b != c) & (a != c)
    used = np.zeros(len(vertices), dtype=bool)
    used[triangles.reshape(-1)] = True
    diagonal = float(np.linalg.norm(vertices[used].max(axis=0) - vertices[used].min(axis=0)))
    return distinct & (areas > DEGENERATE_RELATIVE_AREA * diagonal * diagonal)
