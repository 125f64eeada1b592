"""The 17 indicators of Table 2 (§3.2) and their normalisation (§4.2).

§3.2 describes the input of the tuner by 17 indicators: the numbers of meshes, triangles
and lights; the camera position, target position and vertical field of view; the diffuse
ratio; the extent; the total area, the area of lights and the area per mesh; and the mean
and the variance of VarTriSize, "the variance of the triangle size for each mesh".  "For
scaling reasons, we divided any surface-related value by the square of the diagonal of the
scene's bounding box" (§3.2).

Definitions used here (``d`` = bounding-box diagonal, ``a_i`` = area of triangle i):

=====================  ==================================================================
``num_meshes``         number of meshes
``num_triangles``      number of triangles
``num_lights``         meshes with at least one emissive triangle, plus 1 when the
                       environment emits (§4.2: "most scenes have only the environment
                       light")
``camera_x/y/z``       camera position
``target_x/y/z``       target position (orientation w.r.t. up = (0, 1, 0), Table 2)
``vertical_fov``       vertical field of view, degrees
``diffuse_ratio``      area-weighted mean of each surface's diffuse share
                       (:func:`bvhtune.scene.model.diffuse_fraction`: 1 diffuse and
                       emissive, 0 mirror and dielectric, sqrt(alpha_x alpha_y) glossy).
                       Textured albedo: a ``map_Kd`` material's kind is decided
                       with the map's mean linear colour in place of ``Kd``
                       (:mod:`bvhtune.scene.loader`), so a dark ``Kd`` beside a
                       bright map is diffuse, not glossy.  Cut-outs do not change the
                       area weights: the indicator stays a property of the geometry
``extent``             ``d``
``total_area``         sum a_i / d^2
``light_area``         sum of a_i over emissive triangles / d^2
``area_per_mesh``      total_area / num_meshes
``var_tri_size_mean``  mean over meshes of VarTriSize_m
``var_tri_size_var``   variance over meshes of VarTriSize_m
=====================  ==================================================================

VarTriSize_m is the (population) variance of the *normalised* areas ``a_i / d^2`` of the
triangles of mesh m: triangle sizes are surface-related values, so §3.2's division by d^2
applies before the variance (that also keeps the values inside Table 2's range 0..1e-2
whatever the scene's units).  Variances are population variances (ddof = 0).

Normalisation (§4.2): each indicator is mapped linearly from its range to [0, 1], values
outside the range are clipped and flagged.  "We need to select a meaningful maximum (with
the default minimum being zero)": 1e7 triangles, 1e5 meshes, lights and extent, area 10,
FoV 180, diffuse ratio 1; the two VarTriSize indicators take Table 2's maximum 1e-2.

**Camera and target positions** are where the paper is not clear.  Table 2 gives
"Camera Position −10 to 10 (x,y and z)" and "Target Position −10 to 10 (x,y and z)";
§4.2 says "For the camera positions a maximum of 10000 was used".  The coordinates are
signed (a minimum of zero would clip every negative one), so each reading is a symmetric
range.  :data:`CAMERA_NORMALISATIONS` names the choices:

``table2``      −10 .. 10 (Table 2);
``section4.2``  −1e4 .. 1e4 (§4.2);
``scene``       relative to the scene's bounding box: the cube of side ``d`` (the
                bounding-box diagonal) centred on the box's centre, i.e.
                ``0.5 + (p - centre) / d`` — it holds the whole box whatever its shape, and
                does not depend on the scene's units.

The stand-in scenes are in metres (sponza's extent is 41): under ``section4.2`` a camera
path moves by less than 0.01 in normalised units while the field of view moves by 0.06 to
0.24, so the state hardly sees the camera.  The default (:data:`DEFAULT_CAMERA_NORMALISATION`)
is this reproduction's choice, made by measurement (docs/predictors.md, "Camera
normalisation"); the pipeline takes it from the profile's
``indicators.camera_normalisation``.  :data:`INDICATOR_RANGES` holds the ranges of the
fixed readings with the §4.2 camera range.

The camera-independent part (10 of the 17) is computed once per scene and cached on it;
each camera then costs only a dictionary update.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from bvhtune.scene.cameras import Camera
from bvhtune.scene.model import Scene, diffuse_fraction

__all__ = ["INDICATOR_NAMES", "NORM_NAMES", "CLIPPED_NAMES", "BOUNDS_NAMES", "INDICATOR_RANGES",
           "CAMERA_NORMALISATIONS", "DEFAULT_CAMERA_NORMALISATION", "indicator_ranges",
           "compute_indicators", "scene_indicators", "scene_bounds", "normalise_indicators",
           "indicator_table"]

#: Table 2, in order
INDICATOR_NAMES: tuple[str, ...] = (
    "num_meshes", "num_triangles", "num_lights",
    "camera_x", "camera_y", "camera_z",
    "target_x", "target_y", "target_z",
    "vertical_fov", "diffuse_ratio", "extent",
    "total_area", "light_area", "area_per_mesh",
    "var_tri_size_mean", "var_tri_size_var",
)
NORM_NAMES: tuple[str, ...] = tuple(f"norm_{n}" for n in INDICATOR_NAMES)
CLIPPED_NAMES: tuple[str, ...] = tuple(f"clipped_{n}" for n in INDICATOR_NAMES)
#: the scene's bounding box (not indicators; the ``scene`` camera normalisation needs them)
BOUNDS_NAMES: tuple[str, ...] = tuple(f"bounds_{end}_{axis}" for end in ("min", "max")
                                      for axis in "xyz")

#: the readings of the camera and target range (module docstring)
CAMERA_NORMALISATIONS: tuple[str, ...] = ("table2", "section4.2", "scene")
#: this reproduction's choice (docs/predictors.md, "Camera normalisation")
DEFAULT_CAMERA_NORMALISATION = "scene"
_FIXED_CAMERA_RANGES = {"table2": (-10.0, 10.0), "section4.2": (-1e4, 1e4)}
_POSITION_NAMES = ("camera_x", "camera_y", "camera_z", "target_x", "target_y", "target_z")

_CAMERA_RANGE = _FIXED_CAMERA_RANGES["section4.2"]
#: (minimum, maximum) of each indicator for the normalisation (§4.2, Table 2); the camera
#: and target coordinates with the §4.2 reading (see :func:`indicator_ranges`)
INDICATOR_RANGES: dict[str, tuple[float, float]] = {
    "num_meshes": (0.0, 1e5),
    "num_triangles": (0.0, 1e7),
    "num_lights": (0.0, 1e5),
    "camera_x": _CAMERA_RANGE, "camera_y": _CAMERA_RANGE, "camera_z": _CAMERA_RANGE,
    "target_x": _CAMERA_RANGE, "target_y": _CAMERA_RANGE, "target_z": _CAMERA_RANGE,
    "vertical_fov": (0.0, 180.0),
    "diffuse_ratio": (0.0, 1.0),
    "extent": (0.0, 1e5),
    "total_area": (0.0, 10.0),
    "light_area": (0.0, 10.0),
    "area_per_mesh": (0.0, 10.0),
    "var_tri_size_mean": (0.0, 1e-2),
    "var_tri_size_var": (0.0, 1e-2),
}


def _check_normalisation(camera_normalisation: str) -> str:
    if camera_normalisation not in CAMERA_NORMALISATIONS:
        raise ValueError(f"camera normalisation must be one of {', '.join(CAMERA_NORMALISATIONS)}, "
                         f"got {camera_normalisation!r}")
    return camera_normalisation


def indicator_ranges(camera_normalisation: str = DEFAULT_CAMERA_NORMALISATION,
                     bounds=None) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the 17 indicators in :data:`INDICATOR_NAMES` order, each of shape
    (rows, 17).

    ``bounds`` (only for ``scene``): the bounding boxes, shape (rows, 6) in
    :data:`BOUNDS_NAMES` order, or (2, 3) / (6,) for one box.
    """
    _check_normalisation(camera_normalisation)
    low = np.array([[INDICATOR_RANGES[n][0] for n in INDICATOR_NAMES]])
    high = np.array([[INDICATOR_RANGES[n][1] for n in INDICATOR_NAMES]])
    positions = [INDICATOR_NAMES.index(n) for n in _POSITION_NAMES]
    if camera_normalisation in _FIXED_CAMERA_RANGES:
        low[:, positions], high[:, positions] = _FIXED_CAMERA_RANGES[camera_normalisation]
        return low, high
    if bounds is None:
        raise ValueError("the 'scene' camera normalisation needs the scene's bounding box "
                         f"({', '.join(BOUNDS_NAMES)})")
    box = np.asarray(bounds, dtype=np.float64).reshape(-1, 6)
    if not np.all(np.isfinite(box)) or np.any(box[:, 3:] < box[:, :3]):
        raise ValueError(f"bounding box {box[0].tolist()} is not finite with min <= max")
    centre = 0.5 * (box[:, :3] + box[:, 3:])
    diagonal = np.linalg.norm(box[:, 3:] - box[:, :3], axis=1, keepdims=True)
    if np.any(diagonal <= 0):
        raise ValueError("the 'scene' camera normalisation needs a bounding box of positive size")
    low, high = np.repeat(low, len(box), axis=0), np.repeat(high, len(box), axis=0)
    low[:, positions] = np.hstack([centre, centre]) - 0.5 * diagonal
    high[:, positions] = np.hstack([centre, centre]) + 0.5 * diagonal
    return low, high


