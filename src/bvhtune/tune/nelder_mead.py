"""Nelder–Mead search with an ask/tell interface (paper §4, §5.1; [NM65], [Cha12]).

The paper's exploration mode is "a variant of the Nelder-Mead simplex algorithm [NM65] ...
similar to that of Chang [Cha12], using Latin Hypercube sampling [MBC79] as an
initialization method" (§4), started from Embree's recommended configuration (§3.2,
§5.1).  Each evaluation is one iteration of the tuning loop of Figure 1: the application
*asks* for a configuration, builds the BVH, renders a frame and *tells* the measured
value.  The ask/tell form lets the same search run offline (the 80-iteration baselines of
§5.2.1, :mod:`bvhtune.tune.baseline`) and inside the online hybrid tuner.

Two layers:

* :class:`NelderMead` works in a box (by default the unit cube).  Its moves are exactly
  those of ``scipy.optimize.minimize(method="Nelder-Mead", adaptive=False,
  initial_simplex=..., bounds=...)``: the standard coefficients (reflection 1, expansion 2,
  contraction 1/2, shrink 1/2), the same order of evaluations, the same tie rules
  (``np.argsort`` of the vertex values after every step; strict ``<`` tests except the
  outside contraction's ``<=``), bounds by clipping every trial point, and scipy's
  ``xatol``/``fatol`` convergence test.  ``tests/test_tune_nelder_mead.py`` checks that
  the iterates are identical to scipy's.
* :class:`NelderMeadTuner` searches Table 1 configurations through the unit-cube encoding
  of :mod:`bvhtune.tune.space`: the initial simplex is the recommended configuration plus
  Latin-hypercube points (``scipy.stats.qmc``), and it asks for canonical
  :class:`~bvhtune.bvh.config.BuildConfig` values.

What scipy does not have, and a tuning search needs:

* **Infeasible evaluations** (a configuration Embree cannot build, a NaN or infinite
  measurement) get the value :attr:`NelderMead.penalty` (``+inf`` by default, i.e. worse
  than every feasible value), are counted as infeasible and the search goes on.  With all
  vertices infeasible the simplex shrinks towards its first vertex; nothing divides by a
  value, so no input can make the search fail.
* **Best-so-far** is tracked over all feasible evaluations (first occurrence wins ties),
  so the result is never worse than the recommended configuration as measured (§5.1:
  "the converged configuration never falls below a speedup of 1").
* **After convergence** (scipy would stop) the search keeps answering ``ask`` with the
  best configuration found, as an online tuner keeps rendering with its converged
  configuration; :attr:`NelderMead.converged` says when that happened.
"""

from __future__ import annotations

import math
from typing import Generator, NamedTuple, Sequence

import numpy as np

from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.tune.space import DIMENSION, decode, encode

__all__ = [
    "NelderMead",
    "NelderMeadTuner",
    "Evaluation",
    "initial_simplex",
    "latin_hypercube",
]

# Standard coefficients [NM65] (scipy's non-adaptive values).
REFLECTION = 1.0   # rho
EXPANSION = 2.0    # chi
CONTRACTION = 0.5  # psi
SHRINK = 0.5       # sigma


class Evaluation(NamedTuple):
    """One told evaluation: the point asked, the value told and whether it was feasible."""

    point: np.ndarray
    value: float
    feasible: bool
    step: str  # "initial", "reflect", "expand", "contract_outside", "contract_inside", "shrink", "converged"


