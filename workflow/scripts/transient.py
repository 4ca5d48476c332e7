"""Transient response of the homogeneous closed loop from the configured initial state (rule transient)."""

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.study import gains_from_table, transient_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
c = sm.params.case
tr = c["transient"]
gains = gains_from_table(read_parquet(sm.input.gains), arm.gain_names)
table = transient_table(arm, c["omega"], gains, tr["x0"], tr.get("periods", 3.0), tr.get("points_per_period", 200))
log.info("transient from x0 = %s over %s periods", tr["x0"], tr.get("periods", 3.0))
write_parquet(table, sm.output[0], metadata={"arm": arm.name, "case": c["case"], "omega": c["omega"], "x0": tr["x0"]})
