"""Figures of the two papers, drawn from the pipeline's tidy tables.

Every function here reads pandas DataFrames only (the Parquet tables the
pipeline writes; nothing is integrated here), draws one kind of figure of the
papers and returns a :class:`matplotlib.figure.Figure`:

=============================  ==================================================
function                       figures
=============================  ==================================================
:func:`fig_mean_snr`           single-link Fig. 2, T-R Fig. 2
:func:`fig_periodic`           single-link Fig. 3, T-R Figs. 7-9
:func:`fig_tip_path`           single-link Fig. 4, T-R Figs. 10-12
:func:`fig_torque`             single-link Fig. 5, T-R Figs. 13-15
:func:`fig_transient`          T-R Figs. 3-6
:func:`fig_taguchi_convergence` convergence of the iterated Taguchi design
:func:`fig_stability_map`      :math:`|\\rho|_{\\max}` over a gain grid
=============================  ==================================================

:func:`make_figure` dispatches the pipeline's figure kinds (``mean_snr``,
``periodic``, ``tip_path``, ``torque``, ``convergence``, ``transient``) to them.

The figures are built with the object-oriented :class:`~matplotlib.figure.Figure`
API (no pyplot state, no GUI backend, safe in Snakemake jobs and threads) inside
the shared style ``flexstudy.mplstyle`` shipped with the package, applied with
:func:`matplotlib.style.context` (the same object as ``plt.style.context``).
The flexible link is always drawn solid in colour ``C0`` and the rigid link
dashed in black (:data:`FLEXIBLE`, :data:`RIGID`).  :func:`save` writes a PNG
byte-identical from run to run.

Coordinate and actuator labels are passed as lists (one entry per column
``y1..yn`` / ``tau1..``), so a new arm works unchanged; :data:`ARM_LABELS`
holds those of the two papers' arms.  :func:`case_label` formats a case
(:math:`\\Omega`, gains) for titles.

>>> from flexstudy import plots                                     # doctest: +SKIP
>>> lab = plots.ARM_LABELS["single_link"]                           # doctest: +SKIP
>>> fig = plots.fig_periodic({plots.case_label(2 * np.pi, gains): periodic_df},
...                          lab["coord_labels"], lab["coord_units"])  # doctest: +SKIP
>>> plots.save(fig, "results/single_link/fig3.png")                 # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import functools
import importlib.resources
import math
import os
import re
import sys
import tempfile
from collections.abc import Mapping, Sequence
from fractions import Fraction
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib import colors as mcolors
from matplotlib import style as mstyle
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, MaxNLocator

from .errors import ConfigError

__all__ = [
    "FLEXIBLE",
    "RIGID",
    "ARM_LABELS",
    "STYLE_FILE",
    "DPI",
    "style_context",
    "arm_labels",
    "case_label",
    "case_label_from_gains",
    "taguchi_path",
    "fig_mean_snr",
    "fig_periodic",
    "fig_tip_path",
    "fig_torque",
    "fig_transient",
    "fig_taguchi_convergence",
    "fig_stability_map",
    "make_figure",
    "save",
]

#: Name of the style file inside the package.
STYLE_FILE = "flexstudy.mplstyle"

#: Resolution of the PNG files written by :func:`save`, dots per inch.
DPI = 150

#: Line style of the flexible link in every figure.
FLEXIBLE = {"color": "C0", "linestyle": "-", "label": "flexible link"}

#: Line style of the rigid link in every figure.
RIGID = {"color": "k", "linestyle": "--", "label": "rigid link"}

#: Axis labels and units of the two papers' arms: coordinates ``y1..yn``
#: (actuated joint perturbations first, then the modal coordinates, whose mode
#: shapes are dimensionless so that :math:`q_e` is in m), actuator forces
#: ``tau1..`` and the SI units of the PD gains (force unit per joint unit).
ARM_LABELS = {
    "single_link": {
        "coord_labels": [r"$y_1 = \Delta q_a$", r"$y_2 = q_e$"],
        "coord_units": ["rad", "m"],
        "force_labels": [r"$\tau$"],
        "force_units": ["N·m"],
        "gain_units": {"kp1": "N·m/rad", "kd1": "N·m·s/rad"},
    },
    "tr_manipulator": {
        "coord_labels": [r"$y_1 = \Delta q_{a1}$", r"$y_2 = \Delta q_{a2}$", r"$y_3 = q_e$"],
        "coord_units": ["m", "rad", "m"],
        "force_labels": [r"$F$", r"$\tau$"],
        "force_units": ["N", "N·m"],
        "gain_units": {"kp1": "N/m", "kp2": "N·m/rad", "kd1": "N·s/m", "kd2": "N·m·s/rad"},
    },
}


def arm_labels(arm_kind: str | None, n_coords: int | None = None) -> dict:
    """Axis labels and units of an arm kind, fitted to its number of coordinates.

    Parameters
    ----------
    arm_kind : str or None
        Model kind (``arm.kind``: ``"single_link"``, ``"tr_manipulator"``); an
        unknown kind gives generic labels :math:`y_i`, :math:`\\tau_j` (unit ``–``).
    n_coords : int, optional
        Number of coordinates ``y1..yn`` of the tables; when it differs from the
        preset (an arm with more modes), the actuated labels are kept and the
        modal coordinates become :math:`q_{e1}, q_{e2}, ...` (m).

    Returns
    -------
    dict
        ``coord_labels``, ``coord_units``, ``force_labels``, ``force_units``
        (None for an unknown kind) and ``gain_units`` (a dict, possibly empty).
    """
    preset = ARM_LABELS.get(arm_kind)
    if preset is None:
        return {"coord_labels": None, "coord_units": None, "force_labels": None, "force_units": None,
                "gain_units": {}}
    out = {k: (dict(v) if isinstance(v, dict) else list(v)) for k, v in preset.items()}
    if n_coords is not None and n_coords != len(out["coord_labels"]):
        na = len(out["force_labels"])
        if n_coords < na:
            raise ConfigError(f"arm kind {arm_kind!r} has {na} actuated coordinates; the tables have {n_coords}")
        out["coord_labels"] = out["coord_labels"][:na] + [rf"$y_{{{na + k + 1}}} = q_{{e{k + 1}}}$"
                                                          for k in range(n_coords - na)]
        out["coord_units"] = out["coord_units"][:na] + ["m"] * (n_coords - na)
    return out


_ROW_HEIGHT = 1.9  # in, per row of panels
_TITLE_HEIGHT = 0.9  # in, suptitle + legend
_MAX_COLS = 3
_DERIVATIVE = {"y": "", "dy": "/s", "ddy": "/s²"}
_QUANTITY = {"y": "perturbation", "dy": "velocity", "ddy": "acceleration"}
_GAIN_RE = re.compile(r"^k([pd])(\d+)$")


# -- style -------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def _style_params() -> dict:
    ref = importlib.resources.files(__package__).joinpath(STYLE_FILE)
    with importlib.resources.as_file(ref) as path:
        return dict(matplotlib.rc_params_from_file(str(path), use_default_template=False))


@contextlib.contextmanager
def style_context():
    """Context manager applying the shared style ``flexstudy.mplstyle``.

    The style file is read once from the installed package with
    :mod:`importlib.resources` and applied with :func:`matplotlib.style.context`
    (``plt.style.context``), so the global rcParams are restored on exit.

    Yields
    ------
    None
    """
    with mstyle.context(dict(_style_params())):
        yield


def _new_figure(rows: int = 1, height: float | None = None) -> Figure:
    width, base = matplotlib.rcParams["figure.figsize"]
    if height is None:
        height = max(0.75 * base, _TITLE_HEIGHT + _ROW_HEIGHT * rows)
    return Figure(figsize=(width, height))


# -- labels ------------------------------------------------------------------
def _axis_label(label: str, unit: str | None) -> str:
    unit = unit if unit not in (None, "", "-") else "–"
    return f"{label} ({unit})"


def _gain_unit(name: str, gain_units: Mapping | None) -> str:
    return (gain_units or {}).get(name, "SI")


def _time_axis(ax, t) -> None:
    ax.set_xlim(t[0], t[-1])
    ax.xaxis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 2, 2.5, 5, 10]))


def _plain(value, _pos=None) -> str:
    return f"{value:g}"


def _factor_label(name: str) -> str:
    m = _GAIN_RE.match(str(name))
    return rf"$k_{{{m.group(1)}{m.group(2)}}}$" if m else str(name)


def _format_omega(omega: float) -> str:
    ratio = float(omega) / math.pi
    frac = Fraction(ratio).limit_denominator(12)
    if frac != 0 and abs(float(frac) - ratio) <= 1e-9 * max(1.0, abs(ratio)):
        num = {1: "", -1: "-"}.get(frac.numerator, str(frac.numerator))
        return f"{num}π" + ("" if frac.denominator == 1 else f"/{frac.denominator}")
    return f"{omega:.4g}"


def case_label(omega: float, gains: Mapping | None = None, rho_d: float | None = None,
               multiline: bool = False, digits: int = 4) -> str:
    """Format a case for a figure or panel title.

    Parameters
    ----------
    omega : float
        :math:`\\Omega`, rad/s; written as a multiple of π when it is one.
    gains : mapping, optional
        ``{"kp1": float, ...}``, written in the given order as :math:`k_{p1}` etc.
    rho_d : float, optional
        Target multiplier :math:`\\rho_d`.
    multiline : bool
        Put the gains on a second line (for narrow panels).
    digits : int
        Significant digits of the gains.

    Returns
    -------
    str
        E.g. ``"Ω = 2π rad/s, $k_{p1}$ = 37.16, $k_{d1}$ = 29.24"``.

    Examples
    --------
    >>> case_label(2 * math.pi, {"kp1": 37.1617, "kd1": 29.241})
    'Ω = 2π rad/s, $k_{p1}$ = 37.16, $k_{d1}$ = 29.24'
    """
    head = f"Ω = {_format_omega(omega)} rad/s"
    if rho_d is not None:
        head += rf", $\rho_d$ = {float(rho_d):g}"
    if not gains:
        return head
    parts = [f"{_factor_label(k)} = {float(v):.{digits}g}" for k, v in gains.items()]
    if multiline and len(parts) > 2:  # two gains a line keeps narrow panel titles inside the panel
        body = "\n".join(", ".join(parts[i:i + 2]) for i in range(0, len(parts), 2))
    else:
        body = ", ".join(parts)
    return head + ("\n" if multiline else ", ") + body


def case_label_from_gains(gains, multiline: bool = False, rho_d: bool = False, digits: int = 4) -> str:
    """:func:`case_label` of a row of the gains table.

    Parameters
    ----------
    gains : DataFrame, Series or mapping
        The gains table (its first row is used) or one row of it: ``omega``,
        the gains ``kp1..``/``kd1..`` and optionally ``rho_d``.
    multiline : bool
        Put the gains on a second line.
    rho_d : bool
        Include :math:`\\rho_d` (if the row has it).
    digits : int
        Significant digits of the gains.

    Returns
    -------
    str
    """
    row = gains.iloc[0] if isinstance(gains, pd.DataFrame) else gains
    row = dict(row)
    if "omega" not in row:
        raise ConfigError(f"gains row has no `omega`; columns are {sorted(row)}")
    g = {k: row[k] for k in row if _GAIN_RE.match(str(k))}
    rd = row.get("rho_d") if rho_d else None
    return case_label(float(row["omega"]), g, rd, multiline=multiline, digits=digits)


# -- table helpers -------------------------------------------------------------
def _as_cases(data, name: str) -> dict:
    if isinstance(data, pd.DataFrame):
        return {None: data}
    if isinstance(data, Mapping) and data:
        for k, df in data.items():
            if not isinstance(df, pd.DataFrame):
                raise ConfigError(f"{name}: case {k!r} is a {type(df).__name__}, not a DataFrame")
        return dict(data)
    raise ConfigError(f"{name}: expected a DataFrame or a non-empty mapping case label -> DataFrame")


def _require(df: pd.DataFrame, columns, name: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ConfigError(f"{name}: missing column(s) {missing}; the table has {list(df.columns)}")
    if len(df) == 0:
        raise ConfigError(f"{name}: the table is empty")


def _indexed(df: pd.DataFrame, prefix: str) -> list:
    pat = re.compile(rf"^{prefix}(\d+)$")
    return sorted(int(m.group(1)) for c in df.columns if (m := pat.match(str(c))))


def _labels(n: int, labels, units, default: str, what: str) -> tuple:
    labels = list(labels) if labels is not None else [f"${default}_{{{i + 1}}}$" for i in range(n)]
    units = list(units) if units is not None else ["–"] * n
    if len(labels) != n or len(units) != n:
        raise ConfigError(f"{what}: the table has {n} of them but {len(labels)} label(s) and "
                          f"{len(units)} unit(s) were given")
    return labels, units


def _panel_title(key, index: int, many: bool) -> str | None:
    if not many:
        return None
    letter = f"({chr(ord('a') + index)})" if index < 26 else f"({index + 1})"
    return letter if key in (None, "") else f"{letter} {key}"


def _suptitle(fig: Figure, title: str | None, default: str, case=None) -> None:
    text = default if title is None else title
    if case not in (None, ""):
        text = f"{text}\n{case}" if text else str(case)
    if text:
        fig.suptitle(text)


def _legend(fig: Figure, handles: list, ncols: int | None = None) -> None:
    fig.legend(handles=handles, loc="outside lower center", ncols=ncols or len(handles))


def _proxy(style: dict, **kw) -> Line2D:
    return Line2D([], [], **{**style, **kw})


def _case_grid(fig: Figure, n_cases: int, n_rows: int, n_sub: int = 1, max_cols: int = _MAX_COLS,
               titles: Sequence | None = None):
    """Axes grid: a block of ``n_rows`` x ``n_sub`` panels per case, blocks side by side (wrapped).

    Returns ``cells`` with ``cells[case][row][sub]`` an Axes.  With ``titles``
    (one per case) and ``n_sub > 1`` each block is a subfigure titled with it.
    """
    per_row = max(1, min(n_cases, max_cols // n_sub))
    blocks = -(-n_cases // per_row)
    if titles is not None and n_sub > 1:
        subs = fig.subfigures(blocks, per_row, squeeze=False)
        cells = []
        for c in range(n_cases):
            sub = subs[divmod(c, per_row)]
            if titles[c]:
                sub.suptitle(titles[c], fontsize=matplotlib.rcParams["axes.titlesize"])
            cells.append([list(row) for row in sub.subplots(n_rows, n_sub, squeeze=False)])
        return cells
    axes = fig.subplots(blocks * n_rows, per_row * n_sub, squeeze=False)
    cells = []
    for c in range(n_cases):
        b, col = divmod(c, per_row)
        cells.append([[axes[b * n_rows + r, col * n_sub + k] for k in range(n_sub)] for r in range(n_rows)])
    for c in range(n_cases, blocks * per_row):  # unused cells of the last block
        b, col = divmod(c, per_row)
        for r in range(n_rows):
            for k in range(n_sub):
                axes[b * n_rows + r, col * n_sub + k].set_visible(False)
    return cells


def _grid_rows(n_cases: int, n_rows: int, n_sub: int = 1, max_cols: int = _MAX_COLS) -> int:
    per_row = max(1, min(n_cases, max_cols // n_sub))
    return n_rows * -(-n_cases // per_row)


def _quantity_label(q: str, i: int, label: str, unit: str) -> str:
    if q == "y":
        return _axis_label(label, unit)
    dots = {"dy": r"\dot", "ddy": r"\ddot"}[q]
    unit = "1" if unit in (None, "", "-", "–") else unit
    return _axis_label(rf"${dots}{{y}}_{{{i}}}$", unit + _DERIVATIVE[q])


# -- figures -------------------------------------------------------------------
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
        ``{factor: unit}`` of the level values (e.g. ``ARM_LABELS[arm]["gain_units"]``);
        default ``"SI"``.

    Returns
    -------
    Figure
    """
    _require(levels, ["iteration", "factor", "level", "value", "mean_snr"], "levels table")
    sel = levels[levels["iteration"] == iteration]
    if sel.empty:
        its = sorted(levels["iteration"].unique().tolist())
        raise ConfigError(f"levels table: no iteration {iteration}; it has iterations {its[0]}..{its[-1]}")
    factors = list(dict.fromkeys(sel["factor"]))
    factor_labels = dict(factor_labels or {})
    with style_context():
        fig = _new_figure(1)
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
            ax.set_xlabel(f"level\nvalue ({_gain_unit(f, gain_units)})")
            ax.set_title(factor_labels.get(f, _factor_label(f)))
        axes[0].set_ylabel("mean SNR (dB)")
        _legend(fig, [_proxy({"color": "C0", "linestyle": "-", "marker": "o"}, label="mean SNR of the level"),
                      _proxy({"color": "C3", "linestyle": "none", "marker": "*"}, markersize=12,
                             markeredgecolor="k", markeredgewidth=0.6, label="chosen level (largest SNR)"),
                      _proxy({"color": "0.5", "linestyle": ":"}, label="grand mean of the 9 trials")])
        _suptitle(fig, title, f"Mean SNR per level, iteration {iteration}", case)
    return fig


