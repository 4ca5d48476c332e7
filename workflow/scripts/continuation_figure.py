"""|mu|max along a continued branch with the linearized |rho|max beside it (rule continuation_figure_*)."""

from flexstudy.io import read_metadata, read_parquet, setup_logging
from flexstudy.report.plots.orbits import fig_continuation
from flexstudy.report.plots.style import save

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
fig = fig_continuation(read_parquet(sm.input.branch), read_parquet(sm.input.bifurcations), title=sm.params.title,
                       parameter_label=sm.params.label, stop=read_metadata(sm.input.branch).get("stop"))
save(fig, sm.output[0])
