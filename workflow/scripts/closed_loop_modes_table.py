"""Closed-loop mode-convergence table and figure over the studies (rule closed_loop_modes)."""

import pandas as pd

from flexstudy.io import read_parquet, setup_logging, write_parquet, write_text
from flexstudy.report.plots import fig_closed_loop_modes, save
from flexstudy.report.tables import to_markdown
from flexstudy.response.mode_convergence import CLOSED_LOOP_NOTE

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
table = pd.concat([read_parquet(f) for f in sm.input], ignore_index=True)
log.info("closed-loop mode convergence:\n%s", table.to_string())
# gains a study's arm does not have are empty in the other studies' rows
nulls = tuple(c for c in table.columns if c.startswith(("omega_", "rel_", "rho_elastic_participation"))
              or (c[:2] in ("kp", "kd") and c[2:].isdigit()))
write_parquet(table, sm.output.parquet, metadata={"note": CLOSED_LOOP_NOTE}, allow_null=nulls)
write_text(to_markdown(table, "Mode-count convergence, closed loop (hub free, joint PD)") + f"\n{CLOSED_LOOP_NOTE}\n",
           sm.output.markdown)
save(fig_closed_loop_modes(table), sm.output.figure)
