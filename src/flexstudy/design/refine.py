"""Optional refinement of gains where the plain Taguchi iteration stalls above rho_d.

Two documented ways, applied only when a case configures them; the Taguchi
result is always kept beside the refined one:

* ``restart``: rerun the iterated L9 design with levels restarted around the
  stalled gains, (1 - s, 1, 1 + s) times each gain, with ``s`` the configured
  spread (0.5 by default), up to ``restarts`` times;
* ``newton``: minimum-norm Newton steps in :math:`\\ln k` with the exact gradient of
  :math:`|\\rho|_{\\max}` (:func:`flexstudy.design.nearest.correct_gains`), from the stalled gains: to first
  order the gains on the target nearest to the stalled ones, in a few engine calls;
* ``nelder_mead``: minimize :math:`(|\\rho|_{\\max}(k) - \\rho_d)^2` over the
  logarithms of the gains with scipy's Nelder-Mead, from the stalled gains (derivative-free).

A refinement never fails quietly: the result says whether the optimizer (or the
restarted design) succeeded (``refine_success``, ``message``), and which starting
gains, being :math:`\\le 0`, had to be replaced by ``GAIN_FLOOR`` before taking
logarithms (``start_clamped``); each of these is also logged as a warning.
"""

from __future__ import annotations

import logging

import numpy as np

from ..errors import ConfigError
from .taguchi import run_taguchi

__all__ = ["refine_gains", "GAIN_FLOOR"]

_LOG = logging.getLogger("flexstudy.design.refine")

#: Starting value (same unit as the gain) that replaces a gain <= 0, which the logarithmic
#: parametrization of ``nelder_mead`` cannot represent
GAIN_FLOOR = 1e-12


