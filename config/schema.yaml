$schema: "https://json-schema.org/draft/2020-12/schema"
description: Configuration of the RadDQN study workflow (config/config.yaml).
type: object
additionalProperties: false
required: [cases_file, results, cases, explorations, syncs, seeds, episodes, grouping, device, step,
           threads, checkpoint_every, window, table2_cases, dnc, intervals, stability,
           extra_seeds, reference,
           paper_tolerance, figures_dir, figure_variant, published, reference_exact,
           reference_paired, check_mode, leaderboard]
properties:
  cases_file: {type: string, minLength: 1, description: the scenario catalogue}
  results: {type: string, minLength: 1, description: root of the workflow's outputs}
  cases:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
  explorations:
    type: array
    minItems: 1
    uniqueItems: true
    items: {enum: [vanilla, restricted, partial]}
  syncs:
    type: array
    minItems: 1
    uniqueItems: true
    items: {enum: [vanilla, improvised]}
  seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0, maximum: 18446744073709551615}
  episodes: {type: integer, minimum: 1}
  hyper: {type: object, description: "raddqn.agent.train.Hyper fields (checked by the trainer's own rules)"}
  case_hyper:
    type: object
    additionalProperties: {type: object}
  grouping: {enum: [case, variant, run]}
  device: {enum: [auto, cpu, cuda]}
  step: {enum: [auto, fused, reference]}
  threads: {type: integer, minimum: 1}
  checkpoint_every: {type: integer, minimum: 1}
  window: {type: integer, minimum: 1}
  table2_cases:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string}
  dnc:
    type: object
    additionalProperties: false
    required: [last_episodes, min_win_rate]
    properties:
      last_episodes: {type: integer, minimum: 1}
      min_win_rate: {type: number, minimum: 0, maximum: 1}
  intervals:
    type: object
    additionalProperties: false
    required: [method, greedy_method, effect_method, confidence, resamples, seed]
    properties:
      method: {enum: [t, percentile, bca, bootstrap-t]}
      greedy_method: {enum: [t, percentile, bca, bootstrap-t]}
      effect_method: {enum: [t, percentile, bca, bootstrap-t]}
      confidence: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      resamples: {type: integer, minimum: 100}
      seed: {type: integer, minimum: 0}
  stability:
    type: object
    additionalProperties: false
    required: [level, resamples, seed]
    properties:
      level: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      resamples: {type: integer, minimum: 1}
      seed: {type: integer, minimum: 0}
  extra_seeds:
    type: object
    additionalProperties: false
    required: [cases, count]
    description: more seeds for some cases (not in the default study; raddqn.study.defaults.extra_seeds)
    properties:
      cases:
        type: array
        uniqueItems: true
        items: {type: string}
      count: {type: integer, minimum: 0}
  reference: {type: string}
  reference_exact: {type: string}
  reference_paired: {type: string}
  check_mode: {enum: [auto, exact, statistical]}
  figures_dir: {type: string, minLength: 1}
  leaderboard: {type: string, minLength: 1, description: the leaderboard's configuration file}
  published:
    type: [string, "null"]
    minLength: 1
    description: the published bundle to draw from instead of training (profiles/published)
  figure_variant:
    enum: [best, vanilla-vanilla, vanilla-improvised, restricted-vanilla, restricted-improvised,
           partial-vanilla, partial-improvised]
  paper_tolerance: {type: number, exclusiveMinimum: 0}
