"""The configured tables of one study from the stage tables, with the paper's printed values beside
ours (rule tables_<study>)."""

from pathlib import Path

from flexstudy.io import read_parquet, setup_logging, write_parquet, write_text
from flexstudy.papers.reference import PAPERS
from flexstudy.report.tables import build_table, column_units, to_html, to_markdown
from flexstudy.validity import NULLABLE as VALIDITY_NULLABLE

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
cache = {}
outputs = {Path(f).name: f for f in sm.output}  # "<table>.<ext>" -> the output path


def read(path):
    if path not in cache:
        cache[path] = read_parquet(path)
    return cache[path]


for name, p in sm.params.tables.items():
    spec, files = p["spec"], p["files"]
    inputs = {"rho_d": p["rho_d"]}
    for key in ("modal", "trials", "levels"):
        if key in files:
            inputs[key] = read(files[key])
    if "gains" in files:
        inputs["gains"] = [read(f) for f in files["gains"]]
    if "floquet" in files:
        inputs["floquet"] = {c: read(f) for c, f in zip(p["cases"], files["floquet"])}
    table = build_table(spec["kind"], inputs, PAPERS.get(p["reference"]), spec)
    log.info("%s:\n%s", name, table.to_string())
    caption = spec.get("caption", name)
    write_parquet(table, outputs[f"{name}.parquet"],
                  metadata={"study": p["study"], "kind": spec["kind"], "reference": p["reference"]},
                  allow_null=(*VALIDITY_NULLABLE, "periodicity_residual"))
    write_text(to_markdown(table, caption), outputs[f"{name}.md"])
    write_text(to_html(table, caption, column_units(table.columns, sm.params.labels)), outputs[f"{name}.html"])