def _coordinate_figure(cases: dict, quantities: Sequence[str], labels, units, title, default_title,
                       legend_label: str, overlay: bool, table: str) -> Figure:
    first = next(iter(cases.values()))
    idx = _indexed(first, "y")
    if not idx:
        raise ConfigError(f"{table}: no coordinate columns y1..yn; the table has {list(first.columns)}")
    labels, units = _labels(len(idx), labels, units, "y", f"{table} coordinates")
    for key, df in cases.items():
        cols = ["t"] + [f"{q}{i}" for q in quantities for i in idx]
        _require(df, cols, f"{table} {key!r}" if key is not None else table)
    coords = list(zip(idx, labels, units))
    many = len(cases) > 1
    single_key = None if many else next(iter(cases))
    with style_context():
        if overlay:
            rows = [(q, i, lab, unit) for q in quantities for i, lab, unit in coords]
            fig = _new_figure(len(rows))
            axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
            handles = []
            for c, (key, df) in enumerate(cases.items()):
                t = df["t"].to_numpy(float)
                phase = (t - t[0]) / (t[-1] - t[0])
                style = FLEXIBLE if not many else {"color": f"C{c % 10}", "linestyle": "-"}
                name = key if key not in (None, "") else legend_label
                for ax, (q, i, lab, unit) in zip(axes, rows):
                    ax.plot(phase, df[f"{q}{i}"].to_numpy(float), **{**style, "label": None})
                handles.append(_proxy(style, label=name))
            for ax, (q, i, lab, unit) in zip(axes, rows):
                ax.set_ylabel(_quantity_label(q, i, lab, unit))
            axes[-1].set_xlabel("t / T (–)")
            axes[-1].set_xlim(0.0, 1.0)
            _legend(fig, handles, ncols=min(len(handles), 3))
        else:
            nq = len(quantities)
            fig = _new_figure(_grid_rows(len(cases), len(coords), nq))
            heads = [_panel_title(key, c, many) for c, key in enumerate(cases)]
            cells = _case_grid(fig, len(cases), len(coords), nq, titles=heads if many else None)
            for c, (key, df) in enumerate(cases.items()):
                t = df["t"].to_numpy(float)
                block = cells[c]
                for k, q in enumerate(quantities):
                    bottom = block[-1][k]
                    for r, (i, lab, unit) in enumerate(coords):
                        ax = block[r][k]
                        ax.plot(t, df[f"{q}{i}"].to_numpy(float), **{**FLEXIBLE, "label": None})
                        ax.set_ylabel(_quantity_label(q, i, lab, unit))
                        _time_axis(ax, t)
                        if r < len(coords) - 1:
                            ax.sharex(bottom)
                            ax.tick_params(labelbottom=False)
                    bottom.set_xlabel("t (s)")
                    head = _QUANTITY[q] if nq > 1 else heads[c]
                    if head:
                        block[0][k].set_title(head)
            _legend(fig, [_proxy(FLEXIBLE, label=legend_label)])
        _suptitle(fig, title, default_title, single_key)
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
        One per coordinate ``y1..yn`` (e.g. ``ARM_LABELS[arm]["coord_labels"]``);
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
    if quantity not in _DERIVATIVE:
        raise ConfigError(f"`quantity` must be one of {sorted(_DERIVATIVE)}; got {quantity!r}")
    if layout not in ("grid", "overlay"):
        raise ConfigError(f"`layout` must be 'grid' or 'overlay'; got {layout!r}")
    return _coordinate_figure(_as_cases(periodic, "periodic"), [quantity], coord_labels, coord_units, title,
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
    return _coordinate_figure(_as_cases(transient, "transient"), quantities, coord_labels, coord_units, title,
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
    cases = _as_cases(inverse, "inverse")
    cols = ["x_E", "y_E", "x_E_rigid", "y_E_rigid"] + (["t", "d_e"] if error else [])
    for key, df in cases.items():
        _require(df, cols, f"inverse table {key!r}" if key is not None else "inverse table")
    many = len(cases) > 1
    keys = list(cases)
    nrows = 2 if error else 1
    with style_context():
        width = matplotlib.rcParams["figure.figsize"][0]
        ncols = int(ncols or min(len(cases), _MAX_COLS))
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
        height = _TITLE_HEIGHT + sum(ratios)
        fig = _new_figure(height=height)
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
            ax.set_xlabel(_axis_label("$x_E$", "m"))
            ax.set_ylabel(_axis_label("$y_E$", "m"))
            if many:
                ax.set_title(_panel_title(key, c, True))
            if error:
                ax2 = axes[b * nrows + 1, col]
                t = df["t"].to_numpy(float)
                ax2.plot(t, df["d_e"].to_numpy(float), color="C2", linestyle="-")
                _time_axis(ax2, t)
                ax2.set_ylim(bottom=0.0)
                ax2.set_xlabel("t (s)")
                ax2.set_ylabel(_axis_label("$d_e$", "m"))
        handles = [_proxy(FLEXIBLE), _proxy(RIGID),
                   _proxy({"color": "0.3", "linestyle": "none", "marker": "o"}, label="t = 0")]
        if error:
            handles.append(_proxy({"color": "C2", "linestyle": "-"}, label="position error $d_e$ (eq. 64)"))
        _legend(fig, handles)
        _suptitle(fig, title, "Position of the operating point E", None if many else keys[0])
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
    cases = _as_cases(inverse, "inverse")
    first = next(iter(cases.values()))
    idx = [j for j in _indexed(first, "tau") if f"tau{j}_rigid" in first.columns]
    if not idx:
        raise ConfigError(f"inverse table: no actuator columns tau1.. with tau1_rigid..; "
                          f"the table has {list(first.columns)}")
    force_labels, force_units = _labels(len(idx), force_labels, force_units, r"\tau", "actuator forces")
    for key, df in cases.items():
        _require(df, ["t"] + [f"tau{j}" for j in idx] + [f"tau{j}_rigid" for j in idx],
                 f"inverse table {key!r}" if key is not None else "inverse table")
    many = len(cases) > 1
    with style_context():
        fig = _new_figure(_grid_rows(len(cases), len(idx)))
        cells = _case_grid(fig, len(cases), len(idx))
        for c, (key, df) in enumerate(cases.items()):
            t = df["t"].to_numpy(float)
            col = [row[0] for row in cells[c]]
            for r, (ax, j, lab, unit) in enumerate(zip(col, idx, force_labels, force_units)):
                flex, rig = df[f"tau{j}"].to_numpy(float), df[f"tau{j}_rigid"].to_numpy(float)
                ax.plot(t, flex, **FLEXIBLE)
                ax.plot(t, rig, **RIGID)
                _time_axis(ax, t)
                ax.set_ylabel(_axis_label(lab, unit))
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
                col[0].set_title(_panel_title(key, c, True))
        _legend(fig, [_proxy(FLEXIBLE), _proxy(RIGID)])
        _suptitle(fig, title, "Actuator forces", None if many else next(iter(cases)))
    return fig


def _best_trials(trials: pd.DataFrame, rho_d: float, name: str) -> pd.DataFrame:
    _require(trials, ["iteration", "rho_max"], name)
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
    tcases = _as_cases(trials, "trials")
    keys = list(tcases)
    lcases = _as_cases(levels, "levels") if levels is not None else {}
    if lcases and set(lcases) != set(keys):
        raise ConfigError(f"levels cases {sorted(map(str, lcases))} differ from trials cases {sorted(map(str, keys))}")
    rd = {k: float(rho_d[k] if isinstance(rho_d, Mapping) else rho_d) for k in keys}
    factors = []
    for k, lv in lcases.items():
        _require(lv, ["iteration", "factor", "level", "value"], f"levels table {k!r}")
        factors += [f for f in dict.fromkeys(lv["factor"]) if f not in factors]
    factor_labels = dict(factor_labels or {})
    paper_gains = dict(paper_gains or {})
    designed_gains = dict(designed_gains or {})
    many = len(keys) > 1
    nrows = 1 + -(-len(factors) // 2)
    tiny = 1e-16
    with style_context():
        fig = _new_figure(nrows)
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
            handles.append(_proxy({"color": colour, "linestyle": "-", "marker": "."},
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
            lab = factor_labels.get(f, _factor_label(f))
            a.set_ylabel(_axis_label(lab, _gain_unit(f, gain_units)))
            a.set_title(f"({chr(ord('c') + n)}) middle level of {lab}")
            vals = np.array([float(v) for line in a.get_lines() for v in np.atleast_1d(line.get_ydata())])
            if vals.size and np.all(vals > 0) and vals.max() / vals.min() > 20:
                a.set_yscale("log")
                a.yaxis.set_major_formatter(FuncFormatter(_plain))
                if math.floor(math.log10(vals.min())) == math.floor(math.log10(vals.max())):
                    a.yaxis.set_minor_formatter(FuncFormatter(_plain))  # no decade tick in range
        for a in axes[1:].ravel()[len(factors):]:
            a.set_visible(False)
        for col in range(2):
            visible = [axes[r, col] for r in range(nrows) if axes[r, col].get_visible()]
            visible[-1].set_xlabel("iteration (–)")
            visible[-1].xaxis.set_major_locator(MaxNLocator(integer=True))
            visible[-1].tick_params(labelbottom=True)
        handles.append(_proxy({"color": "0.3", "linestyle": ":"}, label=r"target $\rho_d$"
                              + (" / paper's gains" if paper_gains else "")))
        if designed_gains and factors:
            handles.append(_proxy({"color": "0.6", "linestyle": "none", "marker": "D"}, markeredgecolor="k",
                                  markersize=5, label="designed gains"))
        _legend(fig, handles, ncols=min(len(handles), 3))
        _suptitle(fig, title, "Convergence of the Taguchi design")
    return fig


def taguchi_path(levels: pd.DataFrame, x: str = "kp1", y: str = "kd1") -> np.ndarray:
    """Middle level values of two factors per iteration (the design's path in gain space).

    Parameters
    ----------
    levels : DataFrame
        Taguchi levels table of one case.
    x, y : str
        The two factors.

    Returns
    -------
    ndarray (iterations, 2)
    """
    _require(levels, ["iteration", "factor", "level", "value"], "levels table")
    mid = levels[levels["level"] == 2].pivot_table(index="iteration", columns="factor", values="value")
    for f in (x, y):
        if f not in mid.columns:
            raise ConfigError(f"levels table: no factor {f!r}; it has {list(mid.columns)}")
    return mid[[x, y]].sort_index().to_numpy(float)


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
    _require(map_df, [x, y, value], "stability map table")
    if not 0 < vmin < 1 < vmax:
        raise ConfigError(f"need 0 < vmin < 1 < vmax; got vmin={vmin!r}, vmax={vmax!r}")
    grid = map_df.pivot_table(index=y, columns=x, values=value, aggfunc="mean").sort_index().sort_index(axis=1)
    xs, ys = grid.columns.to_numpy(float), grid.index.to_numpy(float)
    z = np.ma.masked_invalid(grid.to_numpy(float))
    with np.errstate(divide="ignore", invalid="ignore"):
        logz = np.ma.masked_invalid(np.log10(np.clip(z.filled(np.nan), vmin, vmax)))
    with style_context():
        fig = _new_figure(height=matplotlib.rcParams["figure.figsize"][1] * 1.25)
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
            handles.append(_proxy({"color": "k", "linestyle": "-"}, linewidth=1.6,
                                  label=r"$|\rho|_{\max} = 1$ (stability boundary)"))
            if rho_d is not None:
                ax.contour(xs, ys, z, levels=[float(rho_d)], colors="0.15", linewidths=1.2, linestyles="--")
                handles.append(_proxy({"color": "0.15", "linestyle": "--"},
                                      label=rf"$|\rho|_{{\max}} = \rho_d$ = {float(rho_d):g}"))
        if path is not None:
            p = path[["x", "y"]].to_numpy(float) if isinstance(path, pd.DataFrame) else np.asarray(path, float)
            ax.plot(p[:, 0], p[:, 1], color="C2", marker=".", markersize=4, linestyle="-", linewidth=1.0)
            ax.plot(p[0, 0], p[0, 1], color="C2", marker="o", linestyle="none", markeredgecolor="k")
            handles.append(_proxy({"color": "C2", "linestyle": "-", "marker": "."},
                                  label="Taguchi middle levels (○ start)"))
        for m, (lab, (px, py)) in enumerate((marks or {}).items()):
            style = {"marker": "*^DsPX"[m % 6], "color": ["gold", "C4", "C8", "C9", "C6", "C5"][m % 6],
                     "markeredgecolor": "k", "markersize": 13 if m == 0 else 9, "linestyle": "none"}
            ax.plot([px], [py], **style)
            handles.append(_proxy(style, label=lab))
        ax.set_xlim(xs.min(), xs.max())
        ax.set_ylim(ys.min(), ys.max())
        ax.grid(False)
        ax.set_xlabel(_axis_label(_factor_label(x), _gain_unit(x, gain_units)))
        ax.set_ylabel(_axis_label(_factor_label(y), _gain_unit(y, gain_units)))
        if not handles:
            handles.append(_proxy({"color": "none", "linestyle": "none", "marker": "s",
                                   "markerfacecolor": "none"}, label=r"grid of $|\rho|_{\max}$"))
        _legend(fig, handles, ncols=min(len(handles), 2))
        _suptitle(fig, title, "Largest Floquet multiplier modulus", case)
    return fig


# -- pipeline dispatch -----------------------------------------------------------
_CASE_ID = re.compile(r"^(\d+)pi$")


def _case_title(case_id, gains_tables: Mapping, multiline: bool) -> str:
    g = gains_tables.get(case_id)
    if g is not None and len(g) and "omega" in g.columns:
        return case_label_from_gains(g, multiline=multiline)
    m = _CASE_ID.match(str(case_id))
    return case_label(int(m.group(1)) * math.pi) if m else str(case_id)


def make_figure(kind: str, arm_kind: str | None, tables: Mapping, title: str | None = None) -> Figure:
    """Draw one figure of the pipeline from its stage tables.

    Parameters
    ----------
    kind : {"mean_snr", "periodic", "tip_path", "torque", "convergence", "transient"}
        Figure kind of the study configuration.
    arm_kind : str or None
        Model kind of the study's arm (``arm.kind``), for the labels (:func:`arm_labels`).
    tables : mapping
        ``{stage: {case id: DataFrame}}`` with the stages the kind reads:
        ``taguchi_levels`` (mean_snr); ``periodic``; ``inverse`` (tip_path,
        torque); ``taguchi_levels``, ``taguchi`` and ``gains`` (convergence);
        ``transient`` (transient).  A ``gains`` stage, where present, puts the
        gains in the case labels (and :math:`\\rho_d` in the convergence figure);
        otherwise a case id ``<k>pi`` is labelled :math:`\\Omega = k\\pi` rad/s.
    title : str, optional
        Figure title (e.g. the caption of the configuration).

    Returns
    -------
    Figure
    """
    def stage(name):
        if name not in tables or not tables[name]:
            raise ConfigError(f"figure kind {kind!r} needs the `{name}` tables; got stages {sorted(tables)}")
        return dict(tables[name])

    gains = dict(tables.get("gains") or {})
    if kind == "mean_snr":
        levels = stage("taguchi_levels")
        if len(levels) != 1:
            raise ConfigError(f"figure kind 'mean_snr' draws one case; got {list(levels)}")
        (cid, df), = levels.items()
        lab = arm_labels(arm_kind)
        g = gains.get(cid)
        rho = float(g["rho_d"].iloc[0]) if g is not None and "rho_d" in g else None
        m = _CASE_ID.match(str(cid))
        case = case_label(int(m.group(1)) * math.pi, rho_d=rho) if m else str(cid)
        return fig_mean_snr(df, iteration=1, title=title, case=case, gain_units=lab["gain_units"])
    if kind in ("periodic", "transient"):
        data = stage(kind)
        n = len(_indexed(next(iter(data.values())), "y"))
        lab = arm_labels(arm_kind, n)
        multiline = len(data) > 1
        cases = {_case_title(c, gains, multiline): df for c, df in data.items()}
        fn = fig_periodic if kind == "periodic" else fig_transient
        return fn(cases, lab["coord_labels"], lab["coord_units"], title=title)
    if kind in ("tip_path", "torque"):
        data = stage("inverse")
        multiline = len(data) > 1
        cases = {_case_title(c, gains, multiline): df for c, df in data.items()}
        if kind == "tip_path":
            return fig_tip_path(cases, title=title)
        lab = arm_labels(arm_kind)
        n_act = len(_indexed(next(iter(data.values())), "tau"))
        fl, fu = lab["force_labels"], lab["force_units"]
        if fl is not None and len(fl) != n_act:
            fl = fu = None
        return fig_torque(cases, fl, fu, title=title)
    if kind == "convergence":
        trials, levels = stage("taguchi"), stage("taguchi_levels")
        gtab = stage("gains")
        lab = arm_labels(arm_kind)
        names = {c: _case_title(c, {}, False) for c in trials}
        rho_d = {names[c]: float(gtab[c]["rho_d"].iloc[0]) for c in trials}
        designed = {names[c]: {k: float(gtab[c][k].iloc[0]) for k in gtab[c].columns if _GAIN_RE.match(str(k))}
                    for c in trials}
        return fig_taguchi_convergence({names[c]: trials[c] for c in trials}, rho_d,
                                       {names[c]: levels[c] for c in trials}, title=title,
                                       gain_units=lab["gain_units"], designed_gains=designed)
    raise ConfigError(f"unknown figure kind {kind!r}; expected one of mean_snr, periodic, tip_path, torque, "
                      "convergence, transient")


# -- output ----------------------------------------------------------------------
def save(fig: Figure, path, dpi: int = DPI) -> Path:
    """Write ``fig`` as a PNG, deterministically and atomically, and close it.

    The PNG carries no software or time stamp (``metadata={"Software": None}``),
    is rendered at a fixed ``dpi`` with the fixed figure size of the style
    (``bbox`` standard, not tight), under the shared style, and is written to a
    temporary name in the target folder and renamed; two calls on equal figures
    give byte-identical files.

    Parameters
    ----------
    fig : Figure
    path : str or Path
        Output file; parent folders are created.
    dpi : int
        Dots per inch (default :data:`DPI`).

    Returns
    -------
    Path
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh, style_context():
            fig.savefig(fh, format="png", dpi=dpi, metadata={"Software": None})
        os.chmod(tmp, 0o644)  # mkstemp creates 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        pyplot = sys.modules.get("matplotlib.pyplot")
        if pyplot is not None:
            pyplot.close(fig)
    return path
