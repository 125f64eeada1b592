"""Preview pictures: what the tuner is tuning, seen from a scene's first camera.

The issue asks for "a preview render of every stand-in scene from its first camera, so a
person can see what is being tuned".  :func:`render_preview` renders a few progressive
frames with the recommended configuration (the image does not depend on it) and writes the
tone-mapped PNG (and optionally the float image).
"""

from __future__ import annotations

from pathlib import Path

from bvhtune.bvh.config import RECOMMENDED, BuildConfig

from .film import image_sha256, save_npy, save_png
from .session import RenderSession

__all__ = ["first_camera", "render_preview", "render_contact_sheet"]


def first_camera(scene):
    """The first camera of the scene's path: its first control point (§5.2.1)."""
    if not scene.camera_points:
        raise ValueError(f"scene {scene.name!r} ({scene.source}) has no camera control points")
    return scene.camera_points[0]


def render_preview(scene, out, *, camera=None, width: int = 256, height: int = 192,
                   spp: int = 32, max_bounces: int = 3, seed: int = 0, exposure: float = 1.0,
                   config: BuildConfig = RECOMMENDED, npy=None, threads=None) -> dict:
    """Render ``scene`` from ``camera`` (default: its first camera) and save a PNG at ``out``.

    Returns a summary dict (paths, size, spp, build and per-frame render times, counters,
    image hash).
    """
    camera = camera if camera is not None else first_camera(scene)
    # only the configuration's width is needed: a preview leaves the others' compilation to
    # whichever process is at it (the first jobs of a fresh install)
    session = RenderSession(scene, width, height, max_bounces=max_bounces, seed=seed,
                            threads=threads, widths=(config.branchingFactor,))
    result = session.render_progressive(config, camera, spp)
    png = save_png(Path(out), result.image, exposure=exposure)
    summary = {
        "scene": scene.name,
        "triangles": scene.num_triangles,
        "png": str(png),
        "width": width,
        "height": height,
        "spp": spp,
        "max_bounces": max_bounces,
        "build_s": result.build_s,
        "render_s": result.render_s,
        "rays": result.rays,
        "image_sha256": image_sha256(result.image),
    }
    if npy is not None:
        summary["npy"] = str(save_npy(Path(npy), result.image))
    return summary


def render_contact_sheet(scene, out, cameras, labels, *, width: int = 256, height: int = 192,
                         spp: int = 32, max_bounces: int = 3, seed: int = 0, exposure: float = 1.0,
                         config: BuildConfig = RECOMMENDED, columns: int = 4,
                         threads=None) -> dict:
    """Render several cameras of a path side by side in one PNG (a contact sheet), each
    labelled, so that a user can check an automatic or hand-placed camera path at a glance.

    ``cameras`` are :class:`~bvhtune.scene.cameras.Camera` objects and ``labels`` their
    captions (e.g. "camera 25"). Returns a summary dict with one entry per camera.
    """
    from PIL import Image, ImageDraw

    from bvhtune.atomic import write_atomic

    from .film import tonemap

    if len(cameras) != len(labels) or not cameras:
        raise ValueError("a contact sheet needs at least one camera and one label per camera")
    # only the configuration's width is needed: the others' compilation is left to whichever
    # process is at it
    session = RenderSession(scene, width, height, max_bounces=max_bounces, seed=seed,
                            threads=threads, widths=(config.branchingFactor,))
    columns = max(1, min(columns, len(cameras)))
    rows = -(-len(cameras) // columns)
    gap, caption = 4, 14
    sheet = Image.new("RGB", (columns * (width + gap) + gap, rows * (height + caption + gap) + gap),
                      (32, 32, 32))
    draw = ImageDraw.Draw(sheet)
    frames = []
    for i, (camera, label) in enumerate(zip(cameras, labels)):
        result = session.render_progressive(config, camera, spp)
        x = gap + (i % columns) * (width + gap)
        y = gap + (i // columns) * (height + caption + gap)
        sheet.paste(Image.fromarray(tonemap(result.image, exposure), "RGB"), (x, y + caption))
        draw.text((x + 2, y + 1), label, fill=(230, 230, 230))
        frames.append({"label": label, "position": camera.position.tolist(),
                       "target": camera.target.tolist(), "vertical_fov": camera.vertical_fov,
                       "image_sha256": image_sha256(result.image)})
    png = write_atomic(Path(out), lambda fh: sheet.save(fh, "PNG"), mode="wb")
    return {"scene": scene.name, "png": str(png), "width": width, "height": height,
            "spp": spp, "cameras": frames}
