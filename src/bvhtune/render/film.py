"""Film: accumulation of progressive frames, tone mapping and image files (§3.1).

§3.1's renderer is progressive: one sample per pixel per iteration, and the image is the
pixel-wise mean over the frames rendered so far.  :class:`Film` keeps the float64 sum and
the frame count; :meth:`Film.mean` is the converging estimate.

Images are saved as a tone-mapped 8-bit sRGB PNG (exposure, clamp, sRGB transfer curve) for
people and as a float32 ``.npy`` (linear radiance, (H, W, 3)) for programs.  Both are
written atomically (a temporary file in the same directory, then ``os.replace``).
:func:`image_sha256` hashes the float image so runs can be compared exactly.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from bvhtune.atomic import write_atomic

__all__ = ["Film", "tonemap", "save_png", "save_npy", "image_sha256"]


class Film:
    """Running sum (and sum of squares) of frames of a ``width`` x ``height`` RGB image."""

    def __init__(self, width: int, height: int):
        if width <= 0 or height <= 0:
            raise ValueError(f"film size must be positive, got {width}x{height}")
        self.width, self.height = int(width), int(height)
        self._sum = np.zeros((self.height, self.width, 3), np.float64)
        self._sum_sq = np.zeros_like(self._sum)
        self.frames = 0

    def add(self, frame: np.ndarray) -> None:
        """Accumulate one frame (H, W, 3) of radiance estimates."""
        frame = np.asarray(frame)
        if frame.shape != self._sum.shape:
            raise ValueError(f"frame has shape {frame.shape}, film is {self._sum.shape}")
        self._sum += frame
        self._sum_sq += np.square(frame)
        self.frames += 1

    def mean(self) -> np.ndarray:
        """Pixel-wise mean over the accumulated frames (float64 (H, W, 3))."""
        if self.frames == 0:
            raise ValueError("the film has no frames yet")
        return self._sum / self.frames

    def variance(self) -> np.ndarray:
        """Pixel-wise sample variance of the frames (ddof = 1; the variance of the mean is
        this divided by :attr:`frames`).  Used by the tests to derive noise tolerances."""
        if self.frames < 2:
            raise ValueError("the variance needs at least two frames")
        n = self.frames
        mean = self._sum / n
        return np.maximum(self._sum_sq - n * mean * mean, 0.0) / (n - 1)


def _srgb(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) on values in [0, 1]."""
    return np.where(linear <= 0.0031308, 12.92 * linear,
                    1.055 * np.power(linear, 1.0 / 2.4) - 0.055)


def tonemap(image: np.ndarray, exposure: float = 1.0) -> np.ndarray:
    """Linear radiance (H, W, 3) -> 8-bit sRGB (H, W, 3): scale, clamp to [0, 1], encode.

    NaN or infinite pixels (there should be none) are shown as magenta so they are seen.
    """
    # NaN would turn every pixel black and 0 or less as well: an image that looks rendered
    # but shows nothing, so refuse the exposure instead
    if isinstance(exposure, bool) or not isinstance(exposure, (int, float, np.number)) \
            or not np.isfinite(exposure) or exposure <= 0:
        raise ValueError(f"exposure must be a positive finite number, got {exposure!r}")
    image = np.asarray(image, dtype=np.float64)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"image must have shape (H, W, 3), got {image.shape}")
    scaled = np.clip(np.nan_to_num(image * exposure, nan=0.0, posinf=1.0), 0.0, 1.0)
    out = np.round(_srgb(scaled) * 255.0).astype(np.uint8)
    bad = ~np.isfinite(image).all(axis=2)
    out[bad] = (255, 0, 255)
    return out


def _atomic_write(path: Path, write) -> Path:
    return write_atomic(path, write, mode="wb")


def save_png(path, image: np.ndarray, exposure: float = 1.0) -> Path:
    """Write the tone-mapped image as PNG (atomically)."""
    from PIL import Image

    pixels = tonemap(image, exposure)
    return _atomic_write(Path(path), lambda fh: Image.fromarray(pixels, "RGB").save(fh, "PNG"))


def save_npy(path, image: np.ndarray) -> Path:
    """Write the linear float image as float32 ``.npy`` (atomically)."""
    data = np.ascontiguousarray(image, dtype=np.float32)
    return _atomic_write(Path(path), lambda fh: np.save(fh, data))


def image_sha256(image: np.ndarray) -> str:
    """SHA-256 of the float image (float64, C order, little-endian) and its shape."""
    data = np.ascontiguousarray(image, dtype="<f8")
    h = hashlib.sha256()
    h.update(repr(data.shape).encode())
    h.update(data.tobytes())
    return h.hexdigest()
