"""Nonlinear versus linear response, one row per study and case (rule verification)."""

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet, write_text
from flexstudy.response.nonlinear import verification_rows, verification_table
from flexstudy.report.tables import column_units, stack_rows, to_html, to_markdown

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arms = {sid: load_arm(path) for sid, path in zip(sm.params.studies, sm.input.arms)}
rows = [verification_rows(arms[sid], sid, cid, read_parquet(p), read_parquet(i), read_parquet(n))
        for (sid, cid), p, i, n in zip(sm.params.cases, sm.input.periodic, sm.input.inverse, sm.input.nonlinear)]
table = verification_table(rows)
log.info("verification:\n%s", table.T.to_string())
_, null_ok = stack_rows(rows)  # nulls only where a row's arm lacks the column (y3, tau2: T-R) or names it undefined
write_parquet(table, sm.output.parquet, metadata={"kind": "verification"}, null_ok=null_ok)
keep = ["study", "case", "omega_over_pi", "rho_max", "periods", "settle_residual", "converged"]
keep += [c for c in table.columns if c.startswith(("max_abs_diff_y", "rel_diff_y"))] + ["max_d_e_m", "max_tip_diff_m"]
keep += [c for c in table.columns if c.startswith(("max_abs_tau_flex_", "max_torque_diff_", "rel_torque_diff_"))]
title = "Nonlinear minus linear periodic response (max over one period; full table in verification.parquet)"
write_text(to_markdown(table[keep], title), sm.output.markdown)
write_text(to_html(table[keep], title, column_units(keep, sm.params.labels)), sm.output.html)
