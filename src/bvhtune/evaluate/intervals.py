"""95% bootstrap intervals for the headline numbers of §5.1–5.2, and the verdict against the paper.

The headline numbers are summaries over cameras and splits: geometric means of the
speedups over the search (Fig. 6, 9) and of the fractions of the roofline (Fig. 7, 10),
the geo-mean overhead reduction and the mean break-even point (§5.2.2, Fig. 8), and the
median speedup of the converged configuration (Fig. 4).  Which differences from the paper
are real depends on how much these numbers would move with other cameras and other
splits, so each gets a **percentile bootstrap interval**:

* **cameras are resampled within scenes**: every replicate draws, for each scene, as many
  cameras as it has, with replacement (a stratified bootstrap: the scenes are the paper's
  fixed set of seven, §5, not a sample);
* **the splits are resampled** (the 80/20 splits of §5.2.1 are a random sample of splits):
  every replicate draws as many splits as there are, with replacement;
* the two draws are crossed: a row (split s, camera c) of the metrics table enters the
  replicate with the weight ``n_s × n_c``, the number of times its split and its camera
  were drawn, and each statistic is computed with those weights (a weighted geometric
  mean equals the plain geometric mean of the sample with each row repeated that often).

**Why hand-written and not** :func:`scipy.stats.bootstrap`: scipy resamples the
observations of each sample independently (which covers the stratified camera draw:
one sample per scene), but not a crossed design in which one draw of a camera must carry
its rows of every split and one draw of a split its rows of every camera.  The resampler
here draws integer multiplicities (one ``rng.integers`` draw per scene and one for the
splits, per replicate) and evaluates the statistics on all replicates at once; for the
one-level case (one scene, no splits) its percentile interval is that of
``scipy.stats.bootstrap(..., method="percentile")`` (tests/test_intervals.py compares
them).  The percentile method is used rather than BCa, because a degenerate input (every
value equal, e.g. a deterministic ``render_cost`` roofline reached by every prediction)
must give the zero-width interval, where BCa's acceleration is undefined.

Every statistic centres its values on a reference before averaging, so a constant input
gives that constant exactly in every replicate (a zero-width interval, not one of a few
ulps).  The replicate draws depend only on ``random_state`` and on the set of (scene,
camera) units and splits, so every statistic of one call shares the same replicates
(common random numbers: predictor differences are resampled consistently).

Inputs are the metrics tables of :mod:`bvhtune.evaluate.metrics` (or their confirmed
twins, :mod:`bvhtune.evaluate.confirmed`); a value a statistic uses that is NaN or
infinite (or not positive, for a geometric mean) is an error naming the column and row.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from bvhtune import contracts

__all__ = [
    "CONVERGED_STATISTICS",
    "DEFAULT_RESAMPLES",
    "INTERVAL_COLUMNS",
    "OUTSIDE_MARK",
    "PREDICTOR_STATISTICS",
    "Resampler",
    "converged_intervals",
    "interval_overlap",
    "paper_verdict",
    "percentile_interval",
    "predictor_intervals",
    "weighted_geometric_mean",
    "weighted_mean",
    "weighted_median",
]

#: replicates per interval
DEFAULT_RESAMPLES = 2000

#: the mark the summary puts beside a number whose interval leaves out the paper's value
OUTSIDE_MARK = "≠"

#: statistics of :func:`predictor_intervals` (names as in ``summary.csv``)
PREDICTOR_STATISTICS = ("geomean_speedup_over_search", "geomean_roofline_fraction",
                        "geomean_overhead_reduction", "break_even_mean")

#: statistics of :func:`converged_intervals` (names as in ``converged_summary.csv``)
CONVERGED_STATISTICS = ("median_speedup", "geomean_speedup")

#: one row per group and statistic
INTERVAL_COLUMNS = ("objective", "predictor", "scene", "statistic", "estimate", "low", "high",
                    "n", "n_valid", "n_resamples", "confidence", "random_state")


# -- weighted statistics: weights (B, n), values (n,) -> (B,) -------------------------------
def _totals(w: np.ndarray) -> np.ndarray:
    return w.sum(axis=1)


def weighted_mean(x, w) -> np.ndarray:
    """Per row of ``w``: the weighted mean of ``x`` (NaN where the weights sum to 0)."""
    x = np.asarray(x, dtype=np.float64)
    w = np.atleast_2d(np.asarray(w, dtype=np.float64))
    if x.size == 0:
        return np.full(w.shape[0], np.nan)
    ref = float(np.median(x))  # centred: a constant input gives itself exactly
    total = _totals(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = ref + (w @ (x - ref)) / total
    return np.where(total > 0, out, np.nan)


def weighted_geometric_mean(x, w) -> np.ndarray:
    """Per row of ``w``: exp of the weighted mean of log x (x > 0)."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return np.full(np.atleast_2d(w).shape[0], np.nan)
    logs = np.log(x)
    ref = float(np.median(logs))
    w = np.atleast_2d(np.asarray(w, dtype=np.float64))
    total = _totals(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.exp(ref) * np.exp((w @ (logs - ref)) / total)
    return np.where(total > 0, out, np.nan)


def weighted_median(x, w) -> np.ndarray:
    """Per row of integer weights ``w``: the median of ``x`` with each value repeated its
    weight's times (``np.median`` of that sample: the mean of the two middle values of an
    even count)."""
    x = np.asarray(x, dtype=np.float64)
    w = np.atleast_2d(np.asarray(w))
    out = np.full(w.shape[0], np.nan)
    if x.size == 0:
        return out
    order = np.argsort(x, kind="mergesort")
    xs = x[order]
    cum = np.cumsum(w[:, order], axis=1)
    total = cum[:, -1]
    for b in np.flatnonzero(total > 0):
        m = int(total[b])
        lo = np.searchsorted(cum[b], (m - 1) // 2, side="right")
        hi = np.searchsorted(cum[b], m // 2, side="right")
        out[b] = 0.5 * (xs[lo] + xs[hi])
    return out


def percentile_interval(replicates, confidence: float = 0.95) -> tuple[float, float, int]:
    """``(low, high, valid replicates)``: the central ``confidence`` percentile interval of
    the finite replicates (NaN, NaN when none is finite)."""
    r = np.asarray(replicates, dtype=np.float64)
    r = r[np.isfinite(r)]
    if r.size == 0:
        return math.nan, math.nan, 0
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(r, [alpha, 1.0 - alpha])
    return float(low), float(high), int(r.size)


def _check_confidence(confidence) -> float:
    if not isinstance(confidence, (int, float)) or not 0.0 < float(confidence) < 1.0:
        raise ValueError(f"confidence must lie strictly between 0 and 1, got {confidence!r}")
    return float(confidence)


def _check_resamples(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n_resamples must be a positive integer, got {n!r}")
    return int(n)


# -- the resampler --------------------------------------------------------------------------
class Resampler:
    """Bootstrap multiplicities of cameras (within scenes) and splits (module docstring).

    ``units``: a table with ``scene`` and ``camera`` (one row per unit, duplicates
    ignored); ``splits``: the split ids, or None when the rows have no split (Fig. 4).
    ``camera_counts`` is int (B, units), ``split_counts`` int (B, splits).
    """

    def __init__(self, units: pd.DataFrame, splits: Sequence[int] | None = None, *,
                 n_resamples: int = DEFAULT_RESAMPLES, random_state: int = 0):
        self.n_resamples = _check_resamples(n_resamples)
        self.random_state = random_state
        keys = units.loc[:, ["scene", "camera"]].astype({"scene": str, "camera": int}) \
            .drop_duplicates().sort_values(["scene", "camera"]).reset_index(drop=True)
        self.units = keys
        self._unit = {(s, c): i for i, (s, c) in enumerate(keys.itertuples(index=False, name=None))}
        rng = np.random.default_rng(random_state)
        B = self.n_resamples
        self.camera_counts = np.zeros((B, len(keys)), dtype=np.int64)
        for scene, idx in keys.groupby("scene", sort=True).indices.items():
            draws = rng.integers(0, len(idx), size=(B, len(idx)))
            counts = np.zeros((B, len(idx)), dtype=np.int64)
            np.add.at(counts, (np.arange(B)[:, None], draws), 1)
            self.camera_counts[:, idx] = counts
        self.splits = None if splits is None else sorted({int(s) for s in splits})
        if self.splits is not None:
            self._split = {s: i for i, s in enumerate(self.splits)}
            draws = rng.integers(0, len(self.splits), size=(B, len(self.splits)))
            self.split_counts = np.zeros((B, len(self.splits)), dtype=np.int64)
            np.add.at(self.split_counts, (np.arange(B)[:, None], draws), 1)
        else:
            self.split_counts = None

    def weights(self, rows: pd.DataFrame) -> np.ndarray:
        """Int (B, len(rows)): each row's multiplicity in each replicate."""
        try:
            u = np.array([self._unit[(str(s), int(c))] for s, c in
                          zip(rows["scene"], rows["camera"])], dtype=np.int64)
        except KeyError as exc:
            raise ValueError(f"row with scene/camera {exc.args[0]} is not a unit of the "
                             f"resampler") from None
        w = self.camera_counts[:, u]
        if self.split_counts is not None:
            s = np.array([self._split[int(k)] for k in rows["split"]], dtype=np.int64)
            w = w * self.split_counts[:, s]
        return w


def _validated(g: pd.DataFrame, column: str, positive: bool) -> np.ndarray:
    x = pd.to_numeric(g[column], errors="coerce").to_numpy(dtype=np.float64)
    bad = ~np.isfinite(x) | ((x <= 0) if positive else False)
    if bad.any():
        i = int(np.argmax(bad))
        r = g.iloc[i]
        where = ", ".join(f"{k} {r[k]}" for k in ("objective", "predictor", "scene", "split",
                                                  "camera") if k in g.columns)
        need = "finite and positive" if positive else "finite"
        raise ValueError(f"column {column!r} holds {x[i]!r} at {where}; a bootstrap interval "
                         f"needs {need} values ({int(bad.sum())} such row(s))")
    return x


def _scene_groups(frame: pd.DataFrame, keys: list[str]):
    """(key values + scene, rows) per scene, then pooled as ``scene = "all"``."""
    for k, g in frame.groupby([*keys, "scene"], sort=True):
        yield k, g
    for k, g in frame.groupby(keys, sort=True):
        yield (*(k if isinstance(k, tuple) else (k,)), "all"), g


def _row(objective, predictor, scene, statistic, estimate, replicates, n, confidence,
         resampler) -> dict:
    low, high, valid = percentile_interval(replicates, confidence)
    return {"objective": objective, "predictor": predictor, "scene": scene,
            "statistic": statistic, "estimate": float(estimate), "low": low, "high": high,
            "n": int(n), "n_valid": valid, "n_resamples": resampler.n_resamples,
            "confidence": confidence, "random_state": resampler.random_state}


def _overhead_reduction(search_overhead, predictor_overhead, w) -> np.ndarray:
    # 1 - (G(1 + o_p) - 1) / (G(1 + o_s) - 1), as metrics.summarise; NaN when G_s <= 1
    g_s = weighted_geometric_mean(1.0 + search_overhead, w)
    g_p = weighted_geometric_mean(1.0 + predictor_overhead, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(g_s > 1.0, 1.0 - (g_p - 1.0) / (g_s - 1.0), np.nan)


def predictor_intervals(metrics: pd.DataFrame, *, n_resamples: int = DEFAULT_RESAMPLES,
                        confidence: float = 0.95, random_state: int = 0,
                        resample_splits: bool = True, suffix: str = "") -> pd.DataFrame:
    """Intervals of :data:`PREDICTOR_STATISTICS` per objective, predictor and scene (and all
    scenes, ``scene = "all"``), from a predictor-metrics table (one row per scene, split,
    camera, predictor, objective: ``predictor_metrics.csv`` or its confirmed twin).

    The estimates are those of :func:`bvhtune.evaluate.metrics.summarise` (break-even: the
    mean over the rows of class ``break_even``, the plotted points).  ``suffix`` reads the
    columns ``speedup_over_search<suffix>`` etc. (``"_single"``: the single-measurement
    values of a confirmed table).  Columns: :data:`INTERVAL_COLUMNS`.
    """
    confidence = _check_confidence(confidence)
    cols = {name: f"{name}{suffix}" for name in ("speedup_over_search", "roofline_fraction",
                                                 "search_overhead", "predictor_overhead",
                                                 "break_even", "break_even_class")}
    need = ["scene", "split", "camera", "predictor", "objective", *cols.values()]
    contracts.require(metrics, need, "predictor-metrics")
    m = metrics.copy()
    m["scene"] = m["scene"].astype(str)
    resampler = Resampler(m, m["split"].unique() if resample_splits else None,
                          n_resamples=n_resamples, random_state=random_state)
    rows = []
    for (objective, predictor, scene), g in _scene_groups(m, ["objective", "predictor"]):
        w = resampler.weights(g)
        ones = np.ones((1, len(g)))
        for statistic, column, function in (
                ("geomean_speedup_over_search", cols["speedup_over_search"], weighted_geometric_mean),
                ("geomean_roofline_fraction", cols["roofline_fraction"], weighted_geometric_mean)):
            x = _validated(g, column, positive=True)
            rows.append(_row(objective, predictor, scene, statistic, function(x, ones)[0],
                             function(x, w), len(g), confidence, resampler))
        o_s = _validated(g, cols["search_overhead"], positive=False)
        o_p = _validated(g, cols["predictor_overhead"], positive=False)
        rows.append(_row(objective, predictor, scene, "geomean_overhead_reduction",
                         _overhead_reduction(o_s, o_p, ones)[0], _overhead_reduction(o_s, o_p, w),
                         len(g), confidence, resampler))
        plotted = (g[cols["break_even_class"]] == "break_even").to_numpy()
        be = g[plotted]
        x = _validated(be, cols["break_even"], positive=False) if len(be) else np.empty(0)
        rows.append(_row(objective, predictor, scene, "break_even_mean",
                         weighted_mean(x, np.ones((1, len(be))))[0],
                         weighted_mean(x, w[:, plotted]), len(be), confidence, resampler))
    return pd.DataFrame(rows, columns=list(INTERVAL_COLUMNS))


def converged_intervals(speedups: pd.DataFrame, *, n_resamples: int = DEFAULT_RESAMPLES,
                        confidence: float = 0.95, random_state: int = 0,
                        column: str = "speedup") -> pd.DataFrame:
    """Intervals of the Fig. 4 summaries (:data:`CONVERGED_STATISTICS`) per objective and
    scene (and pooled), from ``converged_speedups.csv`` (one row per scene, camera,
    objective; no splits: cameras are resampled within scenes).  ``column``: the speedup
    column (``speedup_single`` for the single-measurement values of a confirmed table).
    ``predictor`` is empty."""
    confidence = _check_confidence(confidence)
    contracts.require(speedups, ["scene", "camera", "objective", column], "converged-speedups")
    s = speedups.copy()
    s["scene"] = s["scene"].astype(str)
    resampler = Resampler(s, None, n_resamples=n_resamples, random_state=random_state)
    rows = []
    for (objective, scene), g in _scene_groups(s, ["objective"]):
        x = _validated(g, column, positive=True)
        w = resampler.weights(g)
        ones = np.ones((1, len(g)), dtype=np.int64)
        for statistic, function in (("median_speedup", weighted_median),
                                    ("geomean_speedup", weighted_geometric_mean)):
            rows.append(_row(objective, "", scene, statistic, function(x, ones)[0],
                             function(x, w), len(g), confidence, resampler))
    return pd.DataFrame(rows, columns=list(INTERVAL_COLUMNS))


def interval_overlap(a: pd.DataFrame, b: pd.DataFrame) -> pd.DataFrame:
    """Two runs' interval tables side by side (``_a``, ``_b``) per objective, predictor,
    scene and statistic, with ``overlap`` (the intervals share a point; the issue's target
    for two runs of one profile) and ``estimate_ratio`` (b / a).  A row in one table only
    has ``overlap`` False."""
    key = ["objective", "predictor", "scene", "statistic"]
    for name, t in (("first", a), ("second", b)):
        contracts.require(t, [*key, "estimate", "low", "high"], f"{name} interval")
    out = a.loc[:, [*key, "estimate", "low", "high"]].merge(
        b.loc[:, [*key, "estimate", "low", "high"]], on=key, how="outer",
        suffixes=("_a", "_b"), validate="one_to_one")
    with np.errstate(invalid="ignore", divide="ignore"):
        out["overlap"] = (out["low_a"] <= out["high_b"]) & (out["low_b"] <= out["high_a"])
        out["estimate_ratio"] = out["estimate_b"] / out["estimate_a"]
    return out.sort_values(key, kind="mergesort").reset_index(drop=True)


# -- the verdict ----------------------------------------------------------------------------
def _number(v: float, percent: bool) -> str:
    return f"{100 * v:.1f}%" if percent else f"{v:.3g}"


def paper_verdict(estimate: float, low: float, high: float, paper_value, *, bound: str = "=",
                  what: str = "", percent: bool = False, confidence: float = 0.95,
                  fmt: Callable[[float], str] | None = None) -> dict:
    """Whether the paper's value lies outside our interval, and the one-sentence verdict.

    ``bound`` as :class:`bvhtune.plots.paper.PaperNumber`: ``"="`` (a value), ``">"`` (the
    paper says above it), ``"<="`` (at most it) or ``"range"`` (``paper_value`` = (low,
    high)).  The paper agrees when its claim is compatible with some value in our interval:
    ``=``: low ≤ v ≤ high; ``>``: high > v; ``<=``: low ≤ v; ``range``: the two ranges
    overlap.  Returns ``{"outside", "direction"`` (``"above"``/``"below"``/``""``: where
    ours lies relative to the paper's)``, "mark"`` (:data:`OUTSIDE_MARK` or ``""``)``,
    "sentence"}``; the sentence ends "agrees with the paper within its interval." or "is
    above/below the paper's X.".
    """
    f = fmt or (lambda v: _number(v, percent))
    if not all(np.isfinite([estimate, low, high])):
        return {"outside": False, "direction": "", "mark": "",
                "sentence": f"{what + ': ' if what else ''}no interval (not enough values)."}
    if bound == "range":
        p_low, p_high = (float(v) for v in paper_value)
        paper = f"{f(p_low)}–{f(p_high)}"
        direction = "above" if low > p_high else "below" if high < p_low else ""
    elif bound in ("=", ">", "<="):
        v = float(paper_value)
        paper = {"=": f(v), ">": f"> {f(v)}", "<=": f"≤ {f(v)}"}[bound]
        above = low > v if bound in ("=", "<=") else False
        below = high < v if bound == "=" else high <= v if bound == ">" else False
        direction = "above" if above else "below" if below else ""
    else:
        raise ValueError(f"bound must be '=', '>', '<=' or 'range', got {bound!r}")
    ours = f"{f(estimate)} ({100 * confidence:.0f}% interval {f(low)}–{f(high)})"
    head = f"{what}: ours {ours}" if what else f"Ours {ours}"
    if direction:
        sentence = f"{head} is {direction} the paper's {paper}."
    else:
        sentence = f"{head} agrees with the paper within its interval (paper: {paper})."
    return {"outside": bool(direction), "direction": direction,
            "mark": OUTSIDE_MARK if direction else "", "sentence": sentence}
