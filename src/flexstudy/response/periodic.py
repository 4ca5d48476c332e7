"""Periodic response of the forced closed loop and transient response of the homogeneous one.

The forced system :math:`\\dot x = P(t)x + f(t)` (single-link eq. 43/56, T-R eq. 17/33)
has a unique T-periodic solution when every Floquet multiplier lies inside the
unit circle.  It is computed with the Floquet engine's kernel (:func:`flexstudy.engine.floquet.propagators`) applied to the
augmented homogeneous system :math:`[x; 1]' = [[P, f], [0, 0]][x; 1]`, whose
monodromy is :math:`[[\\Phi, x_p(T)], [0, 1]]`; then
:math:`x(0) = (I - \\Phi)^{-1}x_p(T)` and the solution is propagated to every
output point with ``substeps`` Magnus steps in between (the output points are
exact propagation results, not interpolants, so velocities keep the accuracy of
the states even with the elastic mode near 700 rad/s).

The solve for x(0) amplifies the engine's error in :math:`\\Phi` and :math:`x_p(T)` by
:math:`\\mathrm{cond}(I - \\Phi) \\ge \\max_i|1 - \\rho_i| / \\min_i|1 - \\rho_i|`, which grows
without bound as a multiplier approaches 1; it is reported with every response
(``condition_number``), warned about above ``CONDITION_WARN`` and refused above
``CONDITION_MAX``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, FlexStudyError, NumericalError, UnstableError
from ..engine.floquet import FunctionSystem, propagators, required_steps, tree_product
from ..engine.linsys import closed_loop
from ..engine.stability import floquet
from ..validity import COLUMNS, RESPONSE_DEFAULTS, as_row, resolve_thresholds, stiffness_history, validity_measures

__all__ = ["PeriodicResponse", "periodic_response", "transient_response", "single_gain_set", "with_validity",
           "CONDITION_WARN", "CONDITION_MAX"]

_LOG = logging.getLogger("flexstudy.response.periodic")

#: cond(I - Phi) above which the periodic solution is reported as ill-conditioned (a warning):
#: x(0) = (I - Phi)^{-1} x_p(T) then amplifies the ~1e-10 relative error of Phi and x_p(T) of
#: the Magnus engine to ~1e-4 or more
CONDITION_WARN = 1e6
#: cond(I - Phi) above which no periodic solution is returned (NumericalError): an error of
#: 1e-10 in Phi becomes an error of order 1 in x(0)
CONDITION_MAX = 1e10


def single_gain_set(gains: dict, where: str) -> dict:
    """The gains of one gain set as ``{name: array of shape (1,)}``.

    Parameters
    ----------
    gains : dict
        ``{"kp1": float or 1-element array, ...}``.
    where : str
        The calling function, for the message.

    Raises
    ------
    ConfigError
        If a gain holds more than one value (a batch of gain sets) or is not finite.
    """
    out = {}
    for k, v in gains.items():
        a = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        if a.size != 1:
            raise ConfigError(f"{where}: gain `{k}` must be one value (one gain set); got {a.size} values "
                              f"{a.tolist()}")
        if not np.isfinite(a[0]):
            raise ConfigError(f"{where}: gain `{k}` must be finite; got {a[0]!r}")
        out[k] = a
    return out


@dataclass
class PeriodicResponse:
    """Periodic solution on a uniform grid over [0, T] inclusive.

    Attributes
    ----------
    t : ndarray (nt,)
        s.
    y, dy, ddy : ndarray (nt, n)
        Perturbations :math:`y`, :math:`\\dot y`, :math:`\\ddot y` (SI units of each coordinate).
    periodicity_residual : float
        :math:`\\|x(T) - x(0)\\|_\\infty`.
    relative_periodicity_residual : float
        The same divided by :math:`\\max|x|`.
    rho_max : float
        :math:`|\\rho|_{\\max}` of the homogeneous closed loop.
    steps : int
        Magnus steps per period used.
    condition_number : float
        2-norm condition number of :math:`I - \\Phi` in :math:`x(0) = (I - \\Phi)^{-1}x_p(T)`;
        it grows like :math:`1/(1 - |\\rho|_{\\max})` or faster as a multiplier approaches 1.
    ill_conditioned : bool
        ``condition_number > CONDITION_WARN``: the periodic solution is less accurate than
        the engine (a warning is logged).
    """

    t: np.ndarray
    y: np.ndarray
    dy: np.ndarray
    ddy: np.ndarray
    periodicity_residual: float
    relative_periodicity_residual: float
    rho_max: float
    steps: int
    condition_number: float = float("nan")
    ill_conditioned: bool = False


def _grid_propagators(Pfun, duration: float, intervals: int, substeps: int, method: str):
    """Propagators of the ``intervals`` output intervals of [0, duration] (the engine's kernel), (intervals, m, m)."""
    return propagators(FunctionSystem(Pfun, duration), 0.0, duration, intervals, substeps, method)[0]


def periodic_response(arm, omega: float, gains: dict, points: int | None = None,
                      substeps: int | None = None) -> PeriodicResponse:
    """Periodic response of the forced closed loop, eq. (56).

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega`, rad/s.
    gains : dict
        One gain set, ``{"kp1": float, ...}``.
    points : int, optional
        Output points over [0, T] inclusive (default ``arm.numerics.periodic_points``).
    substeps : int, optional
        Magnus steps between output points (default ``arm.numerics.periodic_substeps``,
        raised when the stiffness rule of the Floquet engine asks for more).

    Returns
    -------
    PeriodicResponse

    Raises
    ------
    ConfigError
        If ``gains`` holds more than one gain set, or ``points < 3``.
    UnstableError
        If :math:`|\\rho|_{\\max} \\ge 1`: no periodic response exists; the message gives
        Omega, the gains and :math:`|\\rho|_{\\max}`.
    NumericalError
        If :math:`\\mathrm{cond}(I - \\Phi) >` ``CONDITION_MAX``: a multiplier is so close to 1
        that the periodic solution is not determined to any accuracy.  Above
        ``CONDITION_WARN`` the solution is returned with ``ill_conditioned = True`` and a
        logged warning.
    """
    num = arm.numerics
    points = int(points or num["periodic_points"])
    if points < 3:
        raise ConfigError(f"`points` must be >= 3; got {points}")
    gains1 = single_gain_set(gains, "periodic_response")
    fl = floquet(arm, omega, gains1)
    rho = float(fl.rho_max[0])
    if not rho < 1.0:
        g = {k: float(v[0]) for k, v in gains1.items()}
        raise UnstableError(
            f"arm '{arm.name}' at Omega = {omega:.6g} rad/s with gains {g}: |rho|max = {rho:.6g} >= 1, "
            "the homogeneous closed loop is not asymptotically stable and has no periodic response"
        )
    sys = closed_loop(arm, omega, gains1)
    intervals = points - 1
    need = int(required_steps(sys, num["min_steps"], num["stiffness_theta"], num["method"])[0])
    sub = max(int(substeps or num["periodic_substeps"]), int(np.ceil(need / intervals)))
    G = _grid_propagators(sys.P_augmented, sys.period, intervals, sub, num["method"])
    m = G.shape[-1] - 1
    aug = tree_product(G[:, None])[0]
    phi, xp = aug[:m, :m], aug[:m, m]
    lhs = np.eye(m) - phi
    cond = float(np.linalg.cond(lhs))
    g = {k: float(v[0]) for k, v in gains1.items()}
    where = f"arm '{arm.name}' at Omega = {omega:.6g} rad/s with gains {g}"
    if not cond <= CONDITION_MAX:
        raise NumericalError(f"{where}: cond(I - Phi) = {cond:.3g} > {CONDITION_MAX:.0e} (|rho|max = {rho:.12g}): "
                             "the periodic solution is ill-conditioned and not returned")
    ill = cond > CONDITION_WARN
    if ill:
        _LOG.warning("%s: the periodic solution is ill-conditioned, cond(I - Phi) = %.3g > %.0e (|rho|max = %.12g)",
                     where, cond, CONDITION_WARN, rho)
    x0 = np.linalg.solve(lhs, xp)
    X = np.empty((points, m))
    z = np.append(x0, 1.0)
    X[0] = x0
    for k in range(intervals):
        z = G[k] @ z
        X[k + 1] = z[:m]
    resid = float(np.max(np.abs(X[-1] - X[0])))
    t = np.linspace(0.0, sys.period, points)
    n = arm.n
    y, dy = X[:, :n], X[:, n:]
    ddy = sys.accelerations(t, y, dy)
    scale = float(np.max(np.abs(X))) or 1.0
    return PeriodicResponse(t=t, y=y, dy=dy, ddy=ddy, periodicity_residual=resid,
                            relative_periodicity_residual=resid / scale, rho_max=rho, steps=intervals * sub,
                            condition_number=cond, ill_conditioned=bool(ill))


def transient_response(arm, omega: float, gains: dict, x0, periods: float = 3.0, points_per_period: int = 200,
                       forced: bool = False):
    """Response of the closed loop from an initial state (T-R Figs. 3-6).

    Parameters
    ----------
    arm, omega, gains
        As for :func:`periodic_response`.
    x0 : array_like, shape (2n,)
        Initial state :math:`[y; \\dot y]`.
    periods : float
        Duration in periods.
    points_per_period : int
        Output points per period.
    forced : bool
        Include the forcing :math:`f(t)` (default: the homogeneous eq. 20, as the T-R paper plots).

    Returns
    -------
    t : ndarray (nt,)
    x : ndarray (nt, 2n)
    """
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (2 * arm.n,):
        raise ConfigError(f"`x0` must have {2 * arm.n} entries [y; dy] for arm '{arm.name}'; got {x0.shape}")
    gains1 = single_gain_set(gains, "transient_response")
    sys = closed_loop(arm, omega, gains1)
    num = arm.numerics
    intervals = int(round(periods * points_per_period))
    duration = periods * sys.period
    need = int(required_steps(sys, num["min_steps"], num["stiffness_theta"], num["method"])[0])
    sub = max(num["periodic_substeps"], int(np.ceil(need * periods / intervals)))
    G = _grid_propagators(sys.P_augmented if forced else sys.P, duration, intervals, sub, num["method"])
    z = np.append(x0, 1.0) if forced else x0.copy()
    X = np.empty((intervals + 1, 2 * arm.n))
    X[0] = x0
    for k in range(intervals):
        z = G[k] @ z
        X[k + 1] = z[: 2 * arm.n]
    return np.linspace(0.0, duration, intervals + 1), X


def with_validity(df, arm, thresholds: dict | None = None, points: int | None = None, substeps: int | None = None):
    """``df`` (one design per row: ``omega`` or ``omega_over_pi``, the gains ``arm.gain_names``) with the
    validity columns of each row's periodic response (:data:`flexstudy.validity.COLUMNS`) and, if ``df`` has none, its
    ``periodicity_residual``.

    A row whose closed loop has no periodic response (:math:`|\\rho|_{\\max} \\ge 1`, or too
    ill-conditioned) is judged on :math:`K_{ee}` alone (deflection, stress and residual null).

    Parameters
    ----------
    df : DataFrame
    arm : ArmModel
    thresholds : dict, optional
        As for :func:`resolve_thresholds` (validated here).
    points, substeps : int, optional
        Of the periodic response (default :data:`flexstudy.validity.RESPONSE_DEFAULTS`).

    Returns
    -------
    DataFrame
        A copy of ``df`` with the new columns.
    """
    import pandas as pd

    th = resolve_thresholds(thresholds)
    points = int(points or RESPONSE_DEFAULTS["points"])
    substeps = int(substeps or RESPONSE_DEFAULTS["substeps"])
    add_resid = "periodicity_residual" not in df.columns
    rows, stiff = [], {}
    for rec in df.to_dict("records"):
        omega = float(rec["omega"]) if "omega" in rec else math.pi * float(rec["omega_over_pi"])
        if omega not in stiff:
            _, lam = stiffness_history(arm, omega)
            stiff[omega] = (float(lam.min()), float(np.mean(lam <= 0.0)))
        gains = {g: float(rec[g]) for g in arm.gain_names}
        try:
            resp = periodic_response(arm, omega, gains, points=points, substeps=substeps)
        except FlexStudyError:
            resp = None
        v = as_row(validity_measures(arm, omega, None if resp is None else resp.y[:, arm.n_actuated:], th,
                                     stiff[omega]))
        if add_resid:
            v["periodicity_residual"] = np.nan if resp is None else float(resp.periodicity_residual)
        rows.append(v)
    extra = pd.DataFrame(rows, index=df.index, columns=list(COLUMNS) + (["periodicity_residual"] if add_resid else []))
    extra["valid"] = extra["valid"].astype(bool)
    return pd.concat([df, extra], axis=1)
