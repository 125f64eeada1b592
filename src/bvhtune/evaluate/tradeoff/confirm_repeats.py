"""Study 4, continued: what a confirmation repeat is worth, and what the frame size changes.

The confirmation stage (:mod:`bvhtune.evaluate.confirm`) measures each configuration R
times (``confirm.repeats``).  Two trades decide R and the frame size; both are measured
here from real measurements, not assumed:

**Repeats** (:func:`repeats_trade`).  From the raw repeats of one confirmation with
``max(R)`` repeats (e.g. 9), a confirmation with R ∈ {1, 3, 5, 9} is its first R rounds
(the plan measures every configuration once per round in a fresh random order, so the
first R rounds are what an R-repeat confirmation run at that time would have measured;
the prefix convention of :mod:`bvhtune.evaluate.tradeoff.repeats`).  Per R and objective:

* ``cost_s`` — the confirmation's cost: the measured seconds of the builds and frames of
  the first R rounds (every repeat builds and renders, whatever the objective);
  ``relative_cost`` against the smallest R;
* ``median_relative_width`` — the precision of one confirmed value: for every measured
  configuration, the standard error of the median of R repeats, over the configuration's
  own distribution of repeats (an m-out-of-n bootstrap: R draws with replacement from its
  ``max(R)`` repeats), as the normal interval's width 2·z·SE at ``confidence`` relative to
  the median; the median of those widths over the configurations.  A standard error, not
  the bootstrap medians' percentiles: with ``max(R)`` = 9 repeats the medians of R draws
  take only the 9 measured values, and their 2.5% and 97.5% points are the smallest and
  the largest repeat at R = 1 and at R = 3 alike (the median of 3 draws is the smallest
  repeat with probability 3.4% > 2.5%), so a percentile width would show R = 3 buying
  nothing over R = 1 whatever the measurements;
* with ``headline`` — the interval width of every headline number when the metrics are
  computed from the R-repeat confirmation (:func:`headline_widths`); the caller passes
  the function from confirmed medians to intervals (phase 2: confirmed metrics and
  :func:`bvhtune.evaluate.intervals.predictor_intervals`).

With ``render_cost`` every repeat is equal: every width is 0 and the headline intervals do
not change with R.

**Frame size** (:func:`frame_size_agreement`).  The default profile renders 64×48 px, the
paper 128×128 (§3.3).  On a few cameras, the search's top-k distinct configurations
(:func:`bvhtune.evaluate.tradeoff.repeats.top_configurations`) are confirmed at each size
(R repeats, interleaved, one session per size), and Kendall's τ-b
(:func:`scipy.stats.kendalltau`) compares their rankings: 1 = the small frame ranks them
as the large one, ≈ 0 = the rankings are unrelated.
"""

from __future__ import annotations

import itertools
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd
from scipy.stats import kendalltau, norm

from bvhtune import contracts
from bvhtune.bvh.config import PARAMETER_NAMES
from bvhtune.evaluate.confirm import (
    NO_SPLIT,
    RAW_COLUMNS,
    confirm,
    confirmed_medians,
    normalise_candidates,
)
from bvhtune.evaluate.tradeoff.common import check_positive_ints
from bvhtune.evaluate.tradeoff.repeats import top_configurations
from bvhtune.tune.objectives import objective_value

__all__ = ["AGREEMENT_COLUMNS", "TRADE_COLUMNS", "TRADE_REPEATS", "frame_size_agreement",
           "headline_widths", "prefix_rounds", "repeats_trade"]

#: the issue's repeat counts
TRADE_REPEATS = (1, 3, 5, 9)

#: one row per objective and R
TRADE_COLUMNS = ("objective", "repeats", "configurations", "measurements", "cost_s",
                 "relative_cost", "median_relative_width", "confidence")

#: one row per camera, objective and pair of frame sizes
AGREEMENT_COLUMNS = ("scene", "camera", "objective", "size_a", "size_b", "configurations",
                     "kendall_tau", "same_best", "tau_a_vs_search", "tau_b_vs_search")


