"""Sobol indices of the Table 1 parameters on a random-forest surrogate (issue 18).

Morris screening (:mod:`bvhtune.tune.sensitivity`) ranks parameters from a few dozen
measurements; variance-based (Sobol) indices need tens of thousands of evaluations, far
more than can be measured.  They are estimated here on a **surrogate**: a scikit-learn
:class:`~sklearn.ensemble.RandomForestRegressor` fitted to every measured sample of a
scene (the baselines' trace rows, and the Morris samples if given), then evaluated on
SALib's Saltelli/Sobol design (``SALib.sample.sobol``, ``SALib.analyze.sobol``).

Decisions (docs/sensitivity.md):

* **Inputs**: the unit-cube coordinates of the canonical configuration
  (:func:`~bvhtune.tune.space.encode`) plus the camera's index on the path.  The design's
  points are *snapped* (decoded, canonicalised and encoded again) before the surrogate sees
  them, so it is only asked about configurations that exist, and parameters canonicalised
  away (Morton's ``sahBlockSize``, ``travcost``, ``intcost``) have no effect there either.
* **Target**: the natural logarithm of the objective value.  The objectives are positive
  and parameters act multiplicatively (a configuration is "1.3 times faster"; the paper's
  metrics are ratios and geometric means), so the variance decomposed is that of the
  log-speedup, and one camera being slower overall is an additive shift, not an
  interaction.  ``target="value"`` decomposes the raw value instead.
* **Samples**: one per (camera, canonical configuration): searches repeat configurations
  (cache hits, the converged tail) and both objectives' searches share measurements;
  duplicates would weigh the optimum and leak between the folds of the R² estimate.
  Repeated measurements of one configuration (``remeasure_repeats``) are averaged.  An
  infeasible configuration is valued as the recommended configuration's measurement on
  that camera (the fallback frame, as in :mod:`bvhtune.evaluate.metrics`).
* **Quality of the surrogate**: the R² of out-of-fold predictions of a shuffled
  ``folds``-fold cross-validation, on the target's scale.  Indices of a surrogate with
  ``r2 < r2_threshold`` (default 0.5: it explains less than half the variance) are kept
  but marked ``reliable = False``.
* **Where along the path**: indices are computed at named cameras (``start``, ``middle``,
  ``end``: the surrogate with the camera fixed) and over the whole path (``position =
  "path"``: the camera is a twelfth Sobol input, uniform over the scene's cameras, reported as parameter ``camera``; its total-order index minus its first-order
  index is the share of the variance that comes from parameters acting differently at
  different viewpoints).
* **Interactions**: SALib's second-order indices S2 of every pair (with their bootstrap
  confidence) on the same design; :func:`top_pairs` ranks them.  The surrogate's own
  pairwise effect would need a second estimator; S2 comes with the design at no extra
  model evaluations beyond ``N (2 d + 2)``.
* **The parameters that matter** (:func:`top_sets`): the fewest parameters, by decreasing
  total-order index, whose total-order indices sum to ``share`` (90%) of the sum over all
  parameters (total-order indices overlap when parameters interact, so their sum exceeds
  1; normalising by the sum keeps "90% of the total-order variance" well defined).
"""

from __future__ import annotations

import functools
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np
import pandas as pd
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import sobol as sobol_sample
from sklearn.ensemble import RandomForestRegressor
from sklearn.metrics import r2_score
from sklearn.model_selection import KFold, cross_val_predict

from bvhtune.bvh.config import PARAMETER_NAMES, PARAMETERS, RECOMMENDED, BuildConfig
from bvhtune.evaluate.protocol import objective_values
from bvhtune.tune.space import (COST_GRID, DIMENSION, MORTON_UNUSED, config_key, encode,
                                 parameter_values)

