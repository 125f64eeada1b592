# Which parameters matter (issue 18, docs/sensitivity.md).
#
#   sensitivity_morris   Morris elementary effects at the start, middle and end cameras of
#                        each scene: timing job (its measurements go to the shared cache;
#                        its drift to <RESULTS>/drift/sensitivity_morris_<scene>.csv)
#   sensitivity_sobol    Sobol indices on a random forest fitted to every measured sample of
#                        the scene (traces and Morris); the reduced searches' ranking from
#                        the samples of every camera but the searched ones; computes only
#   reduced              Nelder-Mead over each scene's top-k parameters, the others at the
#                        recommended values, on cameras left out of the ranking, and the RBF
#                        model trained and queried on each reduced action space: timing job
#                        (its drift: <RESULTS>/drift/reduced_<scene>.csv)
#   reduced_metrics      the reduced searches against the full ones (k = 11: the full search)
#   fig_sensitivity      heatmap (Morris mu*, sigma), ranks along the path, interacting pairs
#
# Layout: <RESULTS>/sensitivity/<scene>/*.csv, <RESULTS>/reduced/..., figures
# sensitivity_<heatmap|path|pairs>_<objective>.  sensitivity.enabled false or
# sensitivity.morris.trajectories 0 turns the stage off (no rule is defined).

SENSITIVITY = config["sensitivity"]
SENSITIVE = SENSITIVITY["enabled"] and SENSITIVITY["morris"]["trajectories"] > 0
SENS_SCENES = SCENES if SENSITIVITY["scenes"] is None else list(SENSITIVITY["scenes"])
_missing = sorted(set(SENS_SCENES) - set(SCENES))
if _missing:
    SENS_SCENES = [s for s in SENS_SCENES if s in SCENES] or SCENES
    note(
        f"config sensitivity.scenes: {_missing} are not among the scenes {SCENES}; the "
        f"study runs on {SENS_SCENES}"
    )
#: the study's objectives: one measurement values all three, so the deterministic twin
#: render_cost comes free beside the timed ones
SENS_OBJECTIVES = list(
    dict.fromkeys(SENSITIVITY["objectives"] or [*OBJECTIVES, "render_cost"])
)
REDUCED = SENSITIVITY["reduced"]
REDUCED_OBJECTIVES = list(REDUCED["objectives"] or OBJECTIVES)
if set(REDUCED_OBJECTIVES) - set(OBJECTIVES):
    raise ValueError(
        f"config sensitivity.reduced.objectives: "
        f"{sorted(set(REDUCED_OBJECTIVES) - set(OBJECTIVES))} are not searched "
        f"(search.objectives is {OBJECTIVES}): the reduced searches are compared with "
        f"the full ones"
    )
#: k = 11 is the full search itself (same seed, iterate for iterate): not run again
REDUCED_KS = sorted(k for k in REDUCED["ks"] if k < 11)
REDUCED_ITERATIONS = REDUCED["iterations"] or SEARCH["iterations"]


REDUCED_CAMERAS = reduced_cameras(
    N_CAMERAS, min(REDUCED["cameras_per_scene"], N_CAMERAS)
)
REDUCING = SENSITIVE and bool(REDUCED_KS) and REDUCED["cameras_per_scene"] > 0
if REDUCING and len(REDUCED_CAMERAS) >= N_CAMERAS:
    raise ValueError(
        f"config sensitivity.reduced.cameras_per_scene: {REDUCED['cameras_per_scene']} "
        f"leaves none of the {N_CAMERAS} cameras to rank the parameters on"
    )
SENS_PLOTS = ["heatmap", "path", "pairs"]