def _available_rounds(raw: pd.DataFrame) -> int:
    contracts.require(raw, RAW_COLUMNS, "raw confirmation")
    return int(raw["round"].max()) + 1 if len(raw) else 0


def prefix_rounds(raw: pd.DataFrame, repeats: int) -> pd.DataFrame:
    """The raw repeats of the first ``repeats`` rounds (an R-repeat confirmation)."""
    available = _available_rounds(raw)
    if repeats > available:
        raise ValueError(f"{repeats} repeats asked for; the confirmation measured {available}")
    return raw[raw["round"].astype(int) < repeats].reset_index(drop=True)


def _relative_width(values: np.ndarray, r: int, rng: np.random.Generator, n: int,
                    z: float) -> float:
    """2·z·SE of the median of ``r`` repeats drawn from ``values``, over their median."""
    if values.size == 0:
        return np.nan
    centre = float(np.median(values))
    if not centre > 0:
        return np.nan
    if np.ptp(values) == 0:
        return 0.0  # every repeat equal (render_cost): exactly no spread, not rounding's
    draws = rng.choice(values, size=(n, r), replace=True)
    return float(2.0 * z * np.median(draws, axis=1).std() / centre)


def repeats_trade(raw: pd.DataFrame, objectives: Sequence[str],
                  repeats: Sequence[int] = TRADE_REPEATS, *, n_resamples: int = 1000,
                  confidence: float = 0.95, random_state: int = 0) -> pd.DataFrame:
    """The cost and the precision of a confirmation per R (module docstring);
    :data:`TRADE_COLUMNS`.  ``raw``: a confirmation's raw repeats with ``max(repeats)``
    rounds."""
    repeats = check_positive_ints(repeats, "repeats")
    available = _available_rounds(raw)
    if repeats[-1] > available:
        raise ValueError(f"{repeats[-1]} repeats asked for; the confirmation measured {available}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie strictly between 0 and 1, got {confidence!r}")
    z = float(norm.ppf(0.5 + confidence / 2.0))
    ok = raw[raw["feasible"].astype(bool)]
    units = {k: g.sort_values("round") for k, g in
             ok.groupby(["scene", "camera", "config_key"], sort=True)}
    rows = []
    base_cost = None
    for r in repeats:
        part = ok[ok["round"].astype(int) < r]
        cost = float((part["build_s"] + part["render_s"]).sum())
        base_cost = cost if base_cost is None else base_cost
        for objective in objectives:
            # one stream per (R, objective), so adding an objective changes no other row
            rng = np.random.default_rng(np.random.SeedSequence(
                int(random_state), spawn_key=(r, sum(map(ord, objective)))))
            widths = []
            for g in units.values():
                values = np.array([objective_value(objective, x) for x in g.to_dict("records")])
                widths.append(_relative_width(values, r, rng, n_resamples, z))
            rows.append({"objective": objective, "repeats": r, "configurations": len(units),
                         "measurements": int(len(part)), "cost_s": cost,
                         "relative_cost": cost / base_cost if base_cost > 0 else np.nan,
                         "median_relative_width": float(np.nanmedian(widths)) if widths
                         else np.nan, "confidence": confidence})
    return pd.DataFrame(rows, columns=list(TRADE_COLUMNS))


def headline_widths(raw: pd.DataFrame, candidates: pd.DataFrame,
                    headline: Callable[[pd.DataFrame], pd.DataFrame],
                    repeats: Sequence[int] = TRADE_REPEATS) -> pd.DataFrame:
    """For every R: ``headline(medians)`` of the R-repeat confirmation (a table with
    ``low`` and ``high``, e.g. :data:`bvhtune.evaluate.intervals.INTERVAL_COLUMNS`), with
    ``repeats`` and ``width = high - low`` added."""
    repeats = check_positive_ints(repeats, "repeats")
    parts = []
    for r in repeats:
        table = headline(confirmed_medians(candidates, prefix_rounds(raw, r))).copy()
        contracts.require(table, ("low", "high"), "headline function's")
        table.insert(0, "repeats", r)
        table["width"] = table["high"] - table["low"]
        parts.append(table)
    return pd.concat(parts, ignore_index=True)