__all__ = [
    "DEFAULT_BASE_SAMPLES",
    "DEFAULT_R2_THRESHOLD",
    "DEFAULT_SHARE",
    "INDEX_COLUMNS",
    "PAIR_COLUMNS",
    "SURROGATE_COLUMNS",
    "TOP_SET_COLUMNS",
    "SensitivityResult",
    "TARGETS",
    "fit_surrogate",
    "path_changes",
    "rank_parameters",
    "scene_sensitivity",
    "snap_points",
    "sobol_on_model",
    "summary_lines",
    "surrogate_samples",
    "top_pairs",
    "top_sets",
]

#: Saltelli base sample N (a power of two): N (2 d + 2) model evaluations per analysis
DEFAULT_BASE_SAMPLES = 1024
#: below this held-out R² the surrogate's indices are marked unreliable
DEFAULT_R2_THRESHOLD = 0.5
#: the parameters carrying this share of the total-order variance "matter" (issue 18)
DEFAULT_SHARE = 0.9
#: what the surrogate learns: ``log`` the log of the value, ``value`` the value itself,
#: ``gain`` the log of min(value / recommended value, 1) on the sample's camera (the
#: improvement over Embree's recommended configuration, zero where there is none)
TARGETS = ("log", "value", "gain")
#: the whole path: the camera is a Sobol input
PATH = "path"
CAMERA = "camera"

INDEX_COLUMNS = ("scene", "objective", "position", "camera", "parameter", "S1", "S1_conf",
                 "ST", "ST_conf", "r2", "reliable", "n_samples", "target")
#: ``significant``: S2 above its bootstrap confidence half-width (S2 is a noisy estimate:
#: a difference of indices, unlike S1 and ST)
PAIR_COLUMNS = ("scene", "objective", "position", "camera", "parameter_1", "parameter_2",
                "S2", "S2_conf", "significant", "r2", "reliable")
TOP_SET_COLUMNS = ("scene", "objective", "position", "camera", "parameters", "size",
                   "share", "r2", "reliable")
#: the surrogates themselves: one row per scene and objective
SURROGATE_COLUMNS = ("scene", "objective", "n_samples", "n_cameras", "n_infeasible", "r2",
                     "reliable", "target")


