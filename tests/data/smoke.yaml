# Smoke configuration: one Omega per study, 3 Taguchi iterations, every table and figure kind.
studies:
  single_link:
    arm: config/arms/single_link.yaml
    reference: single_link_2023
    taguchi:
      iterations: 3
      levels: {kp1: [1.0, 5.0, 25.0], kd1: [0.5, 7.0, 26.0]}
    cases:
      2pi: {omega_over_pi: 2, rho_d: 0.3}
    orbits: {enabled: false}  # the stiff 2pi gains: the orbit stage is smoke-tested on the T-R case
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
  tr_manipulator:
    arm: config/arms/tr_manipulator.yaml
    reference: tr_2022
    taguchi:
      iterations: 3
      levels: {kp1: [0.1, 3.0, 10.0], kp2: [0.01, 0.2, 25.0], kd1: [0.01, 5.0, 30.0], kd2: [0.01, 0.1, 35.0]}
    transient: {x0: [0.0, 0.0, 0.0, 0.7853981633974483, 2.4674011002723395, 0.0], periods: 2}
    cases:
      9pi: {omega_over_pi: 9, rho_d: 0.9}
    tables:
      smoke_tr_uncontrolled: {kind: uncontrolled, cases: [9pi]}
      smoke_tr_gains: {kind: gains}
    figures:
      smoke_tr_transient: {kind: transient, cases: [9pi]}
      smoke_tr_torque: {kind: torque, cases: [9pi]}
