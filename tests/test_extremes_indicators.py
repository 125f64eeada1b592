"""Numerical stability at the extremes: the Table 2 indicators at and beyond their ranges.

Already covered elsewhere (not repeated here):

* tests/test_scene_indicators.py::test_normalisation_clips_and_flags_values_outside_the_ranges
  — a few indicators beyond their maxima / below their minima, two exactly at the maximum;
* ...::test_normalisation_rejects_missing_and_non_finite_values — NaN and missing names;
* ...::test_var_tri_size_uses_areas_normalised_by_the_squared_diagonal — 1000 x the scale.

Added here: *every* indicator exactly at both ends of its §4.2 / Table 2 range (normalised
to 0 and 1, not flagged), just beyond and far beyond both ends (clipped and flagged, no
floating-point warning, in the mapping and the DataFrame path alike), real scenes at 1e-4
and 1e5 times their size (finite indicators; the extent beyond its range is flagged; the
surface indicators do not change, §3.2), and the predictors queried with such clipped states.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from bvhtune.predict.nearest import NearestNeighbourPredictor
from bvhtune.predict.rbf import RBFGreedyGQ
from bvhtune.scene import Camera, load_scene
from bvhtune.scene.indicators import (
    CLIPPED_NAMES,
    INDICATOR_NAMES,
    INDICATOR_RANGES,
    NORM_NAMES,
    compute_indicators,
    normalise_indicators,
)
from bvhtune.scene.model import Scene

#: INDICATOR_RANGES holds the camera coordinates' §4.2 reading; these tests use that one
SECTION = "section4.2"
#: an ordinary in-range value for every indicator (the middle of its range)
MIDDLE = {name: 0.5 * (low + high) for name, (low, high) in INDICATOR_RANGES.items()}


def _normalise_strictly(raw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow / invalid-value warnings either
        return normalise_indicators(raw, SECTION)


@pytest.mark.parametrize("name", INDICATOR_NAMES)
def test_every_indicator_exactly_at_both_ends_is_in_range_and_not_flagged(name):
    low, high = INDICATOR_RANGES[name]
    for value, expected in ((low, 0.0), (high, 1.0)):
        norm = _normalise_strictly({**MIDDLE, name: value})
        assert norm[f"norm_{name}"] == expected
        assert not norm[f"clipped_{name}"]
        # the other indicators are untouched: in the middle, unflagged
        others = [n for n in INDICATOR_NAMES if n != name]
        assert all(norm[f"norm_{n}"] == pytest.approx(0.5) for n in others)
        assert not any(norm[f"clipped_{n}"] for n in others)


@pytest.mark.parametrize("name", INDICATOR_NAMES)
def test_every_indicator_beyond_both_ends_is_clipped_and_flagged(name):
    low, high = INDICATOR_RANGES[name]
    span = high - low
    for value, expected in ((low - 1e-9 * span, 0.0), (low - 1e300, 0.0),
                            (high + 1e-9 * span, 1.0), (high + 1e300, 1.0)):
        norm = _normalise_strictly({**MIDDLE, name: value})
        assert norm[f"norm_{name}"] == expected, value
        assert norm[f"clipped_{name}"], value
        assert sum(norm[c] for c in CLIPPED_NAMES) == 1  # only this one is flagged


@pytest.mark.parametrize("name", INDICATOR_NAMES)
def test_the_largest_floats_are_clipped_and_flagged(name):
    """±1.7e308 divided by a range as small as VarTriSize's 1e-2 overflows to ±inf before
    the clipping; the result is still clipped and flagged, and no warning is raised."""
    for value, expected in ((-1.7e308, 0.0), (1.7e308, 1.0)):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            norm = normalise_indicators({**MIDDLE, name: value}, SECTION)
        assert norm[f"norm_{name}"] == expected and norm[f"clipped_{name}"]
        assert sum(norm[c] for c in CLIPPED_NAMES) == 1


def test_the_table_path_agrees_at_every_extreme():
    rows = []
    for name in INDICATOR_NAMES:
        low, high = INDICATOR_RANGES[name]
        for value in (low, high, low - 1.0, high * 10 + 1.0, -1e300, 1e300):
            rows.append({**MIDDLE, name: value})
    table = pd.DataFrame(rows, columns=list(INDICATOR_NAMES))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        normalised = normalise_indicators(table, SECTION)
    assert ((normalised[list(NORM_NAMES)] >= 0) & (normalised[list(NORM_NAMES)] <= 1)).all().all()
    for i, row in enumerate(rows):
        single = normalise_indicators(row, SECTION)
        for column in (*NORM_NAMES, *CLIPPED_NAMES):
            assert normalised.loc[i, column] == single[column], (i, column)


def _scaled(scene: Scene, scale: float) -> Scene:
    return Scene(f"{scene.name}_x{scale:g}", scene.vertices.astype(np.float64) * scale,
                 scene.triangles, scene.triangle_mesh, scene.triangle_material,
                 scene.mesh_names, scene.materials, scene.environment)


@pytest.mark.parametrize("scale", [1e-4, 1e5])
def test_scenes_at_extreme_scales_have_finite_indicators(mesh_dir, scale):
    scene = load_scene(mesh_dir / "CornellBox-Sphere.obj")
    camera = scene.camera_points[0]
    unit = compute_indicators(scene, camera)
    big = _scaled(scene, scale)
    raw = compute_indicators(big, Camera(camera.position * scale, camera.target * scale,
                                         camera.vertical_fov))
    assert all(np.isfinite(v) for v in raw.values())
    # surface values are divided by the squared diagonal (§3.2): independent of the scale
    for name in ("total_area", "light_area", "area_per_mesh", "var_tri_size_mean",
                 "var_tri_size_var", "diffuse_ratio"):
        assert raw[name] == pytest.approx(unit[name], rel=1e-4, abs=1e-12), name
    assert raw["extent"] == pytest.approx(unit["extent"] * scale, rel=1e-6)
    norm = _normalise_strictly(raw)
    assert all(0.0 <= norm[n] <= 1.0 for n in NORM_NAMES)
    # the box's 3.3 diagonal becomes 3.3e5 > the 1e5 maximum: clipped and flagged
    assert norm["clipped_extent"] == (scale == 1e5)
    if scale == 1e5:
        assert norm["norm_extent"] == 1.0


def test_predictors_answer_clipped_states():
    """States at the corners of the normalised space (everything clipped to 0 or 1) are
    ordinary inputs for both predictors."""
    rng = np.random.default_rng(0)
    states = rng.random((30, len(INDICATOR_NAMES)))
    actions = rng.random((30, 11))
    corners = np.array([np.zeros(len(INDICATOR_NAMES)), np.ones(len(INDICATOR_NAMES))])
    nearest = NearestNeighbourPredictor().fit(states, actions)
    assert nearest.predict(corners).shape == (2, 11)
    X = np.hstack([states, actions])
    rbf = RBFGreedyGQ(n_features=20, n_epochs=3, random_state=0).fit(
        X, 1.0 + rng.random(30), candidates=actions[:5])
    chosen = rbf.predict(corners)
    assert all(any(np.array_equal(c, a) for a in actions[:5]) for c in chosen)