_CAMERA_NAMES = ("camera_x", "camera_y", "camera_z", "target_x", "target_y", "target_z",
                 "vertical_fov")


def scene_indicators(scene: Scene) -> dict[str, float]:
    """The 10 camera-independent indicators of ``scene`` (cached on the scene)."""
    cached = scene._derived.get("scene_indicators")
    if cached is not None:
        return dict(cached)
    areas = scene.triangle_areas
    diagonal = scene.diagonal
    if diagonal <= 0.0:
        raise ValueError(f"scene {scene.name!r} ({scene.source}) has a zero bounding box")
    scale = 1.0 / (diagonal * diagonal)
    normalised = areas * scale
    mesh = scene.triangle_mesh
    n_meshes = scene.num_meshes
    total = float(areas.sum())

    # lights: meshes holding an emissive triangle, plus an emitting environment
    emissive = scene.emissive_materials[scene.triangle_material]
    light_meshes = int(np.unique(mesh[emissive]).size)
    num_lights = light_meshes + int(scene.environment.emits)

    # diffuse ratio: area-weighted diffuse share of the surfaces
    share = np.array([diffuse_fraction(m) for m in scene.materials], dtype=np.float64)
    diffuse_ratio = float(np.dot(areas, share[scene.triangle_material]) / total) if total > 0 \
        else float(share[scene.triangle_material].mean())

    # VarTriSize: variance of the normalised triangle areas within each mesh (two passes
    # over per-mesh sums, which avoids the cancellation of E[x^2] - E[x]^2)
    counts = np.bincount(mesh, minlength=n_meshes).astype(np.float64)
    present = counts > 0
    mean = np.bincount(mesh, weights=normalised, minlength=n_meshes)
    mean[present] /= counts[present]
    deviation = normalised - mean[mesh]
    var_tri_size = np.bincount(mesh, weights=deviation * deviation, minlength=n_meshes)
    var_tri_size = var_tri_size[present] / counts[present]

    values = {
        "num_meshes": float(n_meshes),
        "num_triangles": float(scene.num_triangles),
        "num_lights": float(num_lights),
        "diffuse_ratio": diffuse_ratio,
        "extent": diagonal,
        "total_area": total * scale,
        "light_area": float(areas[emissive].sum()) * scale,
        "area_per_mesh": total * scale / n_meshes,
        "var_tri_size_mean": float(var_tri_size.mean()),
        "var_tri_size_var": float(var_tri_size.var()),
    }
    scene._derived["scene_indicators"] = values
    return dict(values)


