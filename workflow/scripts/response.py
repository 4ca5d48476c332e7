"""The closed loops of the designed cases of a study (rule response_<study>): Floquet multipliers of
the uncontrolled, designed (and the paper's) loops; the periodic response of the forced loop; tip
motion, position error and actuator forces reconstructed from it; the transient response of the
homogeneous loop where a case configures one.  One Parquet file per stage and case."""

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.design.study import floquet_table, gains_from_table, inverse_table, periodic_table, transient_table
from flexstudy.validity import NULLABLE as VALIDITY_NULLABLE, validity_of_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
units = {"x_E": "m", "y_E": "m", "d_e": "m", "w_E": "m"}
units.update({f"tau{j + 1}": u for j, u in enumerate(arm.force_units)})
transient_out = iter(sm.output.transient)
for j, c in enumerate(sm.params.cases):
    gains = gains_from_table(read_parquet(sm.input.gains[j]), arm.gain_names)
    base = {"arm": arm.name, "case": c["case"], "omega": c["omega"]}

    controllers = {"none": None, "designed": gains}
    if sm.params.paper_gains[j]:
        controllers["paper"] = dict(sm.params.paper_gains[j])
    table = floquet_table(arm, c["omega"], controllers)
    log.info("%s: multipliers at Omega = %.10g rad/s:\n%s", c["case"], c["omega"], table.to_string())
    write_parquet(table, sm.output.floquet[j], metadata={**base, "controllers": controllers})

    periodic, meta = periodic_table(arm, c["omega"], gains)
    validity = validity_of_table(arm, c["omega"], periodic, sm.config.get("validity"))
    periodic = periodic.assign(**validity)
    log.info("%s: periodic response: %s; validity: %s", c["case"], meta, validity)
    write_parquet(periodic, sm.output.periodic[j], metadata={"arm": arm.name, "case": c["case"], **meta},
                  allow_null=VALIDITY_NULLABLE)

    inverse = inverse_table(arm, c["omega"], periodic)
    log.info("%s: max position error d_e = %.6g m", c["case"], inverse["d_e"].max())
    write_parquet(inverse, sm.output.inverse[j], metadata={**base, "units": units})

    tr = c["transient"]
    if tr is not None:
        table = transient_table(arm, c["omega"], gains, tr["x0"], tr.get("periods", 3.0), tr.get("points_per_period", 200))
        log.info("%s: transient from x0 = %s over %s periods", c["case"], tr["x0"], tr.get("periods", 3.0))
        write_parquet(table, next(transient_out), metadata={**base, "x0": tr["x0"]})
