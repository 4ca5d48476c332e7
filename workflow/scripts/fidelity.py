"""Periodic responses of the model levels paper / gs / best of one single-link case (rule fidelity)."""

from flexstudy.arms import read_yaml
from flexstudy.fidelity import UNITS, fidelity_frame
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.study import gains_from_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
c = sm.params.case
data = read_yaml(sm.input.arm)
gains = gains_from_table(read_parquet(sm.input.gains), ["kp1", "kd1"])
table, meta = fidelity_frame(data, c["omega"], gains, source=str(sm.input.arm))
for level, m in meta.items():
    log.info("%s: %s", level, m)
write_parquet(table, sm.output[0], metadata={"arm": data["name"], "case": c["case"], "omega": c["omega"],
                                              "gains": gains, "levels": meta, "units": UNITS})
