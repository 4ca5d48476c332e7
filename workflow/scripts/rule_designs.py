"""The sweeps' design rule at every case's Omega and target, next to the case design and the paper's gains
(rule rule_designs; studies whose schedule has a `rule`)."""

import numpy as np
import pandas as pd

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.design.schedule import rule_schedule
from flexstudy.design.study import gains_from_table
from flexstudy.response.periodic import with_validity
from flexstudy.validity import NULLABLE as VALIDITY_NULLABLE

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
s = dict(sm.params.schedule)
rule = {**s["rule"], "tol": s["tolerance"]}
ref = np.log([rule["reference"][g] for g in arm.gain_names])
rows = []
for cid, path in zip(sm.params.cases, sm.input.gains):
    case = read_parquet(path)
    omega, rho_d = float(case["omega"].iloc[0]), float(case["rho_d"].iloc[0])
    r = rule_schedule(arm, [omega], [rho_d], rule, logger=log).iloc[0].to_dict()
    row = {"case": cid, "omega_over_pi": r["omega_over_pi"], "rho_d": rho_d}
    row.update({g: r[g] for g in arm.gain_names})
    row.update(rho_max=r["rho_max"], converged=r["converged"], distance_ln=r["distance_ln"],
               liouville_residual=r["liouville_residual"])
    designed = gains_from_table(case, arm.gain_names)
    row.update({f"{g}_case_design": designed[g] for g in arm.gain_names})
    row["distance_ln_case_design"] = float(np.linalg.norm(np.log([designed[g] for g in arm.gain_names]) - ref))
    paper = (sm.params.paper or {}).get(cid)
    row.update({f"{g}_paper": (float(paper[g]) if paper else None) for g in arm.gain_names})
    row["distance_ln_paper"] = (float(np.linalg.norm(np.log([paper[g] for g in arm.gain_names]) - ref))
                                if paper else None)
    rows.append(row)
df = with_validity(pd.DataFrame(rows), arm, sm.config.get("validity"))
write_parquet(df, sm.output[0], metadata={"arm": arm.name, "rule": rule},
              allow_null=(*[c for c in df.columns if c.endswith("_paper")], *VALIDITY_NULLABLE,
                          "periodicity_residual"))
log.info("the rule's designs at the cases:\n%s", df.to_string())
