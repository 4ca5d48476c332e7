"""The designed gains of every configured case on sampled arms; robust design and parameter sweep (rule robustness_<study>)."""

import pandas as pd

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.design.robustness import robustness_case
from flexstudy.design.study import gains_from_table
from flexstudy.validity import NULLABLE as VALIDITY_NULLABLE, with_stiffness_validity

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
summaries, sweeps, limits = [], [], []
for (cid, c), gpath, out in zip(sm.params.cases.items(), sm.input.gains, sm.output.samples):
    log.info("case %s: Omega = %.10g rad/s, rho_d = %g, %d samples", cid, c["omega"], c["rho_d"], c["robustness"]["samples"])
    res = robustness_case(arm, c["omega"], c["rho_d"], c["robustness"], gains_from_table(read_parquet(gpath), arm.gain_names),
                          paper=c["paper"], tol=c["tolerance"], logger=log)
    samples = with_stiffness_validity(res["samples"], arm, c["omega"], sm.config.get("validity"))
    write_parquet(samples, out, metadata={"arm": arm.name, "case": cid, "robustness": c["robustness"]},
                  allow_null=VALIDITY_NULLABLE)
    summaries.append(res["summary"].assign(case=cid))
    if res["sweep"] is not None:
        sweeps.append(res["sweep"].assign(case=cid))
        limits.append(res["limits"].assign(case=cid))
empty = pd.DataFrame({"case": pd.Series(dtype=str)})
nulls = ("target_met_low", "target_met_high", "stable_low", "stable_high", "robust_converged")
write_parquet(pd.concat(summaries, ignore_index=True), sm.output.summary, allow_null=nulls)
write_parquet(pd.concat(sweeps, ignore_index=True) if sweeps else empty, sm.output.sweep)
write_parquet(pd.concat(limits, ignore_index=True) if limits else empty, sm.output.limits, allow_null=nulls)
