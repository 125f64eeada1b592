# Configuration checks and the helpers every rule file uses (no rules here).
#
# Every file a rule reads or writes below RESULTS (= config["results"], relative to the
# working directory) is an artifact of bvhtune.contracts: its path, columns and producing
# stage are declared there once, and docs/ARCHITECTURE.md lists them.  Rules name them by
# artifact_path(name, **wildcards) and declare the modules their results depend on by
# stage_code(stage).  Besides them: <RESULTS>/logs/ and <RESULTS>/benchmarks/ (per job).
#
# The measurement cache <RESULTS>/cache is not declared: every measuring job appends its
# own segment to it, and Snakemake would delete a declared output before rerunning the
# job that makes it, losing measurements other jobs replay (bvhtune.tune.store).

from pathlib import Path

import os
import sys

import yaml
from snakemake.exceptions import WorkflowError
from snakemake.io import strip_wildcard_constraints
from snakemake.utils import validate

import importlib.util
import math


def _check_finite(value, key=""):
    """Every number of the profile is finite, checked before the schema: JSON Schema knows
    no NaN or infinity, and every bound (minimum, exclusiveMinimum, ...) holds for NaN,
    because no comparison with NaN is true.  YAML's .nan and .inf would otherwise reach
    the jobs and fail there, hours into a run."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"config {key}: {value!r} is not a finite number")
    if isinstance(value, dict):
        for name, item in value.items():
            _check_finite(item, f"{key}.{name}" if key else str(name))
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            _check_finite(item, f"{key}[{i}]")


_check_finite(config)
validate(config, schema="../schemas/config.schema.yaml")

# Timing jobs (measurements) claim every core (threads) and one unit of the "timing"
# resource.  Locally the cores alone keep them apart from every other job; the resource
# also serialises them when jobs run on several nodes.  `snakemake --cores 2` gets
# timing=1 by default; `--resources timing=N` overrides it (N exclusive nodes).
if "timing" not in workflow.global_resources:
    workflow.register_resource("timing", 1)

REPO = Path(workflow.basedir)
# The repository relative to the working directory (Snakemake has changed into it by now).
# Inputs and params name the repository's files (scenes, plotting modules) by this path:
# Snakemake records input paths and params with every result, so absolute paths would
# make a project that was moved, copied or mounted elsewhere (repository and results
# together) rerun every job ("Set of input files has changed").
REPO_PATH = Path(os.path.relpath(REPO))


def _load(module):
    """A stdlib-only module of the package, by file path: Snakemake's own process need not
    have bvhtune's dependencies (with --sdm conda the jobs have them, not it)."""
    name = f"_bvhtune_{Path(module).name}"
    spec = importlib.util.spec_from_file_location(
        name, REPO / "src" / "bvhtune" / f"{module}.py"
    )
    loaded = importlib.util.module_from_spec(spec)
    sys.modules[name] = loaded  # dataclasses look their module up
    spec.loader.exec_module(loaded)
    return loaded


contracts = _load("contracts")
scene_detail_module = _load("scene/detail")


# The software environment of every rule, used with `--sdm conda` (snakemake --lint
# asks every rule to name one); the path is relative to the rule files.
CONDA_ENV = "../envs/bvhtune.yaml"

# Without --sdm conda, jobs run the `bvhtune` installed beside the Python that runs
# Snakemake (e.g. .venv/bin), also when that environment is not activated.  With it, the
# rule's conda environment has the dependencies and `bvhtune` runs this repository's
# src/ with that environment's Python (the braces are doubled for shell.prefix's format).
_BIN = Path(sys.executable).parent
if workflow.deployment_settings.deployment_method:
    shell.prefix(
        f"set -euo pipefail; export PYTHONPATH='{REPO / 'src'}':\"${{{{PYTHONPATH:-}}}}\"; "
        'bvhtune() {{ python -m bvhtune.cli.main "$@"; }}; '
    )
elif (_BIN / "bvhtune").exists():
    shell.prefix(f"set -euo pipefail; export PATH='{_BIN}':\"$PATH\"; ")
RESULTS = config["results"]
SCENES = list(config["scenes"])
OBJECTIVES = list(config["search"]["objectives"])
N_CAMERAS = config["cameras"]
MEASUREMENT = config["measurement"]
SEARCH = config["search"]
EVALUATION = config["evaluation"]
FIGURES = config["figures"]
PREVIEW = config["preview"]
PREDICTORS = ["nearest", "rbf"]
#: extra resources of every timing job (cluster executors: an exclusive node)
TIMING_RESOURCES = dict(config["timing_resources"])


