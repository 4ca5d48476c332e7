"""Tip deflection of the orbit against the linear periodic response, every case of a study (rule orbit_figure)."""

import pandas as pd

from flexstudy.io import read_parquet, setup_logging
from flexstudy.report.plots.orbits import fig_orbit_deflection
from flexstudy.report.plots.style import save

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
paths = pd.concat([read_parquet(p) for p in sm.input.paths], ignore_index=True)
table = read_parquet(sm.input.table)
fig = fig_orbit_deflection(paths, table[table["study"] == sm.params.study],
                           title=f"{sm.params.study}: tip deflection, nonlinear orbit vs linear periodic response")
save(fig, sm.output[0])
