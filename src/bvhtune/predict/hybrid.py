"""The ε-greedy hybrid online tuner (§4, Figure 3).

"For every change in program or system state, the hybrid tuner chooses to either exploit
the model or to explore the configuration space ... With a probability of ε, choose to
explore, otherwise greedily exploit" (§4).  Here:

* **explore**: run a Nelder–Mead search (:class:`bvhtune.tune.nelder_mead.NelderMeadTuner`,
  ask/tell, started from the recommended configuration) for ``search_iterations``
  evaluations of the new state.  Every sample goes to the tuning database
  (:attr:`HybridTuner.samples_`) and to the RBF model (off-policy, :meth:`partial_fit`);
  the search's best configuration becomes a nearest-neighbour table entry for the state
  and an arg-max candidate of the RBF model (§5.2.2: "only those the Nelder-Mead algorithm
  deemed locally optimal are considered by the predictor").
* **exploit**: one prediction, kept until the next state change ("exploitation is
  one-shot", §4).  Its measured value is feedback too ("In either mode, performance
  feedback ... for every sampled configuration is used to update the model"), so it is
  learned by the RBF model; it does not enter the table, which holds only search results.

While no search has been run yet the models know nothing, and exploitation returns
Embree's recommended configuration (the search's own starting point, §5.1), so the choice
between the modes stays purely stochastic as §5 describes.

The tuner does not measure anything itself: the caller passes, for each state, a function
``measure(config) -> value`` (lower is better; ``None``, NaN/inf, or raising
:class:`~bvhtune.bvh.errors.EmbreeBuildError` mean infeasible), typically one that goes
through the measurement cache.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.predict.nearest import NearestNeighbourPredictor, as_finite_matrix
from bvhtune.predict.rbf import RBFGreedyGQ
from bvhtune.tune.nelder_mead import NelderMeadTuner
from bvhtune.tune.space import decode, encode

__all__ = ["HybridTuner", "HybridStep", "EXPLOIT_MODELS"]

#: the models exploitation can ask: the §4.1 table or the §4.2 RBF model
EXPLOIT_MODELS = ("nearest", "rbf")


@dataclass
class HybridStep:
    """What the tuner did for one state: the mode, every configuration it measured, and
    the configuration it keeps for the rest of the state (the search's best or the
    prediction)."""

    state_index: int
    mode: str  # "explore" or "exploit"
    configs: list[BuildConfig] = field(default_factory=list)
    values: list[float] = field(default_factory=list)  # NaN where infeasible
    chosen: BuildConfig = RECOMMENDED
    chosen_value: float = math.nan
    #: the exploration's search seed: the one the tuner drew (int), or the one the caller
    #: gave :meth:`HybridTuner.step`; None when exploiting
    search_seed: int | np.random.SeedSequence | None = None


def _measure_once(measure: Callable[[BuildConfig], float | None], config: BuildConfig) -> float:
    """Call the user's measurement; every kind of infeasibility becomes NaN."""
    try:
        value = measure(config)
    except EmbreeBuildError:
        return math.nan
    if value is None:
        return math.nan
    value = float(value)
    return value if math.isfinite(value) else math.nan