wildcard_constraints:
    scene="|".join(SCENES),


def _hardware_threads():
    """The threads a job may start: numba's pool, NUMBA_NUM_THREADS or every CPU."""
    try:
        return int(os.environ.get("NUMBA_NUM_THREADS") or os.cpu_count() or 1)
    except ValueError:
        return os.cpu_count() or 1


def note(message):
    """A decision the workflow took for the user, printed once before any job runs."""
    print(f"note: {message}", file=sys.stderr)


def _check_config():
    """What the schema cannot say: names that must refer to configured things, and
    limits of this machine."""
    threads = MEASUREMENT["threads"]
    if threads is not None and threads > _hardware_threads():
        raise ValueError(
            f"config measurement.threads: {threads}, but this machine runs at most "
            f"{_hardware_threads()} threads (numba's thread pool: os.cpu_count() or "
            f"NUMBA_NUM_THREADS); use null for all of them.  On a cluster the limit is "
            f"that of the node that reads the workflow, so give the nodes' own count"
        )
    for scene in SCENES:
        path = REPO / config["scene_dir"] / f"{scene}.yaml"
        if not path.is_file():
            raise ValueError(f"config scenes: no scene file {path} for scene {scene!r}")
        # the stages name their outputs by the scene's `name` (default: the file stem)
        name = (yaml.safe_load(path.read_text()) or {}).get("name", scene)
        if name != scene:
            raise ValueError(
                f"{path}: name {name!r} differs from the file name; the workflow finds a "
                f"scene's file by its name, so rename one of them"
            )
    if isinstance(config["detail"], dict):
        unknown = sorted(set(config["detail"]) - set(SCENES))
        if unknown:
            raise ValueError(
                f"config detail: {unknown} are not among the scenes {SCENES}"
            )
    for figure in ("fig2", "fig5"):
        if FIGURES[figure]["scene"] not in SCENES:
            # a profile whose scene list changed still runs: the figure shows the first scene
            note(
                f"config figures.{figure}.scene: {FIGURES[figure]['scene']!r} is not among "
                f"the scenes {SCENES}; {figure} shows {SCENES[0]!r}"
            )
            FIGURES[figure]["scene"] = SCENES[0]
    if FIGURES["fig2"]["camera"] >= N_CAMERAS:
        raise ValueError(
            f"config figures.fig2.camera: {FIGURES['fig2']['camera']} but there are "
            f"{N_CAMERAS} cameras"
        )
    if PREVIEW["camera"] >= N_CAMERAS:
        raise ValueError(
            f"config preview.camera: {PREVIEW['camera']} but there are {N_CAMERAS} cameras"
        )
    for figure, key in (("fig5", "objective"), ("fig8", "objective")):
        if FIGURES[figure][key] not in OBJECTIVES:
            raise ValueError(
                f"config figures.{figure}.{key}: {FIGURES[figure][key]!r} is not searched "
                f"(search.objectives is {OBJECTIVES})"
            )
    missing = [o for o in ("render_time", "total_time") if o not in OBJECTIVES]
    if missing and OBJECTIVES != ["render_cost"]:
        raise ValueError(
            f"config search.objectives must contain {missing[0]!r}: the figures "
            f"(Fig. 2, 4, 6, 7, 9, 10) compare both of the paper's objectives (or be "
            f"[render_cost] alone: the deterministic twin, config/cost.yaml)"
        )
    if missing:
        note(
            "search.objectives is [render_cost]: the deterministic twin (config/cost.yaml); "
            "Fig. 6/7 and 9/10 show render_cost"
        )
    n_train = round(EVALUATION["train_fraction"] * N_CAMERAS)
    if not 1 <= n_train < N_CAMERAS:
        raise ValueError(
            f"config evaluation.train_fraction {EVALUATION['train_fraction']} of "
            f"{N_CAMERAS} cameras leaves {n_train} for training and "
            f"{N_CAMERAS - n_train} for validation; both need at least one"
        )
    if FIGURES["fig5"]["split"] >= EVALUATION["splits"]:
        raise ValueError(
            f"config figures.fig5.split: {FIGURES['fig5']['split']} but there are "
            f"{EVALUATION['splits']} splits"
        )


_check_config()


# -- scenes -------------------------------------------------------------------------------
def scene_file(scene):
    """The scene file of ``scene`` (inside the repository, relative to the working
    directory; an absolute scene_dir stays absolute)."""
    return str(REPO_PATH / config["scene_dir"] / f"{scene}.yaml")


def scene_input(wildcards):
    return scene_file(wildcards.scene)


