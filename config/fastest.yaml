# The T-R fastest decay with Sobol starts and the CMA-ES polish (docs/designs.md, "The fastest decay each
# Omega allows"): about 4 minutes more than the default run.  Run with
#   snakemake -j2 --configfile config/fastest.yaml
# It updates config/config.yaml key by key; results/tables/fastest_decay.* then hold these T-R rows.
studies:
  tr_manipulator:
    fastest_decay:
      candidates: 16      # Sobol points of the box (values only) to pick starts beside the designed and paper gains
      starts: 2
      maxiter: 30
      xtol: 1.0e-3
      # CMA-ES on the values from the 2 best distinct BFGS end points, 3000 points each
      polish: {starts: 2, evaluations: 3000}
