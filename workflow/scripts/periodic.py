"""Periodic response of the forced closed loop with the designed gains (rule periodic)."""

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.study import gains_from_table, periodic_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
c = sm.params.case
gains = gains_from_table(read_parquet(sm.input.gains), arm.gain_names)
table, meta = periodic_table(arm, c["omega"], gains)
log.info("periodic response: %s", meta)
write_parquet(table, sm.output[0], metadata={"arm": arm.name, "case": c["case"], **meta})
