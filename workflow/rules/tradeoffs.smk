# Trading speed for accuracy (README, "Trading speed for accuracy"): four studies around
# the paper's single points, each a tidy table and a figure.
#
#   tradeoff_hybrid_run  the ε-greedy hybrid tuner (§4) run along every configured scene's
#                        camera path; renders what the measurement cache lacks: timing job
#   tradeoff_frontier    overhead beyond the roofline against the roofline reached, every
#                        strategy (recommended, predictions, search stopped after k, hybrid
#                        extrapolated and run); computes only
#   tradeoff_model_size  RBF feature counts and table sizes through the evaluation protocol;
#                        renders predictions nobody measured: timing job
#   tradeoff_repeats     repeats per measurement against ranking stability; re-measures the
#                        searches' best configurations: timing job
#
# Layout: <RESULTS>/tradeoffs/*.csv|json, <RESULTS>/figures/tradeoff_*.png|pdf; each timing
# job's drift (issue 15) at <RESULTS>/drift/tradeoff_<study>.csv.  Like every
# measuring job, the timing jobs append to the undeclared measurement cache <RESULTS>/cache
# (their own segments).  The figures read only the summary tables.

TRADEOFFS = config["tradeoffs"]
#: study -> (the figure's name for `bvhtune tradeoff plot`, the summary table it draws)
TRADEOFF_FIGURES = {
    "frontier": ("frontier", "frontier_summary"),
    "hybrid_run": ("hybrid-run", "hybrid_run_summary"),
    "model_size": ("model-size", "model_size_summary"),
    "repeats": ("repeats", "repeats_summary"),
}
RESULT_WILDCARDS["study"] = list(TRADEOFF_FIGURES)
#: PNG and PDF of every trade-off figure (for `rule all`)
TRADEOFF_FIGURE_FILES = [
    path for name in TRADEOFF_FIGURES for path in figure(f"tradeoff_{name}")
]
# the scenes and objectives of each study: its configured list, or all of them
TRADEOFF_SCENES = {
    study: (
        SCENES
        if TRADEOFFS[study]["scenes"] is None
        else list(TRADEOFFS[study]["scenes"])
    )
    for study in ("hybrid", "repeats")
}
TRADEOFF_OBJECTIVES = {
    study: (
        OBJECTIVES
        if TRADEOFFS[study]["objectives"] is None
        else list(TRADEOFFS[study]["objectives"])
    )
    for study in ("hybrid", "model_size", "repeats")
}


#: what the studies that measure read, and how they name a scene's files (functions, so
#: that "{scene}" reaches the CLI unexpanded)
STUDY_INPUT = dict(
    traces=all_traces(),
    cameras=[cameras_csv(scene) for scene in SCENES],
    scenes=[scene_file(scene) for scene in SCENES],
    code=stage_code("tradeoffs"),
)
STUDY_PARAMS = dict(
    out=lambda wildcards, output: str(Path(output[0]).parent),
    scene_path=lambda wildcards: scene_file("{scene}"),
    cameras_path=lambda wildcards: cameras_csv("{scene}"),
    indicators_path=lambda wildcards: indicators_csv("{scene}"),
)

# What the schema cannot say: names that must refer to configured things.  A profile in
# which only `scenes:` changed still runs: a study's scenes that are not configured are
# left out, and a study left with none runs on every configured scene (with a note).
for _study, _scenes in TRADEOFF_SCENES.items():
    _missing = sorted(set(_scenes) - set(SCENES))
    if _missing:
        _kept = [s for s in _scenes if s in SCENES] or SCENES
        note(
            f"config tradeoffs.{_study}.scenes: {_missing} are not among the scenes "
            f"{SCENES}; the study runs on {_kept}"
        )
        TRADEOFF_SCENES[_study] = _kept
for _study, _objectives in TRADEOFF_OBJECTIVES.items():
    if set(_objectives) - set(OBJECTIVES):
        raise ValueError(
            f"config tradeoffs.{_study}.objectives: "
            f"{sorted(set(_objectives) - set(OBJECTIVES))} are not searched "
            f"(search.objectives is {OBJECTIVES})"
        )
