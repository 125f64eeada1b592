"""Cameras and the camera paths of §5.2.1.

"To vary the indicator state for the evaluation scenes in a controlled manner, we generate
cameras moving through the scenes ... We create these 100 cameras positions for every scene,
interpolating the movement using a simple spline" (§5.2.1).  Here the spline is a uniform
Catmull–Rom spline (a cubic Hermite spline whose tangents are the central differences of
the control points) through the control points of the scene file.  Position, target and
vertical field of view are interpolated together; the up vector is always (0, 1, 0), as in
Table 2 ("The camera uses the target position to extract the orientation relatively to an
up vector (0,1,0)").

Camera tables are CSV with one row per camera and the columns :data:`CAMERA_COLUMNS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from bvhtune.atomic import write_csv_atomic

__all__ = ["Camera", "UP", "MIN_SIN_TO_UP", "CAMERA_COLUMNS", "camera_path", "looks_along_up",
           "read_cameras", "write_cameras", "write_csv_atomically", "default_camera_points"]

#: the fixed up vector of every camera (Table 2)
UP = (0.0, 1.0, 0.0)

#: a view direction closer to the up vector than this (|sin| of the angle between them)
#: has no well-defined orientation
MIN_SIN_TO_UP = 1e-6



def looks_along_up(position, target) -> bool:
    """Whether a camera at ``position`` looking at ``target`` looks along the up vector (or
    at its own position), so that it has no orientation."""
    view = np.asarray(target, dtype=np.float64) - np.asarray(position, dtype=np.float64)
    norm = float(np.linalg.norm(view))
    return norm == 0.0 or float(np.linalg.norm(np.cross(view / norm, UP))) < MIN_SIN_TO_UP


#: columns of a camera table, in order
CAMERA_COLUMNS = ("camera", "position_x", "position_y", "position_z",
                  "target_x", "target_y", "target_z", "vertical_fov")


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole camera: ``position`` and ``target`` (3,) and ``vertical_fov`` in degrees.

    The orientation follows from the target and the up vector (0, 1, 0) (Table 2).
    """

    position: np.ndarray
    target: np.ndarray
    vertical_fov: float = 45.0

    def __post_init__(self):
        for name in ("position", "target"):
            arr = np.array(getattr(self, name), dtype=np.float64)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"camera {name} must be 3 finite numbers, "
                                 f"got {getattr(self, name)!r}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        fov = float(self.vertical_fov)
        if not (0.0 < fov < 180.0):
            raise ValueError(f"camera vertical_fov must be in (0, 180) degrees, got {fov!r}")
        object.__setattr__(self, "vertical_fov", fov)
        if np.array_equal(self.position, self.target):
            raise ValueError(f"camera position and target must differ, both are "
                             f"{self.position.tolist()}")
        # Catch a view along the up vector here, where the camera is defined, not at render
        # time: its orientation (Table 2: "relatively to an up vector (0,1,0)") is undefined
        if looks_along_up(self.position, self.target):
            raise ValueError(f"camera looks along the up vector (0, 1, 0) (position "
                             f"{self.position.tolist()}, target {self.target.tolist()}): its "
                             f"orientation is undefined; move the target sideways")

    @property
    def forward(self) -> np.ndarray:
        """Unit viewing direction."""
        d = self.target - self.position
        return d / np.linalg.norm(d)

    def as_row(self) -> list[float]:
        return [*self.position.tolist(), *self.target.tolist(), self.vertical_fov]

    def __eq__(self, other):
        if not isinstance(other, Camera):
            return NotImplemented
        return np.array_equal(self.position, other.position) \
            and np.array_equal(self.target, other.target) \
            and self.vertical_fov == other.vertical_fov

    __hash__ = None

    def __repr__(self):
        p = ", ".join(f"{x:g}" for x in self.position)
        t = ", ".join(f"{x:g}" for x in self.target)
        return f"Camera(position=({p}), target=({t}), vertical_fov={self.vertical_fov:g})"