def scene_detail(scene):
    """The level of detail of a scene as the number bvhtune records, or None (the file's
    own, or a scene of meshes): bvhtune.scene.detail resolves `paper`, in one place."""
    return scene_detail_module.profile_detail(
        scene_file(scene), config["detail"], scene
    )


def detail_argument(wildcards):
    detail = scene_detail(wildcards.scene)
    return "" if detail is None else f"--detail {detail!r}"


def artifact_path(name, **wildcards):
    """The path of a bvhtune.contracts artifact below RESULTS; wildcards not given stay
    Snakemake wildcards ({scene})."""
    return contracts.path(name, RESULTS, **wildcards)


def artifacts(*names):
    """{name: path} of bvhtune.contracts artifacts (a rule's named outputs)."""
    return {name: artifact_path(name) for name in names}


def stage_code(stage, *plots):
    """The source files a stage's results depend on (bvhtune.contracts.STAGES), and the
    plotting modules ``plots`` that draw a figure, as inputs: editing one reruns exactly
    the results it can change."""
    files = contracts.stage_code(stage, REPO_PATH / "src" / "bvhtune")
    files += [str(REPO_PATH / "src" / "bvhtune" / "plots" / f"{m}.py") for m in plots]
    return sorted(set(files))


def stage_tables(stage, prefix=None):
    """Every artifact a stage writes (tables and metadata), below RESULTS or ``prefix``."""
    root = RESULTS if prefix is None else prefix
    return [contracts.path(a.name, root) for a in contracts.stage_artifacts(stage)]


def cameras_csv(scene):
    return artifact_path("cameras", scene=scene)


def indicators_csv(scene):
    return artifact_path("indicators", scene=scene)


# -- measurements -------------------------------------------------------------------------
def measurement_arguments(scene):
    """The measurement settings of the tune CLI (identical for the probe and baseline, so
    that they share the measurement cache)."""
    # the profile's keys are the options' names (bvhtune.cli.arguments)
    args = [
        f"--{key.replace('_', '-')} {value}"
        for key, value in MEASUREMENT.items()
        if value is not None
    ]
    detail = scene_detail(scene)
    if detail is not None:
        args.append(f"--detail {detail!r}")
    return " ".join(args)


def scene_measurement_arguments(wildcards):
    return measurement_arguments(wildcards.scene)


def remeasure_argument():
    """--remeasure-repeats when the profile's search.remeasure_repeats is on (§5.2.1)."""
    return "--remeasure-repeats" if SEARCH.get("remeasure_repeats") else ""


def objective_arguments():
    return " ".join(f"--objective {o}" for o in OBJECTIVES)


def timing_threads():
    """Cores a timing job claims: every core the workflow may use, so no other job runs
    beside it (the render threads themselves are measurement.threads).  Without --cores
    (e.g. `snakemake --report`, where nothing runs) it is 1; on a cluster, give --cores
    the cores of one node."""
    try:
        return workflow.cores
    except WorkflowError:
        return 1


CACHE = artifact_path("cache")


# -- baselines ----------------------------------------------------------------------------
def camera_chunks():
    """Camera indices split into the chunks one tune job searches."""
    size = SEARCH["cameras_per_job"]
    return [list(range(k, min(k + size, N_CAMERAS))) for k in range(0, N_CAMERAS, size)]


CHUNKS = range(len(camera_chunks()))


def camera_name(camera):
    """The {camera} of a trace file: 4 digits."""
    return f"{int(camera):04d}"


def trace_file(scene, objective, camera, probe=False):
    """Path of a trace file (bvhtune.tune.baseline.trace_path)."""
    if probe:
        return artifact_path("probe_trace", scene=scene, objective=objective)
    return artifact_path(
        "trace", scene=scene, objective=objective, camera=camera_name(camera)
    )


def chunk_cameras(wildcards):
    """The --camera options of a tune job: the cameras of its chunk."""
    return " ".join(f"--camera {k}" for k in camera_chunks()[int(wildcards.chunk)])


def scene_traces(scene):
    """A scene's searches: its tune jobs' chunk directories (artifact ``tune_chunk``), which
    hold its trace files and nothing else; the CLIs read the ``camera_*.json`` below them
    (bvhtune.tune.store.iter_trace_files)."""
    return [
        artifact_path("tune_chunk", scene=scene, chunk=chunk)
        for chunk in range(len(camera_chunks()))
    ]


def all_traces():
    """Every search of the configuration, as its tune jobs' chunk directories: the CLIs
    read exactly the trace files below these (Snakemake empties a directory output before
    its job reruns, so no stale trace of an earlier configuration is among them)."""
    return [path for scene in SCENES for path in scene_traces(scene)]


