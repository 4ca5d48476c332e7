"""Stage functions of a parameter study: each takes an arm and case settings and returns tidy tables.

These are what the pipeline's scripts call (one function per rule); a notebook
can call them directly.  Column names and units are the data contract of the
README.
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from ..response.inverse import inverse_dynamics
from ..response.periodic import periodic_response, transient_response
from .refine import refine_gains
from ..engine.stability import floquet
from .taguchi import run_taguchi
from .targets import decay_rate

__all__ = [
    "modal_table",
    "design_gains",
    "floquet_table",
    "periodic_table",
    "inverse_table",
    "transient_table",
    "gains_from_table",
]


def modal_table(arm) -> pd.DataFrame:
    """Modal constants per mode: mode, beta_l, X_tip, C (m), D (m^2), m (m), k_star (1/m^3), length (m);
    a chain arm adds ``body``, the link (1-based) each mode belongs to (``mode`` counts within it)."""
    md = arm.modes
    body = getattr(md, "body", None)
    extra = {}
    if body is not None:
        body = np.asarray(body, dtype=int)
        extra = {"body": body, "mode": np.array([np.sum(body[: i + 1] == b) for i, b in enumerate(body)], dtype=int)}
    return pd.DataFrame({
        "mode": np.arange(1, md.n_modes + 1),
        "beta_l": md.beta_l,
        "X_tip": md.X_tip,
        "C": md.C,
        "D": md.D,
        "m": np.diag(md.m).copy(),
        "k_star": np.diag(md.k_star).copy(),
        "length": md.length,
    } | extra)


def design_gains(arm, case: str, omega: float, rho_d: float, levels: dict, iterations: int, tol: float = 1e-6,
                 refine: dict | None = None, logger: logging.Logger | None = None):
    """Run the iterated Taguchi design (and the configured refinement) for one case.

    Returns
    -------
    trials : DataFrame
        iteration, trial, gains, level codes, rho_max, snr, liouville_residual, steps.
    levels_table : DataFrame
        iteration, factor, level, value, mean_snr, chosen.
    gains : DataFrame
        One row: case, omega, rho_d, decay_rate_d (target sigma_d = ln(rho_d)/T, 1/s), the designed
        gains, rho_max, decay_rate (ln(rho_max)/T, 1/s), distance, iterations,
        converged, liouville_residual, refinement, ``refine_status`` ("not_run",
        "success" or "failed", see :func:`flexstudy.design.refine.refine_gains`),
        ``refine_message``, and the plain-Taguchi gains ``taguchi_<gain>``,
        ``taguchi_rho_max``, ``taguchi_converged``.
    """
    evaluate = lambda g: floquet(arm, omega, g)  # noqa: E731
    res = run_taguchi(evaluate, levels, rho_d, iterations, tol=tol, logger=logger)
    trials = pd.DataFrame(res.trials)
    rows = []
    for it in res.iterations:
        for f in res.factors:
            for lv in range(3):
                rows.append({"iteration": it["iteration"], "factor": f, "level": lv + 1,
                             "value": it["levels"][f][lv], "mean_snr": it["mean_snr"][f][lv],
                             "chosen": it["best_level"][f] == lv + 1})
    lv_table = pd.DataFrame(rows)
    final = {"gains": res.gains, "rho_max": res.rho_max, "converged": res.converged,
             "liouville_residual": res.liouville_residual, "method": "none",
             "refine_success": None, "message": "not refined"}
    if refine and not res.converged:
        grad = None
        if refine.get("method") == "newton":
            from .nearest import ln_gradient

            grad = ln_gradient(arm, omega)
        final = refine_gains(evaluate, res.gains, rho_d, tol=tol, logger=logger, gradient=grad, **refine)
    row = {"case": case, "omega": float(omega), "rho_d": float(rho_d), "decay_rate_d": float(decay_rate(rho_d, omega))}
    row.update({g: float(final["gains"][g]) for g in res.factors})
    row.update(rho_max=float(final["rho_max"]), decay_rate=float(decay_rate(final["rho_max"], omega)),
               distance=float(final["rho_max"] - rho_d),
               iterations=int(iterations), converged=bool(final["converged"]),
               liouville_residual=float(final["liouville_residual"]), refinement=final["method"],
               refine_status=("not_run" if final["refine_success"] is None
                              else "success" if final["refine_success"] else "failed"),
               refine_message=str(final["message"]))
    row.update({f"taguchi_{g}": float(res.gains[g]) for g in res.factors})
    row.update(taguchi_rho_max=float(res.rho_max), taguchi_converged=bool(res.converged))
    return trials, lv_table, pd.DataFrame([row])


def gains_from_table(df: pd.DataFrame, names) -> dict:
    """The designed gains of a one-row gains table as ``{name: float}``."""
    return {g: float(df[g].iloc[0]) for g in names}


def floquet_table(arm, omega: float, controllers: dict) -> pd.DataFrame:
    """Multipliers per controller.

    Parameters
    ----------
    controllers : dict
        ``{label: gains or None}``, e.g. ``{"none": None, "designed": {...}, "paper": {...}}``.

    Returns
    -------
    DataFrame
        controller, index, re, im, abs, log_abs (:math:`\\log|\\rho|`, finite where ``abs`` underflows),
        rho_max, decay_rate (ln(rho_max)/T, 1/s), liouville_residual, moduli_residual (the product of
        the moduli against :math:`\\exp\\int\\mathrm{tr}P`), log_det, trace_integral, steps, method,
        multipliers_method, schur_factors, schur_unresolved (a multiplier the decomposition could not
        separate, see :func:`flexstudy.engine.periodic_schur.product_eigvals`), rho_max_coarse (the coarser step count of the engine's
        error estimate) and rho_max_error_estimate (the engine's estimate of the error of rho_max,
        below ``numerics.tol``).  All multipliers come from the periodic Schur decomposition of the
        step maps (every one to relative accuracy); ``rho_max`` is the engine's (explicit product),
        which agrees with ``abs`` of index 1 to the engine's tolerance.
    """
    frames = []
    for label, gains in controllers.items():
        g = None if gains is None else {k: np.array([v]) for k, v in gains.items()}
        r = floquet(arm, omega, g, all_multipliers=True)
        mult = r.multipliers[0]
        frames.append(pd.DataFrame({
            "controller": label,
            "index": np.arange(1, mult.size + 1),
            "re": mult.real,
            "im": mult.imag,
            "abs": np.abs(mult),
            "log_abs": r.log_moduli[0],
            "rho_max": float(r.rho_max[0]),
            "decay_rate": float(decay_rate(r.rho_max[0], omega)),
            "liouville_residual": float(r.liouville_residual[0]),
            "moduli_residual": float(r.moduli_residual[0]),
            "log_det": float(r.log_det[0]),
            "trace_integral": float(r.trace_integral[0]),
            "steps": int(r.steps),
            "method": r.method,
            "multipliers_method": r.multipliers_method,
            "schur_factors": int(r.schur_factors[0]),
            "schur_unresolved": r.schur_unresolved[0],
            "rho_max_coarse": float(r.rho_max_coarse[0]),
            "rho_max_error_estimate": float(r.error_estimate[0]),
        }))
    return pd.concat(frames, ignore_index=True)


def _state_frame(arm, t, y, dy, ddy=None) -> pd.DataFrame:
    cols = {"t": t}
    for i in range(arm.n):
        cols[f"y{i + 1}"] = y[:, i]
    for i in range(arm.n):
        cols[f"dy{i + 1}"] = dy[:, i]
    if ddy is not None:
        for i in range(arm.n):
            cols[f"ddy{i + 1}"] = ddy[:, i]
    return pd.DataFrame(cols)


def periodic_table(arm, omega: float, gains: dict, points: int | None = None):
    """Periodic response on the uniform grid (t, y1.., dy1.., ddy1..) and its diagnostics.

    Returns
    -------
    df : DataFrame
        Also holds the constant columns ``periodicity_residual``,
        ``relative_periodicity_residual``, ``rho_max`` and ``condition_number``
        (cond(I - Phi) of the solve for x(0), see :class:`flexstudy.response.periodic.PeriodicResponse`).
    meta : dict
        periodicity_residual, relative_periodicity_residual, rho_max, condition_number,
        ill_conditioned, steps.

    Raises
    ------
    UnstableError
        If the closed loop has :math:`|\\rho|_{\\max} \\ge 1`.
    """
    r = periodic_response(arm, omega, gains, points=points)
    df = _state_frame(arm, r.t, r.y, r.dy, r.ddy)
    df["periodicity_residual"] = r.periodicity_residual
    df["relative_periodicity_residual"] = r.relative_periodicity_residual
    df["rho_max"] = r.rho_max
    df["condition_number"] = r.condition_number
    meta = {"periodicity_residual": r.periodicity_residual,
            "relative_periodicity_residual": r.relative_periodicity_residual,
            "rho_max": r.rho_max, "condition_number": r.condition_number,
            "ill_conditioned": r.ill_conditioned, "steps": r.steps, "omega": float(omega), "gains": gains}
    return df, meta


class _Resp:
    def __init__(self, arm, df):
        n = arm.n
        self.t = df["t"].to_numpy()
        self.y = df[[f"y{i + 1}" for i in range(n)]].to_numpy()
        self.dy = df[[f"dy{i + 1}" for i in range(n)]].to_numpy()
        self.ddy = df[[f"ddy{i + 1}" for i in range(n)]].to_numpy()


def inverse_table(arm, omega: float, periodic: pd.DataFrame) -> pd.DataFrame:
    """Tip motion and actuator forces from a periodic table: t, x_E, y_E, x_E_rigid, y_E_rigid, d_e, w_E, tau.., tau.._rigid."""
    return pd.DataFrame(inverse_dynamics(arm, omega, _Resp(arm, periodic)))


def transient_table(arm, omega: float, gains: dict, x0, periods: float = 3.0, points_per_period: int = 200) -> pd.DataFrame:
    """Homogeneous closed-loop response from ``x0`` (T-R Figs. 3-6): t, y1.., dy1.."""
    t, X = transient_response(arm, omega, gains, x0, periods=periods, points_per_period=points_per_period)
    n = arm.n
    return _state_frame(arm, t, X[:, :n], X[:, n:])
