"""Gains scheduled over the excitation frequency: a design at every Omega of a grid, by continuation.

The papers design one gain set per :math:`\\Omega`.  A controller that runs at
any :math:`\\Omega` of a range needs gains :math:`k(\\Omega)` that meet the target at
every :math:`\\Omega` and change smoothly with it, so they can be interpolated.
:func:`gain_schedule` designs them at the n points of a grid by continuation:

1. **Seed.**  The march starts at one grid point from a known design: the case
   design whose target is closest to the schedule's (or, with no case designs,
   the iterated Taguchi design at the first grid point), corrected to the
   schedule's target at that :math:`\\Omega` by step 2.
2. **Correction (selection rule).**  The target :math:`|\\rho|_{\\max}(k) = \\rho_d` is one
   scalar equation in several gains, so it defines a level set, not a point.
   The gains at :math:`\\Omega_j` are chosen as the point of that level set reached
   from the neighbour's gains :math:`k_{j\\mp1}` by *minimum-norm Newton steps in the
   logarithms of the gains*: with :math:`x = \\ln k` and
   :math:`f(x) = \\ln|\\rho|_{\\max}(e^x;\\Omega_j) - \\ln\\rho_d`,

   .. math::
       x \\leftarrow x - \\frac{f(x)}{\\|\\nabla f(x)\\|^2}\\,\\nabla f(x),

   the smallest change of :math:`\\ln k` that zeroes the linearized :math:`f`
   (the exact gradient of :math:`|\\rho|_{\\max}`, :func:`flexstudy.design.nearest.ln_gradient`; halved
   while :math:`|f|` does not decrease).  To first order this is the point of the level set nearest to
   the neighbour in relative gain change, so the selection is deterministic,
   dimensionless (no gain dominates because of its unit) and smooth in
   :math:`\\Omega` wherever :math:`|\\rho|_{\\max}` is differentiable.
3. **March** outward from the seed, each point from its neighbour.
4. **Fallback.**  Where the correction does not reach :math:`|\\,|\\rho|_{\\max} - \\rho_d| \\le`
   ``tol`` within ``max_newton`` steps, the iterated Taguchi design at that
   :math:`\\Omega` is run (with the configured refinement if it stalls), and the
   candidate closest to the target is kept.  A point that still misses the target
   is kept with ``converged = False`` (it is flagged in the figure) and the march
   continues from it.

Every point carries the Liouville residual of its final Floquet evaluation.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from .nearest import correct_gains, ln_gradient, nearest_design
from .refine import refine_gains
from ..engine.stability import floquet
from .taguchi import run_taguchi
from .targets import decay_rate

__all__ = ["correct_gains", "gain_schedule", "rule_schedule", "seed_from_cases"]

log = logging.getLogger(__name__)

#: the fallback's Taguchi iterations are not logged line by line
_QUIET = logging.getLogger("flexstudy.design.schedule.fallback")
_QUIET.setLevel(logging.WARNING)


def _fallback(evaluate, levels, rho_d, iterations, tol, refine, logger, gradient=None):
    res = run_taguchi(evaluate, levels, rho_d, iterations, tol=tol, logger=_QUIET)
    out = {"gains": res.gains, "rho_max": res.rho_max, "liouville_residual": res.liouville_residual,
           "converged": res.converged, "method": "taguchi", "evaluations": 9 * iterations + 1, "iterations": 0}
    if not res.converged and refine:
        ref = refine_gains(evaluate, res.gains, rho_d, tol=tol, logger=logger, gradient=gradient, **refine)
        if abs(ref["rho_max"] - rho_d) < abs(out["rho_max"] - rho_d):
            out = {**ref, "method": f"taguchi+{ref['method']}", "evaluations": out["evaluations"] + ref["evaluations"],
                   "iterations": 0}
    return out


def seed_from_cases(cases: dict, omegas, rho_d) -> tuple[int, str, dict] | None:
    """Pick the seed of a schedule among case designs.

    Parameters
    ----------
    cases : dict
        ``{case: {"omega": float, "rho_d": float, "gains": dict}}``.
    omegas, rho_d : array_like
        The schedule's grid (rad/s) and target per grid point.

    Returns
    -------
    (index, case, gains) or None
        The case inside the grid's range whose target differs least from the schedule's target at
        the nearest grid point (ties: the lower Omega), that grid point's index and the case's gains.
    """
    omegas, rho_d = np.asarray(omegas, dtype=float), np.asarray(rho_d, dtype=float)
    best = None
    for cid, c in cases.items():
        if not omegas.min() - 1e-12 <= c["omega"] <= omegas.max() + 1e-12:
            continue
        j = int(np.argmin(np.abs(omegas - c["omega"])))
        key = (abs(c["rho_d"] - rho_d[j]), c["omega"], cid)
        if best is None or key < best[0]:
            best = (key, j, cid, dict(c["gains"]))
    return None if best is None else best[1:]


def gain_schedule(arm, omegas, rho_d, levels: dict, iterations: int = 60, tol: float = 1e-6, max_newton: int = 12,
                  refine: dict | None = None, cases: dict | None = None, engine: dict | None = None,
                  logger: logging.Logger | None = None) -> pd.DataFrame:
    """Design gains at every Omega of a grid by continuation from a seed (module docstring).

    Parameters
    ----------
    arm : ArmModel
    omegas : array_like, shape (n,)
        Increasing :math:`\\Omega` values, rad/s.
    rho_d : float or array_like, shape (n,)
        Target per point (a fixed :math:`\\rho_d`, or :math:`e^{\\sigma_d T}` for a decay-rate target).
    levels : dict
        Initial Taguchi levels of the fallback design (and of the seed when ``cases`` is empty).
    iterations : int
        Taguchi iterations of the fallback.
    tol, max_newton
        As in :func:`correct_gains`.
    refine : dict, optional
        Refinement of a stalled fallback design (:func:`flexstudy.design.refine.refine_gains`).
    cases : dict, optional
        Case designs ``{case: {"omega", "rho_d", "gains"}}`` to seed from (:func:`seed_from_cases`).
    engine : dict, optional
        Keyword arguments of :func:`flexstudy.engine.stability.floquet` (e.g. ``steps``).
    logger : logging.Logger, optional

    Returns
    -------
    DataFrame
        One row per Omega: omega (rad/s), omega_over_pi, rho_d, decay_rate_d (1/s), one column per
        gain, rho_max, decay_rate (1/s), distance (rho_max - rho_d), converged, method
        ("seed:<case>", "continuation", "taguchi", "taguchi+<refinement>"), newton_iterations,
        evaluations, liouville_residual.
    """
    logger = logger or log
    omegas = np.asarray(omegas, dtype=float)
    n = omegas.size
    targets = np.broadcast_to(np.asarray(rho_d, dtype=float), (n,)).copy()
    names = list(arm.gain_names)
    kw = dict(engine or {})

    def evaluator(w):
        return lambda gains: floquet(arm, float(w), gains, **kw)

    rows = [None] * n
    seed = seed_from_cases(cases or {}, omegas, targets)
    if seed is None:
        j0 = 0
        start = _fallback(evaluator(omegas[0]), levels, targets[0], iterations, tol, refine, logger,
                          gradient=None if kw.get("steps") is not None else ln_gradient(arm, float(omegas[0]), kw.get("tol")))
        start_gains, seed_label = start["gains"], "taguchi"
    else:
        j0, cid, start_gains = seed
        seed_label = f"seed:{cid}"
    order = [j0] + list(range(j0 + 1, n)) + list(range(j0 - 1, -1, -1))
    prev = {}
    for j in order:
        nb = start_gains if j == j0 else prev[j - 1 if j > j0 else j + 1]
        ev = evaluator(omegas[j])
        grad = None if kw.get("steps") is not None else ln_gradient(arm, float(omegas[j]), kw.get("tol"))
        res = correct_gains(ev, nb, targets[j], tol=tol, max_newton=max_newton, gradient=grad)
        method = seed_label if j == j0 else "continuation"
        if not res["converged"]:
            fb = _fallback(ev, levels, targets[j], iterations, tol, refine, logger, gradient=grad)
            logger.info("Omega/pi = %.6g: continuation stopped at |rho|max = %.10g (target %.6g); fallback %s: %.10g",
                        omegas[j] / math.pi, res["rho_max"], targets[j], fb["method"], fb["rho_max"])
            evaluations = res["evaluations"] + fb["evaluations"]
            if abs(fb["rho_max"] - targets[j]) < abs(res["rho_max"] - targets[j]):
                res, method = fb, fb["method"]
            res = {**res, "evaluations": evaluations}
        prev[j] = res["gains"]
        row = {"omega": float(omegas[j]), "omega_over_pi": float(omegas[j] / math.pi), "rho_d": float(targets[j]),
               "decay_rate_d": float(decay_rate(targets[j], omegas[j]))}
        row.update({g: float(res["gains"][g]) for g in names})
        row.update(rho_max=float(res["rho_max"]), decay_rate=float(decay_rate(res["rho_max"], omegas[j])),
                   distance=float(res["rho_max"] - targets[j]), converged=bool(res["converged"]), method=method,
                   newton_iterations=int(res.get("iterations", 0)), evaluations=int(res["evaluations"]),
                   liouville_residual=float(res["liouville_residual"]))
        rows[j] = row
        logger.info("Omega/pi = %8.4f: %s |rho|max = %.10f (target %.6f) %s, %d Newton steps",
                    omegas[j] / math.pi, ", ".join(f"{g}={row[g]:.6g}" for g in names), row["rho_max"],
                    targets[j], method, row["newton_iterations"])
    return pd.DataFrame(rows)


def rule_schedule(arm, omegas, rho_d, rule: dict, logger: logging.Logger | None = None) -> pd.DataFrame:
    """Gains at every Omega of a grid by the sweeps' design rule: at each Omega on its own, the gain set on
    the target nearest in ln k to ``rule["reference"]`` inside ``rule["box"]``
    (:func:`flexstudy.design.nearest.nearest_design`), so the schedule does not depend on where it starts.

    Returns the columns of :func:`gain_schedule` (``method`` = ``"nearest"``) and ``distance_ln`` and
    ``reason``.
    """
    logger = logger or log
    omegas = np.asarray(omegas, dtype=float)
    targets = np.broadcast_to(np.asarray(rho_d, dtype=float), omegas.shape)
    names = list(arm.gain_names)
    rows = []
    for w, rd in zip(omegas, targets):
        r = nearest_design(arm, float(w), float(rd), rule)
        row = {"omega": float(w), "omega_over_pi": float(w / math.pi), "rho_d": float(rd),
               "decay_rate_d": float(decay_rate(rd, w))}
        row.update({g: r["gains"][g] for g in names})
        row.update(rho_max=r["rho_max"], decay_rate=float(decay_rate(r["rho_max"], w)),
                   distance=float(r["rho_max"] - rd), converged=r["converged"], method="nearest",
                   newton_iterations=r["iterations"], evaluations=r["evaluations"],
                   liouville_residual=r["liouville_residual"], distance_ln=r["distance_ln"], reason=r["reason"])
        rows.append(row)
        logger.info("Omega/pi = %8.4f: %s |rho|max = %.10f (target %.6f) nearest, %s", w / math.pi,
                    ", ".join(f"{g}={row[g]:.6g}" for g in names), row["rho_max"], rd,
                    "converged" if r["converged"] else r["reason"])
    return pd.DataFrame(rows)
