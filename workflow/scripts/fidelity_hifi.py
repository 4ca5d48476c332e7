"""High-fidelity periodic response of one single-link case: Exudyn ANCF cable model (rule hifi_case, optional)."""

from flexstudy import load_arm
from flexstudy.models.hifi import hifi_response
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.design.study import gains_from_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
c = sm.params.case
gains = gains_from_table(read_parquet(sm.input.gains), arm.gain_names)
table, meta = hifi_response(arm, c["omega"], gains, elements=sm.params.elements,
                            steps_per_period=sm.params.steps_per_period, logger=log)
log.info("hifi: %s", meta)
meta.pop("runtime_s")  # keep the file reproducible; the runtime is in the log
write_parquet(table, sm.output[0], metadata={"arm": arm.name, "case": c["case"], **meta})
