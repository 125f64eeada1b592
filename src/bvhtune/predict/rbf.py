"""The RBF model trained with Greedy-GQ (γ = 0), and a ridge-regression oracle (§4.2).

The value function is linear in radial-basis features (§4.2)::

    Q(s, a) = θ · φ(x),   x = (s, a),   φ_i(x) = exp(-ω_i ||x - c_i||)

where ``s`` is the state (the 17 normalised Table 2 indicators), ``a`` the action (a
configuration in the unit-cube encoding of :mod:`bvhtune.tune.space`), the centres ``c_i``
are a Latin hypercube in the normalised 28-dimensional space and the widths ``ω_i`` are
fixed (1 in the paper).  The paper calls the features "Gaussian" but writes the exponent
with the plain (not squared) distance; we implement the formula as written.  Defaults are
the paper's: 100 features (3.5 × 28 dimensions), width 1.

Greedy-GQ [MSBS10] with discount γ = 0 reduces to the "myopic" update (§4.2)::

    θ ← θ + α (R - θ · φ(s, a)) φ(s, a),     R = 1 / runtime

and the second learning rate β of Greedy-GQ only drives the auxiliary weights of the γ > 0
correction term, so it has no effect here and is not a parameter.

**Stability.**  The literal update diverges as soon as α ||φ||² ≥ 2 (the error after the
step is (1 - α ||φ||²) times the error before it).  ``step="normalised"`` (the default) is
the normalised LMS step α / (ε + ||φ||²) with 0 < α < 2, which contracts the error of every
sample whatever the scale of the features; ``step="bounded"`` keeps the paper's literal α
but caps it at 1 / (ε + ||φ||²), so it equals the paper's rule wherever that rule is stable.
**This reproduction's choices.**  §4.2 writes the update with a constant α and gives
neither its value nor a number of passes over the training samples.  The evaluation
(``evaluation.rbf`` of the profiles) uses ``step="normalised"`` with α = 0.5, 20 shuffled
passes (``n_epochs``) and α / (1 + 0.2 e) in pass e (``decay``); these are ours, not the
paper's.  ``evaluation.rbf.also_step: bounded`` evaluates ``step="bounded"`` (the paper's
constant α wherever it is stable) beside it in the same pass, as predictor
``rbf_bounded``, and the summary reports both.

Rewards are ``reference / runtime`` (``reward_scale="auto"`` takes the median runtime of the
first training batch as the reference) so they are O(1) whatever the objective's unit
(seconds or node visits); a positive scale does not change any arg-max.  Rewards are then
clipped to ``max_reward`` so a runtime near zero cannot blow θ up.

**Prediction** (§4.2, §5.2.2) is the arg-max of Q over the candidate configurations, which
the evaluation sets to the configurations the searches judged best.  It is computed with a
common per-state shift of the exponents, exp(-(ω_i d_i - m)) with m the smallest exponent
over all candidates, which multiplies every candidate's Q by the same positive factor e^m:
the arg-max is unchanged, but a state far from every centre, whose features all underflow
to zero, still gets a defined prediction.  Exact ties go to the first candidate.

**A reduced action space** (issue 18, docs/sensitivity.md): ``action_mask`` marks the
action coordinates the model learns and chooses (True) and ``fixed_action`` gives the value
every other coordinate is held at (e.g. the encoding of the recommended configuration).
The features then live in the space of the state and the free coordinates only (the
training actions are projected onto it: the reward of a sample is credited to its free
coordinates), the candidates are projected too (fixed coordinates set, duplicates
dropped), so every prediction holds the fixed coordinates at ``fixed_action``.  With every
coordinate free (or no mask) the model is exactly the unmasked one.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial.distance import cdist
from scipy.stats import qmc
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.linear_model import Ridge
from sklearn.utils.validation import check_is_fitted

from bvhtune.bvh import cache_lock  # noqa: F401  (numba's cache writes serialised)
from bvhtune.predict.nearest import as_finite_matrix

__all__ = [
    "RBFFeatures",
    "RBFGreedyGQ",
    "RidgeOracle",
    "argmax_agreement",
    "rewards_from_runtimes",
]

#: the step rules of :class:`RBFGreedyGQ` (see the module docstring)
STEP_RULES = ("normalised", "bounded")

#: rows of (state, candidate) pairs evaluated at once by ``q_values``; bounds the memory of
#: the (pairs × features) distance matrix
_PAIR_CHUNK = 65536


class RBFFeatures(TransformerMixin, BaseEstimator):
    """Radial-basis features φ_i(x) = exp(-ω_i ||x - c_i||) with Latin-hypercube centres (§4.2).

    Parameters
    ----------
    n_features : int
        Number of features (centres); the paper uses 100.
    width : float
        The fixed ω of every feature; the paper uses 1.
    random_state : int, numpy Generator or None
        Seeds :class:`scipy.stats.qmc.LatinHypercube` for the centres.

    Attributes
    ----------
    centres_ : ndarray (n_features, n_features_in_)
        Centres in the unit cube of the normalised inputs.
    widths_ : ndarray (n_features,)
    n_features_in_ : int
    """

    def __init__(self, n_features: int = 100, width: float = 1.0, random_state=None):
        self.n_features = n_features
        self.width = width
        self.random_state = random_state

    def fit(self, X, y=None) -> "RBFFeatures":
        """Place the centres; only the number of input columns of ``X`` is used."""
        inputs = as_finite_matrix(X, "X (normalised inputs)")
        if isinstance(self.n_features, bool) or not isinstance(self.n_features, (int, np.integer)) \
                or self.n_features < 1:
            raise ValueError(f"n_features must be a positive integer, got {self.n_features!r}")
        if not np.isfinite(self.width) or self.width <= 0:
            raise ValueError(f"width must be a positive finite number, got {self.width!r}")
        self.n_features_in_ = inputs.shape[1]
        sampler = qmc.LatinHypercube(self.n_features_in_, rng=self.random_state)
        self.centres_ = sampler.random(int(self.n_features))
        self.widths_ = np.full(int(self.n_features), float(self.width))
        return self

    def exponents(self, X) -> np.ndarray:
        """ω_i ||x - c_i|| for every row and feature (the negative log of the features)."""
        check_is_fitted(self, "centres_")
        inputs = as_finite_matrix(X, "X (normalised inputs)", self.n_features_in_)
        return cdist(inputs, self.centres_) * self.widths_

    def transform(self, X) -> np.ndarray:
        """The feature matrix φ(X), shape (n_rows, n_features); may underflow to 0 far away."""
        return np.exp(-self.exponents(X))

    def memory_bytes(self) -> int:
        check_is_fitted(self, "centres_")
        return int(self.centres_.nbytes + self.widths_.nbytes)


def rewards_from_runtimes(runtimes, reference: float, max_reward: float) -> np.ndarray:
    """R = reference / runtime (§4.2: "the inverse of the runtime"), clipped to ``max_reward``.

    Runtimes must be positive and finite: an infeasible configuration's penalty or a zero
    time is not a runtime, and the caller has to leave it out.
    """
    times = np.asarray(runtimes, dtype=np.float64).reshape(-1)
    bad = ~np.isfinite(times) | (times <= 0)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"y (runtimes) must be positive and finite; row {i} is {times[i]!r}"
        )
    with np.errstate(over="ignore", divide="ignore"):
        rewards = reference / times  # may overflow to inf for subnormal runtimes; clipped next
    return np.minimum(rewards, max_reward)


@njit(cache=True)
def _greedy_gq_pass(theta, phi, rewards, order, learning_rate, normalised, eps):
    """One pass of the γ = 0 Greedy-GQ update over the samples in ``order``; θ in place.

    Returns the mean squared TD error R - θ·φ seen before each update.
    """
    n_features = theta.shape[0]
    total = 0.0
    for t in order:
        q = 0.0
        norm2 = 0.0
        for i in range(n_features):
            q += theta[i] * phi[t, i]
            norm2 += phi[t, i] * phi[t, i]
        delta = rewards[t] - q
        total += delta * delta
        if normalised:
            step = learning_rate / (eps + norm2)
        else:
            step = min(learning_rate, 1.0 / (eps + norm2))
        for i in range(n_features):
            theta[i] += step * delta * phi[t, i]
    return total / max(order.shape[0], 1)


class _RBFValueModel(BaseEstimator):
    """Shared machinery: features, rewards, candidates, Q and the arg-max prediction."""

    # -- subclasses provide __init__ (the parameters) and fit ----------------------------------
    def _check_common_parameters(self) -> None:
        if self.reward_scale != "auto" and not (
            np.isfinite(self.reward_scale) and self.reward_scale > 0
        ):
            raise ValueError(
                f"reward_scale must be 'auto' or a positive number, got {self.reward_scale!r}"
            )
        if not (np.isfinite(self.max_reward) and self.max_reward > 0):
            raise ValueError(f"max_reward must be a positive finite number, got {self.max_reward!r}")

    def _initialise(self, inputs: np.ndarray, runtimes: np.ndarray) -> None:
        self._check_common_parameters()
        self.features_ = RBFFeatures(self.n_features, self.width, self.random_state).fit(
            self._reduce(inputs))
        self.n_features_in_ = inputs.shape[1]
        if self.reward_scale == "auto":
            reference = float(np.median(runtimes))
            if not (np.isfinite(reference) and reference > 0):
                raise ValueError(f"y (runtimes) must be positive and finite; median is {reference!r}")
        else:
            reference = float(self.reward_scale)
        self.reward_reference_ = reference
        self.theta_ = np.zeros(int(self.n_features))
        self.candidates_ = np.empty((0, 0))
        self.n_samples_seen_ = 0

    @staticmethod
    def _samples(X, y, n_columns: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Validated (inputs, runtimes); ``n_columns`` is enforced once the model is fitted."""
        inputs = as_finite_matrix(X, "X (normalised state and action)", n_columns)
        runtimes = np.asarray(y, dtype=np.float64).reshape(-1)
        if runtimes.shape[0] != inputs.shape[0]:
            raise ValueError(
                f"X has {inputs.shape[0]} rows but y (runtimes) has {runtimes.shape[0]}"
            )
        rewards_from_runtimes(runtimes, 1.0, np.inf)  # validation only, names the bad row
        return inputs, runtimes

    # -- the action space the model learns and chooses in ---------------------------------------
    def _set_action_space(self, n_columns: int) -> None:
        """Check ``action_mask`` / ``fixed_action`` against the inputs' ``n_columns`` and
        store them as ``action_mask_`` / ``fixed_action_`` (None: every action free)."""
        mask = getattr(self, "action_mask", None)
        self.action_mask_ = self.fixed_action_ = None
        if mask is None:
            return
        mask = np.asarray(mask)
        if mask.ndim != 1 or mask.dtype != bool or not 0 < mask.size < n_columns:
            raise ValueError(f"action_mask must be a 1-d boolean array with one entry per "
                             f"action coordinate (fewer than the {n_columns} input "
                             f"columns), got {getattr(self, 'action_mask')!r}")
        if not mask.any():
            raise ValueError("action_mask leaves no action coordinate free")
        if mask.all():
            self.action_mask_ = mask.copy()
            self.fixed_action_ = None
            return
        if self.fixed_action is None:
            raise ValueError("fixed_action is needed where action_mask holds coordinates "
                             "fixed (the value they are held at)")
        fixed = np.asarray(self.fixed_action, dtype=np.float64).reshape(-1)
        if fixed.shape != mask.shape or not np.all(np.isfinite(fixed)):
            raise ValueError(f"fixed_action must be {mask.size} finite numbers (one per action "
                             f"coordinate), got {self.fixed_action!r}")
        self.action_mask_, self.fixed_action_ = mask.copy(), fixed

    def _reduce(self, rows: np.ndarray) -> np.ndarray:
        """Rows (state, action) as the features see them: the fixed action columns dropped."""
        mask = getattr(self, "action_mask_", None)
        if mask is None or mask.all():
            return rows
        n_state = rows.shape[1] - mask.size
        return np.hstack([rows[:, :n_state], rows[:, n_state:][:, mask]])

    def rewards(self, runtimes) -> np.ndarray:
        """The scaled, clipped rewards this model learns from for the given runtimes."""
        check_is_fitted(self, "theta_")
        return rewards_from_runtimes(runtimes, self.reward_reference_, self.max_reward)

    # -- candidates --------------------------------------------------------------------------
    def add_candidates(self, candidates) -> "_RBFValueModel":
        """Add actions (unit-cube configurations) to the arg-max set, ignoring duplicates."""
        check_is_fitted(self, "theta_")
        new = as_finite_matrix(candidates, "candidates")
        if new.shape[1] >= self.n_features_in_:
            raise ValueError(
                f"candidates have {new.shape[1]} columns but the model's inputs have "
                f"{self.n_features_in_}: candidates are the action part of (state, action)"
            )
        if self.candidates_.size and new.shape[1] != self.candidates_.shape[1]:
            raise ValueError(
                f"candidates have {new.shape[1]} columns, expected {self.candidates_.shape[1]}"
            )
        if getattr(self, "fixed_action_", None) is not None:
            if new.shape[1] != self.action_mask_.size:
                raise ValueError(f"candidates have {new.shape[1]} columns but action_mask "
                                 f"has {self.action_mask_.size}")
            new = np.where(self.action_mask_, new, self.fixed_action_)  # held coordinates
        rows = [r for r in self.candidates_] if self.candidates_.size else []
        seen = {r.tobytes() for r in rows}
        for r in new:
            key = r.tobytes()
            if key not in seen:
                seen.add(key)
                rows.append(r)
        self.candidates_ = np.array(rows)
        return self

    def _n_state_features(self) -> int:
        """Columns of a state: the inputs minus the action columns of the candidates."""
        return self.n_features_in_ - self.candidates_.shape[1]

    # -- values and predictions ----------------------------------------------------------------
    def predict_reward(self, X) -> np.ndarray:
        """θ · φ(x) for rows x = (state, action): the estimated (scaled) reward."""
        check_is_fitted(self, "theta_")
        return self.features_.transform(self._reduce(as_finite_matrix(X, "X"))) @ self.theta_

    def _shifted_q(self, states: np.ndarray) -> np.ndarray:
        """Q(s, a) × e^{m(s)} for every state and candidate (arg-max-preserving, see module)."""
        n_states = states.shape[0]
        n_candidates = self.candidates_.shape[0]
        out = np.empty((n_states, n_candidates))
        per_chunk = max(1, _PAIR_CHUNK // n_candidates)
        for start in range(0, n_states, per_chunk):
            block = states[start:start + per_chunk]
            pairs = np.hstack([
                np.repeat(block, n_candidates, axis=0),
                np.tile(self.candidates_, (block.shape[0], 1)),
            ])
            exponents = self.features_.exponents(self._reduce(pairs)).reshape(
                block.shape[0], n_candidates, -1)
            shift = exponents.min(axis=(1, 2), keepdims=True)
            out[start:start + per_chunk] = np.exp(-(exponents - shift)) @ self.theta_
        return out

    def _check_states(self, X) -> np.ndarray:
        check_is_fitted(self, "theta_")
        if self.candidates_.size == 0:
            raise ValueError(
                "the model has no candidate configurations to choose from; pass candidates "
                "to fit/partial_fit or call add_candidates"
            )
        return as_finite_matrix(X, "X (states)", self._n_state_features())

    def q_values(self, X) -> np.ndarray:
        """Q(s, a) for every state (rows of ``X``) and candidate, shape (n_states, n_candidates).

        Far from every centre these underflow to zero; :meth:`predict_index` does not.
        """
        states = self._check_states(X)
        k = self.candidates_.shape[0]
        pairs = np.hstack([np.repeat(states, k, axis=0), np.tile(self.candidates_, (len(states), 1))])
        return self.predict_reward(pairs).reshape(len(states), k)

    def predict_index(self, X) -> np.ndarray:
        """Index into ``candidates_`` of arg-max_a Q(s, a) for each state (§4.2)."""
        states = self._check_states(X)
        return np.argmax(self._shifted_q(states), axis=1)

    def predict(self, X) -> np.ndarray:
        """The arg-max candidate (unit-cube configuration) for each state."""
        return self.candidates_[self.predict_index(X)]

    def memory_bytes(self) -> int:
        """Bytes of learned state: θ, the feature centres and widths, and the candidates."""
        check_is_fitted(self, "theta_")
        return int(self.theta_.nbytes + self.features_.memory_bytes() + self.candidates_.nbytes)


class RBFGreedyGQ(_RBFValueModel):
    """Linear RBF value function learned off-policy by Greedy-GQ with γ = 0 (§4.2).

    Parameters
    ----------
    n_features, width :
        The RBF feature count (paper: 100) and the fixed width ω (paper: 1).
    learning_rate : float
        α.  With ``step="normalised"`` it must lie in (0, 2); with ``"bounded"`` any α > 0.
    n_epochs : int
        Passes over the training set in :meth:`fit` (:meth:`partial_fit` always makes one).
    decay : float
        Epoch e of :meth:`fit` uses α / (1 + decay · e), so the constant-step jitter of θ
        dies down and batch training approaches the least-squares fit (the ridge oracle).
        :meth:`partial_fit` keeps the constant α, so online learning keeps adapting.
    step : {"normalised", "bounded"}
        How the step is kept stable (module docstring).
    shuffle : bool
        Visit the samples of each :meth:`fit` epoch in a fresh seeded random order.
    reward_scale : "auto" or float
        Reference runtime r0 of the rewards R = r0 / runtime.
    max_reward : float
        Rewards are clipped to this (after scaling).
    eps : float
        ε of the step denominator ε + ||φ||² (keeps it positive when all features underflow).
    random_state : int or None
        Seeds the feature centres and the epoch order.
    action_mask : None or array-like of bool (n_action,)
        The action coordinates learned and chosen (True); the others are held at
        ``fixed_action`` (module docstring, "A reduced action space").  None: all free.
    fixed_action : None or array-like (n_action,)
        Where the coordinates ``action_mask`` leaves out are held (unit cube).

    Attributes
    ----------
    theta_ : ndarray (n_features,)
    features_ : RBFFeatures
    candidates_ : ndarray (n_candidates, n_action_features)
    reward_reference_ : float
    n_samples_seen_ : int
    td_error_curve_ : list of float
        Mean squared TD error of each pass (before its updates).
    action_mask_, fixed_action_ : ndarray or None
        The validated action space (None: every coordinate free).
    """

    def __init__(self, n_features: int = 100, width: float = 1.0, learning_rate: float = 0.5,
                 n_epochs: int = 20, decay: float = 0.2, step: str = "normalised",
                 shuffle: bool = True, reward_scale="auto", max_reward: float = 1e6,
                 eps: float = 1e-8, random_state=None, action_mask=None, fixed_action=None):
        self.n_features = n_features
        self.width = width
        self.learning_rate = learning_rate
        self.n_epochs = n_epochs
        self.decay = decay
        self.step = step
        self.shuffle = shuffle
        self.reward_scale = reward_scale
        self.max_reward = max_reward
        self.eps = eps
        self.random_state = random_state
        self.action_mask = action_mask
        self.fixed_action = fixed_action

    def _check_parameters(self) -> None:
        if self.step not in STEP_RULES:
            raise ValueError(f"step must be one of {STEP_RULES}, got {self.step!r}")
        alpha = self.learning_rate
        if not (np.isfinite(alpha) and alpha > 0):
            raise ValueError(f"learning_rate must be a positive finite number, got {alpha!r}")
        if self.step == "normalised" and not alpha < 2:
            raise ValueError(
                f"learning_rate = {alpha!r} is invalid with step='normalised': the normalised "
                "LMS step is stable only for 0 < learning_rate < 2"
            )
        if isinstance(self.n_epochs, bool) or not isinstance(self.n_epochs, (int, np.integer)) \
                or self.n_epochs < 1:
            raise ValueError(f"n_epochs must be a positive integer, got {self.n_epochs!r}")
        if not (np.isfinite(self.decay) and self.decay >= 0):
            raise ValueError(f"decay must be a non-negative finite number, got {self.decay!r}")
        if not (np.isfinite(self.eps) and self.eps > 0):
            raise ValueError(f"eps must be a positive finite number, got {self.eps!r}")

    def _pass(self, phi: np.ndarray, rewards: np.ndarray, order: np.ndarray,
              learning_rate: float) -> None:
        error = _greedy_gq_pass(self.theta_, phi, rewards, order.astype(np.int64),
                                float(learning_rate), self.step == "normalised",
                                float(self.eps))
        self.td_error_curve_.append(float(error))
        self.n_samples_seen_ += int(order.shape[0])

    def fit(self, X, y, candidates=None) -> "RBFGreedyGQ":
        """Learn θ from scratch: ``n_epochs`` passes over all samples (batch, off-policy).

        X : (n, n_state + n_action) normalised states and unit-cube actions, concatenated.
        y : (n,) runtimes (positive; the reward is their scaled inverse).
        candidates : (k, n_action) actions to choose among when predicting.
        """
        self._check_parameters()
        inputs, runtimes = self._samples(X, y)
        self._set_action_space(inputs.shape[1])
        self._initialise(inputs, runtimes)
        self.td_error_curve_ = []
        phi = self.features_.transform(self._reduce(inputs))
        rewards = self.rewards(runtimes)
        rng = np.random.default_rng(self.random_state)
        for epoch in range(int(self.n_epochs)):
            order = rng.permutation(len(rewards)) if self.shuffle else np.arange(len(rewards))
            self._pass(phi, rewards, order, self.learning_rate / (1.0 + self.decay * epoch))
        if candidates is not None:
            self.add_candidates(candidates)
        return self

    def partial_fit(self, X, y, candidates=None) -> "RBFGreedyGQ":
        """One incremental pass over new samples in the order given (online learning)."""
        self._check_parameters()
        if not hasattr(self, "theta_"):
            inputs, runtimes = self._samples(X, y)
            self._set_action_space(inputs.shape[1])
            self._initialise(inputs, runtimes)
            self.td_error_curve_ = []
        else:
            inputs, runtimes = self._samples(X, y, self.n_features_in_)
        phi = self.features_.transform(self._reduce(inputs))
        self._pass(phi, self.rewards(runtimes), np.arange(len(runtimes)), self.learning_rate)
        if candidates is not None:
            self.add_candidates(candidates)
        return self


class RidgeOracle(_RBFValueModel):
    """Ridge regression of the reward on the same RBF features: the batch optimum (§4.2).

    The least-squares θ is what the LMS-type Greedy-GQ update tends to, so this is an
    oracle for the online learner: :func:`argmax_agreement` reports how often both pick the
    same candidate.  Same features (same ``n_features``, ``width`` and ``random_state``
    give the same centres), same rewards, no intercept (Q stays θ · φ).
    """

    def __init__(self, n_features: int = 100, width: float = 1.0, alpha: float = 1e-3,
                 reward_scale="auto", max_reward: float = 1e6, random_state=None):
        self.n_features = n_features
        self.width = width
        self.alpha = alpha
        self.reward_scale = reward_scale
        self.max_reward = max_reward
        self.random_state = random_state

    def fit(self, X, y, candidates=None) -> "RidgeOracle":
        if not (np.isfinite(self.alpha) and self.alpha >= 0):
            raise ValueError(f"alpha must be a non-negative finite number, got {self.alpha!r}")
        inputs, runtimes = self._samples(X, y)
        self._initialise(inputs, runtimes)
        phi = self.features_.transform(self._reduce(inputs))
        ridge = Ridge(alpha=self.alpha, fit_intercept=False).fit(phi, self.rewards(runtimes))
        self.theta_ = np.asarray(ridge.coef_, dtype=np.float64)
        self.n_samples_seen_ = len(runtimes)
        if candidates is not None:
            self.add_candidates(candidates)
        return self


def argmax_agreement(model_a, model_b, states) -> float:
    """Fraction of ``states`` on which both models predict the same configuration."""
    a = np.asarray(model_a.predict(states))
    b = np.asarray(model_b.predict(states))
    if a.shape != b.shape:
        raise ValueError(f"the models' predictions differ in shape: {a.shape} vs {b.shape}")
    return float(np.mean(np.all(a == b, axis=1)))
