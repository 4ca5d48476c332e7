# Studies of arms described as chains (model: chain), whose equations of motion the tool derives
# itself (flexstudy.models.symbolic).  Run with
#   snakemake -j2 --configfile config/chains.yaml
# The first job of each arm derives its equations (a few seconds; cached afterwards, see
# docs/adding_an_arm.md).
studies:
  rr_rigid_flexible:
    arm: config/arms/rr_rigid_flexible.yaml
    # |rho|max over a kp1 x kd1 grid per case (kp2, kd2 at the designed values)
    stability_map: {x: kp1, y: kd1, x_range: [0.0, 25.0], y_range: [0.0, 8.0], points: 40}  # N m/rad, N m s/rad
    omega_sweep: {omega_over_pi: [0.5, 4.0], points: 60}
    taguchi:
      iterations: 30
      tolerance: 1.0e-6
      levels:
        kp1: [1.0, 5.0, 20.0]     # N m/rad
        kp2: [0.5, 3.0, 10.0]     # N m/rad
        kd1: [0.1, 1.0, 5.0]      # N m s/rad
        kd2: [0.05, 0.5, 2.0]     # N m s/rad
    cases:
      1pi: {omega_over_pi: 1, rho_d: 0.5}
      2pi: {omega_over_pi: 2, rho_d: 0.5}
    tables:
      rr_rigid_flexible_gains: {kind: gains, caption: "RR arm, rigid link 1 and flexible link 2: designed gains"}
      rr_rigid_flexible_modal_constants: {kind: modal_constants, caption: "RR rigid-flexible arm: mode-1 constants of link 2 (all modes: results/rr_rigid_flexible/modal_constants.parquet)"}
    figures:
      rr_rigid_flexible_periodic: {kind: periodic, cases: [1pi, 2pi], caption: "RR rigid-flexible arm: periodic perturbations"}
      rr_rigid_flexible_tip_path: {kind: tip_path, cases: [1pi, 2pi], caption: "RR rigid-flexible arm: tip path, flexible vs rigid"}
      rr_rigid_flexible_torque: {kind: torque, cases: [1pi, 2pi], caption: "RR rigid-flexible arm: joint torques, flexible vs rigid"}
  rr_two_flexible:
    arm: config/arms/rr_two_flexible.yaml
    # nonlinear check: the fast second modes have amplitudes ~1e-5 m, so the default atol (1e-12)
    # floors the settle residual at ~1e-7; atol 1e-14 lowers it.  At most 12 periods (the verification
    # table says how many it took).
    nonlinear: {max_periods: 12, atol: 1.0e-14}
    stability_map: {x: kp1, y: kd1, x_range: [0.0, 20.0], y_range: [0.0, 3.0], points: 40}  # N m/rad, N m s/rad
    omega_sweep: {omega_over_pi: [0.25, 2.0], points: 60}
    taguchi:
      iterations: 30
      tolerance: 1.0e-6
      levels:
        kp1: [1.0, 5.0, 20.0]     # N m/rad
        kp2: [0.5, 3.0, 10.0]     # N m/rad
        kd1: [0.1, 1.0, 5.0]      # N m s/rad
        kd2: [0.05, 0.5, 2.0]     # N m s/rad
    # at Omega = 2 pi the Taguchi design stalls below rho_d = 0.5 (0.354); at pi/2 it stalls below 0.5
    # too (0.313 with these levels), so that case asks for rho_d = 0.3, which it reaches
    cases:
      halfpi: {omega_over_pi: 0.5, rho_d: 0.3}
      1pi: {omega_over_pi: 1, rho_d: 0.5}
    tables:
      rr_two_flexible_gains: {kind: gains, caption: "RR arm with two flexible links: designed gains"}
    figures:
      rr_two_flexible_periodic: {kind: periodic, cases: [halfpi, 1pi], caption: "RR two-flexible arm: periodic perturbations"}
      rr_two_flexible_tip_path: {kind: tip_path, cases: [halfpi, 1pi], caption: "RR two-flexible arm: tip path, flexible vs rigid"}
      rr_two_flexible_torque: {kind: torque, cases: [halfpi, 1pi], caption: "RR two-flexible arm: joint torques, flexible vs rigid"}
