"""Figures of the stability studies: |rho|max over a gain plane and versus the excitation frequency."""

from __future__ import annotations

import math
from collections.abc import Mapping

import matplotlib
import numpy as np
import pandas as pd
from matplotlib import colors as mcolors
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, MultipleLocator

from ...errors import ConfigError
from . import layout as L
from ...design.gain_plane import taguchi_path
from .labels import GAIN_RE, case_label, factor_label
from .style import new_figure, style_context

__all__ = ["fig_stability_map", "fig_case_stability", "fig_omega_sweep", "unstable_intervals"]


def fig_stability_map(map_df: pd.DataFrame, x: str = "kp1", y: str = "kd1", value: str = "rho_max",
                      rho_d: float | None = None, path=None, marks: Mapping | None = None,
                      title: str | None = None, case: str | None = None, gain_units: Mapping | None = None,
                      vmin: float = 1e-3, vmax: float = 10.0) -> Figure:
    """Heat map of :math:`|\\rho|_{\\max}` over a grid of two gains.

    Parameters
    ----------
    map_df : DataFrame
        Tidy grid: columns ``x``, ``y`` and ``value`` (one row per grid point;
        missing points are left blank).
    x, y : str
        Gain columns on the axes.
    value : str
        Column coloured on a log scale clipped to [vmin, vmax]: blue below 1
        (asymptotically stable), red above.
    rho_d : float, optional
        Draw the contour :math:`|\\rho|_{\\max} = \\rho_d` besides the stability
        boundary :math:`|\\rho|_{\\max} = 1`.
    path : array_like (k, 2) or DataFrame, optional
        Path of the Taguchi design in the (x, y) plane, e.g. :func:`taguchi_path`
        (a DataFrame must have columns ``x`` and ``y``).
    marks : mapping, optional
        ``{label: (x, y)}`` points to mark, e.g. the paper's and this study's gains.
    title : str, optional
        Figure title (default ``"Largest Floquet multiplier modulus"``).
    case : str, optional
        Case label, a second title line.
    gain_units : mapping, optional
        ``{gain: unit}``; default ``"SI"``.
    vmin, vmax : float
        Colour range, ``0 < vmin < 1 < vmax``.

    Returns
    -------
    Figure
    """
    L.require(map_df, [x, y, value], "stability map table")
    if not 0 < vmin < 1 < vmax:
        raise ConfigError(f"need 0 < vmin < 1 < vmax; got vmin={vmin!r}, vmax={vmax!r}")
    grid = map_df.pivot_table(index=y, columns=x, values=value, aggfunc="mean").sort_index().sort_index(axis=1)
    xs, ys = grid.columns.to_numpy(float), grid.index.to_numpy(float)
    z = np.ma.masked_invalid(grid.to_numpy(float))
    with np.errstate(divide="ignore", invalid="ignore"):
        logz = np.ma.masked_invalid(np.log10(np.clip(z.filled(np.nan), vmin, vmax)))
    with style_context():
        fig = new_figure(height=matplotlib.rcParams["figure.figsize"][1] * 1.25)
        ax = fig.subplots()
        norm = mcolors.TwoSlopeNorm(vcenter=0.0, vmin=math.log10(vmin), vmax=math.log10(vmax))
        mesh = ax.pcolormesh(xs, ys, logz, shading="nearest", cmap="RdBu_r", norm=norm, rasterized=True)
        cb = fig.colorbar(mesh, ax=ax, extend="both")
        lo, hi = math.ceil(math.log10(vmin) - 1e-9), math.floor(math.log10(vmax) + 1e-9)
        cb.set_ticks(np.arange(lo, hi + 1))
        cb.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _p: f"{10.0 ** v:g}"))
        cb.set_label(r"$|\rho|_{\max}$ (–), log scale")
        handles = []
        if len(xs) > 1 and len(ys) > 1:
            ax.contour(xs, ys, z, levels=[1.0], colors="k", linewidths=1.6)
            handles.append(L.proxy({"color": "k", "linestyle": "-"}, linewidth=1.6,
                                  label=r"$|\rho|_{\max} = 1$ (stability boundary)"))
            if rho_d is not None:
                ax.contour(xs, ys, z, levels=[float(rho_d)], colors="0.15", linewidths=1.2, linestyles="--")
                handles.append(L.proxy({"color": "0.15", "linestyle": "--"},
                                      label=rf"$|\rho|_{{\max}} = \rho_d$ = {float(rho_d):g}"))
        if path is not None:
            p = path[["x", "y"]].to_numpy(float) if isinstance(path, pd.DataFrame) else np.asarray(path, float)
            ax.plot(p[:, 0], p[:, 1], color="C2", marker=".", markersize=4, linestyle="-", linewidth=1.0)
            ax.plot(p[0, 0], p[0, 1], color="C2", marker="o", linestyle="none", markeredgecolor="k")
            handles.append(L.proxy({"color": "C2", "linestyle": "-", "marker": "."},
                                  label="Taguchi middle levels (○ start)"))
        for m, (lab, (px, py)) in enumerate((marks or {}).items()):
            style = {"marker": "*^DsPX"[m % 6], "color": ["gold", "C4", "C8", "C9", "C6", "C5"][m % 6],
                     "markeredgecolor": "k", "markersize": 13 if m == 0 else 9, "linestyle": "none"}
            ax.plot([px], [py], **style)
            handles.append(L.proxy(style, label=lab))
        ax.set_xlim(xs.min(), xs.max())
        ax.set_ylim(ys.min(), ys.max())
        ax.grid(False)
        ax.set_xlabel(L.axis_label(factor_label(x), L.gain_unit(x, gain_units)))
        ax.set_ylabel(L.axis_label(factor_label(y), L.gain_unit(y, gain_units)))
        if not handles:
            handles.append(L.proxy({"color": "none", "linestyle": "none", "marker": "s",
                                   "markerfacecolor": "none"}, label=r"grid of $|\rho|_{\max}$"))
        L.legend(fig, handles, ncols=min(len(handles), 2))
        L.suptitle(fig, title, "Largest Floquet multiplier modulus", case)
    return fig



