"""Figures of a design-space sweep: heatmaps over two axes with the feasibility boundary and sigma contours,
and the Sobol' indices as bars."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ...sweeps.dataset import feasible
from .style import style_context


__all__ = ["fig_sweep_heatmap", "fig_sensitivity"]

_LABELS = {"length": "link length l (m)", "payload_mass": "payload m_E (kg)", "omega_over_pi": "Ω/π",
           "kp1": "k_p1", "kd1": "k_d1", "kp2": "k_p2", "kd2": "k_d2", "rho_max": "|ρ|max", "rho_min": "ρ_min",
           "decay_rate": "σ (1/s)", "decay_rate_min": "σ_min (1/s)", "peak_force1": "peak |τ1|",
           "peak_force_error1": "peak |τ1 − τ1^R|", "peak_tip_deflection": "peak |w_E| (m)"}


def _label(c: str) -> str:
    return _LABELS.get(c, c)


def _edges(v):
    v = np.asarray(v, dtype=float)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _heatmap(df: pd.DataFrame, x: str, y: str, color: str, facet: str | None = None,
                      title: str = "", log_color: bool = False, sigma: str | None = "decay_rate_min",
                      include_invalid: bool = False) -> Figure:
    """One panel per value of ``facet``: ``color`` over the (x, y) grid of feasible points; cells that did not
    converge grey, converged cells outside the model's validity (``valid`` false) grey and hatched (coloured
    when ``include_invalid``), the feasibility boundary drawn black, sigma contours white.

    ``df`` holds one analysis and exactly one row per (facet, x, y) cell.
    """
    from matplotlib.patches import Rectangle

    # a fastest decay below the engine's resolution is an upper bound only, and at a needle where the search
    # stopped decides it (the row's reason says so)
    unresolved = (df["reason"].astype(str).str.contains("below the engine's resolution|a needle: ", regex=True)
                  if "reason" in df else pd.Series(False, index=df.index))
    df = df.assign(_feasible=feasible(df, include_invalid).astype(float),
                   _invalid=(df["converged"].astype(bool) & ~feasible(df, False)).astype(float),
                   _unresolved=unresolved.astype(float))
    facets = sorted(df[facet].unique()) if facet else [None]
    n = len(facets)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(3.6 * cols + 0.8, 3.0 * rows + 1.1))
    axs = fig.subplots(rows, cols, squeeze=False)
    ok_all = df[df["_feasible"] > 0.5][color].to_numpy(dtype=float)
    ok_all = ok_all[np.isfinite(ok_all)]
    if log_color:
        ok_all = ok_all[ok_all > 0]
    vmin, vmax = (float(ok_all.min()), float(ok_all.max())) if ok_all.size else (0.0, 1.0)
    from matplotlib.colors import LogNorm, Normalize

    norm = LogNorm(vmin, vmax) if log_color and vmin > 0 else Normalize(vmin, vmax)
    mesh = None
    for k, fv in enumerate(facets):
        ax = axs[k // cols, k % cols]
        sub = df if fv is None else df[df[facet] == fv]
        xs, ys = np.sort(sub[x].unique()), np.sort(sub[y].unique())
        piv = sub.pivot_table(index=y, columns=x, values=color, aggfunc="first").reindex(index=ys, columns=xs)
        conv = sub.pivot_table(index=y, columns=x, values="_feasible", aggfunc="first").reindex(index=ys, columns=xs)
        inv = sub.pivot_table(index=y, columns=x, values="_invalid", aggfunc="first").reindex(index=ys, columns=xs)
        C = piv.to_numpy(dtype=float)
        F = conv.to_numpy(dtype=float)
        Cm = np.ma.masked_where(~(F > 0.5) | ~np.isfinite(C), C)
        ex, ey = _edges(xs), _edges(ys)
        ax.pcolormesh(ex, ey, np.where(F > 0.5, np.nan, 1.0), cmap="Greys", vmin=0, vmax=3, shading="flat")
        mesh = ax.pcolormesh(ex, ey, Cm, cmap="viridis", norm=norm, shading="flat")
        for i, j in zip(*np.nonzero(inv.to_numpy(dtype=float) > 0.5)):
            ax.add_patch(Rectangle((ex[j], ey[i]), ex[j + 1] - ex[j], ey[i + 1] - ey[i], fill=False, hatch="////",
                                   edgecolor="0.45", linewidth=0.0))
        unres = sub.pivot_table(index=y, columns=x, values="_unresolved", aggfunc="first").reindex(index=ys,
                                                                                                columns=xs)
        U = unres.to_numpy(dtype=float) > 0.5
        for i, j in zip(*np.nonzero(U)):  # white, dotted: the value is an upper bound, not drawn as a value
            ax.add_patch(Rectangle((ex[j], ey[i]), ex[j + 1] - ex[j], ey[i + 1] - ey[i], facecolor="w",
                                   hatch="..", edgecolor="0.55", linewidth=0.0))
        if xs.size > 1 and ys.size > 1:
            if np.any(F > 0.5) and np.any(F < 0.5):
                ax.contour(xs, ys, F, levels=[0.5], colors="k", linewidths=1.4)
            if sigma and sigma in sub.columns and sub[sigma].notna().all() and not U.any():
                S = sub.pivot_table(index=y, columns=x, values=sigma, aggfunc="first").reindex(index=ys, columns=xs)
                S = S.to_numpy(dtype=float)
                S = np.where(F > 0.5, S, np.nan)  # contours over the coloured cells only, never the hatched ones
                ok = np.isfinite(S)
                if ok.sum() >= 4 and np.ptp(S[ok]) > 0:
                    cs = ax.contour(xs, ys, S, levels=6, colors="w", linewidths=0.8)
                    ax.clabel(cs, fontsize=6, fmt="%.3g")
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        if fv is not None:
            ax.set_title(f"{_label(facet)} = {fv:g}", fontsize=9)
    for k in range(n, rows * cols):
        axs[k // cols, k % cols].set_visible(False)
    if mesh is not None:
        cb = fig.colorbar(mesh, ax=axs.ravel().tolist(), shrink=0.9)
        cb.set_label(_label(color))
    n_inv = int(df["_invalid"].sum())
    note = ("grey: target not met / unstable; hatched: outside the model's validity "
            f"({n_inv} point{'s' if n_inv != 1 else ''}{', coloured' if include_invalid else ''})\n"
            "black line: feasibility boundary")
    n_unres = int(df["_unresolved"].sum())
    if n_unres:
        n_needle = int(df["reason"].astype(str).str.contains("a needle: ", regex=False).sum())
        what = "|ρ|max below the engine's resolution, σ_min only an upper bound"
        if n_needle:
            what += " (or a needle: where the search stopped decides σ_min)"
        note += f"\nwhite, dotted: {what} ({n_unres} point{'s' if n_unres != 1 else ''})"
    if sigma:
        note += f"; white lines: {_label(sigma)} contours"
    fig.suptitle(f"{title}\n{note}" if title else note, fontsize=9)
    return fig


def _sensitivity(table: pd.DataFrame, title: str = "") -> Figure:
    """Bars of the first-order (S1) and total (ST) Sobol' indices per parameter, one panel per output,
    with the confidence half-widths as error bars, and the DGSM bound on ST (``dgsm_bound``) where the table has it."""
    outs = list(dict.fromkeys(table["output"]))
    fig = Figure(figsize=(4.2 * len(outs) + 0.6, 3.4))
    axs = fig.subplots(1, len(outs), squeeze=False)[0]
    for ax, out in zip(axs, outs):
        t = table[table["output"] == out]
        x = np.arange(len(t))
        ax.bar(x - 0.18, t["S1"], 0.36, yerr=t["S1_conf"], capsize=2, label="first order S1")
        ax.bar(x + 0.18, t["ST"], 0.36, yerr=t["ST_conf"], capsize=2, label="total ST")
        if "dgsm_bound" in t.columns:  # the DGSM upper bound on ST (above 1 it says nothing; drawn at 1.1)
            ax.plot(x + 0.30, np.minimum(t["dgsm_bound"].to_numpy(dtype=float), 1.1), "v", color="C3", ms=5,
                    label="DGSM bound on ST (at 1.1 if above)")
        ax.set_xticks(x, [_label(p) for p in t["parameter"]], rotation=30, ha="right", fontsize=7)
        ax.set_title(_label(out), fontsize=9)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel("Sobol' index")
    axs[0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def fig_sweep_heatmap(df: pd.DataFrame, x: str, y: str, color: str, facet: str | None = None, title: str = "",
                      log_color: bool = False, sigma: str | None = "decay_rate_min",
                      include_invalid: bool = False) -> Figure:
    """One panel per value of ``facet``: ``color`` over the (x, y) grid of feasible points; cells that did not
    converge grey, converged cells outside the model's validity grey and hatched (infeasible unless
    ``include_invalid``), the feasibility boundary black, contours of ``sigma`` white (one row per cell of ``df``)."""
    with style_context():
        return _heatmap(df, x, y, color, facet, title, log_color, sigma, include_invalid)


def fig_sensitivity(table: pd.DataFrame, title: str = "") -> Figure:
    """First-order and total Sobol' indices per parameter as bars with their confidence half-widths."""
    with style_context():
        return _sensitivity(table, title)
