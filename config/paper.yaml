# The paper's protocol exactly (§5.1, §5.2.1): 100 cameras per scene, 80-iteration
# Nelder-Mead searches for both objectives, 15 random 80/20 splits, the RBF model of §4.2
# (100 features, width 1), and paper-sized stand-ins (the largest has 1.8 million
# triangles, like the paper's largest scene).  Results go to results/paper.
#
#   snakemake --cores 2 --configfile config/paper.yaml
#
# Before the baselines start, the workflow measures the first iterations of camera 0 of
# every scene and prints the estimated run time (results/paper/runtime_estimate.md).
profile: paper
results: results/paper
scene_dir: scenes
scenes: [sponza, gallery, vokselia_spawn, conference, fireplace_room, buddha, car]
detail: paper
cameras: 100
indicators:
  camera_normalisation: scene  # the paper gives -10..10 (Table 2) and 1e4 (§4.2); docs/predictors.md
measurement:
  width: 128
  height: 128
  max_bounces: 3
  render_seed: 0
  repeats: 1
  threads: null
search:
  objectives: [render_time, total_time]
  iterations: 80
  seed: 0
  remeasure_repeats: true   # every iteration renders a frame (§5.2.1)
  cameras_per_job: 10
evaluation:
  splits: 15
  train_fraction: 0.8
  seed: 0
  ridge_alpha: 0.001
  camera_normalisations: [table2, section4.2, scene]  # each evaluated and reported
  rbf:
    features: 100
    width: 1.0
    learning_rate: 0.5
    epochs: 20
    decay: 0.2
    step: normalised
    also_step: bounded  # evaluated beside it: the paper's constant α where stable
timing_resources: {}   # cluster only: e.g. {slurm_extra: "'--exclusive'"} (README)
estimate:
  probe_iterations: 12
preview:
  width: 512
  height: 384
  spp: 64
  camera: 0
figures:
  fig2: {scene: sponza, camera: 0}
  fig5: {scene: car, objective: render_time, split: 0, camera: null, predictor: rbf}
  fig8: {objective: render_time}

confirm:               # issue 15 (not in the paper: §5.2.1 measures every configuration once)
  repeats: 5
  seed: 0
  drift_repeats: 3
  spread: iqr
  factor: 1.0
intervals:
  n_resamples: 2000
  confidence: 0.95
  seed: 0
  resample_splits: true

tradeoffs:
  iteration_caps: [10, 20, 40, 80]
  epsilons: [0, 0.1, 0.25, 0.5, 1]
  hybrid:
    scenes: null       # every scene
    objectives: null   # both of the paper's objectives
    predictors: [nearest, rbf]
    starts: [empty, warm]
    runs: 1            # each run costs about 1.85 x the baselines of its objectives
    seed: 0
  model_size:
    objectives: null
    rbf_features: [25, 50, 100, 200]
    table_fractions: [0.125, 0.25, 0.5, 1.0]
    seed: 0
  repeats:
    scenes: null
    objectives: null
    cameras_per_scene: 5
    top_k: 5
    repeats: [1, 3, 5]
    trials: 5
    seed: 0

sensitivity:           # which parameters matter (issue 18, docs/sensitivity.md)
  enabled: true
  scenes: null
  objectives: null     # search.objectives and render_cost
  positions: [start, middle, end]
  morris: {trajectories: 10, levels: 4, seed: 0}
  sobol: {base_samples: 2048, trees: 200, folds: 5, r2_threshold: 0.5, share: 0.9, target: log, seed: 0}
  reduced:
    ks: [2, 4, 6, 11]
    cameras_per_scene: 5
    objectives: null
    target: log
    iterations: null
