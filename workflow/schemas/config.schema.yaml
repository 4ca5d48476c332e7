$schema: "https://json-schema.org/draft/2020-12/schema"
title: flexstudy study configuration
description: Studies of the pipeline; each names an arm file, Taguchi settings, Omega cases, tables and figures.
type: object
additionalProperties: false
anyOf:
  - required: [studies]
  - required: [sweeps]
properties:
  studies:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[a-z0-9_]+$"}
    additionalProperties: {$ref: "#/$defs/study"}
  sweeps:
    type: object
    minProperties: 1
    description: "Design-space sweeps (docs/sweeps.md): points over arm parameters, Omega and the target; one job per block."
    propertyNames: {pattern: "^[a-z0-9_]+$"}
    additionalProperties: {$ref: "#/$defs/sweep"}
$defs:
  gain_set:
    type: object
    minProperties: 2
    maxProperties: 8
    propertyNames: {pattern: "^k[pd][0-9]+$"}
    additionalProperties: {type: number, exclusiveMinimum: 0}
  gain_box:
    type: object
    minProperties: 2
    maxProperties: 8
    propertyNames: {pattern: "^k[pd][0-9]+$"}
    additionalProperties: {type: array, minItems: 2, maxItems: 2, items: {type: number, exclusiveMinimum: 0}}
  sweep_axis:
    type: object
    additionalProperties: false
    description: "`values: [...]`, or `range: [a, b]` with `points: n` (grid), or `range` / `relative` alone (sampled)."
    properties:
      values: {type: array, items: {type: number}}
      range: {type: array, minItems: 2, maxItems: 2, items: {type: number}}
      points: {type: integer, minimum: 1, maximum: 100000}
      relative: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      scale: {enum: [linear, log]}
  sweep:
    type: object
    additionalProperties: false
    required: [arm, axes, analyses]
    properties:
      arm: {type: string, description: "Arm file."}
      description: {type: string}
      axes:
        type: object
        minProperties: 1
        description: "Axis name -> values: a parameter key path of the arm file (`length`, `parameters.length`, `chain[1].body.payload.mass`), `omega_over_pi`, `omega`, `rho_d` or `decay_rate`."
        additionalProperties: {$ref: "#/$defs/sweep_axis"}
      omega_over_pi: {type: number, exclusiveMinimum: 0, description: "Fixed Omega / pi of a sweep without an Omega axis."}
      omega: {type: number, exclusiveMinimum: 0, description: "Fixed Omega (rad/s) of a sweep without an Omega axis."}
      target:
        type: object
        additionalProperties: false
        minProperties: 1
        maxProperties: 1
        properties:
          rho_d: {$ref: "#/$defs/rho_d"}
          decay_rate: {$ref: "#/$defs/decay_rate"}
      points:
        oneOf:
          - const: grid
          - type: object
            additionalProperties: false
            required: [sample, n]
            properties:
              sample: {enum: [sobol, lhs, saltelli]}
              n: {type: integer, minimum: 1, maximum: 10000000}
              seed: {type: integer, minimum: 0}
      analyses:
        type: object
        additionalProperties: false
        minProperties: 1
        properties:
          design:
            type: object
            additionalProperties: false
            required: [reference, box]
            properties:
              rule: {enum: [nearest, scale], description: "nearest: the gains on the target set nearest to `reference` in ln k; scale: lambda * reference with lambda nearest to 1."}
              reference: {$ref: "#/$defs/gain_set"}
              box: {$ref: "#/$defs/gain_box"}
              tol: {type: number, exclusiveMinimum: 0, maximum: 0.1}
              xtol: {type: number, exclusiveMinimum: 0, maximum: 0.1}
              max_iter: {type: integer, minimum: 1, maximum: 1000}
          fastest:
            type: object
            additionalProperties: false
            required: [box]
            properties:
              box: {$ref: "#/$defs/gain_box"}
              reference: {$ref: "#/$defs/gain_set"}
              candidates: {type: integer, minimum: 0, maximum: 4096}
              starts: {type: integer, minimum: 1, maximum: 64}
              maxiter: {type: integer, minimum: 0, maximum: 1000}
              xtol: {type: number, exclusiveMinimum: 0}
              seed: {type: integer, minimum: 0}
          evaluate:
            type: object
            additionalProperties: false
            description: "Fixed gains: `gains`, or a paper's design (`paper` of flexstudy.papers.reference and its `case`)."
            oneOf:
              - required: [gains]
              - required: [paper, case]
            properties:
              gains: {$ref: "#/$defs/gain_set"}
              paper: {type: string}
              case: {type: string}
      efforts:
        type: object
        additionalProperties: false
        properties:
          enabled: {type: boolean}
          points: {type: integer, minimum: 3, maximum: 100000}
          substeps: {type: integer, minimum: 1, maximum: 4096}
      engine:
        type: object
        additionalProperties: false
        properties:
          tol: {type: number, exclusiveMinimum: 0, maximum: 0.01}
          specialise: {type: boolean, description: "Compile a Floquet kernel specialised for this sweep's system size (once per machine; faster later runs, equal results)."}
      block:
        type: object
        description: "Tile size (values per block) per grid axis; `sample`: sample points per block."
        additionalProperties: {type: integer, minimum: 1}
      allow_large: {type: boolean}
      figures:
        type: object
        propertyNames: {pattern: "^[a-z0-9_]+$"}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [analysis, x, y, color]
          properties:
            analysis: {enum: [design, fastest, evaluate]}
            x: {type: string}
            y: {type: string}
            color: {type: string}
            facet: {type: string}
            fixed: {type: object, additionalProperties: {type: number}}
            log_color: {type: boolean}
            caption: {type: string}
      readings:
        type: object
        propertyNames: {pattern: "^[a-z0-9_]+$"}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [analysis, largest]
          properties:
            analysis: {enum: [design, fastest, evaluate]}
            largest: {type: string, description: "The axis whose largest feasible value is read, per combination of the other axes."}
            limits: {type: object, description: "Column -> upper bound a feasible point must also respect (e.g. peak_force1: 50).", additionalProperties: {type: number}}
            caption: {type: string}
      sensitivity:
        type: object
        additionalProperties: false
        required: [analysis, outputs]
        properties:
          analysis: {enum: [fastest, evaluate, design]}
          outputs: {type: array, minItems: 1, items: {enum: [rho_max, decay_rate, rho_min, decay_rate_min]}}
          resamples: {type: integer, minimum: 10, maximum: 100000}
          confidence: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
  id:
    type: string
    pattern: "^[a-z0-9_]+$"
  levels:
    type: object
    description: Initial Taguchi levels per gain (three increasing numbers each; N m/rad, N m s/rad, N/m, N s/m).
    minProperties: 1
    maxProperties: 4
    propertyNames: {pattern: "^k[pd][0-9]+$"}
    additionalProperties:
      type: array
      minItems: 3
      maxItems: 3
      items: {type: number, minimum: 0}
  refine:
    type: object
    additionalProperties: false
    required: [method]
    description: Optional refinement applied when the Taguchi iteration stalls above rho_d.
    properties:
      method: {enum: [restart, nelder_mead]}
      restarts: {type: integer, minimum: 1, maximum: 20}
      spread: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      maxiter: {type: integer, minimum: 10}
  transient:
    type: object
    additionalProperties: false
    required: [x0]
    description: Initial state [y; dy] (SI units) and duration of the transient response.
    properties:
      x0: {type: array, minItems: 2, items: {type: number}}
      periods: {type: number, exclusiveMinimum: 0, default: 3}
      points_per_period: {type: integer, minimum: 20, default: 200}
  rho_d: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, description: "Target |rho|max, dimensionless."}
  decay_rate:
    type: number
    exclusiveMaximum: 0
    description: "Target Floquet decay rate sigma_d = ln(rho_d) / T, 1/s (< 0); converted to rho_d = exp(sigma_d 2 pi / Omega)."
  uncertainty:
    type: object
    additionalProperties: false
    description: "Spread of one arm parameter: `relative` (uniform: nominal * [1 - r, 1 + r]; normal: standard deviation r * nominal, truncated to the parameter's sign) or an absolute uniform `range` [low, high] (SI units of the parameter)."
    oneOf:
      - required: [relative]
      - required: [range]
    properties:
      relative: {type: number, exclusiveMinimum: 0}
      range: {type: array, minItems: 2, maxItems: 2, items: {type: number}}
      distribution: {enum: [uniform, normal], default: uniform}
  robustness:
    type: object
    additionalProperties: false
    description: "Evaluate the designed gains on arms whose parameters are sampled (Monte Carlo, numpy Generator seeded by `seed`). A study-level block applies to every case; a case-level block updates it key by key (`parameters` is needed in one of them)."
    properties:
      # no `default:` here: the workflow's validation fills defaults into the config, and a default in a
      # case-level block would override the study-level value it is meant to inherit
      samples: {type: integer, minimum: 1, maximum: 100000, description: "Sampled arms (default 1000)."}
      seed: {type: integer, minimum: 0, description: "Seed of numpy's default_rng (default 0)."}
      cases: {type: array, minItems: 1, items: {$ref: "#/$defs/id"}, description: "Study-level block only: the cases it applies to (default: every case)."}
      parameters:
        type: object
        minProperties: 1
        propertyNames: {pattern: "^[a-z][a-z0-9_]*$"}
        additionalProperties: {$ref: "#/$defs/uncertainty"}
      robust: {type: boolean, description: "Also design gains meeting the target on every arm of a separate design sample (default false)."}
      design_samples: {type: integer, minimum: 2, maximum: 1000, description: "Arms of the robust design's sample (default 32)."}
      sweep:
        type: object
        additionalProperties: false
        required: [parameter, range]
        description: "One-parameter sweep of the designed (and the paper's) gains; the values where the target is lost."
        properties:
          parameter: {type: string}
          range: {type: array, minItems: 2, maxItems: 2, items: {type: number}}
          points: {type: integer, minimum: 3, maximum: 2000, default: 41}
  case:
    type: object
    additionalProperties: false
    allOf:
      - oneOf:
          - required: [omega]
          - required: [omega_over_pi]
      - oneOf:
          - required: [rho_d]
          - required: [decay_rate]
    properties:
      omega: {type: number, exclusiveMinimum: 0, description: "Omega, rad/s."}
      omega_over_pi: {type: number, exclusiveMinimum: 0, description: "Omega / pi, (rad/s)/pi."}
      rho_d: {$ref: "#/$defs/rho_d"}
      decay_rate: {$ref: "#/$defs/decay_rate"}
      robustness: {$ref: "#/$defs/robustness"}
      levels: {$ref: "#/$defs/levels"}
      iterations: {type: integer, exclusiveMinimum: 0, maximum: 1000}
      tolerance: {type: number, exclusiveMinimum: 0}
      refine: {$ref: "#/$defs/refine"}
      transient: {$ref: "#/$defs/transient"}
  table:
    type: object
    additionalProperties: false
    required: [kind]
    properties:
      kind: {enum: [modal_constants, first_iteration, levels_after_first, snr_history, gains, uncontrolled]}
      case: {$ref: "#/$defs/id"}
      cases: {type: array, minItems: 1, items: {$ref: "#/$defs/id"}}
      alt_rho_d: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      caption: {type: string}
  figure:
    type: object
    additionalProperties: false
    required: [kind, cases]
    properties:
      kind: {enum: [mean_snr, periodic, tip_path, torque, convergence, transient]}
      cases: {type: array, minItems: 1, items: {$ref: "#/$defs/id"}}
      caption: {type: string}
  study:
    type: object
    additionalProperties: false
    required: [arm, cases]
    properties:
      arm: {type: string, description: "Arm file, relative to the workflow root."}
      reference: {enum: [single_link_2023, tr_2022], description: "Paper whose printed values are put beside ours."}
      taguchi:
        type: object
        additionalProperties: false
        properties:
          iterations: {type: integer, exclusiveMinimum: 0, maximum: 1000, default: 60}
          levels: {$ref: "#/$defs/levels"}
          tolerance: {type: number, exclusiveMinimum: 0, default: 1.0e-6}
      transient: {$ref: "#/$defs/transient"}
      stability_map:
        type: object
        additionalProperties: false
        description: "|rho|max over a grid of two gains (the other gains at their designed values), per case."
        required: [x, y, x_range, y_range]
        properties:
          x: {type: string, pattern: "^k[pd][0-9]+$"}
          y: {type: string, pattern: "^k[pd][0-9]+$"}
          x_range: {type: array, minItems: 2, maxItems: 2, items: {type: number, minimum: 0}}
          y_range: {type: array, minItems: 2, maxItems: 2, items: {type: number, minimum: 0}}
          points: {type: integer, minimum: 4, maximum: 1000, default: 120}
          tol: {type: number, exclusiveMinimum: 0, maximum: 1.0e-2, default: 1.0e-7, description: "Requested absolute accuracy of every |rho|max of the map (dimensionless)."}
      omega_sweep:
        type: object
        additionalProperties: false
        description: "|rho|max of the uncontrolled and designed closed loops versus Omega (Omega/pi from start to stop)."
        required: [omega_over_pi]
        properties:
          omega_over_pi: {type: array, minItems: 2, maxItems: 2, items: {type: number, exclusiveMinimum: 0}}
          points: {type: integer, minimum: 4, maximum: 5000, default: 300}
          tol: {type: number, exclusiveMinimum: 0, maximum: 1.0e-2, default: 1.0e-7, description: "Requested absolute accuracy of every |rho|max of the sweep (dimensionless)."}
      schedule:
        type: object
        additionalProperties: false
        required: [omega_over_pi, points]
        description: "Gains scheduled over Omega: a design at `points` Omega values, each continued from its neighbour."
        oneOf:
          - required: [rho_d]
          - required: [decay_rate]
        properties:
          omega_over_pi: {type: array, minItems: 2, maxItems: 2, items: {type: number, exclusiveMinimum: 0}}
          points: {type: integer, minimum: 2, maximum: 2000}
          rho_d: {$ref: "#/$defs/rho_d"}
          decay_rate: {$ref: "#/$defs/decay_rate"}
          tolerance: {type: number, exclusiveMinimum: 0, description: "|rho|max - rho_d allowed; default: taguchi.tolerance."}
          max_newton: {type: integer, minimum: 1, maximum: 200, default: 12}
          refine: {$ref: "#/$defs/refine"}
          rule:
            type: object
            additionalProperties: false
            required: [reference, box]
            description: "Design every Omega on its own by the sweeps' rule (docs/sweeps.md): the gains on the target nearest in ln k to `reference` inside `box`, instead of continuation; also the rule's designs at the cases' Omega and target next to the paper's gains (results/<study>/rule_designs.parquet)."
            properties:
              reference: {$ref: "#/$defs/gain_set"}
              box: {$ref: "#/$defs/gain_box"}
      robustness: {$ref: "#/$defs/robustness"}
      fastest_decay:
        type: object
        additionalProperties: false
        description: "Smallest |rho|max within the gain box of the Taguchi levels, per case."
        properties:
          starts: {type: integer, minimum: 1, maximum: 64, default: 4}
          candidates: {type: integer, minimum: 0, maximum: 4096, default: 64, description: "Sobol points of the box evaluated to choose further start points."}
          maxiter: {type: integer, minimum: 1, maximum: 5000, default: 200, description: "Pattern-search iterations (one batched engine call each)."}
          xtol: {type: number, exclusiveMinimum: 0, maximum: 1, default: 1.0e-3, description: "Final pattern step in ln k (relative gain change)."}
      nonlinear:
        type: object
        additionalProperties: false
        description: Simulation of the nonlinear equations of motion under the same closed-loop law.
        properties:
          enabled: {type: boolean, default: true}
          max_periods: {type: integer, minimum: 1, maximum: 1000, default: 60}
          rtol: {type: number, exclusiveMinimum: 0, default: 1.0e-10}
          atol: {type: number, exclusiveMinimum: 0, default: 1.0e-12}
      fidelity:
        type: object
        additionalProperties: false
        description: Model-fidelity study of a single-link arm (more modes, geometric stiffness, foreshortening).
        properties:
          enabled: {type: boolean, default: true}
          modes: {type: array, minItems: 1, items: {type: integer, minimum: 1, maximum: 8}, default: [1, 2, 3, 4]}
      cases:
        type: object
        minProperties: 1
        propertyNames: {pattern: "^[a-z0-9_]+$"}
        additionalProperties: {$ref: "#/$defs/case"}
      tables:
        type: object
        propertyNames: {pattern: "^[a-z0-9_]+$"}
        additionalProperties: {$ref: "#/$defs/table"}
      figures:
        type: object
        propertyNames: {pattern: "^[a-z0-9_]+$"}
        additionalProperties: {$ref: "#/$defs/figure"}