# -- generic: a model on the unit cube ------------------------------------------------------
def fit_surrogate(X: np.ndarray, y: np.ndarray, *, seed: int = 0, n_estimators: int = 100,
                  min_samples_leaf: int = 1, folds: int = 5, n_jobs: int | None = 1):
    """A random forest on ``(X, y)`` and its held-out R² (out-of-fold predictions of a
    shuffled ``folds``-fold cross-validation, seeded).  Returns ``(model, r2)``; the model
    is refitted on all samples."""
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if X.ndim != 2 or len(X) != len(y):
        raise ValueError(f"the surrogate needs X (n, d) and y (n,), got {X.shape} and {y.shape}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y))):
        raise ValueError("the surrogate's samples have NaN or infinite entries")
    if len(y) < 2 * folds:
        raise ValueError(f"the surrogate needs at least {2 * folds} samples for its "
                         f"{folds}-fold R², got {len(y)}")
    model = RandomForestRegressor(n_estimators=n_estimators, min_samples_leaf=min_samples_leaf,
                                  random_state=seed, n_jobs=n_jobs)
    predicted = cross_val_predict(model, X, y,
                                  cv=KFold(folds, shuffle=True, random_state=seed))
    r2 = float(r2_score(y, predicted)) if np.ptp(y) > 0 else float("nan")
    model.fit(X, y)
    return model, r2


def sobol_on_model(predict, names: Sequence[str], *, base_samples: int = DEFAULT_BASE_SAMPLES,
                   seed: int = 0, transform=None, second_order: bool = True,
                   bounds: Sequence[Sequence[float]] | None = None,
                   num_resamples: int = 100, conf_level: float = 0.95):
    """First-, total- and (optionally) second-order Sobol indices of ``predict`` on the box
    ``bounds`` (default the unit cube), through SALib's Saltelli/Sobol sampler and analyser.

    ``transform(points) -> inputs`` maps the design's points to what ``predict`` takes
    (e.g. snapping to canonical configurations and appending the camera).  Returns
    ``(indices, pairs)``: ``indices`` with ``parameter, S1, S1_conf, ST, ST_conf``,
    ``pairs`` with ``parameter_1, parameter_2, S2, S2_conf, significant`` (empty without
    second order).
    """
    names = list(names)
    if bounds is None:
        bounds = [[0.0, 1.0]] * len(names)
    problem = {"num_vars": len(names), "names": names, "bounds": [list(b) for b in bounds]}
    points = _saltelli(len(names), tuple(tuple(b) for b in problem["bounds"]), base_samples,
                       seed, second_order)
    inputs = points if transform is None else transform(points)
    y = np.asarray(predict(inputs), dtype=np.float64)
    if np.ptp(y) == 0:
        # a constant model (e.g. the gain target where nothing beats the recommended
        # configuration): no input carries variance; SALib would divide 0 by 0
        d = len(names)
        zero = np.zeros(d)
        result = {"S1": zero, "S1_conf": zero, "ST": zero, "ST_conf": zero,
                  "S2": np.zeros((d, d)), "S2_conf": np.zeros((d, d))}
    else:
        result = sobol_analyze.analyze(problem, y, calc_second_order=second_order,
                                       num_resamples=num_resamples, conf_level=conf_level,
                                       seed=_bootstrap_seed(seed))
    indices = pd.DataFrame({"parameter": names, "S1": result["S1"],
                            "S1_conf": result["S1_conf"], "ST": result["ST"],
                            "ST_conf": result["ST_conf"]})
    pairs = []
    if second_order:
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                pairs.append({"parameter_1": names[i], "parameter_2": names[j],
                              "S2": float(result["S2"][i, j]),
                              "S2_conf": float(result["S2_conf"][i, j])})
    pairs = pd.DataFrame(pairs, columns=["parameter_1", "parameter_2", "S2", "S2_conf"])
    pairs["significant"] = pairs["S2"] > pairs["S2_conf"]
    return indices, pairs


def _bootstrap_seed(seed: int) -> int:
    """A non-zero seed derived from ``seed``: SALib 1.6's Sobol analyser tests ``if seed:``,
    so seed 0 would leave its bootstrap confidence intervals unseeded."""
    return int(np.random.SeedSequence(int(seed)).generate_state(1)[0]) or 1


@functools.lru_cache(maxsize=16)
def _saltelli(d: int, bounds: tuple, base_samples: int, seed: int, second_order: bool):
    problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [list(b) for b in bounds]}
    points = sobol_sample.sample(problem, base_samples, calc_second_order=second_order,
                                 seed=seed)
    points.setflags(write=False)  # shared between calls through the cache
    return points


def snap_points(points: np.ndarray) -> np.ndarray:
    """Each unit-cube point replaced by the encoding of its canonical configuration,
    ``encode(decode(u))`` row by row: the cell centre of every discrete parameter, costs
    on the 0.01 grid, ``minLeafSize`` repaired, Morton's unused parameters at their
    defaults.

    Vectorised (a Saltelli design has tens of thousands of points, and ``decode`` takes
    ~0.1 ms each); the rules are those of :mod:`bvhtune.tune.space`, and a test checks
    the result equals ``encode(decode(u))``.
    """
    u = np.clip(np.asarray(points, dtype=np.float64), 0.0, 1.0)
    if u.ndim != 2 or u.shape[1] != DIMENSION:
        raise ValueError(f"points of the tuning space have {DIMENSION} coordinates, got "
                         f"shape {u.shape}")
    out = np.empty_like(u)
    cells = {}
    for axis, spec in enumerate(PARAMETERS):
        if spec.kind == "real":
            steps = np.round((spec.low + u[:, axis] * (spec.high - spec.low)) / COST_GRID)
            out[:, axis] = (steps * COST_GRID - spec.low) / (spec.high - spec.low)
        else:
            k = len(parameter_values(spec))
            cells[spec.name] = np.minimum(np.floor(u[:, axis] * k), k - 1)
            out[:, axis] = (cells[spec.name] + 0.5) / k
    # minLeafSize > maxLeafSize is repaired by lowering minLeafSize (both cells are the
    # value minus one, on equally many cells)
    low, high = PARAMETER_NAMES.index("minLeafSize"), PARAMETER_NAMES.index("maxLeafSize")
    repair = cells["minLeafSize"] > cells["maxLeafSize"]
    out[repair, low] = out[repair, high]
    # Morton codes do not read these (§3.2): their defaults
    morton = cells["quality"] == 0
    default = encode(RECOMMENDED)
    for name in MORTON_UNUSED:
        axis = PARAMETER_NAMES.index(name)
        out[morton, axis] = default[axis]
    return out


