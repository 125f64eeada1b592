"""The path tracing integrator of §3.1, parallel over image tiles.

§3.1: "we implement a Monte-Carlo progressive path tracer.  To achieve real time performance
we decompose the image into tiles and process them in parallel.  Our path tracer supports
Multiple Importance Sampling [Vea98] for area lights. ... we limit the path length to three
bounces."

One call of :func:`render_frame` renders one frame: one sample per pixel, every pixel's path
traced by the tuned BVH's kernels, ``ray_closest_hit`` for path rays and ``ray_any_hit`` for
shadow rays (their ``_view`` forms, on a ``bvh_view`` taken once per tile; the renderer has no
intersection code of its own).  The closest-hit form also returns the hit's Triangle4 slot, and
the hit's vertices are read there (``hit_vertices_view``): the block the traversal has just
tested is in cache, while the scene's index and vertex arrays cost two dependent loads per hit
(frames 1.05x faster on the larger stand-ins, the same images;
docs/benchmarks/hit-vertices-2026-12-25).

Bounce counting (as pbrt-v4's ``maxdepth``): the camera ray finds the first vertex; at each
of at most ``max_bounces`` vertices the path samples a light (next-event estimation) and the
BSDF, and the BSDF ray finds the next vertex, whose emission is still counted.  So
``max_bounces = 0`` shows only emitters, ``1`` is direct lighting, and ``3`` (§3.1) casts at
most 1 camera ray + 3 bounce rays + 3 shadow rays per pixel.

Estimators (``mode``):

``MODE_MIS`` (default)
    light sampling and BSDF sampling of area lights combined with the power heuristic
    (Veach 1997).  After a delta bounce (mirror, glass) emitters count fully.
``MODE_LIGHT``
    light sampling only: emitters reached by non-delta BSDF rays are not counted.
``MODE_BSDF``
    BSDF sampling only: no shadow rays; emitters count when a path ray hits them.

The environment is always reached by BSDF rays (weight 1).  The three modes estimate the
same image; the tests check that they converge to it.

Determinism: every random number is a function of (seed, pixel, frame, dimension)
(:mod:`~bvhtune.render.sampling`) and every tile has its own counter row, summed in a
fixed order afterwards, so image and counters do not depend on the thread count.  The
traversal breaks ties by triangle id, so the image does not depend on the BVH either
(``robust`` changes hit distances in the last bits; see the tests).

Textures (issue 17): a material with a colour map takes its albedo at each hit from the map,
at the hit's interpolated texture coordinates (:func:`~bvhtune.render.textures.texture_rgb`);
cut-outs are the traversal's (``alpha``: an :func:`~bvhtune.bvh.traverse.alpha_view` or
None, in which case the kernels are compiled without the alpha test).  Every tile has five
counters: node visits, triangle tests, alpha tests, skipped (cut-away) hits, rays.

Ray offsets: a new ray starts at the hit point moved along the geometric normal by
``RAY_OFFSET * (max|p| + scene diagonal)`` to the side it leaves on, so it cannot re-hit
its own triangle; ``tmin`` is 0.  Shadow rays stop ``2 x offset`` short of the light point.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from bvhtune.bvh.gc_pause import timed
from bvhtune.bvh.traverse import (COUNTER_ALPHA_SKIPPED, COUNTER_ALPHA_TESTS, alpha_view,
                                   bvh_view, hit_vertices_view, ray_any_hit_masked_view,
                                   ray_closest_hit_slot_masked_view)

from .camera import primary_ray
from .lights import environment_radiance, sample_area_light
from .materials import DIELECTRIC, EMISSIVE, bsdf_eval, bsdf_sample, is_delta, shading_frame
from .textures import pack_textures, texture_rgb
from .sampling import (
    DIM_BSDF_LOBE,
    DIM_BSDF_U,
    DIM_BSDF_V,
    DIM_LIGHT_SELECT,
    DIM_LIGHT_U,
    DIM_LIGHT_V,
    DIM_PIXEL_X,
    DIM_PIXEL_Y,
    dimension,
    path_key,
    power_heuristic,
    sample_uniform,
)

__all__ = ["MODE_MIS", "MODE_LIGHT", "MODE_BSDF", "MODES", "RAY_OFFSET", "TILE_SIZE",
           "COUNTER_NODE_VISITS", "COUNTER_TRIANGLE_TESTS", "COUNTER_ALPHA_TESTS",
           "COUNTER_ALPHA_SKIPPED", "COUNTER_RAYS", "render_frame",
           "rays_per_path", "tile_count"]

MODE_MIS = 0
MODE_LIGHT = 1
MODE_BSDF = 2
#: estimator names (command line, tests) -> mode codes
MODES = {"mis": MODE_MIS, "light": MODE_LIGHT, "bsdf": MODE_BSDF}

#: relative ray offset (hit points are computed in float64 from float32 vertices)
RAY_OFFSET = 1e-5
#: tile edge in pixels (§3.1: tiles are rendered in parallel)
TILE_SIZE = 16

COUNTER_NODE_VISITS = 0      # filled by the traversal kernels (docs/ARCHITECTURE.md)
COUNTER_TRIANGLE_TESTS = 1
# 2 and 3: alpha tests and skipped hits, filled by the masked traversal kernels
COUNTER_RAYS = 4             # rays cast: camera, bounce and shadow rays
N_COUNTERS = 5

# kinds of recorded rays (benchmark: the same rays are given to Embree)
RAY_CLOSEST = 0
RAY_SHADOW = 1


#: stand-ins of untextured scenes (same types as real ones: one compiled kernel)
_NO_TEXTURES = pack_textures([])[0]
_NO_UVS = np.zeros((1, 2), np.float32)


def rays_per_path(max_bounces: int) -> int:
    """Most rays one path can cast: a camera ray, then a bounce and a shadow ray per bounce."""
    return 1 + 2 * max_bounces


def tile_count(width: int, height: int, tile_size: int = TILE_SIZE) -> int:
    return ((width + tile_size - 1) // tile_size) * ((height + tile_size - 1) // tile_size)


@njit(cache=True, inline="always")
def _record(record, rec_rays, rec_kind, slot, kind, ox, oy, oz, dx, dy, dz, tmin, tmax):
    if record:
        rec_rays[slot, 0] = ox
        rec_rays[slot, 1] = oy
        rec_rays[slot, 2] = oz
        rec_rays[slot, 3] = dx
        rec_rays[slot, 4] = dy
        rec_rays[slot, 5] = dz
        rec_rays[slot, 6] = tmin
        rec_rays[slot, 7] = tmax
        rec_kind[slot] = kind


@njit(cache=True, parallel=True)
def _render_tiles(bvh, alpha_mask, mats, tex, uvs, lights, tri_material, cam, width, height,
                  tile_size, seed, frame, max_bounces, mode, scene_scale, image, tile_counters,
                  record, rec_rays, rec_kind):
    tiles_x = (width + tile_size - 1) // tile_size
    n_tiles = tile_counters.shape[0]
    # Visit tiles in a scattered order so that each thread's contiguous share of the
    # iterations (static scheduling) covers all parts of the image: balanced load.
    stride = _coprime_stride(n_tiles)
    for i in prange(n_tiles):
        tile = (i * stride) % n_tiles
        # A tile's work lives in a serial function: written in the parfor body it compiled
        # to slower code (0.72-0.83x, measured at one thread), as the traversal's chunks do.
        _render_tile(bvh, alpha_mask, mats, tex, uvs, lights, tri_material, cam, width, height,
                     tile_size, tiles_x, tile, seed, frame, max_bounces, mode, scene_scale,
                     image, tile_counters[tile], record, rec_rays, rec_kind)


@njit(cache=True)
def _render_tile(bvh, alpha_mask, mats, tex, uvs, lights, tri_material, cam, width, height,
                 tile_size, tiles_x, tile, seed, frame, max_bounces, mode, scene_scale, image,
                 counters, record, rec_rays, rec_kind):
    """Trace one path per pixel of tile ``tile`` (see the module docstring) into ``image``.

    The pixel loop and the path loop are one function body on purpose.  A function per path
    (inlined or not) binds its two dozen array arguments again for every pixel, and numba
    counts each binding with an atomic increment and decrement of the array's reference
    count: 6-16% of a frame (docs/benchmarks/shading-2026-12-24).  Here they are bound once
    per tile.  The traversal reads the BVH through ``view`` (``bvh_view``) and the cut-outs
    through ``alpha`` (an ``alpha_view``, or None), both taken once per tile; ``tex`` is the
    scene's TextureTable, ``uvs`` its texture coordinates per vertex.
    """
    view = bvh_view(bvh)
    alpha = alpha_view(alpha_mask)
    verts = bvh.vertices
    tris = bvh.triangles
    n_lights = lights.triangles.shape[0]
    per_path = 1 + 2 * max_bounces             # rays_per_path(max_bounces): record slots
    x0 = (tile % tiles_x) * tile_size
    y0 = (tile // tiles_x) * tile_size
    for row in range(y0, min(y0 + tile_size, height)):
        for col in range(x0, min(x0 + tile_size, width)):
            pixel = row * width + col
            key = path_key(seed, pixel, frame)
            # the camera ray; (lr, lg, lb), the radiance arriving along it, is the sample
            ox, oy, oz, dx, dy, dz = primary_ray(
                cam, width, height, col, row,
                sample_uniform(key, DIM_PIXEL_X), sample_uniform(key, DIM_PIXEL_Y))
            tr, tg, tb = 1.0, 1.0, 1.0          # path throughput
            lr, lg, lb = 0.0, 0.0, 0.0          # radiance gathered
            prev_pdf = 0.0                      # solid-angle pdf of the BSDF ray just traced
            prev_delta = True                   # camera rays count emission fully
            slot = pixel * per_path             # this path's first record slot
            for bounce in range(max_bounces + 1):
                counters[COUNTER_RAYS] += 1
                _record(record, rec_rays, rec_kind, slot, RAY_CLOSEST, ox, oy, oz, dx, dy, dz,
                        0.0, np.inf)
                slot += 1
                t, prim, hu, hv, hit_slot = ray_closest_hit_slot_masked_view(
                    view, alpha, ox, oy, oz, dx, dy, dz, 0.0, np.inf, counters)
                if prim < 0:
                    er, eg, eb = environment_radiance(lights, dy)
                    lr += tr * er
                    lg += tg * eg
                    lb += tb * eb
                    break
                # hit point and geometric normal from the triangle (independent of the BVH
                # layout); its vertices from the leaf block just tested, which is in cache
                px, py, pz = ox + t * dx, oy + t * dy, oz + t * dz
                ax, ay, az, bx, by, bz, cx, cy, cz = hit_vertices_view(view, prim, hit_slot)
                e1x, e1y, e1z = bx - ax, by - ay, bz - az
                e2x, e2y, e2z = cx - ax, cy - ay, cz - az
                gx = e1y * e2z - e1z * e2y
                gy = e1z * e2x - e1x * e2z
                gz = e1x * e2y - e1y * e2x
                glen = math.sqrt(gx * gx + gy * gy + gz * gz)
                if glen == 0.0:
                    break  # a degenerate triangle has no normal: end the path
                gx, gy, gz = gx / glen, gy / glen, gz / glen
                m = tri_material[prim]
                kind = mats.kind[m]
                ti = mats.texture[m]
                if ti >= 0:
                    # the colour map at the hit's texture coordinates (barycentric interpolation)
                    w = 1.0 - hu - hv
                    ia, ib, ic = tris[prim, 0], tris[prim, 1], tris[prim, 2]
                    ar, ag, ab = texture_rgb(
                        tex, ti, w * uvs[ia, 0] + hu * uvs[ib, 0] + hv * uvs[ic, 0],
                        w * uvs[ia, 1] + hu * uvs[ib, 1] + hv * uvs[ic, 1])
                else:
                    ar, ag, ab = mats.albedo[m, 0], mats.albedo[m, 1], mats.albedo[m, 2]
                cos_front = -(dx * gx + dy * gy + dz * gz)     # > 0: the ray hit the front face
                if kind == EMISSIVE and cos_front > 0.0:
                    weight = 1.0
                    if not prev_delta:
                        if mode == MODE_LIGHT:
                            weight = 0.0
                        elif mode == MODE_MIS:
                            pdf_light = lights.pdf_area[prim] * t * t / cos_front
                            weight = power_heuristic(prev_pdf, pdf_light)
                    if weight > 0.0:
                        lr += tr * mats.emission[m, 0] * weight
                        lg += tg * mats.emission[m, 1] * weight
                        lb += tb * mats.emission[m, 2] * weight
                if bounce == max_bounces:
                    break
                # shading frame: two-sided surfaces face the incoming ray; glass keeps its normal
                if kind != DIELECTRIC and cos_front < 0.0:
                    nx, ny, nz = -gx, -gy, -gz
                else:
                    nx, ny, nz = gx, gy, gz
                sx, sy, sz, qx, qy, qz = shading_frame(nx, ny, nz)
                wox = -(dx * sx + dy * sy + dz * sz)
                woy = -(dx * qx + dy * qy + dz * qz)
                woz = -(dx * nx + dy * ny + dz * nz)
                offset = RAY_OFFSET * (max(abs(px), abs(py), abs(pz)) + scene_scale)

                # next-event estimation: one point on one area light, one shadow ray
                if mode != MODE_BSDF and n_lights > 0 and not is_delta(kind):
                    ltri, lx, ly, lz, lnx, lny, lnz, pdf_area = sample_area_light(
                        lights, verts, tris,
                        sample_uniform(key, dimension(bounce, DIM_LIGHT_SELECT)),
                        sample_uniform(key, dimension(bounce, DIM_LIGHT_U)),
                        sample_uniform(key, dimension(bounce, DIM_LIGHT_V)))
                    wx, wy, wz = lx - px, ly - py, lz - pz
                    dist2 = wx * wx + wy * wy + wz * wz
                    dist = math.sqrt(dist2)
                    if dist > 2.0 * offset:
                        wx, wy, wz = wx / dist, wy / dist, wz / dist
                        cos_light = -(wx * lnx + wy * lny + wz * lnz)
                        cos_surf = wx * nx + wy * ny + wz * nz
                        if cos_light > 0.0 and cos_surf > 0.0:
                            wix = wx * sx + wy * sy + wz * sz
                            wiy = wx * qx + wy * qy + wz * qz
                            fr, fg, fb, pdf_bsdf = bsdf_eval(mats, m, ar, ag, ab, wox, woy, woz,
                                                             wix, wiy, cos_surf)
                            if fr + fg + fb > 0.0:
                                sox = px + nx * offset
                                soy = py + ny * offset
                                soz = pz + nz * offset
                                tmax = dist - 2.0 * offset
                                counters[COUNTER_RAYS] += 1
                                _record(record, rec_rays, rec_kind, slot, RAY_SHADOW, sox, soy,
                                        soz, wx, wy, wz, 0.0, tmax)
                                slot += 1
                                if not ray_any_hit_masked_view(view, alpha, sox, soy, soz, wx,
                                                               wy, wz, 0.0, tmax, counters):
                                    pdf_light = pdf_area * dist2 / cos_light
                                    weight = 1.0
                                    if mode == MODE_MIS:
                                        weight = power_heuristic(pdf_light, pdf_bsdf)
                                    lm = tri_material[ltri]
                                    k = cos_surf * weight / pdf_light
                                    lr += tr * fr * mats.emission[lm, 0] * k
                                    lg += tg * fg * mats.emission[lm, 1] * k
                                    lb += tb * fb * mats.emission[lm, 2] * k

                # BSDF sampling: the next path ray
                wix, wiy, wiz, wr, wg, wb, pdf, delta, ok = bsdf_sample(
                    mats, m, ar, ag, ab, wox, woy, woz,
                    sample_uniform(key, dimension(bounce, DIM_BSDF_LOBE)),
                    sample_uniform(key, dimension(bounce, DIM_BSDF_U)),
                    sample_uniform(key, dimension(bounce, DIM_BSDF_V)))
                if not ok:
                    break
                tr *= wr
                tg *= wg
                tb *= wb
                if tr == 0.0 and tg == 0.0 and tb == 0.0:
                    break
                dx = wix * sx + wiy * qx + wiz * nx
                dy = wix * sy + wiy * qy + wiz * ny
                dz = wix * sz + wiy * qz + wiz * nz
                inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
                dx, dy, dz = dx * inv, dy * inv, dz * inv
                side = offset if dx * gx + dy * gy + dz * gz >= 0.0 else -offset
                ox, oy, oz = px + gx * side, py + gy * side, pz + gz * side
                prev_pdf = pdf
                prev_delta = delta
            image[row, col, 0] = lr
            image[row, col, 1] = lg
            image[row, col, 2] = lb


@njit(cache=True)
def _coprime_stride(n):
    """An integer near n / golden ratio that is coprime with n (a permutation step)."""
    s = max(1, int(n * 0.6180339887498949))
    while True:
        a, b = s, n
        while b:
            a, b = b, a % b
        if a == 1:
            return s
        s += 1


def render_frame(bvh, mats, lights, tri_material, cam, width, height, *, seed, frame,
                 max_bounces, mode, scene_scale, image, tile_counters, record=None,
                 textures=None, uvs=None, alpha=None):
    """Render one frame (one sample per pixel) into ``image`` (H, W, 3) float64.

    ``tile_counters`` (n_tiles, 5) int64 is overwritten with the per-tile counters
    (node visits, triangle tests, alpha tests, skipped hits, rays).  ``textures`` (a
    TextureTable) and ``uvs`` (float32 (V, 2)) are needed when a material of ``mats`` has a
    colour map; ``alpha`` is the scene's AlphaMask or None (no cut-outs).  ``record`` is
    ``None`` or a pair
    ``(rays (H*W*rays_per_path, 8) float64, kind (H*W*rays_per_path,) int8)`` that receives
    every ray cast (origin, direction, tmin, tmax; kind 0 closest, 1 shadow, -1 unused).

    Returns the wall time in seconds of the parallel kernel alone (checks, counter reset
    and buffer set-up happen before the clock starts, the garbage collector is paused
    while it runs): the ``render_s`` of
    :class:`~bvhtune.render.session.RenderSession`.
    """
    if image.shape != (height, width, 3) or image.dtype != np.float64:
        raise ValueError(f"image must be float64 ({height}, {width}, 3)")
    if tile_counters.shape != (tile_count(width, height), N_COUNTERS):
        raise ValueError(f"tile_counters must have shape ({tile_count(width, height)}, "
                         f"{N_COUNTERS})")
    if textures is None:
        if np.any(mats.texture >= 0):
            raise ValueError("a material has a colour map: pass textures and uvs")
        textures = _NO_TEXTURES
    if uvs is None:
        if np.any(mats.texture >= 0) or alpha is not None:
            raise ValueError("textured materials need the scene's uvs")
        uvs = _NO_UVS
    tile_counters[:] = 0
    if record is None:
        rec_rays = np.empty((1, 8), np.float64)
        rec_kind = np.empty(1, np.int8)
        do_record = False
    else:
        rec_rays, rec_kind = record
        need = width * height * rays_per_path(max_bounces)
        if rec_rays.shape != (need, 8) or rec_kind.shape != (need,):
            raise ValueError(f"record arrays must hold {need} rays")
        rec_kind[:] = -1
        do_record = True
    # wall time, the garbage collector paused (bvh.gc_pause)
    _, (seconds,) = timed(lambda: _render_tiles(
        bvh, alpha, mats, textures, uvs, lights, tri_material, cam, width, height, TILE_SIZE,
        seed, frame, max_bounces, mode, scene_scale, image, tile_counters, do_record, rec_rays,
        rec_kind))
    return seconds


from . import _kernel_cache  # noqa: E402

_kernel_cache.bind(globals())
