# The deterministic twin (issue 15, docs/confirmation.md): the whole workflow with the
# deterministic cost measure render_cost (node visits + triangle tests of the frame) in
# place of time, on a tiny profile (one scene).  Every search, prediction, confirmation,
# metric and interval then depends only on the seeds, so two runs give byte-identical
# tables, except for the columns that are wall-clock by definition
# (bvhtune.contracts.WALL_CLOCK_COLUMNS) or run-order provenance (RUN_ORDER_COLUMNS).
# CI runs it twice and compares (tests/test_twin.py):
#
#   snakemake --cores 2 --configfile config/cost.yaml --config results=results/cost-a
#   snakemake --cores 2 --configfile config/cost.yaml --config results=results/cost-b
#   python -m bvhtune.evaluate.confirm_twin results/cost-a results/cost-b
profile: cost
results: results/cost
scene_dir: scenes
scenes: [car]          # one scene: the twin checks determinism, not the scenes
detail: 0.05
cameras: 5
indicators:
  camera_normalisation: scene
measurement:
  width: 16
  height: 12
  max_bounces: 3
  render_seed: 0
  repeats: 1
  threads: null
search:
  objectives: [render_cost]  # the twin: Fig. 6/7 and 9/10 show render_cost
  iterations: 14
  seed: 0
  remeasure_repeats: false
  cameras_per_job: 5
evaluation:
  splits: 2
  train_fraction: 0.8
  seed: 0
  ridge_alpha: 0.001
  camera_normalisations: [scene]  # the other readings are a time study: not twinned
  rbf:
    features: 25
    width: 1.0
    learning_rate: 0.5
    epochs: 5
    decay: 0.2
    step: normalised
    also_step: bounded
timing_resources: {}
estimate:
  probe_iterations: 3
preview:
  width: 16
  height: 12
  spp: 1
  camera: 0
figures:
  fig2: {scene: car, camera: 0}
  fig5: {scene: car, objective: render_cost, split: 0, camera: null, predictor: rbf}
  fig8: {objective: render_cost}

confirm:
  repeats: 2           # every repeat of render_cost is equal: the confirmed value is the trace's
  seed: 0
  drift_repeats: 1     # the drift of render_cost is exactly 1 (else the job fails)
  trade: {scenes: [car], cameras_per_scene: 1, repeats: [1, 2], n_resamples: 50}
  frame_size: {scenes: [car], cameras_per_scene: 2, top_k: 3, repeats: 1, size: [32, 24]}
intervals:
  n_resamples: 100

tradeoffs:
  iteration_caps: [10, 20]
  epsilons: [0, 1]
  hybrid:
    scenes: [car]
    objectives: [render_cost]
    predictors: [nearest]
    starts: [empty]
    runs: 1
    seed: 0
  model_size:
    objectives: [render_cost]
    rbf_features: [10]
    table_fractions: [1.0]
    seed: 0
  repeats:
    scenes: [car]
    objectives: [render_cost]
    cameras_per_scene: 1
    top_k: 3
    repeats: [1, 2]
    trials: 2
    seed: 0

sensitivity:           # off in the twin, to keep CI short (its tables pass the twin too,
  enabled: false       # but for its run-order column `measured`: contracts.RUN_ORDER_COLUMNS)
