$schema: "https://json-schema.org/draft/2020-12/schema"
description: hopper_sim campaign config (see config/README.md)
type: object
additionalProperties: false
required: [grid, snapshot]
properties:
  preset:
    type: object
    additionalProperties: false
    properties:
      name: {type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$", default: preset,
             description: "the preset's results folder, results/<name>, and the report's title"}
      quick: {type: boolean, default: false}
      description: {type: string, default: ""}
      leaves_out: {type: string, default: ""}
    default: {}
  threads_per_run: {type: integer, minimum: 1, default: 1}
  scene:
    description: base scene for every run (keys of the scene config, src/hopper_sim/scene/scene.schema.yaml)
    type: object
    default: {}
  grid:
    type: object
    additionalProperties: false
    required: [angles, openings, models, seeds]
    properties:
      angles: {type: array, minItems: 1, items: {type: number, minimum: 0, maximum: 80}}
      openings: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}}
      models: {type: array, minItems: 1, items: {enum: [elastic, plastic, restitution]}}
      seeds: {type: array, minItems: 1, items: {type: integer, minimum: 0}}
  survival:
    type: array
    default: []
    items:
      type: object
      additionalProperties: false
      required: [angle, opening, model, seeds]
      properties:
        angle: {type: number, minimum: 0, maximum: 80}
        opening: {type: number, exclusiveMinimum: 0}
        model: {enum: [elastic, plastic, restitution]}
        seeds: {type: array, minItems: 1, items: {type: integer, minimum: 0}}
  snapshot:
    description: the run whose frames give the snapshot and velocity-field pictures
    type: object
    additionalProperties: false
    required: [angle, opening, model, seed]
    properties:
      angle: {type: number, minimum: 0, maximum: 80}
      opening: {type: number, exclusiveMinimum: 0}
      model: {enum: [elastic, plastic, restitution]}
      seed: {type: integer, minimum: 0}
  jamming:
    description: the jam-probability study J(D/d) (snakemake -j2 jamming; also part of the default target)
    type: object
    additionalProperties: false
    required: [angles, openings_over_d, seeds]
    properties:
      scene: {type: object, default: {},
              description: "the scene of every jamming run (keys of the scene config); unset keys take the thesis scene's values, not the preset's scene:"}
      angles: {type: array, minItems: 1, items: {type: number, minimum: 0, maximum: 80}}
      openings_over_d: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0},
                        description: "D/d; d is the scene's number-weighted mean diameter"}
      seeds:
        description: "n (seeds 0 to n - 1) or a list of seeds, run at every angle and D/d"
        oneOf:
          - {type: integer, minimum: 1}
          - {type: array, minItems: 1, items: {type: integer, minimum: 0}}
  release_study:
    description: how much the empty time and the jam count depend on how jams are released (snakemake -j2 release_study; also part of the default target)
    type: object
    additionalProperties: false
    required: [angles, openings, seeds, releases]
    properties:
      scene: {type: object, default: {},
              description: "the scene of every run (keys of the scene config); unset keys take the thesis scene's values, not the preset's scene:"}
      angles: {type: array, minItems: 1, items: {type: number, minimum: 0, maximum: 80}}
      openings: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}, description: "m"}
      model: {enum: [elastic, plastic, restitution], default: plastic}
      seeds:
        description: "n (seeds 0 to n - 1) or a list of seeds, run under every policy"
        oneOf:
          - {type: integer, minimum: 1}
          - {type: array, minItems: 1, items: {type: integer, minimum: 0}}
      releases:
        description: "the policies: each a jam: section of the scene config (release, tap_speed, max_energy, ...); the first is the reference"
        type: array
        minItems: 2
        items: {type: object}
  model_study:
    description: which sub-model moves the angle dependence (snakemake -j2 model_study; not part of the default target)
    type: object
    additionalProperties: false
    required: [angles, openings, seeds, variants]
    properties:
      scene: {type: object, default: {},
              description: "the scene of every run (keys of the scene config); unset keys take the thesis scene's values, not the preset's scene:"}
      angles: {type: array, minItems: 2, items: {type: number, minimum: 0, maximum: 80},
               description: "the shallowest and the steepest are compared (the experiment has lines at 15 and 60 deg)"}
      openings: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}, description: "m"}
      seeds:
        description: "n (seeds 0 to n - 1) or a list of seeds, run under every variant"
        oneOf:
          - {type: integer, minimum: 1}
          - {type: array, minItems: 1, items: {type: integer, minimum: 0}}
      observable: {enum: [steady_rate, empty_time, flowing_time], default: steady_rate,
                   description: "what of a run is its flux (calibration.observable's meanings): the steady rate suits a small container"}
      variants:
        description: "each {name: label (optional), scene: keys of the scene config over the study's scene}; the first is the reference"
        type: array
        minItems: 2
        items:
          type: object
          additionalProperties: false
          properties:
            name: {type: string}
            scene: {type: object, default: {}}
  full_size:
    description: the thesis' quoted cases at the thesis' own size (43 cm, 8750 particles), set beside the experiment's empty times without scaling (part of the default target)
    type: object
    additionalProperties: false
    required: [cases, seeds]
    properties:
      scene: {type: object, default: {},
              description: "keys of the scene config laid on the thesis scene (output settings, say); the preset's scaled-down scene: does not apply"}
      cases:
        type: array
        minItems: 1
        items:
          type: object
          additionalProperties: false
          required: [angle, opening]
          properties:
            angle: {type: number, minimum: 0, maximum: 80}
            opening: {type: number, exclusiveMinimum: 0, description: "m"}
      models: {type: array, minItems: 1, items: {enum: [elastic, plastic, restitution]}, default: [plastic, elastic]}
      seeds:
        description: "n (seeds 0 to n - 1) or a list of seeds"
        oneOf:
          - {type: integer, minimum: 1}
          - {type: array, minItems: 1, items: {type: integer, minimum: 0}}
  verify:
    description: the work-precision study and stability matrix (snakemake -j2 verify)
    type: object
    additionalProperties: false
    properties:
      integrators: {type: array, minItems: 2, items: {enum: [verlet, verlet_predicted, euler]},
                    default: [verlet, verlet_predicted, euler]}
      safeties: {type: array, minItems: 5, items: {type: number, exclusiveMinimum: 0, maximum: 0.4},
                 default: [0.025, 0.05, 0.1, 0.2, 0.4]}
      reference_safety: {type: number, exclusiveMinimum: 0, default: 0.0125,
                         description: "the converged fine-dt reference (velocity Verlet)"}
      speeds: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}, default: [0.1, 0.5, 2.0]}
      seeds: {type: array, minItems: 2, items: {type: integer, minimum: 0}, default: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]}
      scene: {type: object, default: {}, description: "overrides of the small verification hopper"}
      stability_cases: {type: [array, "null"], items: {type: string}, default: null,
                        description: "case slugs to run (null: all)"}
      plates:
        description: "disks between plates in a hopper that jams (verification.PLATE_SCENE), at the default dt and dt/2: rate, jams and stop time"
        type: object
        additionalProperties: false
        properties:
          seeds: {type: array, minItems: 2, items: {type: integer, minimum: 0}, default: [0, 1, 2, 3, 4, 5, 6, 7]}
          scene: {type: object, default: {}, description: "overrides of the plates case's hopper"}
        default: {}
    default: {}
  calibration:
    description: fit free contact parameters to the experiment's Beverloo lines (snakemake -j2 calibrate; not part of the default target)
    type: object
    additionalProperties: false
    required: [parameters, angles, openings, seeds]
    properties:
      scene: {type: object, default: {},
              description: "the base scene of every designed run (keys of the scene config); unset keys take the thesis scene's values, not the preset's scene:. Give it a small container that keeps the flux"}
      model: {type: object, default: {},
              description: "scene keys of the model being calibrated, laid on scene: (e.g. particles.shape: disk, material.model: elastic, plates.load: 0.2); the reference runs leave them out"}
      parameters:
        description: "free parameters: dotted scene key -> [low, high]; null removes a key an earlier config file gave (an overlay's way to fix it)"
        type: object
        minProperties: 1
        additionalProperties:
          oneOf:
            - {type: "null"}
            - type: array
              minItems: 2
              maxItems: 2
              items: {type: number}
      design:
        type: object
        additionalProperties: false
        properties:
          points: {type: integer, default: 10, description: "lhs, sobol: design points (3 or more; campaign.check_calibration says so in one line)"}
          method: {enum: [lhs, sobol, sequential], default: lhs,
                   description: "lhs or sobol: one space-filling design, Gaussian-process surrogates; sequential: one parameter on a log scale in rounds of fit -> propose -> run (docs/calibration.md)"}
          seed: {type: integer, minimum: 0, default: 0}
          initial: {type: array, items: {type: number}, description: "sequential: the parameter's values of round 0 (two or more, inside its range)"}
          rounds: {type: integer, minimum: 1, default: 3, description: "sequential: rounds at most, round 0 included"}
          per_round:
            description: "sequential: points a later round proposes (1: the estimate; 2 or more: its interval's ends and between), one number or a list, one per round after round 0"
            default: 2
            oneOf:
              - {type: integer, minimum: 1}
              - {type: array, minItems: 1, items: {type: integer, minimum: 1}}
          tolerance: {type: number, exclusiveMinimum: 0, default: 0.2, description: "sequential: done when the 95 % interval spans at most this in log10 of the parameter"}
          min_spacing: {type: number, exclusiveMinimum: 0, default: 0.05, description: "sequential: log10 distance under which a proposed point is one already run"}
          budget_core_hours: {type: number, exclusiveMinimum: 0, default: 12.0, description: "sequential: the planned cost (campaign.calibration_cost) may not pass it; a proposal that would is cut (seeds, then points)"}
        default: {}
      seeds:
        description: "n (seeds 0 to n - 1) or a list of seeds, run at every design point and case (at least one: campaign.check_calibration)"
        oneOf:
          - {type: integer}
          - {type: array, items: {type: integer, minimum: 0}}
      angles: {type: array, items: {type: number, minimum: 0, maximum: 80},
               description: "degrees; the experiment's Beverloo lines are at 15 and 60 (one angle or more)"}
      openings: {type: array, items: {type: number, exclusiveMinimum: 0}, description: "m (two or more for lhs, sobol; one or more for sequential)"}
      checks:
        description: "cases run at every design point but never fitted: their empty time is predicted (the thesis' quoted 0 deg / 2.9 cm)"
        type: array
        default: []
        items:
          type: object
          additionalProperties: false
          required: [angle, opening]
          properties:
            angle: {type: number, minimum: 0, maximum: 80}
            opening: {type: number, exclusiveMinimum: 0}
      reference: {type: boolean, default: true,
                  description: "also run the base scene without model: (the thesis' model) at every case and seed"}
      observable: {enum: [steady_rate, empty_time, flowing_time], default: steady_rate,
                   description: "what of a run is the experiment's flux: its steady rate (20-80 % of the discharge, jam stops left out; for a small container), its fill over its empty time, jam stops and all (the experiment's own definition; for a full-size design), or its fill over its empty time less the stops between each jam and the tap that freed it (flowing_time: a full-size design whose small openings jam, where the stops are the release rule's)"}
      flux_ratio:
        description: "the box correction of the calibrated model: the full-size hopper's flux (fill / empty time) over the calibration container's steady rate at the same case; the prediction compared with the experiment is the correction x the steady flux. One number for every case, or anchors measured with hopper-sim flux-ratio, linear in the opening between an angle's anchors and held beyond them; every angle of the cases needs one"
        default: 1.0
        oneOf: &flux_ratio
          - {type: number, exclusiveMinimum: 0}
          - type: array
            minItems: 1
            items:
              type: object
              additionalProperties: false
              required: [angle, opening, ratio]
              properties:
                angle: {type: number, minimum: 0, maximum: 80}
                opening: {type: number, exclusiveMinimum: 0}
                ratio: {type: number, exclusiveMinimum: 0}
      reference_flux_ratio:
        description: "the same correction for the reference runs (the thesis' model); default: flux_ratio when that is one number, required when it is anchors"
        oneOf: *flux_ratio
      holdout:
        type: object
        additionalProperties: false
        properties:
          fit: {type: array, items: {type: number}, default: [15]}
          predict: {type: array, items: {type: number}, default: [60]}
        default: {}
      bootstrap: {type: integer, minimum: 10, default: 200, description: "bootstrap replicates over seeds for the 95 % intervals"}
      discrepancy: {type: number, minimum: 0, default: 0.03,
                    description: "sequential: the model-discrepancy term, relative: each residual to the experiment is weighted by sqrt(scatter^2 + discrepancy^2) (docs/calibration.md)"}
      seed_scatter: {type: number, exclusiveMinimum: 0, default: 0.004,
                     description: "sequential: relative sd of one whole-discharge run between seeds (measured at full size: 0.1-0.4 %), the floor of every run's scatter"}
      seed_tolerance: {type: number, exclusiveMinimum: 0, default: 0.03,
                       description: "sequential: a case whose one-run scatter is within it runs one seed a point; others ceil((scatter / tolerance)^2), at most max_seeds (a windowed case's scatter: the one its next window is sized for)"}
      max_seeds: {type: integer, minimum: 1, default: 3}
      window:
        type: object
        additionalProperties: false
        description: "sequential: the windowed observable of small openings: the flowing-time flux over the exits from start to start + length of the fill, stops and release wakes off the clock; the run stops when its window is complete"
        properties:
          below: {type: number, exclusiveMinimum: 0, default: 0.035, description: "m: cases with a smaller opening use the window"}
          start: {type: number, minimum: 0, maximum: 0.5, default: 0.05, description: "fraction of the fill out before the window starts"}
          length: {type: number, exclusiveMinimum: 0, maximum: 0.9, default: 0.2, description: "round 0's window (fraction of the fill); later rounds' from the measured exits (rel_error)"}
          rel_error: {type: number, exclusiveMinimum: 0, default: 0.03, description: "relative standard error of a window's flux that sets the later rounds' length"}
          wake: {type: number, minimum: 0, default: 0.5, description: "s after each release off the clock, its exits not counted"}
          longest: {type: number, exclusiveMinimum: 0, maximum: 0.95, default: 0.6}
        default: {}
