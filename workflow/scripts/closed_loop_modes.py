"""Closed-loop mode convergence of every case of a study (rule closed_loop_modes_<study>)."""

import pandas as pd

from flexstudy.design.study import gains_from_table
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.models.arms import read_yaml
from flexstudy.response.mode_convergence import closed_loop_mode_convergence

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
data = read_yaml(sm.input.arm)
frames = []
for c, gains_file in zip(sm.params.cases, sm.input.gains):
    gains = gains_from_table(read_parquet(gains_file), [g for g in read_parquet(gains_file).columns
                                                        if g[:2] in ("kp", "kd") and g[2:].isdigit()])
    frames.append(closed_loop_mode_convergence(data, c["case"], c["omega"], gains, modes=sm.params.modes,
                                               source=str(sm.input.arm), study=sm.params.study,
                                               elements=sm.params.elements))
    log.info("closed-loop mode convergence, %s:\n%s", c["case"], frames[-1].to_string())
table = pd.concat(frames, ignore_index=True)
write_parquet(table, sm.output[0], metadata={"arm": data["name"]},
              allow_null=tuple(c for c in table.columns if c.startswith(("omega_", "rel_", "rho_elastic_participation"))))
