# Smoke configuration, single-link study only (the same study as in smoke.yaml): interruption tests.
studies:
  single_link:
    arm: config/arms/single_link.yaml
    reference: single_link_2023
    taguchi:
      iterations: 3
      levels: {kp1: [1.0, 5.0, 25.0], kd1: [0.5, 7.0, 26.0]}
    cases:
      2pi: {omega_over_pi: 2, rho_d: 0.3}
    orbits: {enabled: false}  # as in smoke.yaml
    tables:
      smoke_sl_modal: {kind: modal_constants}
      smoke_sl_first: {kind: first_iteration, case: 2pi}
      smoke_sl_levels: {kind: levels_after_first, case: 2pi}
      smoke_sl_snr: {kind: snr_history, case: 2pi}
      smoke_sl_gains: {kind: gains}
    figures:
      smoke_sl_mean_snr: {kind: mean_snr, cases: [2pi]}
      smoke_sl_periodic: {kind: periodic, cases: [2pi]}
      smoke_sl_tip: {kind: tip_path, cases: [2pi]}
      smoke_sl_torque: {kind: torque, cases: [2pi]}
      smoke_sl_convergence: {kind: convergence, cases: [2pi]}
