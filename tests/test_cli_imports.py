"""What a command's process imports: the workflow starts ``bvhtune`` about 120 times, and
scikit-learn, scipy.stats and scipy.interpolate cost 0.5-1.5 s of import each
(docs/ARCHITECTURE.md, "Why the packages import lazily").  A job that only reads tables
must not pay for the estimators.

Each case runs in a fresh interpreter, so the modules this test process has loaded do not
count.  The checks are structural (which modules are in ``sys.modules``), never timings.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

HEAVY = ("sklearn", "scipy.stats", "scipy.interpolate", "numba", "embreex", "SALib")


def _loaded(code: str) -> set[str]:
    """The HEAVY modules loaded after running ``code`` in a fresh interpreter."""
    probe = textwrap.dedent(code) + textwrap.dedent(f"""
        import json, sys
        print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))
    """)
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True,
                         text=True).stdout
    return set(json.loads(out.splitlines()[-1]))


def _parser(*argv: str) -> str:
    return f"from bvhtune.cli.main import build_parser\nbuild_parser({list(argv)!r})\n"


@pytest.mark.parametrize("code, allowed", [
    # the figures and the metrics: pandas and matplotlib only
    ("import bvhtune.plots.roofline, bvhtune.plots.break_even, bvhtune.plots.converged, "
     "bvhtune.plots.example, bvhtune.plots.traces, bvhtune.plots.sensitivity, "
     "bvhtune.plots.tradeoffs", set()),
    ("import bvhtune.evaluate.metrics, bvhtune.evaluate.tradeoff.frontier, "
     "bvhtune.evaluate.tradeoff.repeats", set()),
    (_parser("metrics", "--help"), set()),
    (_parser("plot", "roofline"), set()),
    (_parser("sensitivity", "plot"), set()),
    (_parser("tradeoff", "frontier"), set()),
    # the parsers of the commands that train models look the estimators' defaults up
    # when the command runs
    (_parser("evaluate"), set()),
    (_parser("tradeoff", "hybrid-run"), set()),
    # a scene loads without the camera path's spline; the trace readers without the search
    ("from bvhtune.scene import load_scene, read_cameras", set()),
    ("from bvhtune.tune.baseline import trace_tables", {"numba", "embreex"}),
])
def test_a_light_command_does_not_import_the_heavy_libraries(code, allowed):
    assert _loaded(code) <= allowed


def test_the_heavy_libraries_are_imported_where_they_are_used():
    """The other side: the lazy imports are still reached (the check above could pass by
    a module failing to import anything at all)."""
    assert {"scipy.interpolate"} <= _loaded(
        "from bvhtune.scene.cameras import Camera, camera_path\n"
        "camera_path([Camera((0, 0, 0), (0, 0, -1), 60), Camera((1, 0, 0), (1, 0, -1), 60)], 4)\n")
    assert {"scipy.stats"} <= _loaded("from bvhtune.tune.nelder_mead import initial_simplex\n"
                                      "initial_simplex()\n")
    assert {"sklearn"} <= _loaded("from bvhtune.predict import NearestNeighbourPredictor\n")


def test_the_lazy_packages_keep_their_public_names():
    import bvhtune.evaluate.tradeoff as tradeoff
    import bvhtune.predict as predict
    import bvhtune.scene as scene

    for package in (predict, scene, tradeoff):
        for name in package.__all__:
            assert getattr(package, name) is not None, (package.__name__, name)
        assert set(package.__all__) <= set(dir(package))
        with pytest.raises(AttributeError, match="no_such_name"):
            getattr(package, "no_such_name")
