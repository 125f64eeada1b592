# A tiny profile that runs the whole workflow (every rule) in a minute or two, for CI:
# three scenes at a small fraction of their detail, five cameras, 14 iterations (the
# 12-vertex initial simplex and the first Nelder-Mead steps), two splits.
#
#   snakemake --cores 2 --configfile config/test.yaml
profile: test
results: results/test
scene_dir: scenes
scenes: [sponza, vokselia_spawn, car]
detail: 0.05
cameras: 5
indicators:
  camera_normalisation: scene  # the paper gives -10..10 (Table 2) and 1e4 (§4.2); docs/predictors.md
measurement:
  width: 16
  height: 12
  max_bounces: 3
  render_seed: 0
  repeats: 1
  threads: null
search:
  objectives: [render_time, total_time]
  iterations: 14
  seed: 0
  remeasure_repeats: false
  cameras_per_job: 5
evaluation:
  splits: 2
  train_fraction: 0.8
  seed: 0
  ridge_alpha: 0.001
  camera_normalisations: [table2, section4.2, scene]  # each evaluated and reported
  rbf:
    features: 25
    width: 1.0
    learning_rate: 0.5
    epochs: 5
    decay: 0.2
    step: normalised
    also_step: bounded  # evaluated beside it: the paper's constant α where stable
timing_resources: {}   # cluster only: e.g. {slurm_extra: "'--exclusive'"} (README)
estimate:
  probe_iterations: 3
preview:
  width: 32
  height: 24
  spp: 2
  camera: 0
figures:
  fig2: {scene: sponza, camera: 0}
  fig5: {scene: car, objective: render_time, split: 0, camera: null, predictor: rbf}
  fig8: {objective: render_time}

confirm:
  repeats: 3
  seed: 0
  drift_repeats: 1
intervals:
  n_resamples: 200

tradeoffs:
  iteration_caps: [10, 20, 40, 80]
  epsilons: [0, 0.5, 1]
  hybrid:
    scenes: [car]
    objectives: [render_time]
    predictors: [nearest]
    starts: [empty, warm]
    runs: 1
    seed: 0
  model_size:
    objectives: [render_time]
    rbf_features: [10, 25]
    table_fractions: [0.5, 1.0]
    seed: 0
  repeats:
    scenes: [car]
    objectives: [render_time]
    cameras_per_scene: 1
    top_k: 3
    repeats: [1, 3]
    trials: 2
    seed: 0

sensitivity:
  enabled: true
  scenes: null
  objectives: null
  positions: [start, middle, end]
  morris: {trajectories: 2, levels: 4, seed: 0}
  sobol: {base_samples: 64, trees: 20, folds: 3, r2_threshold: 0.5, share: 0.9, target: log, seed: 0}
  reduced:
    ks: [2, 11]
    cameras_per_scene: 1
    objectives: null
    target: log
    iterations: null
