$schema: "https://json-schema.org/draft/2020-12/schema"
title: bvhtune workflow configuration
description: >
  One profile of the reproduction of "Hybrid Online Autotuning for Parallel Ray Tracing"
  (EGPGV 2019).  config/config.yaml is the default (the full protocol of §5.2.1, scaled
  down); config/paper.yaml is the paper's protocol; config/test.yaml is a tiny CI run.
  Validated by workflow/rules/common.smk; defaults given here are filled in.
type: object
additionalProperties: false
required: [scenes]

$defs:
  detail:
    description: >
      Stand-in level of detail: a positive number (scales the triangle count), or
      "paper" for the scene file's generator.paper_detail.  Ignored for mesh scenes.
    oneOf:
      - type: number
        exclusiveMinimum: 0
      - const: paper
  objective:
    enum: [render_time, total_time, render_cost]

properties:
  profile:
    description: name of the profile, printed in results/summary.md
    type: string
    default: default
  results:
    description: output directory, relative to the working directory
    type: string
    minLength: 1
    default: results
  scene_dir:
    description: >
      directory of the scene files <scene_dir>/<scene>.yaml; a relative path is
      relative to the repository (the directory of the Snakefile)
    type: string
    minLength: 1
    default: scenes
  scenes:
    description: scene names, in the order of the figures
    type: array
    minItems: 1
    uniqueItems: true
    items:
      type: string
      pattern: "^[A-Za-z0-9][A-Za-z0-9_-]*$"
  detail:
    description: level of detail for every scene, or a mapping scene -> detail
    default: 1.0
    oneOf:
      - $ref: "#/$defs/detail"
      - type: object
        additionalProperties:
          $ref: "#/$defs/detail"
  cameras:
    description: cameras per scene along the spline through the control points (§5.2.1)
    type: integer
    minimum: 2
    default: 100
  indicators:
    description: the 17 indicators of Table 2 and their normalisation (§3.2, §4.2)
    type: object
    additionalProperties: false
    default: {}
    properties:
      camera_normalisation:
        description: >
          range of the camera and target coordinates, where the paper gives two:
          table2 (-10..10, Table 2), section4.2 (-1e4..1e4, §4.2 "a maximum of 10000"),
          or scene (relative to the scene's bounding box: its centre +- half its
          diagonal, independent of the scene's units; the default, chosen by measurement,
          docs/predictors.md)
        enum: [table2, section4.2, scene]
        default: scene
  measurement:
    description: >
      how one search iteration is measured: build the BVH and render one frame at one
      sample per pixel (§5.2.1).  Part of the measurement cache key.
    type: object
    additionalProperties: false
    default: {}
    properties:
      width: {type: integer, minimum: 1, default: 128}
      height: {type: integer, minimum: 1, default: 128}
      max_bounces: {type: integer, minimum: 0, default: 3, description: "§3.1: three bounces"}
      render_seed: {type: integer, minimum: 0, default: 0}
      repeats:
        type: integer
        minimum: 1
        default: 1
        description: measurements per configuration (the median is used)
      threads:
        description: render and build threads; null = every hardware thread
        oneOf:
          - type: integer
            minimum: 1
          - type: "null"
        default: null
  search:
    description: the Nelder-Mead baselines (§5.1, §5.2.1)
    type: object
    additionalProperties: false
    default: {}
    properties:
      objectives:
        type: array
        minItems: 1
        uniqueItems: true
        items: {$ref: "#/$defs/objective"}
        default: [render_time, total_time]
      iterations:
        description: >
          search iterations per camera and objective; at least 2, because iteration 0
          measures the recommended configuration itself (the start of the simplex), so a
          one-iteration search finds nothing else and reports speedup 1 and 100% of the
          roofline by construction
        type: integer
        minimum: 2
        default: 80
      seed: {type: integer, minimum: 0, default: 0}
      remeasure_repeats:
        description: >
          render a new frame whenever a search repeats a configuration it visited, as the
          paper does ("Each search iteration builds the acceleration structure and renders
          one spp", §5.2.1), instead of reusing the first measurement from the cache
        type: boolean
        default: false
      cameras_per_job:
        description: >
          cameras one tune job searches (one job per chunk of cameras); an interrupted job
          loses nothing that was measured (the measurement cache replays it)
        type: integer
        minimum: 1
        default: 10
  evaluation:
    description: the protocol of §5.2.1 and the predictors of §4.1 and §4.2
    type: object
    additionalProperties: false
    default: {}
    properties:
      splits: {type: integer, minimum: 1, default: 15}
      train_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.8}
      seed: {type: integer, minimum: 0, default: 0}
      ridge_alpha: {type: number, exclusiveMinimum: 0, default: 0.001}
      camera_normalisations:
        description: >
          readings of the camera range (indicators.camera_normalisation) the evaluation is
          also run under, each reported in summary.md; the profile's own reading is the
          main evaluation. [] for none
        type: array
        uniqueItems: true
        items: {enum: [table2, section4.2, scene]}
        default: [table2, section4.2, scene]
      rbf:
        type: object
        additionalProperties: false
        default: {}
        properties:
          # no defaults here: an option left out is RBFGreedyGQ's own default
          features: {type: integer, minimum: 1, description: "§4.2: 100"}
          width: {type: number, exclusiveMinimum: 0, description: "§4.2: 1"}
          learning_rate: {type: number, exclusiveMinimum: 0}
          epochs: {type: integer, minimum: 1}
          decay: {type: number, minimum: 0}
          step:
            description: >
              the Greedy-GQ step: normalised, α/(ε + ||φ||²), or bounded, the paper's
              constant α capped at 1/(ε + ||φ||²) where it would diverge; with
              learning_rate (α), epochs and decay this reproduction's choice (the paper
              gives neither α nor a number of passes)
            enum: [normalised, bounded]
          also_step:
            description: >
              also evaluate, in the same pass, an RBF model with this step rule
              (predictor rbf_<rule>, reported beside rbf); null for none
            enum: [normalised, bounded, null]
            default: null
  timing_resources:
    description: >
      extra resources of the timing jobs (probe, tune, evaluate), for a cluster executor,
      e.g. {slurm_extra: "'--exclusive'", runtime: 240} so that every measurement has a
      node to itself (README, "On a cluster")
    type: object
    default: {}
    additionalProperties:
      type: [string, integer, number]
  estimate:
    description: >
      the run-time estimate printed before the baselines start: a probe measures the
      first iterations of camera 0's searches of every scene (reused by the baselines
      through the measurement cache) and multiplies out
    type: object
    additionalProperties: false
    default: {}
    properties:
      probe_iterations: {type: integer, minimum: 1, default: 12}
  preview:
    description: the preview render of every scene (a picture of what is tuned)
    type: object
    additionalProperties: false
    default: {}
    properties:
      width: {type: integer, minimum: 1, default: 256}
      height: {type: integer, minimum: 1, default: 192}
      spp: {type: integer, minimum: 1, default: 16}
      camera: {type: integer, minimum: 0, default: 0}
  figures:
    type: object
    additionalProperties: false
    default: {}
    properties:
      fig2:
        description: "Fig. 2: both objectives' tuning traces of one camera"
        type: object
        additionalProperties: false
        default: {}
        properties:
          scene: {type: string, default: sponza}
          camera: {type: integer, minimum: 0, default: 0}
      fig5:
        description: "Fig. 5: one validation camera's trace, predictions and roofline"
        type: object
        additionalProperties: false
        default: {}
        properties:
          scene: {type: string, default: car}
          objective: {$ref: "#/$defs/objective", default: render_time}
          split: {type: integer, minimum: 0, default: 0}
          camera:
            description: a validation camera of that split; null = the first one
            oneOf:
              - type: integer
                minimum: 0
              - type: "null"
            default: null
          predictor: {enum: [nearest, rbf], default: rbf}
      fig8:
        description: "Fig. 8: break-even points (§5.2.2 uses render time)"
        type: object
        additionalProperties: false
        default: {}
        properties:
          objective: {$ref: "#/$defs/objective", default: render_time}
  confirm:
    description: >
      the confirmation stage (issue 15, docs/confirmation.md): per camera and objective the
      recommended configuration, the search's best and every predictor's configuration
      measured again, `repeats` times each, interleaved in a seeded random order inside
      one timing job per scene; the metrics and figures use the medians.  repeats 0 turns
      the stage off: the pipeline then reports single measurements only
    type: object
    additionalProperties: false
    default: {}
    properties:
      repeats: {type: integer, minimum: 0, default: 5}
      seed: {type: integer, minimum: 0, default: 0, description: seed of the interleaved order}
      drift_repeats:
        description: repeats of each drift probe (a timing job's start and end)
        type: integer
        minimum: 1
        default: 3
      spread:
        description: the confirmed spread a job's drift is compared with
        enum: [iqr, mad]
        default: iqr
      factor:
        description: a job is flagged when |drift ratio - 1| > factor x relative spread
        type: number
        exclusiveMinimum: 0
        default: 1.0
      trade:
        description: >
          what a repeat is worth: on a few cameras of a few scenes, max(repeats) interleaved
          rounds, re-read as R-repeat confirmations (cost and interval width per R); a
          timing job per scene.  scenes [] turns it off
        type: object
        additionalProperties: false
        default: {}
        properties:
          scenes: {type: array, uniqueItems: true, items: {type: string}, default: [car]}
          cameras_per_scene: {type: integer, minimum: 1, default: 2}
          repeats:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: integer, minimum: 1}
            default: [1, 3, 5, 9]
          n_resamples: {type: integer, minimum: 1, default: 1000}
      frame_size:
        description: >
          how well a search's top configurations keep their ranking at a larger frame: on
          a few cameras, confirmed at the traces' size and at `size` (Kendall τ); a timing
          job per scene.  scenes [] turns it off
        type: object
        additionalProperties: false
        default: {}
        properties:
          scenes: {type: array, uniqueItems: true, items: {type: string}, default: [car]}
          cameras_per_scene: {type: integer, minimum: 1, default: 3}
          top_k: {type: integer, minimum: 2, default: 5}
          repeats: {type: integer, minimum: 1, default: 3}
          size:
            type: array
            minItems: 2
            maxItems: 2
            items: {type: integer, minimum: 1}
            default: [128, 128]
  intervals:
    description: >
      the 95% bootstrap intervals of the headline numbers (bvhtune.evaluate.intervals):
      cameras resampled within scenes, crossed with the splits
    type: object
    additionalProperties: false
    default: {}
    properties:
      n_resamples: {type: integer, minimum: 1, default: 2000}
      confidence: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.95}
      seed: {type: integer, minimum: 0, default: 0}
      resample_splits: {type: boolean, default: true}
  tradeoffs:
    description: >
      the speed-accuracy studies (README, "Trading speed for accuracy"): the tuning
      frontier, the hybrid tuner run along the camera paths, model size, and repeats per
      measurement
    type: object
    additionalProperties: false
    default: {}
    properties:
      iteration_caps:
        description: >
          Nelder-Mead stopped after k iterations; caps above search.iterations are dropped
          and search.iterations itself is always included
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 1}
        default: [10, 20, 40, 80]
      epsilons:
        description: "ε of the hybrid tuner (§4): 0 pure prediction, 1 pure search"
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, minimum: 0, maximum: 1}
        default: [0, 0.1, 0.25, 0.5, 1]
      hybrid:
        description: the ε-greedy tuner run for real along each scene's camera path
        type: object
        additionalProperties: false
        default: {}
        properties:
          scenes:
            description: scenes whose paths are run; null = every scene
            oneOf:
              - {type: array, minItems: 1, uniqueItems: true, items: {type: string}}
              - {type: "null"}
            default: null
          objectives:
            description: null = search.objectives
            oneOf:
              - {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/objective"}}
              - {type: "null"}
            default: null
          predictors:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [nearest, rbf]}
            default: [nearest, rbf]
          starts:
            description: empty models, or warm-started from the other scenes' baselines
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [empty, warm]}
            default: [empty, warm]
          runs: {type: integer, minimum: 1, default: 1, description: independent runs per ε}
          seed: {type: integer, minimum: 0, default: 0}
      model_size:
        description: RBF feature counts and nearest-neighbour table sizes (§4.1, §4.2)
        type: object
        additionalProperties: false
        default: {}
        properties:
          objectives:
            description: null = search.objectives
            oneOf:
              - {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/objective"}}
              - {type: "null"}
            default: null
          rbf_features:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: integer, minimum: 1}
            default: [25, 50, 100, 200]
          table_fractions:
            description: fractions of each split's training cameras (per scene) in the table
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: number, exclusiveMinimum: 0, maximum: 1}
            default: [0.125, 0.25, 0.5, 1.0]
          seed: {type: integer, minimum: 0, default: 0}
      repeats:
        description: the searches' best configurations re-measured with several repeats
        type: object
        additionalProperties: false
        default: {}
        properties:
          scenes:
            description: null = every scene
            oneOf:
              - {type: array, minItems: 1, uniqueItems: true, items: {type: string}}
              - {type: "null"}
            default: null
          objectives:
            description: >
              null = search.objectives; render_cost (the deterministic twin) re-measures
              with nothing to stabilise
            oneOf:
              - {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/objective"}}
              - {type: "null"}
            default: null
          cameras_per_scene: {type: integer, minimum: 1, default: 1}
          top_k: {type: integer, minimum: 2, default: 5}
          repeats:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: integer, minimum: 1}
            default: [1, 3, 5]
          trials: {type: integer, minimum: 2, default: 3}
          seed: {type: integer, minimum: 0, default: 0}
  sensitivity:
    description: >
      which parameters matter (issue 18, docs/sensitivity.md): Morris elementary effects
      measured at the start, middle and end cameras (one timing job per scene), Sobol
      indices on a random-forest surrogate of every measured sample, and Nelder-Mead over
      each scene's top-k parameters.  enabled false or morris.trajectories 0 turns it off
    type: object
    additionalProperties: false
    default: {}
    properties:
      enabled: {type: boolean, default: true}
      scenes:
        description: null = every scene
        oneOf:
          - {type: array, minItems: 1, uniqueItems: true, items: {type: string}}
          - {type: "null"}
        default: null
      objectives:
        description: >
          the study's objectives; null = search.objectives and the deterministic twin
          render_cost (one measurement values all three)
        oneOf:
          - {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/objective"}}
          - {type: "null"}
        default: null
      positions:
        description: the named cameras along the path (besides the whole path)
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [start, middle, end]}
        default: [start, middle, end]
      morris:
        type: object
        additionalProperties: false
        default: {}
        properties:
          trajectories: {type: integer, minimum: 0, default: 4, description: 0 = the study is off}
          levels: {type: integer, minimum: 2, multipleOf: 2, default: 4}
          seed: {type: integer, minimum: 0, default: 0}
      sobol:
        type: object
        additionalProperties: false
        default: {}
        properties:
          base_samples:
            description: Saltelli base sample N (a power of two); N (2 d + 2) surrogate evaluations
            enum: [16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192]
            default: 512
          trees: {type: integer, minimum: 1, default: 50}
          folds: {type: integer, minimum: 2, default: 3}
          r2_threshold: {type: number, default: 0.5, description: below it the indices are marked unreliable}
          share: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.9}
          target: {enum: [log, value, gain], default: log}
          seed: {type: integer, minimum: 0, default: 0}
      reduced:
        description: Nelder-Mead over each scene's top-k parameters, the others recommended
        type: object
        additionalProperties: false
        default: {}
        properties:
          ks:
            description: k = 11 is the full search itself (read from the baselines)
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: integer, minimum: 1, maximum: 11}
            default: [2, 4, 6, 11]
          cameras_per_scene:
            description: >
              searched cameras, evenly spaced along the path and left out of the ranking
              (0 = no reduced searches)
            type: integer
            minimum: 0
            default: 2
          objectives:
            description: timing objectives; null = search.objectives
            oneOf:
              - {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/objective"}}
              - {type: "null"}
            default: null
          target: {enum: [log, value, gain], default: log, description: the ranking surrogate's target}
          iterations:
            description: null = search.iterations
            oneOf:
              - {type: integer, minimum: 1}
              - {type: "null"}
            default: null
