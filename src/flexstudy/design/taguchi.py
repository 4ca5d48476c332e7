"""Iterated Taguchi design of PD gains on an L9(3^4) orthogonal array.

Single-link paper Section III.B (steps 1-6) and T-R paper Section 3.3:

1. three levels per factor (gain);
2. :math:`|\\rho|_{\\max}` of every trial of the L9 array (columns 1..F for F <= 4 factors);
3. SNR :math:`\\eta_j = -10\\log_{10}(|\\rho|_{\\max,j} - \\rho_d)^2` (eq. 49);
4. mean SNR per level of each factor (ANOM);
5. the level with the largest mean SNR becomes the new middle level and the
   new spacing is half the old gap next to it (the rule under Table III, which
   halves the spacing whichever level wins);
6. repeat for a fixed number of iterations.

The array comes from pyDOE3 (``L9(3^4)``, its data file).  The design is generic in the
number of factors (2 for the single-link arm, 4 for the T-R arm).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["l9_array", "snr", "level_means", "refine_levels", "TaguchiResult", "run_taguchi"]

log = logging.getLogger(__name__)

#: SNR cap: |rho - rho_d| below 1e-15 is indistinguishable from zero in double precision
_SNR_FLOOR = 1e-15


def l9_array(n_factors: int) -> np.ndarray:
    """The L9(3^4) array restricted to its first ``n_factors`` columns, levels coded 0, 1, 2.

    Returns
    -------
    ndarray of int, shape (9, n_factors)
    """
    if not 1 <= n_factors <= 4:
        raise ConfigError(f"an L9 array holds 1 to 4 factors; got {n_factors}")
    return _pydoe3_l9()[:, :n_factors]


def _pydoe3_l9() -> np.ndarray:
    """pyDOE3's L9(3^4) array, read from its data file ``orthogonal_arrays/L_9_3_4.oa`` (levels 1..3 there).

    ``import pyDOE3`` imports every design of the package and scipy.stats with them (~0.7 s per
    process, most of a design job's start-up); the file is the one ``pyDOE3.get_orthogonal_array``
    returns (tests/test_taguchi.py compares the two).
    """
    import importlib.util
    from pathlib import Path

    spec = importlib.util.find_spec("pyDOE3")  # locates the package without running its __init__
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("pyDOE3 is not installed (see environment.txt)")
    path = Path(list(spec.submodule_search_locations)[0]) / "orthogonal_arrays" / "L_9_3_4.oa"
    return np.loadtxt(path, dtype=int, ndmin=2) - 1


def snr(rho_max, rho_d: float) -> np.ndarray:
    """Nominal-the-best SNR of eq. (49), dB: :math:`-10\\log_{10}(|\\rho|_{\\max} - \\rho_d)^2`.

    A deviation below 1e-15 is treated as 1e-15 (300 dB) so the SNR stays finite.
    """
    d = np.maximum(np.abs(np.asarray(rho_max, dtype=float) - rho_d), _SNR_FLOOR)
    return -20.0 * np.log10(d)


def level_means(eta: np.ndarray, design: np.ndarray) -> np.ndarray:
    """Mean SNR per level of every factor (ANOM), shape (n_factors, 3)."""
    out = np.empty((design.shape[1], 3))
    for f in range(design.shape[1]):
        for lv in range(3):
            out[f, lv] = eta[design[:, f] == lv].mean()
    return out


def refine_levels(levels: np.ndarray, best: int) -> np.ndarray:
    """New levels after choosing level ``best`` (0, 1, 2) of one factor (rule under Table III).

    Level 1 optimal: (l1 - (l2-l1)/2, l1, l1 + (l2-l1)/2); level 2: (l2 - (l2-l1)/2, l2,
    l2 + (l3-l2)/2); level 3: (l3 - (l3-l2)/2, l3, l3 + (l3-l2)/2).
    """
    l1, l2, l3 = (float(v) for v in levels)
    if best == 0:
        d = (l2 - l1) / 2.0
        return np.array([l1 - d, l1, l1 + d])
    if best == 1:
        return np.array([l2 - (l2 - l1) / 2.0, l2, l2 + (l3 - l2) / 2.0])
    if best == 2:
        d = (l3 - l2) / 2.0
        return np.array([l3 - d, l3, l3 + d])
    raise ConfigError(f"`best` must be 0, 1 or 2; got {best!r}")


@dataclass
class TaguchiResult:
    """Outcome of an iterated Taguchi design.

    Attributes
    ----------
    factors : list of str
        Gain names in design order.
    trials : list of dict
        One record per trial of every iteration: iteration, trial, the gains,
        the level codes, rho_max, rho_max_error_estimate, snr, liouville_residual, steps.
    iterations : list of dict
        One record per iteration: the levels used, the mean SNR per level,
        the chosen levels, the best mean SNR per factor.
    gains : dict
        Final gains: the optimal level values of the last iteration.
    rho_max : float
        :math:`|\\rho|_{\\max}` of the final gains.
    liouville_residual : float
        Of the final gains' Floquet result.
    converged : bool
        ``|rho_max - rho_d| <= tol``.
    """

    factors: list
    rho_d: float
    trials: list
    iterations: list
    gains: dict
    rho_max: float
    liouville_residual: float
    converged: bool
    tol: float


def run_taguchi(evaluate, initial_levels: dict, rho_d: float, iterations: int, tol: float = 1e-6,
                logger: logging.Logger | None = None) -> TaguchiResult:
    """Run the iterated L9 Taguchi design.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(gains)`` with ``gains`` a dict of arrays (9,) returns an object
        with arrays ``rho_max`` and ``liouville_residual`` (and optionally ``steps_used`` and
        ``error_estimate``),
        e.g. :func:`flexstudy.engine.stability.floquet` bound to an arm and Omega.
    initial_levels : dict
        ``{gain: [level1, level2, level3]}`` in factor order (Table II / Table 3).
    rho_d : float
        Target :math:`\\rho_d` in (0, 1).
    iterations : int
        Number of L9 iterations (60 in the papers).
    tol : float
        ``converged`` means the final :math:`|\\rho|_{\\max}` is within ``tol`` of :math:`\\rho_d`.
    logger : logging.Logger, optional
        Receives one progress line per iteration.

    Returns
    -------
    TaguchiResult
    """
    factors = list(initial_levels)
    for f in factors:
        v = np.asarray(initial_levels[f], dtype=float).ravel()
        if v.size != 3 or not np.all(np.isfinite(v)) or not np.all(np.diff(v) > 0):
            raise ConfigError(f"initial levels of `{f}` must be three increasing finite numbers; got {initial_levels[f]!r}")
    levels = np.array([np.asarray(initial_levels[f], dtype=float).ravel() for f in factors])
    if levels.shape != (len(factors), 3) or not np.all(np.diff(levels, axis=1) > 0):
        raise ConfigError(f"initial levels must be three increasing numbers per factor; got {initial_levels!r}")
    if not 0 < rho_d < 1:
        raise ConfigError(f"`rho_d` must lie in (0, 1); got {rho_d!r}")
    logger = logger or log
    design = l9_array(len(factors))
    trials, iters = [], []
    for it in range(1, int(iterations) + 1):
        gains = {f: levels[i][design[:, i]] for i, f in enumerate(factors)}
        res = evaluate(gains)
        rho = np.asarray(res.rho_max, dtype=float)
        eta = snr(rho, rho_d)
        steps = getattr(res, "steps_used", np.zeros(9, dtype=int))
        err = getattr(res, "error_estimate", np.full(9, np.nan))
        for j in range(9):
            rec = {"iteration": it, "trial": j + 1}
            rec.update({f: float(gains[f][j]) for f in factors})
            rec.update({f"level_{f}": int(design[j, i]) + 1 for i, f in enumerate(factors)})
            rec.update(rho_max=float(rho[j]), rho_max_error_estimate=float(err[j]), snr=float(eta[j]),
                       liouville_residual=float(res.liouville_residual[j]), steps=int(steps[j]))
            trials.append(rec)
        means = level_means(eta, design)
        best = means.argmax(axis=1)
        iters.append({
            "iteration": it,
            "levels": {f: levels[i].tolist() for i, f in enumerate(factors)},
            "mean_snr": {f: means[i].tolist() for i, f in enumerate(factors)},
            "best_level": {f: int(best[i]) + 1 for i, f in enumerate(factors)},
            "best_snr": {f: float(means[i, best[i]]) for i, f in enumerate(factors)},
            "best_trial_rho_max": float(rho[np.argmax(eta)]),
        })
        levels = np.array([refine_levels(levels[i], best[i]) for i in range(len(factors))])
        logger.info(
            "iteration %d/%d: best trial |rho|max = %.10f, next middle levels %s",
            it, iterations, rho[np.argmax(eta)],
            ", ".join(f"{f}={levels[i][1]:.6g}" for i, f in enumerate(factors)),
        )
    final = {f: float(levels[i][1]) for i, f in enumerate(factors)}
    res = evaluate({f: np.array([v]) for f, v in final.items()})
    rho_final = float(np.asarray(res.rho_max)[0])
    return TaguchiResult(
        factors=factors, rho_d=float(rho_d), trials=trials, iterations=iters, gains=final,
        rho_max=rho_final, liouville_residual=float(np.asarray(res.liouville_residual)[0]),
        converged=bool(abs(rho_final - rho_d) <= tol), tol=float(tol),
    )
