"""Random numbers and the sampling routines of the path tracer (§3.1).

Counter-based random numbers
----------------------------
§3.1's renderer is a progressive path tracer whose tiles run in parallel.  For the image to
be the same whatever the thread count (and whatever order the tiles are scheduled in), no
random state is shared between pixels: every random number is a pure function

    u = uniform(seed, pixel, frame, dimension)

computed by hashing.  The path key ``path_key(seed, pixel, frame)`` is mixed once per path
and then each dimension ``d`` gives the ``d``-th output of SplitMix64 started from that key
(Steele, Lea and Flood 2014: ``mix64(key + (d + 1) * golden)``), i.e. a well-tested
counter-based generator.  Dimensions are assigned by a fixed layout (:func:`dimension`) so
that a path uses the same numbers for the same decision whatever happened before, which
keeps images of different BVH configurations aligned sample by sample.

Sampling routines
-----------------
Cosine-weighted hemisphere (Malley's method), uniform points on triangles (pbrt-v4
``SampleUniformTriangle``), discrete sampling from an alias table (Walker 1977, built by
Vose's method, 1991), the power heuristic of multiple
importance sampling (Veach 1997, §3.1 "Multiple Importance Sampling [Vea98]"), and the
anisotropic GGX (Trowbridge–Reitz) microfacet distribution of Walter et al. 2007 with
Heitz's visible-normal sampling (JCGT 2018), used by the glossy material (§3.1 "Glossy
materials are implemented using anisotropic GGX distribution [WMLT07]").

All kernels work on scalars and tuples (no allocation), in float64.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "path_key",
    "sample_uniform",
    "uniform",
    "dimension",
    "cosine_hemisphere",
    "uniform_triangle",
    "alias_table",
    "sample_alias",
    "power_heuristic",
    "ggx_D",
    "ggx_lambda",
    "ggx_G1",
    "ggx_G2",
    "ggx_sample_visible_normal",
    "DIM_PIXEL_X",
    "DIM_PIXEL_Y",
    "DIMS_PER_BOUNCE",
    "DIM_LIGHT_SELECT",
    "DIM_LIGHT_U",
    "DIM_LIGHT_V",
    "DIM_BSDF_LOBE",
    "DIM_BSDF_U",
    "DIM_BSDF_V",
]

# --- counter-based generator -------------------------------------------------------------

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)      # SplitMix64 increment (2^64 / golden ratio)
_MIX_A = np.uint64(0xBF58476D1CE4E5B9)
_MIX_B = np.uint64(0x94D049BB133111EB)
_SALT_SEED = np.uint64(0x5851F42D4C957F2D)   # distinct odd constants keep the three inputs
_SALT_PIXEL = np.uint64(0xD1342543DE82EF95)  # from cancelling each other out
_SALT_FRAME = np.uint64(0xAF251AF3B0F025B5)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_ONE = np.uint64(1)
_INV_2_53 = 1.0 / 9007199254740992.0         # 2^-53: 53 random bits -> [0, 1)

#: dimension layout of one path: two for the pixel jitter, then six per bounce
DIM_PIXEL_X = 0
DIM_PIXEL_Y = 1
DIMS_PER_BOUNCE = 6
DIM_LIGHT_SELECT = 0   # which emissive triangle (next-event estimation)
DIM_LIGHT_U = 1        # point on it
DIM_LIGHT_V = 2
DIM_BSDF_LOBE = 3      # reflection or refraction (dielectric)
DIM_BSDF_U = 4         # direction
DIM_BSDF_V = 5


@njit(cache=True, inline="always")
def _mix64(z):
    """SplitMix64's finaliser (a bijection of uint64 with full avalanche)."""
    z = (z ^ (z >> _S30)) * _MIX_A
    z = (z ^ (z >> _S27)) * _MIX_B
    return z ^ (z >> _S31)


@njit(cache=True)
def path_key(seed, pixel, frame):
    """The 64-bit key of one path: a hash of (seed, pixel index, frame index)."""
    k = _mix64(np.uint64(seed) * _GOLDEN + _SALT_SEED)
    k = _mix64(k ^ (np.uint64(pixel) * _SALT_PIXEL))
    return _mix64(k ^ (np.uint64(frame) * _SALT_FRAME))


