"""The BSDFs of the path tracer (§3.1): diffuse, specular, dielectric, glossy, emissive.

§3.1: "We also support dielectrics, specular, diffuse and glossy materials.  Glossy
materials are implemented using anisotropic GGX distribution [WMLT07]."  The five kinds of
:class:`bvhtune.scene.model.Material`:

``diffuse``
    Lambertian, ``f = albedo / pi``, sampled by the cosine-weighted hemisphere.
``specular``
    ideal mirror (a delta BSDF), reflectance ``albedo``.
``dielectric``
    smooth interface with the exact unpolarised Fresnel equations: reflection with
    probability F, refraction (Snell's law) with probability 1 - F, total internal reflection
    when no refracted direction exists.  Transmission is tinted by ``albedo`` and radiance is
    scaled by ``(eta_i / eta_t)^2`` across the interface (pbrt-v4, "Radiance" transport
    mode), which cancels for paths that enter and leave.
``glossy``
    anisotropic GGX microfacet reflection (Walter et al. 2007; Heitz 2014 for anisotropy
    and the height-correlated Smith G2) with a Schlick Fresnel term whose normal-incidence
    reflectance is ``albedo`` (a tinted conductor, so a white glossy surface loses energy
    only to the single-scattering masking term).  Sampled with Heitz's visible normals
    (JCGT 2018), so a sample's weight is ``F * G2 / G1(wo) <= F``.  ``roughness`` is
    ``(alpha_x, alpha_y)`` along the tangent and bitangent of :func:`shading_frame`;
    values below 1e-3 are raised to 1e-3 to keep D finite.  ``ior`` is not used by glossy
    surfaces (the scene model allows it; the Fresnel term comes from ``albedo``).
``emissive``
    a Lambertian reflector of ``albedo`` that also emits ``emission`` from its front face
    (the side its triangle's counter-clockwise normal points to); an area light.

Diffuse, glossy, specular and emissive surfaces are two-sided: the shading frame's normal is
the geometric normal flipped to the side the ray came from.  Dielectrics use the unflipped
geometric normal to tell entering from leaving.  All directions here are in the local
shading frame, normal = +z, and point away from the surface.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np
from numba import njit

from .sampling import (
    cosine_hemisphere,
    ggx_D,
    ggx_G1,
    ggx_G2,
    ggx_sample_visible_normal,
)

__all__ = [
    "KIND_CODES",
    "DIFFUSE",
    "SPECULAR",
    "DIELECTRIC",
    "GLOSSY",
    "EMISSIVE",
    "MaterialTable",
    "pack_materials",
    "eval_bsdf",
    "sample_bsdf",
    "bsdf_eval",
    "bsdf_sample",
    "is_delta",
    "shading_frame",
    "fresnel_dielectric",
]

DIFFUSE = 0
SPECULAR = 1
DIELECTRIC = 2
GLOSSY = 3
EMISSIVE = 4
#: material kind name -> integer code used in the kernels
KIND_CODES = {"diffuse": DIFFUSE, "specular": SPECULAR, "dielectric": DIELECTRIC,
              "glossy": GLOSSY, "emissive": EMISSIVE}

#: smallest GGX alpha used (a smaller alpha makes D overflow for near-mirror lobes)
MIN_ALPHA = 1e-3


class MaterialTable(NamedTuple):
    """The scene's materials as flat arrays for the kernels (index = material id)."""

    kind: np.ndarray       # int32 (M,) one of the KIND codes
    albedo: np.ndarray     # float64 (M, 3)
    emission: np.ndarray   # float64 (M, 3)
    ior: np.ndarray        # float64 (M,)
    alpha: np.ndarray      # float64 (M, 2) GGX alpha_x, alpha_y
    texture: np.ndarray    # int32 (M,) colour map in the scene's TextureTable, -1 for none