def compute_indicators(scene: Scene, camera: Camera) -> dict[str, float]:
    """The 17 raw indicators of Table 2 for ``scene`` seen from ``camera``, in
    :data:`INDICATOR_NAMES` order."""
    if not isinstance(camera, Camera):
        raise ValueError(f"camera must be a Camera, got {camera!r}")
    values = scene_indicators(scene)
    values.update(zip(_CAMERA_NAMES, (*camera.position.tolist(), *camera.target.tolist(),
                                      camera.vertical_fov)))
    return {name: values[name] for name in INDICATOR_NAMES}


def normalise_indicators(raw, camera_normalisation: str = DEFAULT_CAMERA_NORMALISATION,
                         bounds=None):
    """Normalise raw indicators to [0, 1] by the §4.2 ranges, clipping and flagging.

    ``raw`` is a mapping of the 17 names to numbers (returns a dict with ``norm_<name>``
    floats and ``clipped_<name>`` bools) or a DataFrame with the 17 columns (returns a
    DataFrame with the 34 ``norm_``/``clipped_`` columns, same index).
    ``camera_normalisation`` is one of :data:`CAMERA_NORMALISATIONS` (module docstring);
    ``scene`` takes the bounding box from ``bounds`` or else from the :data:`BOUNDS_NAMES`
    entries of ``raw``.
    """
    _check_normalisation(camera_normalisation)
    if isinstance(raw, pd.DataFrame):
        missing = [n for n in INDICATOR_NAMES if n not in raw.columns]
        if missing:
            raise ValueError(f"indicator table lacks column(s) {', '.join(missing)}")
        x = raw[list(INDICATOR_NAMES)].to_numpy(dtype=np.float64)
        if bounds is None and camera_normalisation == "scene" \
                and all(n in raw.columns for n in BOUNDS_NAMES):
            bounds = raw[list(BOUNDS_NAMES)].to_numpy(dtype=np.float64)
    elif isinstance(raw, Mapping):
        missing = [n for n in INDICATOR_NAMES if n not in raw]
        if missing:
            raise ValueError(f"indicators lack {', '.join(missing)}")
        x = np.array([[float(raw[n]) for n in INDICATOR_NAMES]], dtype=np.float64)
        if bounds is None and camera_normalisation == "scene" and all(n in raw for n in BOUNDS_NAMES):
            bounds = [float(raw[n]) for n in BOUNDS_NAMES]
    else:
        raise ValueError(f"raw indicators must be a mapping or a DataFrame, got {type(raw)}")
    if not np.all(np.isfinite(x)):
        bad = [n for n, ok in zip(INDICATOR_NAMES, np.all(np.isfinite(x), axis=0)) if not ok]
        raise ValueError(f"indicator(s) {', '.join(bad)} are NaN or infinite")
    low, high = indicator_ranges(camera_normalisation, bounds)
    if low.shape[0] not in (1, x.shape[0]):
        raise ValueError(f"{low.shape[0]} bounding boxes for {x.shape[0]} rows of indicators")
    # Values near the float64 limits overflow to +-inf here; they are clipped and flagged
    with np.errstate(over="ignore", invalid="ignore"):
        scaled = (x - low) / (high - low)
    clipped = (scaled < 0.0) | (scaled > 1.0)
    scaled = np.clip(scaled, 0.0, 1.0)
    if isinstance(raw, pd.DataFrame):
        out = pd.DataFrame(scaled, columns=list(NORM_NAMES), index=raw.index)
        for name, column in zip(CLIPPED_NAMES, clipped.T):
            out[name] = column
        return out
    result: dict[str, float | bool] = {n: float(v) for n, v in zip(NORM_NAMES, scaled[0])}
    result.update({n: bool(v) for n, v in zip(CLIPPED_NAMES, clipped[0])})
    return result


def scene_bounds(scene: Scene) -> dict[str, float]:
    """The scene's bounding box as the :data:`BOUNDS_NAMES` entries."""
    lo, hi = np.asarray(scene.bounds, dtype=np.float64)
    return dict(zip(BOUNDS_NAMES, (*lo.tolist(), *hi.tolist())))


def indicator_table(scene: Scene, cameras: Sequence[Camera],
                    camera_normalisation: str = DEFAULT_CAMERA_NORMALISATION) -> pd.DataFrame:
    """One row per camera: ``camera`` (its index), the 17 raw indicators, the scene's
    bounding box (:data:`BOUNDS_NAMES`), ``camera_normalisation``, the 17 normalised
    indicators and the 17 clipping flags."""
    _check_normalisation(camera_normalisation)
    rows = [compute_indicators(scene, c) for c in cameras]
    raw = pd.DataFrame(rows, columns=list(INDICATOR_NAMES))
    raw.insert(0, "camera", np.arange(len(rows), dtype=np.int64))
    for name, value in scene_bounds(scene).items():
        raw[name] = value
    raw["camera_normalisation"] = camera_normalisation
    return pd.concat([raw, normalise_indicators(raw, camera_normalisation)], axis=1)
