"""A sweep's summary table, readings and heatmaps from its dataset (rule sweep_summary_<sweep>)."""


from flexstudy.io import setup_logging, write_parquet, write_text
from flexstudy.report.tables import column_units, to_html
from flexstudy.report.plots import save
from flexstudy.report.plots.sweeps import fig_sweep_heatmap
from flexstudy.sweeps.dataset import largest_feasible, read_files, remove_stale, summary_table
from flexstudy.sweeps.spec import resolve_sweep

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
sw = resolve_sweep(sm.params.sweep, dict(sm.params.spec), source="config", check=False)
for f in remove_stale(sm.params.dataset, sm.input.blocks):
    log.info("removed %s: a block of an earlier configuration of this sweep", f)
df = read_files(sm.params.dataset, sm.input.blocks)
cols = sw.columns
summ = summary_table(df, cols)
write_parquet(summ, sm.output.table, metadata={"sweep": sw.name}, allow_null=tuple(summ.columns))
write_text(summ.to_markdown(index=False, floatfmt=".6g") + "\n", sm.output.markdown)
write_text(to_html(summ, f"Sweep {sw.name}: summary per analysis", column_units(summ.columns)), sm.output.html)
outs = iter(sm.output.readings)
for name, spec in sw.readings.items():
    sub = df[df["analysis"] == spec["analysis"]]
    col = next(a.column for a in sw.axes if spec["largest"] in (a.name, a.column))
    others = [c for c in cols if c != col and sub[c].nunique() > 1]
    tab = largest_feasible(sub, col, others, spec.get("limits"), bool(spec.get("include_invalid", False)))
    write_parquet(tab, next(outs), metadata={"sweep": sw.name, "reading": spec}, allow_null=tuple(tab.columns))
    head = f"{spec.get('caption', name)}\n\n"
    write_text(head + tab.to_markdown(index=False, floatfmt=".6g") + "\n", next(outs))
    log.info("reading %s:\n%s", name, tab.to_string())
for (name, spec), path in zip(sm.params.figures.items(), sm.output.figures):
    sub = df[df["analysis"] == spec["analysis"]]
    for k, v in (spec.get("fixed") or {}).items():
        sub = sub[sub[k] == v]
    fig = fig_sweep_heatmap(sub, spec["x"], spec["y"], spec["color"], spec.get("facet"),
                            title=spec.get("caption", f"{sw.name}: {spec['analysis']}"),
                            log_color=bool(spec.get("log_color", False)),
                            include_invalid=bool(spec.get("include_invalid", False)))
    save(fig, path)
log.info("summary:\n%s", summ.to_string())