# -- the scene's samples ---------------------------------------------------------------------
def surrogate_samples(samples: pd.DataFrame, objective: str) -> pd.DataFrame:
    """One row per (scene, camera, canonical configuration) of a table with the trace
    table's parameter and measurement columns (traces, Morris samples, or both
    concatenated): ``scene, camera, u_<name> ..., value, infeasible``.

    ``value`` is the objective's value, averaged over repeated measurements; an infeasible
    configuration takes the recommended configuration's value on that camera (found
    among the samples; a camera without it keeps its infeasible rows out), which is also
    given as ``recommended_value``.
    """
    needed = ["scene", "camera", *PARAMETER_NAMES, "feasible", "build_s", "render_s",
              "node_visits", "triangle_tests", "rays"]
    missing = [c for c in needed if c not in samples.columns]
    if missing:
        raise ValueError(f"the sample table lacks the column(s) {missing}")
    table = samples.loc[:, needed].copy()
    table["scene"] = table["scene"].astype(str)
    table["camera"] = table["camera"].astype(int)
    table["feasible"] = table["feasible"].astype(bool)
    table["value"] = objective_values(table, objective)
    configs = {}
    keys = []
    for row in table.loc[:, list(PARAMETER_NAMES)].itertuples(index=False):
        values = tuple(_plain(v) for v in row)
        if values not in configs:
            config = BuildConfig(**dict(zip(PARAMETER_NAMES, values)))
            configs[values] = (config_key(config), encode(config))
        keys.append(configs[values][0])
    table["config_key"] = keys
    points = {key: u for key, u in configs.values()}
    rec_key = config_key(RECOMMENDED)
    rec = (table[(table["config_key"] == rec_key) & table["feasible"]]
           .groupby(["scene", "camera"])["value"].mean())
    grouped = table.groupby(["scene", "camera", "config_key"], sort=True)
    out = grouped.agg(value=("value", "mean"), feasible=("feasible", "any")).reset_index()
    infeasible = ~out["feasible"] | ~np.isfinite(out["value"])
    fallback = [rec.get((s, c), np.nan) for s, c in zip(out["scene"], out["camera"])]
    out["value"] = np.where(infeasible, fallback, out["value"])
    out["infeasible"] = infeasible
    out["recommended_value"] = fallback
    out = out[np.isfinite(out["value"])].reset_index(drop=True)
    coords = np.stack([points[k] for k in out["config_key"]]) if len(out) else \
        np.empty((0, DIMENSION))
    for axis, name in enumerate(PARAMETER_NAMES):
        out[f"u_{name}"] = coords[:, axis]
    return out.drop(columns=["feasible"])


def _plain(value: Any) -> Any:
    return value.item() if hasattr(value, "item") else value


class SensitivityResult(NamedTuple):
    """What :func:`scene_sensitivity` returns: four tidy tables."""

    indices: pd.DataFrame     # INDEX_COLUMNS
    pairs: pd.DataFrame       # PAIR_COLUMNS
    top_sets: pd.DataFrame    # TOP_SET_COLUMNS
    surrogates: pd.DataFrame  # SURROGATE_COLUMNS


