"""The run-time estimate of a profile, from measured per-sample costs.

Before the baselines start, the workflow runs a *probe* per scene: the first iterations of
camera 0's searches, under every objective, with exactly the baseline's measurement
settings (``bvhtune tune --camera 0 --iterations P``; the baseline later replays these
measurements from the measurement cache, so they cost nothing twice).  From the probe's
trace files and the wall time of its job (the Snakemake benchmark file) this module
takes, per scene:

* ``sample_s`` — the wall time of one fresh measurement (BVH build + one frame + the
  session's bookkeeping): the probe's ``measure_wall_s / fresh_measurements``;
* ``job_s`` — the fixed cost of one job: start-up, scene loading, JIT warm-up (the job's
  wall time minus its measurements, the tuner's own time and the JIT compile).
* ``compile_s`` — the seconds the probe's render session spent compiling kernels that
  numba's cache did not hold (``jit_compile_s`` of its traces,
  :func:`bvhtune.render.session.compile_seconds`).  The first job after an install pays
  it, once: counted per job it would add minutes per scene to the first probe's scene.
  It has been paid by the time the estimate is printed, so it is reported, not added.

and multiplies them out to the planned run (:class:`PlannedRun`):

* fresh measurements per camera: the first objective's search measures the recommended
  configuration and ``N - 1`` more; every further objective starts from the same initial
  simplex (:func:`bvhtune.tune.baseline.camera_seed`), whose ``d + 1 = 12`` vertices are
  cached, so it adds ``N - 12``;
* one job per chunk of ``cameras_per_job`` cameras, each paying ``job_s``;
* the evaluation: at most one fresh measurement per prediction (splits × 2 predictors ×
  objectives × validation cameras); most predictions are found in the traces or the cache,
  so this is an upper bound;
* the confirmation (issue 15, ``confirm.repeats`` R > 0): R repeats of every distinct
  configuration of a camera (:mod:`bvhtune.evaluate.confirm`), at most the recommended one,
  and per objective the search's best and one per predictor and split in which the camera
  is a validation camera: ``1 + objectives × (1 + predictors × splits × v / c)`` units per
  camera on average (v validation cameras of c), plus the job's two drift probes.  Distinct
  objectives and predictors often agree, so this too is an upper bound.

On a cluster (README, "On a cluster") ``--resources timing=N`` lets N measuring jobs run at
once, one per identical node. :func:`wall_time_on_nodes` spreads the baselines' jobs over N
nodes, longest first (LPT list scheduling, within 4/3 of the best possible makespan), and
adds the evaluation, which is one job. More nodes than jobs help nothing.

The probe measures the initial simplex (Latin-hypercube points far from the recommended
configuration), which tends to cost more per sample than the converging iterations, so the
estimate errs long.
"""

from __future__ import annotations

import math
import os
import statistics
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import pandas as pd

from bvhtune.bvh.config import PARAMETER_NAMES

__all__ = ["PlannedRun", "SIMPLEX_VERTICES", "estimate_markdown", "estimate_runtime",
           "fresh_samples_per_camera", "job_durations", "wall_time_on_nodes"]

#: node counts the estimate reports besides one machine
NODE_COUNTS = (2, 4, 8, 16)

#: vertices of the initial Nelder–Mead simplex over the eleven Table 1 parameters
SIMPLEX_VERTICES = len(PARAMETER_NAMES) + 1


@dataclass(frozen=True)
class PlannedRun:
    """What a profile will run (the values of its config)."""

    cameras: int
    iterations: int
    objectives: tuple[str, ...]
    cameras_per_job: int = 10
    splits: int = 15
    train_fraction: float = 0.8
    predictors: int = 2
    #: confirm.repeats (0: the confirmation is off) and confirm.drift_repeats
    confirm_repeats: int = 0
    drift_repeats: int = 3

    def __post_init__(self):
        for name in ("cameras", "iterations", "cameras_per_job", "splits", "predictors"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"planned run: {name} must be a positive integer, got {value!r}")
        for name in ("confirm_repeats", "drift_repeats"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"planned run: {name} must be a non-negative integer, "
                                 f"got {value!r}")
        if not self.objectives:
            raise ValueError("planned run: at least one objective is needed")
        if not 0.0 < float(self.train_fraction) < 1.0:
            raise ValueError(f"planned run: train_fraction must lie strictly between 0 and 1, "
                             f"got {self.train_fraction!r}")

    @property
    def validation_cameras(self) -> int:
        return self.cameras - int(round(self.train_fraction * self.cameras))

    @property
    def jobs_per_scene(self) -> int:
        return math.ceil(self.cameras / self.cameras_per_job)

    @property
    def confirmation_samples(self) -> int:
        """Most fresh measurements of one scene's confirmation job (module docstring)."""
        if not self.confirm_repeats:
            return 0
        predictions = self.predictors * self.splits * self.validation_cameras / self.cameras
        units = 1 + len(self.objectives) * (1 + predictions)
        probes = 2 * self.drift_repeats  # one measurement serves every objective
        return math.ceil(self.cameras * units * self.confirm_repeats) + probes


