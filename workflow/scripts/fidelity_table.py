"""How far each model level is from the reference, per case (rules fidelity_table and fidelity_hifi_table).

The reference is the high-fidelity ANCF model when its files are inputs (target `hifi`), else "best".
"""

from flexstudy.io import read_metadata, read_parquet, setup_logging, write_parquet, write_text
from flexstudy.report.tables import column_units, fidelity_summary, to_html, to_markdown

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
cases = [tuple(c) for c in sm.params.cases]
hifi = [read_parquet(f) for f in sm.input.hifi] if sm.params.reference == "hifi" else None
table, meta = fidelity_summary(cases, [read_parquet(f) for f in sm.input.fidelity],
                               [read_metadata(f)["omega"] for f in sm.input.fidelity], hifi,
                               [read_metadata(f) for f in sm.input.hifi] if hifi is not None else None)
log.info("%s\n%s", meta["note"], table.to_string())
write_parquet(table, sm.output.parquet, metadata=meta)
title = "Model fidelity of the single-link arm"
write_text(to_markdown(table, title) + f"\n{meta['note']}\n", sm.output.markdown)
write_text(to_html(table, title, column_units(table.columns, sm.params.labels), meta["note"]), sm.output.html)