def pack_materials(materials: Sequence, texture_index=None) -> MaterialTable:
    """Pack :class:`~bvhtune.scene.model.Material` objects into a :class:`MaterialTable`.

    ``texture_index`` (int32 (M,), from :func:`bvhtune.render.textures.pack_textures`) gives
    each material's colour map; None: no colour maps (``albedo`` everywhere)."""
    if len(materials) == 0:
        raise ValueError("a scene needs at least one material")
    kinds, albedo, emission, ior, alpha = [], [], [], [], []
    for m in materials:
        if m.kind not in KIND_CODES:
            raise ValueError(f"material {m.name!r}: unknown kind {m.kind!r}; the renderer "
                             f"supports {', '.join(KIND_CODES)}")
        kinds.append(KIND_CODES[m.kind])
        albedo.append(np.asarray(m.albedo, dtype=np.float64))
        emission.append(np.asarray(m.emission, dtype=np.float64))
        ior.append(float(m.ior))
        ax, ay = m.roughness
        alpha.append((max(float(ax), MIN_ALPHA), max(float(ay), MIN_ALPHA)))
    return MaterialTable(
        kind=np.asarray(kinds, dtype=np.int32),
        albedo=np.ascontiguousarray(albedo, dtype=np.float64).reshape(-1, 3),
        emission=np.ascontiguousarray(emission, dtype=np.float64).reshape(-1, 3),
        ior=np.asarray(ior, dtype=np.float64),
        alpha=np.ascontiguousarray(alpha, dtype=np.float64).reshape(-1, 2),
        texture=np.full(len(materials), -1, np.int32) if texture_index is None
        else np.ascontiguousarray(texture_index, dtype=np.int32).reshape(len(materials)),
    )


# --- shading frame ------------------------------------------------------------------------

@njit(cache=True, inline="always")
def shading_frame(nx, ny, nz):
    """Tangent and bitangent completing the unit normal n to a right-handed frame.

    The tangent is the world x axis projected onto the surface (world z where the surface
    faces along x), so an anisotropic GGX lobe is oriented consistently across a
    tessellated surface rather than per triangle.
    """
    if abs(nx) < 0.9:
        rx, ry, rz = 1.0, 0.0, 0.0
    else:
        rx, ry, rz = 0.0, 0.0, 1.0
    d = rx * nx + ry * ny + rz * nz
    tx, ty, tz = rx - d * nx, ry - d * ny, rz - d * nz
    inv = 1.0 / math.sqrt(tx * tx + ty * ty + tz * tz)
    tx, ty, tz = tx * inv, ty * inv, tz * inv
    # b = n x t
    bx = ny * tz - nz * ty
    by = nz * tx - nx * tz
    bz = nx * ty - ny * tx
    return tx, ty, tz, bx, by, bz


# --- Fresnel --------------------------------------------------------------------------------

@njit(cache=True, inline="always")
def fresnel_dielectric(cos_i, eta):
    """Unpolarised Fresnel reflectance at a smooth dielectric interface.

    ``cos_i`` >= 0 is the cosine on the incident side, ``eta = eta_i / eta_t``.  Returns
    ``(F, cos_t)``; ``F = 1`` and ``cos_t = 0`` under total internal reflection.
    """
    sin2_t = eta * eta * max(0.0, 1.0 - cos_i * cos_i)
    if sin2_t >= 1.0:
        return 1.0, 0.0
    cos_t = math.sqrt(1.0 - sin2_t)
    r_parl = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    r_perp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return 0.5 * (r_parl * r_parl + r_perp * r_perp), cos_t


@njit(cache=True, inline="always")
def _schlick(f0, cos_h):
    m = 1.0 - cos_h
    m2 = m * m
    return f0 + (1.0 - f0) * (m2 * m2 * m)


# --- evaluation and sampling ----------------------------------------------------------------

@njit(cache=True, inline="always")
def is_delta(kind):
    """True for BSDFs that scatter into a discrete set of directions (no light sampling)."""
    return kind == SPECULAR or kind == DIELECTRIC


