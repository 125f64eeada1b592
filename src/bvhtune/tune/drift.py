"""Drift of the machine during a timing job: the same measurement at the job's start and end.

Every timing job (a tune job's baselines, a confirmation job) compares configurations
measured minutes apart.  If the machine's speed changes meanwhile (another process on the
shared cores, a thermal state), configurations measured late look faster or slower than
those measured early.  §5.2.1 measured on a dedicated i7-6700; this reproduction often
runs on shared machines, so every timing job records its drift:

* :func:`drift_probe` measures one fixed configuration (Embree's recommended one, §5.1) on
  one camera (the job's first), ``repeats`` times, through the job's own
  :class:`~bvhtune.render.session.RenderSession` (the session's constructor has warmed the
  JIT up, so compilation stays out of the timing); it needs only a session, the scene's
  name and a camera;
* :func:`drift_record` compares the probe at the start with the probe at the end: the
  ratio end / start per objective (1 = no drift; above 1 the machine got slower).  With
  ``render_cost`` the ratio is exactly 1 (a different ratio means the renderer is not
  deterministic, an error);
* :class:`DriftMonitor` does both around a block (``with DriftMonitor(...) as d: ...``);
* :class:`DriftSessions` is a session factory ``(scene, settings) -> session`` for the jobs
  that make their render sessions on demand (the sensitivity study's Morris and reduced
  searches, the trade-off studies): the first session it makes enters a
  :class:`DriftMonitor` on that scene's first camera, :meth:`DriftSessions.finish` leaves
  it, and :meth:`DriftSessions.write` writes the job's drift table (artifact ``drift``).  A
  job that replays everything from the cache makes no session and measures no drift: its
  table is empty (as a tune job's);
* :func:`flag_drift` flags the jobs whose drift exceeds the confirmed spread: the relative
  spread (MAD or IQR over the median) of the recommended configuration's confirmed
  repeats on the same scene and camera (:mod:`bvhtune.evaluate.confirm`), else the median
  of that scene's.  A drift within the spread is indistinguishable from the repeat noise.
"""

from __future__ import annotations

import statistics
import time
from typing import Any, Sequence

import numpy as np
import pandas as pd

from bvhtune import contracts
from bvhtune.bvh.config import RECOMMENDED, BuildConfig
from bvhtune.tune.objectives import OBJECTIVES, objective_value

__all__ = ["DRIFT_COLUMNS", "FLAG_COLUMNS", "DriftMonitor", "DriftSessions", "drift_objectives",
           "drift_probe", "drift_record", "empty_drift", "flag_drift"]

#: one row per job and objective
DRIFT_COLUMNS = ("job", "scene", "camera", "objective", "repeats", "start_value",
                 "end_value", "ratio", "elapsed_s")

#: :data:`DRIFT_COLUMNS` and the flag
FLAG_COLUMNS = (*DRIFT_COLUMNS, "relative_spread", "spread_source", "exceeds_spread")


def drift_probe(session, camera, *, config: BuildConfig = RECOMMENDED, frame: int = 0,
                repeats: int = 3) -> dict[str, Any]:
    """One probe: ``repeats`` repeats (one build and one frame each) of ``config`` on
    ``camera``; the per-repeat build and render seconds, the counters and a timestamp
    (``time.monotonic``)."""
    if isinstance(repeats, bool) or not isinstance(repeats, (int, np.integer)) or repeats < 1:
        raise ValueError(f"drift repeats must be a positive integer, got {repeats!r}")
    builds, renders, counters = [], [], None
    for _ in range(int(repeats)):
        m = session.measure(config, camera, frame=frame, repeats=1)
        builds.append(float(m.build_s))
        renders.append(float(m.render_s))
        c = (int(m.node_visits), int(m.triangle_tests), int(m.rays))
        if counters is not None and c != counters:
            raise RuntimeError(f"the drift probe's counters changed between repeats "
                               f"({counters} -> {c}): the renderer is not deterministic")
        counters = c
    return {"at": time.monotonic(), "build_repeats": builds, "render_repeats": renders,
            "node_visits": counters[0], "triangle_tests": counters[1], "rays": counters[2]}


