"""Importable copies of an integrator source (the package's modules import it relatively).

``make_copy(source_text, name, directory)`` writes ``directory/name.py`` with the relative
imports made absolute and numba's cache binding (``_kernel_cache``) left out, so that two
versions of ``bvhtune.render.integrator`` can run side by side in one process.
``shade_only(source_text)`` turns a copy into one whose traversal calls read precomputed
hits from the record array instead (frame_split.py).  ``first_frames()`` gives the frames
these scripts time: every stand-in's first camera at 128 x 128, 1 spp, 3 bounces.
"""
import re
import sys
from pathlib import Path


def absolute(text: str) -> str:
    text = re.sub(r"^from \.([a-z_]+) import", r"from bvhtune.render.\1 import", text, flags=re.M)
    text = re.sub(r"^from \. import _kernel_cache.*$", "", text, flags=re.M)
    return re.sub(r"^_kernel_cache\.bind\(globals\(\)\)$", "", text, flags=re.M)


def shade_only(text: str) -> str:
    """Closest hits and occlusion come from ``rec_rays[slot - 1]`` (t, prim, u, v / hit),
    written there by frame_split.py's replay; the recording itself is switched off."""
    # the call as written before and after the hit's slot was returned (2026-12-25)
    closest = re.compile(r"t, prim, hu, hv(, hit_slot)? = ray_closest_hit(_slot)?_masked_view\([^)]*\)",
                         re.S)
    shadow = re.compile(r"if not ray_any_hit_masked_view\([^)]*\):", re.S)
    assert len(closest.findall(text)) == 1 and len(shadow.findall(text)) == 1
    # the vertices then come from the scene's arrays (hit slot -1), as before that change
    text = closest.sub(lambda m: "t, prim, hu, hv = rec_rays[slot - 1, 0], "
                       "np.int64(rec_rays[slot - 1, 1]), rec_rays[slot - 1, 2], rec_rays[slot - 1, 3]"
                       + ("\n                hit_slot = -1" if m.group(1) else ""), text)
    text = shadow.sub("if rec_rays[slot - 1, 0] == 0.0:", text)
    return text.replace("        do_record = True", "        do_record = False")


def make_copy(text: str, name: str, directory: str) -> None:
    Path(directory).mkdir(parents=True, exist_ok=True)
    Path(directory, f"{name}.py").write_text(absolute(text))
    if directory not in sys.path:
        sys.path.insert(0, directory)


#: the stand-ins the frame benchmarks render, in their printed order
STAND_INS = ("sponza", "gallery", "vokselia_spawn", "conference", "fireplace_room", "buddha",
             "car", "cornell_box")


def first_frames(threads=1, config=None, detail=None):
    """Per stand-in: ``(name, scene, session, bvh, camera)`` of its first camera, 128 x 128,
    1 spp, 3 bounces, the tree of ``config`` (default Table 1's recommended), at the scene
    file's detail (or ``detail``); ``camera`` is the session's camera frame."""
    from bvhtune.bvh.config import RECOMMENDED
    from bvhtune.render.preview import first_camera
    from bvhtune.render.session import RenderSession
    from bvhtune.scene.loader import load_scene

    for name in STAND_INS:
        scene = load_scene(f"scenes/{name}.yaml", detail=detail)
        session = RenderSession(scene, 128, 128, max_bounces=3, seed=0, threads=threads)
        bvh, _ = session.build(RECOMMENDED if config is None else config)
        yield name, scene, session, bvh, session._camera(first_camera(scene))
