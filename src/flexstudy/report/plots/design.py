"""Figures of the design analyses: gain schedules, robustness under uncertainty, the fastest decay.

Each function takes the tidy tables the pipeline writes (never integrates an
ODE) and returns a :class:`matplotlib.figure.Figure` drawn in the shared style
(:func:`flexstudy.report.plots.style.style_context`); :func:`flexstudy.report.plots.save` writes it.
They are built-in figures of the design analyses (one per study and analysis),
not configurable figure kinds of :mod:`.registry`.

* :func:`fig_schedule`: :math:`k(\\Omega)` per gain with the paper's gains and this
  study's case designs marked, and :math:`|\\rho|_{\\max}` against the target; every
  :math:`\\Omega` where the target is not met is flagged (red cross, shaded);
* :func:`fig_robustness`: empirical CDF of :math:`|\\rho|_{\\max}` over the sampled arms per
  case, :math:`\\rho_d` and 1 marked, and the one-parameter sweep where configured;
* :func:`fig_fastest_decay`: :math:`\\rho_{\\min}` (the fastest decay found within the stated gain box)
  versus :math:`\\Omega` with the designed :math:`\\rho_d`, and the decay rates.
"""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter

from .style import style_context

__all__ = ["fig_schedule", "fig_robustness", "fig_fastest_decay", "DESIGN_FIGURES"]

_FLAG = {"color": "C3", "marker": "x", "linestyle": "none", "markersize": 7, "markeredgewidth": 1.6}


def _gain_label(name: str, units: dict) -> str:
    return rf"$k_{{{name[1:]}}}$ ({units.get(name, '–')})"


def _plain(ax, axis="y"):
    fmt = FuncFormatter(lambda v, _p: f"{v:g}")
    (ax.yaxis if axis == "y" else ax.xaxis).set_major_formatter(fmt)
    (ax.yaxis if axis == "y" else ax.xaxis).set_minor_formatter(FuncFormatter(lambda v, _p: ""))


def _figure(rows: int, cols: int = 1, height_per_row: float = 1.9) -> tuple[Figure, np.ndarray]:
    width, _ = matplotlib.rcParams["figure.figsize"]
    fig = Figure(figsize=(width, 1.2 + height_per_row * rows))
    axes = np.atleast_2d(fig.subplots(rows, cols, squeeze=False))
    return fig, axes


