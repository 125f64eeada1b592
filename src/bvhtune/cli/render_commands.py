"""Sub-commands of the render stage: ``render``, ``preview`` and ``bench-render``.

* ``bvhtune render --scene scenes/X.yaml [--camera K] [--config JSON] [--spp N]
  [--width W --height H] [--render-seed S] --out image.png [--npy image.npy] --json``: a
  progressive render (§3.1) of camera K of the scene's camera path; prints ``build_s``,
  ``render_s`` (one per frame), ``node_visits``, ``triangle_tests``, ``rays``,
  ``alpha_tests`` and ``alpha_skipped`` (the cut-out tests and the hits they skipped: 0 in
  scenes without ``map_d``), ``image_sha256`` (SHA-256 of the accumulated float64 image) and
  the loader's ``warnings``.
* ``bvhtune preview --scene scenes/X.yaml [...] --out X.png``: a preview picture from the
  scene's first camera.
* ``bvhtune bench-render [--scene scenes/X.yaml ...]``: frame time at 128 x 128, 1 spp, 3
  bounces, recommended configuration, and the renderer's rays/s next to Embree's on the
  same rays (JSON).
"""

from __future__ import annotations

import glob
import json
from pathlib import Path
from bvhtune.cli import arguments
from bvhtune.cli.limits import check_image


def _config(text: str | None):
    from bvhtune.bvh.config import RECOMMENDED, BuildConfig

    return BuildConfig.from_json(text) if text else RECOMMENDED


def _load(args):
    """The scene, and the loader's warnings as text: with ``--json`` they go into the JSON
    object (stdout stays one object), otherwise to stderr as ``warning: ...`` lines."""
    import sys
    import warnings

    from bvhtune.cli.limits import check_detail
    from bvhtune.scene.loader import load_scene

    check_detail(args.scene, args.detail)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_scene(args.scene, detail=args.detail)
    messages = list(dict.fromkeys(str(w.message) for w in caught))
    if not getattr(args, "json", False):
        for message in messages:
            print(f"warning: {message}", file=sys.stderr)
    return scene, messages


def _camera(scene, args):
    from bvhtune.scene.cameras import camera_path, read_cameras

    cameras = read_cameras(args.cameras) if args.cameras else camera_path(scene, args.n_cameras)
    if args.camera >= len(cameras):
        source = args.cameras or f"the scene's {args.n_cameras}-camera path"
        raise ValueError(f"--camera {args.camera} is out of range: {source} has cameras "
                         f"0..{len(cameras) - 1}")
    return cameras[args.camera]


def render(args) -> int:
    """``bvhtune render``."""
    from bvhtune.render.film import image_sha256, save_npy, save_png
    from bvhtune.render.session import RenderSession

    config = _config(args.config)
    check_image(args.width, args.height)
    scene, loader_warnings = _load(args)
    camera = _camera(scene, args)
    session = RenderSession(scene, args.width, args.height, max_bounces=args.max_bounces,
                            seed=args.render_seed, threads=args.threads, mode=args.mode,
                            widths=(config.branchingFactor,))
    result = session.render_progressive(config, camera, args.spp)
    png = save_png(Path(args.out), result.image, exposure=args.exposure)
    record = {
        "scene": scene.name,
        "camera": args.camera,
        "config": config.to_dict(),
        "width": args.width,
        "height": args.height,
        "spp": args.spp,
        "max_bounces": args.max_bounces,
        "seed": args.render_seed,
        "mode": args.mode,
        "build_s": result.build_s,
        "render_s": result.render_s,
        "node_visits": result.node_visits,
        "triangle_tests": result.triangle_tests,
        "rays": result.rays,
        "alpha_tests": result.alpha_tests,
        "alpha_skipped": result.alpha_skipped,
        "image_sha256": image_sha256(result.image),
        "out": str(png),
        "warnings": loader_warnings,
    }
    if args.npy:
        record["npy"] = str(save_npy(Path(args.npy), result.image))
    if args.json:
        print(json.dumps(record))
    else:
        frames = sorted(result.render_s)
        print(f"{scene.name}: {args.width}x{args.height}, {args.spp} spp -> {png}\n"
              f"  build {result.build_s * 1e3:.2f} ms, median frame "
              f"{frames[len(frames) // 2] * 1e3:.2f} ms, {result.rays} rays")
    return 0


