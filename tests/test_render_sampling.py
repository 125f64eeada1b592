"""The renderer's counter-based random numbers and warping functions (bvhtune.render.sampling)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from scipy import stats

from bvhtune.render import sampling as S


def test_uniform_is_a_pure_function_of_its_four_inputs():
    pixels = np.arange(1000)
    a = S.uniform(3, pixels, 7, 5)
    b = S.uniform(3, pixels, 7, 5)
    assert np.array_equal(a, b)
    # changing any one input changes (almost) every number
    for other in (S.uniform(4, pixels, 7, 5), S.uniform(3, pixels, 8, 5),
                  S.uniform(3, pixels, 7, 6), S.uniform(3, pixels + 1, 7, 5)):
        assert np.mean(a == other) < 0.01


def test_uniform_is_uniform_and_uncorrelated():
    n = 200_000
    pixels = np.arange(n)
    u = S.uniform(0, pixels, 0, 0)
    assert u.min() >= 0.0 and u.max() < 1.0
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    # neighbouring dimensions, pixels, frames and seeds are independent streams
    se = 1.0 / math.sqrt(n)
    for other in (S.uniform(0, pixels, 0, 1), S.uniform(0, pixels, 1, 0),
                  S.uniform(1, pixels, 0, 0), S.uniform(0, pixels + 1, 0, 0)):
        assert abs(np.corrcoef(u, other)[0, 1]) < 5 * se
    # pairs (dimension 0, dimension 1) fill the unit square evenly (chi-square on 16x16 cells)
    v = S.uniform(0, pixels, 0, 1)
    counts, _, _ = np.histogram2d(u, v, bins=16, range=[[0, 1], [0, 1]])
    assert stats.chisquare(counts.ravel()).pvalue > 1e-3


def test_uniform_rejects_bad_input():
    with pytest.raises(ValueError, match="pixel"):
        S.uniform(0, -1, 0, 0)
    with pytest.raises(ValueError, match="seed"):
        S.uniform(0.5, 1, 0, 0)


def test_dimension_layout_gives_distinct_dimensions():
    dims = [S.dimension(b, k) for b in range(4) for k in range(S.DIMS_PER_BOUNCE)]
    assert len(set(dims)) == len(dims)
    assert min(dims) > max(S.DIM_PIXEL_X, S.DIM_PIXEL_Y)


@njit  # not cached: it inlines bvhtune.render.sampling, whose edits numba would not see
def _warp_many(u):
    n = u.shape[0]
    hemi = np.empty((n, 3))
    tri = np.empty((n, 3))
    for i in range(n):
        hemi[i, 0], hemi[i, 1], hemi[i, 2] = S.cosine_hemisphere(u[i, 0], u[i, 1])
        tri[i, 0], tri[i, 1], tri[i, 2] = S.uniform_triangle(u[i, 0], u[i, 1])
    return hemi, tri


def _random(n, dims, seed=1):
    pixels = np.arange(n)
    return np.stack([S.uniform(seed, pixels, 0, d) for d in range(dims)], axis=1)


def test_cosine_hemisphere_has_density_cos_over_pi():
    hemi, _ = _warp_many(_random(100_000, 2))
    assert np.allclose(np.linalg.norm(hemi, axis=1), 1.0)
    assert hemi[:, 2].min() >= 0.0
    # cos(theta) of a cosine-distributed direction has CDF cos^2 ... i.e. z^2 is uniform
    assert stats.kstest(hemi[:, 2] ** 2, "uniform").pvalue > 1e-3
    # azimuth uniform
    phi = np.arctan2(hemi[:, 1], hemi[:, 0])
    assert stats.kstest((phi + np.pi) / (2 * np.pi), "uniform").pvalue > 1e-3


def test_uniform_triangle_is_uniform_by_area():
    _, bary = _warp_many(_random(100_000, 2))
    assert np.allclose(bary.sum(axis=1), 1.0) and bary.min() >= 0.0
    # for a uniform point in a triangle, each barycentric weight b has density 2(1-b)
    for k in range(3):
        assert stats.kstest(bary[:, k], lambda b: 1.0 - (1.0 - b) ** 2).pvalue > 1e-3


@njit
def _alias_draws(threshold, alias, us):
    out = np.empty(us.shape[0], np.int64)
    for k in range(us.shape[0]):
        out[k] = S.sample_alias(threshold, alias, us[k])
    return out


@pytest.mark.parametrize("weights", [
    [1.0], [1.0, 3.0], [5.0, 1e-9, 1.0, 1.0, 2.0, 0.5, 7.0],
    [1e6] + [1.0] * 999,                        # one light outshines a thousand
    list(np.random.default_rng(4).exponential(size=7360)),   # fireplace_room's count
], ids=["one", "two", "seven", "skewed", "many"])
def test_alias_table_draws_each_index_with_its_probability(weights):
    """The light selection's alias table: the probability it implies for each index equals
    the distribution's (so the light pdf the integrator divides by is the one it samples
    with), and draws over a fine grid of u reproduce it."""
    p = np.asarray(weights, np.float64)
    p /= p.sum()
    threshold, alias = S.alias_table(p)
    n = len(p)
    assert threshold.shape == alias.shape == (n,)
    assert ((threshold >= 0) & (threshold <= 1)).all() and ((alias >= 0) & (alias < n)).all()
    implied = threshold / n
    np.add.at(implied, alias, (1.0 - threshold) / n)
    np.testing.assert_allclose(implied, p, rtol=1e-9, atol=1e-15)
    # a grid of 2000 points per slot: each slot that feeds an index is off by at most one
    # grid step, so index i is off by at most (its slots) / (2000 n)
    grid = (np.arange(2000 * n) + 0.5) / (2000 * n)
    counts = np.bincount(_alias_draws(threshold, alias, grid), minlength=n)
    feeding = 1 + np.bincount(alias[threshold < 1], minlength=n)
    assert (np.abs(counts / len(grid) - p) <= feeding / (2000 * n) + 1e-12).all()
    # u just below 1 still gives a valid index
    assert 0 <= _alias_draws(threshold, alias, np.array([np.nextafter(1.0, 0.0)]))[0] < n


def test_power_heuristic():
    assert S.power_heuristic(1.0, 1.0) == 0.5
    assert S.power_heuristic(3.0, 1.0) == pytest.approx(0.9)
    assert S.power_heuristic(2.0, 5.0) + S.power_heuristic(5.0, 2.0) == pytest.approx(1.0)
    assert S.power_heuristic(1.0, 0.0) == 1.0
    assert S.power_heuristic(0.0, 1.0) == 0.0


@njit  # not cached: it inlines bvhtune.render.sampling, whose edits numba would not see
def _ggx_table(dirs, ax, ay):
    n = dirs.shape[0]
    d = np.empty(n)
    for i in range(n):
        d[i] = S.ggx_D(dirs[i, 0], dirs[i, 1], dirs[i, 2], ax, ay)
    return d


@njit  # not cached: it inlines bvhtune.render.sampling, whose edits numba would not see
def _vndf_samples(wo, ax, ay, u):
    n = u.shape[0]
    h = np.empty((n, 3))
    for i in range(n):
        h[i, 0], h[i, 1], h[i, 2] = S.ggx_sample_visible_normal(
            wo[0], wo[1], wo[2], ax, ay, u[i, 0], u[i, 1])
    return h


def _uniform_sphere(n, seed=2):
    u = _random(n, 2, seed)
    z = 1.0 - 2.0 * u[:, 0]
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = 2.0 * np.pi * u[:, 1]
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


@pytest.mark.parametrize("ax,ay", [(0.3, 0.3), (0.1, 0.6), (0.8, 0.25)])
def test_ggx_distribution_is_normalised(ax, ay):
    """Projected-area normalisation of a microfacet distribution: int D(h) cos(theta_h) dh = 1."""
    dirs = _uniform_sphere(400_000)
    d = _ggx_table(dirs, ax, ay)
    estimate = np.mean(d * np.maximum(dirs[:, 2], 0.0)) * 4.0 * np.pi
    stderr = np.std(d * np.maximum(dirs[:, 2], 0.0)) * 4.0 * np.pi / math.sqrt(len(dirs))
    assert abs(estimate - 1.0) < 4 * stderr + 1e-3


@pytest.mark.parametrize("ax,ay", [(0.3, 0.3), (0.1, 0.6)])
def test_visible_normal_sampling_matches_its_density(ax, ay):
    """Histogram of sampled normals against D_wo(h) = G1(wo) max(0, wo.h) D(h) / wo_z."""
    wo = np.array([0.5, -0.3, 0.0])
    wo[2] = math.sqrt(1.0 - wo[0] ** 2 - wo[1] ** 2)
    h = _vndf_samples(wo, ax, ay, _random(200_000, 2, seed=5))
    assert np.allclose(np.linalg.norm(h, axis=1), 1.0) and h[:, 2].min() >= 0.0
    assert np.all(h @ wo >= -1e-12)
    g1 = 1.0 / (1.0 + (math.sqrt(1.0 + (ax**2 * wo[0]**2 + ay**2 * wo[1]**2) / wo[2]**2) - 1) / 2)
    # the density integrated over a few cones around fixed axes, by uniform-sphere Monte Carlo
    dirs = _uniform_sphere(400_000, seed=9)
    density = g1 * np.maximum(dirs @ wo, 0.0) * _ggx_table(dirs, ax, ay) / wo[2]
    for axis in ([0, 0, 1], [0.4, 0, 0.9], [0, -0.5, 0.85], [0.6, 0.3, 0.74]):
        axis = np.asarray(axis) / np.linalg.norm(axis)
        p_samples = np.mean(h @ axis > 0.95)
        p_density = np.mean(density * (dirs @ axis > 0.95)) * 4 * np.pi
        se = math.sqrt(p_samples * (1 - p_samples) / len(h)) + \
            np.std(density * (dirs @ axis > 0.95)) * 4 * np.pi / math.sqrt(len(dirs))
        assert abs(p_samples - p_density) < 4 * se
