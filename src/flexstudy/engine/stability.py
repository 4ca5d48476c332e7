"""Floquet stability of an arm's closed loop: the arm-level entry points of the engine."""

from __future__ import annotations

import numpy as np

from .floquet import FloquetResult, solve_floquet
from .linsys import closed_loop

__all__ = ["floquet", "multipliers", "rho_max"]


def _context(arm, omega, gains):
    g = {k: np.round(np.atleast_1d(v), 6).tolist() for k, v in (gains or {}).items()}
    return f"arm '{arm.name}' at Omega = {omega:.6g} rad/s with gains {g}"


def floquet(arm, omega: float, gains: dict | None = None, steps: int | None = None, method: str | None = None,
            tol: float | None = None, all_multipliers: bool = False) -> FloquetResult:
    """Monodromy matrix, multipliers and diagnostics of the closed loop (single-link eq. 46).

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega`, rad/s; the period is :math:`2\\pi/\\Omega`.
    gains : dict, optional
        ``{"kp1": array (B,), "kd1": array (B,), ...}``; omitted: uncontrolled.
    steps, method, tol : optional
        Override the arm's ``numerics``: by default each gain set gets the steps
        that bring the estimated error of :math:`|\\rho|_{\\max}` below
        ``numerics.tol`` (and at least enough that :math:`h\\rho(P) \\le`
        ``numerics.stiffness_theta``); ``steps`` fixes the count instead.
    all_multipliers : bool
        Every multiplier to relative accuracy by the periodic Schur decomposition of the step
        maps (:func:`flexstudy.engine.floquet.solve_floquet`), for tables that report them all.

    Returns
    -------
    FloquetResult
    """
    sys = closed_loop(arm, omega, gains)
    num = arm.numerics
    return solve_floquet(
        sys,
        min_steps=num["min_steps"],
        method=method or num["method"],
        theta=num["stiffness_theta"],
        tol=num["tol"] if tol is None else tol,
        steps=steps,
        context=lambda: _context(arm, omega, gains),  # formatted only for an error message
        all_multipliers=all_multipliers,
    )


def multipliers(arm, omega: float, gains: dict | None = None, **kw) -> np.ndarray:
    """Floquet multipliers, complex array of shape (B, 2n), sorted by decreasing modulus."""
    return floquet(arm, omega, gains, **kw).multipliers


def rho_max(arm, omega: float, gains: dict | None = None, **kw) -> np.ndarray:
    """:math:`|\\rho|_{\\max}` per gain set, shape (B,)."""
    return floquet(arm, omega, gains, **kw).rho_max