def probe_traces(scene):
    return [trace_file(scene, o, 0, probe=True) for o in OBJECTIVES]


def tune_out_dir(wildcards, output):
    """--out of `bvhtune tune`: the directory above traces/<scene>/<objective>/."""
    return str(Path(output[0]).parents[3])


#: the profile's evaluation.rbf keys -> the options of bvhtune.cli.arguments.add_rbf_arguments
RBF_OPTIONS = {
    "features": "--rbf-features",
    "width": "--rbf-width",
    "learning_rate": "--learning-rate",
    "epochs": "--epochs",
    "decay": "--decay",
    "step": "--step",
}


def rbf_arguments():
    """The evaluation's RBF model (§4.2) as options of `bvhtune evaluate` and `bvhtune
    tradeoff`; a key the profile leaves out is the estimator's default (get_params)."""
    rbf = EVALUATION["rbf"]
    return " ".join(
        f"{option} {rbf[key]}" for key, option in RBF_OPTIONS.items() if key in rbf
    )


# -- figures ------------------------------------------------------------------------------
def figure(name):
    """PNG and PDF of a figure."""
    return [artifact_path("figure", figure=name, ext=ext) for ext in ("png", "pdf")]


FIGURE_NAMES = [
    "fig2",
    "fig4",
    "fig5",
    "fig6",
    "fig7",
    "fig8",
    "fig9",
    "fig10",
    "previews",
]


def all_figures():
    return [path for name in FIGURE_NAMES for path in figure(name)]


def scene_targets(wildcards):
    """Everything one scene produces on its own (before the pooled evaluation)."""
    scene = wildcards.scene
    return [
        cameras_csv(scene),
        indicators_csv(scene),
        artifact_path("scene_info", scene=scene),
        artifact_path("preview", scene=scene),
        *scene_traces(scene),
    ]


#: the camera normalisations the evaluation is also run under, besides the profile's own
OTHER_NORMALISATIONS = [
    r
    for r in EVALUATION["camera_normalisations"]
    if r != config["indicators"]["camera_normalisation"]
]


def one_of(values):
    """A wildcard constraint matching exactly ``values`` (none: matching nothing)."""
    import re

    return "|".join(re.escape(str(v)) for v in values) or "(?!x)x"


#: the values of every wildcard of a rule's output, for every_result (rule files add theirs)
RESULT_WILDCARDS = {
    "scene": SCENES,
    "reading": OTHER_NORMALISATIONS,
    "chunk": list(CHUNKS),
    "objective": OBJECTIVES,
    "camera": [camera_name(k) for k in range(N_CAMERAS)],
}


def normalisation_dir(reading):
    """Where the evaluation under another camera normalisation goes."""
    return f"{RESULTS}/camera_normalisation/{reading}"


def normalisation_file(reading, name):
    """An evaluation or metric artifact of the run under another camera normalisation."""
    return contracts.path(name, normalisation_dir(reading))


def every_result():
    """Every file a rule makes, intermediate or final, except logs and benchmarks (they
    record how a run went; a tune job rerun to remake a benchmark would time a replay).

    Snakemake (since 7.7) does not rebuild a deleted intermediate file while the files
    made from it are present: only a file a target asks for is checked for being missing.
    So `all` asks for every one of them, and deleting any (a cameras.csv, a trace,
    evaluation/, a trade-off table) reruns the job that made it and every job downstream.
    """
    files = []
    for r in workflow.rules:
        for pattern in r.output:
            # each wildcard over its values (RESULT_WILDCARDS; constraints stripped)
            files.extend(
                expand(strip_wildcard_constraints(pattern), **RESULT_WILDCARDS)
            )
    return list(dict.fromkeys(files))


def config_yaml(values):
    """The configuration as YAML (Snakemake's config types as plain YAML)."""
    import json

    return yaml.safe_dump(json.loads(json.dumps(values)), sort_keys=False)


# -- confirmation (issue 15) --------------------------------------------------------------
CONFIRM = config["confirm"]
INTERVALS = config["intervals"]
#: confirm.repeats 0 turns the confirmation stage off (single measurements only)
CONFIRMING = CONFIRM["repeats"] > 0


def tune_job(scene, chunk):
    """The name of a tune job (one per scene and chunk of cameras): its drift
    table and benchmark are named by it."""
    return f"tune_{scene}_{chunk}"


def tune_jobs():
    """The names of the tune jobs: their drift tables."""
    return [tune_job(scene, chunk) for scene in SCENES for chunk in CHUNKS]


def drift_file(job):
    return artifact_path("drift", job=job)


