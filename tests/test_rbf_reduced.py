"""The RBF model on a reduced action space (issue 18): an action mask holds the fixed
parameters at the recommended values in every prediction; with every coordinate free it
is the unmasked model under the same random_state."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone

from bvhtune.bvh.config import PARAMETER_NAMES, RECOMMENDED
from bvhtune.predict.rbf import RBFGreedyGQ
from bvhtune.tune.space import decode, encode

N_STATE = 17


def samples(seed=0, n=300):
    rng = np.random.default_rng(seed)
    states = rng.random((n, N_STATE))
    actions = rng.random((n, len(PARAMETER_NAMES)))
    # a runtime that depends on the state and on three of the parameters
    runtime = 1.0 + states[:, 0] + 2.0 * (actions[:, 0] - 0.3) ** 2 + actions[:, 3] \
        + 0.5 * actions[:, 7] * states[:, 1]
    candidates = rng.random((40, len(PARAMETER_NAMES)))
    return np.hstack([states, actions]), runtime, candidates, rng.random((25, N_STATE))


def test_every_prediction_holds_the_fixed_parameters_at_the_recommended_values():
    X, y, candidates, queries = samples()
    free = ["quality", "maxLeafSize"]
    mask = np.array([n in free for n in PARAMETER_NAMES])
    rec = encode(RECOMMENDED)
    model = RBFGreedyGQ(n_features=30, n_epochs=5, random_state=3, action_mask=mask,
                        fixed_action=rec).fit(X, y, candidates)
    predicted = model.predict(queries)
    assert predicted.shape == (len(queries), len(PARAMETER_NAMES))
    assert np.array_equal(predicted[:, ~mask], np.tile(rec[~mask], (len(queries), 1)))
    for u in predicted:
        config = decode(u)
        for name in PARAMETER_NAMES:
            if name not in free:
                assert getattr(config, name) == getattr(RECOMMENDED, name), name
    # the candidates were projected (and deduplicated) and the free coordinates do vary
    assert np.all(model.candidates_[:, ~mask] == rec[~mask])
    assert len({tuple(p) for p in predicted[:, mask]}) > 1
    # the features see the state and the two free coordinates only
    assert model.features_.n_features_in_ == N_STATE + 2
    assert model.n_features_in_ == N_STATE + len(PARAMETER_NAMES)
    # scikit-learn conventions: parameters stored unchanged, learned state trailing _
    assert model.get_params()["action_mask"] is mask
    copy = clone(model)
    assert np.array_equal(copy.get_params()["fixed_action"], rec)
    assert not hasattr(copy, "action_mask_") and not hasattr(copy, "theta_")


def test_a_full_mask_is_todays_model_under_the_same_random_state():
    X, y, candidates, queries = samples(1)
    plain = RBFGreedyGQ(n_features=30, n_epochs=5, random_state=7).fit(X, y, candidates)
    full = RBFGreedyGQ(n_features=30, n_epochs=5, random_state=7,
                       action_mask=np.ones(len(PARAMETER_NAMES), bool)).fit(X, y, candidates)
    assert np.array_equal(plain.theta_, full.theta_)
    assert np.array_equal(plain.predict(queries), full.predict(queries))
    assert np.array_equal(plain.q_values(queries), full.q_values(queries))
    # partial_fit too
    a = RBFGreedyGQ(n_features=30, random_state=7).partial_fit(X, y, candidates)
    b = RBFGreedyGQ(n_features=30, random_state=7,
                    action_mask=np.ones(11, bool)).partial_fit(X, y, candidates)
    assert np.array_equal(a.theta_, b.theta_)


def test_a_masked_model_differs_from_the_plain_one_and_partial_fit_keeps_the_mask():
    X, y, candidates, queries = samples(2)
    mask = np.zeros(len(PARAMETER_NAMES), bool)
    mask[[0, 3, 7]] = True
    fixed = encode(RECOMMENDED)
    model = RBFGreedyGQ(n_features=30, random_state=0, action_mask=mask, fixed_action=fixed)
    model.partial_fit(X[:150], y[:150], candidates).partial_fit(X[150:], y[150:])
    plain = RBFGreedyGQ(n_features=30, random_state=0).partial_fit(X[:150], y[:150], candidates)
    assert not np.array_equal(model.features_.centres_.shape, plain.features_.centres_.shape)
    assert np.all(model.predict(queries)[:, ~mask] == fixed[~mask])


@pytest.mark.parametrize("mask, fixed, message", [
    (np.zeros(11, bool), None, "no action coordinate free"),
    (np.array([True] * 5 + [False] * 6), None, "fixed_action is needed"),
    (np.array([True] * 5 + [False] * 6), np.zeros(4), "fixed_action must be 11"),
    (np.ones(40, bool), None, "action_mask must be"),
    (np.ones(11), None, "action_mask must be"),
])
def test_bad_masks_are_named(mask, fixed, message):
    X, y, candidates, _ = samples()
    with pytest.raises(ValueError, match=message):
        RBFGreedyGQ(n_features=10, action_mask=mask, fixed_action=fixed).fit(X, y, candidates)
