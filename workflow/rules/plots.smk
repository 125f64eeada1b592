# The paper's figures, PNG and PDF, drawn only from the cached tidy tables: a figure
# depends on its tables and on the plotting modules that draw it (stage_code("figures",
# ...)), so editing a plotting module or deleting a figure reruns that figure and nothing
# upstream.


rule fig2:
    """Fig. 2: one camera's tuning traces under both objectives, with the recommended
    configuration's line (§3.3, §5.1)."""
    input:
        traces=artifact_path("traces"),
        recommended=artifact_path("recommended_traces"),
        code=stage_code("figures", "traces"),
    output:
        png=report(
            figure("fig2")[0],
            caption="../report/fig2.rst",
            category="Figures",
            subcategory="Search-based tuning (§5.1)",
        ),
        pdf=figure("fig2")[1],
    log:
        f"{RESULTS}/logs/figures/fig2.log",
    localrule: True
    conda:
        CONDA_ENV
    params:
        scene=FIGURES["fig2"]["scene"],
        camera=FIGURES["fig2"]["camera"],
    shell:
        "bvhtune plot traces --traces {input.traces} --recommended {input.recommended}"
        " --scene {params.scene} --camera {params.camera} --out {output} > {log} 2>&1"


rule fig4:
    """Fig. 4: speedup of the converged configuration over the recommended one (§5.1)."""
    input:
        table=artifact_path("converged_speedups"),
        intervals=artifact_path("converged_intervals"),
        code=stage_code("figures", "converged", "intervals"),
    output:
        png=report(
            figure("fig4")[0],
            caption="../report/fig4.rst",
            category="Figures",
            subcategory="Search-based tuning (§5.1)",
        ),
        pdf=figure("fig4")[1],
    log:
        f"{RESULTS}/logs/figures/fig4.log",
    localrule: True
    conda:
        CONDA_ENV
    params:
        scenes=" ".join(SCENES),
    shell:
        "bvhtune plot converged --converged {input.table} --intervals {input.intervals}"
        " --scenes {params.scenes}"
        " --out {output} > {log} 2>&1"


rule fig5:
    """Fig. 5: one validation camera's search trace, the predictors' lines and the
    roofline; the time saved and the missed potential shaded (§5.2)."""
    input:
        searches=artifact_path("searches"),
        metrics=artifact_path("predictor_metrics"),
        code=stage_code("figures", "example"),
    output:
        png=report(
            figure("fig5")[0],
            caption="../report/fig5.rst",
            category="Figures",
            subcategory="Predictive tuning (§5.2)",
        ),
        pdf=figure("fig5")[1],
    log:
        f"{RESULTS}/logs/figures/fig5.log",
    localrule: True
    conda:
        CONDA_ENV
    params:
        scene=FIGURES["fig5"]["scene"],
        objective=FIGURES["fig5"]["objective"],
        split=FIGURES["fig5"]["split"],
        predictor=FIGURES["fig5"]["predictor"],
        camera=(
            ""
            if FIGURES["fig5"]["camera"] is None
            else f"--camera {FIGURES['fig5']['camera']}"
        ),
    shell:
        "bvhtune plot example --searches {input.searches} --metrics {input.metrics}"
        " --scene {params.scene} --objective {params.objective} --split {params.split}"
        " {params.camera} --shade {params.predictor} --out {output} > {log} 2>&1"


rule fig6:
    """Fig. 6: predictor speedups over the search, render time (§5.2.2); Fig. 9 (fig9,
    below) is the same for total time (§5.2.3)."""
    input:
        metrics=artifact_path("predictor_metrics"),
        intervals=artifact_path("intervals"),
        code=stage_code("figures", "speedup", "converged", "intervals"),
    output:
        png=report(
            figure("fig6")[0],
            caption="../report/fig6.rst",
            category="Figures",
            subcategory="Predictive tuning (§5.2)",
        ),
        pdf=figure("fig6")[1],
    log:
        f"{RESULTS}/logs/figures/fig6.log",
    localrule: True
    conda:
        CONDA_ENV
    params:
        scenes=" ".join(SCENES),
        objective=figure_objective("render_time"),
    shell:
        "bvhtune plot speedup --metrics {input.metrics} --intervals {input.intervals}"
        " --objective {params.objective}"
        " --scenes {params.scenes} --out {output} > {log} 2>&1"


rule fig7:
    """Fig. 7: predictors against the roofline per scene and camera, render time (§5.2.2);
    Fig. 10 (fig10, below) is the same for total time (§5.2.3)."""
    input:
        metrics=artifact_path("predictor_metrics"),
        intervals=artifact_path("intervals"),
        code=stage_code("figures", "roofline", "speedup", "converged", "intervals"),
    output:
        png=report(
            figure("fig7")[0],
            caption="../report/fig7.rst",
            category="Figures",
            subcategory="Predictive tuning (§5.2)",
        ),
        pdf=figure("fig7")[1],
    log:
        f"{RESULTS}/logs/figures/fig7.log",
    localrule: True
    conda:
        CONDA_ENV
    params:
        scenes=" ".join(SCENES),
        objective=figure_objective("render_time"),
    shell:
        "bvhtune plot roofline --metrics {input.metrics} --intervals {input.intervals}"
        " --objective {params.objective}"
        " --scenes {params.scenes} --out {output} > {log} 2>&1"


rule fig8:
    """Fig. 8: break-even iterations of the search against the predictors (§5.2.2)."""
    input:
        metrics=artifact_path("predictor_metrics"),
        intervals=artifact_path("intervals"),
        code=stage_code("figures", "break_even", "intervals"),
    output:
        png=report(
            figure("fig8")[0],
            caption="../report/fig8.rst",
            category="Figures",
            subcategory="Predictive tuning (§5.2)",
        ),
        pdf=figure("fig8")[1],
    log:
        f"{RESULTS}/logs/figures/fig8.log",
    localrule: True
    conda:
        CONDA_ENV
    params:
        objective=FIGURES["fig8"]["objective"],
    shell:
        "bvhtune plot break-even --metrics {input.metrics} --intervals {input.intervals}"
        " --objective {params.objective}"
        " --out {output} > {log} 2>&1"


use rule fig6 as fig9 with:
    output:
        png=report(
            figure("fig9")[0],
            caption="../report/fig9.rst",
            category="Figures",
            subcategory="Predictive tuning (§5.2)",
        ),
        pdf=figure("fig9")[1],
    log:
        f"{RESULTS}/logs/figures/fig9.log",
    params:
        objective=figure_objective("total_time"),


use rule fig7 as fig10 with:
    output:
        png=report(
            figure("fig10")[0],
            caption="../report/fig10.rst",
            category="Figures",
            subcategory="Predictive tuning (§5.2)",
        ),
        pdf=figure("fig10")[1],
    log:
        f"{RESULTS}/logs/figures/fig10.log",
    params:
        objective=figure_objective("total_time"),


rule previews:
    """Every scene's preview render on one page."""
    input:
        images=[artifact_path("preview", scene=s) for s in SCENES],
        infos=[artifact_path("scene_info", scene=s) for s in SCENES],
        code=stage_code("figures", "previews"),
    output:
        png=report(
            figure("previews")[0],
            caption="../report/previews.rst",
            category="Scenes",
        ),
        pdf=figure("previews")[1],
    log:
        f"{RESULTS}/logs/figures/previews.log",
    localrule: True
    conda:
        CONDA_ENV
    shell:
        "bvhtune plot previews --images {input.images} --scene-info {input.infos}"
        " --out {output} > {log} 2>&1"


rule figures:
    """Every figure."""
    input:
        all_figures(),
