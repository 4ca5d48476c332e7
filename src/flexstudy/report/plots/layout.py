"""Helpers shared by the figure families: table checks, axis labels, panel grids, legends and titles."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import matplotlib
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from ...errors import ConfigError

__all__ = ["axis_label", "gain_unit", "time_axis", "plain", "as_cases", "require", "indexed", "labels_for",
           "panel_title", "suptitle", "legend", "proxy", "case_grid", "grid_rows", "quantity_label",
           "MAX_COLS", "DERIVATIVE", "QUANTITY"]

MAX_COLS = 3
DERIVATIVE = {"y": "", "dy": "/s", "ddy": "/s²"}
QUANTITY = {"y": "perturbation", "dy": "velocity", "ddy": "acceleration"}


def axis_label(label: str, unit: str | None) -> str:
    unit = unit if unit not in (None, "", "-") else "–"
    return f"{label} ({unit})"


def gain_unit(name: str, gain_units: Mapping | None) -> str:
    return (gain_units or {}).get(name, "SI")


def time_axis(ax, t) -> None:
    ax.set_xlim(t[0], t[-1])
    ax.xaxis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 2, 2.5, 5, 10]))


def plain(value, _pos=None) -> str:
    return f"{value:g}"


def as_cases(data, name: str) -> dict:
    if isinstance(data, pd.DataFrame):
        return {None: data}
    if isinstance(data, Mapping) and data:
        for k, df in data.items():
            if not isinstance(df, pd.DataFrame):
                raise ConfigError(f"{name}: case {k!r} is a {type(df).__name__}, not a DataFrame")
        return dict(data)
    raise ConfigError(f"{name}: expected a DataFrame or a non-empty mapping case label -> DataFrame")


def require(df: pd.DataFrame, columns, name: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ConfigError(f"{name}: missing column(s) {missing}; the table has {list(df.columns)}")
    if len(df) == 0:
        raise ConfigError(f"{name}: the table is empty")


def indexed(df: pd.DataFrame, prefix: str) -> list:
    pat = re.compile(rf"^{prefix}(\d+)$")
    return sorted(int(m.group(1)) for c in df.columns if (m := pat.match(str(c))))


def labels_for(n: int, labels, units, default: str, what: str) -> tuple:
    labels = list(labels) if labels is not None else [f"${default}_{{{i + 1}}}$" for i in range(n)]
    units = list(units) if units is not None else ["–"] * n
    if len(labels) != n or len(units) != n:
        raise ConfigError(f"{what}: the table has {n} of them but {len(labels)} label(s) and "
                          f"{len(units)} unit(s) were given")
    return labels, units


def panel_title(key, index: int, many: bool) -> str | None:
    if not many:
        return None
    letter = f"({chr(ord('a') + index)})" if index < 26 else f"({index + 1})"
    return letter if key in (None, "") else f"{letter} {key}"


def suptitle(fig: Figure, title: str | None, default: str, case=None) -> None:
    text = default if title is None else title
    if case not in (None, ""):
        text = f"{text}\n{case}" if text else str(case)
    if text:
        fig.suptitle(text)


def legend(fig: Figure, handles: list, ncols: int | None = None) -> None:
    fig.legend(handles=handles, loc="outside lower center", ncols=ncols or len(handles))


def proxy(style: dict, **kw) -> Line2D:
    return Line2D([], [], **{**style, **kw})


def case_grid(fig: Figure, n_cases: int, n_rows: int, n_sub: int = 1, max_cols: int = MAX_COLS,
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


def grid_rows(n_cases: int, n_rows: int, n_sub: int = 1, max_cols: int = MAX_COLS) -> int:
    per_row = max(1, min(n_cases, max_cols // n_sub))
    return n_rows * -(-n_cases // per_row)


def quantity_label(q: str, i: int, label: str, unit: str) -> str:
    if q == "y":
        return axis_label(label, unit)
    dots = {"dy": r"\dot", "ddy": r"\ddot"}[q]
    unit = "1" if unit in (None, "", "-", "–") else unit
    return axis_label(rf"${dots}{{y}}_{{{i}}}$", unit + DERIVATIVE[q])

