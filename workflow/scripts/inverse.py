"""Tip motion, position error and actuator forces from the periodic response (rule inverse)."""

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.study import inverse_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
c = sm.params.case
table = inverse_table(arm, c["omega"], read_parquet(sm.input.periodic))
log.info("max position error d_e = %.6g m", table["d_e"].max())
units = {"x_E": "m", "y_E": "m", "d_e": "m", "w_E": "m"}
units.update({f"tau{j + 1}": u for j, u in enumerate(arm.force_units)})
write_parquet(table, sm.output[0], metadata={"arm": arm.name, "case": c["case"], "omega": c["omega"], "units": units})
