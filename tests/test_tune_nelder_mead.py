"""Nelder–Mead ask/tell (bvhtune.tune.nelder_mead) against scipy.optimize, and its robustness."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import OptimizeWarning, minimize

from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.tune.nelder_mead import NelderMead, NelderMeadTuner, initial_simplex
from bvhtune.tune.space import DIMENSION, decode, encode


# -- smooth test functions on the unit cube ------------------------------------------------
def shifted_quadratic(x):
    """Minimum partly outside the cube, so clipping to the bounds is exercised."""
    centre = np.linspace(-0.2, 1.3, x.size)
    scale = np.arange(1, x.size + 1)
    return float(np.sum(scale * (x - centre) ** 2))


def rosenbrock(x):
    y = 2.0 * x - 0.5  # move the valley into the cube
    return float(np.sum(100.0 * (y[1:] - y[:-1] ** 2) ** 2 + (1.0 - y[:-1]) ** 2))


def rounded_quadratic(x):
    """Plateaus: many exact ties, so the ordering/tie rules must match scipy's."""
    return float(np.round(4 * np.sum((x - 0.37) ** 2), 1))


def scipy_evaluations(func, simplex, maxfev, **options):
    """Every point scipy evaluates, in order, and its result."""
    calls = []

    def logged(x):
        calls.append(np.array(x, copy=True))
        return func(x)

    n = simplex.shape[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OptimizeWarning)
        result = minimize(
            logged, simplex[0], method="Nelder-Mead", bounds=[(0.0, 1.0)] * n,
            options=dict(initial_simplex=simplex, adaptive=False, maxfev=maxfev, **options),
        )
    return calls, result


def ask_tell_evaluations(func, simplex, maxfev, **options):
    search = NelderMead(simplex, lower=0.0, upper=1.0, **options)
    points = []
    while len(points) < maxfev and not search.converged:
        x = search.ask()
        points.append(x)
        search.tell(func(x))
    return points, search


@pytest.mark.parametrize("func", [shifted_quadratic, rosenbrock, rounded_quadratic])
@pytest.mark.parametrize("dim,seed", [(3, 1), (DIMENSION, 7)])
def test_same_iterates_as_scipy(func, dim, seed):
    rng = np.random.default_rng(seed)
    simplex = rng.random((dim + 1, dim))
    maxfev = 600
    expected, result = scipy_evaluations(func, simplex, maxfev)
    got, search = ask_tell_evaluations(func, simplex, maxfev)

    assert len(got) == len(expected)
    for i, (a, b) in enumerate(zip(got, expected)):
        assert np.array_equal(a, b), f"evaluation {i} differs: {a} vs {b}"
    # where scipy stopped on its own, the ask/tell search reports convergence there too
    assert search.converged == (result.nfev < maxfev)
    # best-so-far covers every evaluation; scipy's result only the final simplex (which
    # misses a better point whose step maxfev interrupted)
    assert search.best_value <= result.fun
    assert search.best_value == min(func(x) for x in got)
    if search.converged:
        assert search.best_value == result.fun
        assert np.array_equal(search.ask(), result.x)


def test_same_iterates_as_scipy_from_the_tuner_simplex():
    """The tuner's own initial simplex (recommended config + Latin hypercube)."""
    simplex = initial_simplex(RECOMMENDED, seed=3)
    expected, _ = scipy_evaluations(shifted_quadratic, simplex, 300)
    got, _ = ask_tell_evaluations(shifted_quadratic, simplex, 300)
    assert len(got) == 300
    assert all(np.array_equal(a, b) for a, b in zip(got, expected))


def test_a_seed_sequence_gives_the_same_simplex_every_time():
    """scipy's Latin hypercube spawns from its generator's seed sequence: the caller's own
    object must not change, or a second search from it would start elsewhere."""
    from scipy.stats import qmc

    seed = np.random.SeedSequence(0, spawn_key=(5,))
    first = initial_simplex(RECOMMENDED, seed)
    assert seed.n_children_spawned == 0
    assert np.array_equal(initial_simplex(RECOMMENDED, seed), first)
    # the same draw as scipy's from a fresh sequence (what the baselines' traces hold)
    fresh = np.random.default_rng(np.random.SeedSequence(0, spawn_key=(5,)))
    assert np.array_equal(first[1:], qmc.LatinHypercube(d=11, rng=fresh).random(11))


def test_same_iterates_as_scipy_with_tolerances():
    simplex = np.random.default_rng(11).random((5, 4))
    expected, result = scipy_evaluations(shifted_quadratic, simplex, 2000, xatol=1e-2, fatol=1e-2)
    got, search = ask_tell_evaluations(shifted_quadratic, simplex, 2000, xatol=1e-2, fatol=1e-2)
    assert result.nfev < 2000 and search.converged
    assert len(got) == len(expected)
    assert all(np.array_equal(a, b) for a, b in zip(got, expected))


def test_trial_points_stay_in_the_unit_cube():
    simplex = np.random.default_rng(5).random((DIMENSION + 1, DIMENSION))
    points, _ = ask_tell_evaluations(shifted_quadratic, simplex, 400)
    stacked = np.array(points)
    assert stacked.min() >= 0.0 and stacked.max() <= 1.0
    # the optimum is outside the cube on some axes: the search does reach the faces
    assert stacked.min() == 0.0 and stacked.max() == 1.0