@njit(cache=True)
def bsdf_eval(mats, m, ar, ag, ab, wox, woy, woz, wix, wiy, wiz):
    """``(f_r, f_g, f_b, pdf)`` of material ``m`` with albedo ``(ar, ag, ab)`` (its table
    albedo, or the colour map's value at the hit) for the pair (wo, wi); zero for delta
    BSDFs.

    ``pdf`` is the solid-angle density with which :func:`bsdf_sample` would pick ``wi``.
    """
    kind = mats.kind[m]
    if woz <= 0.0 or wiz <= 0.0 or is_delta(kind):
        return 0.0, 0.0, 0.0, 0.0
    if kind == GLOSSY:
        ax, ay = mats.alpha[m, 0], mats.alpha[m, 1]
        hx, hy, hz = wox + wix, woy + wiy, woz + wiz
        inv = 1.0 / math.sqrt(hx * hx + hy * hy + hz * hz)
        hx, hy, hz = hx * inv, hy * inv, hz * inv
        d = ggx_D(hx, hy, hz, ax, ay)
        g2 = ggx_G2(wox, woy, woz, wix, wiy, wiz, ax, ay)
        cos_h = wix * hx + wiy * hy + wiz * hz
        common = d * g2 / (4.0 * woz * wiz)
        pdf = ggx_G1(wox, woy, woz, ax, ay) * d / (4.0 * woz)
        return (_schlick(ar, cos_h) * common, _schlick(ag, cos_h) * common,
                _schlick(ab, cos_h) * common, pdf)
    # diffuse and emissive: Lambertian
    inv_pi = 1.0 / math.pi
    return ar * inv_pi, ag * inv_pi, ab * inv_pi, wiz * inv_pi


@njit(cache=True)
def bsdf_sample(mats, m, ar, ag, ab, wox, woy, woz, u_lobe, u1, u2):
    """Sample an incident direction for outgoing ``wo`` (albedo as in :func:`bsdf_eval`).

    Returns ``(wix, wiy, wiz, w_r, w_g, w_b, pdf, delta, ok)`` where ``w = f |cos| / pdf`` is
    the sample weight, ``pdf`` the solid-angle density (0 for delta lobes, ``delta`` True)
    and ``ok`` False when no direction is produced (the path ends).
    """
    kind = mats.kind[m]
    if kind == DIELECTRIC:
        entering = woz > 0.0
        cos_o = abs(woz)
        eta = 1.0 / mats.ior[m] if entering else mats.ior[m]   # eta_i / eta_t
        f, cos_t = fresnel_dielectric(cos_o, eta)
        if u_lobe < f:
            return -wox, -woy, woz, 1.0, 1.0, 1.0, 0.0, True, True
        # refraction: wi = -eta wo + (eta cos_o - cos_t) n_o, n_o the normal on wo's side
        side = 1.0 if entering else -1.0
        k = eta * cos_o - cos_t
        wix = -eta * wox
        wiy = -eta * woy
        wiz = -eta * woz + k * side
        inv = 1.0 / math.sqrt(wix * wix + wiy * wiy + wiz * wiz)
        scale = eta * eta   # radiance scaling (eta_i / eta_t)^2
        return (wix * inv, wiy * inv, wiz * inv, ar * scale, ag * scale, ab * scale,
                0.0, True, True)
    if woz <= 0.0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, False, False
    if kind == SPECULAR:
        return -wox, -woy, woz, ar, ag, ab, 0.0, True, True
    if kind == GLOSSY:
        ax, ay = mats.alpha[m, 0], mats.alpha[m, 1]
        hx, hy, hz = ggx_sample_visible_normal(wox, woy, woz, ax, ay, u1, u2)
        cos_oh = wox * hx + woy * hy + woz * hz
        wix = 2.0 * cos_oh * hx - wox
        wiy = 2.0 * cos_oh * hy - woy
        wiz = 2.0 * cos_oh * hz - woz
        if wiz <= 0.0 or cos_oh <= 0.0:
            return wix, wiy, wiz, 0.0, 0.0, 0.0, 0.0, False, False
        g1 = ggx_G1(wox, woy, woz, ax, ay)
        ratio = ggx_G2(wox, woy, woz, wix, wiy, wiz, ax, ay) / g1
        pdf = g1 * ggx_D(hx, hy, hz, ax, ay) / (4.0 * woz)
        return (wix, wiy, wiz, _schlick(ar, cos_oh) * ratio, _schlick(ag, cos_oh) * ratio,
                _schlick(ab, cos_oh) * ratio, pdf, False, True)
    # diffuse and emissive: cosine-weighted hemisphere, weight = albedo
    wix, wiy, wiz = cosine_hemisphere(u1, u2)
    if wiz <= 0.0:
        return wix, wiy, wiz, 0.0, 0.0, 0.0, 0.0, False, False
    return wix, wiy, wiz, ar, ag, ab, wiz / math.pi, False, True


