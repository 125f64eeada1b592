"""bvhtune.bvh.blas_threads: a measuring process leaves no BLAS worker threads to spin.

Structural, not timed: threadpoolctl's report of the process's BLAS libraries. A fresh
process on more than one core starts with more than one thread each (the control, so the
test can fail); after a RenderSession is made, every one has a single thread.
"""

import json
import os
import subprocess
import sys
import textwrap

import pytest

_REPORT = textwrap.dedent("""
    import json, sys
    import numpy, scipy.linalg  # the two OpenBLAS builds numpy and scipy ship
    from threadpoolctl import threadpool_info
    before = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    if sys.argv[1] == "session":
        from bvhtune.render.session import RenderSession
        from bvhtune.scene import load_scene
        RenderSession(load_scene(sys.argv[2]), width=8, height=8, max_bounces=1)
    after = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    env = __import__("os").environ.get("OPENBLAS_NUM_THREADS")
    print(json.dumps({"before": before, "after": after, "env": env}))
""")


def _report(*args):
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", _REPORT, *args], check=True,
                         capture_output=True, text=True, env=env)
    return json.loads(out.stdout.splitlines()[-1])


def test_a_render_session_leaves_every_blas_library_one_thread(repo_root):
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: BLAS starts no workers anyway")
    control = _report("control")
    if not control["before"]:
        pytest.skip("no BLAS library that threadpoolctl can see")
    assert max(control["before"]) > 1 and control["after"] == control["before"]
    report = _report("session", str(repo_root / "scenes" / "cornell_box.yaml"))
    assert report["after"] == [1] * len(report["before"])
    assert report["env"] == "1"  # libraries loaded later start with one thread too
