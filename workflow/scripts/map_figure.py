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
    # colour range from the decade below the smallest |rho|max (1e-3 .. 0.1) to 10
    low = float(df["rho_max"].min())
    vmin = float(np.clip(10.0 ** math.floor(math.log10(max(low, 1e-300))), 1e-3, 0.1))
    fig = fig_stability_map(df, x=x, y=y, rho_d=c["rho_d"], path=path, marks=marks, title=title, case=case,
                            gain_units=units, vmin=vmin, vmax=10.0)
    unstable = df[df["rho_max"] >= 1.0 - 1e-9]
    if len(unstable) and np.all(unstable[x] == df[x].min()):
        # no interior boundary: |rho|max reaches 1 only on the edge x = min (e.g. kp1 = 0, a rigid-body mode)
        ax = fig.axes[0]
        ax.text(0.98, 0.97, f"$|\\rho|_{{\\max}} < 1$ on the whole grid except {gain_label(x)} = {df[x].min():g},\n"
                f"where $|\\rho|_{{\\max}}$ = {unstable['rho_max'].max():.6g} (no restoring force)",
                transform=ax.transAxes, ha="right", va="top", fontsize=8,
                bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.85})
    stable = (df["rho_max"] < 1.0).mean()
    log.info("case %s: %.1f %% of the grid stable; designed |rho|max target %g", c["case"], 100 * stable, c["rho_d"])
    return fig


def unstable_intervals(w, rho, tol=1e-6):
    """Intervals of ``w`` where ``rho > 1 + tol`` (from sample to sample)."""
    bad = rho > 1.0 + tol
    out, start = [], None
    for i, b in enumerate(bad):
        if b and start is None:
            start = i
        if start is not None and (not b or i == len(bad) - 1):
            end = i if b else i - 1
            out.append((float(w[start]), float(w[end]), float(rho[start:end + 1].max())))
            start = None
    return out


def sweep_figure():
    df = read_parquet(sm.input.sweep)
    cases = p["cases"]
    none = df[df["controller"] == "none"].sort_values("omega")
    w, rho = none["omega_over_pi"].to_numpy(), none["rho_max"].to_numpy()
    growth = np.log(rho) * none["omega"].to_numpy() / (2.0 * math.pi)  # Floquet exponent ln|rho| / T, 1/s
    tongues = unstable_intervals(w, rho)
    with style_context():
        import matplotlib

        width, height = matplotlib.rcParams["figure.figsize"]
        fig = Figure(figsize=(width, height * 1.9))
        ax_u, ax_g, ax_d = fig.subplots(3, 1, sharex=True, height_ratios=[1.0, 0.7, 1.3])
        for a in (ax_u, ax_g):
            for lo, hi, _ in tongues:
                a.axvspan(lo, hi, color="C3", alpha=0.12, linewidth=0)
        ax_u.plot(w, rho, color="k", linewidth=1.6)
        if rho.max() / rho.min() > 10.0:  # log scale only where |rho|max spans more than a decade
            ax_u.set_yscale("log")
        ax_u.axhline(1.0, color="0.3", linestyle="--", linewidth=1.0)
        ax_u.set_ylabel(r"$|\rho|_{\max}$ (–)")
        ax_u.set_title("(a) uncontrolled arm (all gains zero); shaded: unstable, $|\\rho|_{\\max} > 1$")
        ax_g.plot(w, growth, color="k", linewidth=1.4)
        ax_g.axhline(0.0, color="0.3", linestyle="--", linewidth=1.0)
        ax_g.set_ylabel(r"$\ln|\rho|_{\max}/T$ (1/s)")
        ax_g.set_title("(b) uncontrolled arm: Floquet exponent (growth rate per second)")
        for i, case in enumerate(cases):
            d = df[(df["controller"] == "designed") & (df["case"] == case)].sort_values("omega")
            colour = f"C{i % 10}"
            ax_d.semilogy(d["omega_over_pi"], d["rho_max"], color=colour, linewidth=1.2,
                          linestyle=("-", "--", "-.", ":", (0, (6, 2, 1, 2, 1, 2)), (0, (1, 3)))[i % 6],
                          label=f"designed for {case_label(p['omegas'][case])}")
            ax_d.plot([p["omegas"][case] / math.pi], [p["rho_d"][case]], color=colour, marker="o",
                      markeredgecolor="k", linestyle="none")
        ax_d.axhline(1.0, color="0.3", linestyle="--", linewidth=1.0)
        ax_d.set_ylabel(r"$|\rho|_{\max}$ (–)")
        ax_d.set_title(r"(c) closed loops with the designed gains of each case; ○ design point ($\Omega$, $\rho_d$)")
        ax_d.set_xlim(w.min(), w.max())
        ax_d.xaxis.set_major_locator(MultipleLocator(1.0))
        ax_d.set_xlabel(r"$\Omega/\pi$ (rad/s)")
        for a in (ax_u, ax_d):
            a.yaxis.set_major_formatter(FuncFormatter(lambda v, _p: f"{v:g}"))
            a.yaxis.set_minor_formatter(FuncFormatter(lambda v, _p: ""))
        handles, labels = ax_d.get_legend_handles_labels()
        handles.append(Line2D([], [], color="0.3", linestyle="--"))
        labels.append(r"$|\rho|_{\max} = 1$ (stability boundary)")
        fig.legend(handles, labels, loc="outside lower center", ncols=2)
        fig.suptitle(rf"{p['study']}: $|\rho|_{{\max}}$ versus the excitation frequency $\Omega$")
    log.info("uncontrolled: unstable Omega/pi intervals (from, to, largest |rho|max): %s",
             [(round(lo, 3), round(hi, 3), round(r, 6)) for lo, hi, r in tongues])
    log.info("uncontrolled Floquet exponent ln|rho|max/T in [%.4g, %.4g] 1/s", growth.min(), growth.max())
    for case in cases:
        d = df[(df["controller"] == "designed") & (df["case"] == case)]
        log.info("designed for %s: |rho|max in [%.4g, %.4g] over the sweep; unstable intervals %s", case,
                 d["rho_max"].min(), d["rho_max"].max(),
                 unstable_intervals(d["omega_over_pi"].to_numpy(), d["rho_max"].to_numpy()))
    return fig


fig = stability_figure() if p["kind_of_figure"] == "stability" else sweep_figure()
save(fig, sm.output[0])
log.info("wrote %s", sm.output[0])