def _probe_value(probe: dict, objective: str) -> float:
    # the median over the repeats of each repeat's own value (as the confirmation)
    values = [objective_value(objective, {"build_s": b, "render_s": r,
                                          "node_visits": probe["node_visits"],
                                          "triangle_tests": probe["triangle_tests"]})
              for b, r in zip(probe["build_repeats"], probe["render_repeats"])]
    return float(statistics.median(values))


def drift_record(start: dict, end: dict, *, job: str, scene: str, camera: int,
                 objectives: Sequence[str] = ("render_time", "total_time")) -> pd.DataFrame:
    """The drift table (:data:`DRIFT_COLUMNS`) of one job from its two probes: ``ratio`` =
    end value / start value per objective."""
    for objective in objectives:
        if objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {objective!r}; the objectives are {sorted(OBJECTIVES)}")
    if (start["node_visits"], start["triangle_tests"]) != (end["node_visits"], end["triangle_tests"]):
        raise RuntimeError(f"job {job}: the drift probe's counters differ between the start "
                           f"and the end; the renderer is not deterministic")
    rows = []
    for objective in objectives:
        a, b = _probe_value(start, objective), _probe_value(end, objective)
        rows.append({"job": str(job), "scene": str(scene), "camera": int(camera),
                     "objective": objective, "repeats": len(start["render_repeats"]),
                     "start_value": a, "end_value": b, "ratio": b / a if a > 0 else np.nan,
                     "elapsed_s": float(end["at"] - start["at"])})
    return pd.DataFrame(rows, columns=list(DRIFT_COLUMNS))


class DriftMonitor:
    """Probe at the start and at the end of a block::

        with DriftMonitor(session, camera, job="tune_car_0", scene="car", camera_index=0) as d:
            ...  # the job's measurements
        d.table  # DRIFT_COLUMNS

    The end probe is taken only when the block finishes without an exception (a failed job
    has no end).  ``repeats``, ``config`` and ``frame`` go to :func:`drift_probe`.
    """

    def __init__(self, session, camera, *, job: str, scene: str, camera_index: int,
                 objectives: Sequence[str] = ("render_time", "total_time"), repeats: int = 3,
                 config: BuildConfig = RECOMMENDED, frame: int = 0):
        self.session, self.camera = session, camera
        self.job, self.scene, self.camera_index = job, scene, int(camera_index)
        self.objectives = tuple(objectives)
        self.kwargs = {"config": config, "frame": frame, "repeats": repeats}
        self.start = self.end = None
        self.table = pd.DataFrame(columns=list(DRIFT_COLUMNS))

    def __enter__(self) -> "DriftMonitor":
        self.start = drift_probe(self.session, self.camera, **self.kwargs)
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            self.end = drift_probe(self.session, self.camera, **self.kwargs)
            self.table = drift_record(self.start, self.end, job=self.job, scene=self.scene,
                                      camera=self.camera_index, objectives=self.objectives)
        return False


def empty_drift() -> pd.DataFrame:
    """A drift table without rows (a job that measured nothing)."""
    return pd.DataFrame(columns=list(DRIFT_COLUMNS))


def drift_objectives(objectives: Sequence[str]) -> tuple[str, ...]:
    """The objectives a job's drift is reported for: its timed ones (the drift of the
    deterministic twin ``render_cost`` is 1 by construction), or, in a profile that only
    has deterministic ones (config/cost.yaml), those."""
    from bvhtune.tune.objectives import DETERMINISTIC_OBJECTIVES

    objectives = tuple(dict.fromkeys(objectives))
    timed = tuple(o for o in objectives if o not in DETERMINISTIC_OBJECTIVES)
    return timed or objectives