def scene_sensitivity(
    samples: pd.DataFrame,
    *,
    objectives: Sequence[str],
    positions: Mapping[str, int] | None = None,
    base_samples: int = DEFAULT_BASE_SAMPLES,
    seed: int = 0,
    r2_threshold: float = DEFAULT_R2_THRESHOLD,
    share: float = DEFAULT_SHARE,
    target: str = "log",
    n_estimators: int = 100,
    folds: int = 5,
    second_order: bool = True,
) -> SensitivityResult:
    """Sobol indices per scene and objective on a random forest fitted to ``samples``.

    ``samples``: rows with the trace table's parameter and measurement columns (the
    scene's traces, optionally concatenated with the Morris samples).  ``positions`` maps
    names to camera indices (e.g. :func:`bvhtune.tune.sensitivity.path_cameras`); the
    whole path (``position = "path"``, the camera a Sobol input) is always analysed.
    ``second_order=False`` skips S2 (``pairs`` comes back empty): the design shrinks from
    ``N (2 d + 2)`` to ``N (d + 2)`` points and the analysis skips the d² pair bootstraps,
    for a caller that reads only S1 and ST (the reduced searches' ranking).
    """
    if target not in TARGETS:
        raise ValueError(f"target must be one of {', '.join(TARGETS)}, got {target!r}")
    if not 0.0 < share <= 1.0:
        raise ValueError(f"share must be in (0, 1], got {share!r}")
    positions = dict(positions or {})
    parts: dict[str, list] = {"indices": [], "pairs": [], "surrogates": []}
    for objective in objectives:
        data = surrogate_samples(samples, objective)
        for scene, g in data.groupby("scene", sort=True):
            _scene_objective(parts, scene, objective, g, positions, base_samples, seed,
                             r2_threshold, target, n_estimators, folds, second_order)
    indices = pd.DataFrame(parts["indices"], columns=list(INDEX_COLUMNS))
    pairs = pd.DataFrame(parts["pairs"], columns=list(PAIR_COLUMNS))
    surrogates = pd.DataFrame(parts["surrogates"], columns=list(SURROGATE_COLUMNS))
    for table in (indices, pairs):
        table["camera"] = table["camera"].astype("Int64")
    return SensitivityResult(indices, pairs, top_sets(indices, share), surrogates)