def fresh_samples_per_camera(iterations: int, objectives: int) -> int:
    """Fresh measurements of one camera's searches (see the module docstring)."""
    return iterations + (objectives - 1) * max(iterations - SIMPLEX_VERTICES, 0)


def _benchmark_seconds(paths: Iterable[str | os.PathLike]) -> dict[str, float]:
    """scene -> wall seconds of ``probe_<scene>.tsv`` Snakemake benchmark files."""
    out = {}
    for path in paths:
        path = Path(path)
        if not path.stem.startswith("probe_"):
            raise ValueError(f"{path}: a probe benchmark file is named probe_<scene>.tsv")
        try:
            table = pd.read_csv(path, sep="\t")
            out[path.stem[len("probe_"):]] = float(table["s"].iloc[0])
        except (OSError, KeyError, IndexError, pd.errors.ParserError,
                pd.errors.EmptyDataError) as exc:
            raise ValueError(f"{path}: not a Snakemake benchmark file ({exc})") from None
    return out


def estimate_runtime(probes: Sequence[str | os.PathLike],
                     benchmarks: Sequence[str | os.PathLike], plan: PlannedRun) -> pd.DataFrame:
    """One row per scene: the probe's costs and the estimated baseline and evaluation time."""
    from bvhtune.tune.store import read_trace

    if not probes:
        raise ValueError("no probe trace files given")
    per_scene: dict[str, dict] = {}
    for path in probes:
        trace = read_trace(path)
        scene = str(trace["scene"])
        overhead = trace.get("overhead") or {}
        s = per_scene.setdefault(scene, {"wall": 0.0, "fresh": 0, "tuner": 0.0, "frames": [],
                                         "cached_frames": [], "compile": 0.0})
        s["wall"] += float(overhead.get("measure_wall_s", 0.0))
        s["compile"] += float(overhead.get("jit_compile_s", 0.0))
        s["fresh"] += int(overhead.get("fresh_measurements", 0))
        s["tuner"] += float(overhead.get("tuner_s", 0.0))
        for row in [trace["recommended"], *trace["rows"]]:
            if row.get("feasible"):
                frame = float(row["build_s"]) + float(row["render_s"])
                s["frames" if row.get("measured") else "cached_frames"].append(frame)
    job_wall = _benchmark_seconds(benchmarks)
    samples = fresh_samples_per_camera(plan.iterations, len(plan.objectives))
    rows = []
    for scene, s in sorted(per_scene.items()):
        if s["fresh"]:
            sample_s, source = s["wall"] / s["fresh"], "measured"
        elif s["cached_frames"]:
            # everything came from the measurement cache (an earlier run measured it): the
            # measured build + render times, without the session's bookkeeping
            sample_s, source = statistics.mean(s["cached_frames"]), "cache"
        else:
            raise ValueError(f"the probe of scene {scene!r} holds no feasible measurement")
        frames = s["frames"] or s["cached_frames"]
        job_s = max(job_wall.get(scene, 0.0) - s["wall"] - s["tuner"] - s["compile"], 0.0)
        baseline_s = plan.cameras * samples * sample_s + plan.jobs_per_scene * job_s
        predictions = plan.splits * plan.predictors * len(plan.objectives) * \
            plan.validation_cameras
        rows.append({
            "scene": scene,
            "probe_samples": s["fresh"],
            "sample_source": source,
            "median_build_render_s": statistics.median(frames),
            "sample_s": sample_s,
            "job_s": job_s,
            "compile_s": s["compile"],
            "fresh_samples": plan.cameras * samples,
            "jobs": plan.jobs_per_scene,
            "baseline_s": baseline_s,
            "evaluation_max_s": predictions * sample_s,
            "confirmation_max_s": plan.confirmation_samples * sample_s
            + (job_s if plan.confirm_repeats else 0.0),
        })
    return pd.DataFrame(rows)


def job_durations(table: pd.DataFrame, plan: PlannedRun) -> list[float]:
    """Estimated seconds of every baseline job: one per scene and chunk of
    ``cameras_per_job`` cameras (the last chunk may be smaller), each paying ``job_s``."""
    per_camera = fresh_samples_per_camera(plan.iterations, len(plan.objectives))
    durations = []
    for r in table.to_dict("records"):
        for chunk in range(plan.jobs_per_scene):
            cameras = min(plan.cameras_per_job, plan.cameras - chunk * plan.cameras_per_job)
            durations.append(cameras * per_camera * float(r["sample_s"]) + float(r["job_s"]))
    return durations


