"""Pinhole camera ray generation (§3.1; camera model of Table 2).

A camera is given by its ``position``, ``target`` and ``vertical_fov`` (degrees); the
orientation follows from the target and the fixed up vector (0, 1, 0), as Table 2 says ("The
camera uses the target position to extract the orientation relatively to an up vector
(0,1,0)").  Pixel (0, 0) is the top-left corner of the image; rows go down.

:func:`camera_frame` packs a camera into 12 float64 numbers for the kernels:
``position (3), forward (3), right * tan(fov/2) * aspect (3), up * tan(fov/2) (3)``, so the
direction through the film point ``(sx, sy)`` in [-1, 1]^2 is
``forward + sx * right' + sy * up'`` (normalised).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bvhtune.scene.cameras import MIN_SIN_TO_UP

__all__ = ["UP", "camera_frame", "primary_ray", "generate_rays"]

#: the up vector of every camera (Table 2)
UP = np.array([0.0, 1.0, 0.0])



def camera_frame(camera, width: int, height: int) -> np.ndarray:
    """The 12-number camera frame of ``camera`` for an image of ``width`` x ``height``.

    ``camera`` is a :class:`bvhtune.scene.cameras.Camera` (or anything with ``position``,
    ``target`` and ``vertical_fov``).

    Raises
    ------
    ValueError
        for a non-positive image size, a non-finite position or target, a field of view
        outside (0, 180) degrees, or a view direction parallel to the up vector.
    """
    width, height = _check_size(width, height)
    try:
        position = np.asarray(camera.position, dtype=np.float64).reshape(-1)
        target = np.asarray(camera.target, dtype=np.float64).reshape(-1)
        fov = float(camera.vertical_fov)
    except AttributeError as exc:
        raise ValueError(f"camera must have position, target and vertical_fov ({exc})") from None
    if position.shape != (3,) or target.shape != (3,) \
            or not (np.isfinite(position).all() and np.isfinite(target).all()):
        raise ValueError(f"camera position and target must be 3 finite numbers each, got "
                         f"{position.tolist()} and {target.tolist()}")
    if not (0.0 < fov < 180.0):
        raise ValueError(f"camera vertical_fov must be in (0, 180) degrees, got {fov!r}")
    view = target - position
    length = float(np.linalg.norm(view))
    if length == 0.0:
        raise ValueError(f"camera position and target must differ, both are {position.tolist()}")
    forward = view / length
    right = np.cross(forward, UP)
    sin_up = float(np.linalg.norm(right))
    if sin_up < MIN_SIN_TO_UP:  # the scene's cameras refuse such a view when made
        raise ValueError(f"camera looks along the up vector (0, 1, 0) (position "
                         f"{position.tolist()}, target {target.tolist()}): its orientation is "
                         f"undefined")
    right /= sin_up
    up = np.cross(right, forward)
    tan_half = math.tan(math.radians(fov) / 2.0)
    aspect = width / height
    return np.concatenate([position, forward, right * (tan_half * aspect), up * tan_half])


def _check_size(width, height) -> tuple[int, int]:
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
            raise ValueError(f"image {name} must be a positive integer, got {value!r}")
    return int(width), int(height)


@njit(cache=True, inline="always")
def primary_ray(frame, width, height, px, py, jx, jy):
    """Origin and unit direction of the camera ray through pixel (px, py) at jitter (jx, jy).

    ``jx, jy`` in [0, 1) place the sample inside the pixel (box filter).
    """
    sx = 2.0 * (px + jx) / width - 1.0
    sy = 1.0 - 2.0 * (py + jy) / height
    dx = frame[3] + sx * frame[6] + sy * frame[9]
    dy = frame[4] + sx * frame[7] + sy * frame[10]
    dz = frame[5] + sx * frame[8] + sy * frame[11]
    inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
    return frame[0], frame[1], frame[2], dx * inv, dy * inv, dz * inv


@njit(cache=True)
def _generate(frame, width, height, jitter, origins, directions):
    for py in range(height):
        for px in range(width):
            i = py * width + px
            ox, oy, oz, dx, dy, dz = primary_ray(frame, width, height, px, py,
                                                 jitter[i, 0], jitter[i, 1])
            origins[i, 0], origins[i, 1], origins[i, 2] = ox, oy, oz
            directions[i, 0], directions[i, 1], directions[i, 2] = dx, dy, dz


def generate_rays(camera, width: int, height: int, jitter=None) -> tuple[np.ndarray, np.ndarray]:
    """Camera rays of every pixel, row-major from the top-left: ``(origins, directions)`` (N, 3).

    ``jitter`` (N, 2) in [0, 1) places each ray inside its pixel; default the pixel centre.
    """
    frame = camera_frame(camera, width, height)
    n = width * height
    if jitter is None:
        jitter = np.full((n, 2), 0.5)
    jitter = np.ascontiguousarray(jitter, dtype=np.float64)
    if jitter.shape != (n, 2):
        raise ValueError(f"jitter must have shape ({n}, 2), got {jitter.shape}")
    origins = np.empty((n, 3))
    directions = np.empty((n, 3))
    _generate(frame, width, height, jitter, origins, directions)
    return origins, directions


from . import _kernel_cache  # noqa: E402

_kernel_cache.bind(globals())
