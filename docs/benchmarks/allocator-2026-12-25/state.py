"""Does a measurement depend on what the process built before it?

Run in one process, as a timing job measures (a RenderSession from the traces' settings):
the recommended configuration ``N`` times on the scene's first camera, one larger build
(BVH8 with spatial splits) twice, then the recommended configuration ``N`` times again.
Prints one JSON line: each measurement's build and render seconds and its minor page faults
(``ru_minflt``). The first measurement of each series is kept in the raw data and left out of
the medians that ``state_ab.sh`` compares.

    python state.py SCENE.yaml CAMERAS.csv TRACES_DIR N
"""

import dataclasses
import json
import resource
import sys
from pathlib import Path

from bvhtune.bvh.config import RECOMMENDED
from bvhtune.evaluate.measure import trace_settings
from bvhtune.scene import load_scene
from bvhtune.scene.cameras import read_cameras

scene_yaml, cameras_csv, traces, n = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
settings = next(iter(trace_settings(sorted(Path(traces).rglob("*.json"))[:1]).values()))
scene = load_scene(scene_yaml, detail=settings.detail)
camera = read_cameras(cameras_csv)[0]
session = settings.session(scene)


def series(config, count):
    out = []
    for _ in range(count):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        m = session.measure(config, camera, frame=settings.frame, repeats=1)
        out.append({"build_s": m.build_s, "render_s": m.render_s,
                    "faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before})
    return out


large = dataclasses.replace(RECOMMENDED, quality=3, branchingFactor=8)
print(json.dumps({"before": series(RECOMMENDED, n), "large": series(large, 2),
                  "after": series(RECOMMENDED, n)}))