#: --scenes of each study's figure: the drawing order of its panels
STUDY_SCENES = {
    "frontier": f"--scenes {' '.join(SCENES)}",
    "hybrid_run": "--scenes "
    + " ".join(s for s in SCENES if s in TRADEOFF_SCENES["hybrid"]),
    "model_size": "",
    "repeats": "",
}
#: the hybrid run's starts; the warm start learns from the other scenes' baselines
HYBRID_STARTS = list(TRADEOFFS["hybrid"]["starts"])
if "warm" in HYBRID_STARTS and len(SCENES) < 2:
    HYBRID_STARTS = [s for s in HYBRID_STARTS if s != "warm"] or ["empty"]
    note(
        "config tradeoffs.hybrid.starts: the warm start learns from the other scenes' "
        f"baselines, and there is only one scene; it is skipped (starts: {HYBRID_STARTS})"
    )


rule tradeoff_hybrid_run:
    """Study 2: the ε-greedy hybrid tuner along each scene's camera path, its models
    trained online from empty and warm-started from the other scenes' baselines."""
    input:
        **STUDY_INPUT,
        indicators=[indicators_csv(scene) for scene in SCENES],
    output:
        **artifacts("hybrid_run", "hybrid_run_summary", "hybrid_run_meta"),
        drift=drift_file("tradeoff_hybrid_run"),
    log:
        f"{RESULTS}/logs/tradeoffs/hybrid_run.log",
    benchmark:
        f"{RESULTS}/benchmarks/tradeoff_hybrid_run.tsv"
    conda:
        CONDA_ENV
    threads: timing_threads()
    resources:
        **TIMING_RESOURCES,
        timing=1,
    params:
        **STUDY_PARAMS,
        cache=CACHE,
        scenes=" ".join(TRADEOFF_SCENES["hybrid"]),
        objectives=" ".join(TRADEOFF_OBJECTIVES["hybrid"]),
        epsilons=" ".join(map(str, TRADEOFFS["epsilons"])),
        predictors=" ".join(map(str, TRADEOFFS["hybrid"]["predictors"])),
        starts=" ".join(map(str, HYBRID_STARTS)),
        runs=TRADEOFFS["hybrid"]["runs"],
        seed=TRADEOFFS["hybrid"]["seed"],
        rbf=rbf_arguments(),
        drift_repeats=CONFIRM["drift_repeats"],
    shell:
        "bvhtune tradeoff hybrid-run --traces {input.traces}"
        " --scene-path '{params.scene_path}' --cameras-path '{params.cameras_path}'"
        " --indicators '{params.indicators_path}'"
        " --cache {params.cache} --writer tradeoff-hybrid --scenes {params.scenes}"
        " --objectives {params.objectives} --epsilons {params.epsilons}"
        " --predictors {params.predictors} --starts {params.starts} --runs {params.runs}"
        " --seed {params.seed} {params.rbf} --drift {output.drift}"
        " --drift-repeats {params.drift_repeats} --out {params.out} > {log} 2>&1"


rule tradeoff_frontier:
    """Study 1: every strategy's overhead beyond the roofline against the fraction of the
    roofline it reaches, per scene and pooled."""
    input:
        evaluation=[
            artifact_path(name)
            for name in ("searches", "evaluation_recommended", "predictions")
        ],
        hybrid=artifact_path("hybrid_run"),
        # issue 18: reduced searches and the RBF on the reduced action spaces
        reduced=sensitivity_frontier_input(),
        code=stage_code("tradeoffs"),
    output:
        **artifacts("frontier", "frontier_summary"),
    log:
        f"{RESULTS}/logs/tradeoffs/frontier.log",
    conda:
        CONDA_ENV
    params:
        out=lambda wildcards, output: str(Path(output[0]).parent),
        caps=" ".join(map(str, TRADEOFFS["iteration_caps"])),
        epsilons=" ".join(map(str, TRADEOFFS["epsilons"])),
        reduced=lambda wildcards, input: (
            "--reduced " + " ".join(input.reduced) if input.reduced else ""
        ),
    shell:
        "bvhtune tradeoff frontier --evaluation {input.evaluation}"
        " --hybrid-run {input.hybrid} --caps {params.caps} --epsilons {params.epsilons}"
        " {params.reduced} --out {params.out} > {log} 2>&1"


