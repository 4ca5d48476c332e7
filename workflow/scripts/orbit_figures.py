"""The orbit stage's figures of one study (rule orbit_figures_<study>): the tip deflection of the orbit against
the linear periodic response for every case, and |mu|max along every continued branch."""

import pandas as pd

from flexstudy.io import read_metadata, read_parquet, setup_logging
from flexstudy.report.plots.orbits import fig_continuation, fig_orbit_deflection
from flexstudy.report.plots.style import save

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
if sm.input.paths:
    paths = pd.concat([read_parquet(p) for p in sm.input.paths], ignore_index=True)
    table = read_parquet(sm.input.table)
    fig = fig_orbit_deflection(paths, table[table["study"] == sm.params.study],
                               title=f"{sm.params.study}: tip deflection, nonlinear orbit vs linear periodic response")
    save(fig, sm.output.deflection)
for c in sm.params.continuations:
    fig = fig_continuation(read_parquet(c["branch"]), read_parquet(c["bifurcations"]), title=c["title"],
                           parameter_label=c["label"], stop=read_metadata(c["branch"]).get("stop"))
    save(fig, getattr(sm.output, f"continuation_{c['name']}"))
    log.info("continuation figure %s", c["name"])