if SENSITIVE:
    RESULT_WILDCARDS["sens_scene"] = SENS_SCENES
    RESULT_WILDCARDS["sens_plot"] = SENS_PLOTS
    RESULT_WILDCARDS["sens_objective"] = SENS_OBJECTIVES

    wildcard_constraints:
        sens_scene=one_of(SENS_SCENES),
        sens_plot=one_of(SENS_PLOTS),
        sens_objective=one_of(SENS_OBJECTIVES),

    rule sensitivity_morris:
        """Morris elementary effects of a scene, measured at the named cameras."""
        input:
            scene=lambda wildcards: scene_file(wildcards.sens_scene),
            cameras=cameras_csv("{sens_scene}"),
            code=stage_code("sensitivity"),
        output:
            samples=sens_file("morris_samples"),
            analysis=sens_file("morris_analysis"),
            drift=drift_file("sensitivity_morris_{sens_scene}"),
        log:
            f"{RESULTS}/logs/{{sens_scene}}/sensitivity_morris.log",
        benchmark:
            f"{RESULTS}/benchmarks/sensitivity_morris_{{sens_scene}}.tsv"
        conda:
            CONDA_ENV
        threads: timing_threads()
        resources:
            **TIMING_RESOURCES,
            timing=1,
        params:
            cache=CACHE,
            positions=" ".join(f"--position {p}" for p in SENSITIVITY["positions"]),
            objectives=" ".join(f"--objective {o}" for o in SENS_OBJECTIVES),
            trajectories=SENSITIVITY["morris"]["trajectories"],
            levels=SENSITIVITY["morris"]["levels"],
            seed=SENSITIVITY["morris"]["seed"],
            measurement=lambda wildcards: measurement_arguments(wildcards.sens_scene),
            drift_repeats=CONFIRM["drift_repeats"],
        shell:
            "bvhtune sensitivity morris --scene {input.scene} --cameras {input.cameras}"
            " {params.positions} {params.objectives} --trajectories {params.trajectories}"
            " --levels {params.levels} --seed {params.seed} {params.measurement}"
            " --cache {params.cache} --writer sensitivity-{wildcards.sens_scene}"
            " --samples {output.samples} --analysis {output.analysis}"
            " --drift {output.drift} --drift-repeats {params.drift_repeats}"
            " --job sensitivity_morris_{wildcards.sens_scene} > {log} 2>&1"

    rule sensitivity_sobol:
        """Sobol indices on a random-forest surrogate of the scene's measured samples, and
        the ranking of the reduced searches (their cameras left out)."""
        input:
            traces=artifact_path("traces"),
            morris=sens_file("morris_samples"),
            cameras=cameras_csv("{sens_scene}"),
            code=stage_code("sensitivity_sobol"),
        output:
            indices=sens_file("sobol_indices"),
            pairs=sens_file("sobol_pairs"),
            top_sets=sens_file("top_sets"),
            surrogates=sens_file("surrogates"),
            ranking=sens_file("ranking"),
        log:
            f"{RESULTS}/logs/{{sens_scene}}/sensitivity_sobol.log",
        benchmark:
            f"{RESULTS}/benchmarks/sensitivity_sobol_{{sens_scene}}.tsv"
        conda:
            CONDA_ENV
        params:
            objectives=" ".join(f"--objective {o}" for o in SENS_OBJECTIVES),
            positions=" ".join(f"--position {p}" for p in SENSITIVITY["positions"]),
            base_samples=SENSITIVITY["sobol"]["base_samples"],
            trees=SENSITIVITY["sobol"]["trees"],
            folds=SENSITIVITY["sobol"]["folds"],
            r2=SENSITIVITY["sobol"]["r2_threshold"],
            share=SENSITIVITY["sobol"]["share"],
            target=SENSITIVITY["sobol"]["target"],
            seed=SENSITIVITY["sobol"]["seed"],
            ranking=" ".join(
                [f"--rank-objective {o}" for o in REDUCED_OBJECTIVES]
                + [f"--hold-out {c}" for c in (REDUCED_CAMERAS if REDUCING else [])]
                + [f"--rank-target {REDUCED['target']}"]
            ),
        shell:
            "bvhtune sensitivity sobol --traces {input.traces} --morris {input.morris}"
            " --cameras {input.cameras} --scene {wildcards.sens_scene} {params.objectives}"
            " {params.positions} --base-samples {params.base_samples} --trees {params.trees}"
            " --folds {params.folds} --r2-threshold {params.r2} --share {params.share}"
            " --target {params.target} --seed {params.seed} {params.ranking}"
            " --indices {output.indices} --pairs {output.pairs}"
            " --top-sets {output.top_sets} --surrogates {output.surrogates}"
            " --ranking {output.ranking} > {log} 2>&1"

    rule fig_sensitivity:
        """A figure of the study, per objective: heatmap (Morris), path (Sobol ST ranks
        along the path) or pairs (Sobol S2)."""
        input:
            tables=lambda wildcards: [
                sens_file(
                    {
                        "heatmap": "morris_analysis",
                        "path": "sobol_indices",
                        "pairs": "sobol_pairs",
                    }[wildcards.sens_plot],
                    scene,
                )
                for scene in SENS_SCENES
            ],
            code=stage_code("figures", "sensitivity"),
        output:
            png=report(
                figure("sensitivity_{sens_plot}_{sens_objective}")[0],
                category="Figures",
                subcategory="Which parameters matter",
            ),
            pdf=figure("sensitivity_{sens_plot}_{sens_objective}")[1],
        log:
            f"{RESULTS}/logs/figures/sensitivity_{{sens_plot}}_{{sens_objective}}.log",
        localrule: True
        conda:
            CONDA_ENV
        params:
            scenes=" ".join(SENS_SCENES),
        shell:
            "bvhtune sensitivity plot {wildcards.sens_plot} --table {input.tables}"
            " --objective {wildcards.sens_objective} --scenes {params.scenes}"
            " --out {output} > {log} 2>&1"


