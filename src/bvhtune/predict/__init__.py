"""Predictors of the exploitation mode and the ε-greedy hybrid tuner (paper §4, §4.1, §4.2).

* :class:`~bvhtune.predict.nearest.NearestNeighbourPredictor` — the §4.1 table of states
  and best configurations, queried by the Euclidean nearest known state;
* :class:`~bvhtune.predict.rbf.RBFGreedyGQ` — the §4.2 linear RBF value function trained
  by Greedy-GQ with γ = 0, predicting the arg-max over candidate configurations, and
  :class:`~bvhtune.predict.rbf.RidgeOracle`, its least-squares oracle;
* :class:`~bvhtune.predict.hybrid.HybridTuner` — §4's ε-greedy choice between a Nelder–Mead
  search and a one-shot prediction on every change of state;
* :mod:`bvhtune.predict.cost` — learned-state bytes and query time of a predictor.

All follow scikit-learn's estimator conventions (parameters in ``__init__``, ``fit``
returns ``self``, learned state with a trailing underscore, ``random_state``).
"""

from bvhtune.lazy import lazy_exports

#: each sub-module and the public names it defines, imported on first use (bvhtune.lazy:
#: the estimators import scikit-learn, which a job that only reads their tables never needs)
__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "cost": ("memory_bytes", "query_time"),
    "hybrid": ("HybridStep", "HybridTuner"),
    "nearest": ("NearestNeighbourPredictor",),
    "rbf": ("RBFFeatures", "RBFGreedyGQ", "RidgeOracle", "argmax_agreement"),
})
