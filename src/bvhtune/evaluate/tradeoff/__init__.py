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

#: each sub-module and the public names it defines, imported on first use (bvhtune.lazy)
__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "common": ("cumulative_search_time", "iteration_caps", "search_frames"),
    "frontier": ("frontier_rows", "summarise_frontier"),
    "hybrid_run": ("run_hybrid_paths", "summarise_hybrid_run"),
    "model_size": ("run_model_size", "summarise_model_size"),
    "repeats": ("measure_repeats", "repeat_stability", "summarise_repeats"),
})