@njit(cache=True, inline="always")
def sample_uniform(key, dim):
    """Uniform float64 in [0, 1) for dimension ``dim`` of the path with ``key``."""
    z = _mix64(key + (np.uint64(dim) + _ONE) * _GOLDEN)
    return np.float64(z >> _S11) * _INV_2_53


@njit(cache=True, inline="always")
def dimension(bounce, offset):
    """The dimension of decision ``offset`` (``DIM_LIGHT_SELECT`` ...) at bounce ``bounce``."""
    return 2 + DIMS_PER_BOUNCE * bounce + offset


@njit(cache=True)
def _uniform_array(seed, pixel, frame, dim, out):
    for i in range(out.shape[0]):
        out[i] = sample_uniform(path_key(seed[i], pixel[i], frame[i]), dim[i])


def uniform(seed, pixel, frame, dim) -> np.ndarray:
    """Vectorised ``uniform(seed, pixel, frame, dimension)`` (for tests and tools).

    All four arguments broadcast against each other; they must be non-negative integers.
    """
    arrays = np.broadcast_arrays(*(np.asarray(a) for a in (seed, pixel, frame, dim)))
    for name, a in zip(("seed", "pixel", "frame", "dimension"), arrays):
        if not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"{name} must be integers, got dtype {a.dtype}")
        if a.size and a.min() < 0:
            raise ValueError(f"{name} must be non-negative, got {a.min()}")
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(a.reshape(-1), dtype=np.int64) for a in arrays]
    out = np.empty(flat[0].shape[0], np.float64)
    _uniform_array(flat[0], flat[1], flat[2], flat[3], out)
    return out.reshape(shape)


# --- warping functions -------------------------------------------------------------------

@njit(cache=True, inline="always")
def cosine_hemisphere(u1, u2):
    """Malley's method: a direction about +z with density cos(theta) / pi."""
    r = math.sqrt(u1)
    phi = 2.0 * math.pi * u2
    x = r * math.cos(phi)
    y = r * math.sin(phi)
    z = math.sqrt(max(0.0, 1.0 - u1))
    return x, y, z


@njit(cache=True, inline="always")
def uniform_triangle(u1, u2):
    """Barycentric weights (b0, b1, b2) of a point uniformly distributed in a triangle."""
    su = math.sqrt(u1)
    b0 = 1.0 - su
    b1 = u2 * su
    return b0, b1, 1.0 - b0 - b1


@njit(cache=True)
def alias_table(p):
    """Walker's alias table of the distribution ``p`` (float64, sums to 1), built by Vose's
    method: ``(threshold, alias)``, float64 and int32 arrays of ``len(p)``.

    :func:`sample_alias` draws index ``i`` with probability ``p[i]`` in constant time, where
    a binary search of the CDF takes ``log2(len(p))`` dependent, mostly mispredicted steps
    (about 100 ns per draw among 7,360 lights; docs/benchmarks/alias-lights-2026-12-25).
    Slot ``k`` keeps its own index with probability ``threshold[k]`` and otherwise gives
    ``alias[k]``; each slot is drawn with probability ``1 / len(p)``.
    """
    n = p.shape[0]
    threshold = np.ones(n, np.float64)
    alias = np.arange(n).astype(np.int32)
    scaled = p * n
    small = np.empty(n, np.int64)
    large = np.empty(n, np.int64)
    n_small = 0
    n_large = 0
    for i in range(n):
        if scaled[i] < 1.0:
            small[n_small] = i
            n_small += 1
        else:
            large[n_large] = i
            n_large += 1
    # pair an underfull slot with an overfull index, which gives it the rest of the slot
    while n_small > 0 and n_large > 0:
        n_small -= 1
        s = small[n_small]
        l = large[n_large - 1]
        threshold[s] = scaled[s]
        alias[s] = l
        scaled[l] = (scaled[l] + scaled[s]) - 1.0
        if scaled[l] < 1.0:
            n_large -= 1
            small[n_small] = l
            n_small += 1
    # what is left is full up to rounding: it keeps its own index (threshold 1)
    return threshold, alias


