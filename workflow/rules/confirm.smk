# The confirmation stage (issue 15, docs/confirmation.md): the configurations the §5.1-5.2
# metrics compare, measured again.  `confirm_candidates` lists, per camera and objective,
# the recommended configuration, the search's best and every predictor's configuration per
# split (the profile's own camera normalisation: the other readings keep their single
# measurements); `confirm` is one timing job per scene that measures every distinct
# configuration confirm.repeats times in a seeded interleaved order, with a drift probe at
# its start and end; `confirm_gather` joins the scenes' medians, which the metrics read;
# `drift_summary` flags the timing jobs whose drift exceeds the confirmed spread (every job
# that claims timing=1 and writes a drift table), for the summary only: so the metrics and
# figures wait for no sensitivity or trade-off job.  confirm.repeats 0: no rules.


if CONFIRMING:

    rule confirm_candidates:
        """What the confirmation measures, from the evaluation's tables."""
        input:
            searches=artifact_path("searches"),
            predictions=artifact_path("predictions"),
            code=stage_code("confirm"),
        output:
            artifact_path("confirm_candidates"),
        log:
            f"{RESULTS}/logs/confirm_candidates.log",
        conda:
            CONDA_ENV
        params:
            objectives=" ".join(OBJECTIVES),
        shell:
            "bvhtune confirm candidates --searches {input.searches}"
            " --predictions {input.predictions} --objectives {params.objectives}"
            " --out {output} > {log} 2>&1"

    rule confirm:
        """One scene's confirmation: R interleaved repeats of every candidate (timing job)."""
        input:
            scene=scene_input,
            cameras=artifact_path("cameras"),
            candidates=artifact_path("confirm_candidates"),
            traces=lambda wildcards: scene_traces(wildcards.scene),
            code=stage_code("confirm"),
        output:
            plan=artifact_path("confirm_plan"),
            raw=artifact_path("confirm_scene_raw"),
            medians=artifact_path("confirm_scene_medians"),
            meta=artifact_path("confirm_meta"),
            drift=drift_file("confirm_{scene}"),
        log:
            f"{RESULTS}/logs/{{scene}}/confirm.log",
        benchmark:
            f"{RESULTS}/benchmarks/confirm_{{scene}}.tsv"
        conda:
            CONDA_ENV
        threads: timing_threads()
        resources:
            **TIMING_RESOURCES,
            timing=1,
        params:
            out=lambda wildcards, output: str(Path(output.plan).parent),
            repeats=CONFIRM["repeats"],
            seed=CONFIRM["seed"],
            drift_repeats=CONFIRM["drift_repeats"],
        shell:
            "bvhtune confirm run --scene {input.scene} --cameras {input.cameras}"
            " --candidates {input.candidates} --traces {input.traces}"
            " --repeats {params.repeats} --seed {params.seed}"
            " --drift-repeats {params.drift_repeats} --job confirm_{wildcards.scene}"
            " --drift {output.drift} --out {params.out} > {log} 2>&1"

    rule confirm_gather:
        """Every scene's confirmed values, joined: what the metrics read."""
        input:
            medians=expand(artifact_path("confirm_scene_medians"), scene=SCENES),
            raw=expand(artifact_path("confirm_scene_raw"), scene=SCENES),
            code=stage_code("confirm"),
        output:
            medians=artifact_path("confirmed_medians"),
            raw=artifact_path("confirm_raw"),
        log:
            f"{RESULTS}/logs/confirm_gather.log",
        conda:
            CONDA_ENV
        shell:
            "bvhtune confirm gather --medians {input.medians} --raw {input.raw}"
            " --out-medians {output.medians} --out-raw {output.raw} > {log} 2>&1"

    rule drift_summary:
        """Every timing job's drift, flagged against the confirmed spread (the summary)."""
        input:
            medians=artifact_path("confirmed_medians"),
            # every timing job's drift table (common.smk's measuring_jobs, in a function:
            # the sensitivity stages' switches are defined by later rule files), and the
            # probes' once their rule writes one
            drift=lambda wildcards: [
                drift_file(job)
                for job in [
                    *measuring_jobs(),
                    *(
                        [f"probe_{scene}" for scene in SCENES]
                        if "drift" in rules.probe.output.keys()
                        else []
                    ),
                ]
            ],
            code=stage_code("confirm"),
        output:
            artifact_path("drift_summary"),
        log:
            f"{RESULTS}/logs/drift_summary.log",
        conda:
            CONDA_ENV
        params:
            spread=CONFIRM["spread"],
            factor=CONFIRM["factor"],
        shell:
            "bvhtune confirm drift --medians {input.medians} --drift {input.drift}"
            " --spread {params.spread} --factor {params.factor} --out {output} > {log} 2>&1"

    # The trade, measured (docs/confirmation.md): what a repeat is worth, and what the small
    # frame costs in ranking agreement.  One timing job per configured scene; the results
    # are per scene and the summary reports the first scene's (confirm.trade.scenes and
    # confirm.frame_size.scenes: [car] by default).
    TRADE = CONFIRM["trade"]
    FRAME_SIZE = CONFIRM["frame_size"]
    if _trade_scenes("trade"):

        rule confirm_trade:
            """R in confirm.trade.repeats on a few cameras: cost and interval width."""
            input:
                scene=scene_file(_trade_scenes("trade")[0]),
                cameras=cameras_csv(_trade_scenes("trade")[0]),
                candidates=artifact_path("confirm_candidates"),
                traces=scene_traces(_trade_scenes("trade")[0]),
                code=stage_code("confirm_trade"),
            output:
                table=artifact_path("confirm_trade"),
                raw=artifact_path("confirm_trade_raw"),
                drift=drift_file("confirm_trade"),
            log:
                f"{RESULTS}/logs/confirm_trade.log",
            benchmark:
                f"{RESULTS}/benchmarks/confirm_trade.tsv"
            conda:
                CONDA_ENV
            threads: timing_threads()
            resources:
                **TIMING_RESOURCES,
                timing=1,
            params:
                cameras=TRADE["cameras_per_scene"],
                repeats=" ".join(map(str, TRADE["repeats"])),
                resamples=TRADE["n_resamples"],
                seed=CONFIRM["seed"],
                drift_repeats=CONFIRM["drift_repeats"],
            shell:
                "bvhtune confirm trade --scene {input.scene} --cameras {input.cameras}"
                " --candidates {input.candidates} --traces {input.traces}"
                " --camera-count {params.cameras} --repeats {params.repeats}"
                " --n-resamples {params.resamples} --seed {params.seed}"
                " --drift {output.drift} --drift-repeats {params.drift_repeats}"
                " --out {output.table} --raw {output.raw} > {log} 2>&1"

    if _trade_scenes("frame_size"):

        rule confirm_frame_size:
            """A search's top configurations ranked at two frame sizes (Kendall τ)."""
            input:
                scene=scene_file(_trade_scenes("frame_size")[0]),
                cameras=cameras_csv(_trade_scenes("frame_size")[0]),
                traces=scene_traces(_trade_scenes("frame_size")[0]),
                code=stage_code("confirm_trade"),
            output:
                table=artifact_path("frame_size_agreement"),
                raw=artifact_path("frame_size_medians"),
                drift=drift_file("confirm_frame_size"),
            log:
                f"{RESULTS}/logs/confirm_frame_size.log",
            benchmark:
                f"{RESULTS}/benchmarks/confirm_frame_size.tsv"
            conda:
                CONDA_ENV
            threads: timing_threads()
            resources:
                **TIMING_RESOURCES,
                timing=1,
            params:
                cameras=FRAME_SIZE["cameras_per_scene"],
                top_k=FRAME_SIZE["top_k"],
                repeats=FRAME_SIZE["repeats"],
                size=" ".join(map(str, FRAME_SIZE["size"])),
                objectives=" ".join(OBJECTIVES),
                seed=CONFIRM["seed"],
                drift_repeats=CONFIRM["drift_repeats"],
            shell:
                "bvhtune confirm frame-size --scene {input.scene} --cameras {input.cameras}"
                " --traces {input.traces} --camera-count {params.cameras}"
                " --objectives {params.objectives} --top-k {params.top_k}"
                " --repeats {params.repeats} --size {params.size} --seed {params.seed}"
                " --drift {output.drift} --drift-repeats {params.drift_repeats}"
                " --out {output.table} --raw {output.raw} > {log} 2>&1"
