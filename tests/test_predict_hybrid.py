"""The ε-greedy hybrid tuner of §4: explore with a Nelder–Mead search, else exploit once."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.predict.hybrid import HybridTuner
from bvhtune.predict.rbf import RBFGreedyGQ
from bvhtune.tune.space import encode


def _cost(state: np.ndarray):
    """A smooth cost over the unit cube whose optimum moves with the state: an analytic
    stand-in for a frame's cost, so the mode logic is tested without rendering."""
    target = np.full(11, 0.2 + 0.6 * float(state[0]))

    def measure(config: BuildConfig) -> float:
        return 1.0 + float(np.sum((encode(config) - target) ** 2))

    return measure


def _states(n, seed=0):
    return np.random.default_rng(seed).random((n, 3))


def test_always_exploring_runs_a_search_per_state_and_fills_both_models():
    tuner = HybridTuner(epsilon=1.0, search_iterations=15, random_state=0,
                        rbf=RBFGreedyGQ(n_features=20, random_state=0))
    states = _states(4)
    for s in states:
        measure = _cost(s)
        record = tuner.step(s, measure)
        assert record.mode == "explore"
        assert len(record.configs) == 15
        # the kept configuration is the best the search measured
        assert record.chosen_value == min(record.values)
        assert measure(record.chosen) == record.chosen_value
    assert tuner.n_explorations == 4
    assert tuner.nearest.states_.shape == (4, 3)
    np.testing.assert_array_equal(tuner.nearest.table_[2], encode(tuner.steps_[2].chosen))
    assert tuner.rbf.n_samples_seen_ == 4 * 15
    assert 1 <= tuner.rbf.candidates_.shape[0] <= 4
    assert len(tuner.samples_) == 60


def test_exploiting_is_one_shot_with_the_nearest_states_configuration():
    explorer = HybridTuner(epsilon=1.0, search_iterations=12, random_state=1)
    known = _states(3, seed=1)
    for s in known:
        explorer.step(s, _cost(s))
    exploiter = HybridTuner(epsilon=0.0, exploit_with="nearest", nearest=explorer.nearest,
                            random_state=2)
    query = known[1] + 1e-3
    calls = []

    def measure(config):
        calls.append(config)
        return _cost(query)(config)

    record = exploiter.step(query, measure)
    assert record.mode == "exploit"
    assert calls == [explorer.steps_[1].chosen]  # measured once, the nearest state's best
    assert record.chosen == explorer.steps_[1].chosen
    assert record.configs == [record.chosen]


def test_an_untrained_tuner_exploits_with_the_recommended_configuration():
    for model in ("nearest", "rbf"):
        tuner = HybridTuner(epsilon=0.0, exploit_with=model, random_state=0)
        record = tuner.step(_states(1)[0], _cost(_states(1)[0]))
        assert record.mode == "exploit"
        assert record.chosen == RECOMMENDED
    # the exploited sample is feedback for the RBF model (§4: "in either mode")
    assert tuner.rbf.n_samples_seen_ == 1


def test_rbf_exploitation_picks_among_the_searches_best_configurations():
    tuner = HybridTuner(epsilon=1.0, search_iterations=12, random_state=3,
                        rbf=RBFGreedyGQ(n_features=20, random_state=0))
    for s in _states(3, seed=3):
        tuner.step(s, _cost(s))
    tuner.epsilon = 0.0
    tuner.exploit_with = "rbf"
    bests = {step.chosen for step in tuner.steps_}
    record = tuner.step(_states(1, seed=9)[0], _cost(_states(1, seed=9)[0]))
    assert record.mode == "exploit"
    assert record.chosen in bests


def test_mode_choice_is_seeded_and_has_probability_epsilon():
    def modes(seed):
        tuner = HybridTuner(epsilon=0.3, search_iterations=1, random_state=seed,
                            rbf=RBFGreedyGQ(n_features=5, random_state=0))
        return [tuner.step(s, _cost(s)).mode for s in _states(400)]

    first = modes(7)
    assert first == modes(7)
    assert first != modes(8)
    explored = first.count("explore")
    # binomial(400, 0.3): mean 120, standard deviation 9.2; 5 sigma either side
    assert 120 - 46 <= explored <= 120 + 46


def test_a_given_search_seed_runs_that_search_and_leaves_the_mode_draws_alone():
    from bvhtune.tune.nelder_mead import NelderMeadTuner

    def run(seeds):
        tuner = HybridTuner(epsilon=0.5, search_iterations=6, random_state=4,
                            rbf=RBFGreedyGQ(n_features=5, random_state=0))
        return [tuner.step(s, _cost(s), search_seed=g) for s, g in zip(_states(12), seeds)]

    drawn = run([None] * 12)
    given = np.random.SeedSequence(9, spawn_key=(2,))
    mine = run([given] * 12)
    assert [r.mode for r in mine] == [r.mode for r in drawn]  # the same ε-greedy draws
    explored = [r for r in mine if r.mode == "explore"]
    assert len(explored) >= 2
    # six asks are the start and five simplex vertices, whatever the values told: each
    # exploration asks for those of the given seed (used again and again, unchanged)
    search = NelderMeadTuner(seed=np.random.SeedSequence(9, spawn_key=(2,)))
    expected = []
    for _ in range(6):
        expected.append(search.ask())
        search.tell(1.0)
    for record in explored:
        assert record.search_seed is given and record.configs == expected
    assert all(isinstance(r.search_seed, int) for r in drawn if r.mode == "explore")
    assert [r.configs for r in drawn if r.mode == "explore"][0] != expected


def test_infeasible_configurations_do_not_stop_the_tuner():
    def measure(config):
        if config.maxDepth < 32:
            raise EmbreeBuildError("depth limit reached")
        return _cost(np.zeros(3))(config)

    tuner = HybridTuner(epsilon=1.0, search_iterations=20, random_state=0)
    record = tuner.step(np.zeros(3), measure)
    assert any(math.isnan(v) for v in record.values)  # some LHS points have maxDepth < 32
    assert record.chosen.maxDepth >= 32
    feasible = [v for v in record.values if not math.isnan(v)]
    assert tuner.rbf.n_samples_seen_ == len(feasible)


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="epsilon"):
        HybridTuner(epsilon=1.5)
    with pytest.raises(ValueError, match="exploit_with"):
        HybridTuner(exploit_with="table")
    with pytest.raises(ValueError, match="search_iterations"):
        HybridTuner(search_iterations=0)
    with pytest.raises(ValueError, match="state"):
        HybridTuner().step([np.nan, 0.0, 0.0], _cost(np.zeros(3)))
