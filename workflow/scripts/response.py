"""The closed loop of one designed case (rule response): Floquet multipliers of the uncontrolled,
designed (and the paper's) loops; the periodic response of the forced loop; tip motion, position
error and actuator forces reconstructed from it."""

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.study import floquet_table, gains_from_table, inverse_table, periodic_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
c = sm.params.case
gains = gains_from_table(read_parquet(sm.input.gains), arm.gain_names)

controllers = {"none": None, "designed": gains}
if sm.params.paper_gains:
    controllers["paper"] = dict(sm.params.paper_gains)
table = floquet_table(arm, c["omega"], controllers)
log.info("multipliers at Omega = %.10g rad/s:\n%s", c["omega"], table.to_string())
write_parquet(table, sm.output.floquet, metadata={"arm": arm.name, "case": c["case"], "omega": c["omega"],
                                                   "controllers": controllers})

periodic, meta = periodic_table(arm, c["omega"], gains)
log.info("periodic response: %s", meta)
write_parquet(periodic, sm.output.periodic, metadata={"arm": arm.name, "case": c["case"], **meta})

inverse = inverse_table(arm, c["omega"], periodic)
log.info("max position error d_e = %.6g m", inverse["d_e"].max())
units = {"x_E": "m", "y_E": "m", "d_e": "m", "w_E": "m"}
units.update({f"tau{j + 1}": u for j, u in enumerate(arm.force_units)})
write_parquet(inverse, sm.output.inverse, metadata={"arm": arm.name, "case": c["case"], "omega": c["omega"],
                                                     "units": units})