# -- robustness -----------------------------------------------------------------------------
def test_infeasible_points_are_penalised_and_search_goes_on():
    """Infeasible region (x0 > 0.6): penalised, recorded, never the best."""
    simplex = np.random.default_rng(2).random((5, 4))
    simplex[0] = [0.1, 0.5, 0.5, 0.5]  # a feasible start

    def value(x):
        return None if x[0] > 0.6 else shifted_quadratic(x)

    search = NelderMead(simplex)
    for _ in range(200):
        x = search.ask()
        v = value(x)
        search.tell(v, feasible=v is not None)
    infeasible = [e for e in search.history if not e.feasible]
    assert search.n_infeasible == len(infeasible) > 0
    assert all(math.isnan(e.value) and e.point[0] > 0.6 for e in infeasible)
    assert search.best_point[0] <= 0.6
    feasible_values = [e.value for e in search.history if e.feasible]
    assert search.best_value == min(feasible_values)
    # the start is feasible, so the best is never worse than it
    assert search.best_value <= search.history[0].value


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_infeasible(bad):
    simplex = np.random.default_rng(4).random((4, 3))
    search = NelderMead(simplex)
    for i in range(60):
        x = search.ask()
        search.tell(bad if i % 3 == 1 else shifted_quadratic(x))
    assert search.n_infeasible == sum(1 for e in search.history if not e.feasible) >= 20
    assert math.isfinite(search.best_value)
    assert np.all(np.isfinite(search.simplex))


def test_all_infeasible_does_not_fail():
    simplex = np.random.default_rng(6).random((DIMENSION + 1, DIMENSION))
    search = NelderMead(simplex)
    for _ in range(100):
        x = search.ask()
        assert np.all(np.isfinite(x)) and x.min() >= 0 and x.max() <= 1
        search.tell(None, feasible=False)
    assert search.n_infeasible == 100
    assert search.best_point is None and search.best_value == math.inf


def test_all_equal_values_converge_to_the_first_vertex():
    simplex = np.random.default_rng(8).random((4, 3))
    search = NelderMead(simplex)
    for _ in range(300):
        search.ask()
        search.tell(5.0)
    # equal values: the simplex shrinks until scipy's test says converged
    assert search.converged
    assert search.best_value == 5.0
    assert np.array_equal(search.best_point, simplex[0])  # first occurrence wins ties
    assert np.array_equal(search.ask(), simplex[0])


def test_degenerate_simplex_does_not_fail():
    """All vertices on one line (and two identical): no error, points stay finite."""
    t = np.array([0.0, 0.0, 0.3, 0.6, 0.9])[:, None]
    simplex = 0.2 + t * np.array([[0.5, 0.5, 0.5, 0.5]])
    search = NelderMead(simplex)
    for _ in range(150):
        x = search.ask()
        assert np.all(np.isfinite(x))
        search.tell(shifted_quadratic(x))
    assert math.isfinite(search.best_value)
    # the search cannot leave the line it starts on (a real limitation, checked)
    direction = search.best_point - simplex[0]
    assert np.allclose(direction, direction[0])


def test_ask_repeats_until_told():
    search = NelderMead(np.random.default_rng(1).random((3, 2)))
    a, b = search.ask(), search.ask()
    assert np.array_equal(a, b)
    a[0] = 99.0  # a copy: the caller cannot corrupt the simplex
    assert search.ask()[0] != 99.0


@pytest.mark.parametrize(
    "simplex,message",
    [(np.zeros((3, 3)), "shape"), (np.array([[0.1, np.nan], [0, 1], [1, 0]]), "NaN")],
)
def test_bad_simplex_is_a_clear_error(simplex, message):
    with pytest.raises(ValueError, match=message):
        NelderMead(simplex)


# -- the configuration-level tuner -----------------------------------------------------------
def test_initial_simplex_is_recommended_plus_latin_hypercube():
    simplex = initial_simplex(RECOMMENDED, seed=0)
    assert simplex.shape == (DIMENSION + 1, DIMENSION)
    assert np.array_equal(simplex[0], encode(RECOMMENDED))
    lhs = simplex[1:]
    # Latin hypercube: on every axis exactly one point per stratum of width 1/11
    strata = np.floor(lhs * DIMENSION).astype(int)
    for axis in range(DIMENSION):
        assert sorted(strata[:, axis]) == list(range(DIMENSION))
    assert np.array_equal(simplex, initial_simplex(RECOMMENDED, seed=0))
    assert not np.array_equal(simplex, initial_simplex(RECOMMENDED, seed=1))


def test_tuner_asks_recommended_first_and_tracks_best():
    tuner = NelderMeadTuner(seed=2)
    assert tuner.ask() == RECOMMENDED
    target = encode(BuildConfig(quality=3, branchingFactor=8, maxLeafSize=4, travcost=3.0))

    seen = []
    for _ in range(80):
        config = tuner.ask()
        assert isinstance(config, BuildConfig)
        value = float(np.sum((encode(config) - target) ** 2))
        seen.append(value)
        tuner.tell(value)
    assert tuner.best_value == min(seen) <= seen[0]
    assert float(np.sum((encode(tuner.best_config) - target) ** 2)) == tuner.best_value
    assert tuner.best_config == decode(tuner.search.best_point)
