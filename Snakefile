# Reproduction of "Hybrid Online Autotuning for Parallel Ray Tracing" (EGPGV 2019).
#
#   snakemake --cores 2                                   the default profile (scaled down)
#   snakemake --cores 2 --configfile config/paper.yaml    the paper's protocol (§5.2.1)
#   snakemake --cores 2 results/sponza/results.txt        one scene (rule scene)
#   snakemake --cores 2 fig4 | summary                    one figure, the summary, ...
#   snakemake --cores 2 --forcerun tune                   every tune job (rule tune) again
#   snakemake --report report.html                        the figures as an HTML report
#
# Data flows one way: scene -> cameras -> indicators -> traces -> models -> metrics ->
# figures; rules live in workflow/rules/, the helpers in workflow/rules/common.smk.


# The default profile, found beside this file also when running with --directory.
configfile: f"{workflow.basedir}/config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/scenes.smk"
include: "workflow/rules/baselines.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/confirm.smk"
include: "workflow/rules/plots.smk"
include: "workflow/rules/sensitivity.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/tradeoffs.smk"


# The whole reproduction: every scene's tables, every figure and the summary, and every
# intermediate file they are made from (every_result).
rule all:
    default_target: True
    input:
        every_result(),