def _scene_objective(parts, scene, objective, g, positions, base_samples, seed, r2_threshold,
                     target, n_estimators, folds, second_order=True) -> None:
    values = g["value"].to_numpy(dtype=np.float64)
    if target in ("log", "gain"):
        if np.any(values <= 0):
            raise ValueError(f"scene {scene!r}, objective {objective!r}: the {target} target "
                             f"needs positive values; use target='value'")
        values = np.log(values)
    if target == "gain":
        # only what beats the recommended configuration: a parameter that can only make
        # things worse (e.g. maxDepth too shallow) carries no variance here
        rec = g["recommended_value"].to_numpy(dtype=np.float64)
        keep = np.isfinite(rec) & (rec > 0)
        g, values, rec = g[keep], values[keep], rec[keep]
        values = np.minimum(values - np.log(rec), 0.0)
    cameras = np.sort(g["camera"].unique())
    X = np.column_stack([g[[f"u_{n}" for n in PARAMETER_NAMES]].to_numpy(np.float64),
                         g["camera"].to_numpy(np.float64)])
    model, r2 = fit_surrogate(X, values, seed=seed, n_estimators=n_estimators, folds=folds)
    reliable = bool(np.isfinite(r2) and r2 >= r2_threshold)
    parts["surrogates"].append({"scene": scene, "objective": objective, "n_samples": len(g),
                                "n_cameras": len(cameras),
                                "n_infeasible": int(g["infeasible"].sum()), "r2": r2,
                                "reliable": reliable, "target": target})
    common = {"scene": scene, "objective": objective, "r2": r2, "reliable": reliable}

    def at_camera(camera):
        def transform(points):
            return np.column_stack([snap_points(points), np.full(len(points), float(camera))])
        return transform

    def along_path(points):
        # the last design axis picks one of the scene's cameras (equal cells, as space.py)
        cell = np.minimum((points[:, -1] * len(cameras)).astype(int), len(cameras) - 1)
        return np.column_stack([snap_points(points[:, :-1]), cameras[cell].astype(np.float64)])

    analyses = [(PATH, None, [*PARAMETER_NAMES, CAMERA], along_path)]
    for name, camera in positions.items():
        if camera not in set(cameras.tolist()):
            raise ValueError(f"scene {scene!r}: camera {camera} ({name}) has no samples "
                             f"(the samples hold cameras {cameras.tolist()})")
        analyses.append((name, int(camera), list(PARAMETER_NAMES), at_camera(camera)))
    for position, camera, names, transform in analyses:
        indices, pairs = sobol_on_model(model.predict, names, base_samples=base_samples,
                                        seed=seed, transform=transform,
                                        second_order=second_order)
        where = {**common, "position": position, "camera": camera}
        for row in indices.to_dict("records"):
            parts["indices"].append({**where, **row, "n_samples": len(g), "target": target})
        for row in pairs.to_dict("records"):
            parts["pairs"].append({**where, **row})


# -- what the indices say ----------------------------------------------------------------------
def top_sets(indices: pd.DataFrame, share: float = DEFAULT_SHARE) -> pd.DataFrame:
    """Per scene, objective and position: the fewest Table 1 parameters, by decreasing
    total-order index, carrying ``share`` of the summed total-order indices (negative
    estimates count 0; the camera of the path analysis is not a parameter and left out).
    ``parameters`` is a comma-separated list in decreasing order of ``ST``."""
    rows = []
    keys = ["scene", "objective", "position", "camera"]
    for key, g in indices.groupby(keys, sort=True, dropna=False):
        g = g[g["parameter"].isin(PARAMETER_NAMES)]
        st = np.clip(np.nan_to_num(g["ST"].to_numpy(dtype=np.float64)), 0.0, None)
        order = sorted(range(len(g)), key=lambda i: (-st[i], PARAMETER_NAMES.index(
            g["parameter"].iloc[i])))
        total = st.sum()
        chosen, acc = [], 0.0
        for i in order:
            if total > 0 and acc >= share * total - 1e-12:
                break
            if total > 0 and st[i] == 0:
                break
            chosen.append(g["parameter"].iloc[i])
            acc += st[i]
        rows.append({**dict(zip(keys, key)), "parameters": ",".join(chosen),
                     "size": len(chosen), "share": acc / total if total > 0 else np.nan,
                     "r2": g["r2"].iloc[0], "reliable": bool(g["reliable"].iloc[0])})
    table = pd.DataFrame(rows, columns=list(TOP_SET_COLUMNS))
    table["camera"] = table["camera"].astype("Int64")
    return table


def rank_parameters(indices: pd.DataFrame, scene: str, objective: str,
                    position: str = PATH) -> list[str]:
    """The eleven Table 1 parameters of ``scene`` under ``objective`` in decreasing order
    of the total-order index at ``position`` (ties in Table 1 order): the top-k of a
    reduced search (:mod:`bvhtune.tune.reduced`)."""
    g = indices[(indices["scene"] == scene) & (indices["objective"] == objective)
                & (indices["position"] == position) & indices["parameter"].isin(PARAMETER_NAMES)]
    if len(g) != len(PARAMETER_NAMES):
        raise ValueError(f"no Sobol indices of all parameters for scene {scene!r}, "
                         f"objective {objective!r}, position {position!r}")
    st = dict(zip(g["parameter"], np.nan_to_num(g["ST"].to_numpy(np.float64), nan=0.0)))
    return sorted(PARAMETER_NAMES, key=lambda n: (-st[n], PARAMETER_NAMES.index(n)))


