"""Frequencies, |rho|max and amplitudes for N = 1..4 assumed modes with the N = 1 gains, every
single-link case of a study (rule mode_convergence_<study>; one file per case)."""

from flexstudy.models.arms import read_yaml
from flexstudy.response.fidelity import mode_convergence_rows
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.design.study import gains_from_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
data = read_yaml(sm.input.arm)
for c, gains_file, out in zip(sm.params.cases, sm.input.gains, sm.output):
    gains = gains_from_table(read_parquet(gains_file), ["kp1", "kd1"])
    table = mode_convergence_rows(data, c["case"], c["omega"], gains, modes=sm.params.modes,
                                  source=str(sm.input.arm), study=sm.params.study)
    log.info("mode convergence, %s:\n%s", c["case"], table.to_string())
    nulls = tuple(col for col in table.columns if col.startswith(("omega_e", "rel_change_")))
    write_parquet(table, out, metadata={"arm": data["name"], "case": c["case"], "gains": gains}, allow_null=nulls)
