# The evaluation protocol of §5.2.1 and the metrics of §5.1-5.2.  `evaluate` trains the
# nearest-neighbour table (§4.1) and the RBF model (§4.2) on random 80/20 splits of the
# cameras, pooled over the scenes, and measures every predicted configuration on its
# validation camera (from the traces or the measurement cache where it was measured
# before, else by rendering): a timing job.  `metrics` only computes.


#: the evaluate rule's parameters, shared by its runs under the other camera normalisations
EVALUATE_PARAMS = dict(
    traces=traces_dir,
    out=lambda wildcards, output: str(Path(output[0]).parent),
    cache=CACHE,
    # functions, so that "{scene}" reaches the CLI unexpanded
    scene_path=lambda wildcards: f"{REPO_PATH / config['scene_dir']}/{{scene}}.yaml",
    cameras_path=lambda wildcards: f"{RESULTS}/{{scene}}/cameras.csv",
    indicators_path=lambda wildcards: f"{RESULTS}/{{scene}}/indicators.csv",
    objectives=" ".join(OBJECTIVES),
    splits=EVALUATION["splits"],
    fraction=EVALUATION["train_fraction"],
    seed=EVALUATION["seed"],
    features=EVALUATION["rbf"]["features"],
    width=EVALUATION["rbf"]["width"],
    rate=EVALUATION["rbf"]["learning_rate"],
    epochs=EVALUATION["rbf"]["epochs"],
    decay=EVALUATION["rbf"]["decay"],
    step=EVALUATION["rbf"]["step"],
    also_step=(
        f"--rbf-also-step {EVALUATION['rbf']['also_step']}"
        if EVALUATION["rbf"].get("also_step")
        else ""
    ),
    ridge=EVALUATION["ridge_alpha"],
)
EVALUATE_INPUT = dict(
    traces=checked_traces,
    cameras=[cameras_csv(scene) for scene in SCENES],
    indicators=[f"{RESULTS}/{scene}/indicators.csv" for scene in SCENES],
    scenes=[scene_file(scene) for scene in SCENES],
)
EVALUATE_SHELL = (
    "bvhtune evaluate --traces {params.traces} --objectives {params.objectives}"
    " --splits {params.splits} --train-fraction {params.fraction} --seed {params.seed}"
    " --scene-path '{params.scene_path}' --cameras-path '{params.cameras_path}'"
    " --indicators '{params.indicators_path}' {params.reading}"
    " --cache {params.cache} --rbf-features {params.features}"
    " --rbf-width {params.width} --learning-rate {params.rate}"
    " --epochs {params.epochs} --decay {params.decay} --step {params.step}"
    " {params.also_step}"
    " --ridge-alpha {params.ridge} --out {params.out} > {log} 2>&1"
)


rule evaluate:
    """Splits, training, and the measured predictions (§5.2.1)."""
    input:
        **EVALUATE_INPUT,
    output:
        [f"{RESULTS}/evaluation/{name}" for name in EVALUATION_FILES],
    log:
        f"{RESULTS}/logs/evaluate.log",
    benchmark:
        f"{RESULTS}/benchmarks/evaluate.tsv"
    conda:
        CONDA_ENV
    threads: timing_threads()
    resources:
        **TIMING_RESOURCES,
        timing=1,
    params:
        **EVALUATE_PARAMS,
        reading="",  # the states as the indicators stage wrote them (the profile's reading)
    shell:
        EVALUATE_SHELL


rule metrics:
    """The §5.1-5.2 metric tables the figures read."""
    input:
        [f"{RESULTS}/evaluation/{name}" for name in EVALUATION_FILES],
    output:
        [f"{RESULTS}/metrics/{name}.csv" for name in METRIC_TABLES],
    log:
        f"{RESULTS}/logs/metrics.log",
    conda:
        CONDA_ENV
    params:
        evaluation=lambda wildcards, input: str(Path(input[0]).parent),
        out=lambda wildcards, output: str(Path(output[0]).parent),
    shell:
        "bvhtune metrics --evaluation {params.evaluation} --out {params.out} > {log} 2>&1"


# The same evaluation under the other readings of the camera range (evaluation.
# camera_normalisations; docs/predictors.md): same splits, seeds and models, the states
# normalised again from the indicator tables' raw columns.  Predictions no search or
# earlier evaluation measured are rendered (timing jobs); summary.md reports each.
for _reading in OTHER_NORMALISATIONS:
    _name = _reading.replace(".", "_")

    rule:
        name:
            f"evaluate_{_name}"
        input:
            **EVALUATE_INPUT,
        output:
            [
                normalisation_file(_reading, "evaluation", name)
                for name in EVALUATION_FILES
            ],
        log:
            f"{RESULTS}/logs/evaluate_{_name}.log",
        benchmark:
            f"{RESULTS}/benchmarks/evaluate-{_name}.tsv"
        conda:
            CONDA_ENV
        threads: timing_threads()
        resources:
            **TIMING_RESOURCES,
            timing=1,
        params:
            **EVALUATE_PARAMS,
            reading=f"--camera-normalisation {_reading}",
        shell:
            EVALUATE_SHELL

    rule:
        name:
            f"metrics_{_name}"
        input:
            [
                normalisation_file(_reading, "evaluation", name)
                for name in EVALUATION_FILES
            ],
        output:
            [
                normalisation_file(_reading, "metrics", f"{name}.csv")
                for name in METRIC_TABLES
            ],
        log:
            f"{RESULTS}/logs/metrics_{_name}.log",
        conda:
            CONDA_ENV
        params:
            evaluation=lambda wildcards, input: str(Path(input[0]).parent),
            out=lambda wildcards, output: str(Path(output[0]).parent),
        shell:
            "bvhtune metrics --evaluation {params.evaluation} --out {params.out} > {log} 2>&1"
