"""Stability-map and Omega-sweep figures (rules stability_figure and omega_sweep_figure).

The stability map is drawn by :func:`flexstudy.plots.fig_stability_map`; flexstudy.plots has
no figure of |rho|max versus Omega, so that one is drawn here, in the shared style
(:func:`flexstudy.plots.style_context`) and written by :func:`flexstudy.plots.save`.
"""

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, MultipleLocator

from flexstudy.io import read_parquet, setup_logging
from flexstudy.plots import arm_labels, case_label, fig_stability_map, save, style_context, taguchi_path
from flexstudy.study import gains_from_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
p = sm.params.figure


def gain_label(name):
    return rf"$k_{{{name[1:]}}}$"


def stability_figure():
    c, spec = p["case"], p["spec"]
    x, y = spec["x"], spec["y"]
    df = read_parquet(sm.input.map)
    gains = read_parquet(sm.input.gains)
    names = [k for k in gains.columns if k[:2] in ("kp", "kd") and k[2:].isdigit()]
    designed = gains_from_table(gains, names)
    path = taguchi_path(read_parquet(sm.input.levels), x, y)
    marks = {"designed gains (this study)": (designed[x], designed[y])}
    paper = dict(p["paper_gains"] or {})
    fixed = [g for g in names if g not in (x, y)]
    if x in paper and y in paper:
        label = "paper's gains"
        if fixed:
            label += " (" + ", ".join(f"{gain_label(g)} = {float(paper[g]):.4g}" for g in fixed if g in paper) + ")"
        marks[label] = (float(paper[x]), float(paper[y]))
    case = case_label(c["omega"], rho_d=c["rho_d"])
    if fixed:
        case += "; fixed at the designed " + ", ".join(f"{gain_label(g)} = {designed[g]:.4g}" for g in fixed)
    units = arm_labels(p["kind"])["gain_units"]
    title = f"{p['study']}: where in the ({gain_label(x)}, {gain_label(y)}) plane is the arm stable?"
    fig = fig_stability_map(df, x=x, y=y, rho_d=c["rho_d"], path=path, marks=marks, title=title, case=case,
                            gain_units=units)
    stable = (df["rho_max"] < 1.0).mean()
    log.info("case %s: %.1f %% of the grid stable; designed |rho|max target %g", c["case"], 100 * stable, c["rho_d"])
    return fig


def sweep_figure():
    df = read_parquet(sm.input.sweep)
    cases = p["cases"]
    with style_context():
        import matplotlib

        width, height = matplotlib.rcParams["figure.figsize"]
        fig = Figure(figsize=(width, height * 1.2))
        ax = fig.subplots()
        none = df[df["controller"] == "none"].sort_values("omega")
        ax.semilogy(none["omega_over_pi"], none["rho_max"], color="k", linewidth=1.6, label="uncontrolled")
        for i, case in enumerate(cases):
            d = df[(df["controller"] == "designed") & (df["case"] == case)].sort_values("omega")
            colour = f"C{i % 10}"
            ax.semilogy(d["omega_over_pi"], d["rho_max"], color=colour, linewidth=1.1,
                        label=f"designed for {case_label(p['omegas'][case])}")
            ax.plot([p["omegas"][case] / math.pi], [p["rho_d"][case]], color=colour, marker="o",
                    markeredgecolor="k", linestyle="none")
        ax.axhline(1.0, color="0.3", linestyle="--", linewidth=1.0)
        ax.set_xlim(df["omega_over_pi"].min(), df["omega_over_pi"].max())
        ax.xaxis.set_major_locator(MultipleLocator(1.0))
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _p: f"{v:g}"))
        ax.set_xlabel(r"$\Omega/\pi$ (rad/s)")
        ax.set_ylabel(r"$|\rho|_{\max}$ (–), log scale")
        handles, labels = ax.get_legend_handles_labels()
        handles += [Line2D([], [], color="0.3", linestyle="--"),
                    Line2D([], [], color="0.6", marker="o", markeredgecolor="k", linestyle="none")]
        labels += [r"$|\rho|_{\max} = 1$ (stability boundary)", r"design point ($\Omega$, $\rho_d$)"]
        fig.legend(handles, labels, loc="outside lower center", ncols=2)
        fig.suptitle(f"{p['study']}: largest Floquet multiplier versus the excitation frequency\n"
                     "(parametric-resonance tongues of the uncontrolled arm)")
    peaks = none["rho_max"].to_numpy()
    inner = np.where((peaks[1:-1] > peaks[:-2]) & (peaks[1:-1] >= peaks[2:]) & (peaks[1:-1] > 1.0 + 1e-9))[0] + 1
    log.info("uncontrolled local maxima of |rho|max (Omega/pi, |rho|max): %s",
             [(round(float(none["omega_over_pi"].iloc[i]), 3), round(float(peaks[i]), 6)) for i in inner])
    return fig


fig = stability_figure() if p["kind_of_figure"] == "stability" else sweep_figure()
save(fig, sm.output[0])
log.info("wrote %s", sm.output[0])
