"""Run with streams.patch applied, /tmp/exp/integ_head.py = HEAD's integrator:
    .venv/bin/python docs/benchmarks/streams-2026-12-24/check_frame.py 48 40 cornell_box,car,sponza

HEAD's integrator (single-ray kernels) against the working tree's (streams): image, counters
and recorded rays bit for bit, on every stand-in, plain and robust, with recording."""
import sys, numpy as np, numba
from pathlib import Path
ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / 'docs/benchmarks/shading-2026-12-24'))
from copies import make_copy
import importlib
make_copy(open('/tmp/exp/integ_head.py').read(), 'integ_old', '/tmp/exp/ic')
make_copy(open(ROOT / 'src/bvhtune/render/integrator.py').read(), 'integ_new', '/tmp/exp/ic')
old, new = importlib.import_module('integ_old'), importlib.import_module('integ_new')
from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.render.preview import first_camera
from bvhtune.render.session import RenderSession
from bvhtune.scene.loader import load_scene
W, H = int(sys.argv[1]), int(sys.argv[2])
for name in sys.argv[3].split(","):
    scene = load_scene(f"scenes/{name}.yaml")
    s = RenderSession(scene, W, H, max_bounces=3, seed=0, threads=2)
    for cfg in (RECOMMENDED, BuildConfig(**{**RECOMMENDED.to_dict(), "robust": True, "branchingFactor": 8})):
        bvh, _ = s.build(cfg)
        cam = s._camera(first_camera(scene))
        outs = []
        for m in (old, new):
            img, tc = np.zeros_like(s._image), np.zeros_like(s._tile_counters)
            n = W * H * m.rays_per_path(3)
            rec = (np.zeros((n, 8)), np.zeros(n, np.int8))
            m.render_frame(bvh, s.materials, s.lights, s.triangle_material, cam, W, H, seed=0,
                           frame=0, max_bounces=3, mode=s._mode_code, scene_scale=s.scene_scale,
                           image=img, tile_counters=tc, record=rec, **s._texture_arguments())
            outs.append((img, tc, rec))
        (i0, c0, r0), (i1, c1, r1) = outs
        print(name, cfg.branchingFactor, cfg.robust, np.array_equal(i0, i1), np.array_equal(c0, c1),
              np.array_equal(r0[0], r1[0]), np.array_equal(r0[1], r1[1]), c0.sum(0), flush=True)
