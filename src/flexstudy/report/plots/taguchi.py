"""Figures of the iterated Taguchi design: mean SNR per level (Fig. 2 of both papers) and convergence."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator

from ...errors import ConfigError
from . import layout as L
from .labels import case_label, factor_label
from .style import FLEXIBLE, new_figure, style_context

__all__ = ["fig_mean_snr", "fig_taguchi_convergence", "draw_mean_snr", "draw_convergence"]


def fig_mean_snr(levels: pd.DataFrame, iteration: int = 1, title: str | None = None,
                 case: str | None = None, factor_labels: Mapping | None = None,
                 gain_units: Mapping | None = None) -> Figure:
    """Mean SNR of each level of each factor in one Taguchi iteration (Fig. 2 of both papers).

    One panel per factor (Taguchi main-effects plot): x is the level code 1..3
    (tick labels also give the level value), y the mean SNR of the trials run at
    that level; the chosen (largest-SNR) level is starred and the grand mean of
    the nine trials is dotted.

    Parameters
    ----------
    levels : DataFrame
        Taguchi levels table of one case: ``iteration``, ``factor``, ``level``
        (1, 2, 3), ``value``, ``mean_snr`` (dB) and optionally ``chosen`` (bool;
        the largest mean SNR if absent).
    iteration : int
        Iteration to draw (1 is the paper's Fig. 2).
    title : str, optional
        Figure title (default ``"Mean SNR per level, iteration <i>"``).
    case : str, optional
        Case label (:func:`case_label`), a second title line.
    factor_labels : mapping, optional
        ``{factor: label}``; default :math:`k_{p1}` etc.
    gain_units : mapping, optional
        ``{factor: unit}`` of the level values (e.g. ``arm_labels(arm)["gain_units"]``);
        default ``"SI"``.

    Returns
    -------
    Figure
    """
    L.require(levels, ["iteration", "factor", "level", "value", "mean_snr"], "levels table")
    sel = levels[levels["iteration"] == iteration]
    if sel.empty:
        its = sorted(levels["iteration"].unique().tolist())
        raise ConfigError(f"levels table: no iteration {iteration}; it has iterations {its[0]}..{its[-1]}")
    factors = list(dict.fromkeys(sel["factor"]))
    factor_labels = dict(factor_labels or {})
    with style_context():
        fig = new_figure(1)
        axes = fig.subplots(1, len(factors), sharey=True, squeeze=False)[0]
        grand = float(sel.groupby("factor")["mean_snr"].mean().mean())
        for ax, f in zip(axes, factors):
            d = sel[sel["factor"] == f].sort_values("level")
            lv, snr = d["level"].to_numpy(int), d["mean_snr"].to_numpy(float)
            chosen = (d["chosen"].to_numpy(bool) if "chosen" in d else lv == lv[np.argmax(snr)])
            ax.axhline(grand, color="0.5", linestyle=":", linewidth=1.0)
            ax.plot(lv, snr, marker="o", color="C0", linestyle="-")
            ax.plot(lv[chosen], snr[chosen], marker="*", markersize=14, color="C3", linestyle="none",
                    markeredgecolor="k", markeredgewidth=0.6)
            ax.set_xticks(lv, [f"{int(l)}\n{v:.4g}" for l, v in zip(lv, d["value"])])
            ax.set_xlim(0.6, 3.4)
            ax.set_xlabel(f"level\nvalue ({L.gain_unit(f, gain_units)})")
            ax.set_title(factor_labels.get(f, factor_label(f)))
        axes[0].set_ylabel("mean SNR (dB)")
        L.legend(fig, [L.proxy({"color": "C0", "linestyle": "-", "marker": "o"}, label="mean SNR of the level"),
                      L.proxy({"color": "C3", "linestyle": "none", "marker": "*"}, markersize=12,
                             markeredgecolor="k", markeredgewidth=0.6, label="chosen level (largest SNR)"),
                      L.proxy({"color": "0.5", "linestyle": ":"}, label="grand mean of the 9 trials")])
        L.suptitle(fig, title, f"Mean SNR per level, iteration {iteration}", case)
    return fig



def _best_trials(trials: pd.DataFrame, rho_d: float, name: str) -> pd.DataFrame:
    L.require(trials, ["iteration", "rho_max"], name)
    d = trials.copy()
    if "snr" not in d:
        d["snr"] = -20.0 * np.log10(np.abs(d["rho_max"] - rho_d))
    d = d.replace([np.inf], np.finfo(float).max)
    best = d.loc[d.groupby("iteration")["snr"].idxmax()].sort_values("iteration")
    return best


def fig_taguchi_convergence(trials, rho_d, levels=None, title: str | None = None,
                            paper_gains: Mapping | None = None, factor_labels: Mapping | None = None,
                            gain_units: Mapping | None = None, designed_gains: Mapping | None = None) -> Figure:
    """Convergence of the iterated Taguchi design, one line per case.

    Top row: :math:`|\\rho|_{\\max}` of the best trial of each iteration (the
    target :math:`\\rho_d` dotted) and its distance :math:`||\\rho|_{\\max}-\\rho_d|`
    on a log scale.  With ``levels``, one further panel per factor gives the
    middle level value of every iteration (the gains the design converges to).

    Parameters
    ----------
    trials : DataFrame or mapping
        Taguchi trials table(s) ``iteration``, ``trial``, the gains, ``rho_max``
        and ``snr`` (recomputed from ``rho_d`` if absent); a mapping
        ``{case label: table}`` draws several cases.
    rho_d : float or mapping
        Target :math:`\\rho_d`, one for all cases or ``{case label: float}``.
    levels : DataFrame or mapping, optional
        Taguchi levels table(s), same keys as ``trials``.
    title : str, optional
        Figure title (default ``"Convergence of the Taguchi design"``).
    paper_gains : mapping, optional
        ``{case label: {factor: value}}``: the papers' gains (Table VI / Table 7),
        drawn dotted in the case colour in the factor panels.
    factor_labels : mapping, optional
        ``{factor: label}``; default :math:`k_{p1}` etc.
    gain_units : mapping, optional
        ``{factor: unit}``; default ``"SI"``.
    designed_gains : mapping, optional
        ``{case label: {factor: value}}``: the final designed gains (after a
        refinement, if any), drawn as a diamond after the last iteration.

    Returns
    -------
    Figure
        A factor panel has a log scale when its values span more than 20:1.
    """
    tcases = L.as_cases(trials, "trials")
    keys = list(tcases)
    lcases = L.as_cases(levels, "levels") if levels is not None else {}
    if lcases and set(lcases) != set(keys):
        raise ConfigError(f"levels cases {sorted(map(str, lcases))} differ from trials cases {sorted(map(str, keys))}")
    rd = {k: float(rho_d[k] if isinstance(rho_d, Mapping) else rho_d) for k in keys}
    factors = []
    for k, lv in lcases.items():
        L.require(lv, ["iteration", "factor", "level", "value"], f"levels table {k!r}")
        factors += [f for f in dict.fromkeys(lv["factor"]) if f not in factors]
    factor_labels = dict(factor_labels or {})
    paper_gains = dict(paper_gains or {})
    designed_gains = dict(designed_gains or {})
    many = len(keys) > 1
    nrows = 1 + -(-len(factors) // 2)
    tiny = 1e-16
    with style_context():
        fig = new_figure(nrows)
        axes = fig.subplots(nrows, 2, sharex=True, squeeze=False)
        ax_rho, ax_err = axes[0]
        handles = []
        for c, k in enumerate(keys):
            colour = f"C{c % 10}" if many else FLEXIBLE["color"]
            best = _best_trials(tcases[k], rd[k], f"trials table {k!r}")
            it = best["iteration"].to_numpy(int)
            rho = best["rho_max"].to_numpy(float)
            ax_rho.plot(it, rho, color=colour, marker=".", linestyle="-")
            ax_rho.axhline(rd[k], color=colour, linestyle=":", linewidth=1.0)
            ax_err.semilogy(it, np.maximum(np.abs(rho - rd[k]), tiny), color=colour, marker=".", linestyle="-")
            handles.append(L.proxy({"color": colour, "linestyle": "-", "marker": "."},
                                  label=(k if k not in (None, "") else "best trial") + rf" ($\rho_d$ = {rd[k]:g})"))
            for a, f in zip(axes[1:].ravel(), factors):
                lv = lcases[k]
                mid = lv[(lv["factor"] == f) & (lv["level"] == 2)].sort_values("iteration")
                if not mid.empty:
                    a.plot(mid["iteration"], mid["value"], color=colour, linestyle="-")
                if f in paper_gains.get(k, {}):
                    a.axhline(float(paper_gains[k][f]), color=colour, linestyle=":", linewidth=1.2)
                if f in designed_gains.get(k, {}):
                    a.plot([int(it[-1]) + 1], [float(designed_gains[k][f])], color=colour, marker="D",
                           markeredgecolor="k", markersize=5, linestyle="none")
        ax_rho.set_ylabel(r"$|\rho|_{\max}$ (–)")
        ax_rho.set_title(r"(a) $|\rho|_{\max}$ of the best trial")
        ax_rho.set_ylim(bottom=0.0)
        ax_err.set_ylabel(r"$||\rho|_{\max} - \rho_d|$ (–)")
        ax_err.set_title(r"(b) distance of the best trial to $\rho_d$")
        for n, (a, f) in enumerate(zip(axes[1:].ravel(), factors)):
            lab = factor_labels.get(f, factor_label(f))
            a.set_ylabel(L.axis_label(lab, L.gain_unit(f, gain_units)))
            a.set_title(f"({chr(ord('c') + n)}) middle level of {lab}")
            vals = np.array([float(v) for line in a.get_lines() for v in np.atleast_1d(line.get_ydata())])
            if vals.size and np.all(vals > 0) and vals.max() / vals.min() > 20:
                a.set_yscale("log")
                a.yaxis.set_major_formatter(FuncFormatter(L.plain))
                if math.floor(math.log10(vals.min())) == math.floor(math.log10(vals.max())):
                    a.yaxis.set_minor_formatter(FuncFormatter(L.plain))  # no decade tick in range
        for a in axes[1:].ravel()[len(factors):]:
            a.set_visible(False)
        for col in range(2):
            visible = [axes[r, col] for r in range(nrows) if axes[r, col].get_visible()]
            visible[-1].set_xlabel("iteration (–)")
            visible[-1].xaxis.set_major_locator(MaxNLocator(integer=True))
            visible[-1].tick_params(labelbottom=True)
        handles.append(L.proxy({"color": "0.3", "linestyle": ":"}, label=r"target $\rho_d$"
                              + (" / paper's gains" if paper_gains else "")))
        if designed_gains and factors:
            handles.append(L.proxy({"color": "0.6", "linestyle": "none", "marker": "D"}, markeredgecolor="k",
                                  markersize=5, label="designed gains"))
        L.legend(fig, handles, ncols=min(len(handles), 3))
        L.suptitle(fig, title, "Convergence of the Taguchi design")
    return fig



# -- drawing functions of the registry (flexstudy.report.plots.registry) ---------------------------------
def draw_mean_snr(tables, labels, title=None) -> Figure:
    """Figure kind ``mean_snr``: :func:`fig_mean_snr` of the first iteration of one case."""
    levels = dict(tables["taguchi_levels"])
    if len(levels) != 1:
        raise ConfigError(f"figure kind 'mean_snr' draws one case; got {list(levels)}")
    (cid, df), = levels.items()
    g = dict(tables.get("gains") or {}).get(cid)
    rho = float(g["rho_d"].iloc[0]) if g is not None and "rho_d" in g else None
    from .labels import case_title

    return fig_mean_snr(df, iteration=1, title=title, case=case_title(cid, None, rho_d=rho),
                        gain_units=labels["gain_units"])


def draw_convergence(tables, labels, title=None) -> Figure:
    """Figure kind ``convergence``: :func:`fig_taguchi_convergence` of every case, with the designed gains."""
    from .labels import GAIN_RE, case_title

    trials, levels, gtab = dict(tables["taguchi"]), dict(tables["taguchi_levels"]), dict(tables["gains"])
    names = {c: case_title(c) for c in trials}
    rho_d = {names[c]: float(gtab[c]["rho_d"].iloc[0]) for c in trials}
    designed = {names[c]: {k: float(gtab[c][k].iloc[0]) for k in gtab[c].columns if GAIN_RE.match(str(k))}
                for c in trials}
    return fig_taguchi_convergence({names[c]: trials[c] for c in trials}, rho_d,
                                   {names[c]: levels[c] for c in trials}, title=title,
                                   gain_units=labels["gain_units"], designed_gains=designed)