class DriftSessions:
    """A memoising session factory ``(scene, settings) -> session`` (one session per scene
    name) that measures the drift of the job using it::

        sessions = DriftSessions(job="reduced_car", cameras=read_cameras, camera_index=4)
        run_reduced(..., session_factory=sessions)   # the first session starts the probe
        sessions.write("results/drift/reduced_car.csv")  # the end probe, and the table

    The first session made enters a :class:`DriftMonitor` on camera ``camera_index`` (an
    int, or a function of the scene's name) of ``cameras(scene_name)`` (the scene's camera
    list); the session's constructor has warmed the JIT up, so the start probe is the job's
    first timed measurement.  ``make(scene, settings)`` makes a session (default
    ``settings.session(scene)``).  ``objectives`` go through :func:`drift_objectives`;
    ``repeats`` to :func:`drift_probe`; the frame is the settings'.
    """

    def __init__(self, *, job: str, cameras, camera_index=0,
                 objectives: Sequence[str] = ("render_time", "total_time"), repeats: int = 3,
                 make=None):
        self.job, self.cameras, self.camera_index = str(job), cameras, camera_index
        self.objectives = drift_objectives(objectives)
        self.repeats, self.make = repeats, make
        self.sessions: dict[str, Any] = {}
        self.monitor: DriftMonitor | None = None

    def __call__(self, scene, settings):
        name = str(scene.name)
        if name not in self.sessions:
            session = settings.session(scene) if self.make is None else self.make(scene, settings)
            self.sessions[name] = session
            if self.monitor is None:
                index = int(self.camera_index(name) if callable(self.camera_index)
                            else self.camera_index)
                self.monitor = DriftMonitor(session, self.cameras(name)[index], job=self.job,
                                            scene=name, camera_index=index,
                                            objectives=self.objectives, repeats=self.repeats,
                                            frame=settings.frame).__enter__()
        return self.sessions[name]

    def finish(self) -> pd.DataFrame:
        """The end probe (once) and the drift table (empty when no session was made)."""
        if self.monitor is None:
            return empty_drift()
        if self.monitor.end is None:
            self.monitor.__exit__(None, None, None)
        return self.monitor.table

    def write(self, path) -> pd.DataFrame:
        """:meth:`finish`, and the table written to ``path`` (artifact ``drift``)."""
        table = self.finish()
        contracts.write_table(table, path, "drift")
        return table


def flag_drift(drift: pd.DataFrame, medians: pd.DataFrame, *, spread: str = "iqr",
               factor: float = 1.0, label: str = "recommended") -> pd.DataFrame:
    """``drift`` (:data:`DRIFT_COLUMNS`) with :data:`FLAG_COLUMNS`: ``exceeds_spread`` when
    ``|ratio - 1| > factor × relative spread``.

    The relative spread is ``confirmed_<spread> / confirmed_value`` (``spread`` ``"iqr"`` or
    ``"mad"``) of the ``label`` rows of the confirmation's medians table on the same scene,
    camera and objective (``spread_source = "camera"``), else the median over that scene's
    cameras (``"scene"``); without either the flag is False and ``spread_source`` says
    ``"none"``.  A deterministic objective (spread 0, ratio 1) is never flagged.
    """
    if spread not in ("iqr", "mad"):
        raise ValueError(f"spread must be 'iqr' or 'mad', got {spread!r}")
    if not np.isfinite(factor) or factor <= 0:
        raise ValueError(f"factor must be a positive number, got {factor!r}")
    for name, table, columns in (("drift", drift, DRIFT_COLUMNS),
                                 ("medians", medians, ("scene", "camera", "objective", "label",
                                                       "confirmed_value", f"confirmed_{spread}"))):
        contracts.require(table, columns, name)
    m = medians[(medians["label"] == label) & medians["feasible"].astype(bool)].copy() \
        if "feasible" in medians.columns else medians[medians["label"] == label].copy()
    m["scene"] = m["scene"].astype(str)
    value = m["confirmed_value"].to_numpy(dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        m["relative"] = np.where(value > 0, m[f"confirmed_{spread}"].to_numpy(dtype=np.float64)
                                 / value, np.nan)
    by_camera = m.groupby(["scene", "camera", "objective"])["relative"].median()
    by_scene = m.groupby(["scene", "objective"])["relative"].median()
    out = drift.copy()
    rel, source = [], []
    for r in out.to_dict("records"):
        key = (str(r["scene"]), int(r["camera"]), r["objective"])
        if key in by_camera.index and np.isfinite(by_camera[key]):
            rel.append(float(by_camera[key]))
            source.append("camera")
        elif key[::2] in by_scene.index and np.isfinite(by_scene[key[::2]]):
            rel.append(float(by_scene[key[::2]]))
            source.append("scene")
        else:
            rel.append(np.nan)
            source.append("none")
    out["relative_spread"] = rel
    out["spread_source"] = source
    deviation = np.abs(out["ratio"].to_numpy(dtype=np.float64) - 1.0)
    limit = factor * out["relative_spread"].to_numpy(dtype=np.float64)
    out["exceeds_spread"] = np.isfinite(limit) & (deviation > limit)
    return out.loc[:, list(FLAG_COLUMNS)]
