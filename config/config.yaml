# flexstudy: the studies that `snakemake -j2` runs.
# Omega cases: omega_over_pi: k means Omega = k*pi rad/s (case id "kpi").
studies:
  single_link:
    arm: config/arms/single_link.yaml
    reference: single_link_2023
    # target closed_loop_modes: N = 1..6 with the hub free with its inertia and the joint PD on it
    closed_loop_modes: {modes: [1, 2, 3, 4, 5, 6]}
    # "Where in the gain plane is the arm stable?": |rho|max over a kp1 x kd1 grid per case
    # (results/single_link/stability/<case>.parquet, results/figures/single_link_stability_<case>.png).
    # The ranges contain the Taguchi path of every case (middle levels kp1 5..37.5, kd1 3.75..30.75)
    # and the paper's gains (Table VI); the rule widens them if a path or a marked point falls outside.
    stability_map: {x: kp1, y: kd1, x_range: [0.0, 50.0], y_range: [0.0, 35.0], points: 100}  # N m/rad, N m s/rad
    # |rho|max of the uncontrolled arm and of the designed gains of every case versus Omega
    omega_sweep: {omega_over_pi: [0.5, 14.0], points: 300}
    # Designs an engineer can deploy (docs/designs.md): gains scheduled over Omega
    # (results/single_link/schedule.parquet) for the paper's stated rho_d = 0.3 at every Omega, each Omega
    # designed on its own by the sweeps' rule: the gains on the target nearest in ln k to the reference
    # set (so the schedule does not depend on where it starts); the same rule at the cases' Omega and
    # target next to the paper's gains: results/single_link/rule_designs.parquet
    schedule:
      omega_over_pi: [2.0, 12.0]
      points: 41
      rho_d: 0.3
      rule:
        reference: {kp1: 20.0, kd1: 6.0}              # N m/rad, N m s/rad
        box: {kp1: [0.5, 500.0], kd1: [0.1, 100.0]}
    # the designed gains on 1000 arms with uncertain parameters (uniform; Monte Carlo, seeded);
    # two of the six cases (the Table III case and the 10pi payload question), to keep the default
    # run within its time budget (2pi alone costs ~3 s: its stiff gains need 240-320 Magnus steps)
    robustness:
      cases: [2pi, 10pi]
      samples: 1000
      seed: 2023
      parameters:
        youngs_modulus: {relative: 0.1}   # E +-10 %
        density: {relative: 0.05}         # rho +-5 %
        payload_mass: {range: [0.0, 0.2]} # m_E 0..0.2 kg (nominal 0.1)
        drag: {relative: 0.5}             # alpha +-50 %
    # smallest |rho|max reachable within a stated gain box, per case (BFGS with exact gradients)
    fastest_decay:
      box: {kp1: [0.5, 1000.0], kd1: [0.1, 100.0]}   # N m/rad, N m s/rad
      # a budget whose sigma_min a 4x larger one matches within 2 % (benchmarks/fastest_budgets.py)
      candidates: 64
      starts: 4
      maxiter: 100
      xtol: 1.0e-3
    # The closed loop's own periodic orbit of every case (docs/orbits.md; `orbits: {enabled: false}` skips it):
    # results/single_link/orbits/<case>.parquet, results/tables/orbits.*.  Its continuations over Omega, with
    # their folds, period doublings and Neimark-Sacker points: results/single_link/continuation/<name>.parquet,
    # <name>_bifurcations.parquet and results/figures/single_link_continuation_<name>.png
    continuations:
      # the low-damping gains of the parametric-resonance island of the stability map (docs/beyond_the_papers.md)
      island: {parameter: omega_over_pi, omega_over_pi: 1.0, gains: {kp1: 16.0, kd1: 0.1}, range: [1.0, 3.0], ds: 0.3, ds_max: 0.8, max_points: 60}
      # the designed 10pi gains
      designed_10pi: {parameter: omega_over_pi, case: 10pi, range: [2.0, 14.0], ds: 0.3, ds_max: 0.8, max_points: 60}
    taguchi:
      iterations: 60
      tolerance: 1.0e-6
      levels:                 # Table II
        kp1: [1.0, 5.0, 25.0]   # N m/rad
        kd1: [0.5, 7.0, 26.0]   # N m s/rad
    # rho_d: Table VI does not print it.  The text states rho_d = 0.3 (eq. 49, eq. 54), and the
    # paper's gains at 2pi-6pi give |rho|max = 0.300 in our engine; at 8pi-12pi the paper's gains
    # give |rho|max = 0.400 (also found by an independent computation), so those rows were
    # designed with rho_d = 0.4.  results/tables/table_vi.* shows paper_rho_max for every row.
    cases:
      2pi: {omega_over_pi: 2, rho_d: 0.3}
      4pi: {omega_over_pi: 4, rho_d: 0.3}
      6pi: {omega_over_pi: 6, rho_d: 0.3}
      8pi: {omega_over_pi: 8, rho_d: 0.4}
      10pi:
        omega_over_pi: 10
        rho_d: 0.4
        # + a design meeting rho_d on all of 32 sampled arms, and the payload the design tolerates
        robustness: {robust: true, sweep: {parameter: payload_mass, range: [0.0, 1.0], points: 41}}
      12pi: {omega_over_pi: 12, rho_d: 0.4}
    tables:
      single_link_modal_constants: {kind: modal_constants, caption: "Modal constants after Table I"}
      table_iii: {kind: first_iteration, case: 2pi, caption: "Table III: first L9 iteration at Omega = 2 pi"}
      table_iv: {kind: levels_after_first, case: 2pi, caption: "Table IV: levels after the first iteration"}
      table_v: {kind: snr_history, case: 2pi, caption: "Table V: best mean SNR per iteration"}
      table_vi: {kind: gains, caption: "Table VI: designed gains per Omega"}
    figures:
      fig2_mean_snr: {kind: mean_snr, cases: [2pi], caption: "Fig. 2: mean SNR per level, first iteration, Omega = 2 pi"}
      fig3_periodic: {kind: periodic, cases: [2pi, 6pi, 10pi], caption: "Fig. 3: periodic perturbations y1, y2"}
      fig4_tip_path: {kind: tip_path, cases: [2pi, 6pi, 10pi], caption: "Fig. 4: tip path, flexible vs rigid"}
      fig5_torque: {kind: torque, cases: [6pi, 10pi], caption: "Fig. 5: hub torque, flexible vs rigid"}
      single_link_taguchi_convergence: {kind: convergence, cases: [2pi, 4pi, 6pi, 8pi, 10pi, 12pi], caption: "Single-link: convergence of the iterated Taguchi design"}

  tr_manipulator:
    arm: config/arms/tr_manipulator.yaml
    reference: tr_2022
    # target closed_loop_modes: N = 1..6 with the hub free and the joint PD on it; the hand-written
    # T-R model has one mode, its chain form (same physics) takes any number
    closed_loop_modes: {arm: config/arms/tr_manipulator_chain.yaml, modes: [1, 2, 3, 4, 5, 6]}
    # |rho|max over a kp1 x kd1 grid per case, kp2 and kd2 at the case's designed values
    # (Taguchi path kp1 3..13.5, kd1 5..30; paper's kp1 7.3..14.8, kd1 6.2..28.4).  A T-R
    # monodromy (6 states) costs ~3x a single-link one: 100 x 100 is 0.5-2 s per case.
    stability_map: {x: kp1, y: kd1, x_range: [0.0, 20.0], y_range: [0.0, 35.0], points: 100}  # N/m, N s/m
    omega_sweep: {omega_over_pi: [0.5, 10.0], points: 300}
    # gains scheduled over Omega for one decay rate, sigma_d = ln(0.4)/2 1/s: rho_d = 0.4 at pi
    # (the 1pi case) rising to exp(-0.4581 * 2/9) = 0.903 at 9 pi, close to the paper's 0.9 there
    schedule: {omega_over_pi: [1.0, 9.0], points: 41, decay_rate: -0.45814536593707755}
    robustness:
      cases: [1pi, 9pi]
      samples: 500
      seed: 2022
      parameters:
        youngs_modulus: {relative: 0.1}    # E +-10 %
        payload_mass: {range: [0.0, 0.01]} # m_E 0..10 g (the flexible link itself weighs 47 g)
        drag_1: {relative: 0.5}            # alpha1 +-50 %
        drag_2: {relative: 0.5}            # alpha2 +-50 %
    # (a T-R monodromy at the stiff corners of the box costs ~10x one near the designs, a gradient ~20x a value)
    fastest_decay:
      box: {kp1: [0.1, 30.0], kp2: [0.01, 30.0], kd1: [0.01, 40.0], kd2: [0.01, 40.0]}  # N/m, N m/rad, N s/m, N m s/rad
      # Off in the default run: its minima lie where multipliers coalesce (needles), BFGS alone stops 14-33 %
      # short of them, and the CMA-ES polish, its restart and hops that reach them cost about 6 minutes for the
      # five cases (docs/designs.md).  `enabled: true` (or delete the line) runs it.
      enabled: false
      candidates: 16
      starts: 2
      maxiter: 30
      xtol: 1.0e-3
      polish: {starts: 1, popsize: 64, refine: 0.01, hops: 16}   # CMA-ES from the best BFGS end point, a local restart, 16 hops
    # the orbit of every case (docs/orbits.md), and its continuation over Omega from the designed 1pi gains
    continuations:
      designed_1pi: {parameter: omega_over_pi, case: 1pi, range: [0.5, 3.0], ds: 0.3, ds_max: 0.8, max_points: 60}
    taguchi:
      iterations: 60
      tolerance: 1.0e-6
      levels:                 # Table 3
        kp1: [0.1, 3.0, 10.0]   # N/m
        kp2: [0.01, 0.2, 25.0]  # N m/rad
        kd1: [0.01, 5.0, 30.0]  # N s/m
        kd2: [0.01, 0.1, 35.0]  # N m s/rad
    # Eq. (32) prints a 4-entry initial state [0 0 0.25pi 0.25pi^2] for the 6-state system.
    # Interpretation used here (configurable): the entries are the joint states
    # [y1, y2, dy1, dy2] and the elastic state starts at rest, i.e.
    # [y1, y2, y3, dy1, dy2, dy3] = [0, 0, 0, 0.25pi m/s, 0.25pi^2 rad/s, 0].
    transient:
      x0: [0.0, 0.0, 0.0, 0.7853981633974483, 2.4674011002723395, 0.0]
      periods: 3
      points_per_period: 200
    cases:                    # Table 7
      1pi:
        omega_over_pi: 1
        rho_d: 0.4
        robustness: {sweep: {parameter: payload_mass, range: [0.0, 0.05], points: 41}}
      2pi: {omega_over_pi: 2, rho_d: 0.4}
      4pi: {omega_over_pi: 4, rho_d: 0.5, refine: {method: newton}}
      8pi: {omega_over_pi: 8, rho_d: 0.75, refine: {method: newton}}
      9pi: {omega_over_pi: 9, rho_d: 0.9}
    tables:
      tr_modal_constants: {kind: modal_constants, caption: "Modal constants, eq. (10)"}
      table_2: {kind: uncontrolled, cases: [1pi, 2pi, 4pi, 8pi], caption: "Table 2: moduli of the uncontrolled multipliers"}
      table_4: {kind: first_iteration, case: 1pi, alt_rho_d: 0.9, caption: "Table 4: first L9 iteration at Omega = pi"}
      table_5: {kind: levels_after_first, case: 1pi, caption: "Table 5: levels after the first iteration"}
      table_6: {kind: snr_history, case: 1pi, caption: "Table 6: best mean SNR per iteration"}
      table_7: {kind: gains, caption: "Table 7: designed gains per Omega"}
    figures:
      fig2_tr_mean_snr: {kind: mean_snr, cases: [1pi], caption: "T-R Fig. 2: mean SNR per level, first iteration, Omega = pi"}
      fig3_tr_transient_1pi: {kind: transient, cases: [1pi], caption: "T-R Fig. 3: transient vibration with control, Omega = pi"}
      fig4_tr_transient_2pi: {kind: transient, cases: [2pi], caption: "T-R Fig. 4: transient vibration with control, Omega = 2 pi"}
      fig5_tr_transient_4pi: {kind: transient, cases: [4pi], caption: "T-R Fig. 5: transient vibration with control, Omega = 4 pi"}
      fig6_tr_transient_8pi: {kind: transient, cases: [8pi], caption: "T-R Fig. 6: transient vibration with control, Omega = 8 pi"}
      fig7_tr_periodic_1pi: {kind: periodic, cases: [1pi], caption: "T-R Fig. 7: periodic perturbations, Omega = pi"}
      fig8_tr_periodic_2pi: {kind: periodic, cases: [2pi], caption: "T-R Fig. 8: periodic perturbations, Omega = 2 pi"}
      fig9_tr_periodic_4pi: {kind: periodic, cases: [4pi], caption: "T-R Fig. 9: periodic perturbations, Omega = 4 pi"}
      fig10_tr_tip_1pi: {kind: tip_path, cases: [1pi], caption: "T-R Fig. 10: tip E, flexible vs rigid, Omega = pi"}
      fig11_tr_tip_2pi: {kind: tip_path, cases: [2pi], caption: "T-R Fig. 11: tip E, flexible vs rigid, Omega = 2 pi"}
      fig12_tr_tip_4pi: {kind: tip_path, cases: [4pi], caption: "T-R Fig. 12: tip E, flexible vs rigid, Omega = 4 pi"}
      fig13_tr_forces_1pi: {kind: torque, cases: [1pi], caption: "T-R Fig. 13: F and tau, flexible vs rigid, Omega = pi"}
      fig14_tr_forces_2pi: {kind: torque, cases: [2pi], caption: "T-R Fig. 14: F and tau, flexible vs rigid, Omega = 2 pi"}
      fig15_tr_forces_4pi: {kind: torque, cases: [4pi], caption: "T-R Fig. 15: F and tau, flexible vs rigid, Omega = 4 pi"}
      tr_taguchi_convergence: {kind: convergence, cases: [1pi, 2pi, 4pi, 8pi, 9pi], caption: "T-R: convergence of the iterated Taguchi design (4pi, 8pi stall; refined by Newton steps with the exact gradient)"}
