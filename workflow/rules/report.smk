# results/summary.md: our numbers beside the paper's, the machine, the software versions
# and the configuration that ran (so two summaries can be compared honestly).


rule resolved_config:
    """The configuration this run used, after defaults (validated against the schema)."""
    output:
        artifact_path("resolved_config"),
    log:
        f"{RESULTS}/logs/config.log",
    localrule: True
    conda:
        CONDA_ENV
    params:
        text=config_yaml(config),
    # written by the shell, atomically (a temporary file, then a rename): a `run:` directive
    # is spawned as a new Snakemake process that parses the whole workflow again (about 3 s)
    shell:
        "printf '%s' {params.text:q} > {output:q}.tmp && mv {output:q}.tmp {output:q}"
        " && echo wrote {output:q} > {log:q}"


rule summary:
    """Our numbers beside the paper's (§5.1-5.2), machine, versions, configuration."""
    input:
        metrics=stage_tables("metrics"),
        evaluation=artifact_path("evaluation_meta"),
        scene_info=[artifact_path("scene_info", scene=s) for s in SCENES],
        config=artifact_path("resolved_config"),
        estimate=artifact_path("runtime_estimate"),
        # every measuring job's wall time (those the summary waits for anyway)
        benchmarks=summary_benchmarks,
        normalisations=[
            normalisation_file(reading, name)
            for reading in OTHER_NORMALISATIONS
            for name in ("evaluation_meta", "summary")
        ],
        # issue 15: every timing job's drift (flagged against the confirmed spread when the
        # confirmation runs), the confirmation's cost and the trade studies
        drift=(
            artifact_path("drift_summary")
            if CONFIRMING
            else [drift_file(job) for job in tune_jobs()]
        ),
        confirm_meta=(
            expand(artifact_path("confirm_meta"), scene=SCENES) if CONFIRMING else []
        ),
        trade=confirm_trade_input(),
        sensitivity=sensitivity_summary_input(),
        code=stage_code("summary", "sensitivity"),
    output:
        report(
            artifact_path("summary_md"),
            caption="../report/summary.rst",
            category="Summary",
        ),
    log:
        f"{RESULTS}/logs/summary.log",
    localrule: True
    conda:
        CONDA_ENV
    params:
        metrics=lambda wildcards, input: str(Path(input.metrics[0]).parent),
        sensitivity=lambda wildcards, input: (
            "--sensitivity " + " ".join(input.sensitivity) if input.sensitivity else ""
        ),
        normalisations=(
            "--normalisations "
            + " ".join(normalisation_dir(r) for r in OTHER_NORMALISATIONS)
            if OTHER_NORMALISATIONS
            else ""
        ),
        trust=summary_trust_arguments,
    shell:
        "bvhtune summary --metrics {params.metrics} --evaluation {input.evaluation}"
        " --scene-info {input.scene_info} --config {input.config}"
        " --estimate {input.estimate} --benchmarks {input.benchmarks}"
        " {params.normalisations} {params.sensitivity} {params.trust} --out {output} > {log} 2>&1"
