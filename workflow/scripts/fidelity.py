"""Periodic responses of the model levels paper / gs / best of every single-link case of a study
(rule fidelity_<study>; one file per case)."""

from flexstudy.models.arms import read_yaml
from flexstudy.response.fidelity import UNITS, fidelity_frame
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.design.study import gains_from_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
data = read_yaml(sm.input.arm)
for c, gains_file, out in zip(sm.params.cases, sm.input.gains, sm.output):
    gains = gains_from_table(read_parquet(gains_file), ["kp1", "kd1"])
    table, meta = fidelity_frame(data, c["omega"], gains, source=str(sm.input.arm))
    for level, m in meta.items():
        log.info("%s %s: %s", c["case"], level, m)
    write_parquet(table, out, metadata={"arm": data["name"], "case": c["case"], "omega": c["omega"],
                                        "gains": gains, "levels": meta, "units": UNITS})