def fig_schedule(schedule: pd.DataFrame, gain_names, gain_units: dict | None = None, cases: pd.DataFrame | None = None,
                 paper: dict | None = None, paper_label: str = "paper", title: str | None = None) -> Figure:
    """Gain schedule :math:`k(\\Omega)` with the paper's and this study's case designs.

    Parameters
    ----------
    schedule : DataFrame
        ``schedule.parquet``: omega_over_pi, the gains, rho_max, rho_d, converged.
    gain_names : list of str
    gain_units : dict, optional
        ``{gain: unit}`` (``gain_units`` of :func:`flexstudy.report.plots.arm_labels`).
    cases : DataFrame, optional
        The case designs (rows of the gains tables: omega, rho_d, the gains).
    paper : dict, optional
        ``{omega_over_pi: {gain: value}}``, the paper's gains (reference only).
    paper_label : str
        Legend label of the paper's gains (e.g. "paper, Table VI").
    """
    units = dict(gain_units or {})
    sch = schedule.sort_values("omega_over_pi")
    w = sch["omega_over_pi"].to_numpy()
    bad = ~sch["converged"].to_numpy(dtype=bool)
    with style_context():
        n = len(gain_names)
        cols = 2 if n > 2 else 1
        grows = math.ceil(n / cols)
        width, _ = matplotlib.rcParams["figure.figsize"]
        fig = Figure(figsize=(width, 1.5 + 1.8 * (grows + 1)))
        gs = fig.add_gridspec(grows + 1, cols)
        axes = [fig.add_subplot(gs[i // cols, i % cols]) for i in range(n)]
        ax_r = fig.add_subplot(gs[grows, :])
        for ax, g in zip(axes, gain_names):
            ax.plot(w, sch[g], color="C0", linewidth=1.5, marker=".", markersize=3, label="schedule (this study)")
            if bad.any():
                ax.plot(w[bad], sch[g].to_numpy()[bad], label="target not met", **_FLAG)
            if cases is not None and len(cases):
                ax.plot(cases["omega"] / math.pi, cases[g], color="k", marker="o", linestyle="none", markersize=5,
                        markerfacecolor="none", label="case designs (this study, own $\\rho_d$)")
            if paper:
                pw = sorted(paper)
                ax.plot(pw, [paper[k][g] for k in pw], color="C1", marker="s", linestyle="none", markersize=5,
                        label=paper_label)
            vals = sch[g].to_numpy()
            if vals.min() > 0 and vals.max() / vals.min() > 30:
                ax.set_yscale("log")
                _plain(ax)
            ax.set_ylabel(_gain_label(g, units))
            ax.set_xlabel(r"$\Omega/\pi$ (rad/s)")
        ax_r.plot(w, sch["rho_max"], color="C0", linewidth=1.5, label=r"$|\rho|_{\max}$ of the schedule (left)")
        ax_r.plot(w, sch["rho_d"], color="k", linestyle="--", linewidth=1.0, label=r"target $\rho_d(\Omega)$ (left)")
        ax_r.set_ylim(0.0, 1.05)
        ax_s = ax_r.twinx()
        ax_s.plot(w, sch["decay_rate"], color="C2", linewidth=1.2, linestyle="-.",
                  label=r"decay rate $\sigma = \ln|\rho|_{\max}/T$ (right)")
        ax_s.set_ylabel(r"$\sigma$ (1/s)")
        lo = min(float(sch["decay_rate"].min()), 0.0)
        ax_s.set_ylim(1.05 * lo - 0.05, 0.0)
        if bad.any():
            ax_r.plot(w[bad], sch["rho_max"].to_numpy()[bad], **_FLAG)
            for a in axes + [ax_r]:
                for x in w[bad]:
                    a.axvspan(x - 0.5 * (w[1] - w[0]), x + 0.5 * (w[1] - w[0]), color="C3", alpha=0.12, linewidth=0)
        ax_r.set_ylabel(r"$|\rho|_{\max}$ (–)")
        ax_r.set_xlabel(r"$\Omega/\pi$ (rad/s)")
        ok = int((~bad).sum())
        ax_r.set_title(f"target met at {ok} of {len(w)} points"
                       + (f"; not met at Ω/π = {', '.join(f'{x:g}' for x in w[bad])}" if bad.any() else ""))
        handles, labels = axes[0].get_legend_handles_labels()
        h2, l2 = ax_r.get_legend_handles_labels()
        h3, l3 = ax_s.get_legend_handles_labels()
        fig.legend(handles + h2 + h3, labels + l2 + l3, loc="outside lower center", ncols=2, fontsize=7)
        fig.suptitle(title or "Gains scheduled over Ω")
    return fig


def _ecdf(ax, x, **kw):
    x = np.sort(np.asarray(x, dtype=float))
    y = np.arange(1, x.size + 1) / x.size
    ax.step(x, y, where="post", **kw)


def fig_robustness(samples: dict, summary: pd.DataFrame, rho_d: dict, sweep: pd.DataFrame | None = None,
                   limits: pd.DataFrame | None = None, title: str | None = None,
                   parameter_units: dict | None = None) -> Figure:
    """Empirical CDF of :math:`|\\rho|_{\\max}` over the sampled arms, per case, and the parameter sweeps.

    Parameters
    ----------
    samples : dict
        ``{case: robustness samples table}`` (controller, rho_max).
    summary : DataFrame
        Robustness summary (case, controller, p_stable, p_meets_target).
    rho_d : dict
        ``{case: rho_d}``.
    sweep, limits : DataFrame, optional
        One-parameter sweeps (case, controller, parameter, value, rho_max) and their limits.
    parameter_units : dict, optional
        ``{parameter: unit}`` for the sweep axes (:func:`flexstudy.validation.parameter_units`).
    """
    cases = list(samples)
    sweep_cases = [] if sweep is None or not len(sweep) else list(dict.fromkeys(sweep["case"]))
    n = len(cases) + len(sweep_cases)
    cols = min(2, n)
    rows = math.ceil(n / cols)
    styles = {"designed": {"color": "C0"}, "robust": {"color": "C2"}, "paper": {"color": "C1", "linestyle": "--"}}
    with style_context():
        fig, axes = _figure(rows, cols, 2.6)
        flat = list(axes.ravel())
        for ax, c in zip(flat, cases):
            d = samples[c]
            for ctl, dd in d.groupby("controller", sort=False):
                s = summary[(summary["case"] == c) & (summary["controller"] == ctl)].iloc[0]
                _ecdf(ax, dd["rho_max"], linewidth=1.4, label=f"{ctl}: P(meets ρ_d) = {s['p_meets_target']:.2f}, "
                      f"P(stable) = {s['p_stable']:.2f}", **styles.get(ctl, {}))
            ax.axvline(rho_d[c], color="k", linestyle="--", linewidth=1.0)
            lo, hi = float(min(d["rho_max"].min(), rho_d[c])), float(max(d["rho_max"].max(), rho_d[c]))
            if hi >= 1.0 - 0.5 * (1.0 - rho_d[c]):  # the stability limit is drawn once samples get halfway to it
                ax.axvline(1.0, color="C3", linestyle=":", linewidth=1.2)
                hi = max(hi, 1.0)
            pad = 0.05 * (hi - lo) or 0.01 * hi
            ax.set_xlim(lo - pad, hi + pad)
            ax.set_title(f"{c}: ρ_d = {rho_d[c]:g} (dashed)" + (", 1 (dotted)" if hi >= 1.0 else ""), fontsize=8)
            ax.set_xlabel(r"$|\rho|_{\max}$ (–)")
            ax.set_ylabel("fraction of arms")
            ax.legend(fontsize=6, loc="upper left")
        for ax, c in zip(flat[len(cases):], sweep_cases):
            d = sweep[sweep["case"] == c]
            par = str(d["parameter"].iloc[0])
            for ctl, dd in d.groupby("controller", sort=False):
                ax.plot(dd["value"], dd["rho_max"], linewidth=1.4, label=ctl, **styles.get(ctl, {}))
            ax.axhline(rho_d[c], color="k", linestyle="--", linewidth=1.0)
            ax.axhline(1.0, color="C3", linestyle=":", linewidth=1.2)
            if limits is not None and len(limits):
                for _, r in limits[limits["case"] == c].iterrows():
                    ax.axvline(r["nominal"], color="0.5", linewidth=0.8)
            ax.set_title(f"{c}: sweep of {par} (grey: nominal)", fontsize=8)
            ax.set_xlabel(f"{par} ({(parameter_units or {}).get(par, 'SI units')})")
            ax.set_ylabel(r"$|\rho|_{\max}$ (–)")
            ax.legend(fontsize=6)
        for ax in flat[n:]:
            ax.set_visible(False)
        fig.suptitle(title or r"$|\rho|_{\max}$ of the designed gains on arms with uncertain parameters")
    return fig


def fig_fastest_decay(fastest: pd.DataFrame, schedule: pd.DataFrame | None = None, title: str | None = None) -> Figure:
    """:math:`\\rho_{\\min}` versus :math:`\\Omega` with the designed :math:`\\rho_d`, and the decay rates.

    Parameters
    ----------
    fastest : DataFrame
        ``fastest_decay.parquet`` of one study (omega_over_pi, rho_min, rho_d, rho_max_designed,
        decay_rate, decay_rate_d; with ``valid``, the rows outside the model are crossed out in red; with
        ``note``, the rows whose rho_min is an upper bound or a needle carry an open orange triangle; with
        ``tolerant_decay_rate``, the slowest decay within 0.1 % of the fastest gains is drawn beside it).
    schedule : DataFrame, optional
        The study's schedule, whose target :math:`\\rho_d(\\Omega)` is drawn for comparison.
    """
    f = fastest.sort_values("omega_over_pi")
    w = f["omega_over_pi"].to_numpy()
    with style_context():
        fig, axes = _figure(2, 1, 2.2)
        ax, ax2 = axes[0, 0], axes[1, 0]
        ax.semilogy(w, f["rho_min"], color="C0", marker="o", linewidth=1.4, label=r"$\rho_{\min}$: fastest decay in the gain box")
        ax.semilogy(w, f["rho_d"], color="k", marker="s", linestyle="--", linewidth=1.0, label=r"designed $\rho_d$ (case)")
        if schedule is not None and len(schedule):
            s = schedule.sort_values("omega_over_pi")
            ax.semilogy(s["omega_over_pi"], s["rho_d"], color="0.5", linewidth=1.0, label=r"schedule target $\rho_d(\Omega)$")
        ax.axhline(1.0, color="C3", linestyle=":", linewidth=1.2)
        if "valid" in f.columns and not f["valid"].astype(bool).all():
            # gains outside the model's validity (deflection, stiffness, stress) are marked, not drawn as if valid
            bad = ~f["valid"].astype(bool).to_numpy()
            for a in (ax, ax2):
                y = f["rho_min"] if a is ax else f["decay_rate"]
                a.plot(w[bad], np.asarray(y)[bad], linestyle="none", marker="x", color="C3", markersize=9,
                       label="outside the model's validity (row's invalid_reason)" if a is ax else None)
        if "note" in f.columns and (f["note"].fillna("") != "").any():
            # rows whose rho_min is only an upper bound (the row's note: unresolved, a search limit, the probe) or a
            # needle whose depth moves with the search budget
            ub = (f["note"].fillna("") != "").to_numpy()
            for a in (ax, ax2):
                y = f["rho_min"] if a is ax else f["decay_rate"]
                a.plot(w[ub], np.asarray(y)[ub], linestyle="none", marker="v", markerfacecolor="white",
                       markeredgecolor="C1", markersize=9, zorder=5,
                       label="an upper bound or a needle (row's note)" if a is ax else None)
        for x, y, c in zip(w, f["rho_min"], f["case"]):
            ax.annotate(c, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
        _plain(ax)
        ax.set_ylabel(r"$|\rho|_{\max}$ (–)")
        ax.legend(fontsize=7)
        ax2.plot(w, f["decay_rate"], color="C0", marker="o", linewidth=1.4, label=r"$\sigma_{\min} = \ln\rho_{\min}/T$")
        if "tolerant_decay_rate" in f.columns:
            ax2.plot(w, f["tolerant_decay_rate"], color="C0", marker=".", linestyle=":", linewidth=1.2,
                     label=r"slowest decay with the gains within 0.1 %")
        ax2.plot(w, f["decay_rate_d"], color="k", marker="s", linestyle="--", linewidth=1.0, label=r"$\sigma_d = \ln\rho_d/T$")
        ax2.axhline(0.0, color="C3", linestyle=":", linewidth=1.2)
        ax2.set_ylabel(r"decay rate $\sigma$ (1/s)")
        ax2.set_xlabel(r"$\Omega/\pi$ (rad/s)")
        ax2.legend(fontsize=7)
        fig.suptitle(title or "The fastest decay found within the stated gain box")
    return fig


#: built-in figure of a design analysis -> drawing function
DESIGN_FIGURES = {"schedule": fig_schedule, "robustness": fig_robustness, "fastest_decay": fig_fastest_decay}
