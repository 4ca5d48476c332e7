# Smoke configuration of the design analyses: one single-link case, few points and samples.
studies:
  single_link:
    arm: config/arms/single_link.yaml
    reference: single_link_2023
    nonlinear: {enabled: false}
    fidelity: {enabled: false}
    taguchi:
      iterations: 20
      levels: {kp1: [1.0, 5.0, 25.0], kd1: [0.5, 7.0, 26.0]}
    schedule: {omega_over_pi: [9.5, 10.5], points: 5, decay_rate: -4.5}
    robustness:
      samples: 12
      seed: 3
      parameters:
        payload_mass: {range: [0.05, 0.15]}
        youngs_modulus: {relative: 0.1, distribution: normal}
    fastest_decay: {box: {kp1: [0.5, 1000.0], kd1: [0.1, 100.0]}, candidates: 8, starts: 2, maxiter: 5, xtol: 0.05}
    cases:
      10pi:
        omega_over_pi: 10
        rho_d: 0.4
        robustness: {robust: true, design_samples: 3, sweep: {parameter: payload_mass, range: [0.0, 0.6], points: 5}}
