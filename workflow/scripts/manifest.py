"""The manifest of a run (rule manifest): every result file with its SHA-256 and the rule that wrote it."""

from flexstudy.io import setup_logging, write_parquet
from flexstudy.provenance import manifest_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
table = manifest_table(list(sm.input), dict(sm.params.rules))
log.info("%d result files, %d bytes", len(table), int(table["bytes"].sum()))
write_parquet(table, sm.output[0], metadata={"units": {"bytes": "byte"}})