def top_pairs(pairs: pd.DataFrame, n: int = 3, position: str = PATH) -> pd.DataFrame:
    """The ``n`` pairs with the largest S2 per scene and objective at ``position``, among
    those whose S2 exceeds its confidence half-width (``significant``)."""
    g = pairs[(pairs["position"] == position) & pairs["significant"]]
    g = g.sort_values(["scene", "objective", "S2"], ascending=[True, True, False],
                      kind="mergesort")
    return g.groupby(["scene", "objective"], sort=True).head(n).reset_index(drop=True)


def path_changes(sets: pd.DataFrame) -> pd.DataFrame:
    """How the set of parameters that matter changes along the path, per scene and
    objective: the sets at each named position, the parameters in every one of them
    (``stable``), those only in some (``varying``), and ``changes`` (True when the sets at
    the positions differ)."""
    rows = []
    named = sets[sets["position"] != PATH]
    for (scene, objective), g in named.groupby(["scene", "objective"], sort=True):
        g = g.sort_values("camera", kind="stable")
        members = [set(filter(None, p.split(","))) for p in g["parameters"]]
        stable = set.intersection(*members) if members else set()
        varying = set.union(*members) - stable if members else set()
        row = {"scene": scene, "objective": objective,
               "stable": ",".join(n for n in PARAMETER_NAMES if n in stable),
               "varying": ",".join(n for n in PARAMETER_NAMES if n in varying),
               "changes": bool(varying), "reliable": bool(g["reliable"].all())}
        for position, parameters in zip(g["position"], g["parameters"]):
            row[f"set_{position}"] = parameters
        rows.append(row)
    return pd.DataFrame(rows)


def summary_lines(sets: pd.DataFrame) -> list[str]:
    """Markdown bullet lines for ``summary.md``: per scene and objective, the parameters
    carrying the share of the total-order variance over the whole path, and how the set
    changes from the start to the end of the path."""
    lines = []
    changes = path_changes(sets).set_index(["scene", "objective"]) if \
        (sets["position"] != PATH).any() else None
    for row in sets[sets["position"] == PATH].itertuples(index=False):
        mark = "" if row.reliable else f" (surrogate R² {row.r2:.2f}: unreliable)"
        text = (f"- {row.scene}, {row.objective}: {row.parameters.replace(',', ', ') or 'none'}"
                f"{mark}")
        if changes is not None and (row.scene, row.objective) in changes.index:
            c = changes.loc[(row.scene, row.objective)]
            steps = [f"{p[4:]} {{{c[p].replace(',', ', ')}}}" for p in c.index
                     if str(p).startswith("set_") and isinstance(c[p], str)]
            if c["changes"]:
                text += (f"; along the path {' → '.join(steps)} (always "
                         f"{c['stable'].replace(',', ', ') or 'none'}; varying "
                         f"{c['varying'].replace(',', ', ')})")
            else:
                text += "; the same set at every position along the path"
        lines.append(text)
    return lines


# -- the RBF predictor on the reduced action space ---------------------------------------------
#: columns of :func:`reduced_rbf_predictions` (besides the 11 parameters)
RBF_PREDICTION_COLUMNS = ("scene", "camera", "objective", "k", "parameters", "predictor",
                          "config_key", "feasible", "build_s", "render_s", "node_visits",
                          "triangle_tests", "rays", "value")


