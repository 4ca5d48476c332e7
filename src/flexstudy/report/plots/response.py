"""Figures of the responses: periodic and transient perturbations, tip path and actuator forces."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from ...errors import ConfigError
from . import layout as L
from .style import FLEXIBLE, RIGID, TITLE_HEIGHT, new_figure, style_context

__all__ = ["fig_periodic", "fig_transient", "fig_tip_path", "fig_torque", "draw_periodic", "draw_transient",
           "draw_tip_path", "draw_torque", "fig_closed_loop_modes"]


def _coordinate_figure(cases: dict, quantities: Sequence[str], labels, units, title, default_title,
                       legend_label: str, overlay: bool, table: str) -> Figure:
    first = next(iter(cases.values()))
    idx = L.indexed(first, "y")
    if not idx:
        raise ConfigError(f"{table}: no coordinate columns y1..yn; the table has {list(first.columns)}")
    labels, units = L.labels_for(len(idx), labels, units, "y", f"{table} coordinates")
    for key, df in cases.items():
        cols = ["t"] + [f"{q}{i}" for q in quantities for i in idx]
        L.require(df, cols, f"{table} {key!r}" if key is not None else table)
    coords = list(zip(idx, labels, units))
    many = len(cases) > 1
    single_key = None if many else next(iter(cases))
    with style_context():
        if overlay:
            rows = [(q, i, lab, unit) for q in quantities for i, lab, unit in coords]
            fig = new_figure(len(rows))
            axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
            handles = []
            for c, (key, df) in enumerate(cases.items()):
                t = df["t"].to_numpy(float)
                phase = (t - t[0]) / (t[-1] - t[0])
                style = FLEXIBLE if not many else {"color": f"C{c % 10}", "linestyle": "-"}
                name = key if key not in (None, "") else legend_label
                for ax, (q, i, lab, unit) in zip(axes, rows):
                    ax.plot(phase, df[f"{q}{i}"].to_numpy(float), **{**style, "label": None})
                handles.append(L.proxy(style, label=name))
            for ax, (q, i, lab, unit) in zip(axes, rows):
                ax.set_ylabel(L.quantity_label(q, i, lab, unit))
            axes[-1].set_xlabel("t / T (–)")
            axes[-1].set_xlim(0.0, 1.0)
            L.legend(fig, handles, ncols=min(len(handles), 3))
        else:
            nq = len(quantities)
            fig = new_figure(L.grid_rows(len(cases), len(coords), nq))
            heads = [L.panel_title(key, c, many) for c, key in enumerate(cases)]
            cells = L.case_grid(fig, len(cases), len(coords), nq, titles=heads if many else None)
            for c, (key, df) in enumerate(cases.items()):
                t = df["t"].to_numpy(float)
                block = cells[c]
                for k, q in enumerate(quantities):
                    bottom = block[-1][k]
                    for r, (i, lab, unit) in enumerate(coords):
                        ax = block[r][k]
                        ax.plot(t, df[f"{q}{i}"].to_numpy(float), **{**FLEXIBLE, "label": None})
                        ax.set_ylabel(L.quantity_label(q, i, lab, unit))
                        L.time_axis(ax, t)
                        if r < len(coords) - 1:
                            ax.sharex(bottom)
                            ax.tick_params(labelbottom=False)
                    bottom.set_xlabel("t (s)")
                    head = L.QUANTITY[q] if nq > 1 else heads[c]
                    if head:
                        block[0][k].set_title(head)
            L.legend(fig, [L.proxy(FLEXIBLE, label=legend_label)])
        L.suptitle(fig, title, default_title, single_key)
    return fig


def fig_periodic(periodic, coord_labels: Sequence[str] | None = None, coord_units: Sequence[str] | None = None,
                 title: str | None = None, quantity: str = "y", layout: str = "grid") -> Figure:
    """Periodic vibration of the perturbed motion (single-link Fig. 3, T-R Figs. 7-9).

    Parameters
    ----------
    periodic : DataFrame or mapping
        Periodic table(s) ``t`` (s, uniform over one period), ``y1..yn``,
        ``dy1..dyn``, ``ddy1..ddyn``; a mapping ``{case label: table}`` draws
        several cases (single-link Fig. 3: 2π, 6π, 10π).  The label of a single
        case becomes the second title line, several labels the column titles.
    coord_labels, coord_units : sequence of str, optional
        One per coordinate ``y1..yn`` (e.g. ``arm_labels(arm)["coord_labels"]``);
        default ``y_i`` and ``–``.
    title : str, optional
        Figure title (default ``"Periodic vibration of the perturbed motion"``).
    quantity : {"y", "dy", "ddy"}
        Draw the perturbations, their velocities or their accelerations.
    layout : {"grid", "overlay"}
        ``"grid"``: one row per coordinate, one column per case (wrapped after
        three), each against t (s); ``"overlay"``: one row per coordinate with
        all cases against the phase t/T.

    Returns
    -------
    Figure
    """
    if quantity not in L.DERIVATIVE:
        raise ConfigError(f"`quantity` must be one of {sorted(L.DERIVATIVE)}; got {quantity!r}")
    if layout not in ("grid", "overlay"):
        raise ConfigError(f"`layout` must be 'grid' or 'overlay'; got {layout!r}")
    return _coordinate_figure(L.as_cases(periodic, "periodic"), [quantity], coord_labels, coord_units, title,
                              "Periodic vibration of the perturbed motion",
                              r"flexible link: periodic perturbation $y^*(t)$", layout == "overlay",
                              "periodic table")


def fig_transient(transient, coord_labels: Sequence[str] | None = None, coord_units: Sequence[str] | None = None,
                  title: str | None = None, velocities: bool = False) -> Figure:
    """Transient vibration of the homogeneous closed loop (T-R Figs. 3-6).

    Parameters
    ----------
    transient : DataFrame or mapping
        Transient table(s) ``t`` (s), ``y1..yn``, ``dy1..dyn``; a mapping
        ``{case label: table}`` draws one column per case.
    coord_labels, coord_units : sequence of str, optional
        One per coordinate ``y1..yn``; default ``y_i`` and ``–``.
    title : str, optional
        Figure title (default ``"Transient vibration of the closed loop"``).
    velocities : bool
        Also draw ``dy1..dyn``, in a second column of each case.

    Returns
    -------
    Figure
    """
    quantities = ["y", "dy"] if velocities else ["y"]
    return _coordinate_figure(L.as_cases(transient, "transient"), quantities, coord_labels, coord_units, title,
                              "Transient vibration of the closed loop",
                              "flexible link: response from the initial state", False, "transient table")


def fig_tip_path(inverse, title: str | None = None, error: bool = False, ncols: int | None = None) -> Figure:
    """Path of the operating point E, flexible vs rigid link (single-link Fig. 4, T-R Figs. 10-12).

    Parameters
    ----------
    inverse : DataFrame or mapping
        Inverse table(s) with ``x_E``, ``y_E``, ``x_E_rigid``, ``y_E_rigid`` (m)
        and, for ``error=True``, ``t`` (s) and ``d_e`` (m); a mapping
        ``{case label: table}`` draws one panel per case (wrapped after three).
    title : str, optional
        Figure title (default ``"Position of the operating point E"``).
    error : bool
        Add a row with the position error :math:`d_e(t)` (eq. 64) under each path.
    ncols : int, optional
        Panels per row (default: the number of cases, at most 3).

    Returns
    -------
    Figure
        Paths with equal aspect (the rigid path dashed over the flexible one,
        circles at t = 0); the figure height follows the paths' aspect ratio.
        The joint error and the elastic deflection both move E along the rigid
        arc, so the paths differ mostly near the turning points; ``error=True``
        shows the distance at each instant.
    """
    cases = L.as_cases(inverse, "inverse")
    cols = ["x_E", "y_E", "x_E_rigid", "y_E_rigid"] + (["t", "d_e"] if error else [])
    for key, df in cases.items():
        L.require(df, cols, f"inverse table {key!r}" if key is not None else "inverse table")
    many = len(cases) > 1
    keys = list(cases)
    nrows = 2 if error else 1
    with style_context():
        width = matplotlib.rcParams["figure.figsize"][0]
        ncols = int(ncols or min(len(cases), L.MAX_COLS))
        blocks = -(-len(cases) // ncols)
        panel_w = width / ncols - 0.5  # minus the y label and ticks
        path_h, ratios = [], []
        for b in range(blocks):
            aspect = 0.0
            for df in (cases[k] for k in keys[b * ncols:(b + 1) * ncols]):
                xs = np.concatenate([df["x_E"], df["x_E_rigid"]]).astype(float)
                ys = np.concatenate([df["y_E"], df["y_E_rigid"]]).astype(float)
                aspect = max(aspect, (np.ptp(ys) + 1e-12) / (np.ptp(xs) + 1e-12))
            h = float(np.clip(panel_w * aspect * 1.05, 0.9, 4.6)) + 0.35 + (0.4 if many else 0.0)
            path_h.append(h)
            ratios += [h, 1.7] if error else [h]
        height = TITLE_HEIGHT + sum(ratios)
        fig = new_figure(height=height)
        axes = fig.subplots(blocks * nrows, ncols, squeeze=False, gridspec_kw={"height_ratios": ratios})
        for c in range(len(cases), blocks * ncols):
            b, col = divmod(c, ncols)
            for r in range(nrows):
                axes[b * nrows + r, col].set_visible(False)
        for c, (key, df) in enumerate(cases.items()):
            b, col = divmod(c, ncols)
            ax = axes[b * nrows, col]
            ax.plot(df["x_E"], df["y_E"], **FLEXIBLE)
            ax.plot(df["x_E_rigid"], df["y_E_rigid"], **RIGID)
            ax.plot(df["x_E"].iloc[0], df["y_E"].iloc[0], marker="o", color=FLEXIBLE["color"], linestyle="none")
            ax.plot(df["x_E_rigid"].iloc[0], df["y_E_rigid"].iloc[0], marker="o", color=RIGID["color"],
                    markerfacecolor="none", linestyle="none")
            ax.set_aspect("equal", adjustable="box")
            ax.margins(0.04)
            ax.set_xlabel(L.axis_label("$x_E$", "m"))
            ax.set_ylabel(L.axis_label("$y_E$", "m"))
            if many:
                ax.set_title(L.panel_title(key, c, True))
            if error:
                ax2 = axes[b * nrows + 1, col]
                t = df["t"].to_numpy(float)
                ax2.plot(t, df["d_e"].to_numpy(float), color="C2", linestyle="-")
                L.time_axis(ax2, t)
                ax2.set_ylim(bottom=0.0)
                ax2.set_xlabel("t (s)")
                ax2.set_ylabel(L.axis_label("$d_e$", "m"))
        handles = [L.proxy(FLEXIBLE), L.proxy(RIGID),
                   L.proxy({"color": "0.3", "linestyle": "none", "marker": "o"}, label="t = 0")]
        if error:
            handles.append(L.proxy({"color": "C2", "linestyle": "-"}, label="position error $d_e$ (eq. 64)"))
        L.legend(fig, handles)
        L.suptitle(fig, title, "Position of the operating point E", None if many else keys[0])
    return fig


def fig_torque(inverse, force_labels: Sequence[str] | None = None, force_units: Sequence[str] | None = None,
               title: str | None = None, annotate: bool = True) -> Figure:
    """Actuator forces, flexible vs rigid link (single-link Fig. 5, T-R Figs. 13-15).

    Parameters
    ----------
    inverse : DataFrame or mapping
        Inverse table(s) with ``t`` (s), ``tau1..`` and ``tau1_rigid..``; a
        mapping ``{case label: table}`` draws one column per case.
    force_labels, force_units : sequence of str, optional
        One per actuator (e.g. ``[r"$F$", r"$\\tau$"]``, ``["N", "N·m"]``); default
        ``tau_j`` and ``–``.
    title : str, optional
        Figure title (default ``"Actuator forces"``).
    annotate : bool
        Write :math:`\\max_t|\\tau - \\tau^R|` in each panel.

    Returns
    -------
    Figure
        One row per actuator, one column per case (wrapped after three).
    """
    cases = L.as_cases(inverse, "inverse")
    first = next(iter(cases.values()))
    idx = [j for j in L.indexed(first, "tau") if f"tau{j}_rigid" in first.columns]
    if not idx:
        raise ConfigError(f"inverse table: no actuator columns tau1.. with tau1_rigid..; "
                          f"the table has {list(first.columns)}")
    force_labels, force_units = L.labels_for(len(idx), force_labels, force_units, r"\tau", "actuator forces")
    for key, df in cases.items():
        L.require(df, ["t"] + [f"tau{j}" for j in idx] + [f"tau{j}_rigid" for j in idx],
                 f"inverse table {key!r}" if key is not None else "inverse table")
    many = len(cases) > 1
    with style_context():
        fig = new_figure(L.grid_rows(len(cases), len(idx)))
        cells = L.case_grid(fig, len(cases), len(idx))
        for c, (key, df) in enumerate(cases.items()):
            t = df["t"].to_numpy(float)
            col = [row[0] for row in cells[c]]
            for r, (ax, j, lab, unit) in enumerate(zip(col, idx, force_labels, force_units)):
                flex, rig = df[f"tau{j}"].to_numpy(float), df[f"tau{j}_rigid"].to_numpy(float)
                ax.plot(t, flex, **FLEXIBLE)
                ax.plot(t, rig, **RIGID)
                L.time_axis(ax, t)
                ax.set_ylabel(L.axis_label(lab, unit))
                if annotate:
                    ax.text(0.02, 0.96, f"max|Δ| = {np.max(np.abs(flex - rig)):.3g} {unit}",
                            transform=ax.transAxes, ha="left", va="top", fontsize="small",
                            bbox={"boxstyle": "square,pad=0.2", "facecolor": "white", "edgecolor": "none",
                                  "alpha": 0.8})
                if r < len(idx) - 1:
                    ax.sharex(col[-1])
                    ax.tick_params(labelbottom=False)
            col[-1].set_xlabel("t (s)")
            if many:
                col[0].set_title(L.panel_title(key, c, True))
        L.legend(fig, [L.proxy(FLEXIBLE), L.proxy(RIGID)])
        L.suptitle(fig, title, "Actuator forces", None if many else next(iter(cases)))
    return fig



# -- drawing functions of the registry (flexstudy.report.plots.registry) ---------------------------------
def _titled(data, tables) -> dict:
    from .labels import case_title

    gains = dict(tables.get("gains") or {})
    multiline = len(data) > 1
    return {case_title(c, gains, multiline): df for c, df in data.items()}


def _coordinate_labels(data, labels, kind) -> tuple:
    n = len(L.indexed(next(iter(data.values())), "y"))
    lab, units = list(labels["coord_labels"]), list(labels["coord_units"])
    if len(lab) != n:
        raise ConfigError(f"figure kind {kind!r}: the tables have {n} coordinates y1..y{n}; the arm's model "
                          f"labels {len(lab)} ({lab})")
    return lab, units


def draw_periodic(tables, labels, title=None) -> Figure:
    """Figure kind ``periodic``: :func:`fig_periodic` of the cases, one column each."""
    data = dict(tables["periodic"])
    return fig_periodic(_titled(data, tables), *_coordinate_labels(data, labels, "periodic"), title=title)


def draw_transient(tables, labels, title=None) -> Figure:
    """Figure kind ``transient``: :func:`fig_transient` of the cases, one column each."""
    data = dict(tables["transient"])
    return fig_transient(_titled(data, tables), *_coordinate_labels(data, labels, "transient"), title=title)


def draw_tip_path(tables, labels, title=None) -> Figure:
    """Figure kind ``tip_path``: :func:`fig_tip_path` of the cases, one panel each."""
    return fig_tip_path(_titled(dict(tables["inverse"]), tables), title=title)


def draw_torque(tables, labels, title=None) -> Figure:
    """Figure kind ``torque``: :func:`fig_torque` of the cases, one column each."""
    data = dict(tables["inverse"])
    n_act = len([j for j in L.indexed(next(iter(data.values())), "tau")])
    fl, fu = list(labels["force_labels"]), list(labels["force_units"])
    if len(fl) != n_act:
        raise ConfigError(f"figure kind 'torque': the tables have {n_act} actuator columns tau1..; the arm's "
                          f"model names {len(fl)} forces ({fl})")
    return fig_torque(_titled(data, tables), fl, fu, title=title)


def fig_closed_loop_modes(table: pd.DataFrame, title: str | None = None):
    """Three panels against N, one line per study and case: the first free-hub elastic frequency over
    its FE value, :math:`|\\rho|_{\\max}(N) - |\\rho|_{\\max}(1)`, and the slowest elastic multiplier's
    decay rate :math:`\\ln|\\rho_e|/T` (open markers: estimates)."""
    with style_context():
        fig = new_figure(rows=1, height=4.6)
        axes = fig.subplots(1, 3)
        studies = list(dict.fromkeys(table["study"]))
        for (sid, case), sub in table.groupby(["study", "case"], sort=False):
            label = f"{sid}: Ω = {float(sub['omega'].iloc[0]) / np.pi:g}π"
            ls = ("-", "--", ":", "-.")[studies.index(sid) % 4]  # one line style per study
            line = axes[1].plot(sub["n_modes"], sub["rho_max"] - sub["rho_max"].iloc[0], marker="o", ls=ls,
                                label=label)[0]
            est = ~sub["rho_elastic_is_floquet"].astype(bool)
            axes[2].plot(sub["n_modes"], sub["rho_elastic_decay_rate"], color=line.get_color(), marker="o", ls=ls,
                         markevery=list(np.flatnonzero(~est.to_numpy())) or None)
            if est.any():
                axes[2].plot(sub["n_modes"][est], sub["rho_elastic_decay_rate"][est], ls="none", marker="o",
                             mfc="none", color=line.get_color())
        first = table.groupby("study", sort=False)
        for sid, sub in first:
            one = sub[sub["case"] == sub["case"].iloc[0]]
            axes[0].plot(one["n_modes"], one["omega_free_e1"] / one["omega_free_e1_fe"], marker="s", label=sid)
        axes[0].axhline(1.0, color="0.5", lw=0.8)
        axes[0].set_ylabel("first elastic frequency, hub free:\nassumed modes / FE")
        axes[0].legend(fontsize="small")
        axes[1].set_ylabel(r"$|\rho|_{\max}(N) - |\rho|_{\max}(1)$")
        axes[2].set_ylabel(r"slowest elastic $\ln|\rho_e|/T$ (1/s)")
        handles, labels = axes[1].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize="x-small")
        for ax in axes:
            ax.set_xlabel("assumed modes N")
            ax.set_xticks(sorted(table["n_modes"].unique()))
        fig.suptitle(title or "Mode-count convergence with the closed loop's hub (free, with the joint PD)")
    return fig