if REDUCING:

    rule reduced:
        """Nelder-Mead over each objective's top-k parameters of the ranking (the others
        at the recommended values), on the cameras the ranking left out."""
        input:
            scene=lambda wildcards: scene_file(wildcards.sens_scene),
            cameras=cameras_csv("{sens_scene}"),
            ranking=sens_file("ranking"),
            traces=artifact_path("traces"),
            code=stage_code("reduced"),
        output:
            traces=reduced_traces("{sens_scene}"),
            rbf=sens_file("reduced_rbf"),
            drift=drift_file("reduced_{sens_scene}"),
        log:
            f"{RESULTS}/logs/{{sens_scene}}/reduced.log",
        benchmark:
            f"{RESULTS}/benchmarks/reduced_{{sens_scene}}.tsv"
        conda:
            CONDA_ENV
        threads: timing_threads()
        resources:
            **TIMING_RESOURCES,
            timing=1,
        params:
            out=lambda wildcards, output: str(Path(output.traces[0]).parents[4]),
            cache=CACHE,
            ks=" ".join(f"--k {k}" for k in REDUCED_KS),
            cameras=" ".join(f"--camera {c}" for c in REDUCED_CAMERAS),
            objectives=" ".join(f"--objective {o}" for o in REDUCED_OBJECTIVES),
            iterations=REDUCED_ITERATIONS,
            seed=SEARCH["seed"],
            measurement=lambda wildcards: measurement_arguments(wildcards.sens_scene),
            remeasure=remeasure_argument(),
            rbf=rbf_arguments(),
            rbf_seed=EVALUATION["seed"],
            drift_repeats=CONFIRM["drift_repeats"],
        shell:
            "bvhtune sensitivity reduced --scene {input.scene} --cameras {input.cameras}"
            " --ranking {input.ranking} {params.ks} {params.cameras} {params.objectives}"
            " --iterations {params.iterations} --seed {params.seed} {params.measurement}"
            " {params.remeasure} --cache {params.cache}"
            " --writer reduced-{wildcards.sens_scene} --out {params.out}"
            " --traces {input.traces} --rbf-predictions {output.rbf} {params.rbf}"
            " --rbf-seed {params.rbf_seed} --drift {output.drift}"
            " --drift-repeats {params.drift_repeats} --job reduced_{wildcards.sens_scene}"
            " > {log} 2>&1"

    rule reduced_metrics:
        """The reduced searches against the full ones: iterations to 95% of the full best
        and the final fraction of the full roofline, per k (11: the full search)."""
        input:
            reduced=[path for scene in SENS_SCENES for path in reduced_traces(scene)],
            traces=artifact_path("traces"),
            recommended=artifact_path("recommended_traces"),
            rbf=[sens_file("reduced_rbf", scene) for scene in SENS_SCENES],
            code=stage_code("reduced_metrics"),
        output:
            **artifacts(
                "reduced_traces",
                "reduced_recommended",
                "reduced_metrics",
                "reduced_summary",
                "reduced_rbf_summary",
            ),
        log:
            f"{RESULTS}/logs/reduced_metrics.log",
        localrule: True
        conda:
            CONDA_ENV
        params:
            full="--full-k" if 11 in REDUCED["ks"] else "",
        shell:
            "bvhtune sensitivity reduced-metrics --reduced {input.reduced}"
            " --traces {input.traces} --recommended {input.recommended} {params.full}"
            " --reduced-traces {output.reduced_traces}"
            " --reduced-recommended {output.reduced_recommended}"
            " --metrics {output.reduced_metrics} --summary {output.reduced_summary}"
            " --rbf-predictions {input.rbf} --rbf-summary {output.reduced_rbf_summary}"
            " > {log} 2>&1"


if SENSITIVE:

    rule sensitivity:
        """Every table and figure of the sensitivity study (and the reduced searches)."""
        input:
            [
                path
                for p in SENS_PLOTS
                for o in SENS_OBJECTIVES
                for path in figure(f"sensitivity_{p}_{o}")
            ],
            sensitivity_summary_input(),
        localrule: True
