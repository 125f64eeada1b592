"""Lights of the path tracer (§3.1): emissive triangles (area lights) and the environment.

Area lights
    Every triangle whose material is ``emissive`` is an area light (docs/ARCHITECTURE.md).
    Next-event estimation picks one emissive triangle with probability proportional to its
    power (area x luminance of its emission), then a point uniformly on it, so the density
    of a light point is ``P(triangle) / area`` per unit area (pbrt-v4's power light
    sampler).  The triangle is drawn from an alias table, in constant time whatever the
    number of emitters (:func:`~bvhtune.render.sampling.alias_table`).  Emission is
    one-sided: a triangle emits from its front face, the side its counter-clockwise normal
    ``cross(v1 - v0, v2 - v0)`` points to (the OBJ convention; the light of
    ``CornellBox-Original.obj`` faces down).
Environment
    :class:`~bvhtune.scene.model.Environment`: radiance ``top`` towards +y and ``bottom``
    towards -y, blended linearly by the direction's y.  It is reached by BSDF-sampled rays
    that leave the scene (§3.1 "an environment light"); it is not light-sampled, so it needs
    no MIS weight.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .sampling import alias_table, sample_alias, uniform_triangle

__all__ = ["LightTable", "build_light_table", "environment_radiance", "sample_area_light",
           "LUMINANCE"]

#: Rec. 709 luminance weights, used for the power of a light
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


class LightTable(NamedTuple):
    """The scene's lights as flat arrays for the kernels."""

    triangles: np.ndarray      # int32 (L,) emissive triangles with positive power
    alias_threshold: np.ndarray  # float64 (L,) the selection's alias table: keep the slot
    alias: np.ndarray          # int32 (L,) ... or take this (sampling.alias_table)
    pdf_area: np.ndarray       # float64 (T,) P(select triangle) / area, 0 for non-lights
    env_top: np.ndarray        # float64 (3,)
    env_bottom: np.ndarray     # float64 (3,)


def build_light_table(vertices, triangles, triangle_material, materials_table, environment
                      ) -> LightTable:
    """Light table for a scene's arrays, its packed materials and its Environment."""
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles)
    mat = np.asarray(triangle_material)
    emission = materials_table.emission[mat]                     # (T, 3)
    luminance = emission @ LUMINANCE
    v0 = vertices[triangles[:, 0]]
    cross = np.cross(vertices[triangles[:, 1]] - v0, vertices[triangles[:, 2]] - v0)
    area = 0.5 * np.linalg.norm(cross, axis=1)
    power = np.where(luminance > 0, area * luminance, 0.0)
    lights = np.flatnonzero(power > 0).astype(np.int32)
    pdf_area = np.zeros(len(triangles))
    if len(lights):
        p = power[lights] / power[lights].sum()
        threshold, alias = alias_table(np.ascontiguousarray(p, dtype=np.float64))
        pdf_area[lights] = p / area[lights]
    else:
        threshold, alias = np.zeros(0), np.zeros(0, np.int32)
    return LightTable(
        triangles=lights,
        alias_threshold=threshold,
        alias=alias,
        pdf_area=pdf_area,
        env_top=np.asarray(environment.top, dtype=np.float64).copy(),
        env_bottom=np.asarray(environment.bottom, dtype=np.float64).copy(),
    )


@njit(cache=True, inline="always")
def environment_radiance(lights, dy):
    """Environment radiance along a unit direction with y component ``dy``."""
    w = 0.5 * (min(1.0, max(-1.0, dy)) + 1.0)
    top = lights.env_top
    bot = lights.env_bottom
    return (bot[0] + w * (top[0] - bot[0]), bot[1] + w * (top[1] - bot[1]),
            bot[2] + w * (top[2] - bot[2]))


@njit(cache=True, inline="always")
def sample_area_light(lights, vertices, triangles, u_select, u1, u2):
    """Pick an emissive triangle and a point on it.

    Returns ``(tri, px, py, pz, nx, ny, nz, pdf_area)``: the triangle id, the point, the
    unit front-face normal, and the density of the point per unit area.
    """
    tri = lights.triangles[sample_alias(lights.alias_threshold, lights.alias, u_select)]
    b0, b1, b2 = uniform_triangle(u1, u2)
    a = vertices[triangles[tri, 0]]
    b = vertices[triangles[tri, 1]]
    c = vertices[triangles[tri, 2]]
    ax, ay, az = np.float64(a[0]), np.float64(a[1]), np.float64(a[2])
    bx, by, bz = np.float64(b[0]), np.float64(b[1]), np.float64(b[2])
    cx, cy, cz = np.float64(c[0]), np.float64(c[1]), np.float64(c[2])
    px = b0 * ax + b1 * bx + b2 * cx
    py = b0 * ay + b1 * by + b2 * cy
    pz = b0 * az + b1 * bz + b2 * cz
    e1x, e1y, e1z = bx - ax, by - ay, bz - az
    e2x, e2y, e2z = cx - ax, cy - ay, cz - az
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    inv = 1.0 / np.sqrt(nx * nx + ny * ny + nz * nz)
    return tri, px, py, pz, nx * inv, ny * inv, nz * inv, lights.pdf_area[tri]


from . import _kernel_cache  # noqa: E402

_kernel_cache.bind(globals())
