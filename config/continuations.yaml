# Continuations of the closed loop's periodic orbits over Omega (docs/orbits.md), with their folds, period
# doublings and Neimark-Sacker points: a heavier study on top of the default configuration,
#   snakemake -j2 --configfile config/config.yaml config/continuations.yaml
# (Snakemake merges the two files; these keys add to the studies of config/config.yaml).
# results/<study>/continuation/<name>.parquet and <name>_bifurcations.parquet, and their figures.
studies:
  single_link:
    continuations:
      # the low-damping gains of the parametric-resonance island of the stability map (docs/beyond_the_papers.md)
      island: {parameter: omega_over_pi, omega_over_pi: 1.0, gains: {kp1: 16.0, kd1: 0.1}, range: [1.0, 3.0], ds: 0.1, ds_max: 0.5, max_points: 60}
      # the designed 10pi gains
      designed_10pi: {parameter: omega_over_pi, case: 10pi, range: [2.0, 14.0], ds: 0.1, ds_max: 0.5, max_points: 60}
  tr_manipulator:
    continuations:
      # the designed 1pi gains
      designed_1pi: {parameter: omega_over_pi, case: 1pi, range: [0.5, 3.0], ds: 0.1, ds_max: 0.5, max_points: 60}