def reduced_rbf_predictions(traces: pd.DataFrame, ranking: Mapping[str, Sequence[str]],
                            ks: Sequence[int], cameras: Sequence[int], measure,
                            rbf_params: Mapping[str, Any] | None = None,
                            start: BuildConfig = RECOMMENDED, seed: int = 0,
                            predictor: str = "rbf_reduced") -> pd.DataFrame:
    """The RBF predictor (§4.2) trained and queried on each reduced action space of one scene.

    For every objective of ``ranking`` (objective -> the parameters in decreasing order of
    importance) and every k of ``ks``, an :class:`~bvhtune.predict.rbf.RBFGreedyGQ` with
    ``action_mask`` = the top k and ``fixed_action`` = the encoding of ``start`` learns from
    the scene's trace rows of every camera but ``cameras`` (the queried ones, left out as
    the ranking leaves them out), with the best configurations of those searches as its
    candidates, as the evaluation does (:mod:`bvhtune.evaluate.protocol`); it is queried at
    each camera of ``cameras`` (its state: the ``norm_`` indicators of the traces) and its
    configuration measured with ``measure(camera, config)`` (a cached measurement result:
    ``feasible``, ``measurement``).  k = 11 is the unmasked model.  Returns one row per
    camera, objective and k (:data:`RBF_PREDICTION_COLUMNS` and the parameters).
    """
    from bvhtune.evaluate.protocol import best_configurations, state_columns
    from bvhtune.predict.rbf import RBFGreedyGQ
    from bvhtune.tune.objectives import OBJECTIVES

    states = state_columns()
    held = set(int(c) for c in cameras)
    fixed = encode(start)
    rows = []
    for objective, ranked in ranking.items():
        t = traces[traces["objective"] == objective]
        train = t[~t["camera"].isin(held)]
        values = objective_values(train, objective)
        ok = np.isfinite(values) & (values > 0)
        if not ok.any():
            raise ValueError(f"objective {objective!r}: no feasible trace row outside the "
                             f"cameras {sorted(held)} to train the RBF model on")
        actions = np.stack([encode(_config(r)) for r in
                            train.loc[ok, list(PARAMETER_NAMES)].itertuples(index=False)])
        X = np.hstack([train.loc[ok, states].to_numpy(np.float64), actions])
        best = best_configurations(train, objective)
        candidates = np.stack([encode(_config(r)) for r in
                               best.loc[:, list(PARAMETER_NAMES)].itertuples(index=False)])
        for k in ks:
            free = list(ranked)[:int(k)]
            mask = np.array([n in free for n in PARAMETER_NAMES])
            model = RBFGreedyGQ(**dict(rbf_params or {}), random_state=seed,
                                action_mask=mask, fixed_action=fixed).fit(X, values[ok],
                                                                          candidates)
            for camera in sorted(held):
                state = t.loc[t["camera"] == camera, states]
                if state.empty:
                    raise ValueError(f"objective {objective!r}: camera {camera} has no trace "
                                     f"rows (its state)")
                config = _decode_canonical(model.predict(state.iloc[:1].to_numpy(np.float64))[0])
                result = measure(camera, config)
                m = result.measurement if result.feasible else None
                value = float(OBJECTIVES[objective](m)) if m is not None else np.nan
                rows.append({"scene": str(t["scene"].iloc[0]), "camera": int(camera),
                             "objective": objective, "k": int(k),
                             "parameters": ",".join(n for n in PARAMETER_NAMES if n in free),
                             "predictor": predictor, "config_key": config_key(config),
                             **config.to_dict(), "feasible": bool(result.feasible),
                             **{c: (m[c] if m is not None else np.nan) for c in
                                ("build_s", "render_s", "node_visits", "triangle_tests",
                                 "rays")},
                             "value": value})
    columns = [*RBF_PREDICTION_COLUMNS[:7], *PARAMETER_NAMES, *RBF_PREDICTION_COLUMNS[7:]]
    return pd.DataFrame(rows, columns=columns)


def _config(row) -> BuildConfig:
    return BuildConfig(**{n: _plain(v) for n, v in zip(PARAMETER_NAMES, row)})


def _decode_canonical(u: np.ndarray) -> BuildConfig:
    from bvhtune.tune.space import canonicalise, decode

    return canonicalise(decode(u))
