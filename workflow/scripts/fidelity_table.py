"""How far each model level is from the reference, per case (rule fidelity_table).

The reference is the high-fidelity ANCF model when its files are inputs (target `hifi`), else "best".
"""

import pandas as pd

from flexstudy.fidelity import fidelity_table
from flexstudy.io import read_metadata, read_parquet, setup_logging, write_parquet, write_text
from flexstudy.tables import to_markdown

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
tables, hifi_meta = [], {}
hifi_files = set(sm.input.hifi)
for f in sm.input.fidelity:
    meta = read_metadata(f)
    frames, omegas = {meta["case"]: read_parquet(f)}, {meta["case"]: meta["omega"]}
    h = f.replace("/fidelity/", "/hifi/")
    hifi = {meta["case"]: read_parquet(h)} if hifi_files else None
    if hifi_files and h not in hifi_files:
        raise ValueError(f"no high-fidelity file {h} among the inputs")
    study = f.split("/")[-3]
    if hifi:
        m = read_metadata(h)
        hifi_meta[f"{study}/{meta['case']}"] = {k: m.get(k) for k in ("exudyn", "elements", "steps_per_period", "periods")}
    t = fidelity_table(frames, omegas, hifi)
    t.insert(0, "study", study)
    tables.append(t)
table = pd.concat(tables, ignore_index=True)
ref = table["reference"].iloc[0]
log.info("reference: %s\n%s", ref, table.to_string())
note = ("reference: the Exudyn ANCF model (target hifi)" if ref == "hifi" else
        "reference: the 'best' model level (N = 4 + geometric stiffness + foreshortening); run `snakemake hifi` "
        "for the high-fidelity reference")
write_parquet(table, sm.output.parquet, metadata={"reference": ref, "note": note, "hifi": hifi_meta})
write_text(to_markdown(table, "Model fidelity of the single-link arm") + f"\n{note}\n", sm.output.markdown)
