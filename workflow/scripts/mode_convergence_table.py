"""Mode-convergence table and figure over every single-link case (rule mode_convergence_table)."""

import pandas as pd

from flexstudy.io import read_parquet, setup_logging, write_parquet, write_text
from flexstudy.report.plots import save
from flexstudy.report.plots.fidelity import fig_mode_convergence
from flexstudy.report.tables import column_units, to_html, to_markdown

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
table = pd.concat([read_parquet(f) for f in sm.input], ignore_index=True)
log.info("mode convergence:\n%s", table.to_string())
nulls = tuple(col for col in table.columns if col.startswith(("omega_e", "rel_change_")))
note = ("paper's model (no options) with N assumed modes, mode 1 at the configured beta_1 l = 1.875 and exact roots "
        "for the added modes; gains: the designed N = 1 gains; omega_e*: elastic frequencies (rad/s) with the hub "
        "held (sqrt eig M_ee^-1 EI k*); amplitudes: max over the periodic response")
write_parquet(table, sm.output.parquet, metadata={"note": note}, allow_null=nulls)
title = "Mode-count convergence of the single-link arm"
write_text(to_markdown(table, title) + f"\n{note}\n", sm.output.markdown)
write_text(to_html(table, title, column_units(table.columns, sm.params.labels), note), sm.output.html)
save(fig_mode_convergence(table), sm.output.figure)
