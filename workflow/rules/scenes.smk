# Scenes, camera paths and the 17 indicators (§5.2.1, Table 2), and a preview render of
# every scene.  Everything here only computes.  The preview renders on one thread: it is
# not a measurement, and a timing job claims every core, so nothing runs beside one anyway;
# two previews (or a preview and a figure) run side by side instead of one after another.


rule cameras:
    """The §5.2.1 camera path: N cameras on a spline through the scene's control points."""
    input:
        scene=scene_input,
        code=stage_code("scene"),
    output:
        artifact_path("cameras"),
    log:
        f"{RESULTS}/logs/{{scene}}/cameras.log",
    conda:
        CONDA_ENV
    params:
        n=N_CAMERAS,
        detail=detail_argument,
    shell:
        "bvhtune cameras --scene {input.scene} {params.detail} --n {params.n}"
        " --out {output} > {log} 2>&1"


rule indicators:
    """The 17 Table 2 indicators per camera, raw and normalised (§4.2) with the profile's
    indicators.camera_normalisation; the evaluation takes its states from here."""
    input:
        scene=scene_input,
        cameras=artifact_path("cameras"),
        code=stage_code("scene"),
    output:
        artifact_path("indicators"),
    log:
        f"{RESULTS}/logs/{{scene}}/indicators.log",
    conda:
        CONDA_ENV
    params:
        detail=detail_argument,
        normalisation=config["indicators"]["camera_normalisation"],
    shell:
        "bvhtune indicators --scene {input.scene} {params.detail}"
        " --cameras {input.cameras} --camera-normalisation {params.normalisation}"
        " --out {output} > {log} 2>&1"


rule scene_info:
    """Triangles, meshes, lights and materials of the scene as measured (for the summary)."""
    input:
        scene=scene_input,
        code=stage_code("scene"),
    output:
        artifact_path("scene_info"),
    log:
        f"{RESULTS}/logs/{{scene}}/scene_info.log",
    conda:
        CONDA_ENV
    params:
        detail=detail_argument,
    shell:
        "bvhtune scene-info --scene {input.scene} {params.detail} --json"
        " > {output} 2> {log}"


rule preview:
    """A progressive render of the scene from one camera of its path (§3.1 renderer)."""
    input:
        scene=scene_input,
        cameras=artifact_path("cameras"),
        code=stage_code("preview"),
    output:
        image=artifact_path("preview"),
        info=artifact_path("preview_info"),
    log:
        f"{RESULTS}/logs/{{scene}}/preview.log",
    conda:
        CONDA_ENV
    threads: 1
    params:
        detail=detail_argument,
        camera=PREVIEW["camera"],
        spp=PREVIEW["spp"],
        width=PREVIEW["width"],
        height=PREVIEW["height"],
        bounces=MEASUREMENT["max_bounces"],
    shell:
        "bvhtune render --scene {input.scene} {params.detail} --cameras {input.cameras}"
        " --camera {params.camera} --spp {params.spp} --width {params.width}"
        " --height {params.height} --max-bounces {params.bounces} --threads {threads}"
        " --out {output.image}"
        " --json > {output.info} 2> {log}"


# The per-scene target: `snakemake <results>/<scene>/results.txt` (results/sponza/results.txt
# in the default profile) makes everything one scene has on its own (cameras, indicators,
# scene summary, preview, both objectives' baselines) and lists it.
rule scene:
    """One scene's own results, listed (a target: nothing reads the list)."""
    input:
        scene_targets,
    output:
        artifact_path("scene_results"),
    log:
        f"{RESULTS}/logs/{{scene}}/results.log",
    localrule: True
    conda:
        CONDA_ENV
    # written by the shell, atomically, as resolved_config (report.smk)
    shell:
        "printf '%s\\n' {input:q} > {output:q}.tmp && mv {output:q}.tmp {output:q}"
        " && echo wrote {output:q} > {log:q}"
