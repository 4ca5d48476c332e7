"""The table "linearized vs orbit": |rho|max of the linearization beside the orbit's |mu|max (rule orbit_table)."""

from flexstudy.io import read_parquet, setup_logging, write_parquet, write_text
from flexstudy.report.tables import column_units, to_html, to_markdown
from flexstudy.response.orbits import orbit_summary

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
table = orbit_summary(read_parquet(p) for p in sm.input.orbits)
log.info("linearized vs orbit:\n%s", table.to_string())
write_parquet(table, sm.output.parquet, metadata={"kind": "orbits"},
              allow_null=("multiplier_error", "peak_deflection_ratio"))  # null: an orbit that did not converge
title = ("Linearized |rho|max vs the nonlinear orbit's |mu|max (rho_diff = mu_max - rho_max_linear; "
         "peak tip deflection of the orbit)")
write_text(to_markdown(table, title), sm.output.markdown)
write_text(to_html(table, title, column_units(table.columns, sm.params.labels)), sm.output.html)
