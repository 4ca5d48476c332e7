"""Figures of the closed loop's own periodic orbit: its deflection beside the linear periodic response,
and the stability along a continued branch beside the linearization's."""

from __future__ import annotations

import textwrap

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from . import layout as L
from .style import new_figure, style_context

__all__ = ["fig_orbit_deflection", "fig_continuation"]

#: the nonlinear orbit solid, the linear periodic response dashed
ORBIT = {"color": "C0", "linestyle": "-", "label": "nonlinear orbit"}
LINEAR = {"color": "C3", "linestyle": "--", "label": "linear periodic response"}


def fig_orbit_deflection(paths: pd.DataFrame, summary: pd.DataFrame | None = None, title: str | None = None) -> Figure:
    """Tip deflection over one period, orbit and linear response, one panel per case.

    Parameters
    ----------
    paths : DataFrame
        :func:`flexstudy.response.orbits.orbit_case` paths of one or more cases (``case``,
        ``response``, ``t``, ``w_E``, ``omega_over_pi``; with ``valid`` false, the panel is shaded and
        its title names the reason: the case lies outside the model's validity).
    summary : DataFrame, optional
        The table "linearized vs orbit" (``case``, ``rho_max_linear``, ``mu_max``; with ``converged``
        false, the case has no orbit: its panel draws the linear response alone, shaded, and its title
        says the orbit did not converge, with its residual) for the panel titles.
    title : str, optional

    Returns
    -------
    Figure
    """
    L.require(paths, ["case", "response", "t", "w_E", "omega_over_pi"], "orbit paths")
    cases = list(dict.fromkeys(paths["case"]))
    rho = {} if summary is None else {r["case"]: (r["rho_max_linear"], r["mu_max"]) for _, r in summary.iterrows()}
    failed = {} if summary is None or "converged" not in summary else {
        r["case"]: float(r["residual"]) for _, r in summary.iterrows() if not bool(r["converged"])}
    ncol = 2 if len(cases) > 1 else 1
    nrow = int(np.ceil(len(cases) / ncol))
    with style_context():
        fig = new_figure(nrow)
        axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
        for ax, cid in zip(axes, cases):
            d = paths[paths["case"] == cid]
            # the dashed linear response on top: where the two coincide, both stay visible
            for resp, sty in (("orbit", ORBIT), ("linear", LINEAR)):
                if resp == "orbit" and cid in failed:
                    continue  # the last Newton iterate of an orbit that did not converge is no orbit: not drawn
                r = d[d["response"] == resp]
                t = r["t"].to_numpy(float)
                ax.plot(t / t[-1], 1e3 * r["w_E"].to_numpy(float), color=sty["color"], linestyle=sty["linestyle"],
                        label=sty["label"])
            head = f"Ω = {float(d['omega_over_pi'].iloc[0]):g}π rad/s"
            if cid in rho:
                head += f": |ρ|max {rho[cid][0]:.4f} linear" + ("" if cid in failed else f", {rho[cid][1]:.4f} orbit")
            if cid in failed:
                mark = f"the orbit did not converge (residual {failed[cid]:.1e}): linear response only"
            elif "valid" in d.columns and not bool(d["valid"].iloc[0]):
                mark = f"outside the model: {d['invalid_reason'].iloc[0]}"  # never drawn as if it held
            else:
                mark = ""
            if mark:
                ax.set_facecolor("0.93")
                ax.set_title(head + "\n" + textwrap.fill(mark, 46), fontsize="small", color="firebrick")
            else:
                ax.set_title(head, fontsize="small")
            ax.set_xlabel("t / T (–)")
            ax.set_ylabel("w_E (mm)")
        for ax in axes[len(cases):]:
            ax.set_visible(False)
        L.suptitle(fig, title, "Tip deflection: nonlinear orbit vs linear periodic response")
        fig.legend(handles=[L.proxy(ORBIT), L.proxy(LINEAR)], loc="outside lower center", ncols=2)
    return fig


