"""The recommended configuration measured three times (as a drift probe), then MODE, then
three times more: each build's milliseconds and page faults.  MODE: none, dot (one np.dot of
200,000 elements), indicators (the camera's Table 2 indicators), indicators_limited (the same
after threadpool_limits(1, "blas")), scipy (scipy.stats imported), sleep (one second).

    cd RUN_DIR && python first.py SCENE MODE    # RUN_DIR: a finished default run
"""
import sys, time, resource, os
from pathlib import Path
from bvhtune.scene import load_scene
from bvhtune.scene.cameras import read_cameras
from bvhtune.bvh.config import RECOMMENDED
from bvhtune.evaluate.measure import trace_settings
sc = sys.argv[1]; between = sys.argv[2]
settings = next(iter(trace_settings(sorted(Path(f"results/tune/{sc}").rglob("*.json"))[:1]).values()))
scene = load_scene(f"scenes/{sc}.yaml", detail=settings.detail)
cams = read_cameras(f"results/{sc}/cameras.csv")
s = settings.session(scene)
def m(k=0):
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    r = s.measure(RECOMMENDED, cams[k], frame=settings.frame, repeats=1)
    return round(r.build_s * 1e3, 1), resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0
probe = [m() for _ in range(3)]
if between == "scipy":
    from scipy.stats import qmc; qmc.LatinHypercube(d=11, rng=0).random(11)
elif between == "sleep":
    time.sleep(1.0)
elif between == "dot":
    import numpy as np; a = np.ones(200000); float(np.dot(a, a))
elif between == "indicators_limited":
    from threadpoolctl import threadpool_limits; threadpool_limits(1, user_api="blas")
    from bvhtune.tune.baseline import camera_indicators; camera_indicators(scene, cams[0])
elif between == "indicators":
    from bvhtune.tune.baseline import camera_indicators; camera_indicators(scene, cams[0])
after = [m(1) for _ in range(3)]
print(sc, between, "probe", probe, "after", after)
