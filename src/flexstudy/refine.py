"""Optional refinement of gains where the plain Taguchi iteration stalls above rho_d.

Two documented ways, applied only when a case configures them; the Taguchi
result is always kept beside the refined one:

* ``restart``: rerun the iterated L9 design with levels restarted around the
  stalled gains, (1 - s, 1, 1 + s) times each gain, with ``s`` the configured
  spread (0.5 by default), up to ``restarts`` times;
* ``nelder_mead``: minimize :math:`(|\\rho|_{\\max}(k) - \\rho_d)^2` over the
  logarithms of the gains with scipy's Nelder-Mead, from the stalled gains.
"""

from __future__ import annotations

import numpy as np

from .errors import ConfigError
from .taguchi import run_taguchi

__all__ = ["refine_gains"]


def refine_gains(evaluate, gains: dict, rho_d: float, method: str, tol: float = 1e-6, iterations: int = 60,
                 restarts: int = 3, spread: float = 0.5, maxiter: int = 2000, logger=None) -> dict:
    """Refine stalled gains towards :math:`|\\rho|_{\\max} = \\rho_d`.

    Parameters
    ----------
    evaluate : callable
        As for :func:`flexstudy.taguchi.run_taguchi`.
    gains : dict
        Starting gains ``{name: float}`` (the Taguchi result).
    rho_d : float
    method : {"restart", "nelder_mead"}
    tol : float
        Convergence tolerance on :math:`|\\rho|_{\\max} - \\rho_d`.
    iterations, restarts, spread
        Settings of ``restart``.
    maxiter
        Function evaluations allowed to ``nelder_mead``.

    Returns
    -------
    dict
        ``gains``, ``rho_max``, ``liouville_residual``, ``converged``, ``method``, ``evaluations``.
    """
    names = list(gains)
    if method == "restart":
        cur = dict(gains)
        res = None
        for k in range(int(restarts)):
            levels = {g: [cur[g] * (1 - spread), cur[g], cur[g] * (1 + spread)] for g in names}
            res = run_taguchi(evaluate, levels, rho_d, iterations, tol=tol, logger=logger)
            cur = res.gains
            if logger:
                logger.info("restart %d: |rho|max = %.10f, gains %s", k + 1, res.rho_max, cur)
            if res.converged:
                break
        return {"gains": cur, "rho_max": res.rho_max, "liouville_residual": res.liouville_residual,
                "converged": res.converged, "method": method, "evaluations": 9 * iterations * (k + 1)}
    if method == "nelder_mead":
        from scipy.optimize import minimize

        x0 = np.log(np.maximum([gains[g] for g in names], 1e-12))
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
        if logger:
            logger.info("nelder_mead: %d evaluations, |rho|max = %.10f, gains %s", count[0], rho, best)
        return {"gains": best, "rho_max": rho, "liouville_residual": float(np.asarray(r.liouville_residual)[0]),
                "converged": bool(abs(rho - rho_d) <= tol), "method": method, "evaluations": count[0]}
    raise ConfigError(f"refinement `method` must be 'restart' or 'nelder_mead'; got {method!r}")