def fig_continuation(points: pd.DataFrame, bifurcations: pd.DataFrame, title: str | None = None,
                     parameter_label: str = "Ω/π", stop: str | None = None) -> Figure:
    """|μ|max along a continued branch with the linearized |ρ|max beside it, and the orbit's amplitude.

    Parameters
    ----------
    points : DataFrame
        :class:`flexstudy.response.continuation.Branch` points (``parameter``, ``mu_max``,
        ``rho_max_linear``, ``amplitude``, ``stable``; ``valid`` and ``invalid_reason`` where present:
        the points outside the model are drawn under a grey band).
    bifurcations : DataFrame
        Its bifurcation table (``type``, ``parameter``, ``mu_max``).
    title : str, optional
    parameter_label : str
        Axis label of the parameter.
    stop : str, optional
        Why the branch ended (the branch file's ``stop``), printed under the panels, so that a branch
        that stops before the end of its range says so.

    Returns
    -------
    Figure
    """
    L.require(points, ["parameter", "mu_max", "rho_max_linear", "amplitude", "stable"], "continuation branch")
    p = points["parameter"].to_numpy(float)
    mu = points["mu_max"].to_numpy(float)
    marks = {"fold": ("o", "C2"), "period_doubling": ("s", "C1"), "neimark_sacker": ("D", "C4")}
    with style_context():
        fig = new_figure(2)
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        ax1.plot(p, mu, color=ORBIT["color"], label="orbit |μ|max")
        lin = points["rho_max_linear"].to_numpy(float)
        order = np.argsort(p, kind="stable")
        ax1.plot(p[order], lin[order], color=LINEAR["color"], linestyle="--", marker=".", markersize=4,
                 label="linearized |ρ|max (at the branch's points)")
        ax1.axhline(1.0, color="k", linewidth=0.8)
        for kind, (mk, col) in marks.items():
            b = bifurcations[bifurcations["type"] == kind] if len(bifurcations) else bifurcations
            if len(b):
                # at the located point itself (a branch with a fold is not a function of the parameter)
                ax1.plot(b["parameter"], b["mu_max"], mk, color=col, linestyle="none", label=kind.replace("_", " "))
        ax1.set_ylabel("|μ|max")
        ax1.legend(fontsize="small")
        unstable = ~points["stable"].to_numpy(bool)
        amp = 1e3 * points["amplitude"].to_numpy(float)
        ax2.plot(p, amp, color=ORBIT["color"], label="stable")
        if unstable.any():
            ax2.plot(np.where(unstable, p, np.nan), np.where(unstable, amp, np.nan), color="C3", linewidth=2.5,
                     label="unstable")
        # the points outside the model (flexstudy.validity) under a grey band in both panels, with the reasons
        if "valid" in points:
            invalid = ~points["valid"].to_numpy(bool)
            if invalid.any():
                kinds = {"K_ee": "K_ee not positive definite", "peak tip deflection": "tip deflection above its limit",
                         "peak root stress": "root stress above yield"}
                reasons = sorted({label for r in points.loc[invalid, "invalid_reason"] for part in str(r).split("; ")
                                  for key, label in kinds.items() if part.startswith(key)})
                for ax, y in ((ax1, mu), (ax2, amp)):
                    ax.plot(np.where(invalid, p, np.nan), np.where(invalid, y, np.nan), color="0.5", alpha=0.45,
                            linewidth=7, solid_capstyle="butt", zorder=0,
                            label=f"outside the model ({', '.join(reasons)})" if ax is ax2 else None)
        ax2.set_ylabel("peak w_E (mm)")
        ax2.set_xlabel(parameter_label)
        ax2.legend(fontsize="small")
        L.suptitle(fig, None if title is None else textwrap.fill(title, 60), "Continuation of the periodic orbit")
        if stop:
            fig.text(0.5, 0.01, textwrap.fill(f"branch from {parameter_label} = {p.min():.4g} to {p.max():.4g}; "
                                              f"stop: {stop}", 100), ha="center", va="bottom", fontsize="small")
        fig.get_layout_engine().set(rect=(0, 0.05 if stop else 0, 1, 0.93))  # the style's constrained layout
    return fig
