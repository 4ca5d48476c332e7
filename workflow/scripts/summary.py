"""The reproduction at a glance from the configured paper tables (rule summary): results/summary.md,
and its RST (the report's landing page) and HTML (a report entry) renderings."""

from flexstudy.io import read_parquet, setup_logging, write_text
from flexstudy.report.summary import summary_rows, to_html, to_markdown, to_rst

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
tables = [(spec["name"], spec, read_parquet(path)) for spec, path in zip(sm.params.tables, sm.input.tables)]
rows = summary_rows(tables)
log.info("summary: %d row(s) from %d table(s)", len(rows), len(tables))
write_text(to_markdown(rows), sm.output.markdown)
write_text(to_rst(rows), sm.output.rst)
write_text(to_html(rows), sm.output.html)
