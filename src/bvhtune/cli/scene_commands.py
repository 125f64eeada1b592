"""Sub-commands of the scene stage: ``scene-info``, ``cameras`` and ``indicators``.

* ``bvhtune scene-info --scene scenes/X.yaml [--detail D|paper] [--json]``: triangles,
  meshes, lights, materials by kind, extent and load time.
* ``bvhtune cameras --scene scenes/X.yaml --n 100 --out cams.csv``: the §5.2.1 camera
  path (Catmull–Rom spline through the scene file's control points) as a CSV table.
* ``bvhtune indicators --scene scenes/X.yaml --cameras cams.csv --out indicators.csv
  [--detail D|paper]``: the 17 Table 2 indicators per camera, with their §4.2
  normalised twins (``norm_*``) and clipping flags (``clipped_*``).
"""

from __future__ import annotations

import argparse
import json
import time

from bvhtune.scene.cameras import camera_path, read_cameras, write_cameras, \
    write_csv_atomically
from bvhtune.scene.indicators import (CAMERA_NORMALISATIONS, CLIPPED_NAMES,
                                      DEFAULT_CAMERA_NORMALISATION, indicator_table)
from bvhtune.scene.loader import load_scene
from bvhtune.cli import arguments


def _add_scene_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", required=True,
                        help="scene file (scenes/*.yaml) or a mesh file (.obj, .ply, ...)")
    parser.add_argument("--detail", type=arguments.detail, default=None,
                        help="stand-in detail: a positive number, or 'paper' for the scene "
                             "file's paper_detail (default: the file's detail)")


def _load(args):
    """The scene at ``--detail``, after checking that it fits in memory."""
    from bvhtune.cli.limits import check_detail

    check_detail(args.scene, args.detail)
    return load_scene(args.scene, detail=args.detail)


def scene_info(args) -> int:
    """``bvhtune scene-info``."""
    start = time.perf_counter()
    scene = _load(args)
    load_s = time.perf_counter() - start
    info = scene.summary()
    info["load_s"] = load_s
    if args.json:
        print(json.dumps(info))
    else:
        kinds = ", ".join(f"{k} {n}" for k, n in info["triangles_by_material_kind"].items() if n)
        print(f"{info['name']} ({info['source']}): {info['triangles']} triangles, "
              f"{info['meshes']} meshes, {info['lights']} lights "
              f"({info['area_lights']} area, environment {'on' if info['environment_light'] else 'off'}), "
              f"{info['materials']} materials [{kinds}], extent {info['extent']:.4g}, "
              f"loaded in {load_s:.3f} s")
    return 0


def cameras(args) -> int:
    """``bvhtune cameras``."""
    scene = _load(args)
    path = write_cameras(camera_path(scene, args.n), args.out)
    print(json.dumps({"scene": scene.name, "cameras": args.n, "out": str(path)}))
    return 0


def indicators(args) -> int:
    """``bvhtune indicators``."""
    scene = _load(args)
    cams = read_cameras(args.cameras)
    start = time.perf_counter()
    table = indicator_table(scene, cams, args.camera_normalisation)
    compute_s = time.perf_counter() - start
    path = write_csv_atomically(table, args.out)
    clipped = {name[len("clipped_"):]: int(table[name].sum()) for name in CLIPPED_NAMES
               if table[name].any()}
    print(json.dumps({"scene": scene.name, "cameras": len(cams), "out": str(path),
                      "compute_s": compute_s, "clipped": clipped}))
    return 0


def register(subparsers) -> None:
    """Add this stage's sub-commands to the ``bvhtune`` parser."""
    p = subparsers.add_parser("scene-info", help="summarise a scene (triangles, meshes, "
                                                 "lights, materials, extent, load time)")
    _add_scene_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=scene_info)

    p = subparsers.add_parser("cameras", help="camera path through the scene's control "
                                              "points (§5.2.1) as CSV")
    _add_scene_arguments(p)
    p.add_argument("--n", type=arguments.positive_int, default=100, help="number of cameras (100)")
    p.add_argument("--out", required=True, help="output CSV")
    p.set_defaults(func=cameras)

    p = subparsers.add_parser("indicators", help="the 17 Table 2 indicators per camera, raw "
                                                 "and normalised (§4.2), as CSV")
    _add_scene_arguments(p)
    p.add_argument("--cameras", required=True, help="camera table from `bvhtune cameras`")
    p.add_argument("--camera-normalisation", choices=CAMERA_NORMALISATIONS,
                   default=DEFAULT_CAMERA_NORMALISATION,
                   help="range of the camera and target coordinates: table2 (-10..10, Table 2), "
                        "section4.2 (-1e4..1e4, §4.2) or scene (the scene's bounding box: its "
                        f"centre +- half its diagonal); default {DEFAULT_CAMERA_NORMALISATION}")
    p.add_argument("--out", required=True, help="output CSV")
    p.set_defaults(func=indicators)
