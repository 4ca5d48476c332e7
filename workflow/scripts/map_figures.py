"""The stability maps of every case of one study and its Omega sweep (rule map_figures_<study>)."""

from flexstudy.io import read_parquet, setup_logging
from flexstudy.report.plots import fig_case_stability, fig_omega_sweep, save, unstable_intervals

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
p = sm.params.figure
outputs = iter(sm.output)
if p["stability_map"]:
    spec = p["stability_map"]
    for (case, c), m, g, lv in zip(p["cases"].items(), sm.input.map, sm.input.gains, sm.input.levels):
        df = read_parquet(m)
        fig = fig_case_stability(df, read_parquet(g), read_parquet(lv), c, spec["x"], spec["y"],
                                 paper_gains=p["paper_gains"][case], study=p["study"], gain_units=p["labels"]["gain_units"])
        log.info("case %s: %.1f %% of the grid stable; rho_d = %g", case, 100 * (df["rho_max"] < 1.0).mean(), c["rho_d"])
        save(fig, next(outputs))
if p["omega_sweep"]:
    df = read_parquet(sm.input.sweep)
    cases = list(p["cases"])
    fig = fig_omega_sweep(df, cases, {c: v["omega"] for c, v in p["cases"].items()},
                          {c: v["rho_d"] for c, v in p["cases"].items()}, study=p["study"])
    for ctrl, case in [("none", None)] + [("designed", c) for c in cases]:
        d = df[(df["controller"] == ctrl) & ((df["case"] == case) if case else True)].sort_values("omega")
        log.info("%s: unstable Omega/pi intervals (from, to, largest |rho|max) %s", case or "uncontrolled",
                 unstable_intervals(d["omega_over_pi"].to_numpy(), d["rho_max"].to_numpy()))
    save(fig, next(outputs))
