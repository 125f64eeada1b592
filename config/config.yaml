# The default profile: the full protocol of the paper (§5.1, §5.2.1) on all seven stand-in
# scenes, scaled down so that `snakemake --cores 2` from a fresh clone finishes well within
# 15 minutes on a 2-core machine.  Same structure as config/paper.yaml (the paper's values
# are given beside ours); the schema is workflow/schemas/config.schema.yaml.
profile: default
results: results
scene_dir: scenes
scenes: [sponza, gallery, vokselia_spawn, conference, fireplace_room, buddha, car]  # §5
detail: 0.3            # paper profile: "paper" (each scene file's paper_detail)
cameras: 20            # paper: 100 per scene (§5.2.1)
indicators:            # Table 2, §4.2
  camera_normalisation: scene  # or table2 (-10..10) / section4.2 (-1e4..1e4); docs/predictors.md
measurement:           # one iteration = one BVH build + one frame at 1 spp (§5.2.1)
  width: 64            # paper profile: 128
  height: 48           # paper profile: 128
  max_bounces: 3       # §3.1
  render_seed: 0
  repeats: 1
  threads: null        # every hardware thread
search:                # Nelder-Mead from the recommended configuration (§5.1)
  objectives: [render_time, total_time]
  iterations: 40       # paper: 80 (§5.2.1)
  seed: 0
  remeasure_repeats: false  # paper profile: true (§5.2.1: every iteration renders a frame)
  cameras_per_job: 20   # one tune job per scene: each job pays ~3 s of start-up and warm-up
evaluation:            # §5.2.1
  splits: 5            # paper: 15
  train_fraction: 0.8  # paper: 80 of 100 cameras (here 16 of 20)
  seed: 0
  ridge_alpha: 0.001
  camera_normalisations: [table2, section4.2, scene]  # each evaluated and reported
  rbf:                 # §4.2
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
  width: 192
  height: 144
  spp: 16
  camera: 0
figures:
  fig2: {scene: sponza, camera: 0}
  fig5: {scene: car, objective: render_time, split: 0, camera: null, predictor: rbf}
  fig8: {objective: render_time}

confirm:               # issue 15, docs/confirmation.md: the compared configurations measured again
  repeats: 5           # per distinct configuration, interleaved; 0 = off (single measurements only)
  seed: 0
  drift_repeats: 3     # each timing job's drift probe (start and end)
  spread: iqr
  factor: 1.0
intervals:             # 95% bootstrap intervals of the headline numbers
  n_resamples: 2000
  confidence: 0.95
  seed: 0
  resample_splits: true

tradeoffs:             # README, "Trading speed for accuracy"
  iteration_caps: [10, 20, 40, 80]   # search stopped after k (caps above search.iterations dropped)
  epsilons: [0, 0.25, 1]   # hybrid tuner (§4), run and extrapolated; paper profile: [0, 0.1, 0.25, 0.5, 1]
  hybrid:              # the ε-greedy tuner along the camera path: renders (timing job)
    scenes: [car]      # paper profile: all
    objectives: [render_time]        # paper profile: both (null)
    predictors: [nearest, rbf]
    starts: [empty, warm]
    runs: 1            # paper profile: 3
    seed: 0
  model_size:          # RBF features and table sizes through the §5.2.1 protocol
    objectives: null   # the searched objectives
    rbf_features: [25, 50, 100, 200]
    table_fractions: [0.125, 0.25, 0.5, 1.0]
    seed: 0
  repeats:             # re-measures the searches' best configurations (timing job)
    scenes: [sponza, car]            # paper profile: all
    objectives: null
    cameras_per_scene: 1             # paper profile: 5
    top_k: 4
    repeats: [1, 3, 5]
    trials: 3          # paper profile: 5
    seed: 0

sensitivity:           # which parameters matter (issue 18, docs/sensitivity.md); enabled: false = off
  enabled: true
  scenes: null         # every scene
  objectives: null     # search.objectives and the deterministic twin render_cost (free: one measurement values all three)
  positions: [start, middle, end]
  morris: {trajectories: 4, levels: 4, seed: 0}   # 3 x 49 points per scene ~ two cameras' baselines; paper profile: 10
  sobol: {base_samples: 256, trees: 25, folds: 3, r2_threshold: 0.5, share: 0.9, target: log, seed: 0}  # paper profile: 2048, 200 trees (docs/sensitivity.md: the precision each buys)
  reduced:             # Nelder-Mead over the top-k parameters (timing job per scene)
    ks: [2, 4, 6, 11]  # 11 is the full search itself, read from the baselines
    cameras_per_scene: 1   # evenly spaced, left out of the ranking (7 searches per k and objective); paper profile: 5
    objectives: null   # search.objectives
    target: log
    iterations: null   # search.iterations