def refine_gains(evaluate, gains: dict, rho_d: float, method: str, tol: float = 1e-6, iterations: int = 60,
                 restarts: int = 3, spread: float = 0.5, maxiter: int = 2000, logger=None, gradient=None,
                 max_newton: int = 20) -> dict:
    """Refine stalled gains towards :math:`|\\rho|_{\\max} = \\rho_d`.

    Parameters
    ----------
    evaluate : callable
        As for :func:`flexstudy.design.taguchi.run_taguchi`.
    gains : dict
        Starting gains ``{name: float}`` (the Taguchi result).
    rho_d : float
    method : {"newton", "restart", "nelder_mead"}
    tol : float
        Convergence tolerance on :math:`|\\rho|_{\\max} - \\rho_d`.
    iterations, restarts, spread
        Settings of ``restart``.
    maxiter
        Function evaluations allowed to ``nelder_mead``.
    gradient : callable
        ``newton`` only: the exact gradient (:func:`flexstudy.design.nearest.ln_gradient` of the arm and Omega).
    max_newton
        Newton steps allowed to ``newton``.

    Returns
    -------
    dict
        ``gains``, ``rho_max``, ``liouville_residual``, ``converged``
        (:math:`||\\rho|_{\\max} - \\rho_d| \\le` ``tol``), ``method``, ``evaluations``,
        ``refine_success`` (``nelder_mead``: scipy's ``success``, i.e. the simplex met its
        tolerances within ``maxiter`` evaluations, and the result converged; ``restart``:
        the restarted design converged), ``message`` (why, in words) and ``start_clamped``
        (names of the starting gains <= 0 replaced by :data:`GAIN_FLOOR`; ``nelder_mead`` only).
    """
    log = logger or _LOG
    names = list(gains)
    for key, v in (("restarts", restarts), ("iterations", iterations), ("maxiter", maxiter)):
        if int(v) != v or int(v) < 1:
            raise ConfigError(f"refinement `{key}` must be an integer >= 1; got {v!r}")
    if method == "restart":
        cur = dict(gains)
        res = None
        for k in range(int(restarts)):
            levels = {g: [cur[g] * (1 - spread), cur[g], cur[g] * (1 + spread)] for g in names}
            res = run_taguchi(evaluate, levels, rho_d, iterations, tol=tol, logger=logger)
            cur = res.gains
            log.info("restart %d: |rho|max = %.10f, gains %s", k + 1, res.rho_max, cur)
            if res.converged:
                break
        ok = bool(res.converged)
        msg = (f"restart {k + 1}: |rho|max within {tol:g} of rho_d" if ok else
               f"no restart of {int(restarts)} reached |rho|max within {tol:g} of rho_d = {rho_d:g} "
               f"(|rho|max = {res.rho_max:.10g})")
        if not ok:
            log.warning("refinement (restart) failed: %s", msg)
        return {"gains": cur, "rho_max": res.rho_max, "liouville_residual": res.liouville_residual,
                "converged": res.converged, "method": method, "evaluations": 9 * iterations * (k + 1),
                "refine_success": ok, "message": msg, "start_clamped": []}
    if method == "newton":
        from .nearest import correct_gains

        if gradient is None:
            raise ConfigError("refinement `newton` needs the exact gradient of |rho|max (`gradient`)")
        start = {g: float(v) for g, v in gains.items()}
        clamped = [g for g, v in start.items() if not v > 0]
        if clamped:
            log.warning("newton: starting gains %s are <= 0 and cannot be refined in logarithms; they start from %g",
                        clamped, GAIN_FLOOR)
            start = {g: (v if v > 0 else GAIN_FLOOR) for g, v in start.items()}
        r = correct_gains(evaluate, start, rho_d, tol=tol, max_newton=int(max_newton), gradient=gradient)
        ok = bool(r["converged"])
        msg = (f"{r['iterations']} Newton steps with the exact gradient: |rho|max within {tol:g} of rho_d" if ok else
               f"{r['iterations']} Newton steps did not reach |rho|max within {tol:g} of rho_d = {rho_d:g} "
               f"(|rho|max = {r['rho_max']:.10g})")
        if clamped:
            msg += f"; starting gains {clamped} <= 0 replaced by {GAIN_FLOOR:g}"
        log.info("newton: %d steps, %d gain sets, |rho|max = %.10f, gains %s", r["iterations"], r["evaluations"],
                 r["rho_max"], r["gains"])
        if not ok:
            log.warning("refinement (newton) failed: %s", msg)
        return {"gains": r["gains"], "rho_max": r["rho_max"], "liouville_residual": r["liouville_residual"],
                "converged": ok, "method": method, "evaluations": r["evaluations"], "refine_success": ok,
                "message": msg, "start_clamped": clamped}
    if method == "nelder_mead":
        from scipy.optimize import minimize

        start = np.array([gains[g] for g in names], dtype=float)
        clamped = [g for g, v in zip(names, start) if not v > 0]
        if clamped:
            log.warning("nelder_mead: starting gains %s are <= 0 (%s) and cannot be refined in logarithms; "
                        "they start from %g instead", clamped, {g: gains[g] for g in clamped}, GAIN_FLOOR)
        x0 = np.log(np.where(start > 0, start, GAIN_FLOOR))
        count = [0]

        def f(x):
            count[0] += 1
            r = evaluate({g: np.array([np.exp(v)]) for g, v in zip(names, x)})
            return float((np.asarray(r.rho_max)[0] - rho_d) ** 2)

        opt = minimize(f, x0, method="Nelder-Mead",
                       options={"xatol": 1e-12, "fatol": (tol * 1e-3) ** 2, "maxfev": int(maxiter)})
        best = {g: float(np.exp(v)) for g, v in zip(names, opt.x)}
        r = evaluate({g: np.array([v]) for g, v in best.items()})
        rho = float(np.asarray(r.rho_max)[0])
        converged = bool(abs(rho - rho_d) <= tol)
        ok = bool(opt.success) and converged
        msg = str(opt.message)
        if opt.success and not converged:
            msg += f"; but |rho|max = {rho:.10g} is not within {tol:g} of rho_d = {rho_d:g}"
        if clamped:
            msg += f"; starting gains {clamped} <= 0 replaced by {GAIN_FLOOR:g}"
        log.info("nelder_mead: %d evaluations, |rho|max = %.10f, gains %s", count[0], rho, best)
        if not ok:
            log.warning("refinement (nelder_mead) failed: %s", msg)
        return {"gains": best, "rho_max": rho, "liouville_residual": float(np.asarray(r.liouville_residual)[0]),
                "converged": converged, "method": method, "evaluations": count[0],
                "refine_success": ok, "message": msg, "start_clamped": clamped}
    raise ConfigError(f"refinement `method` must be 'newton', 'restart' or 'nelder_mead'; got {method!r}")
