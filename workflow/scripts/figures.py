"""Every configured figure of one study, from its stage tables (rule figures_<study>)."""

from functools import lru_cache

from flexstudy.io import read_parquet, setup_logging
from flexstudy.report.plots import make_figure, save

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
p = sm.params
table = lru_cache(maxsize=None)(read_parquet)  # a stage table read by several figures is read once
for (name, spec), out in zip(p.figures.items(), sm.output):
    tables = {stage: dict(zip(spec["cases"], map(table, files))) for stage, files in p.files[name].items()}
    save(make_figure(spec["kind"], tables, p.labels, title=spec.get("caption", name)), out)
    log.info("%s (%s, cases %s): wrote %s", name, spec["kind"], spec["cases"], out)
