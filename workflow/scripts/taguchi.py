"""Iterated Taguchi design of the PD gains, every case of a study, each on its own (rule
taguchi_<study>; one log and three Parquet files per case)."""

from flexstudy import load_arm
from flexstudy.io import setup_logging, write_parquet
from flexstudy.design.study import design_gains
from flexstudy.response.periodic import with_validity
from flexstudy.validity import NULLABLE as VALIDITY_NULLABLE

sm = snakemake  # noqa: F821  (injected by Snakemake)
arm = load_arm(sm.input.arm)
for j, c in enumerate(sm.params.cases):
    log = setup_logging(sm.log[j])
    log.info("arm %s, case %s: Omega = %.10g rad/s, rho_d = %g, %d iterations", arm.name, c["case"], c["omega"],
             c["rho_d"], c["iterations"])
    trials, levels, gains = design_gains(arm, c["case"], c["omega"], c["rho_d"], c["levels"], c["iterations"],
                                         tol=c["tolerance"], refine=c["refine"], logger=log)
    gains = with_validity(gains, arm, sm.config.get("validity"))
    log.info("designed gains:\n%s", gains.T.to_string())
    meta = {"arm": arm.name, "case": c["case"], "omega": c["omega"], "rho_d": c["rho_d"]}
    write_parquet(trials, sm.output.trials[j], metadata=meta)
    write_parquet(levels, sm.output.levels[j], metadata=meta)
    write_parquet(gains, sm.output.gains[j], metadata=meta, allow_null=(*VALIDITY_NULLABLE, "periodicity_residual"))