# --- Python wrappers (tests and tools) ------------------------------------------------------

@njit(cache=True)
def _eval_many(mats, m, wo, wi, f_out, pdf_out):
    for k in range(wo.shape[0]):
        fr, fg, fb, pdf = bsdf_eval(mats, m, mats.albedo[m, 0], mats.albedo[m, 1],
                                    mats.albedo[m, 2], wo[k, 0], wo[k, 1], wo[k, 2],
                                    wi[k, 0], wi[k, 1], wi[k, 2])
        f_out[k, 0], f_out[k, 1], f_out[k, 2] = fr, fg, fb
        pdf_out[k] = pdf


@njit(cache=True)
def _sample_many(mats, m, wo, u, wi_out, w_out, pdf_out, delta_out, ok_out):
    for k in range(wo.shape[0]):
        wix, wiy, wiz, wr, wg, wb, pdf, delta, ok = bsdf_sample(
            mats, m, mats.albedo[m, 0], mats.albedo[m, 1], mats.albedo[m, 2],
            wo[k, 0], wo[k, 1], wo[k, 2], u[k, 0], u[k, 1], u[k, 2])
        wi_out[k, 0], wi_out[k, 1], wi_out[k, 2] = wix, wiy, wiz
        w_out[k, 0], w_out[k, 1], w_out[k, 2] = wr, wg, wb
        pdf_out[k] = pdf
        delta_out[k] = delta
        ok_out[k] = ok


def _directions(name, values, n=None) -> np.ndarray:
    arr = np.ascontiguousarray(np.atleast_2d(np.asarray(values, dtype=np.float64)))
    if arr.ndim != 2 or arr.shape[1] != 3 or (n is not None and arr.shape[0] != n):
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    norms = np.linalg.norm(arr, axis=1)
    if not np.all(np.abs(norms - 1.0) < 1e-6):
        raise ValueError(f"{name} must be unit vectors")
    return arr


def eval_bsdf(material, wo, wi) -> tuple[np.ndarray, np.ndarray]:
    """``(f (N,3), pdf (N,))`` of one Material for unit local-frame directions (N,3)."""
    mats = pack_materials([material])
    wo = _directions("wo", wo)
    wi = _directions("wi", wi, len(wo))
    f = np.empty((len(wo), 3))
    pdf = np.empty(len(wo))
    _eval_many(mats, 0, wo, wi, f, pdf)
    return f, pdf


def sample_bsdf(material, wo, u) -> dict:
    """Sample one Material for each local-frame ``wo`` (N,3) with random numbers ``u`` (N,3).

    Returns a dict of ``wi`` (N,3), ``weight`` (N,3) = f |cos| / pdf, ``pdf`` (N,),
    ``delta`` and ``ok`` (bool (N,)).
    """
    mats = pack_materials([material])
    wo = _directions("wo", wo)
    u = np.ascontiguousarray(u, dtype=np.float64)
    if u.shape != (len(wo), 3) or u.min(initial=0.0) < 0.0 or u.max(initial=0.0) >= 1.0:
        raise ValueError(f"u must have shape ({len(wo)}, 3) with values in [0, 1)")
    n = len(wo)
    out = dict(wi=np.empty((n, 3)), weight=np.empty((n, 3)), pdf=np.empty(n),
               delta=np.empty(n, np.bool_), ok=np.empty(n, np.bool_))
    _sample_many(mats, 0, wo, u, out["wi"], out["weight"], out["pdf"], out["delta"], out["ok"])
    return out


from . import _kernel_cache  # noqa: E402

_kernel_cache.bind(globals())
