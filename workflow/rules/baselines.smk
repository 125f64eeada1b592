# The Nelder-Mead baselines of §5.1 and §5.2.1: for every camera of every scene and both
# objectives, a search from Embree's recommended configuration (Table 1), each iteration
# one BVH build and one frame at one sample per pixel.  These are the timing jobs: they
# claim every core and the "timing" resource, so nothing runs beside a measurement.
#
# Before them, a probe measures the first iterations of camera 0's searches of each scene
# (the baseline replays them from the measurement cache, so they cost nothing twice) and
# `runtime_estimate` multiplies the measured per-sample costs out to the whole profile
# and prints the estimate.


rule probe:
    """The first iterations of camera 0's searches: measured per-sample costs."""
    input:
        scene=scene_input,
        cameras=artifact_path("cameras"),
        code=stage_code("tune"),
    output:
        [trace_file("{scene}", o, 0, probe=True) for o in OBJECTIVES],
        drift=drift_file("probe_{scene}"),
    log:
        f"{RESULTS}/logs/{{scene}}/probe.log",
    benchmark:
        f"{RESULTS}/benchmarks/probe_{{scene}}.tsv"
    priority: 50
    conda:
        CONDA_ENV
    threads: timing_threads()
    resources:
        **TIMING_RESOURCES,
        timing=1,
    params:
        out=tune_out_dir,
        cache=CACHE,
        objectives=objective_arguments(),
        iterations=min(config["estimate"]["probe_iterations"], SEARCH["iterations"]),
        seed=SEARCH["seed"],
        measurement=scene_measurement_arguments,
        remeasure=remeasure_argument(),
        drift_repeats=CONFIRM["drift_repeats"],
    shell:
        "bvhtune tune --scene {input.scene} --cameras {input.cameras} --camera 0"
        " {params.objectives} --iterations {params.iterations} --seed {params.seed}"
        " {params.measurement} {params.remeasure} --out {params.out} --cache {params.cache}"
        " --writer probe-{wildcards.scene} --job probe_{wildcards.scene}"
        " --drift {output.drift} --drift-repeats {params.drift_repeats} > {log} 2>&1"


rule runtime_estimate:
    """The whole profile's run time from the probes' measured costs, printed first."""
    input:
        probes=[path for scene in SCENES for path in probe_traces(scene)],
        benchmarks=expand(f"{RESULTS}/benchmarks/probe_{{scene}}.tsv", scene=SCENES),
        code=stage_code("estimate"),
    output:
        artifact_path("runtime_estimate"),
    log:
        f"{RESULTS}/logs/runtime_estimate.log",
    priority: 50
    localrule: True
    conda:
        CONDA_ENV
    params:
        cameras=N_CAMERAS,
        iterations=SEARCH["iterations"],
        objectives=" ".join(OBJECTIVES),
        per_job=SEARCH["cameras_per_job"],
        splits=EVALUATION["splits"],
        fraction=EVALUATION["train_fraction"],
        confirm=CONFIRM["repeats"],
        drift=CONFIRM["drift_repeats"],
        profile=config["profile"],
    shell:
        "bvhtune estimate --probes {input.probes} --benchmarks {input.benchmarks}"
        " --cameras {params.cameras} --iterations {params.iterations}"
        " --objectives {params.objectives} --cameras-per-job {params.per_job}"
        " --splits {params.splits} --train-fraction {params.fraction}"
        " --confirm-repeats {params.confirm} --drift-repeats {params.drift}"
        " --profile {params.profile} --out {output} 2> {log}"


# One tune job per scene and chunk of search.cameras_per_job cameras (wildcard {chunk}):
# the job start, the scene load, the render session's JIT warm-up and the drift probes are
# paid once per chunk, not per camera.  Snakemake needs every wildcard in every output, and
# a trace file has {camera}, not {chunk}: so the job's output is its chunk directory (its
# --out, the trace files below it) and the rule `trace` publishes each trace file to
# traces/, where every later stage reads it.  The measurement cache stays undeclared
# (common.smk): a rerun job, whose chunk directory Snakemake deletes first, replays every
# camera it had finished from the cache.
wildcard_constraints:
    chunk=one_of(CHUNKS),
    objective=one_of(OBJECTIVES),
    camera=one_of(RESULT_WILDCARDS["camera"]),


rule tune:
    """The searches of one scene's chunk of cameras, both objectives (timing job)."""
    input:
        scene=scene_input,
        cameras=artifact_path("cameras"),
        code=stage_code("tune"),
    output:
        chunk=directory(artifact_path("tune_chunk")),
        drift=drift_file(tune_job("{scene}", "{chunk}")),
    log:
        f"{RESULTS}/logs/{{scene}}/tune_{{chunk}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/{tune_job('{scene}', '{chunk}')}.tsv"
    conda:
        CONDA_ENV
    threads: timing_threads()
    resources:
        **TIMING_RESOURCES,
        timing=1,
    params:
        cache=CACHE,
        cameras=chunk_cameras,
        objectives=objective_arguments(),
        iterations=SEARCH["iterations"],
        seed=SEARCH["seed"],
        measurement=scene_measurement_arguments,
        remeasure=remeasure_argument(),
        drift_repeats=CONFIRM["drift_repeats"],
        job=lambda wildcards: tune_job(wildcards.scene, wildcards.chunk),
    shell:
        "bvhtune tune --scene {input.scene} --cameras {input.cameras}"
        " {params.cameras} {params.objectives} --iterations {params.iterations}"
        " --seed {params.seed} {params.measurement} {params.remeasure}"
        " --out {output.chunk} --cache {params.cache}"
        " --writer tune-{wildcards.scene}-{wildcards.chunk} --job {params.job}"
        " --drift {output.drift} --drift-repeats {params.drift_repeats} > {log} 2>&1"


rule collect_traces:
    """The tidy trace tables of docs/ARCHITECTURE.md: one row per search iteration, and
    the recommended configuration's own measurement per camera (iteration -1)."""
    input:
        traces=all_traces(),
        code=stage_code("collect"),
    output:
        traces=artifact_path("traces"),
        recommended=artifact_path("recommended_traces"),
    log:
        f"{RESULTS}/logs/collect_traces.log",
    conda:
        CONDA_ENV
    shell:
        "bvhtune collect-traces {input.traces} --traces {output.traces}"
        " --recommended {output.recommended} > {log} 2>&1"
