# Issue 19: one whole scene of the paper profile.  Layered on config/paper.yaml:
#   snakemake --cores 2 <targets> --configfile config/paper.yaml docs/benchmarks/paper-conference-2026-12-21.yaml
# Only the scene list and the figures that name a scene change; every measurement setting
# (100 cameras, 80 iterations, 128x128, 15 splits, 5 confirmation repeats) is the paper profile's.
scenes: [conference]
figures:
  fig2: {scene: conference, camera: 0}
  fig5: {scene: conference, objective: render_time, split: 0, camera: null, predictor: rbf}
  fig8: {objective: render_time}