def _gain_symbol(name: str) -> str:
    return rf"$k_{{{name[1:]}}}$"


def fig_case_stability(map_df: pd.DataFrame, gains: pd.DataFrame, levels: pd.DataFrame | None, case: Mapping,
                       x: str, y: str, paper_gains: Mapping | None = None, study: str = "",
                       gain_units: Mapping | None = None) -> Figure:
    r"""The stability map of one case as the pipeline draws it (:func:`fig_stability_map` with its marks).

    Marks the designed gains, the paper's gains (where the paper gives both
    ``x`` and ``y``) and the Taguchi path; the colour range runs from the decade
    below the smallest :math:`|\rho|_{\max}` (clipped to 1e-3 ... 0.1) to 10.
    Where :math:`|\rho|_{\max}` reaches 1 only on the edge ``x = min`` (no
    interior boundary, e.g. ``kp1 = 0`` leaves a rigid-body mode) a note says so.

    Parameters
    ----------
    map_df : DataFrame
        The stability map table (columns ``x``, ``y``, ``rho_max``).
    gains : DataFrame
        The gains table of the case.
    levels : DataFrame or None
        The Taguchi levels table of the case.
    case : mapping
        Resolved case settings (``omega``, ``rho_d``).
    x, y : str
        The gains on the axes.
    paper_gains : mapping, optional
        The paper's gains of the case.
    study : str
        Study name for the title.
    gain_units : mapping, optional
        ``{gain: unit}`` (:func:`flexstudy.report.plots.labels.arm_labels`).

    Returns
    -------
    Figure
    """
    names = [k for k in gains.columns if GAIN_RE.match(str(k))]
    designed = {k: float(gains[k].iloc[0]) for k in names}
    path = taguchi_path(levels, x, y) if levels is not None else None
    marks = {"designed gains (this study)": (designed[x], designed[y])}
    paper = dict(paper_gains or {})
    fixed = [g for g in names if g not in (x, y)]
    if x in paper and y in paper:
        label = "paper's gains"
        if fixed:
            label += " (" + ", ".join(f"{_gain_symbol(g)} = {float(paper[g]):.4g}" for g in fixed if g in paper) + ")"
        marks[label] = (float(paper[x]), float(paper[y]))
    head = case_label(case["omega"], rho_d=case["rho_d"])
    if fixed:
        head += "; fixed at the designed " + ", ".join(f"{_gain_symbol(g)} = {designed[g]:.4g}" for g in fixed)
    title = f"{study}: where in the ({_gain_symbol(x)}, {_gain_symbol(y)}) plane is the arm stable?"
    low = float(map_df["rho_max"].min())
    vmin = float(np.clip(10.0 ** math.floor(math.log10(max(low, 1e-300))), 1e-3, 0.1))
    fig = fig_stability_map(map_df, x=x, y=y, rho_d=case["rho_d"], path=path, marks=marks, title=title, case=head,
                            gain_units=gain_units, vmin=vmin, vmax=10.0)
    unstable = map_df[map_df["rho_max"] >= 1.0 - 1e-9]
    if len(unstable) and np.all(unstable[x] == map_df[x].min()):
        ax = fig.axes[0]
        ax.text(0.98, 0.97, f"$|\\rho|_{{\\max}} < 1$ on the whole grid except {_gain_symbol(x)} = {map_df[x].min():g},\n"
                f"where $|\\rho|_{{\\max}}$ = {unstable['rho_max'].max():.6g} (no restoring force)",
                transform=ax.transAxes, ha="right", va="top", fontsize=8,
                bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.85})
    return fig


