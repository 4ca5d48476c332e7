"""Figures and aggregate tables of the design analyses (rule design_report; reads tables only)."""

from pathlib import Path

import pandas as pd

from flexstudy.validity import NULLABLE as VALIDITY_NULLABLE
from flexstudy.report.plots.design import fig_fastest_decay, fig_robustness, fig_schedule
from flexstudy.io import read_parquet, setup_logging, write_parquet, write_text
from flexstudy.report.plots import save
from flexstudy.report.tables import to_html, to_markdown

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
studies = sm.params.studies
by_study = lambda files: {Path(f).parts[1]: read_parquet(f) for f in files}  # noqa: E731  results/<study>/...
gains = {}
for f in sm.input.gains:
    gains.setdefault(Path(f).parts[1], []).append(read_parquet(f))
schedules, summaries, limits, fastest = (by_study(sm.input[k]) for k in ("schedule", "summary", "limits", "fastest"))
sweeps = by_study(sm.input.sweep)
samples = {}
for f in sm.input.robustness:
    samples.setdefault(Path(f).parts[1], {})[Path(f).stem] = read_parquet(f)
for path in sm.output.figures:
    sid, kind = Path(path).parts[1], Path(path).stem  # results/<study>/figures/<kind>.png
    st = studies[sid]
    rho_d = {c: v["rho_d"] for c, v in st["cases"].items()}
    if kind == "schedule":
        paper = {v["omega"] / 3.141592653589793: v["paper"] for v in st["cases"].values() if v["paper"]}
        label = {"single_link_2023": "paper, Table VI", "tr_2022": "paper, Table 7"}.get(st["reference"], "paper")
        target = st["schedule"]["target"]
        unit = " 1/s" if target == "decay_rate" else ""  # rho_d is dimensionless
        fig = fig_schedule(schedules[sid], st["gain_names"], st["gain_units"], pd.concat(gains[sid]), paper, label,
                           title=f"{sid}: gains scheduled over Ω ({target} = {st['schedule']['target_value']:.6g}{unit})")
    elif kind == "robustness":
        fig = fig_robustness(samples[sid], summaries[sid], rho_d, sweeps[sid] if len(sweeps[sid]) else None,
                             limits[sid] if len(limits[sid]) else None, title=f"{sid}: |ρ|max on arms with uncertain parameters",
                             parameter_units=st["parameter_units"])
    else:
        fig = fig_fastest_decay(fastest[sid], schedules.get(sid), title=f"{sid}: the fastest decay found in the gain box")
    save(fig, path)
    log.info("wrote %s", path)
nulls = ("target_met_low", "target_met_high", "stable_low", "stable_high", "robust_converged",
         *VALIDITY_NULLABLE, "periodicity_residual")
for name, parts in (("robustness", summaries), ("robustness_limits", limits), ("fastest_decay", fastest)):
    outs = [f for f in sm.output.tables if Path(f).stem == name]
    if not outs:
        continue
    frames = [d.assign(study=sid) for sid, d in parts.items() if len(d)]
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame({"study": pd.Series(dtype=str)})
    df = df[["study", "case"] + [c for c in df.columns if c not in ("study", "case")]]
    allow = tuple(c for c in df.columns if c.startswith(("worst_", "kp", "kd", "box_")) or c in nulls)
    for f in outs:
        if f.endswith(".parquet"):
            write_parquet(df, f, allow_null=allow)
        else:
            write_text((to_markdown if f.endswith(".md") else to_html)(df, name), f)
    log.info("%s:\n%s", name, df.to_string())
