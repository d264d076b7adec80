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
      name: {type: string, default: preset}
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
      models: {type: array, minItems: 1, items: {enum: [elastic, plastic]}}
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
        model: {enum: [elastic, plastic]}
        seeds: {type: array, minItems: 1, items: {type: integer, minimum: 0}}
  snapshot:
    description: the run whose frames give the snapshot and velocity-field pictures
    type: object
    additionalProperties: false
    required: [angle, opening, model, seed]
    properties:
      angle: {type: number, minimum: 0, maximum: 80}
      opening: {type: number, exclusiveMinimum: 0}
      model: {enum: [elastic, plastic]}
      seed: {type: integer, minimum: 0}
