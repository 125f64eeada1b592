"""Textures for the render kernels: one packed texel atlas, colour lookups, cut-out masks.

The scene's :class:`~bvhtune.scene.textures.Texture` images are packed end to end into one
uint8 array (``TextureTable.texels``, (N, 4) RGBA bytes, each image row by row from its
top row); texture ``k`` starts at texel ``offset[k]`` and is ``width[k]`` x ``height[k]``.
Each material has a colour-map index (``MaterialTable.texture``, -1 for none) and each
triangle a cut-out index (``AlphaMask.triangle_texture``, -1 for opaque), both into the same
table, so an image used as both ``map_Kd`` and ``map_d`` is stored once.

A colour lookup (:func:`texture_rgb`) decodes the four texels of the bilinear footprint
(:func:`~bvhtune.bvh.traverse.texel_footprint`: repeat wrap, v = 0 the bottom row) from
sRGB to linear through a 256-entry table and blends them, so filtering is done in linear
light.  The cut-out test itself is the traversal's (:func:`~bvhtune.bvh.traverse.texture_alpha`),
since skipping a hit is traversal work.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np
from numba import njit

from bvhtune.bvh.traverse import AlphaMask, make_alpha_mask, texel_footprint, texture_alpha
from bvhtune.scene.textures import SRGB_TO_LINEAR, Texture

__all__ = ["TextureTable", "pack_textures", "scene_alpha_mask", "texture_rgb", "sample_texture"]


class TextureTable(NamedTuple):
    """Every texture of a scene as plain arrays (see the module docstring)."""

    texels: np.ndarray   # uint8 (N, 4)
    offset: np.ndarray   # int64 (K,)
    width: np.ndarray    # int32 (K,)
    height: np.ndarray   # int32 (K,)
    srgb: np.ndarray     # float64 (256,) linear value of each sRGB byte


def pack_textures(materials: Sequence) -> tuple[TextureTable, np.ndarray, np.ndarray]:
    """Pack the materials' textures: ``(table, colour index (M,), cut-out index (M,))``,
    int32 indices into the table, -1 where a material has none.  An empty table (one
    black texel, never read) when no material has a texture, so the kernels' argument
    types stay the same."""
    textures: list[Texture] = []
    index: dict[Texture, int] = {}

    def slot(texture) -> int:
        if texture is None:
            return -1
        if texture not in index:
            index[texture] = len(textures)
            textures.append(texture)
        return index[texture]

    colour = np.array([slot(m.texture) for m in materials], np.int32)
    alpha = np.array([slot(m.alpha_texture) for m in materials], np.int32)
    return _table(textures), colour, alpha


def _table(textures: Sequence[Texture]) -> TextureTable:
    if textures:
        texels = np.concatenate([t.texels.reshape(-1, 4) for t in textures])
        sizes = np.array([t.width * t.height for t in textures], np.int64)
        offset = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        width = np.array([t.width for t in textures], np.int32)
        height = np.array([t.height for t in textures], np.int32)
    else:
        texels = np.zeros((1, 4), np.uint8)
        offset = np.zeros(0, np.int64)
        width = height = np.zeros(0, np.int32)
    return TextureTable(np.ascontiguousarray(texels), offset, width, height,
                        np.ascontiguousarray(SRGB_TO_LINEAR, dtype=np.float64))


def scene_alpha_mask(scene, table: TextureTable, alpha_index: np.ndarray) -> AlphaMask | None:
    """The traversal's :class:`~bvhtune.bvh.traverse.AlphaMask` for ``scene``, or None when
    no triangle is cut out (the kernels then compile without the alpha test)."""
    per_triangle = np.asarray(alpha_index, np.int32)[scene.triangle_material]
    if not np.any(per_triangle >= 0):
        return None
    return make_alpha_mask(per_triangle, scene.uvs, table.texels, table.offset, table.width,
                           table.height)


@njit(cache=True, inline="always")
def texture_rgb(table, tex, s, t):
    """Linear (r, g, b) of texture ``tex`` at (s, t): bilinear, repeat wrap, sRGB decoded
    per texel before blending."""
    w = np.int64(table.width[tex])
    i0, i1, j0, j1, fx, fy = texel_footprint(w, np.int64(table.height[tex]), s, t)
    base = np.int64(table.offset[tex])
    k00 = base + j0 * w + i0
    k10 = base + j0 * w + i1
    k01 = base + j1 * w + i0
    k11 = base + j1 * w + i1
    texels = table.texels
    lut = table.srgb
    w00 = (1.0 - fx) * (1.0 - fy)
    w10 = fx * (1.0 - fy)
    w01 = (1.0 - fx) * fy
    w11 = fx * fy
    r = (w00 * lut[texels[k00, 0]] + w10 * lut[texels[k10, 0]] + w01 * lut[texels[k01, 0]]
         + w11 * lut[texels[k11, 0]])
    g = (w00 * lut[texels[k00, 1]] + w10 * lut[texels[k10, 1]] + w01 * lut[texels[k01, 1]]
         + w11 * lut[texels[k11, 1]])
    b = (w00 * lut[texels[k00, 2]] + w10 * lut[texels[k10, 2]] + w01 * lut[texels[k01, 2]]
         + w11 * lut[texels[k11, 2]])
    return r, g, b


@njit(cache=True)
def _sample_many(table, tex, st, rgb_out, alpha_out):
    flat = table.texels.reshape(-1)
    for k in range(st.shape[0]):
        r, g, b = texture_rgb(table, tex, st[k, 0], st[k, 1])
        rgb_out[k, 0], rgb_out[k, 1], rgb_out[k, 2] = r, g, b
        alpha_out[k] = texture_alpha(flat, table.offset, table.width, table.height, tex,
                                     st[k, 0], st[k, 1])


def sample_texture(texture: Texture, st) -> tuple[np.ndarray, np.ndarray]:
    """The kernels' lookups of one texture at texture coordinates ``st`` (N, 2): linear
    colour (N, 3) and cut-out scalar (N,).  For tests and tools."""
    if not isinstance(texture, Texture):
        raise TypeError(f"texture must be a Texture, got {type(texture).__name__}")
    st = np.ascontiguousarray(np.atleast_2d(np.asarray(st, dtype=np.float64)))
    if st.ndim != 2 or st.shape[1] != 2 or not np.all(np.isfinite(st)):
        raise ValueError(f"st must be finite texture coordinates of shape (N, 2), got "
                         f"{st.shape}")
    rgb = np.empty((len(st), 3))
    alpha = np.empty(len(st))
    _sample_many(_table([texture]), 0, st, rgb, alpha)
    return rgb, alpha


from . import _kernel_cache  # noqa: E402

_kernel_cache.bind(globals())
