"""Texture images of OBJ/MTL materials: ``map_Kd`` colour maps and ``map_d`` cut-out masks.

Images are read through Pillow (PNG, JPEG, TGA and whatever else Pillow reads) and kept as
their 8-bit texels, RGBA, row 0 the top of the image (Pillow's order; bottom-up TGAs are
flipped by Pillow).  Four bytes per texel, not four floats: a real interior carries dozens
of 1024² maps.  What the texels mean is fixed here and read the same way by the renderer
(:mod:`bvhtune.render.textures`) and the traversal's alpha test
(:mod:`bvhtune.bvh.traverse`):

* channels 0..2 are **sRGB-encoded colour**: a lookup decodes each texel to linear with the
  sRGB transfer function (IEC 61966-2-1, :data:`SRGB_TO_LINEAR`) *before* bilinear
  filtering, so filtering happens in linear light;
* channel 3 is the **scalar** that a ``map_d`` cut-out tests (texel / 255, not
  linearised: a mask is not a colour).  Which image channel becomes the scalar is the
  statement's ``-imfchan`` (``r``, ``g``, ``b``, ``m`` = matte/alpha, ``l`` = luminance),
  else, by the MTL specification's default for scalar maps, the luminance, except that an
  image with an alpha channel gives its alpha (exporters that point ``map_d`` at an RGBA
  image mean its alpha, and the image's luminance would make a cut-out of every dark
  texel).  A ``map_Kd`` image keeps its own alpha in channel 3, which nothing reads unless
  ``map_d`` names the same file.

:func:`srgb_to_linear` is the exact transfer function; :data:`SRGB_TO_LINEAR` its values
at the 256 byte codes (the kernels' lookup table).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

__all__ = ["Texture", "TextureError", "read_texture", "srgb_to_linear", "SRGB_TO_LINEAR",
           "SCALAR_CHANNELS", "ALPHA_THRESHOLD", "default_scalar_channel"]

#: ``-imfchan`` values the loader honours (``z``, depth, has no meaning for an image)
SCALAR_CHANNELS = ("r", "g", "b", "m", "l")
#: a hit whose cut-out alpha is below this is skipped (issue 17)
ALPHA_THRESHOLD = 0.5


def srgb_to_linear(values) -> np.ndarray:
    """The sRGB electro-optical transfer function on values in [0, 1] (float64)."""
    c = np.asarray(values, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


#: linear value of every 8-bit sRGB code, float64 (256,)
SRGB_TO_LINEAR = srgb_to_linear(np.arange(256) / 255.0)
SRGB_TO_LINEAR.setflags(write=False)


class TextureError(ValueError):
    """An image file that exists but Pillow cannot read; ``reason`` is Pillow's error."""

    def __init__(self, path, reason: str):
        super().__init__(f"{path}: cannot read the image ({reason})")
        self.reason = reason


@dataclass(frozen=True, eq=False)
class Texture:
    """One texture image: ``texels`` uint8 (H, W, 4), read-only (see the module docstring).

    ``path`` is the image file, ``channel`` which of its channels is the cut-out scalar in
    ``texels[..., 3]``.  Two textures are equal when they are the same file read the same
    way.
    """

    path: str
    texels: np.ndarray
    channel: str = "m"

    def __post_init__(self):
        texels = np.ascontiguousarray(self.texels, dtype=np.uint8)
        if texels.ndim != 3 or texels.shape[2] != 4 or texels.shape[0] < 1 or texels.shape[1] < 1:
            raise ValueError(f"texture {self.path}: texels must have shape (H, W, 4), got "
                             f"{texels.shape}")
        texels.setflags(write=False)
        object.__setattr__(self, "texels", texels)

    @property
    def width(self) -> int:
        return int(self.texels.shape[1])

    @property
    def height(self) -> int:
        return int(self.texels.shape[0])

    @cached_property
    def mean_linear_colour(self) -> np.ndarray:
        """The mean of the decoded (linear) colour over all texels, float64 (3,): what the
        material's class and the ``diffuse_ratio`` indicator use in place of ``Kd``."""
        mean = SRGB_TO_LINEAR[self.texels[..., :3].reshape(-1, 3)].mean(axis=0)
        mean.setflags(write=False)
        return mean

    @cached_property
    def coverage(self) -> float:
        """The share of texels whose cut-out scalar is at least :data:`ALPHA_THRESHOLD`."""
        return float(np.mean(self.texels[..., 3] >= ALPHA_THRESHOLD * 255.0))

    def __eq__(self, other):
        if not isinstance(other, Texture):
            return NotImplemented
        return self.path == other.path and self.channel == other.channel

    def __hash__(self):
        return hash((self.path, self.channel))


def read_texture(path, channel: str | None = None) -> Texture:
    """Read an image file as a :class:`Texture`.

    ``channel`` is the cut-out scalar's source (``-imfchan``, or
    :func:`default_scalar_channel`), or None for a colour map (the image's own alpha stays
    in channel 3, which is then the same as ``channel="m"``).

    Raises :class:`TextureError` naming the file when Pillow cannot read it.
    """
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    if channel is not None and channel not in SCALAR_CHANNELS:
        raise ValueError(f"texture channel must be one of {', '.join(SCALAR_CHANNELS)}, got "
                         f"{channel!r}")
    try:
        with Image.open(path) as image:
            image.load()
            if image.mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                # 16-bit and float greyscale: scale to 8 bits (convert() would clip)
                values = np.asarray(image, dtype=np.float64)
                top = 65535.0 if image.mode.startswith("I;16") or values.max() > 255 else 255.0
                if image.mode == "F":
                    top = 1.0
                grey = np.clip(np.rint(values / top * 255.0), 0, 255).astype(np.uint8)
                image = Image.fromarray(grey, "L")
            rgba = np.asarray(image.convert("RGBA"), dtype=np.uint8)
            luminance = np.asarray(image.convert("L"), dtype=np.uint8)
    except (OSError, UnidentifiedImageError, ValueError, SyntaxError) as exc:
        raise TextureError(path, f"{type(exc).__name__}: {exc}") from None
    texels = rgba.copy()
    if channel is None:
        return Texture(str(path), texels, "m")
    scalar = {"r": rgba[..., 0], "g": rgba[..., 1], "b": rgba[..., 2], "m": rgba[..., 3],
              "l": luminance}[channel]
    texels[..., 3] = scalar
    return Texture(str(path), texels, channel)


def default_scalar_channel(path) -> str:
    """``map_d``'s channel when the statement has no ``-imfchan``: ``m`` (alpha) for an image
    with an alpha channel, else ``l`` (luminance, the MTL specification's default)."""
    from PIL import Image

    try:
        with Image.open(path) as image:
            return "m" if image.mode in ("RGBA", "LA", "PA", "La", "RGBa") or \
                "transparency" in image.info else "l"
    except (OSError, ValueError, SyntaxError) as exc:
        raise TextureError(path, f"{type(exc).__name__}: {exc}") from None