def unstable_intervals(w, rho, tol: float = 1e-6) -> list:
    r"""Intervals of ``w`` where ``rho > 1 + tol``, from sample to sample.

    Parameters
    ----------
    w : array_like (n,)
        Increasing abscissae (e.g. :math:`\Omega/\pi`).
    rho : array_like (n,)
        :math:`|\rho|_{\max}` at ``w``.
    tol : float
        Margin above 1 that counts as unstable.

    Returns
    -------
    list of (float, float, float)
        ``(first w, last w, largest rho)`` of every run of unstable samples.
    """
    w = np.asarray(w, dtype=float)
    rho = np.asarray(rho, dtype=float)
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


def fig_omega_sweep(sweep: pd.DataFrame, cases, omegas: Mapping, rho_d: Mapping, study: str = "") -> Figure:
    r""":math:`|\rho|_{\max}` versus :math:`\Omega`: the uncontrolled arm, its growth rate, every designed controller.

    Parameters
    ----------
    sweep : DataFrame
        The Ω-sweep table (:func:`flexstudy.design.maps.omega_sweep`): ``controller``
        (``"none"`` or ``"designed"``), ``case``, ``omega``, ``omega_over_pi``, ``rho_max``.
    cases : sequence of str
        The study's cases, in order.
    omegas, rho_d : mapping
        :math:`\Omega` (rad/s) and :math:`\rho_d` of each case (the design points).
    study : str
        Study name for the title.

    Returns
    -------
    Figure
        Three panels: (a) uncontrolled :math:`|\rho|_{\max}` (log scale where it
        spans more than a decade; unstable intervals shaded), (b) its Floquet
        exponent :math:`\ln|\rho|_{\max}/T` (1/s), (c) the designed closed loops.
    """
    L.require(sweep, ["controller", "omega", "omega_over_pi", "rho_max"], "omega sweep table")
    none = sweep[sweep["controller"] == "none"].sort_values("omega")
    if none.empty:
        raise ConfigError("omega sweep table: no rows of the uncontrolled arm (controller 'none')")
    w, rho = none["omega_over_pi"].to_numpy(), none["rho_max"].to_numpy()
    growth = np.log(rho) * none["omega"].to_numpy() / (2.0 * math.pi)  # Floquet exponent ln|rho| / T, 1/s
    tongues = unstable_intervals(w, rho)
    with style_context():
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
            d = sweep[(sweep["controller"] == "designed") & (sweep["case"] == case)].sort_values("omega")
            colour = f"C{i % 10}"
            ax_d.semilogy(d["omega_over_pi"], d["rho_max"], color=colour, linewidth=1.2,
                          linestyle=("-", "--", "-.", ":", (0, (6, 2, 1, 2, 1, 2)), (0, (1, 3)))[i % 6],
                          label=f"designed for {case_label(omegas[case])}")
            ax_d.plot([omegas[case] / math.pi], [rho_d[case]], color=colour, marker="o",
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
        fig.suptitle(rf"{study}: $|\rho|_{{\max}}$ versus the excitation frequency $\Omega$")
    return fig
