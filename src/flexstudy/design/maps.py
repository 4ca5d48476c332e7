"""Where in the gain plane is the arm stable?  Stability maps and Floquet sweeps over Omega.

:func:`stability_map`
    :math:`|\\rho|_{\\max}` of the closed loop on a grid of two gains (the
    other gains fixed, e.g. at their designed values), as a tidy table.
:func:`omega_sweep`
    :math:`|\\rho|_{\\max}` of the uncontrolled and of designed closed loops
    versus the excitation frequency :math:`\\Omega` (the parametric-resonance
    tongues of the uncontrolled arm).

Both call the one Floquet engine (:func:`flexstudy.engine.stability.floquet`, i.e.
:func:`flexstudy.engine.floquet.solve_floquet`) with the whole grid or the
controllers as the batch, at their own requested accuracy ``tol`` (1e-7 by
default: a map or a sweep does not need the 1e-10 of a design).  The engine
caches the gain-free part of :math:`P(t)` and the gain derivatives, balances
the system and chunks the batch to the processor cache, so a 120 x 120 map is
one call; every row carries the engine's error estimate, step count and
Liouville residual.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping

import numpy as np
import pandas as pd

from ..errors import ConfigError
from ..engine.stability import floquet

__all__ = ["stability_map", "omega_sweep", "DEFAULT_TOL"]

log = logging.getLogger(__name__)

#: Default requested accuracy of |rho|max in maps and sweeps.
DEFAULT_TOL = 1e-7


def _grid_values(values, name):
    v = np.asarray(values, dtype=float).ravel()
    if v.size < 1 or not np.all(np.isfinite(v)):
        raise ConfigError(f"`{name}` must be a non-empty array of finite gain values; got {values!r}")
    return v


def stability_map(arm, omega: float, base_gains: Mapping | None, x: str, y: str, x_values, y_values,
                  *, tol: float = DEFAULT_TOL, steps: int | None = None, method: str | None = None,
                  logger: logging.Logger | None = None) -> pd.DataFrame:
    """:math:`|\\rho|_{\\max}` of the closed loop on a grid of two gains.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega`, rad/s.
    base_gains : mapping or None
        ``{gain: float}`` values of the gains that are not mapped (e.g. the
        designed ``kp2``, ``kd2`` of the T-R arm); gains missing here are 0.
        Entries for ``x`` and ``y`` are ignored.
    x, y : str
        The two mapped gains (names of ``arm.gain_names``), e.g. ``"kp1"``, ``"kd1"``.
    x_values, y_values : array_like
        Grid values of ``x`` and ``y`` (SI units, e.g. N m/rad and N m s/rad).
    tol : float
        Requested absolute accuracy of every :math:`|\\rho|_{\\max}` (default 1e-7).
    steps : int, optional
        Fixed Magnus steps per period for every gain set instead.
    method : str, optional
        Default: ``arm.numerics["method"]``.
    logger : logging.Logger, optional
        Receives a summary line.

    Returns
    -------
    DataFrame
        One row per grid point (``x`` varying fastest): the columns ``x`` and
        ``y`` (gain values), the fixed gains, ``rho_max`` (–),
        ``rho_max_error_estimate`` (–), ``liouville_residual`` (–) and ``steps``
        (Magnus steps per period).  ``df.attrs`` holds ``omega``, ``tol``,
        ``method``, ``seconds`` (wall time) and ``cpu_seconds`` (process CPU time).

    Raises
    ------
    ConfigError
        For unknown gain names, ``x == y``, empty or non-finite grids, a bad ``tol``.
    NumericalError
        If a state matrix or monodromy matrix is not finite.
    """
    logger = logger or log
    names = list(arm.gain_names)
    for g in (x, y):
        if g not in names:
            raise ConfigError(f"mapped gain {g!r} is not a gain of arm '{arm.name}' {names}")
    if x == y:
        raise ConfigError(f"the two mapped gains must differ; got x = y = {x!r}")
    if not np.isfinite(omega) or omega <= 0:
        raise ConfigError(f"`omega` must be a finite number > 0 rad/s; got {omega!r}")
    base = {g: float((base_gains or {}).get(g, 0.0)) for g in names if g not in (x, y)}
    extra = [g for g in (base_gains or {}) if g not in names]
    if extra:
        raise ConfigError(f"base gains {extra} are not gains of arm '{arm.name}' {names}")
    xv, yv = _grid_values(x_values, "x_values"), _grid_values(y_values, "y_values")
    gx, gy = np.meshgrid(xv, yv, indexing="xy")
    g = np.stack([gx.ravel(), gy.ravel()], axis=-1)  # (N, 2), x fastest
    npts = g.shape[0]
    method = method or arm.numerics["method"]
    gains = {x: g[:, 0], y: g[:, 1]}
    gains.update({k: np.full(npts, v) for k, v in base.items()})
    t0, c0 = time.perf_counter(), time.process_time()
    r = floquet(arm, omega, gains, steps=steps, method=method, tol=tol)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    cols = {x: g[:, 0], y: g[:, 1]}
    cols.update({k: np.full(npts, v) for k, v in base.items()})
    cols.update(rho_max=r.rho_max, rho_max_error_estimate=r.error_estimate,
                liouville_residual=r.liouville_residual, steps=r.steps_used.astype(np.int64))
    df = pd.DataFrame(cols)
    df.attrs.update(omega=float(omega), tol=float(tol), method=method, seconds=seconds, cpu_seconds=cpu)
    logger.info("stability map at Omega = %.6g rad/s: %d x %d points in %.2f s wall, %.2f s CPU "
                "(tol %.1e, steps %d-%d, largest error estimate %.1e)", omega, xv.size, yv.size, seconds, cpu,
                tol, r.steps_used.min(), r.steps_used.max(), np.nanmax(r.error_estimate))
    return df


def _controllers(gains) -> list:
    """Normalise the ``gains`` argument of :func:`omega_sweep` to [(controller, case, gains or None)]."""
    if gains is None:
        return []
    if not isinstance(gains, Mapping):
        raise ConfigError(f"`gains` must be a mapping of gains or of cases to gains; got {type(gains).__name__}")
    if gains and all(isinstance(v, Mapping) or v is None for v in gains.values()):
        return [("designed" if v is not None else "none", str(k), v) for k, v in gains.items()]
    return [("designed", None, gains)]


def omega_sweep(arm, omegas, gains=None, uncontrolled: bool = True, *, tol: float = DEFAULT_TOL,
                steps: int | None = None, method: str | None = None,
                logger: logging.Logger | None = None) -> pd.DataFrame:
    """:math:`|\\rho|_{\\max}` versus :math:`\\Omega` for the uncontrolled and designed closed loops.

    One :func:`flexstudy.engine.stability.floquet` call per :math:`\\Omega`, the
    controllers forming the batch, so every value equals
    :func:`flexstudy.rho_max` of that controller at that :math:`\\Omega`.

    Parameters
    ----------
    arm : ArmModel
    omegas : array_like
        Excitation frequencies, rad/s (> 0).
    gains : mapping, optional
        Either one gain set ``{"kp1": float, ...}`` (controller ``"designed"``)
        or ``{case: gain set}`` (one ``"designed"`` controller per case, e.g.
        the designed gains of every Omega case of a study).
    uncontrolled : bool
        Include the uncontrolled arm (all gains zero, controller ``"none"``).
    tol : float
        Requested absolute accuracy of every :math:`|\\rho|_{\\max}` (default 1e-7).
    steps, method : optional
        Passed to :func:`flexstudy.engine.stability.floquet`.
    logger : logging.Logger, optional

    Returns
    -------
    DataFrame
        omega (rad/s), omega_over_pi (–), controller (``"none"``/``"designed"``),
        case (the case of the designed gains, null for ``"none"`` or a single
        gain set), the gains, rho_max (–), rho_max_error_estimate (–),
        liouville_residual (–), steps.

    Raises
    ------
    ConfigError
        For an empty or non-positive ``omegas``, no controller at all, or unknown gains.
    """
    logger = logger or log
    om = np.asarray(omegas, dtype=float).ravel()
    if om.size < 1 or not np.all(np.isfinite(om)) or np.any(om <= 0):
        raise ConfigError(f"`omegas` must be a non-empty array of finite frequencies > 0 rad/s; got {omegas!r}")
    names = list(arm.gain_names)
    ctrl = ([("none", None, None)] if uncontrolled else []) + _controllers(gains)
    if not ctrl:
        raise ConfigError("omega_sweep needs at least one controller (uncontrolled=True or some gains)")
    table = np.zeros((len(ctrl), len(names)))
    for i, (_, case, gs) in enumerate(ctrl):
        if gs is None:
            continue
        missing = [g for g in names if g not in gs]
        extra = [g for g in gs if g not in names]
        if missing or extra:
            raise ConfigError(f"controller {case or 'designed'!r}: gains must be exactly {names}; "
                              f"missing {missing}, unexpected {extra}")
        table[i] = [float(gs[g]) for g in names]
    batch = {g: table[:, j] for j, g in enumerate(names)}
    t0 = time.perf_counter()
    results = [floquet(arm, float(w), batch, steps=steps, method=method, tol=tol) for w in om]
    k = len(ctrl)
    df = pd.DataFrame({
        "omega": np.repeat(om, k),
        "omega_over_pi": np.repeat(om / np.pi, k),
        "controller": [c[0] for c in ctrl] * om.size,
        "case": pd.array([c[1] for c in ctrl] * om.size, dtype="string"),
        **{g: np.tile(table[:, j], om.size) for j, g in enumerate(names)},
        "rho_max": np.concatenate([r.rho_max for r in results]),
        "rho_max_error_estimate": np.concatenate([r.error_estimate for r in results]),
        "liouville_residual": np.concatenate([r.liouville_residual for r in results]),
        "steps": np.concatenate([r.steps_used for r in results]).astype(np.int64),
    })
    df.attrs.update(seconds=time.perf_counter() - t0, tol=float(tol))
    logger.info("omega sweep: %d frequencies x %d controllers in %.2f s", om.size, len(ctrl), df.attrs["seconds"])
    return df
