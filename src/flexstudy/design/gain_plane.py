"""The gain plane of a stability map: the Taguchi path, the marked gain sets and the grid.

A stability map is :math:`|\\rho|_{\\max}` over a grid of two gains ``x``, ``y``
of one case, every other gain at its designed value (:func:`flexstudy.design.maps.stability_map`).
This module chooses that grid so that the figure shows everything worth marking:
the configured ranges, widened by a 5 % margin where the Taguchi design's path,
the designed gains or the paper's gains fall outside them.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping

import numpy as np

from ..errors import ConfigError

__all__ = ["taguchi_path", "widen_range", "map_grid", "gain_map"]


def taguchi_path(levels, x: str = "kp1", y: str = "kd1") -> np.ndarray:
    """Middle level values of two factors per iteration (the design's path in gain space).

    Parameters
    ----------
    levels : DataFrame
        Taguchi levels table of one case (``iteration``, ``factor``, ``level``, ``value``).
    x, y : str
        The two factors.

    Returns
    -------
    ndarray (iterations, 2)

    Raises
    ------
    ConfigError
        If a column or one of the factors is missing.
    """
    missing = [c for c in ("iteration", "factor", "level", "value") if c not in levels.columns]
    if missing or len(levels) == 0:
        raise ConfigError(f"levels table: missing column(s) {missing} or no rows; it has {list(levels.columns)}")
    mid = levels[levels["level"] == 2].pivot_table(index="iteration", columns="factor", values="value")
    for f in (x, y):
        if f not in mid.columns:
            raise ConfigError(f"levels table: no factor {f!r}; it has {list(mid.columns)}")
    return mid[[x, y]].sort_index().to_numpy(float)


def widen_range(rng, values, margin: float = 0.05) -> list:
    """Widen ``[lo, hi]`` to contain ``values`` with a margin of ``margin`` times the span; never below 0.

    Parameters
    ----------
    rng : pair of float
        Configured range (either order).
    values : array_like
        Points that must lie inside.
    margin : float
        Margin beyond the extreme point, as a fraction of the configured span.

    Returns
    -------
    list [lo, hi]
        Unchanged where every value is inside.
    """
    lo, hi = sorted(float(v) for v in rng)
    values = np.asarray(values, dtype=float)
    span = max(hi - lo, 1e-12)
    new_lo = min(lo, values.min() - margin * span) if values.size and values.min() < lo else lo
    new_hi = max(hi, values.max() + margin * span) if values.size and values.max() > hi else hi
    return [max(new_lo, 0.0), new_hi]


def map_grid(spec: Mapping, designed: Mapping, path=None, paper: Mapping | None = None) -> dict:
    """The grid of a stability map.

    Parameters
    ----------
    spec : mapping
        The study's ``stability_map`` block: ``x``, ``y``, ``x_range``, ``y_range``, ``points`` (default 120).
    designed : mapping
        Designed gains of the case, ``{gain: float}``.
    path : array_like (k, 2), optional
        The Taguchi path in the (x, y) plane (:func:`taguchi_path`).
    paper : mapping, optional
        The paper's gains of the case (marked where both x and y are given).

    Returns
    -------
    dict
        ``x``, ``y``, ``x_range``, ``y_range`` (widened), ``xs``, ``ys`` (ndarrays),
        ``points``, ``fixed`` (the other gains at their designed values) and ``widened`` (bool).
    """
    x, y = spec["x"], spec["y"]
    for g in (x, y):
        if g not in designed:
            raise ConfigError(f"stability_map: gain {g!r} is not a gain of the arm {sorted(designed)}")
    points = int(spec.get("points", 120))
    marks = [[float(designed[x]), float(designed[y])]]
    if path is not None and len(path):
        marks += np.asarray(path, dtype=float).tolist()
    paper = dict(paper or {})
    if x in paper and y in paper:
        marks.append([float(paper[x]), float(paper[y])])
    marks = np.asarray(marks, dtype=float)
    x_range = widen_range(spec["x_range"], marks[:, 0])
    y_range = widen_range(spec["y_range"], marks[:, 1])
    return {
        "x": x, "y": y, "points": points, "x_range": x_range, "y_range": y_range,
        "xs": np.linspace(*x_range, points), "ys": np.linspace(*y_range, points),
        "fixed": {g: float(v) for g, v in designed.items() if g not in (x, y)},
        "widened": x_range != sorted(map(float, spec["x_range"])) or y_range != sorted(map(float, spec["y_range"])),
    }


def gain_map(arm, case: Mapping, spec: Mapping, designed: Mapping, levels=None, paper: Mapping | None = None,
             logger: logging.Logger | None = None):
    """:math:`|\\rho|_{\\max}` over the gain plane of one case, with the metadata of its file.

    Parameters
    ----------
    arm : ArmModel
    case : mapping
        Resolved case settings (``case``, ``omega``, ``rho_d``; :func:`flexstudy.config.resolve_study`).
    spec : mapping
        The study's ``stability_map`` block.
    designed : mapping
        Designed gains of the case.
    levels : DataFrame, optional
        Taguchi levels table of the case (its path is kept inside the grid).
    paper : mapping, optional
        The paper's gains of the case.
    logger : logging.Logger, optional

    Returns
    -------
    table : DataFrame
        :func:`flexstudy.design.maps.stability_map` over :func:`map_grid`.
    meta : dict
        JSON-serializable description of the grid and the engine.
    """
    from .maps import stability_map

    log = logger or logging.getLogger("flexstudy")
    path = taguchi_path(levels, spec["x"], spec["y"]) if levels is not None else None
    g = map_grid(spec, designed, path, paper)
    x, y = g["x"], g["y"]
    if g["widened"]:
        log.info("ranges widened from %s x %s to %s x %s to include the Taguchi path and marked gains",
                 list(spec["x_range"]), list(spec["y_range"]), g["x_range"], g["y_range"])
    log.info("arm %s, case %s: Omega = %.10g rad/s, rho_d = %g; %s x %s grid %d x %d, fixed gains %s",
             arm.name, case["case"], case["omega"], case["rho_d"], x, y, g["points"], g["points"], g["fixed"])
    df = stability_map(arm, case["omega"], g["fixed"], x, y, g["xs"], g["ys"], tol=float(spec.get("tol", 1e-7)),
                       logger=log)
    log.info("%d points in %.2f s wall, %.2f s CPU; |rho|max in [%.4g, %.4g], %.1f %% of the grid stable; "
             "largest error estimate %.2e (tol %.1e), largest Liouville residual %.2e", len(df),
             df.attrs.get("seconds", float("nan")), df.attrs.get("cpu_seconds", float("nan")), df["rho_max"].min(),
             df["rho_max"].max(), 100.0 * (df["rho_max"] < 1.0).mean(), df["rho_max_error_estimate"].max(),
             df.attrs["tol"], df["liouville_residual"].max())
    meta = {"arm": arm.name, "case": case["case"], "omega": case["omega"], "rho_d": case["rho_d"], "x": x, "y": y,
            "x_range": g["x_range"], "y_range": g["y_range"], "points": g["points"],
            "configured_x_range": list(spec["x_range"]), "configured_y_range": list(spec["y_range"]),
            "fixed_gains": g["fixed"], "designed_gains": dict(designed), "paper_gains": paper or None}
    for key in ("tol", "method"):
        if key in df.attrs:
            meta[key] = df.attrs[key]
    return df, meta
