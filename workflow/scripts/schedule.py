"""Gains scheduled over Omega by continuation from the case designs (rule schedule)."""

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.design.schedule import gain_schedule, rule_schedule
from flexstudy.design.study import gains_from_table
from flexstudy.response.periodic import with_validity
from flexstudy.validity import NULLABLE as VALIDITY_NULLABLE

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
s = dict(sm.params.schedule)
cases = {}
for cid, path in zip(sm.params.cases, sm.input.gains):
    row = read_parquet(path)
    cases[cid] = {"omega": float(row["omega"].iloc[0]), "rho_d": float(row["rho_d"].iloc[0]),
                  "gains": gains_from_table(row, arm.gain_names)}
log.info("arm %s: %d points, Omega/pi %.6g..%.6g, target %s = %g", arm.name, len(s["omega"]),
         s["omega"][0] / 3.141592653589793, s["omega"][-1] / 3.141592653589793, s["target"], s["target_value"])
if s.get("rule"):  # every Omega on its own: the design nearest to the reference (does not depend on a start)
    rule = {**s["rule"], "tol": s["tolerance"]}
    df = rule_schedule(arm, s["omega"], s["rho_d"], rule, logger=log)
else:
    df = gain_schedule(arm, s["omega"], s["rho_d"], s["levels"], iterations=s["iterations"], tol=s["tolerance"],
                       max_newton=s["max_newton"], refine=s["refine"], cases=cases, logger=log)
df = with_validity(df, arm, sm.config.get("validity"))
log.info("%d of %d points meet the target; largest Liouville residual %.2e", int(df["converged"].sum()), len(df),
         df["liouville_residual"].max())
write_parquet(df, sm.output[0], allow_null=("distance_ln", *VALIDITY_NULLABLE, "periodicity_residual"), metadata={"arm": arm.name, "target": s["target"], "target_value": s["target_value"],
                                          "tolerance": s["tolerance"]})
