# An overlay of config/config.yaml for benchmarks/fastest_budgets.py (--overlay): the T-R fastest-decay search
# with 16 Sobol candidates and the CMA-ES polish (docs/designs.md, "The fastest decay each Omega allows").  In a
# workflow config the same keys go under studies.tr_manipulator.fastest_decay.
studies:
  tr_manipulator:
    fastest_decay:
      candidates: 16      # Sobol points of the box (values only) to pick starts beside the designed and paper gains
      starts: 2
      maxiter: 30
      xtol: 1.0e-3
      # CMA-ES (population 32, first step 0.3 in ln k) on the values from the best BFGS end point
      polish: {starts: 1}
