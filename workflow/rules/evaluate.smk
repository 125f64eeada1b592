# The evaluation protocol of §5.2.1 and the metrics of §5.1-5.2.  `evaluate` trains the
# nearest-neighbour table (§4.1) and the RBF model (§4.2) on random 80/20 splits of the
# cameras, pooled over the scenes, and measures every predicted configuration on its
# validation camera (from the traces or the measurement cache where it was measured
# before, else by rendering): a timing job.  `metrics` only computes.
#
# `evaluate_normalisation` and `metrics_normalisation` are the same under the other
# readings of the camera range (evaluation.camera_normalisations; docs/predictors.md):
# same splits, seeds and models, the states normalised again from the indicator tables'
# raw columns.  Predictions no search or earlier evaluation measured are rendered (timing
# jobs); summary.md reports each.  Each evaluate job measures its drift (issue 15): the
# first scene it renders a prediction of, camera 0's recommended configuration, at its start
# and end (an empty table when every prediction came from the traces or the cache).


wildcard_constraints:
    reading=one_of(OTHER_NORMALISATIONS),


#: the evaluate rules' inputs and parameters (the profile's reading and the others)
EVALUATE_INPUT = dict(
    traces=all_traces(),
    cameras=[cameras_csv(scene) for scene in SCENES],
    indicators=[indicators_csv(scene) for scene in SCENES],
    scenes=[scene_file(scene) for scene in SCENES],
    code=stage_code("evaluate"),
)
EVALUATE_PARAMS = dict(
    out=lambda wildcards, output: str(Path(output[0]).parent),
    cache=CACHE,
    # functions, so that "{scene}" reaches the CLI unexpanded
    scene_path=lambda wildcards: scene_file("{scene}"),
    cameras_path=lambda wildcards: cameras_csv("{scene}"),
    indicators_path=lambda wildcards: indicators_csv("{scene}"),
    objectives=" ".join(OBJECTIVES),
    splits=EVALUATION["splits"],
    fraction=EVALUATION["train_fraction"],
    seed=EVALUATION["seed"],
    rbf=rbf_arguments(),
    also_step=(
        f"--rbf-also-step {EVALUATION['rbf']['also_step']}"
        if EVALUATION["rbf"].get("also_step")
        else ""
    ),
    ridge=EVALUATION["ridge_alpha"],
    drift_repeats=CONFIRM["drift_repeats"],
)


rule evaluate:
    """Splits, training, and the measured predictions (§5.2.1)."""
    input:
        **EVALUATE_INPUT,
    output:
        stage_tables("evaluate"),
        drift=drift_file("evaluate"),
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
        job="evaluate",
    shell:
        "bvhtune evaluate --traces {input.traces} --objectives {params.objectives}"
        " --splits {params.splits} --train-fraction {params.fraction} --seed {params.seed}"
        " --scene-path '{params.scene_path}' --cameras-path '{params.cameras_path}'"
        " --indicators '{params.indicators_path}' {params.reading}"
        " --cache {params.cache} {params.rbf} {params.also_step}"
        " --ridge-alpha {params.ridge} --drift {output.drift} --job {params.job}"
        " --drift-repeats {params.drift_repeats} --out {params.out} > {log} 2>&1"


use rule evaluate as evaluate_normalisation with:
    output:
        stage_tables("evaluate", normalisation_dir("{reading}")),
        drift=drift_file("evaluate_{reading}"),
    log:
        f"{RESULTS}/logs/evaluate_{{reading}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/evaluate_{{reading}}.tsv"
    params:
        reading=lambda wildcards: f"--camera-normalisation {wildcards.reading}",
        job=lambda wildcards: f"evaluate_{wildcards.reading}",


#: the bootstrap intervals' options of `bvhtune metrics` (config intervals)
INTERVAL_ARGUMENTS = (
    f"--n-resamples {INTERVALS['n_resamples']} --confidence {INTERVALS['confidence']}"
    f" --interval-seed {INTERVALS['seed']}"
    + ("" if INTERVALS["resample_splits"] else " --no-resample-splits")
)


rule metrics:
    """The §5.1-5.2 metric tables the figures read: from the confirmed medians when the
    confirmation runs (the single measurements kept as <column>_single), and the 95%
    bootstrap intervals of the headline numbers."""
    input:
        tables=[path for path in stage_tables("evaluate") if path.endswith(".csv")],
        confirmed=confirmed_input(),
        code=stage_code("metrics"),
    output:
        stage_tables("metrics"),
    log:
        f"{RESULTS}/logs/metrics.log",
    conda:
        CONDA_ENV
    params:
        out=lambda wildcards, output: str(Path(output[0]).parent),
        confirmed=lambda wildcards, input: (
            f"--confirmed {input.confirmed}" if input.confirmed else ""
        ),
        intervals=INTERVAL_ARGUMENTS,
    shell:
        "bvhtune metrics --evaluation {input.tables} {params.confirmed}"
        " {params.intervals} --out {params.out} > {log} 2>&1"


use rule metrics as metrics_normalisation with:
    input:
        tables=[
            path
            for path in stage_tables("evaluate", normalisation_dir("{reading}"))
            if path.endswith(".csv")
        ],
        # the other readings keep their single measurements (docs/confirmation.md)
        confirmed=[],
        code=stage_code("metrics"),
    output:
        stage_tables("metrics", normalisation_dir("{reading}")),
    log:
        f"{RESULTS}/logs/metrics_{{reading}}.log",