def wall_time_on_nodes(table: pd.DataFrame, plan: PlannedRun, nodes: int) -> float:
    """Estimated wall seconds of baselines + evaluation + confirmation with ``nodes``
    identical nodes measuring at once: the jobs assigned longest first to the node that
    frees up first (the baselines' jobs, then the confirmation's one job per scene)."""
    if isinstance(nodes, bool) or not isinstance(nodes, int) or nodes < 1:
        raise ValueError(f"nodes must be a positive integer, got {nodes!r}")
    confirmation = table["confirmation_max_s"] if "confirmation_max_s" in table else []
    return (_makespan(job_durations(table, plan), nodes)
            + float(table["evaluation_max_s"].sum()) + _makespan(confirmation, nodes))


def _makespan(durations, nodes: int) -> float:
    """Wall seconds of independent jobs on ``nodes`` nodes: longest first, each to the node
    that frees up first (LPT list scheduling)."""
    busy = [0.0] * min(nodes, max(len(durations), 1))
    for seconds in sorted(map(float, durations), reverse=True):
        busy[busy.index(min(busy))] += seconds
    return max(busy)


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "n/a"
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    if hours:
        return f"{hours} h {minutes:02d} min"
    if minutes:
        return f"{minutes} min {secs:02d} s"
    return f"{secs} s"


def estimate_markdown(table: pd.DataFrame, plan: PlannedRun, profile: str = "") -> str:
    """The estimate as the markdown the workflow prints and keeps."""
    baseline = float(table["baseline_s"].sum())
    evaluation = float(table["evaluation_max_s"].sum())
    confirmation = float(table["confirmation_max_s"].sum())
    confirming = plan.confirm_repeats > 0
    compiled = table[table["compile_s"] > 0]
    lines = [f"# Run-time estimate{': profile ' + profile if profile else ''}", "",
             f"{len(table)} scenes x {plan.cameras} cameras x {len(plan.objectives)} objectives "
             f"({', '.join(plan.objectives)}) x {plan.iterations} iterations; "
             f"{plan.splits} splits, {plan.validation_cameras} validation cameras per scene.",
             "",
             "| scene | probe samples | median build+render | per sample | per job | "
             "fresh samples | jobs | baselines | evaluation (at most) |"
             + (" confirmation (at most) |" if confirming else ""),
             "|---|---|---|---|---|---|---|---|---|" + ("---|" if confirming else "")]
    for r in table.to_dict("records"):
        lines.append(
            f"| {r['scene']} | {r['probe_samples'] or 'cached'} "
            f"| {1e3 * r['median_build_render_s']:.1f} ms "
            f"| {1e3 * r['sample_s']:.1f} ms | {r['job_s']:.1f} s | {r['fresh_samples']} "
            f"| {r['jobs']} | {_duration(r['baseline_s'])} | {_duration(r['evaluation_max_s'])} |"
            + (f" {_duration(r['confirmation_max_s'])} |" if confirming else ""))
    lines += ["",
              f"**Estimated: baselines {_duration(baseline)}, evaluation at most "
              f"{_duration(evaluation)}"
              + (f", confirmation ({plan.confirm_repeats} repeats) at most "
                 f"{_duration(confirmation)}" if confirming else "")
              + f"; total at most {_duration(baseline + evaluation + confirmation)}** "
              f"(plus a minute or so for tables and figures; the sensitivity and trade-off "
              f"studies are not estimated).", "",
              f"On N identical nodes (`--resources timing=N`, README \"On a cluster\"; "
              f"{len(job_durations(table, plan))} baseline jobs, and more nodes than jobs "
              f"help nothing): "
              + ", ".join(f"N = {n}: {_duration(wall_time_on_nodes(table, plan, n))}"
                          for n in NODE_COUNTS) + ".", "",
              "Per sample: wall time of one fresh measurement in the probe (its initial "
              "simplex, which tends to cost more than the converging iterations); where the "
              "probe found every sample in the measurement cache (\"cached\"), the mean "
              "measured build + render time.  Per job: "
              "start-up, scene loading and JIT warm-up.  The evaluation bound assumes every "
              "prediction needs a fresh measurement; most come from the traces or the cache."
              + ("  The JIT compile (paid once per install, already paid): "
                 + ", ".join(f"{_duration(r['compile_s'])} in the probe of {r['scene']}"
                             for r in compiled.to_dict("records")) + "." if len(compiled) else "")
              + ("  The confirmation bound counts one unit per label, objective and split; "
                 "labels that agree share one." if confirming else "")]
    return "\n".join(lines)
