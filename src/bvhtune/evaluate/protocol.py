"""The evaluation protocol of §5.2.1: 80/20 splits, pooled training, measured predictions.

"From the baseline data we randomly pick 80 camera positions for training, and the
remaining 20 for validation for each scene.  We repeat the training and verification
process 15 times" (§5.2.1).  For every split and objective:

* the **nearest-neighbour table** (§4.1) maps the state of every training camera of every
  scene (pooled: 80 × 7 entries) to the best configuration its search found;
* the **RBF model** (§4.2) learns from every feasible search sample of the training cameras
  (80 × 80 × 7), with the rewards the inverse of the objective value; its candidates are the
  training searches' best configurations (§5.2.2: "only those the Nelder-Mead algorithm
  deemed locally optimal are considered by the predictor");
* the **ridge oracle** (same features, least squares) is fitted on the same samples, and how
  often it picks the RBF model's arg-max on the validation states is recorded;
* every validation camera gets one prediction per predictor, and the predicted
  configuration is **measured on that camera** with the baseline's protocol (build + one
  frame).  A configuration some search already measured for that camera (under any
  objective: one measurement serves every objective) is taken from the traces at no cost;
  anything else goes to ``measure`` (by default the measurement cache and a
  :class:`~bvhtune.render.session.RenderSession`, see :mod:`bvhtune.evaluate.measure`).

Input is the tidy trace table of docs/ARCHITECTURE.md (one row per search iteration) and
the recommended-configuration table (``iteration = -1``).  Output are tidy tables, one row
per (scene, split, camera, objective, predictor), which :mod:`bvhtune.evaluate.metrics`
reads.  Infeasible search samples (no runtime) are not learned from.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from bvhtune import contracts
from bvhtune.bvh.config import PARAMETER_NAMES, BuildConfig
from bvhtune.bvh.errors import EmbreeBuildError
from bvhtune.tune.objectives import OBJECTIVES
from bvhtune.tune.space import canonicalise, config_key, encode

__all__ = [
    "MEASUREMENT_COLUMNS",
    "PREDICTORS",
    "EvaluationResult",
    "Measure",
    "best_configurations",
    "load_traces",
    "make_splits",
    "objective_values",
    "restate",
    "run_protocol",
    "state_columns",
]

#: the predictors the protocol evaluates (§4.1, §4.2)
PREDICTORS = ("nearest", "rbf")

#: what one measurement holds (build + one frame, §5.2.1): bvhtune.contracts
MEASUREMENT_COLUMNS = contracts.MEASUREMENT_COLUMNS

#: validation states timed for the per-query time of the models table
_TIMED_QUERIES = 20

#: a measurement function: (scene, camera, config) -> Measurement-like object or mapping
#: with the fields of MEASUREMENT_COLUMNS except ``feasible``; raises EmbreeBuildError
#: when the configuration cannot be built
Measure = Callable[[str, int, BuildConfig], Any]


def load_traces(sources) -> tuple[pd.DataFrame, pd.DataFrame, list]:
    """(traces, recommended, trace file paths) from trace files (or the trace files below
    directories among ``sources``; :func:`bvhtune.tune.store.iter_trace_files`).

    Uses the tuning stage's readers (:func:`bvhtune.tune.baseline.trace_tables`), so a
    truncated or wrong-schema trace file is reported by name.
    """
    from bvhtune.tune.baseline import trace_tables
    from bvhtune.tune.store import iter_trace_files

    paths = iter_trace_files(sources)
    traces, recommended = trace_tables(paths)
    return traces, recommended, paths


def state_columns() -> list[str]:
    """The normalised indicator columns (``norm_<name>``, Table 2 order): the state."""
    from bvhtune.scene.indicators import INDICATOR_NAMES

    return [f"norm_{name}" for name in INDICATOR_NAMES]


def restate(traces: pd.DataFrame, indicators: pd.DataFrame,
            camera_normalisation: str | None = None) -> tuple[pd.DataFrame, str]:
    """``traces`` with their states (``norm_<name>``) taken from the indicator tables.

    ``indicators`` are the indicators stage's tables (:func:`bvhtune.scene.indicators.
    indicator_table`) of every scene with a ``scene`` column.  With ``camera_normalisation``
    None the tables' own normalised columns are used (the profile's normalisation, which
    every table must share); otherwise the raw indicators are normalised again with that
    reading (:data:`bvhtune.scene.indicators.CAMERA_NORMALISATIONS`).  Every searched
    camera must have a row whose raw indicators equal those its trace recorded, so a stale
    table is an error naming the scene, camera and indicator.  Returns (traces, the
    normalisation used).
    """
    from bvhtune.scene.indicators import BOUNDS_NAMES, INDICATOR_NAMES, normalise_indicators

    contracts.require(indicators, ["scene", "camera", "camera_normalisation", *INDICATOR_NAMES,
                                   *state_columns()], "indicator")
    table = indicators.copy()
    table["scene"] = table["scene"].astype(str)
    table["camera"] = table["camera"].astype(int)
    if table.duplicated(["scene", "camera"]).any():
        r = table[table.duplicated(["scene", "camera"])].iloc[0]
        raise ValueError(f"the indicator tables hold scene {r['scene']!r}, camera {r['camera']} twice")
    written = sorted(set(table["camera_normalisation"].astype(str)))
    if camera_normalisation is None:
        if len(written) != 1:
            raise ValueError(f"the indicator tables were normalised differently ({', '.join(written)}); "
                             "make them again with one camera normalisation")
        camera_normalisation = written[0]
    else:
        if camera_normalisation == "scene":
            contracts.require(table, BOUNDS_NAMES, "indicator (camera normalisation 'scene')")
        norm = normalise_indicators(table, camera_normalisation)
        for column in state_columns():
            table[column] = norm[column].to_numpy()
    keys = traces.loc[:, ["scene", "camera"]].astype({"scene": str, "camera": int})
    merged = keys.merge(table, on=["scene", "camera"], how="left", validate="many_to_one")
    absent = merged["num_meshes"].isna().to_numpy()
    if absent.any():
        r = keys[absent].iloc[0]
        raise ValueError(f"the indicator tables have no row for scene {r['scene']!r}, camera "
                         f"{r['camera']}, which the traces searched")
    for name in INDICATOR_NAMES:
        if name in traces.columns:
            ours = traces[name].to_numpy(dtype=np.float64)
            theirs = merged[name].to_numpy(dtype=np.float64)
            bad = ~np.isclose(ours, theirs, rtol=1e-9, atol=1e-12)
            if bad.any():
                i = int(np.argmax(bad))
                raise ValueError(
                    f"the indicator table of scene {keys['scene'].iloc[i]!r} disagrees with its "
                    f"traces at camera {keys['camera'].iloc[i]}: {name} is {theirs[i]!r} there and "
                    f"{ours[i]!r} in the trace (a stale table? make the indicators again)")
    out = traces.copy()
    for column in state_columns():
        out[column] = merged[column].to_numpy(dtype=np.float64)
    return out, camera_normalisation


def objective_values(frame: pd.DataFrame, objective: str) -> np.ndarray:
    """The objective value of each row's measurement (NaN where infeasible).

    Computed with :data:`bvhtune.tune.objectives.OBJECTIVES`, so a measurement taken under
    one objective's search is valued correctly under another.
    """
    try:
        function = OBJECTIVES[objective]
    except KeyError:
        raise ValueError(f"unknown objective {objective!r}; the objectives are {sorted(OBJECTIVES)}") \
            from None
    contracts.require(frame, MEASUREMENT_COLUMNS, "measurement")
    feasible = frame["feasible"].to_numpy(dtype=bool)
    out = np.full(len(frame), np.nan)
    for i, row in enumerate(frame.itertuples(index=False)):
        if feasible[i]:
            out[i] = function(row)
    return out


def _configs_of(frame: pd.DataFrame) -> list[BuildConfig]:
    """The canonical BuildConfig of every row (parameter columns in Table 1 names).

    Rows with equal parameters share one object (searches repeat configurations, e.g. the
    converged best), which keeps this cheap on the paper's 112 000 trace rows.
    """
    contracts.require(frame, PARAMETER_NAMES, "trace")
    memo: dict[tuple, BuildConfig] = {}
    out = []
    for values in frame.loc[:, list(PARAMETER_NAMES)].itertuples(index=False, name=None):
        config = memo.get(values)
        if config is None:
            config = memo[values] = canonicalise(BuildConfig.from_dict(dict(zip(PARAMETER_NAMES, values))))
        out.append(config)
    return out


def make_splits(cameras: pd.DataFrame, n_splits: int = 15, train_fraction: float = 0.8,
                seed: int = 0) -> pd.DataFrame:
    """Random training/validation splits per scene, repeated ``n_splits`` times (§5.2.1).

    ``cameras`` has columns ``scene, camera``.  Split ``k`` uses its own seed (recorded in
    ``split_seed``, drawn from ``numpy.random.SeedSequence(seed)``) and, per scene in sorted
    order, puts ``round(train_fraction * n)`` randomly chosen cameras into training and the
    rest into validation.  Returns ``split, split_seed, scene, camera, role``.
    """
    contracts.require(cameras, ("scene", "camera"), "camera")
    if isinstance(n_splits, bool) or not isinstance(n_splits, (int, np.integer)) or n_splits < 1:
        raise ValueError(f"splits must be a positive integer, got {n_splits!r}")
    if not (0.0 < float(train_fraction) < 1.0):
        raise ValueError(f"train-fraction must lie strictly between 0 and 1, got {train_fraction!r}")
    per_scene = {
        scene: np.sort(group["camera"].astype(int).unique())
        for scene, group in cameras.groupby("scene", sort=True)
    }
    for scene, ids in per_scene.items():
        n_train = int(round(train_fraction * len(ids)))
        if n_train < 1 or n_train >= len(ids):
            raise ValueError(
                f"scene {scene!r} has {len(ids)} cameras: train-fraction {train_fraction} leaves "
                f"{n_train} for training and {len(ids) - n_train} for validation; both need one"
            )
    split_seeds = np.random.SeedSequence(int(seed)).generate_state(int(n_splits))
    rows = []
    for split, split_seed in enumerate(split_seeds):
        rng = np.random.default_rng(int(split_seed))
        for scene, ids in per_scene.items():
            n_train = int(round(train_fraction * len(ids)))
            order = rng.permutation(len(ids))
            train = set(ids[order[:n_train]].tolist())
            for camera in ids:
                rows.append((split, int(split_seed), scene, int(camera),
                             "train" if camera in train else "validation"))
    return pd.DataFrame(rows, columns=["split", "split_seed", "scene", "camera", "role"])


def best_configurations(traces: pd.DataFrame, objective: str) -> pd.DataFrame:
    """One row per (scene, camera): the best feasible iteration of that camera's search.

    The best is the lowest objective value; ties go to the earliest iteration (the search's
    best-so-far keeps the first occurrence).  A camera whose search found nothing feasible
    has no row.  The row keeps every column of the trace (state, configuration, ...).
    """
    searches = traces[traces["objective"] == objective]
    rows = _best_rows(searches, objective_values(searches, objective))
    return searches.iloc[rows].reset_index(drop=True)


def _best_rows(searches: pd.DataFrame, values: np.ndarray) -> np.ndarray:
    """Positions (in ``searches``) of each camera's lowest feasible value, earliest first,
    ordered by scene and camera."""
    order = pd.DataFrame({"scene": searches["scene"].to_numpy(),
                          "camera": searches["camera"].to_numpy(),
                          "value": values, "iteration": searches["iteration"].to_numpy(),
                          "position": np.arange(len(searches))})
    order = order[np.isfinite(order["value"])]
    order = order.sort_values(["scene", "camera", "value", "iteration"], kind="mergesort")
    return order.groupby(["scene", "camera"], sort=True).head(1)["position"].to_numpy()


@dataclass
class EvaluationResult:
    """The protocol's tidy tables (see :func:`run_protocol`)."""

    splits: pd.DataFrame
    predictions: pd.DataFrame
    models: pd.DataFrame
    searches: pd.DataFrame
    recommended: pd.DataFrame
    n_measured: int
    n_reused: int


class _MeasurementBook:
    """Known measurements per (scene, camera, config key): the traces first, then ``measure``.

    Everything ``measure`` returns is remembered, so a configuration predicted in several
    splits is measured once; its rows say ``measured`` each time (it was not in the traces).
    """

    def __init__(self, known: pd.DataFrame, measure: Measure | None):
        """``known``: rows with ``scene, camera, config_key`` and the measurement columns."""
        self.measure = measure
        self.entries: dict[tuple[str, int, str], tuple[dict[str, Any], str]] = {}
        self.n_measured = 0
        self.n_reused = 0
        columns = ["scene", "camera", "config_key", *MEASUREMENT_COLUMNS]
        for scene, camera, key, *measured in known.loc[:, columns].itertuples(index=False, name=None):
            self.entries.setdefault((str(scene), int(camera), key),
                                    (dict(zip(MEASUREMENT_COLUMNS, measured)), "trace"))

    def get(self, scene: str, camera: int, config: BuildConfig) -> tuple[dict[str, Any], str]:
        """(measurement fields, ``"trace"`` or ``"measured"``) of ``config`` on the camera."""
        key = (scene, int(camera), config_key(config))
        if key in self.entries:
            entry, source = self.entries[key]
            if source == "trace":
                self.n_reused += 1
            return entry, source
        if self.measure is None:
            raise ValueError(
                f"the predicted configuration {config.to_json()} for scene {scene!r}, camera "
                f"{camera} was never measured and no measurement function was given"
            )
        try:
            m = self.measure(scene, int(camera), config)
        except EmbreeBuildError:
            entry = {c: math.nan for c in MEASUREMENT_COLUMNS}
            entry["feasible"] = False
        else:
            get = m.get if isinstance(m, Mapping) else (lambda name: getattr(m, name))
            entry = {c: get(c) for c in MEASUREMENT_COLUMNS if c != "feasible"}
            entry["feasible"] = True
        self.entries[key] = (entry, "measured")
        self.n_measured += 1
        return entry, "measured"


def run_protocol(traces: pd.DataFrame, recommended: pd.DataFrame, splits: pd.DataFrame,
                 objectives: Sequence[str] | None = None, measure: Measure | None = None,
                 rbf_params: Mapping[str, Any] | None = None, ridge_alpha: float = 1e-3,
                 progress: Callable[[str], None] | None = None,
                 rbf_variants: Mapping[str, Mapping[str, Any]] | None = None) -> EvaluationResult:
    """Train both predictors on every split and measure their predictions (§5.2.1).

    Parameters
    ----------
    traces, recommended :
        The tidy trace table and the recommended-configuration table (ARCHITECTURE.md).
    splits :
        From :func:`make_splits`.
    objectives :
        Objectives to evaluate; default: every objective present in ``traces``.
    measure :
        Measures a configuration the traces do not hold (see :data:`Measure`).
    rbf_params :
        Keyword arguments of :class:`~bvhtune.predict.rbf.RBFGreedyGQ` (learning rate,
        epochs, feature count, width, ...); ``random_state`` defaults to the split's seed.
    ridge_alpha :
        Regularisation of the ridge oracle.
    rbf_variants :
        Further RBF models trained and evaluated beside ``rbf`` in the same pass, on the same
        samples and candidates: predictor name -> parameters that differ from
        ``rbf_params`` (e.g. ``{"rbf_bounded": {"step": "bounded"}}``).  Their rows sit in
        the tables like the two predictors' own.

    Returns
    -------
    EvaluationResult
        ``predictions`` has one row per (scene, split, camera, objective, predictor) with the
        predicted configuration, where its measurement came from (``source``: ``trace`` or
        ``measured``), the measurement and ``value`` (the objective value; NaN when the
        configuration cannot be built).  ``models`` has one row per (split, objective,
        predictor): table/candidate size, learned-state bytes, training and query time, and
        for ``rbf`` the ridge oracle's arg-max agreement on the validation states.
    """
    states = state_columns()
    contracts.require(traces, ["scene", "camera", "objective", "iteration", *PARAMETER_NAMES,
                               *MEASUREMENT_COLUMNS, *states], "trace")
    contracts.require(recommended, ["scene", "camera", *PARAMETER_NAMES, *MEASUREMENT_COLUMNS],
                      "recommended-configuration")
    contracts.check_columns(splits, "splits", dtypes=False)
    if objectives is None:
        objectives = sorted(traces["objective"].unique())
    for objective in objectives:
        if objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {objective!r}; the objectives are {sorted(OBJECTIVES)}")
    # the estimators import scikit-learn (~1 s): only training needs them, not the readers
    # of this module's tables (metrics, figures)
    from bvhtune.predict.cost import query_time
    from bvhtune.predict.nearest import NearestNeighbourPredictor
    from bvhtune.predict.rbf import RBFGreedyGQ, RidgeOracle

    rbf_params = dict(rbf_params or {})
    variants = {str(name): {**rbf_params, **dict(overrides)}
                for name, overrides in (rbf_variants or {}).items()}
    for name in variants:
        if name in PREDICTORS:
            raise ValueError(f"an RBF variant cannot be called {name!r}: that is a predictor's name")
    for params in (rbf_params, *variants.values()):
        try:
            RBFGreedyGQ(**params)._check_parameters()
        except TypeError as exc:
            raise ValueError(f"bad RBF model parameter: {exc}") from None

    traces = traces.reset_index(drop=True)
    traces["scene"] = traces["scene"].astype(str)
    traces["camera"] = traces["camera"].astype(int)
    # every row's canonical configuration, its cache key and unit-cube encoding, once
    configs = _configs_of(traces)
    unique = {c: None for c in configs}
    key_of = {c: config_key(c) for c in unique}
    action_of = {c: encode(c) for c in unique}
    traces["config_key"] = [key_of[c] for c in configs]
    actions = np.array([action_of[c] for c in configs]).reshape(len(traces), -1)
    state_of = (traces.sort_values("iteration").groupby(["scene", "camera"], sort=True)[states]
                .first())
    recommended = recommended.copy()
    recommended["config_key"] = [config_key(c) for c in _configs_of(recommended)]
    book = _MeasurementBook(pd.concat([traces, recommended], ignore_index=True), measure)
    say = progress or (lambda message: None)

    prediction_rows: list[dict[str, Any]] = []
    model_rows: list[dict[str, Any]] = []
    values_of: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for objective in objectives:
        positions = np.flatnonzero((traces["objective"] == objective).to_numpy())
        if positions.size == 0:
            raise ValueError(f"the traces hold no search for objective {objective!r}")
        searches = traces.iloc[positions]
        values = objective_values(searches, objective)
        values_of[objective] = (positions, values)
        # the searches' best rows (§4.1 table entries, §4.2 candidates), one per camera
        best_rows = positions[_best_rows(searches, values)]
        best_index = {(traces.at[i, "scene"], int(traces.at[i, "camera"])): i for i in best_rows}
        # §4.2 training samples: every feasible search sample (a runtime must be positive)
        usable = np.isfinite(values) & (values > 0)
        sample_rows = positions[usable]
        sample_X = np.hstack([traces.loc[sample_rows, states].to_numpy(dtype=np.float64),
                              actions[sample_rows]])
        sample_y = values[usable]
        sample_index = pd.MultiIndex.from_arrays(
            [traces.loc[sample_rows, "scene"].to_numpy(), traces.loc[sample_rows, "camera"].to_numpy()])
        for split, part in splits.groupby("split", sort=True):
            split_seed = int(part["split_seed"].iloc[0])
            train = part[part["role"] == "train"]
            valid = part[part["role"] == "validation"]
            train_keys = [(s, int(c)) for s, c in zip(train["scene"], train["camera"])]
            valid_keys = [(s, int(c)) for s, c in zip(valid["scene"], valid["camera"])
                          if (s, int(c)) in state_of.index]
            if not valid_keys:
                raise ValueError(f"split {split}: no validation camera has a search in the traces")
            # §4.1 table: training cameras (all scenes pooled) -> their search's best
            table_rows = [best_index[k] for k in train_keys if k in best_index]
            if not table_rows:
                raise ValueError(f"split {split}: no training camera has a feasible search result")
            table_states = traces.loc[table_rows, states].to_numpy(dtype=np.float64)
            table_actions = actions[table_rows]
            valid_states = state_of.loc[valid_keys].to_numpy(dtype=np.float64)

            started = time.perf_counter()
            nearest = NearestNeighbourPredictor().fit(table_states, table_actions)
            nearest_train_s = time.perf_counter() - started

            # §4.2 model: every search sample of the training cameras
            in_train = sample_index.isin(pd.MultiIndex.from_tuples(train_keys))
            X, y = sample_X[in_train], sample_y[in_train]
            if len(y) == 0:
                raise ValueError(f"split {split}: the training cameras have no feasible sample")
            params = {"random_state": split_seed, **rbf_params}
            started = time.perf_counter()
            rbf = RBFGreedyGQ(**params).fit(X, y, candidates=table_actions)
            rbf_train_s = time.perf_counter() - started
            oracle = RidgeOracle(n_features=rbf.n_features, width=rbf.width, alpha=ridge_alpha,
                                 reward_scale=rbf.reward_scale, max_reward=rbf.max_reward,
                                 random_state=rbf.random_state).fit(X, y, candidates=table_actions)

            extra = []
            for name, variant_params in variants.items():
                started = time.perf_counter()
                model = RBFGreedyGQ(**{"random_state": split_seed, **variant_params}) \
                    .fit(X, y, candidates=table_actions)
                extra.append((name, model, time.perf_counter() - started))
            predicted = {"nearest": nearest.predict(valid_states),
                         "rbf": rbf.predict(valid_states)}
            predicted.update({name: model.predict(valid_states) for name, model, _ in extra})
            # = argmax_agreement(rbf, oracle, valid_states), without predicting twice
            agreement = float(np.mean(np.all(oracle.predict(valid_states) == predicted["rbf"],
                                             axis=1)))
            say(f"objective {objective}, split {split}: table {len(table_rows)} entries, "
                f"RBF {len(y)} samples, ridge agreement {agreement:.2f}")

            # predictions are rows of table_actions; map them back to the exact canonical
            # configurations the searches measured
            by_action = {actions[i].tobytes(): configs[i] for i in table_rows}
            # timing a few states is enough for a per-query time
            timing_states = valid_states[:_TIMED_QUERIES]
            for name, model, train_s, size in (
                ("nearest", nearest, nearest_train_s, len(table_rows)),
                ("rbf", rbf, rbf_train_s, rbf.candidates_.shape[0]),
                *((n, m, t, m.candidates_.shape[0]) for n, m, t in extra),
            ):
                model_rows.append({
                    "split": int(split), "split_seed": split_seed, "objective": objective,
                    "predictor": name, "entries": size, "training_samples":
                        len(table_rows) if name == "nearest" else len(y),
                    "memory_bytes": model.memory_bytes(), "train_s": train_s,
                    "query_s": query_time(model, timing_states, repeats=3)["median_s_per_query"],
                    "oracle_agreement": agreement if name == "rbf" else math.nan,
                })
                for (scene, camera), action in zip(valid_keys, predicted[name]):
                    config = by_action[np.asarray(action, dtype=np.float64).tobytes()]
                    measured, source = book.get(scene, camera, config)
                    row = {"scene": scene, "split": int(split), "camera": camera,
                           "objective": objective, "predictor": name}
                    row.update(config.to_dict())
                    row["config_key"] = key_of.get(config) or config_key(config)
                    row["source"] = source
                    row.update(measured)
                    prediction_rows.append(row)

    predictions = pd.DataFrame(prediction_rows)
    predictions["feasible"] = predictions["feasible"].astype(bool)
    predictions["value"] = np.nan
    for objective in objectives:
        mask = predictions["objective"] == objective
        predictions.loc[mask, "value"] = objective_values(predictions[mask], objective)
    # the searches as the metrics need them: each row valued under its own objective
    keep = ["scene", "camera", "objective", "iteration", *PARAMETER_NAMES, "config_key",
            *MEASUREMENT_COLUMNS]
    parts = []
    for objective, (positions, values) in values_of.items():
        part = traces.loc[positions, keep].copy()
        part["value"] = values
        parts.append(part)
    searches = pd.concat(parts).sort_values(["scene", "camera", "objective", "iteration"]) \
        .reset_index(drop=True)
    rec = recommended.loc[:, ["scene", "camera", *MEASUREMENT_COLUMNS]].copy()
    rec["scene"] = rec["scene"].astype(str)
    rec["camera"] = rec["camera"].astype(int)
    rec = rec.drop_duplicates(["scene", "camera"]).sort_values(["scene", "camera"])
    return EvaluationResult(splits=splits.reset_index(drop=True), predictions=predictions,
                            models=pd.DataFrame(model_rows), searches=searches,
                            recommended=rec.reset_index(drop=True),
                            n_measured=book.n_measured, n_reused=book.n_reused)