def camera_path(scene_or_points, n: int = 100) -> list[Camera]:
    """``n`` cameras on the Catmull–Rom spline through the control points (§5.2.1).

    ``scene_or_points`` is a :class:`~bvhtune.scene.model.Scene` (its ``camera_points``) or a
    sequence of :class:`Camera` control points.  The first and the last camera are the first
    and the last control point; the cameras are spaced uniformly in the spline parameter
    (one unit per segment between control points), so segments between distant control
    points move faster.  The end tangents are one-sided differences.  With one control point
    all ``n`` cameras equal it.
    """
    points = getattr(scene_or_points, "camera_points", scene_or_points)
    points = list(points)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n (number of cameras) must be a positive integer, got {n!r}")
    if not points:
        raise ValueError("camera_path needs at least one control point")
    for p in points:
        if not isinstance(p, Camera):
            raise ValueError(f"camera control points must be Camera objects, got {p!r}")
    if len(points) == 1:
        return [points[0]] * int(n)
    from scipy.interpolate import CubicHermiteSpline  # ~0.5 s of import: only paths need it

    # one 7-vector per control point: position, target, fov
    knots = np.array([p.as_row() for p in points], dtype=np.float64)
    k = len(knots)
    tangents = np.empty_like(knots)
    tangents[1:-1] = 0.5 * (knots[2:] - knots[:-2])  # Catmull–Rom: central differences
    tangents[0] = knots[1] - knots[0]
    tangents[-1] = knots[-1] - knots[-2]
    spline = CubicHermiteSpline(np.arange(k, dtype=np.float64), knots, tangents, axis=0)
    # a Hermite spline passes exactly through its knots, so the ends are the control points
    samples = spline(np.linspace(0.0, k - 1.0, int(n)))
    cameras = []
    for i, s in enumerate(samples):
        fov = float(np.clip(s[6], 1e-3, 180.0 - 1e-3))  # overshoot of the cubic stays valid
        try:
            cameras.append(Camera(s[0:3], s[3:6], fov))
        except ValueError as exc:
            raise ValueError(f"camera {i} of the spline is invalid ({exc}); move the "
                             f"control points apart") from None
    return cameras


def write_cameras(cameras: Sequence[Camera], path) -> Path:
    """Write cameras as CSV (columns :data:`CAMERA_COLUMNS`), atomically."""
    rows = [[i, *c.as_row()] for i, c in enumerate(cameras)]
    table = pd.DataFrame(rows, columns=list(CAMERA_COLUMNS))
    table["camera"] = table["camera"].astype(np.int64)
    return write_csv_atomically(table, path)


def write_csv_atomically(table: pd.DataFrame, path) -> Path:
    """Write ``table`` as CSV through a temporary file in the same folder and
    ``os.replace``, so readers never see a half-written file.  Floats are written in their
    shortest round-trip form, so reading them back gives the same numbers."""
    return write_csv_atomic(table, path, float_format=None)


def read_cameras(path) -> list[Camera]:
    """Read a camera table written by :func:`write_cameras`.

    The ``camera`` column must hold 0..N-1 (in any order); the list is returned in that
    order, so ``read_cameras(p)[k]`` is camera ``k``.  Errors name the file and the column
    or row at fault.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"camera file not found: {path}")
    try:
        table = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a camera table ({exc})") from None
    missing = [c for c in CAMERA_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)} "
                         f"(a camera table has {', '.join(CAMERA_COLUMNS)})")
    if len(table) == 0:
        raise ValueError(f"{path}: the camera table has no rows")
    values = table[list(CAMERA_COLUMNS)].apply(pd.to_numeric, errors="coerce").to_numpy(np.float64)
    bad = ~np.all(np.isfinite(values), axis=1)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{path}: row {row + 2} has a missing or non-numeric value")
    ids = values[:, 0]
    if not np.all(ids == np.round(ids)) or sorted(ids.astype(np.int64).tolist()) != list(range(len(ids))):
        raise ValueError(f"{path}: column camera must hold the ids 0..{len(ids) - 1}, each once")
    order = np.argsort(ids, kind="stable")
    cameras = []
    for i in order:
        try:
            cameras.append(Camera(values[i, 1:4], values[i, 4:7], values[i, 7]))
        except ValueError as exc:
            raise ValueError(f"{path}: camera {int(ids[i])}: {exc}") from None
    return cameras


def default_camera_points(bounds: np.ndarray, vertical_fov: float = 45.0) -> list[Camera]:
    """Control points when a scene file names none: a half orbit around the bounding box.

    Four points at 1.2 bounding-box diagonals from the centre, slightly above it, all
    looking at the centre; the path swings from the front (+z) round to the side (+x).
    """
    lo, hi = np.asarray(bounds, dtype=np.float64)
    centre = 0.5 * (lo + hi)
    radius = 1.2 * max(float(np.linalg.norm(hi - lo)), 1e-6)
    points = []
    for angle in np.linspace(0.0, 0.5 * math.pi, 4):
        offset = radius * np.array([math.sin(angle), 0.25, math.cos(angle)])
        points.append(Camera(centre + offset, centre, vertical_fov))
    return points
