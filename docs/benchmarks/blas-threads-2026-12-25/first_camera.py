"""Per scene of a finished default run: the recommended configuration's build time on the
first camera (the first measurement of the scene's first timing job, right after it computed
the indicators) over the median of the other cameras' (same configuration, same scene; the
camera does not change a build).

    python first_camera.py RUN_DIR
"""
import glob
import json
import statistics
import sys

run = sys.argv[1]
ratios = []
for scene_dir in sorted(glob.glob(f"{run}/results/tune/*")):
    scene = scene_dir.rsplit("/", 1)[-1]
    builds = {}
    for path in glob.glob(f"{scene_dir}/**/render_time/camera_*.json", recursive=True):
        trace = json.load(open(path))
        builds[trace["camera"]] = trace["rows"][0]["build_s"]
    others = statistics.median(v for k, v in builds.items() if k != 0)
    ratios.append(builds[0] / others)
    print(f"{scene:16s} camera 0 {1e3 * builds[0]:5.1f} ms, others' median {1e3 * others:5.1f} ms,"
          f" ratio {builds[0] / others:.2f}")
print(f"median ratio {statistics.median(ratios):.2f}")