def preview(args) -> int:
    """``bvhtune preview``."""
    from bvhtune.render.preview import render_preview

    check_image(args.width, args.height)
    scene, loader_warnings = _load(args)
    if args.cameras is not None:
        from bvhtune.render.preview import render_contact_sheet
        from bvhtune.scene.cameras import camera_path

        path = camera_path(scene, args.n_cameras)
        wrong = [k for k in args.cameras if k >= len(path)]
        if wrong:
            raise ValueError(f"--cameras {wrong} out of range: the scene's "
                             f"{args.n_cameras}-camera path has cameras 0..{len(path) - 1}")
        summary = render_contact_sheet(scene, args.out, [path[k] for k in args.cameras],
                                       [f"camera {k}" for k in args.cameras], width=args.width,
                                       height=args.height, spp=args.spp,
                                       max_bounces=args.max_bounces, seed=args.render_seed,
                                       exposure=args.exposure, threads=args.threads)
    else:
        summary = render_preview(scene, args.out, width=args.width, height=args.height,
                                 spp=args.spp, max_bounces=args.max_bounces, seed=args.render_seed,
                                 exposure=args.exposure, npy=args.npy, threads=args.threads)
    summary["warnings"] = loader_warnings
    print(json.dumps(summary) if args.json else f"{scene.name} -> {summary['png']}")
    return 0


def bench_render(args) -> int:
    """``bvhtune bench-render``."""
    from bvhtune.render.bench import bench_render as run

    paths = args.scene or sorted(glob.glob(str(Path(args.scenes_dir) / "*.yaml")))
    if not paths:
        raise ValueError(f"no scene files given and none found in {args.scenes_dir}")
    config = _config(args.config)
    records = []
    for path in paths:
        args.scene = path
        scene, _ = _load(args)
        record = run(scene, config, width=args.width, height=args.height,
                     max_bounces=args.max_bounces, seed=args.render_seed, repeats=args.repeats,
                     threads=args.threads)
        record["scene_file"] = str(path)
        record["detail"] = args.detail
        records.append(record)
    print(json.dumps({"benchmark": "bench-render", "scenes": records},
                     indent=None if args.compact_json else 2))
    return 0


def _add_common(p, *, width=128, height=128, spp=None) -> None:
    p.add_argument("--scene", required=True, help="scene file (scenes/*.yaml) or a mesh file")
    p.add_argument("--detail", type=arguments.detail, default=None,
                   help="stand-in detail: a positive number or 'paper' (default: the file's)")
    arguments.add_measurement_arguments(
        p, ("width", "height", "max_bounces", "render_seed", "threads"), width=width,
        height=height)
    if spp is not None:
        p.add_argument("--spp", type=arguments.positive_int, default=spp,
                       help="frames of one sample per pixel, averaged (progressive)")


def _add_image_output(p, what: str) -> None:
    """``--out --npy --exposure --json`` of the commands that write a picture."""
    p.add_argument("--out", required=True, help=what)
    p.add_argument("--npy", help="also write the float32 linear image here")
    p.add_argument("--exposure", type=arguments.positive_number, default=1.0)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def register(subparsers) -> None:
    """Add this stage's sub-commands to the ``bvhtune`` parser."""
    p = subparsers.add_parser("render", help="progressive path-traced render of one camera, "
                                             "with build/frame times and traversal counters")
    _add_common(p, spp=1)
    p.add_argument("--camera", type=arguments.non_negative_int, default=0,
                   help="camera index on the scene's camera path (or in --cameras)")
    p.add_argument("--cameras", help="camera table (CSV from `bvhtune cameras`) to pick from")
    p.add_argument("--n-cameras", type=arguments.positive_int, default=100,
                   help="cameras on the scene's path when --cameras is not given (§5.2.1)")
    p.add_argument("--config", help="Table 1 configuration as JSON (default: recommended)")
    p.add_argument("--mode", choices=("mis", "light", "bsdf"), default="mis",
                   help="estimator: MIS (§3.1), light sampling only, BSDF sampling only")
    _add_image_output(p, "tone-mapped PNG to write")
    p.set_defaults(func=render)

    p = subparsers.add_parser("preview", help="preview picture of a scene from its first camera, "
                                              "or a contact sheet of chosen cameras")
    _add_common(p, width=256, height=192, spp=32)
    p.add_argument("--cameras", type=arguments.index_list, default=None,
                   help="a contact sheet of these cameras of the path instead, e.g. 0,25,50,75")
    p.add_argument("--n-cameras", type=arguments.positive_int, default=100,
                   help="cameras on the scene's path that --cameras counts in (§5.2.1)")
    _add_image_output(p, "PNG to write")
    p.set_defaults(func=preview)

    p = subparsers.add_parser("bench-render", help="frame time and rays/s of the renderer "
                                                   "against Embree on the same rays")
    p.add_argument("--scene", action="append",
                   help="scene file; repeat for several (default: every scenes/*.yaml)")
    p.add_argument("--scenes-dir", default="scenes")
    p.add_argument("--detail", type=arguments.detail, default=None)
    arguments.add_measurement_arguments(p, repeats=5)
    p.add_argument("--config", help="Table 1 configuration as JSON (default: recommended)")
    p.add_argument("--compact-json", action="store_true", help="print the JSON on one line")
    p.set_defaults(func=bench_render)