def measuring_jobs():
    """The timing jobs, probes aside, that summary.md reports on (their drift tables and
    benchmark files are named by them): the tune jobs and evaluations, Morris and the
    reduced searches when on, and with the confirmation on, its jobs, its trade studies
    and the trade-off studies that measure (their drift makes the summary wait for them).
    Call it inside an input function: the later rule files define SENSITIVE and REDUCING.
    """
    return [
        *tune_jobs(),
        "evaluate",
        *[f"evaluate_{reading}" for reading in OTHER_NORMALISATIONS],
        *([f"confirm_{scene}" for scene in SCENES] if CONFIRMING else []),
        *(["confirm_trade"] if _trade_scenes("trade") else []),
        *(["confirm_frame_size"] if _trade_scenes("frame_size") else []),
        *(
            [f"sensitivity_morris_{scene}" for scene in SENS_SCENES]
            if SENSITIVE
            else []
        ),
        *([f"reduced_{scene}" for scene in SENS_SCENES] if REDUCING else []),
        *(
            ["tradeoff_hybrid_run", "tradeoff_model_size", "tradeoff_repeats"]
            if CONFIRMING
            else []
        ),
    ]


def summary_benchmarks(wildcards):
    """The benchmark files of the probes and of every measuring job the summary reports."""
    jobs = [f"probe_{scene}" for scene in SCENES] + measuring_jobs()
    return [f"{RESULTS}/benchmarks/{job}.tsv" for job in jobs]


def confirmed_input():
    """The metrics' confirmed medians, when the confirmation runs (else nothing)."""
    return [artifact_path("confirmed_medians")] if CONFIRMING else []


def _trade_scenes(study):
    """The scenes of a confirmation trade study (confirm.trade / confirm.frame_size) that
    the profile has; none when the confirmation is off."""
    if not CONFIRMING:
        return []
    return [s for s in CONFIRM[study]["scenes"] if s in SCENES]


def confirm_trade_input():
    """The trade studies' tables the summary reports (none when they are off)."""
    files = []
    if _trade_scenes("trade"):
        files.append(artifact_path("confirm_trade"))
    if _trade_scenes("frame_size"):
        files.append(artifact_path("frame_size_agreement"))
    return files


def summary_trust_arguments(wildcards, input):
    """`bvhtune summary`'s options for issue 15's sections."""
    args = []
    drift = [input.drift] if isinstance(input.drift, str) else list(input.drift)
    if drift:
        args.append("--drift " + " ".join(drift))
    if input.confirm_meta:
        args.append("--confirm-meta " + " ".join(input.confirm_meta))
    for path in input.trade:
        option = (
            "--frame-size" if path.endswith("frame_size.csv") else "--confirm-trade"
        )
        args.append(f"{option} {path}")
    return " ".join(args)


# -- which parameters matter (issue 18; constants in sensitivity.smk) ---------------------
def reduced_cameras(n, m):
    """``m`` cameras evenly spaced along a path of ``n`` (cell centres): the reduced
    searches' cameras, which the ranking leaves out (no leak from them into it)."""
    return sorted({min(n - 1, int((i + 0.5) * n / m)) for i in range(m)})


def sens_file(name, scene="{sens_scene}"):
    return artifact_path(name, scene=scene)


def reduced_traces(scene):
    return [
        artifact_path(
            "reduced_trace", scene=scene, objective=o, k=f"{k:02d}", camera=f"{c:04d}"
        )
        for o in REDUCED_OBJECTIVES
        for k in REDUCED_KS
        for c in REDUCED_CAMERAS
    ]


def sensitivity_summary_input():
    """The tables summary.md's "Which parameters matter" section reads (none when off)."""
    if not SENSITIVE:
        return []
    files = [sens_file(n, s) for s in SENS_SCENES for n in ("top_sets", "surrogates")]
    reduced = [artifact_path("reduced_summary"), artifact_path("reduced_rbf_summary")]
    return files + (reduced if REDUCING else [])


def sensitivity_frontier_input():
    """The reduced searches' tables and the reduced RBF's predictions, for the trade-off
    frontier (none when the reduced searches are off)."""
    if not REDUCING:
        return []
    return [artifact_path("reduced_traces"), artifact_path("reduced_recommended")] + [
        sens_file("reduced_rbf", s) for s in SENS_SCENES
    ]


def figure_objective(objective):
    """The objective a figure of the paper shows: its own (render_time for Fig. 6/7,
    total_time for Fig. 9/10), or render_cost in the deterministic twin."""
    return objective if objective in OBJECTIVES else OBJECTIVES[0]