rule tradeoff_model_size:
    """Study 3: RBF feature counts and nearest-neighbour table sizes against prediction
    quality, memory and query time, on the evaluation's splits."""
    input:
        **STUDY_INPUT,
        splits=artifact_path("splits"),
        indicators=[indicators_csv(scene) for scene in SCENES],
    output:
        **artifacts(
            "model_size",
            "model_size_predictions",
            "model_size_summary",
            "model_size_meta",
        ),
        drift=drift_file("tradeoff_model_size"),
    log:
        f"{RESULTS}/logs/tradeoffs/model_size.log",
    benchmark:
        f"{RESULTS}/benchmarks/tradeoff_model_size.tsv"
    conda:
        CONDA_ENV
    threads: timing_threads()
    resources:
        **TIMING_RESOURCES,
        timing=1,
    params:
        **STUDY_PARAMS,
        cache=CACHE,
        objectives=" ".join(TRADEOFF_OBJECTIVES["model_size"]),
        features=" ".join(map(str, TRADEOFFS["model_size"]["rbf_features"])),
        fractions=" ".join(map(str, TRADEOFFS["model_size"]["table_fractions"])),
        seed=TRADEOFFS["model_size"]["seed"],
        ridge=EVALUATION["ridge_alpha"],
        rbf=rbf_arguments(),
        drift_repeats=CONFIRM["drift_repeats"],
    shell:
        "bvhtune tradeoff model-size --traces {input.traces} --splits {input.splits}"
        " --scene-path '{params.scene_path}' --cameras-path '{params.cameras_path}'"
        " --indicators '{params.indicators_path}'"
        " --cache {params.cache} --writer tradeoff-model-size"
        " --objectives {params.objectives} --features {params.features}"
        " --table-fractions {params.fractions} --seed {params.seed}"
        " --ridge-alpha {params.ridge} {params.rbf} --drift {output.drift}"
        " --drift-repeats {params.drift_repeats} --out {params.out} > {log} 2>&1"


rule tradeoff_repeats:
    """Study 4: the searches' best configurations re-measured with 1, 3, 5 repeats:
    ranking stability against what the repeats cost."""
    input:
        **STUDY_INPUT,
    output:
        **artifacts(
            "repeats_raw",
            "repeats_candidates",
            "repeats_stability",
            "repeats_retest",
            "repeats_summary",
            "repeats_meta",
        ),
        drift=drift_file("tradeoff_repeats"),
    log:
        f"{RESULTS}/logs/tradeoffs/repeats.log",
    benchmark:
        f"{RESULTS}/benchmarks/tradeoff_repeats.tsv"
    conda:
        CONDA_ENV
    threads: timing_threads()
    resources:
        **TIMING_RESOURCES,
        timing=1,
    params:
        **STUDY_PARAMS,
        scenes=" ".join(TRADEOFF_SCENES["repeats"]),
        objectives=" ".join(TRADEOFF_OBJECTIVES["repeats"]),
        cameras=TRADEOFFS["repeats"]["cameras_per_scene"],
        top_k=TRADEOFFS["repeats"]["top_k"],
        repeats=" ".join(map(str, TRADEOFFS["repeats"]["repeats"])),
        trials=TRADEOFFS["repeats"]["trials"],
        seed=TRADEOFFS["repeats"]["seed"],
        drift_repeats=CONFIRM["drift_repeats"],
    shell:
        "bvhtune tradeoff repeats --traces {input.traces}"
        " --scene-path '{params.scene_path}' --cameras-path '{params.cameras_path}'"
        " --scenes {params.scenes} --objectives {params.objectives}"
        " --cameras-per-scene {params.cameras} --top-k {params.top_k}"
        " --repeats {params.repeats} --trials {params.trials} --seed {params.seed}"
        " --drift {output.drift} --drift-repeats {params.drift_repeats}"
        " --out {params.out} > {log} 2>&1"


# The figures: each reads its study's summary table and the plotting modules only.
wildcard_constraints:
    study=one_of(TRADEOFF_FIGURES),


rule fig_tradeoff:
    """A trade-off study's figure from its summary table."""
    input:
        table=lambda wildcards: artifact_path(TRADEOFF_FIGURES[wildcards.study][1]),
        code=stage_code("figures", "tradeoffs"),
    output:
        png=report(
            figure("tradeoff_{study}")[0],
            category="Figures",
            subcategory="Trading speed for accuracy",
        ),
        pdf=figure("tradeoff_{study}")[1],
    log:
        f"{RESULTS}/logs/figures/tradeoff_{{study}}.log",
    localrule: True
    conda:
        CONDA_ENV
    params:
        figure=lambda wildcards: TRADEOFF_FIGURES[wildcards.study][0],
        scenes=lambda wildcards: STUDY_SCENES[wildcards.study],
    shell:
        "bvhtune tradeoff plot {params.figure} --table {input.table} {params.scenes}"
        " --out {output} > {log} 2>&1"


rule tradeoffs:
    """Every trade-off table and figure."""
    input:
        TRADEOFF_FIGURE_FILES,
