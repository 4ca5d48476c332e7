# Design-space sweeps (docs/sweeps.md): the parameter study over the arm itself.  Run with
#   snakemake -j2 --configfile config/sweeps.yaml
# Each sweep writes the hive-partitioned dataset results/sweeps/<sweep>/analysis=<analysis>/<block>.parquet
# (one row per point and analysis), results/sweep_tables/<sweep>/ (summary, readings, Sobol' indices) and
# results/figures/sweeps/<sweep>/.  Gains are in N m/rad and N m s/rad.
sweeps:
  # (a) how long and how heavy may the single-link arm be for a decay of 3 1/s, at which speeds, and at
  # what gains, torques and deflections: 13 x 11 x 6 = 858 points, each with the design nearest to the
  # reference gains and the fastest decay of the gain box
  single_link_length_payload:
    arm: config/arms/single_link_stiffened.yaml
    axes:
      length: {range: [0.6, 1.2], points: 13}        # m
      payload_mass: {range: [0.0, 0.5], points: 11}  # kg
      omega_over_pi: {values: [2, 4, 6, 8, 10, 12]}
    target: {decay_rate: -3.0}                       # sigma_d, 1/s
    analyses:
      design:
        reference: {kp1: 20.0, kd1: 6.0}             # the design is the gain set on the target nearest to this (in ln k)
        box: {kp1: [0.5, 500.0], kd1: [0.1, 100.0]}
        # d sigma / d length and d sigma / d payload_mass at the designed gains (docs/sweeps.md): 1.2-1.3 x a block's cost
        gradients: true
      fastest:
        box: {kp1: [0.5, 500.0], kd1: [0.1, 100.0]}
        reference: {kp1: 20.0, kd1: 6.0}
        # the search's budget: BFGS from the 2 best of the reference, the design and 16 Sobol points, until a
        # step moves no ln k by more than 1e-5 (docs/sweeps.md: two budgets compared)
        candidates: 16
        starts: 2
        xtol: 1.0e-5
        maxiter: 100
    efforts: {points: 201, substeps: 8}
    readings:
      largest_payload:
        analysis: design
        largest: payload_mass
        caption: "Largest payload (kg) up to which sigma_d = -3 1/s is met, per length and Omega"
      largest_payload_50nm:
        analysis: design
        largest: payload_mass
        limits: {peak_force1: 50.0}                  # N m
        caption: "Largest payload (kg) meeting sigma_d = -3 1/s with a peak hub torque <= 50 N m, per length and Omega"
    figures:
      design_kp1:
        analysis: design
        x: length
        y: payload_mass
        facet: omega_over_pi
        color: kp1
        caption: "Designed kp1 (N m/rad) for sigma_d = -3 1/s"
      design_torque:
        analysis: design
        x: length
        y: payload_mass
        facet: omega_over_pi
        color: peak_force1
        log_color: true
        caption: "Peak hub torque (N m) of the designed closed loop"
      fastest_sigma:
        analysis: fastest
        x: length
        y: payload_mass
        facet: omega_over_pi
        color: decay_rate_min
        caption: "Fastest decay rate sigma_min (1/s) in the gain box"

  # (b) the RR arm with a flexible link 2 (config/arms/rr_rigid_flexible.yaml): link-2 length x payload at
  # Omega = pi and 2 pi, 9 x 9 x 2 = 162 nearest designs for rho_d = 0.5
  rr_link2_length_payload:
    arm: config/arms/rr_rigid_flexible.yaml
    axes:
      chain[1].body.length: {range: [0.3, 0.7], points: 9}         # m
      chain[1].body.payload.mass: {range: [0.0, 0.2], points: 9}   # kg
      omega_over_pi: {values: [1, 2]}
    target: {rho_d: 0.5}
    # a chain monodromy costs ~30 x a single-link one: |rho|max to 1e-7, designs to 1e-5
    # (specialise: a Floquet kernel compiled for the 8 x 8 closed loop, once per machine; equal results)
    engine: {tol: 1.0e-7, specialise: true}
    analyses:
      design:
        # four gains: the gain set on the target nearest in ln k to the reference (96 rays; docs/sweeps.md)
        rule: nearest
        tol: 1.0e-5
        reference: {kp1: 5.0, kp2: 3.0, kd1: 1.0, kd2: 0.5}
        box: {kp1: [0.1, 100.0], kp2: [0.05, 50.0], kd1: [0.01, 20.0], kd2: [0.005, 10.0]}
    efforts: {points: 101, substeps: 8}
    readings:
      largest_payload:
        analysis: design
        largest: chain[1].body.payload.mass
        caption: "Largest link-2 payload (kg) meeting rho_d = 0.5, per link-2 length and Omega"

  # (c) which uncertain parameters matter most for the stability of the paper's 10 pi design: Sobol'
  # indices from Saltelli's design, N = 256 (256 x 7 = 1792 arms), and DGSM from the exact gradients beside them
  single_link_10pi_sensitivity:
    arm: config/arms/single_link_stiffened.yaml
    omega_over_pi: 10
    axes:
      youngs_modulus: {relative: 0.1}   # E +-10 %
      density: {relative: 0.05}         # rho +-5 %
      payload_mass: {range: [0.0, 0.2]} # kg
      drag: {relative: 0.5}             # alpha +-50 %
      length: {relative: 0.05}          # l +-5 %
    points: {sample: saltelli, n: 256, seed: 10}
    analyses:
      # gradients: d sigma / d p and d |rho|max / d p of every axis at every point (docs/sweeps.md), for DGSM
      evaluate: {paper: single_link_2023, case: 10pi, gradients: true}
    efforts: {enabled: false}
    # dgsm: derivative-based global sensitivity measures and their bounds on the total indices, beside them
    sensitivity: {analysis: evaluate, outputs: [rho_max, decay_rate], dgsm: true}
    # four blocks of 448 points: with the gradients a point costs ~20 x its evaluation, so -j2 runs two at once
    block: {sample: 448}