def _size(session) -> str:
    return f"{int(session.width)}x{int(session.height)}"


def _tau(a, b) -> float:
    if len(a) < 2:
        return float("nan")
    return float(kendalltau(a, b).statistic)


def frame_size_agreement(traces: pd.DataFrame, sessions: Sequence[Any], cameras: Sequence[Any],
                         camera_ids: Sequence[int], *, objectives: Sequence[str],
                         top_k: int = 5, repeats: int = 3, seed: int = 0
                         ) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Rankings of the search's top-k configurations at several frame sizes (module
    docstring): ``(raw, medians, agreement)``.

    ``sessions``: one :class:`~bvhtune.render.session.RenderSession` per frame size, all of
    one scene (render settings besides the size equal to the baseline's); ``cameras``: the
    scene's camera table; ``camera_ids``: the cameras compared.  ``raw`` and ``medians`` are
    the confirmations' tables with a ``size`` column (``"<width>x<height>"``, labels
    ``rank<k>``); ``agreement`` has :data:`AGREEMENT_COLUMNS`, one row per camera,
    objective and pair of sizes.  Each size is confirmed in its own interleaved job, so a
    drift between the two jobs moves one size's values alike and leaves its ranking.
    """
    if len(sessions) < 2:
        raise ValueError("frame-size agreement needs sessions of at least two frame sizes")
    names = {str(s.scene.name) for s in sessions}
    if len(names) != 1:
        raise ValueError(f"the sessions render different scenes: {sorted(names)}")
    scene = names.pop()
    top_k = check_positive_ints([top_k], "top k")[0]
    repeats = check_positive_ints([repeats], "repeats")[0]
    rows, search_values = [], {}
    for camera in sorted({int(c) for c in camera_ids}):
        for objective in objectives:
            top = top_configurations(traces, scene, camera, objective, top_k)
            for t in top.to_dict("records"):
                rows.append({"scene": scene, "camera": camera, "objective": objective,
                             "label": f"rank{int(t['rank'])}", "split": NO_SPLIT,
                             **{n: t[n] for n in PARAMETER_NAMES}})
                search_values[(camera, objective, f"rank{int(t['rank'])}")] = t["search_value"]
    candidates = normalise_candidates(pd.DataFrame(rows))
    raws, medians = [], []
    for session in sessions:
        result = confirm(session, cameras, candidates, repeats=repeats, seed=seed)
        raws.append(result.raw.assign(size=_size(session)))
        medians.append(result.medians.assign(size=_size(session)))
    raw, med = pd.concat(raws, ignore_index=True), pd.concat(medians, ignore_index=True)
    med["rank"] = med["label"].str.slice(4).astype(int)
    sizes = [_size(s) for s in sessions]
    out = []
    for (camera, objective), g in med.groupby(["camera", "objective"], sort=True):
        by_size = {size: h.sort_values("rank") for size, h in g.groupby("size")}
        for a, b in itertools.combinations(sizes, 2):
            va = by_size[a]["confirmed_value"].to_numpy(dtype=np.float64)
            vb = by_size[b]["confirmed_value"].to_numpy(dtype=np.float64)
            ranks = by_size[a]["rank"].tolist()
            searched = np.array([search_values[(camera, objective, f"rank{k}")] for k in ranks])
            out.append({"scene": scene, "camera": int(camera), "objective": objective,
                        "size_a": a, "size_b": b, "configurations": len(va),
                        "kendall_tau": _tau(va, vb),
                        "same_best": bool(np.argmin(va) == np.argmin(vb)),
                        "tau_a_vs_search": _tau(va, searched),
                        "tau_b_vs_search": _tau(vb, searched)})
    return raw, med, pd.DataFrame(out, columns=list(AGREEMENT_COLUMNS))
