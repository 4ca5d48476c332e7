"""Modal constants of the study's flexible link (rule modal_constants)."""

from flexstudy import load_arm
from flexstudy.io import setup_logging, write_parquet
from flexstudy.design.study import modal_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
table = modal_table(arm)
log.info("modal constants of %s:\n%s", arm.name, table.to_string())
write_parquet(table, sm.output[0], metadata={"arm": arm.name, "units": {"C": "m", "D": "m^2", "m": "m", "k_star": "1/m^3"}})
