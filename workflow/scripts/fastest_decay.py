"""Smallest |rho|max found within the stated gain box, per case, with the model's validity at those gains
(rule fastest_decay)."""

from flexstudy import load_arm
from flexstudy.design.fastest import fastest_table
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.design.study import gains_from_table
from flexstudy.response.periodic import with_validity
from flexstudy.validity import NULLABLE as VALIDITY_NULLABLE

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
spec = dict(sm.params.spec)
spec.pop("enabled", None)
cases = {}
for (cid, c), gpath, lpath in zip(sm.params.cases.items(), sm.input.gains, sm.input.levels):
    row = read_parquet(gpath)
    cases[cid] = {"omega": c["omega"], "rho_d": c["rho_d"], "paper": c["paper"], "levels": read_parquet(lpath),
                  "designed": gains_from_table(row, arm.gain_names), "rho_max": float(row["rho_max"].iloc[0])}
df = fastest_table(arm, cases, logger=log, **spec)
# the fastest gains are a design: whether the model holds at them (their periodic response)
df = with_validity(df, arm, sm.config.get("validity"))
log.info("fastest decay:\n%s", df.to_string())
write_parquet(df, sm.output[0], metadata={"arm": arm.name, "settings": spec}, allow_null=(*VALIDITY_NULLABLE, "periodicity_residual"))