@njit(cache=True, inline="always")
def sample_alias(threshold, alias, u):
    """Index drawn from an :func:`alias_table` with one uniform ``u`` in [0, 1): its
    integer part (times the table's length) picks the slot, its fraction decides between
    the slot's own index and its alias (as pbrt-v4's ``AliasTable::Sample``)."""
    n = threshold.shape[0]
    scaled = u * n
    slot = min(int(scaled), n - 1)
    if scaled - slot < threshold[slot]:
        return slot
    return alias[slot]


@njit(cache=True, inline="always")
def power_heuristic(pdf_a, pdf_b):
    """Veach's power heuristic (beta = 2): the MIS weight of the strategy with ``pdf_a``."""
    a = pdf_a * pdf_a
    b = pdf_b * pdf_b
    if a + b == 0.0 or not math.isfinite(a + b):
        return 1.0 if pdf_a > pdf_b else 0.0
    return a / (a + b)


# --- anisotropic GGX (Trowbridge–Reitz), Walter et al. 2007 ------------------------------

@njit(cache=True, inline="always")
def ggx_D(hx, hy, hz, ax, ay):
    """Normal distribution D(h) of anisotropic GGX for a unit half vector in the local frame."""
    if hz <= 0.0:
        return 0.0
    sx = hx / ax
    sy = hy / ay
    k = sx * sx + sy * sy + hz * hz
    return 1.0 / (math.pi * ax * ay * k * k)


@njit(cache=True, inline="always")
def ggx_lambda(wx, wy, wz, ax, ay):
    """Smith's Lambda(w) of anisotropic GGX (Heitz 2014, eq. 86)."""
    z2 = wz * wz
    if z2 == 0.0:
        return np.inf
    a2t2 = (ax * ax * wx * wx + ay * ay * wy * wy) / z2
    return 0.5 * (math.sqrt(1.0 + a2t2) - 1.0)


@njit(cache=True, inline="always")
def ggx_G1(wx, wy, wz, ax, ay):
    """Smith masking G1(w) = 1 / (1 + Lambda(w))."""
    return 1.0 / (1.0 + ggx_lambda(wx, wy, wz, ax, ay))


@njit(cache=True, inline="always")
def ggx_G2(ox, oy, oz, ix, iy, iz, ax, ay):
    """Height-correlated masking-shadowing G2(wo, wi) = 1 / (1 + Lambda(wo) + Lambda(wi))."""
    return 1.0 / (1.0 + ggx_lambda(ox, oy, oz, ax, ay) + ggx_lambda(ix, iy, iz, ax, ay))


@njit(cache=True, inline="always")
def ggx_sample_visible_normal(wx, wy, wz, ax, ay, u1, u2):
    """Heitz 2018 (JCGT 7(4)): a microfacet normal distributed as D_w(h) = G1 <w,h> D(h) / w_z.

    ``w`` is the outgoing direction in the local frame with ``wz > 0``.
    """
    # stretch the view direction to the hemisphere configuration
    vx = ax * wx
    vy = ay * wy
    vz = wz
    inv = 1.0 / math.sqrt(vx * vx + vy * vy + vz * vz)
    vx *= inv
    vy *= inv
    vz *= inv
    lensq = vx * vx + vy * vy
    if lensq > 0.0:
        il = 1.0 / math.sqrt(lensq)
        t1x, t1y, t1z = -vy * il, vx * il, 0.0
    else:
        t1x, t1y, t1z = 1.0, 0.0, 0.0
    # t2 = cross(v, t1)
    t2x = vy * t1z - vz * t1y
    t2y = vz * t1x - vx * t1z
    t2z = vx * t1y - vy * t1x
    r = math.sqrt(u1)
    phi = 2.0 * math.pi * u2
    p1 = r * math.cos(phi)
    p2 = r * math.sin(phi)
    s = 0.5 * (1.0 + vz)
    p2 = (1.0 - s) * math.sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2
    p3 = math.sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2))
    nx = p1 * t1x + p2 * t2x + p3 * vx
    ny = p1 * t1y + p2 * t2y + p3 * vy
    nz = p1 * t1z + p2 * t2z + p3 * vz
    # unstretch
    hx = ax * nx
    hy = ay * ny
    hz = max(0.0, nz)
    inv = 1.0 / math.sqrt(hx * hx + hy * hy + hz * hz)
    return hx * inv, hy * inv, hz * inv


from . import _kernel_cache  # noqa: E402

_kernel_cache.bind(globals())