class NelderMead:
    """Ask/tell Nelder–Mead in a box, move for move as ``scipy.optimize`` (non-adaptive).

    Parameters
    ----------
    initial_simplex : array (N+1, N)
        The starting vertices; vertex 0 is evaluated first (for the tuner: the
        recommended configuration).
    lower, upper : float or array (N,)
        The box; trial points are clipped to it (as scipy does with ``bounds``).
        ``None`` for both means unbounded.
    xatol, fatol : float
        scipy's convergence test: stop moving when all vertices are within ``xatol`` of
        the best one (max norm) and their values within ``fatol`` of its value.
    penalty : float
        The value the simplex works with for an infeasible evaluation.  Must not be NaN.

    Usage::

        search = NelderMead(simplex)
        for _ in range(80):
            x = search.ask()
            search.tell(f(x))           # or search.tell(None, feasible=False)
        search.best_point, search.best_value
    """

    def __init__(
        self,
        initial_simplex: Sequence[Sequence[float]] | np.ndarray,
        *,
        lower: float | np.ndarray | None = 0.0,
        upper: float | np.ndarray | None = 1.0,
        xatol: float = 1e-4,
        fatol: float = 1e-4,
        penalty: float = math.inf,
    ) -> None:
        sim = np.atleast_2d(np.asarray(initial_simplex, dtype=np.float64)).copy()
        if sim.ndim != 2 or sim.shape[0] != sim.shape[1] + 1 or sim.shape[1] < 1:
            raise ValueError(
                f"initial_simplex must have shape (N+1, N), got {np.shape(initial_simplex)}"
            )
        if not np.all(np.isfinite(sim)):
            raise ValueError("initial_simplex has NaN or infinite coordinates")
        if (lower is None) != (upper is None):
            raise ValueError("give both lower and upper bounds, or neither")
        n = sim.shape[1]
        if lower is not None:
            lower = np.broadcast_to(np.asarray(lower, dtype=np.float64), (n,)).copy()
            upper = np.broadcast_to(np.asarray(upper, dtype=np.float64), (n,)).copy()
            if np.any(lower > upper):
                raise ValueError("a lower bound of the Nelder-Mead box is above its upper bound")
            # scipy: vertices above the upper bound are reflected into the box, then clipped
            sim = np.where(sim > upper, 2 * upper - sim, sim)
            sim = np.clip(sim, lower, upper)
        if math.isnan(penalty):
            raise ValueError("the infeasibility penalty must not be NaN")
        self.dimension = n
        self.lower = lower
        self.upper = upper
        self.xatol = float(xatol)
        self.fatol = float(fatol)
        self.penalty = float(penalty)

        self.history: list[Evaluation] = []
        self.best_point: np.ndarray | None = None
        self.best_value: float = math.inf
        self.best_evaluation: int | None = None  # index into history
        self.converged = False
        self.n_infeasible = 0

        self._sim = sim
        self._fsim = np.full(n + 1, np.inf)
        self._step = "initial"
        self._pending: np.ndarray | None = None
        self._engine = self._run()
        self._pending = next(self._engine)

    # -- public ask/tell ----------------------------------------------------------------
    def ask(self) -> np.ndarray:
        """The next point to evaluate (a copy).  Asking again before ``tell`` repeats it."""
        return self._pending.copy()

    def tell(self, value: float | None, feasible: bool = True) -> None:
        """Report the value of the last point asked.

        ``feasible=False``, ``value=None`` or a NaN/inf value mark the evaluation
        infeasible: the simplex sees :attr:`penalty` and best-so-far ignores it.
        """
        point = self._pending
        if value is None or not feasible:
            ok = False
        else:
            value = float(value)
            ok = math.isfinite(value)
        told = value if ok else self.penalty
        self.history.append(Evaluation(point.copy(), float(value) if ok else math.nan, ok, self._step))
        if ok:
            if value < self.best_value:
                self.best_value = value
                self.best_point = point.copy()
                self.best_evaluation = len(self.history) - 1
        else:
            self.n_infeasible += 1
        self._pending = self._engine.send(told)

    @property
    def n_evaluations(self) -> int:
        return len(self.history)

    @property
    def step(self) -> str:
        """The step that proposed the pending point: "initial", "reflect", "expand",
        "contract_outside", "contract_inside", "shrink" or "converged"."""
        return self._step

    @property
    def simplex(self) -> np.ndarray:
        """The current vertices (a copy), sorted by value once a step is complete."""
        return self._sim.copy()

    @property
    def simplex_values(self) -> np.ndarray:
        return self._fsim.copy()

    # -- the algorithm, written as scipy's loop with ``yield`` for every evaluation ------
    def _clip(self, x: np.ndarray) -> np.ndarray:
        if self.lower is None:
            return x
        return np.clip(x, self.lower, self.upper)

    def _spread(self) -> float:
        """max |f(best) - f(vertex)|, with equal values (also two infs) counting as 0."""
        f0, rest = self._fsim[0], self._fsim[1:]
        with np.errstate(invalid="ignore"):
            diff = np.where(rest == f0, 0.0, np.abs(f0 - rest))
        return float(np.max(diff))

    def _run(self) -> Generator[np.ndarray, float, None]:
        n = self.dimension
        rho, chi, psi, sigma = REFLECTION, EXPANSION, CONTRACTION, SHRINK
        sim, fsim = self._sim, self._fsim

        self._step = "initial"
        for k in range(n + 1):
            fsim[k] = yield sim[k]
        ind = np.argsort(fsim)
        sim[:] = np.take(sim, ind, 0)
        fsim[:] = np.take(fsim, ind, 0)

        while True:
            if (np.max(np.ravel(np.abs(sim[1:] - sim[0]))) <= self.xatol
                    and self._spread() <= self.fatol):
                break

            xbar = np.add.reduce(sim[:-1], 0) / n
            xr = self._clip((1 + rho) * xbar - rho * sim[-1])
            self._step = "reflect"
            fxr = yield xr
            doshrink = False

            if fxr < fsim[0]:
                xe = self._clip((1 + rho * chi) * xbar - rho * chi * sim[-1])
                self._step = "expand"
                fxe = yield xe
                if fxe < fxr:
                    sim[-1] = xe
                    fsim[-1] = fxe
                else:
                    sim[-1] = xr
                    fsim[-1] = fxr
            elif fxr < fsim[-2]:
                sim[-1] = xr
                fsim[-1] = fxr
            elif fxr < fsim[-1]:
                xc = self._clip((1 + psi * rho) * xbar - psi * rho * sim[-1])
                self._step = "contract_outside"
                fxc = yield xc
                if fxc <= fxr:
                    sim[-1] = xc
                    fsim[-1] = fxc
                else:
                    doshrink = True
            else:
                xcc = self._clip((1 - psi) * xbar + psi * sim[-1])
                self._step = "contract_inside"
                fxcc = yield xcc
                if fxcc < fsim[-1]:
                    sim[-1] = xcc
                    fsim[-1] = fxcc
                else:
                    doshrink = True

            if doshrink:
                self._step = "shrink"
                for j in range(1, n + 1):
                    sim[j] = self._clip(sim[0] + sigma * (sim[j] - sim[0]))
                    fsim[j] = yield sim[j]

            ind = np.argsort(fsim)
            sim[:] = np.take(sim, ind, 0)
            fsim[:] = np.take(fsim, ind, 0)

        # Converged: keep proposing the best point found (the online tuner keeps
        # rendering with its converged configuration).
        self.converged = True
        self._step = "converged"
        while True:
            best = self.best_point if self.best_point is not None else sim[0]
            yield best.copy()


