# Worked examples of new arms (not in either paper).  Run with
#   snakemake -j2 --configfile config/examples.yaml
# (a --configfile replaces config/config.yaml, so only these studies run).
studies:
  steel_single_link:
    arm: config/arms/steel_single_link.yaml
    taguchi:
      iterations: 40
      levels:
        kp1: [2.0, 10.0, 40.0]    # N m/rad
        kd1: [1.0, 5.0, 20.0]     # N m s/rad
    cases:
      2pi: {omega_over_pi: 2, rho_d: 0.5}
      4pi: {omega_over_pi: 4, rho_d: 0.5}
      6pi: {omega_over_pi: 6, rho_d: 0.5}
    tables:
      steel_single_link_gains: {kind: gains, caption: "Steel single-link arm: designed gains"}
      steel_single_link_modal_constants: {kind: modal_constants}
    figures:
      steel_single_link_tip_path: {kind: tip_path, cases: [2pi, 4pi, 6pi]}
      steel_single_link_torque: {kind: torque, cases: [2pi, 6pi]}
  tr_long_payload:
    arm: config/arms/tr_long_payload.yaml
    taguchi:
      iterations: 40
      levels:
        kp1: [0.1, 3.0, 10.0]     # N/m
        kp2: [0.01, 0.2, 5.0]     # N m/rad
        kd1: [0.01, 5.0, 30.0]    # N s/m
        kd2: [0.01, 0.1, 2.0]     # N m s/rad
    cases:
      1pi: {omega_over_pi: 1, rho_d: 0.6}
      2pi: {omega_over_pi: 2, rho_d: 0.6}
      3pi: {omega_over_pi: 3, rho_d: 0.6}
    tables:
      tr_long_payload_gains: {kind: gains, caption: "T-R arm with l2 = 0.4 m and a tip payload: designed gains"}
    figures:
      tr_long_payload_tip_path: {kind: tip_path, cases: [1pi, 3pi]}
      tr_long_payload_forces: {kind: torque, cases: [1pi, 3pi]}
