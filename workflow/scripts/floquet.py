"""Floquet multipliers of the uncontrolled, designed (and the paper's) closed loops (rule floquet)."""

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.study import floquet_table, gains_from_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
c = sm.params.case
controllers = {"none": None, "designed": gains_from_table(read_parquet(sm.input.gains), arm.gain_names)}
if sm.params.paper_gains:
    controllers["paper"] = dict(sm.params.paper_gains)
table = floquet_table(arm, c["omega"], controllers)
log.info("multipliers at Omega = %.10g rad/s:\n%s", c["omega"], table.to_string())
write_parquet(table, sm.output[0], metadata={"arm": arm.name, "case": c["case"], "omega": c["omega"], "controllers": controllers})
