"""Frequencies, |rho|max and amplitudes for N = 1..4 assumed modes with the N = 1 gains (rule mode_convergence)."""

from flexstudy.arms import read_yaml
from flexstudy.fidelity import mode_convergence_rows
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.study import gains_from_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
c = sm.params.case
data = read_yaml(sm.input.arm)
gains = gains_from_table(read_parquet(sm.input.gains), ["kp1", "kd1"])
table = mode_convergence_rows(data, c["case"], c["omega"], gains, modes=sm.params.modes, source=str(sm.input.arm),
                              study=sm.wildcards.study)
log.info("mode convergence:\n%s", table.to_string())
nulls = tuple(col for col in table.columns if col.startswith(("omega_e", "rel_change_")))
write_parquet(table, sm.output[0], metadata={"arm": data["name"], "case": c["case"], "gains": gains}, allow_null=nulls)
