"""Trading speed for accuracy: four studies around the paper's single points (§4, §5.2).

The paper reports one point of each trade: a prediction costs nothing but reaches about 95%
of what an 80-iteration search finds (§5.2.2), the RBF model has a constant size while the
nearest-neighbour table grows (§4.2, §6), and every measurement is one frame (§5.2.1).
These modules measure the whole trade, each as a tidy table the figures of
:mod:`bvhtune.plots.tradeoffs` read:

* :mod:`~bvhtune.evaluate.tradeoff.frontier` — overhead beyond the roofline against the
  fraction of the roofline reached, for every strategy: the recommended configuration, the
  two predictors, Nelder–Mead stopped after k iterations, and the ε-greedy hybrid tuner
  (the paper's probabilistic extrapolation and the real run);
* :mod:`~bvhtune.evaluate.tradeoff.hybrid_run` — the ε-greedy hybrid tuner (§4) run for real
  along each scene's camera path, its models trained online (from nothing, or warm-started
  from the other scenes' baselines);
* :mod:`~bvhtune.evaluate.tradeoff.model_size` — RBF feature counts and nearest-neighbour
  table sizes against prediction quality, memory and query time;
* :mod:`~bvhtune.evaluate.tradeoff.repeats` — repeats per measurement against how stable the
  ranking of the search's best configurations is, and what the repeats cost.

:mod:`~bvhtune.evaluate.tradeoff.common` holds the cumulative-time definitions they share.
"""

from bvhtune.lazy import lazy_exports

#: each public name and the module that defines it, imported on first use (bvhtune.lazy)
_EXPORTS = {
    "cumulative_search_time": "bvhtune.evaluate.tradeoff.common",
    "iteration_caps": "bvhtune.evaluate.tradeoff.common",
    "search_frames": "bvhtune.evaluate.tradeoff.common",
    "frontier_rows": "bvhtune.evaluate.tradeoff.frontier",
    "summarise_frontier": "bvhtune.evaluate.tradeoff.frontier",
    "run_hybrid_paths": "bvhtune.evaluate.tradeoff.hybrid_run",
    "summarise_hybrid_run": "bvhtune.evaluate.tradeoff.hybrid_run",
    "run_model_size": "bvhtune.evaluate.tradeoff.model_size",
    "summarise_model_size": "bvhtune.evaluate.tradeoff.model_size",
    "measure_repeats": "bvhtune.evaluate.tradeoff.repeats",
    "repeat_stability": "bvhtune.evaluate.tradeoff.repeats",
    "summarise_repeats": "bvhtune.evaluate.tradeoff.repeats",
}
__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
