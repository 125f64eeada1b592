"""What the trade-off studies share: a camera's frames, and the cost of stopping a search early.

Notation as in :mod:`bvhtune.evaluate.metrics` — per scene, camera and objective: the
search's frame times ``t_i`` (i < N), ``T = Σ t_i``, the roofline ``t_roof = min t_i``, the
recommended configuration's ``t_rec``.  As there, an infeasible iteration (a configuration
Embree cannot build) renders its frame with the recommended configuration, so it costs
``t_rec``; with ``render_time`` a frame is rendering only (§5.2.2: the search's rebuilds are
"excluded ... for fairness"), with ``total_time`` every frame includes a build (§5.2.3).

**A camera is shown for N frames**, the baselines' iteration count (§5.2.1: "the time
required to complete the 80 iterations ... is the area under the respective curves",
Fig. 5).  Every strategy is charged its cumulative time over those N frames:

* the recommended configuration: ``N · t_rec``;
* a prediction: ``N · t_p`` (one-shot, kept for every frame, §4);
* **Nelder–Mead stopped after k iterations** (:func:`cumulative_search_time`): the search
  renders its first k frames, then keeps its best-so-far configuration for the remaining
  ``N - k`` frames::

      b_k = min { t_i : i < k, iteration i feasible }     (t_rec if none is)
      C_k = Σ_{i<k} t_i  +  (N - k) · b_k

  ``b_k`` is the measured value of that configuration (its one measurement in the trace is
  its frame time).  Iteration 0 is the recommended configuration (§5.1), so ``b_k ≤ t_rec``
  whenever the recommended configuration is feasible; ``C_N = T`` and ``b_N = t_roof``.
  With ``render_time`` the single rebuild when the search switches to ``b_k`` is not
  charged, like the search's own rebuilds.

The two axes of the trade (study 1, :mod:`~bvhtune.evaluate.tradeoff.frontier`) are then,
for a strategy with cumulative time ``C`` that ends with a configuration of frame time
``v``:

* **overhead** — time spent beyond the roofline, relative to it: ``C / (N · t_roof) - 1``
  (0 for an ideal tuner that renders every frame with the roofline configuration from the
  first frame on; negative when a strategy beats the roofline, which a prediction can,
  §5.2.2);
* **fraction of the roofline** — the performance reached: ``t_roof / v`` (as Fig. 7, 10).
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np
import pandas as pd

from bvhtune.contracts import require
from bvhtune.evaluate.protocol import objective_values

__all__ = [
    "KEY",
    "cumulative_search_time",
    "iteration_caps",
    "recommended_values",
    "search_frames",
    "check_positive_ints",
    "check_probabilities",
]

#: one search: scene, camera, objective
KEY = ["scene", "camera", "objective"]


def check_positive_ints(values: Iterable, name: str) -> list[int]:
    """``values`` as a sorted list of distinct positive integers, or a ValueError naming ``name``."""
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or int(v) < 1:
            raise ValueError(f"{name} must be positive integers, got {v!r}")
        out.append(int(v))
    if not out:
        raise ValueError(f"{name} must not be empty")
    return sorted(set(out))


def check_probabilities(values: Iterable, name: str) -> list[float]:
    """``values`` as a sorted list of distinct numbers in [0, 1], or a ValueError naming ``name``."""
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not 0.0 <= float(v) <= 1.0:
            raise ValueError(f"{name} must be probabilities in [0, 1], got {v!r}")
        out.append(float(v))
    if not out:
        raise ValueError(f"{name} must not be empty")
    return sorted(set(out))


def iteration_caps(caps: Sequence[int], n_iterations: int) -> list[int]:
    """The stopping points of a search of ``n_iterations``: the configured caps that are at
    most ``n_iterations`` (a search cannot be stopped after more iterations than it ran),
    plus ``n_iterations`` itself (the complete search), sorted.

    The paper's search runs 80 iterations (§5.2.1); with caps (10, 20, 40, 80) and a
    25-iteration profile this gives (10, 20, 25).
    """
    caps = check_positive_ints(caps, "iteration caps")
    n = check_positive_ints([n_iterations], "the number of search iterations")[0]
    return sorted({c for c in caps if c <= n} | {n})


def recommended_values(recommended: pd.DataFrame, objectives: Iterable[str]) -> pd.DataFrame:
    """``scene, camera, objective, recommended_value`` (NaN where the recommended
    configuration was infeasible) from the recommended-configuration table."""
    rows = []
    for objective in objectives:
        part = recommended.loc[:, ["scene", "camera"]].copy()
        part["scene"] = part["scene"].astype(str)
        part["camera"] = part["camera"].astype(int)
        part["objective"] = objective
        part["recommended_value"] = objective_values(recommended, objective)
        rows.append(part.drop_duplicates(["scene", "camera"]))
    return pd.concat(rows, ignore_index=True)


def search_frames(searches: pd.DataFrame, recommended: pd.DataFrame) -> pd.DataFrame:
    """One row per search (scene, camera, objective) with its frames.

    ``searches`` has ``scene, camera, objective, iteration, feasible, value`` (the value under
    the row's own objective, as ``searches.csv`` of ``bvhtune evaluate``); ``recommended`` the
    measurement columns.  Columns of the result: ``n_iterations``, ``frame_times`` (array:
    ``t_i``, ``t_rec`` where infeasible), ``feasible_values`` (array: ``t_i``, NaN where
    infeasible), ``search_time`` (T), ``roofline_value`` (t_roof, NaN if nothing was
    feasible), ``recommended_value`` (t_rec).
    """
    needed = ["scene", "camera", "objective", "iteration", "feasible", "value"]
    require(searches, needed, "search")
    s = searches.loc[:, needed].copy()
    s["scene"] = s["scene"].astype(str)
    s["camera"] = s["camera"].astype(int)
    s["feasible"] = s["feasible"].astype(bool)
    rec = recommended_values(recommended, sorted(s["objective"].unique()))
    rows = []
    for (scene, camera, objective), g in s.sort_values([*KEY, "iteration"]).groupby(KEY, sort=True):
        match = rec[(rec["scene"] == scene) & (rec["camera"] == camera)
                    & (rec["objective"] == objective)]
        t_rec = float(match["recommended_value"].iloc[0]) if len(match) else np.nan
        iterations = g["iteration"].to_numpy()
        if not np.array_equal(iterations, np.arange(len(g))):
            raise ValueError(f"scene {scene!r}, camera {camera}, objective {objective!r}: the "
                             f"search's iterations are not 0..{len(g) - 1}")
        feasible = g["feasible"].to_numpy() & np.isfinite(g["value"].to_numpy(dtype=np.float64))
        values = np.where(feasible, g["value"].to_numpy(dtype=np.float64), np.nan)
        if (~feasible).any() and not np.isfinite(t_rec):
            raise ValueError(
                f"scene {scene!r}, camera {camera}: an infeasible search iteration needs the "
                f"recommended configuration's measurement (its fallback), which is missing")
        times = np.where(feasible, values, t_rec)
        rows.append({
            "scene": scene, "camera": int(camera), "objective": objective,
            "n_iterations": len(g), "frame_times": times, "feasible_values": values,
            "search_time": float(times.sum()),
            "roofline_value": float(np.nanmin(values)) if feasible.any() else np.nan,
            "recommended_value": t_rec,
        })
    return pd.DataFrame(rows)


def cumulative_search_time(frame_times, feasible_values, k: int, n_frames: int,
                           fallback: float) -> tuple[float, float]:
    """``(C_k, b_k)`` of a search stopped after ``k`` of ``n_frames`` frames (module docstring).

    ``frame_times``: the frame time of each iteration (the fallback where infeasible);
    ``feasible_values``: the same with NaN where infeasible; ``fallback``: ``t_rec``.
    """
    times = np.asarray(frame_times, dtype=np.float64)
    values = np.asarray(feasible_values, dtype=np.float64)
    if not 1 <= k <= min(len(times), n_frames):
        raise ValueError(f"a search of {len(times)} iterations over {n_frames} frames cannot be "
                         f"stopped after {k}")
    first = values[:k]
    best = float(np.nanmin(first)) if np.isfinite(first).any() else float(fallback)
    return float(times[:k].sum() + (n_frames - k) * best), best
