"""The fastest decay each Omega allows: the smallest |rho|max within the gain box of the Taguchi design.

The papers pick :math:`\\rho_d` by hand.  Whether it was demanding or easy, and
where a target is infeasible, is answered by the smallest :math:`|\\rho|_{\\max}`
the PD law can reach at that :math:`\\Omega`, within the region of gains the Taguchi
design explores:

* **gain box**: per gain, from the smallest to the largest positive level value
  the iterated Taguchi design visited (its ``taguchi_levels`` table, which
  contains the initial levels), widened to contain the designed gains; the search
  runs in :math:`\\ln k` inside that box;
* **start points**: the designed gains, the paper's gains where given, and a
  scrambled Sobol sample of ``candidates`` points of the box, evaluated in one
  batched engine call; the ``starts`` best distinct points start
* **a bounded compass (pattern) search** on :math:`\\ln|\\rho|_{\\max}`, all starts in
  one batch per iteration: each start polls :math:`\\pm h` along every
  :math:`\\ln k_i` (clipped to the box), moves to its best improving poll, or halves
  :math:`h` when none improves, until :math:`h <` ``xtol`` or ``maxiter`` iterations.
  :math:`|\\rho|_{\\max}` is not differentiable where two multipliers have equal modulus,
  which is typically where its minimum lies, so a derivative-free method is used;
* **check**: the best point is re-evaluated by :func:`flexstudy.engine.stability.floquet`
  (its Liouville residual is reported).

Because the designed gains are a start point and the search only accepts
improvements, :math:`\\rho_{\\min}` is never above the designed :math:`|\\rho|_{\\max}`.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from ..engine.stability import floquet
from .targets import decay_rate

__all__ = ["gain_box", "fastest_decay", "fastest_table"]

log = logging.getLogger(__name__)


def gain_box(levels: pd.DataFrame, names, extra=()) -> dict:
    """Per gain ``(low, high)``: the positive level values of a ``taguchi_levels`` table and ``extra`` gain sets.

    Parameters
    ----------
    levels : DataFrame
        ``taguchi_levels`` table (columns factor, value).
    names : list of str
        Gain names.
    extra : iterable of dict
        Gain sets the box must contain (e.g. the designed gains).
    """
    box = {}
    for g in names:
        vals = levels.loc[levels["factor"] == g, "value"].to_numpy(dtype=float)
        vals = list(vals[vals > 0]) + [float(e[g]) for e in extra if e and float(e[g]) > 0]
        box[g] = (float(min(vals)), float(max(vals)))
    return box


def fastest_decay(arm, omega: float, box: dict, starts_from=(), candidates: int = 64, starts: int = 4,
                  maxiter: int = 200, xtol: float = 1e-3, seed: int = 0, engine: dict | None = None,
                  logger: logging.Logger | None = None) -> dict:
    """Smallest :math:`|\\rho|_{\\max}` over a box of gains at one Omega (module docstring).

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s.
    box : dict
        ``{gain: (low, high)}``, low > 0.
    starts_from : iterable of dict
        Gain sets always used as start points (the designed gains first).
    candidates : int
        Sobol points of the box evaluated to pick further starts.
    starts : int
        Start points of the pattern search.
    maxiter : int
        Pattern-search iterations (each one batched engine call).
    xtol : float
        Final step in :math:`\\ln k`.
    seed : int
        Seed of the scrambled Sobol sequence.
    engine : dict, optional
        Options of :func:`flexstudy.engine.stability.floquet` (``tol`` defaults to
        :data:`flexstudy.design.robustness.ENGINE_TOL`).

    Returns
    -------
    dict
        ``gains``, ``rho_min``, ``liouville_residual``, ``evaluations``, ``iterations``, ``at_bound``
        (gains at a box bound), ``start_rho`` (|rho|max of the start points).
    """
    from scipy.stats import qmc

    from .robustness import engine_options

    logger = logger or log
    kw = engine_options(engine)
    names = list(arm.gain_names)
    g = len(names)
    lo = np.log([box[n][0] for n in names])
    hi = np.log([box[n][1] for n in names])
    evals = 0

    def rho(X):
        nonlocal evals
        evals += X.shape[0]
        r = floquet(arm, omega, {n: np.exp(X[:, i]) for i, n in enumerate(names)}, **kw)
        return np.log(np.asarray(r.rho_max, dtype=float))

    fixed = [np.clip(np.log([float(s[n]) for n in names]), lo, hi) for s in starts_from if s]
    sob = qmc.Sobol(d=g, scramble=True, seed=seed).random(int(candidates))
    X0 = np.vstack(fixed + [lo + sob * (hi - lo)])
    f0 = rho(X0)
    order = np.argsort(f0, kind="stable")
    pick = [0] if fixed else []  # the designed gains always start
    for i in order:
        if len(pick) >= starts:
            break
        if all(np.max(np.abs(X0[i] - X0[j])) > 1e-9 for j in pick):
            pick.append(int(i))
    X, F = X0[pick].copy(), f0[pick].copy()
    h = np.full(len(pick), 0.125 * max(float(np.max(hi - lo)), 1e-3))
    eye = np.vstack([np.eye(g), -np.eye(g)])
    it = 0
    while it < maxiter and np.any(h >= xtol):
        it += 1
        act = np.where(h >= xtol)[0]
        polls = np.clip(X[act, None, :] + h[act, None, None] * eye[None], lo, hi)  # (a, 2g, g)
        fp = rho(polls.reshape(-1, g)).reshape(len(act), 2 * g)
        best = np.argmin(fp, axis=1)
        for k, a in enumerate(act):
            if fp[k, best[k]] < F[a] - 1e-12:
                X[a], F[a] = polls[k, best[k]], fp[k, best[k]]
            else:
                h[a] *= 0.5
    b = int(np.argmin(F))
    gains = {n: float(np.exp(X[b, i])) for i, n in enumerate(names)}
    chk = floquet(arm, omega, {n: np.array([v]) for n, v in gains.items()}, **kw)
    rho_min = float(chk.rho_max[0])
    at_bound = [n for i, n in enumerate(names) if X[b, i] <= lo[i] + 1e-12 or X[b, i] >= hi[i] - 1e-12]
    logger.info("Omega = %.6g rad/s: rho_min = %.10g at %s (%d evaluations, %d iterations; at the box bound: %s)",
                omega, rho_min, gains, evals, it, at_bound or "none")
    return {"gains": gains, "rho_min": rho_min, "liouville_residual": float(chk.liouville_residual[0]),
            "evaluations": evals + 1, "iterations": it, "at_bound": at_bound,
            "start_rho": np.exp(f0[pick]).tolist()}


def fastest_table(arm, cases: dict, logger: logging.Logger | None = None, **kw) -> pd.DataFrame:
    """:func:`fastest_decay` for every case of a study, as one tidy table.

    Parameters
    ----------
    cases : dict
        ``{case: {"omega", "rho_d", "designed": gains, "rho_max": designed |rho|max, "levels": taguchi_levels
        table, "paper": gains or None}}``.

    Returns
    -------
    DataFrame
        case, omega (rad/s), omega_over_pi, rho_d, decay_rate_d (1/s), rho_max_designed, the gains,
        rho_min, decay_rate (1/s, of rho_min), box_<gain>_low / _high, at_bound, evaluations,
        liouville_residual.
    """
    rows = []
    names = list(arm.gain_names)
    for cid, c in cases.items():
        box = gain_box(c["levels"], names, extra=[c["designed"]])
        res = fastest_decay(arm, c["omega"], box, starts_from=[c["designed"], c.get("paper")], logger=logger, **kw)
        row = {"case": cid, "omega": float(c["omega"]), "omega_over_pi": float(c["omega"] / math.pi),
               "rho_d": float(c["rho_d"]), "decay_rate_d": float(decay_rate(c["rho_d"], c["omega"])),
               "rho_max_designed": float(c["rho_max"])}
        row.update({n: res["gains"][n] for n in names})
        row.update(rho_min=res["rho_min"], decay_rate=float(decay_rate(res["rho_min"], c["omega"])))
        for n in names:
            row[f"box_{n}_low"], row[f"box_{n}_high"] = box[n]
        row.update(at_bound=",".join(res["at_bound"]), evaluations=int(res["evaluations"]),
                   liouville_residual=res["liouville_residual"])
        rows.append(row)
    return pd.DataFrame(rows)