class HybridTuner:
    """ε-greedy choice between Nelder–Mead exploration and one-shot prediction (§4).

    Parameters
    ----------
    epsilon : float in [0, 1]
        Probability of exploring on a change of state.
    exploit_with : {"nearest", "rbf"}
        The model whose prediction is used when exploiting (both models always learn).
    search_iterations : int
        Evaluations of one exploration (the paper's baselines use 80, §5.2.1).
    rbf : RBFGreedyGQ or None
        The RBF model (its parameters come from the configuration).  An already fitted one
        warm-starts the tuner; a fresh ``RBFGreedyGQ()`` is used when None.
    nearest : NearestNeighbourPredictor or None
        A fitted table to warm-start from (its ``table_`` must hold unit-cube
        configurations); starts empty when None.
    random_state : int or None
        Seeds the ε-greedy draws and the Latin hypercube of every search (unless
        :meth:`step` is given the search's seed).

    Attributes
    ----------
    steps_ : list of HybridStep
    samples_ : list of (state, config, value)
        The tuning database of every measured (state, configuration) pair.
    """

    def __init__(self, epsilon: float = 0.1, exploit_with: str = "nearest",
                 search_iterations: int = 80, rbf: RBFGreedyGQ | None = None,
                 nearest: NearestNeighbourPredictor | None = None, random_state=None):
        if not (isinstance(epsilon, (int, float)) and 0.0 <= float(epsilon) <= 1.0):
            raise ValueError(f"epsilon must be a probability in [0, 1], got {epsilon!r}")
        if exploit_with not in EXPLOIT_MODELS:
            raise ValueError(f"exploit_with must be one of {EXPLOIT_MODELS}, got {exploit_with!r}")
        if isinstance(search_iterations, bool) or not isinstance(search_iterations, int) \
                or search_iterations < 1:
            raise ValueError(f"search_iterations must be a positive integer, got {search_iterations!r}")
        self.epsilon = float(epsilon)
        self.exploit_with = exploit_with
        self.search_iterations = search_iterations
        self.random_state = random_state
        self.rbf = rbf if rbf is not None else RBFGreedyGQ(random_state=random_state)
        self.nearest = nearest if nearest is not None else NearestNeighbourPredictor()
        self._rng = np.random.default_rng(random_state)
        # the nearest-neighbour table, kept as lists so each exploration appends a row
        if hasattr(self.nearest, "neighbours_"):
            self._table_states = [np.asarray(s) for s in self.nearest.states_]
            self._table_actions = [np.asarray(a) for a in self.nearest.table_]
        else:
            self._table_states, self._table_actions = [], []
        self.steps_: list[HybridStep] = []
        self.samples_: list[tuple[np.ndarray, BuildConfig, float]] = []

    # -- the two modes ------------------------------------------------------------------
    def predict(self, state) -> BuildConfig:
        """The configuration exploitation would use for ``state`` (recommended if untrained)."""
        state = as_finite_matrix(state, "state")
        if self.exploit_with == "nearest":
            if not self._table_states:
                return RECOMMENDED
            return decode(self.nearest.predict(state)[0])
        if not hasattr(self.rbf, "theta_") or self.rbf.candidates_.size == 0:
            return RECOMMENDED
        return decode(self.rbf.predict(state)[0])

    def step(self, state, measure: Callable[[BuildConfig], float | None], *,
             search_seed: int | np.random.SeedSequence | None = None) -> HybridStep:
        """Handle one change of state: explore with probability ε, else exploit.

        ``search_seed``: the seed of this state's search if it explores (default: one drawn
        from ``random_state``).  The draw is made either way, so the sequence of choices
        between the modes does not depend on it.
        """
        state = as_finite_matrix(state, "state")[0]
        explore = bool(self._rng.random() < self.epsilon)
        if explore:
            record = self._explore(state, measure, search_seed)
        else:
            record = self._exploit(state, measure)
        self.steps_.append(record)
        return record

    def _explore(self, state: np.ndarray, measure, search_seed=None) -> HybridStep:
        drawn = int(self._rng.integers(2**31 - 1))  # either way: the stream stays the same
        seed = drawn if search_seed is None else search_seed
        search = NelderMeadTuner(seed=seed)
        record = HybridStep(len(self.steps_), "explore", search_seed=seed)
        for _ in range(self.search_iterations):
            config = search.ask()
            value = _measure_once(measure, config)
            search.tell(None if math.isnan(value) else value, feasible=not math.isnan(value))
            record.configs.append(config)
            record.values.append(value)
        self._learn_samples(state, record.configs, record.values)
        best = search.best_config
        if best is not None:  # every evaluation infeasible: nothing to tabulate
            record.chosen, record.chosen_value = best, float(search.best_value)
            self._table_states.append(state.copy())
            self._table_actions.append(encode(best))
            self.nearest.fit(np.array(self._table_states), np.array(self._table_actions))
            if hasattr(self.rbf, "theta_"):  # fitted unless no sample had a positive value
                self.rbf.add_candidates(encode(best)[None, :])
        return record

    def _exploit(self, state: np.ndarray, measure) -> HybridStep:
        config = self.predict(state)
        value = _measure_once(measure, config)
        record = HybridStep(len(self.steps_), "exploit", [config], [value], config, value)
        self._learn_samples(state, [config], [value])
        return record

    def _learn_samples(self, state: np.ndarray, configs: list[BuildConfig],
                       values: list[float]) -> None:
        """Store every sample; the feasible ones train the RBF model (one ordered pass)."""
        rows, runtimes = [], []
        for config, value in zip(configs, values):
            self.samples_.append((state.copy(), config, value))
            if not math.isnan(value) and value > 0:
                rows.append(np.concatenate([state, encode(config)]))
                runtimes.append(value)
        if rows:
            self.rbf.partial_fit(np.array(rows), np.array(runtimes))

    # -- summaries -----------------------------------------------------------------------
    @property
    def n_explorations(self) -> int:
        return sum(1 for s in self.steps_ if s.mode == "explore")
