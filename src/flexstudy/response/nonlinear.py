"""How wrong is the linearization?  The full nonlinear closed loop, simulated and compared.

The periodic response of :mod:`flexstudy.response.periodic` solves the *linearized*
closed loop :math:`M_L\\ddot y + (C_L + K_D)\\dot y + (K_L + K_P)y = h_L`
(single-link eqs. 38-45, T-R eqs. 13-19).  Here the nonlinear equations of
motion of :mod:`flexstudy.models` (Lagrange's equations),

.. math::
    M(q)\\ddot q + b(q, \\dot q) = Q(t),\\qquad q = q^R(t) + y,

are integrated under the same actuator law the linearization assumes
(single-link eq. 37, T-R eq. 12),

.. math::
    Q_{act} = \\tau^R(t) - K_P y_{act} - K_D \\dot y_{act},\\qquad Q_{e} = 0,

with :math:`\\tau^R(t)` the actuator forces of the rigid fundamental motion
(:meth:`ArmModel.rigid_actuator_forces`), in perturbation form
:math:`x = [y; \\dot y]`, so that the result is directly comparable with the
linear periodic response.

Settling onto the periodic orbit
--------------------------------
The simulation starts from the state of the linear periodic response at
:math:`t = 0` and is integrated one period :math:`T = 2\\pi/\\Omega` at a time
(the equations are T-periodic, so every period is integrated over [0, T]).
After period k the *settle residual*

.. math::
    r_k = \\max_i \\frac{|x_i(kT) - x_i((k-1)T)|}{\\max_{t \\in \\text{period } k} |x_i(t)|}

is the componentwise relative periodicity defect of that period (with plain
period-by-period iteration it is also the change of the end state between
consecutive periods).  The run stops at the first period with
:math:`r_k <` ``settle_tol`` (1e-8), or, with plain iteration, once the
closed-loop contraction :math:`|\\rho|_{\\max}^k <` ``contraction_tol`` (1e-8),
or after ``periods`` periods, whichever comes first; the last period is returned.
``converged`` is true only when the returned period of the *nonlinear* solution
repeats to tolerance, :math:`r_k <` ``settle_tol``; the contraction criterion is a
linear proxy that may stop the run early, but it never makes a run converged by
itself (``stop`` says which criterion ended the run).

``accelerate=True`` (the default) replaces the plain update
:math:`x_{k+1}(0) = x_k(T)` by a quasi-Newton (shooting) step on
:math:`G(x) = x - \\varphi_T(x)`, :math:`x_{k+1}(0) = x_k(0) - B_k^{-1}G(x_k(0))`.
:math:`B_0 = I - \\Phi` with the monodromy :math:`\\Phi` of the *linear* closed
loop (the Newton-Picard step, whose error contracts by roughly the size of the
nonlinearity per period instead of by :math:`|\\rho|_{\\max}`, which matters for
:math:`|\\rho|_{\\max} = 0.9`), and each later :math:`B_k` is Broyden's update of
:math:`B_{k-1}` from the secant of the last step, so the convergence becomes
superlinear also where the nonlinearity is large (T-R at 8 pi: 12 periods with
:math:`B_k = B_0`).
Every period is still a genuine trajectory of the nonlinear equations; the
returned period is periodic to :math:`r_k`.  If a shooting step does not reduce
the defect, the run falls back to plain iteration.  The contraction criterion
applies to plain iteration only.

Integrator
----------
``scipy.integrate.solve_ivp`` with ``"LSODA"`` by default: stiff-capable (it
switches to BDF when the problem is stiff, with a finite-difference Jacobian),
``rtol`` 1e-10 and ``atol`` 1e-12.  The closed loops here are only mildly stiff
(eigenvalues of P(t) up to ~3e3 1/s next to the ~700 rad/s elastic mode): an
explicit DOP853 needs ~6e4 evaluations for one period at Omega = 2 pi, while
``"Radau"`` (available through ``method``; scipy then finite-differences the
Jacobian with one vectorized call) over-resolves at these tolerances (errors
~1e-12 at 5-10 times the cost of LSODA, whose errors are ~1e-9 relative per
period, a thousand times below the settle tolerance's effect on the differences
studied here).  The output points of every period are the periodic grid
(``arm.numerics.periodic_points`` points over [0, T] inclusive), from the
integrator's dense output; the end state x(T) is the integrator's last step.

Verification table
------------------
:func:`verification_rows` gives one wide row per study and case: the largest
differences nonlinear minus linear over the period, per coordinate
(``max_abs_diff_y<i>``, ``max_abs_diff_dy<i>``, SI units of coordinate i) with
the amplitudes of the linear response for scale (``max_abs_y<i>``) and their
ratio (``rel_diff_y<i>``); the largest tip-position difference in metres
(``max_tip_diff_m``) beside the largest linear tip deviation from the rigid path
(``max_d_e_m``); and, per actuator, the largest difference between the force
the inverse-dynamics table predicts (``tau<j>`` of :mod:`flexstudy.response.inverse`:
the nonlinear actuated rows evaluated on the linear response with its linear
accelerations) and the force actually applied in the nonlinear simulation
(the closed-loop law on the nonlinear solution) as ``max_torque_diff_<j>``
(N m for a revolute joint, N for the prismatic one), beside the amplitude of the
flexible part of the predicted force :math:`\\max|\\tau_j - \\tau_j^R|`
(``max_abs_tau_flex_<j>``; :math:`\\tau^R` is common to both and cancels) and
the ratio ``rel_torque_diff_<j>``.  The force difference has two parts, both
second order in the perturbation: the terms of the nonlinear actuated rows that
the linear model drops, which the inverse table keeps on the linear response
(``tau`` minus :math:`\\tau^R - K_P y - K_D\\dot y` on the same response), and the
change of :math:`K_P y + K_D\\dot y` between the linear and the nonlinear
response.  :func:`verification_table` stacks the rows of several studies.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from ..errors import ConfigError, NumericalError
from .periodic import periodic_response, single_gain_set
from ..engine.stability import floquet

__all__ = [
    "NONLINEAR_DEFAULTS",
    "NonlinearResponse",
    "nonlinear_settings",
    "closed_loop_rhs",
    "simulate_nonlinear",
    "nonlinear_table",
    "verification_rows",
    "verification_table",
]

_LOG = logging.getLogger("flexstudy.response.nonlinear")

#: Study settings ``nonlinear: {enabled, max_periods, rtol, atol}``; an absent key means these.
NONLINEAR_DEFAULTS = {"enabled": True, "max_periods": 60, "rtol": 1e-10, "atol": 1e-12}


def nonlinear_settings(study: dict) -> dict:
    """The ``nonlinear`` settings of a study with :data:`NONLINEAR_DEFAULTS` filled in.

    Parameters
    ----------
    study : dict
        One entry of ``config["studies"]``; its ``nonlinear`` key may be absent
        (the check then runs for every case with the defaults).

    Returns
    -------
    dict
        ``enabled`` (bool), ``max_periods`` (int), ``rtol``, ``atol`` (float).
    """
    given = study.get("nonlinear") or {}
    out = {**NONLINEAR_DEFAULTS, **given}
    return {"enabled": bool(out["enabled"]), "max_periods": int(out["max_periods"]),
            "rtol": float(out["rtol"]), "atol": float(out["atol"])}


@dataclass
class NonlinearResponse:
    """The settled period of the nonlinear closed loop, on the periodic grid.

    Attributes
    ----------
    t : ndarray (nt,)
        s, uniform over [0, T] inclusive.
    y, dy, ddy : ndarray (nt, n)
        Perturbations :math:`y = q - q^R` and their derivatives (SI units per coordinate).
    tau : ndarray (nt, A)
        Actuator forces applied, :math:`\\tau^R - K_P y - K_D\\dot y` (N m or N).
    periods : int
        Periods integrated, the returned one included.
    settle_residual : float
        Componentwise relative periodicity defect of the returned period (see the module docstring).
    converged : bool
        ``settle_residual < settle_tol``: the nonlinear period repeats to tolerance
        (the linear contraction proxy alone never sets it).
    stop : str
        The criterion that ended the run: ``"settled"`` (settle residual below
        ``settle_tol``), ``"contracted"`` (plain iteration with
        :math:`|\\rho|_{\\max}^k <` ``contraction_tol``; converged only if the
        residual is also below ``settle_tol``) or ``"max_periods"``.
    rho_max : float
        :math:`|\\rho|_{\\max}` of the linear closed loop.
    history : list of float
        Settle residual of every period.
    nfev : int
        Right-hand-side evaluations (vectorized calls count once).
    method : str
        The solve_ivp method.
    """

    t: np.ndarray
    y: np.ndarray
    dy: np.ndarray
    ddy: np.ndarray
    tau: np.ndarray
    periods: int
    settle_residual: float
    converged: bool
    stop: str
    rho_max: float
    history: list
    nfev: int
    method: str


def _pd_blocks(arm, gains):
    g1 = single_gain_set(gains or {}, "nonlinear closed loop")
    if not g1:
        g1 = {k: np.zeros(1) for k in arm.gain_names}
    kp, kd = arm.gain_matrices(g1)
    a = arm.n_actuated
    return kp[0, :a, :a].copy(), kd[0, :a, :a].copy(), g1


def closed_loop_rhs(arm, omega: float, gains: dict | None, forcing_scale: float = 1.0):
    """Right-hand side :math:`\\dot x = F(t, x)` of the nonlinear closed loop in perturbation form.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega`, rad/s.
    gains : dict or None
        One gain set ``{"kp1": float, ...}``; ``None`` or ``{}``: uncontrolled
        (the actuators then apply :math:`\\tau^R(t)` only).
    forcing_scale : float
        s in the elastic feed-forward of :func:`simulate_nonlinear` (1: the physical arm).

    Returns
    -------
    rhs : callable
        ``rhs(t, x)`` with ``x`` of shape (2n,) or (2n, k) (vectorized, as
        ``solve_ivp(..., vectorized=True)`` calls it), returning the same shape.
    applied : callable
        ``applied(t, y, dy)`` with arrays (nt,), (nt, n), (nt, n): the actuator
        forces :math:`\\tau^R(t) - K_P y_{act} - K_D\\dot y_{act}`, shape (nt, A).
    """
    n, a = arm.n, arm.n_actuated
    kpa, kda = _pd_blocks(arm, gains)[:2]
    feed = 1.0 - float(forcing_scale)

    def rhs(t, x):
        x = np.asarray(x, dtype=float)
        X = x.reshape(2 * n, -1)
        k = X.shape[1]
        qR, qdR, qddR = arm.fundamental(t, omega)  # (1, n) each
        # one call of mass/bias for the rigid motion (row 0, gives tau^R) and the k states
        q = np.empty((k + 1, n))
        qd = np.empty((k + 1, n))
        q[0], qd[0] = qR[0], qdR[0]
        q[1:] = qR[0] + X[:n].T
        qd[1:] = qdR[0] + X[n:].T
        M = arm.mass(q)
        b = arm.bias(q, qd)
        rigid = M[0] @ qddR[0] + b[0]  # tau^R on the actuated rows, -h_L on the elastic ones
        Q = np.zeros((k, n))
        Q[:, :a] = rigid[:a] - X[:a].T @ kpa.T - X[n:n + a].T @ kda.T
        if feed:
            Q[:, a:] = feed * rigid[a:]
        if k == 1:  # the integrator's calls: one state
            qdd = np.linalg.solve(M[1], Q[0] - b[1])[None]
        else:
            qdd = np.linalg.solve(M[1:], (Q - b[1:])[..., None])[..., 0]
        out = np.empty((2 * n, k))
        out[:n] = X[n:]
        out[n:] = (qdd - qddR).T
        return out if x.ndim == 2 else out[:, 0]

    def applied(t, y, dy):
        tau_r = arm.rigid_actuator_forces(t, omega)
        return tau_r - np.asarray(y)[:, :a] @ kpa.T - np.asarray(dy)[:, :a] @ kda.T

    return rhs, applied


def _relative_defect(x_start, x_end, X):
    amp = np.max(np.abs(X), axis=0)
    amp = np.where(amp > 0, amp, 1.0)
    return float(np.max(np.abs(x_end - x_start) / amp))


def simulate_nonlinear(arm, omega: float, gains: dict | None, x0, periods: int = 60, rtol: float = 1e-10,
                       atol: float = 1e-12, points: int | None = None, *, method: str = "LSODA",
                       settle_tol: float = 1e-8, contraction_tol: float = 1e-8, accelerate: bool = True,
                       forcing_scale: float = 1.0, logger: logging.Logger | None = None) -> NonlinearResponse:
    """Integrate the nonlinear closed loop period by period until it settles on its periodic orbit.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega` > 0, rad/s.
    gains : dict or None
        One gain set ``{"kp1": float, ...}`` (``None``: uncontrolled).
    x0 : array_like, shape (2n,)
        Initial state :math:`[y; \\dot y]` at t = 0, normally the linear periodic
        response at t = 0.
    periods : int
        Largest number of periods to integrate (``max_periods`` of the study).
    rtol, atol : float
        Integrator tolerances.
    points : int, optional
        Output points over [0, T] inclusive (default ``arm.numerics.periodic_points``).
    method : str
        ``solve_ivp`` method: ``"LSODA"`` (default), ``"Radau"``, ``"BDF"`` or an explicit
        one (``"DOP853"``, slow for the stiffer gain sets).
    settle_tol : float
        Stop when the settle residual of a period is below this.
    contraction_tol : float
        With plain iteration, also stop once :math:`|\\rho|_{\\max}^k` is below this.
    accelerate : bool
        Newton-Picard shooting update with the linear monodromy (module docstring).
    forcing_scale : float
        Verification aid, 1 (the physical arm) unless testing: the elastic coordinates
        also receive the feed-forward force :math:`-(1 - s)h_{L,e}(t)`, which cancels a
        fraction 1 - s of the rigid-motion residual of the elastic rows.  The
        linearization about :math:`q^R` then has the *same* matrices and the forcing
        :math:`s h_L`, so its response is exactly s times the physical one, while the
        nonlinear response differs from it by :math:`O(s^2)` if (and only if) the
        linearization is consistent with the nonlinear equations.
    logger : logging.Logger, optional
        Receives one INFO line per period.

    Returns
    -------
    NonlinearResponse

    Raises
    ------
    ConfigError
        On a bad argument.
    NumericalError
        If the integrator fails or the state becomes non-finite.
    """
    log = logger or _LOG
    if not np.isfinite(omega) or omega <= 0:
        raise ConfigError(f"`omega` must be a finite number > 0 rad/s; got {omega!r}")
    n = arm.n
    x = np.asarray(x0, dtype=float).copy()
    if x.shape != (2 * n,) or not np.all(np.isfinite(x)):
        raise ConfigError(f"`x0` must hold {2 * n} finite entries [y; dy] for arm '{arm.name}'; got {x0!r}")
    periods = int(periods)
    if periods < 1:
        raise ConfigError(f"`periods` must be >= 1; got {periods}")
    points = int(points or arm.numerics["periodic_points"])
    if points < 3:
        raise ConfigError(f"`points` must be >= 3; got {points}")
    for name, v in (("rtol", rtol), ("atol", atol), ("settle_tol", settle_tol), ("contraction_tol", contraction_tol)):
        if not (np.isfinite(v) and v > 0):
            raise ConfigError(f"`{name}` must be a finite number > 0; got {v!r}")

    _, _, g1 = _pd_blocks(arm, gains)
    fl = floquet(arm, omega, g1)
    rho = float(fl.rho_max[0])
    m = 2 * n
    lhs = np.eye(m) - fl.monodromy[0]
    use_newton = bool(accelerate) and rho < 1.0 and np.linalg.cond(lhs) < 1e12

    if not np.isfinite(forcing_scale):
        raise ConfigError(f"`forcing_scale` must be finite; got {forcing_scale!r}")
    rhs, applied = closed_loop_rhs(arm, omega, g1, forcing_scale)
    period = 2.0 * np.pi / omega
    grid = np.linspace(0.0, period, points)
    history, nfev, plain = [], 0, 0
    B, step, g_last = lhs.copy(), None, None  # B ~ dG/dx, from I - Phi of the linear loop
    stop, sol, prev = "max_periods", None, np.inf
    t_start = time.perf_counter()
    for k in range(1, periods + 1):
        sol = solve_ivp(rhs, (0.0, period), x, method=method, t_eval=grid, rtol=rtol, atol=atol,
                        vectorized=True)
        nfev += int(sol.nfev)
        if sol.status != 0 or not np.all(np.isfinite(sol.y)):
            raise NumericalError(
                f"arm '{arm.name}' at Omega = {omega:.6g} rad/s: nonlinear integration failed in period {k} "
                f"({sol.message})"
            )
        X = sol.y.T
        x_end = X[-1]
        resid = _relative_defect(x, x_end, X)
        history.append(resid)
        plain += 0 if use_newton else 1
        log.info("nonlinear period %d (%s): settle residual %.3e, nfev %d, %.2f s", k,
                 "shooting" if use_newton else "plain", resid, sol.nfev, time.perf_counter() - t_start)
        if resid < settle_tol:
            stop = "settled"
            break
        if plain and rho ** plain < contraction_tol:
            stop = "contracted"
            break
        if k == periods:
            break
        if use_newton and resid < prev:
            g = x - x_end  # the shooting function G(x) = x - phi_T(x) at this period's start
            if step is not None:  # Broyden's ("good") update of B from the last step's secant
                B += np.outer((g - g_last) - B @ step, step) / (step @ step)
            step = -np.linalg.solve(B, g)
            g_last = g
            x = x + step
        else:
            if use_newton:
                log.info("the shooting step did not reduce the defect: plain iteration from here")
            use_newton = False
            x = x_end
        prev = resid
    converged = bool(history[-1] < settle_tol)
    if stop == "max_periods":
        log.warning("nonlinear simulation did not settle in %d periods: residual %.3e (|rho|max %.4g)",
                    len(history), history[-1], rho)
    elif not converged:
        log.warning("nonlinear simulation stopped by the linear contraction proxy (|rho|max^%d = %.3e < %.1e) "
                    "but its last period repeats only to %.3e >= settle_tol %.1e: not converged",
                    plain, rho ** plain, contraction_tol, history[-1], settle_tol)
    X = sol.y.T
    y, dy = X[:, :n].copy(), X[:, n:].copy()
    ddy = np.array([rhs(t, xi)[n:] for t, xi in zip(grid, X)])
    tau = applied(grid, y, dy)
    return NonlinearResponse(t=grid, y=y, dy=dy, ddy=ddy, tau=tau, periods=len(history),
                             settle_residual=float(history[-1]), converged=converged, stop=stop,
                             rho_max=rho, history=[float(h) for h in history], nfev=nfev, method=method)


def nonlinear_table(arm, omega: float, gains: dict | None, periodic: pd.DataFrame | None = None,
                    max_periods: int = NONLINEAR_DEFAULTS["max_periods"], rtol: float = NONLINEAR_DEFAULTS["rtol"],
                    atol: float = NONLINEAR_DEFAULTS["atol"], points: int | None = None, **kw):
    """The settled period of the nonlinear closed loop as a tidy table.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s.
    gains : dict or None
        One gain set.
    periodic : DataFrame, optional
        The linear periodic table (:func:`flexstudy.design.study.periodic_table`); its first
        row gives the initial state and its length the output grid.  Omitted: the
        linear periodic response is computed here.
    max_periods, rtol, atol, points
        As for :func:`simulate_nonlinear` (``periods`` = ``max_periods``).
    **kw
        Passed on to :func:`simulate_nonlinear` (``method``, ``settle_tol``, ...).

    Returns
    -------
    df : DataFrame
        ``t`` (s), ``y1..yn``, ``dy1..dyn``, ``ddy1..ddyn``, ``x_E``, ``y_E`` (m, tip of
        :math:`q^R + y`), ``tau1..tauA`` (the applied closed-loop law, N m or N) and the
        constant columns ``omega``, ``periods``, ``settle_residual``, ``converged``, ``stop``
        (the criterion that ended the run, see :class:`NonlinearResponse`), ``rho_max``.
    meta : dict
        omega, periods, settle_residual, converged, stop, rho_max, method, rtol, atol,
        max_periods, history (settle residual per period), nfev.
    """
    n = arm.n
    if periodic is None:
        r = periodic_response(arm, omega, gains, points=points)
        x0 = np.concatenate([r.y[0], r.dy[0]])
        points = points or r.t.size
    else:
        cols = [f"y{i + 1}" for i in range(n)] + [f"dy{i + 1}" for i in range(n)]
        missing = [c for c in cols + ["t"] if c not in periodic.columns]
        if missing:
            raise ConfigError(f"periodic table of arm '{arm.name}': missing columns {missing}")
        row = periodic.iloc[int(np.argmin(periodic["t"].to_numpy()))]
        x0 = row[cols].to_numpy(dtype=float)
        points = points or len(periodic)
    res = simulate_nonlinear(arm, omega, gains, x0, periods=max_periods, rtol=rtol, atol=atol, points=points, **kw)
    qR = arm.fundamental(res.t, omega)[0]
    xe, ye = arm.tip(qR + res.y)
    cols = {"t": res.t}
    for i in range(n):
        cols[f"y{i + 1}"] = res.y[:, i]
    for i in range(n):
        cols[f"dy{i + 1}"] = res.dy[:, i]
    for i in range(n):
        cols[f"ddy{i + 1}"] = res.ddy[:, i]
    cols["x_E"], cols["y_E"] = xe, ye
    for j in range(arm.n_actuated):
        cols[f"tau{j + 1}"] = res.tau[:, j]
    df = pd.DataFrame(cols)
    df["omega"] = float(omega)
    df["periods"] = int(res.periods)
    df["settle_residual"] = res.settle_residual
    df["converged"] = bool(res.converged)
    df["stop"] = res.stop
    df["rho_max"] = res.rho_max
    meta = {"omega": float(omega), "periods": int(res.periods), "settle_residual": res.settle_residual,
            "converged": bool(res.converged), "stop": res.stop, "rho_max": res.rho_max, "method": res.method,
            "rtol": float(rtol), "atol": float(atol), "max_periods": int(max_periods),
            "history": res.history, "nfev": int(res.nfev)}
    return df, meta


def _cols(df, names, what):
    missing = [c for c in names if c not in df.columns]
    if missing:
        raise ConfigError(f"{what}: missing columns {missing}")
    return df[names].to_numpy(dtype=float)


def verification_rows(arm, study: str, case: str, linear_periodic_df: pd.DataFrame,
                      linear_inverse_df: pd.DataFrame, nonlinear_df: pd.DataFrame) -> pd.DataFrame:
    """Nonlinear versus linear response of one case: one wide row.

    Parameters
    ----------
    arm : ArmModel
    study, case : str
        Identifiers written into the row.
    linear_periodic_df : DataFrame
        :func:`flexstudy.design.study.periodic_table` (t, y.., dy.., rho_max).
    linear_inverse_df : DataFrame
        :func:`flexstudy.design.study.inverse_table` (t, x_E, y_E, d_e, tau.., tau.._rigid).
    nonlinear_df : DataFrame
        :func:`nonlinear_table`.

    Returns
    -------
    DataFrame
        One row: ``study``, ``case``, ``omega`` (rad/s), ``omega_over_pi``, ``rho_max``,
        ``periods``, ``settle_residual``, ``converged``; per coordinate i
        ``max_abs_y<i>``, ``max_abs_diff_y<i>``, ``rel_diff_y<i>``, ``max_abs_dy<i>``,
        ``max_abs_diff_dy<i>``, ``rel_diff_dy<i>``; ``max_d_e_m``, ``max_tip_diff_m``,
        ``rel_tip_diff``; per actuator j ``max_abs_tau<j>``, ``max_abs_tau_flex_<j>``,
        ``max_torque_diff_<j>``, ``rel_torque_diff_<j>`` (see the module docstring);
        ``stop`` (when the nonlinear table has it) and ``undefined_ratios``: the
        comma-separated names of the relative columns left null because their linear
        reference amplitude is 0 while the difference is not ("" when none; a ratio whose
        difference is exactly 0 as well is 0).

    Raises
    ------
    ConfigError
        If a column is missing or the three tables are not on the same time grid.
    """
    n, a = arm.n, arm.n_actuated
    t_lin = _cols(linear_periodic_df, ["t"], "linear periodic table")[:, 0]
    t_inv = _cols(linear_inverse_df, ["t"], "linear inverse table")[:, 0]
    t_nl = _cols(nonlinear_df, ["t"], "nonlinear table")[:, 0]
    scale = max(float(np.max(np.abs(t_lin))), 1e-300)
    for name, tt in (("linear inverse", t_inv), ("nonlinear", t_nl)):
        if tt.shape != t_lin.shape or np.max(np.abs(tt - t_lin)) > 1e-9 * scale:
            raise ConfigError(f"{study}/{case}: the {name} table is not on the time grid of the periodic table")
    ycols = [f"y{i + 1}" for i in range(n)]
    dycols = [f"dy{i + 1}" for i in range(n)]
    taucols = [f"tau{j + 1}" for j in range(a)]
    y_l = _cols(linear_periodic_df, ycols, "linear periodic table")
    dy_l = _cols(linear_periodic_df, dycols, "linear periodic table")
    y_n = _cols(nonlinear_df, ycols, "nonlinear table")
    dy_n = _cols(nonlinear_df, dycols, "nonlinear table")
    xe_l, ye_l = _cols(linear_inverse_df, ["x_E", "y_E"], "linear inverse table").T
    xe_n, ye_n = _cols(nonlinear_df, ["x_E", "y_E"], "nonlinear table").T
    tau_l = _cols(linear_inverse_df, taucols, "linear inverse table")
    tau_r = _cols(linear_inverse_df, [f"{c}_rigid" for c in taucols], "linear inverse table")
    tau_n = _cols(nonlinear_df, taucols, "nonlinear table")

    undefined = []

    def ratio(num, den, name):
        # relative to a zero reference: 0 only if the difference is exactly 0 as well;
        # otherwise undefined (null), named in `undefined_ratios`, never a silent 0
        if den > 0:
            return float(num / den)
        if num == 0:
            return 0.0
        undefined.append(name)
        return None

    omega = float(nonlinear_df["omega"].iloc[0]) if "omega" in nonlinear_df else 2.0 * np.pi / float(t_lin[-1])
    row = {"study": study, "case": case, "omega": omega, "omega_over_pi": omega / np.pi}
    row["rho_max"] = float(linear_periodic_df["rho_max"].iloc[0]) if "rho_max" in linear_periodic_df else float(
        nonlinear_df["rho_max"].iloc[0])
    row["periods"] = int(nonlinear_df["periods"].iloc[0])
    row["settle_residual"] = float(nonlinear_df["settle_residual"].iloc[0])
    row["converged"] = bool(nonlinear_df["converged"].iloc[0])
    if "stop" in nonlinear_df:
        row["stop"] = str(nonlinear_df["stop"].iloc[0])
    for i in range(n):
        for name, lin, nl in (("y", y_l, y_n), ("dy", dy_l, dy_n)):
            amp = float(np.max(np.abs(lin[:, i])))
            diff = float(np.max(np.abs(nl[:, i] - lin[:, i])))
            row[f"max_abs_{name}{i + 1}"] = amp
            row[f"max_abs_diff_{name}{i + 1}"] = diff
            row[f"rel_diff_{name}{i + 1}"] = ratio(diff, amp, f"rel_diff_{name}{i + 1}")
    d_e = float(np.max(_cols(linear_inverse_df, ["d_e"], "linear inverse table")))
    tip = float(np.max(np.hypot(xe_n - xe_l, ye_n - ye_l)))
    row["max_d_e_m"] = d_e
    row["max_tip_diff_m"] = tip
    row["rel_tip_diff"] = ratio(tip, d_e, "rel_tip_diff")
    for j in range(a):
        flex = float(np.max(np.abs(tau_l[:, j] - tau_r[:, j])))
        diff = float(np.max(np.abs(tau_n[:, j] - tau_l[:, j])))
        row[f"max_abs_tau{j + 1}"] = float(np.max(np.abs(tau_l[:, j])))
        row[f"max_abs_tau_flex_{j + 1}"] = flex
        row[f"max_torque_diff_{j + 1}"] = diff
        row[f"rel_torque_diff_{j + 1}"] = ratio(diff, flex, f"rel_torque_diff_{j + 1}")
    row["undefined_ratios"] = ",".join(undefined)
    if undefined:
        _LOG.warning("%s/%s: %s undefined (the linear reference amplitude is 0 but the difference is not)",
                     study, case, ", ".join(undefined))
    return pd.DataFrame([row])


def verification_table(rows) -> pd.DataFrame:
    """Concatenate :func:`verification_rows` of several studies, columns in a fixed order.

    Parameters
    ----------
    rows : iterable of DataFrame
        One-row tables of :func:`verification_rows` (arms with different numbers of
        coordinates or actuators may be mixed; their missing columns hold nulls).

    Returns
    -------
    DataFrame
        The case columns, then per coordinate i the ``*_y<i>`` and ``*_dy<i>`` columns,
        then the tip columns, then per actuator j the force columns.
    """
    df = pd.concat(list(rows), ignore_index=True)
    head = ["study", "case", "omega", "omega_over_pi", "rho_max", "periods", "settle_residual", "converged"]
    n = max((int(c[len("max_abs_y"):]) for c in df.columns if c.startswith("max_abs_y")), default=0)
    a = max((int(c[len("max_abs_tau_flex_"):]) for c in df.columns if c.startswith("max_abs_tau_flex_")), default=0)
    cols = list(head)
    for i in range(1, n + 1):
        for name in ("y", "dy"):
            cols += [f"max_abs_{name}{i}", f"max_abs_diff_{name}{i}", f"rel_diff_{name}{i}"]
    cols += ["max_d_e_m", "max_tip_diff_m", "rel_tip_diff"]
    for j in range(1, a + 1):
        cols += [f"max_abs_tau{j}", f"max_abs_tau_flex_{j}", f"max_torque_diff_{j}", f"rel_torque_diff_{j}"]
    cols += [c for c in df.columns if c not in cols]
    return df[[c for c in cols if c in df.columns]]