def latin_hypercube(d: int, seed) -> np.ndarray:
    """``d`` points of a ``d``-dimensional Latin hypercube ([MBC79],
    ``scipy.stats.qmc.LatinHypercube``): one per stratum of every axis.

    A :class:`~numpy.random.SeedSequence` ``seed`` is copied first: the sampler spawns
    children from its generator's seed sequence, which would change the caller's, so that a
    second search from the same object would draw other points.  The first draw is the same
    as without the copy.
    """
    from scipy.stats import qmc  # ~0.7 s of import: paid by a search, not by trace readers

    if isinstance(seed, np.random.SeedSequence):
        seed = np.random.SeedSequence(seed.entropy, spawn_key=seed.spawn_key,
                                      pool_size=seed.pool_size,
                                      n_children_spawned=seed.n_children_spawned)
    return qmc.LatinHypercube(d=d, rng=np.random.default_rng(seed)).random(d)


def initial_simplex(
    start: BuildConfig = RECOMMENDED,
    seed: int | np.random.SeedSequence | np.random.Generator | None = 0,
) -> np.ndarray:
    """The (12, 11) initial simplex: ``start`` encoded, then 11 Latin-hypercube points (§4).

    The Latin hypercube (:func:`latin_hypercube`) spreads the other vertices over the whole
    unit cube, one per stratum of every axis, so the first iterations explore every
    parameter range.
    """
    return np.vstack([encode(start)[None, :], latin_hypercube(DIMENSION, seed)])


class NelderMeadTuner:
    """Nelder–Mead over Table 1 configurations (§4, §5.1), ask/tell.

    ``ask()`` returns the canonical :class:`BuildConfig` at the current trial point;
    ``tell(value, feasible=True)`` reports its measured objective value (lower is better);
    a configuration Embree cannot build is told with ``feasible=False``.  The search
    starts at ``start`` (Embree's recommended configuration by default), which is the
    first configuration asked, so :attr:`best_value` is never worse than its value.
    """

    def __init__(
        self,
        start: BuildConfig = RECOMMENDED,
        seed: int | np.random.SeedSequence | np.random.Generator | None = 0,
        *,
        xatol: float = 1e-4,
        fatol: float = 1e-4,
        penalty: float = math.inf,
    ) -> None:
        self.start = start
        self.search = NelderMead(
            initial_simplex(start, seed), lower=0.0, upper=1.0,
            xatol=xatol, fatol=fatol, penalty=penalty,
        )

    def ask(self) -> BuildConfig:
        return decode(self.search.ask())

    def ask_point(self) -> np.ndarray:
        """The unit-cube point behind :meth:`ask` (for traces and learning)."""
        return self.search.ask()

    def tell(self, value: float | None, feasible: bool = True) -> None:
        self.search.tell(value, feasible)

    @property
    def step(self) -> str:
        """The Nelder–Mead step that proposed the pending configuration."""
        return self.search.step

    @property
    def best_config(self) -> BuildConfig | None:
        p = self.search.best_point
        return None if p is None else decode(p)

    @property
    def best_value(self) -> float:
        return self.search.best_value

    @property
    def converged(self) -> bool:
        return self.search.converged
