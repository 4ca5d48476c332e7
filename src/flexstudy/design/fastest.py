"""The fastest decay each Omega allows within a box of gains the user states: a nonsmooth quasi-Newton search.

The papers pick :math:`\\rho_d` by hand.  Whether it was demanding or easy is answered by the
smallest :math:`|\\rho|_{\\max}` the PD law reaches at that :math:`\\Omega` within a box of gains
stated in the configuration (``fastest_decay.box``: physical limits of the drive, never the
levels a Taguchi design happened to visit), optionally under a limit on the peak actuator torque
of the periodic response:

* **objective**: :math:`f(x) = \\ln|\\rho|_{\\max}(e^x)` in :math:`x = \\ln k`, with its exact
  gradient from :func:`flexstudy.engine.sensitivity.rho_sensitivity` (the gradient of the
  largest multiplier; :math:`f` is nonsmooth where two multipliers share the largest modulus,
  which is where its minimum typically lies);
* **method**: BFGS with an inexact weak-Wolfe line search (bisection and doubling), the method
  Lewis and Overton show to converge on nonsmooth functions such as spectral radii (HANSO's
  first phase), with the box handled by projection (variables at a bound whose gradient points
  outward are held there; the inverse Hessian is reset when that set changes); every start in
  one batched evaluation per line-search trial;
* **starts**: the given gain sets (e.g. the designed and the paper's gains) and the best of
  ``candidates`` scrambled Sobol points of the box (one batched value call), ``starts`` in all;
* **torque limit** (optional, N m): a trial point whose periodic response exceeds the limit is
  rejected by the line search (the feasible set is approached from inside);
* **polish** (optional, ``polish: {starts, evaluations, sigma, popsize, refine, hops}``): from the best ``starts``
  distinct BFGS end points, the covariance-matrix-adaptation evolution strategy (CMA-ES, the
  maintained ``cma`` package) on the values alone, in the box, with a large population (32:
  more global than the package's default of 8, the remedy of IPOP-CMA-ES for many local minima).
  Where several multipliers coalesce at a minimum (a defective monodromy),
  :math:`|\\rho|_{\\max}` grows like :math:`\\delta^{1/m}` with the distance :math:`\\delta` from
  the coalescence: it is not Lipschitz, there are many such narrow minima, and where BFGS's line
  search gives up depends on the start and the budget (the T-R study at 4 pi: BFGS stops at
  sigma = -4.32 1/s, the polish from that end point reaches -5.91).  CMA-ES only ranks values,
  so it is invariant under any increasing transformation of the objective and treats such a cusp
  as it treats a cone.  It ranks with the engine at a fixed step count (the smallest
  :math:`64\\cdot 2^j` that gives |rho|max at its start to :data:`RANK_RTOL` of the adaptive
  value: a smooth function of the gains, unlike the adaptive count, which grows near a
  coalescence).  Optionally (``refine``, a first step in ln k), CMA-ES restarts from the polish's
  best point with a fresh covariance, that small step, :data:`REFINE_POPSIZE` and at most
  :data:`REFINE_EVALUATIONS` values, ranked like the polish at the step count of its start: the
  large population stops (``noeffectaxis``) where its covariance has grown too ill-conditioned to
  follow a narrow valley of coalescences, and the local restart goes on along it (the T-R study
  at pi); it replaces the polish's point only where it is lower at the search's tolerance.  The
  polish's best point is re-evaluated at the search's tolerance and replaces the BFGS point only
  where it is lower there.  Optionally (``hops``, with ``refine``), ``hops`` short local restarts
  (first step ``refine``, at most :data:`HOP_EVALUATIONS` values each, ranked at the coarser step
  count of :data:`HOP_RTOL`) start from random points about the best point (normal,
  :data:`HOP_RADIUS` in ln k per gain); each distinct valley they
  end in (:data:`DISTINCT_START` from the best point and from every better hop's end) is followed
  by a full local restart, which replaces the best point only where it is lower at the search's
  tolerance.  Near a minimum where multipliers coalesce, several narrow valleys run side by side,
  and which leads lowest shows only at their ends (the T-R study at pi: a valley 0.1 in ln kp2 and
  0.2 in ln kd2 from the one the polish follows goes below the engine's resolution); no hops where
  the best point is already below the resolution;
* **probe**: a brute force at :data:`PROBE_POINTS` random gains within :data:`PROBE_RADIUS` in
  :math:`\\ln k` of the result (one batched value call); if one of them decays faster by more than
  :data:`PROBE_AGREE`, the row's ``note`` says the result is not a minimum (an upper bound);
* **tolerance checks**: the slowest decay at :data:`PROBE_POINTS` random gains within
  :data:`TOLERANCE_RADIUS` in :math:`\\ln k` of the result (relative changes of 0.1 %: what gains
  held to 0.1 % can count on) and within :data:`NEEDLE_RADIUS` (one batched value call).  A minimum
  where multipliers coalesce is the tip of a needle; where even :data:`NEEDLE_RADIUS` makes the decay
  slower by more than :data:`NEEDLE_AGREE`, the result is such a needle, where the search stops on
  it decides the value found, and the row's ``note`` says so;
* **result**: the best point, re-evaluated; which gains sit on a bound, whether the
  torque limit is active (within 1 %), the active multipliers (those within
  :data:`flexstudy.engine.sensitivity.ACTIVE_RTOL` of the largest modulus) and the
  stationarity measure: the norm of the smallest element of the convex hull of the active
  multipliers' gradients projected on the free gains (0 at a Clarke-stationary point).

:math:`\\rho_{\\min}` is never above the best start's :math:`|\\rho|_{\\max}` (the search only
accepts decrease).  It is the best point found, not a proven global minimum: two budgets of
starts (e.g. 4 and 16) are compared in the tests.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from ..engine.stability import floquet
from ..errors import ConfigError
from .targets import decay_rate

__all__ = ["gain_box", "fastest_decay", "fastest_table", "bfgs_box", "cma_box", "hop_valleys", "min_norm_hull", "check_box",
           "check_polish", "check_points", "check_moduli", "result_note", "POLISH_DEFAULTS"]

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


#: Requested accuracy of |rho|max in the search (absolute below 1): ln|rho|max needs |rho|max resolved.
FASTEST_TOL = 1e-9
#: |rho|max below RESOLUTION * tol is not resolved (its relative error may reach 1 %).
RESOLUTION = 100.0
#: Weak-Wolfe constants of the line search and its largest number of trials per iteration.
_C1, _C2, _TRIALS = 1e-4, 0.9, 30
#: Torque limit active within this relative distance.
_TORQUE_ACTIVE = 1e-2
#: A start closer than this (max-norm in ln k) to one already picked is skipped: near-equal gain sets (the
#: designed and the paper's gains often differ by 0.1 %) would spend two starts on one basin.
DISTINCT_START = 0.05
#: The probe of every result: PROBE_POINTS scrambled Sobol points within PROBE_RADIUS (max-norm, ln k) of the
#: result; a decay faster by more than PROBE_AGREE (relative) there says the result is not a minimum.
PROBE_POINTS, PROBE_RADIUS, PROBE_AGREE = 64, 0.05, 0.02
#: The tolerance checks of every result, PROBE_POINTS scrambled Sobol points each (max-norm, ln k): the slowest
#: decay within TOLERANCE_RADIUS (relative gain changes of 0.1 %: what gains held to 0.1 % can count on), and
#: within NEEDLE_RADIUS, where a decay slower by more than NEEDLE_AGREE says the minimum is a needle (where the
#: search stops on it decides the value found).
TOLERANCE_RADIUS, NEEDLE_RADIUS, NEEDLE_AGREE = 1e-3, 1e-6, 0.02
#: The polish ranks at the smallest step count 64 * 2^j (at most MAX_RANK_STEPS) whose |rho|max at its start
#: agrees with the adaptive value to RANK_RTOL.
RANK_RTOL, MAX_RANK_STEPS = 1e-6, 8192
#: CMA-ES stops when its best value has moved by less than this over its recent generations (``tolfunhist``;
#: in ln|rho|max, i.e. 1e-6 / T in the decay rate).
TOLFUNHIST = 1e-6
#: The polish's defaults: end points polished, largest number of values per polish, CMA-ES's first step in ln k,
#: its population, and the first step of the local restart from its best point (0: none).
POLISH_DEFAULTS = {"starts": 1, "evaluations": 30000, "sigma": 0.3, "popsize": 32, "refine": 0.0, "hops": 0}
#: The population and the largest number of values of the polish's local restart (``refine``).
REFINE_POPSIZE, REFINE_EVALUATIONS = 32, 3000
#: The hops (``hops``): short local restarts from random points, normally distributed about the best point with
#: HOP_RADIUS in ln k per gain, of at most HOP_EVALUATIONS values each, ranked at the smallest step count 64 * 2^j
#: whose |rho|max at the best point agrees with the adaptive value to HOP_RTOL.
HOP_RADIUS, HOP_EVALUATIONS, HOP_RTOL = 0.1, 1000, 1e-4


def min_norm_hull(V: np.ndarray) -> np.ndarray:
    """The smallest-norm point of the convex hull of the rows of ``V`` (a, G) (Frank-Wolfe with exact line search)."""
    V = np.atleast_2d(np.asarray(V, dtype=float))
    w = np.zeros(V.shape[0])
    w[int(np.argmin(np.einsum("ij,ij->i", V, V)))] = 1.0
    x = w @ V
    for _ in range(500):
        i = int(np.argmin(V @ x))
        d = V[i] - x
        dd = float(d @ d)
        if dd <= 0 or -(x @ d) <= 1e-15 * max(float(x @ x), 1e-300):
            break
        gam = min(1.0, max(0.0, -(x @ d) / dd))
        w *= 1.0 - gam
        w[i] += gam
        x = w @ V
    return x


def bfgs_box(evaluate, X0, lo, hi, maxiter: int = 100, xtol: float = 1e-8, gtol: float = 1e-10,
             indexed: bool = False):
    """Minimise a (possibly nonsmooth) function over a box by BFGS with a weak-Wolfe line search, many starts at once.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(X, gradient)`` with X (p, G) returns ``f`` (p,) and, if ``gradient``, its gradient
        ``g`` (p, G) (else None); ``f = inf`` marks an infeasible point (the line search backtracks
        from it).  A trial point's gradient is asked for only where the sufficient decrease holds.
    X0 : ndarray, shape (n, G)
        Start points (inside the box).
    lo, hi : ndarray, shape (G,)
        The box.
    maxiter : int
        BFGS iterations per start.
    xtol : float
        A line search that cannot move any variable by more than this stops the start.
    gtol : float
        Norm of the projected gradient at which a start stops (a smooth minimum).
    indexed : bool
        Call ``evaluate(X, gradient, rows)`` with the starts' indices ``rows`` (into X0) of the rows of X,
        for objectives that differ between starts (e.g. one arm per start).

    Returns
    -------
    dict
        ``X`` (n, G), ``f`` (n,), ``g`` (n, G), ``iterations`` (n,), ``status`` (n,) of
        ``"gradient"``, ``"line search"``, ``"step"`` or ``"maxiter"``, ``evaluations`` (points
        evaluated), ``gradients`` (of them, with the gradient).
    """
    X = np.clip(np.array(X0, dtype=float), lo, hi)
    n, G = X.shape
    if indexed:
        call = evaluate
    else:
        def call(X_, gradient, rows):
            return evaluate(X_, gradient)
    f, g = call(X, True, np.arange(n))
    f, g = np.asarray(f, dtype=float).copy(), np.asarray(g, dtype=float).copy()
    evals, grads = n, n
    H = np.tile(np.eye(G), (n, 1, 1))
    free_prev = np.ones((n, G), dtype=bool)
    iters = np.zeros(n, dtype=int)
    status = np.array(["maxiter"] * n, dtype=object)
    run = np.isfinite(f)
    status[~run] = "infeasible start"
    while run.any():
        A = np.where(run)[0]
        at_lo = (X[A] <= lo + 1e-12) & (g[A] > 0)
        at_hi = (X[A] >= hi - 1e-12) & (g[A] < 0)
        free = ~(at_lo | at_hi)
        changed = np.any(free != free_prev[A], axis=1)
        H[A[changed]] = np.eye(G)
        free_prev[A] = free
        pg = np.where(free, g[A], 0.0)
        small = np.linalg.norm(pg, axis=1) <= gtol
        status[A[small]] = "gradient"
        run[A[small]] = False
        A, free, pg = A[~small], free[~small], pg[~small]
        if A.size == 0:
            break
        Hf = H[A] * free[:, :, None] * free[:, None, :]
        d = -np.einsum("aij,aj->ai", Hf, pg)
        bad = np.einsum("ai,ai->a", d, pg) >= 0
        H[A[bad]] = np.eye(G)
        d[bad] = -pg[bad]
        t = np.ones(A.size)
        tl, th = np.zeros(A.size), np.full(A.size, np.inf)
        pend = np.ones(A.size, dtype=bool)
        acc = np.zeros(A.size, dtype=bool)
        Xn, fn, gn = X[A].copy(), f[A].copy(), g[A].copy()
        for _ in range(_TRIALS):
            P = np.where(pend)[0]
            if P.size == 0:
                break
            raw = X[A[P]] + t[P, None] * d[P]
            Xt = np.clip(raw, lo, hi)
            clipped = np.any(raw != Xt, axis=1)  # a bound stops the step: a longer one cannot go further
            step = Xt - X[A[P]]
            tiny = np.max(np.abs(step), axis=1) < xtol
            # the value first; the gradient only where the sufficient decrease holds
            ft = np.asarray(call(Xt, False, A[P])[0], dtype=float)
            evals += P.size
            slope0 = np.einsum("ai,ai->a", g[A[P]], step)
            armijo = np.isfinite(ft) & (ft <= f[A[P]] + _C1 * slope0)
            gt = np.zeros_like(Xt)
            if armijo.any():
                fa, ga = call(Xt[armijo], True, A[P][armijo])
                ft[armijo], gt[armijo] = fa, ga
                grads += int(armijo.sum())
            wolfe = armijo & (np.einsum("ai,ai->a", np.where(np.isfinite(gt), gt, 0.0), step) >= _C2 * slope0)
            for k, a in enumerate(P.tolist()):
                if armijo[k] and (wolfe[k] or tiny[k] or clipped[k]):
                    acc[a], pend[a] = True, False
                    Xn[a], fn[a], gn[a] = Xt[k], ft[k], gt[k]
                elif tiny[k]:
                    pend[a] = False  # no acceptable step of a useful size: a (nonsmooth) minimum
                elif not armijo[k]:
                    th[a] = t[a]
                    t[a] = 0.5 * (tl[a] + th[a])
                else:
                    tl[a] = t[a]
                    t[a] = 2.0 * t[a] if not np.isfinite(th[a]) else 0.5 * (tl[a] + th[a])
        # an Armijo point found on the way is kept even if the curvature condition never held
        for a in np.where(~acc)[0].tolist():
            status[A[a]] = "line search"
            run[A[a]] = False
        for a in np.where(acc)[0].tolist():
            b = A[a]
            sv, yv = Xn[a] - X[b], gn[a] - g[b]
            sy = float(sv @ yv)
            if sy > 1e-12 * float(np.linalg.norm(sv) * np.linalg.norm(yv)):
                rho_ = 1.0 / sy
                V = np.eye(G) - rho_ * np.outer(sv, yv)
                H[b] = V @ H[b] @ V.T + rho_ * np.outer(sv, sv)
            moved = np.max(np.abs(sv))
            X[b], f[b], g[b] = Xn[a], fn[a], gn[a]
            iters[b] += 1
            if moved < xtol:
                status[b], run[b] = "step", False
            elif iters[b] >= maxiter:
                status[b], run[b] = "maxiter", False
    return {"X": X, "f": f, "g": g, "iterations": iters, "status": status, "evaluations": evals, "gradients": grads}


def cma_box(values, x0, lo, hi, sigma: float = 0.3, evaluations: int = 30000, popsize: int = 32, seed: int = 1) -> dict:
    """Minimise a function over a box by CMA-ES from ``x0``, every generation in one batched evaluation.

    Parameters
    ----------
    values : callable
        ``values(X)`` with X (p, G) returns ``f`` (p,); ``inf`` marks an infeasible point.
    x0 : ndarray, shape (G,)
        Start (the mean of the first generation), inside the box.
    lo, hi : ndarray, shape (G,)
        The box (the ``cma`` package's boundary handling).
    sigma : float
        First step size (the same units as ``x``).
    evaluations : int
        Largest number of points evaluated.
    popsize : int
        Points per generation (the ``cma`` default for G variables is 4 + 3 ln G; a larger population
        searches more globally, IPOP-CMA-ES's remedy for many local minima).
    seed : int
        Seed of the strategy's sampling.

    Returns
    -------
    dict
        ``x`` (G,), ``f`` (its value), ``evaluations``, ``status`` (the strategy's stop reasons, e.g.
        ``tolfunhist`` (the best value stopped moving, :data:`TOLFUNHIST`), ``tolx`` or ``maxfevals``:
        only the last means the budget, not the method, stopped it).
    """
    import cma

    opts = {"bounds": [list(map(float, lo)), list(map(float, hi))], "seed": int(seed), "verbose": -9,
            "verb_log": 0, "verb_disp": 0, "maxfevals": int(evaluations), "popsize": int(popsize), "tolx": 1e-12,
            "tolfun": 1e-9, "tolfunhist": TOLFUNHIST}
    es = cma.CMAEvolutionStrategy(np.clip(np.asarray(x0, dtype=float), lo, hi).tolist(), float(sigma), opts)
    n = 0
    while not es.stop():
        X = np.array(es.ask())
        f = np.asarray(values(X), dtype=float)
        n += X.shape[0]
        es.tell(list(X), np.where(np.isfinite(f), f, 1e300).tolist())
    x = np.clip(np.asarray(es.result.xbest, dtype=float), lo, hi)
    return {"x": x, "f": float(es.result.fbest), "evaluations": n, "status": ",".join(sorted(es.stop()))}


def hop_valleys(coarse, fine, x, lo, hi, hops: int, sigma: float, evaluations: int = 30000, seed: int = 0) -> list:
    """The hops of the polish (module docstring): the full local restarts of the distinct valleys that short local
    restarts from random points about ``x`` end in.

    Parameters
    ----------
    coarse, fine : callable
        ``f(X)`` with X (p, G) returns the values (p,) the hops and the full restarts rank by (``inf``: infeasible).
    x : ndarray, shape (G,)
        The best point so far.
    lo, hi : ndarray, shape (G,)
        The box.
    hops : int
        Short local restarts, each from ``x`` plus a normal vector of :data:`HOP_RADIUS` per coordinate (clipped
        to the box), first step ``sigma``, at most :data:`HOP_EVALUATIONS` values (and ``evaluations``).
    evaluations : int
        Largest number of values of one restart (with :data:`HOP_EVALUATIONS` and :data:`REFINE_EVALUATIONS`).
    seed : int
        Seed of the random start points and of the strategies' sampling.

    Returns
    -------
    list of dict
        :func:`local_restart` results (first step ``sigma``), one per hop end farther than :data:`DISTINCT_START` (max-norm) from
        ``x`` and from every better hop end; empty where there is none.
    """
    x = np.asarray(x, dtype=float)
    rng = np.random.default_rng(seed)
    ends = [cma_box(coarse, np.clip(x + rng.normal(0.0, HOP_RADIUS, x.size), lo, hi), lo, hi, sigma=sigma,
                    evaluations=min(evaluations, HOP_EVALUATIONS), popsize=REFINE_POPSIZE, seed=seed + 1 + h)
            for h in range(int(hops))]
    valleys = [x]
    for e in sorted(ends, key=lambda e: e["f"]):
        if np.isfinite(e["f"]) and all(np.max(np.abs(e["x"] - y)) > DISTINCT_START for y in valleys):
            valleys.append(e["x"])
    return [local_restart(fine, v, lo, hi, sigma, evaluations, seed + 1) for v in valleys[1:]]


def local_restart(values, x, lo, hi, sigma: float, evaluations: int = 30000, seed: int = 1) -> dict:
    """:func:`cma_box` from ``x`` with first step ``sigma``, :data:`REFINE_POPSIZE` and at most
    :data:`REFINE_EVALUATIONS` (and ``evaluations``) values: the polish's local restart (``refine``) and the full
    restart of each valley the hops end in."""
    return cma_box(values, x, lo, hi, sigma=sigma, evaluations=min(evaluations, REFINE_EVALUATIONS),
                   popsize=REFINE_POPSIZE, seed=seed)


def check_polish(polish, where: str = "fastest_decay.polish") -> dict | None:
    """The polish settings with defaults (:data:`POLISH_DEFAULTS`), None for no polish, or a ConfigError naming the key."""
    if polish is None or polish is False:
        return None
    if not isinstance(polish, dict):
        raise ConfigError(f"{where}: expected a mapping with keys {sorted(POLISH_DEFAULTS)}; got {polish!r}")
    extra = sorted(set(polish) - set(POLISH_DEFAULTS))
    if extra:
        raise ConfigError(f"{where}: unexpected keys {extra}; expected some of {sorted(POLISH_DEFAULTS)}")
    out = {**POLISH_DEFAULTS, **polish}
    # (key, the least value allowed, integer, whether the least value itself is allowed)
    for key, low, integer, closed in (("starts", 1, True, True), ("evaluations", 10, True, True),
                                      ("sigma", 0.0, False, False), ("popsize", 4, True, True),
                                      ("refine", 0.0, False, True), ("hops", 0, True, True)):
        v = out[key]
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and \
            (v >= low if closed else v > low)
        if integer:
            ok = ok and float(v) == int(v)
        if not ok:
            want = f"an integer >= {low}" if integer else f"a number {'>=' if closed else '>'} {low:g}"
            raise ConfigError(f"{where}.{key}: expected {want}; got {v!r}")
    if out["hops"] > 0 and out["refine"] == 0:
        raise ConfigError(f"{where}.hops: expected 0 where `refine` is 0 (the hops take their first step from "
                          f"`refine`); got hops {out['hops']!r} with refine 0")
    for key in ("starts", "evaluations", "popsize", "hops"):
        out[key] = int(out[key])
    return out


def _peak_torque(arm, omega, gains: dict, spec: dict | None = None) -> float:
    """Largest peak actuator torque (N m) of the periodic response for one gain set."""
    from ..response.inverse import inverse_dynamics
    from ..response.periodic import periodic_response

    spec = spec or {}
    resp = periodic_response(arm, omega, {k: float(v) for k, v in gains.items()}, points=int(spec.get("points", 201)),
                             substeps=int(spec.get("substeps", 8)))
    inv = inverse_dynamics(arm, omega, resp)
    return max(float(np.max(np.abs(inv[f"tau{j + 1}"]))) for j in range(arm.n_actuated))


def check_box(box: dict, names, where: str = "fastest_decay.box") -> dict:
    """``{gain: (low, high)}`` with 0 < low < high for every gain, or a ConfigError naming the key."""
    if not isinstance(box, dict):
        raise ConfigError(f"{where}: expected a mapping of every gain to [low, high]; got {box!r}")
    missing = [n for n in names if n not in box]
    extra = [k for k in box if k not in names]
    if missing or extra:
        raise ConfigError(f"{where}: expected exactly the gains {list(names)}; missing {missing}, unexpected {extra}")
    out = {}
    for n in names:
        v = box[n]
        try:
            low, high = (float(x) for x in v)
        except (TypeError, ValueError):
            raise ConfigError(f"{where}.{n}: expected [low, high] (numbers); got {v!r}") from None
        if not (np.isfinite(low) and np.isfinite(high) and 0 < low < high):
            raise ConfigError(f"{where}.{n}: expected 0 < low < high (the search runs in ln k); got [{low}, {high}]")
        out[n] = (low, high)
    return out


def check_in_box(gains: dict, box: dict, where: str) -> None:
    """A ConfigError naming ``where`` if a gain set lies outside the box."""
    for n, (low, high) in box.items():
        v = float(gains[n])
        if not low <= v <= high:
            raise ConfigError(f"{where}.{n}: must lie in the box [{low}, {high}]; got {v}")


def fastest_decay(arm, omega: float, box: dict, starts_from=(), candidates: int = 64, starts: int = 4,
                  maxiter: int = 100, xtol: float = 1e-6, seed: int = 0, torque_limit: float | None = None,
                  efforts: dict | None = None, engine: dict | None = None, polish: dict | None = None,
                  logger: logging.Logger | None = None) -> dict:
    """Smallest :math:`|\\rho|_{\\max}` over a user-stated box of gains at one Omega (module docstring).

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s.
    box : dict
        ``{gain: (low, high)}``, 0 < low < high (N m/rad, N m s/rad).
    starts_from : iterable of dict
        Gain sets always used as start points (clipped to the box); None entries are skipped.
    candidates : int
        Sobol points of the box evaluated (values only, one batch) to pick further starts.
    starts : int
        Start points of the search in all (a point within :data:`DISTINCT_START` in ln k of one
        already picked is skipped).
    maxiter : int
        BFGS iterations per start.
    xtol : float
        Smallest useful move in :math:`\\ln k`.
    seed : int
        Seed of the scrambled Sobol sequence.
    torque_limit : float, optional
        Largest peak actuator torque of the periodic response, N m (> 0).
    efforts : dict, optional
        ``points``, ``substeps`` of the periodic response for the torque.
    engine : dict, optional
        ``tol`` of |rho|max (default :data:`FASTEST_TOL`); the objective is
        :math:`\\ln\\max(|\\rho|_{\\max}, 100\\,tol)`, flat where the engine does not resolve it.
    polish : dict, optional
        ``starts``, ``evaluations``, ``sigma``, ``popsize``, ``refine``, ``hops`` of the CMA-ES polish (module docstring;
        :data:`POLISH_DEFAULTS`); none by default.

    Returns
    -------
    dict
        ``gains``, ``rho_min``, ``liouville_residual``, ``error_estimate``, ``evaluations`` (points
        evaluated), ``gradients`` (of them, with the gradient), ``engine_calls`` (engine solves: values,
        tangents and their refinements), ``iterations`` (BFGS's, of the start the result comes from),
        ``status`` (BFGS's stop, or ``"cma: <stop reasons>"`` where the polish gave the result,
        ``"cma: refined: <stop reasons>"`` where its local restart did, ``"cma: hopped: <stop reasons>"``
        where the local restart of a valley a hop ended in did),
        ``polished_rho`` (each polish's best |rho|max at its ranking step count), ``valleys`` (distinct
        valleys the hops ended in and followed), ``probe_rho`` (the
        smallest |rho|max of the probe, floored at the resolution like the objective; the result's own
        where no probe point meets the torque limit), ``tolerant_rho`` and ``needle_rho`` (the largest
        |rho|max of the tolerance checks within :data:`TOLERANCE_RADIUS` and :data:`NEEDLE_RADIUS`, floored
        likewise), ``at_bound``
        (gains on a box bound), ``on_constraint`` (torque limit active), ``peak_torque``,
        ``active`` (active multipliers, one per conjugate pair), ``stationarity``, ``start_rho``,
        ``resolved`` (rho_min above :data:`RESOLUTION` x ``tol``) and ``note`` (why rho_min is an upper
        bound: below the resolution, at the iteration or evaluation limit, beaten by the probe; and whether
        it is a needle; empty otherwise).
    """
    from scipy.stats import qmc

    from ..engine.sensitivity import rho_sensitivity

    logger = logger or log
    names = list(arm.gain_names)
    box = check_box(box, names)
    if torque_limit is not None and not (np.isfinite(torque_limit) and torque_limit > 0):
        raise ConfigError(f"fastest_decay.torque_limit: expected a number > 0 N m; got {torque_limit!r}")
    tol = float((engine or {}).get("tol", FASTEST_TOL))
    floor = RESOLUTION * tol  # |rho|max below this is not resolved by the engine: the objective is flat there
    G = len(names)
    lo = np.log([box[n][0] for n in names])
    hi = np.log([box[n][1] for n in names])
    count = {"calls": 0, "points": 0, "gradients": 0}

    def sens(X):
        k = np.exp(X)
        s = rho_sensitivity(arm, omega, {n: k[:, i] for i, n in enumerate(names)}, names, tol=tol)
        count["calls"] += s.engine_calls
        count["points"] += X.shape[0]
        count["gradients"] += X.shape[0]
        return s, k

    def over_torque(k, f):
        """``f`` with inf where the gains (rows of ``k``) exceed the torque limit."""
        if torque_limit is not None:
            for b in range(k.shape[0]):
                if np.isfinite(f[b]) and _peak_torque(arm, omega, dict(zip(names, k[b])), efforts) > torque_limit:
                    f[b] = np.inf
        return f

    def values(X, counted=True, **how):
        """The objective ln max(|rho|max, floor) at the rows of X, the engine run as ``how`` says (tol or steps)."""
        k = np.exp(X)
        r = floquet(arm, omega, {n: k[:, i] for i, n in enumerate(names)}, **how)
        if counted:
            count["calls"] += 1
            count["points"] += X.shape[0]
        return np.log(np.maximum(np.asarray(r.rho_max, dtype=float), floor))

    def evaluate(X, gradient=True):
        if gradient:
            s, k = sens(X)
            f = np.log(np.maximum(s.rho_max, floor))
            g = np.where((s.rho_max > floor)[:, None], s.gradient * k / s.rho_max[:, None], 0.0)
            return over_torque(k, f), g
        return over_torque(np.exp(X), values(X, tol=tol)), None

    fixed = [np.clip(np.log([float(s_[n]) for n in names]), lo, hi) for s_ in starts_from if s_]
    pool = np.vstack(fixed + [lo + qmc.Sobol(d=G, scramble=True, seed=seed).random(int(candidates)) * (hi - lo)]
                     if candidates else fixed) if (fixed or candidates) else np.zeros((0, G))
    if pool.shape[0] == 0:
        raise ConfigError("fastest_decay: no start point (give start gains or `candidates` > 0)")
    if candidates:
        r0 = floquet(arm, omega, {n: np.exp(pool[:, i]) for i, n in enumerate(names)}, tol=tol)
        count["calls"] += 1
        f0 = np.log(np.maximum(r0.rho_max, floor))
    else:
        f0 = np.zeros(pool.shape[0])
    order = list(range(len(fixed))) + [int(i) for i in np.argsort(f0[len(fixed):], kind="stable") + len(fixed)]
    pick = []
    for i in order:
        if len(pick) >= starts:
            break
        if all(np.max(np.abs(pool[i] - pool[j])) > DISTINCT_START for j in pick):
            pick.append(i)
    X0 = pool[pick]
    if torque_limit is not None:
        feas = [np.isfinite(evaluate(X0[i:i + 1], False)[0][0]) for i in range(X0.shape[0])]
        if not any(feas):
            raise ConfigError(f"fastest_decay.torque_limit: no start point meets the limit of {torque_limit} N m")
    polish = check_polish(polish)
    res = bfgs_box(evaluate, X0, lo, hi, maxiter=maxiter, xtol=xtol)
    b = int(np.argmin(res["f"]))
    xb = res["X"][b]
    status, iterations = str(res["status"][b]), int(res["iterations"][b])
    polished, hopped = [], 0
    if polish is not None:
        def ranked(X, steps):
            return over_torque(np.exp(X), values(X, steps=steps))

        ends = []
        for i in np.argsort(res["f"], kind="stable").tolist():
            if len(ends) < polish["starts"] and np.isfinite(res["f"][i]) and \
                    all(np.max(np.abs(res["X"][i] - res["X"][j])) > DISTINCT_START for j in ends):
                ends.append(i)
        def rank_steps(x, rtols=(RANK_RTOL,)):
            # the ranking's step counts: per rtol, the smallest 64 * 2^j whose |rho|max at x agrees with the
            # adaptive value to it (a fixed count is a smooth function of the gains, unlike the adaptive one, and
            # near a coalescence far cheaper; the result is re-evaluated adaptively below), all in one pass
            g_ = {n: np.exp(x)[None, g] for g, n in enumerate(names)}
            ref = float(floquet(arm, omega, g_, tol=tol).rho_max[0])
            count["calls"] += 1
            found = [None] * len(rtols)
            steps = 64
            while steps <= MAX_RANK_STEPS and None in found:
                count["calls"] += 1
                err = abs(float(floquet(arm, omega, g_, steps=steps).rho_max[0]) / ref - 1.0)
                found = [f if f is not None else (steps if err <= r else None) for f, r in zip(found, rtols)]
                steps *= 2
            return [MAX_RANK_STEPS if f is None else f for f in found]

        for j, i in enumerate(ends):
            steps, = rank_steps(res["X"][i])
            p_ = cma_box(lambda X, steps=steps: ranked(X, steps), res["X"][i], lo, hi, sigma=polish["sigma"],
                         evaluations=polish["evaluations"], popsize=polish["popsize"], seed=seed + 1 + j)
            if polish["refine"] > 0:
                # a local restart from the polish's best point: a fresh covariance and a small first step, ranked
                # at the step count of that point (the large population's strategy stops where its covariance
                # has grown too ill-conditioned to follow a narrow valley on)
                steps, = rank_steps(p_["x"])
                r_ = local_restart(lambda X, steps=steps: ranked(X, steps), p_["x"], lo, hi, polish["refine"],
                                   polish["evaluations"], seed + 1 + j)
                fr, fp_ = values(np.array([r_["x"], p_["x"]]), tol=tol)  # both at the search's tolerance
                if fr < fp_:
                    p_ = {**r_, "status": "refined: " + r_["status"]}
            polished.append(p_)
        fb = res["f"][b]
        if polished:
            Xp = np.array([p_["x"] for p_ in polished])
            fp = evaluate(Xp, False)[0]  # at the search's tolerance
            j = int(np.argmin(fp))
            if fp[j] < fb:
                xb, fb, status, iterations = Xp[j], fp[j], "cma: " + polished[j]["status"], int(res["iterations"][ends[j]])
        if polish["hops"] and fb > math.log(floor):  # (below the resolution, nothing is lower)
            # the hops: short local restarts from random points near the best point, ranked at the coarser step count
            # of HOP_RTOL there (they only tell the valleys apart); each distinct valley they end in (DISTINCT_START
            # from the best point and from every better hop's end) is followed by a full local restart ranked like the
            # polish, which replaces the best point only where it is lower at the search's tolerance (which of several
            # narrow valleys near a minimum leads lowest shows only at their ends)
            coarse, steps = rank_steps(xb, (HOP_RTOL, RANK_RTOL))
            followed = hop_valleys(lambda X: ranked(X, coarse), lambda X: ranked(X, steps), xb, lo, hi,
                                   polish["hops"], polish["refine"], polish["evaluations"], seed)
            hopped = len(followed)
            if followed:
                fh = evaluate(np.array([p_["x"] for p_ in followed]), False)[0]  # at the search's tolerance
                j = int(np.argmin(fh))
                if fh[j] < fb:
                    xb, fb, status = followed[j]["x"], fh[j], "cma: hopped: " + followed[j]["status"]
    s, k = sens(xb[None])
    gains = {n: float(k[0, i]) for i, n in enumerate(names)}
    rho_min = float(s.rho_max[0])
    at_bound = [n for i, n in enumerate(names) if xb[i] <= lo[i] + 1e-9 or xb[i] >= hi[i] - 1e-9]
    grads = s.active_gradients[0] * k[0][None, :] / rho_min  # in ln k
    free = np.array([n not in at_bound for n in names])
    stat = float(np.linalg.norm(min_norm_hull(grads[:, free]))) if free.any() else 0.0
    # the checks of the result, in one batched value call not counted in ``evaluations`` (the search's points):
    # the probe, a brute force at random gains near it (PROBE_RADIUS), and the tolerance checks, the slowest decay
    # within TOLERANCE_RADIUS and NEEDLE_RADIUS (values only: the torque limit does not enter a question about
    # the decay's sensitivity)
    P = check_points(xb, lo, hi, seed)
    fprobe, f_tol, f_needle = np.split(values(P, counted=False, tol=tol), 3)
    kprobe = np.exp(P[:PROBE_POINTS])
    if torque_limit is not None:  # only gains within the torque limit count in the probe
        for j in np.where(fprobe < math.log(max(float(s.rho_max[0]), floor)))[0].tolist():
            if _peak_torque(arm, omega, dict(zip(names, kprobe[j])), efforts) > torque_limit:
                fprobe[j] = np.inf
    # no probe point within the torque limit: the result's own value (nothing faster was found)
    probe_rho, tolerant_rho, needle_rho = check_moduli(np.concatenate([fprobe, f_tol, f_needle]), rho_min)
    torque = _peak_torque(arm, omega, gains, efforts) if torque_limit is not None else float("nan")
    on_constraint = bool(torque_limit is not None and torque >= (1 - _TORQUE_ACTIVE) * torque_limit)
    active = [complex(s.multipliers[0, i]) for i in s.active[0]]
    logger.info("Omega = %.6g rad/s: rho_min = %.10g at %s (%d points, %d engine calls; status %s; at a bound: %s; "
                "active multipliers %s; stationarity %.2e)", omega, rho_min, gains, count["points"], count["calls"],
                status, at_bound or "none", active, stat)
    return {"gains": gains, "rho_min": rho_min, "liouville_residual": float(s.liouville_residual[0]),
            "error_estimate": float(s.sensitivity.value.error_estimate[0]), "evaluations": count["points"], "gradients": count["gradients"],
            "engine_calls": count["calls"], "iterations": iterations, "status": status,
            "at_bound": at_bound, "on_constraint": on_constraint, "peak_torque": torque, "active": active,
            "stationarity": stat, "start_rho": np.exp(res["f"]).tolist(), "resolved": bool(rho_min >= floor),
            "polished_rho": [float(np.exp(p_["f"])) for p_ in polished], "valleys": hopped,
            "probe_rho": probe_rho, "tolerant_rho": tolerant_rho, "needle_rho": needle_rho,
            "note": result_note(rho_min, floor, status, probe_rho, needle_rho)}


def check_points(xb: np.ndarray, lo: np.ndarray, hi: np.ndarray, seed: int = 0) -> np.ndarray:
    """The gains (3 :data:`PROBE_POINTS`, G) in ln k, clipped to the box, of the three checks of a result ``xb``:
    the probe (scrambled Sobol points within :data:`PROBE_RADIUS`, max-norm), then the tolerance and the needle
    checks (one scrambled Sobol set within :data:`TOLERANCE_RADIUS`, and scaled to :data:`NEEDLE_RADIUS`)."""
    from scipy.stats import qmc

    xb = np.asarray(xb, dtype=float)
    G = xb.size
    U = 2 * qmc.Sobol(d=G, scramble=True, seed=seed + 11).random(PROBE_POINTS) - 1
    return np.clip(np.vstack([xb + (2 * qmc.Sobol(d=G, scramble=True, seed=seed + 7).random(PROBE_POINTS) - 1) * PROBE_RADIUS,
                              xb + U * TOLERANCE_RADIUS, xb + U * NEEDLE_RADIUS]), lo, hi)


def check_moduli(f: np.ndarray, rho: float) -> tuple[float, float, float]:
    """From the objective ln max(|rho|max, floor) at the :func:`check_points` (3 :data:`PROBE_POINTS`; inf where
    excluded): the probe's smallest |rho|max (``rho``, the result's own, where no probe point counts), and the
    largest within :data:`TOLERANCE_RADIUS` and within :data:`NEEDLE_RADIUS` (a non-finite value counts as inf)."""
    f = np.asarray(f, dtype=float)
    fprobe, f_tol, f_needle = np.split(f, 3)
    probe = float(np.exp(np.min(np.where(np.isfinite(fprobe), fprobe, np.inf)))) if np.isfinite(fprobe).any() \
        else float(rho)  # a non-finite probe value never counts as the fastest
    worst = [float(np.exp(np.max(np.where(np.isnan(x), np.inf, x)))) for x in (f_tol, f_needle)]
    return probe, worst[0], worst[1]


def result_note(rho_min: float, floor: float, status: str, probe_rho: float = float("nan"),
          needle_rho: float = float("nan")) -> str:
    """What a result is when it is not a point where the search stopped on its own: below the engine's
    resolution, at the iteration or evaluation limit, or beaten by the probe (rho_min and the decay rate are
    then upper bounds); and whether it is a needle (gains within :data:`NEEDLE_RADIUS` in ln k decay slower by
    more than :data:`NEEDLE_AGREE` than rho_min, or than the resolution ``floor`` where rho_min is below it: where
    the search stops on it decides the value)."""
    bound = _bound_note(rho_min, floor, status, probe_rho)
    needle = ""
    counted = max(rho_min, floor)  # below the resolution, the decay the search counts is the resolution's
    if counted < 1 and np.isfinite(needle_rho) and \
            math.log(max(needle_rho, floor)) > (1 - NEEDLE_AGREE) * math.log(counted):
        needle = (f"a needle: gains within {NEEDLE_RADIUS:g} in ln k decay up to "
                  f"{100 * (1 - math.log(max(needle_rho, floor)) / math.log(counted)):.1f} % slower"
                  f"{' than at the resolution' if rho_min < floor else ''}: where the search "
                  f"stops on it decides the decay rate found")
    return "; ".join(n for n in (bound, needle) if n)


def _bound_note(rho_min: float, floor: float, status: str, probe_rho: float) -> str:
    notes = []
    if rho_min >= floor and np.isfinite(probe_rho) and math.log(max(probe_rho, floor)) < (1 + PROBE_AGREE) * math.log(rho_min):
        notes.append(f"gains within {PROBE_RADIUS:g} in ln k decay faster by "
                     f"{100 * (math.log(max(probe_rho, floor)) / math.log(rho_min) - 1):.1f} % (the probe): not a minimum")
    if rho_min < floor:
        notes.append(f"|rho|max below the engine's resolution ({floor:.0e})")
    if status == "maxiter":
        notes.append("the search stopped at its iteration limit")
    if "maxfevals" in status:
        notes.append("the polish's local restart stopped at its evaluation limit" if "refined" in status else
                     "a hop's local restart stopped at its evaluation limit" if "hopped" in status else
                     "the polish stopped at its evaluation limit")
    return "; ".join(notes) + ": rho_min and the decay rate are upper bounds" if notes else ""


def fastest_table(arm, cases: dict, box: dict, logger: logging.Logger | None = None, **kw) -> pd.DataFrame:
    """:func:`fastest_decay` for every case of a study, as one tidy table.

    Parameters
    ----------
    cases : dict
        ``{case: {"omega", "rho_d", "designed": gains, "rho_max": designed |rho|max, "paper": gains or None}}``
        (the designed and the paper's gains, clipped to the box, are start points).
    box : dict
        ``{gain: [low, high]}``, the box of every case (:func:`check_box`).

    Returns
    -------
    DataFrame
        case, omega (rad/s), omega_over_pi, rho_d, decay_rate_d (1/s), rho_max_designed, the gains,
        rho_min, decay_rate (1/s, of rho_min), box_<gain>_low / _high, at_bound, on_constraint,
        note (why rho_min is an upper bound, see :func:`fastest_decay`), peak_torque (N m, with a torque limit only), active_multipliers, active_moduli, stationarity, status,
        probe_decay_rate (1/s, the fastest decay of the probe near the result), tolerant_decay_rate and
        needle_decay_rate (1/s, the slowest decay within :data:`TOLERANCE_RADIUS` and :data:`NEEDLE_RADIUS`
        in ln k of the result),
        evaluations (points), engine_calls, liouville_residual, error_estimate.
    """
    rows = []
    names = list(arm.gain_names)
    box = check_box(box, names)
    for cid, c in cases.items():
        starts = [{n: float(np.clip(g[n], *box[n])) for n in names} for g in (c["designed"], c.get("paper")) if g]
        res = fastest_decay(arm, c["omega"], box, starts_from=starts, logger=logger, **kw)
        row = {"case": cid, "omega": float(c["omega"]), "omega_over_pi": float(c["omega"] / math.pi),
               "rho_d": float(c["rho_d"]), "decay_rate_d": float(decay_rate(c["rho_d"], c["omega"])),
               "rho_max_designed": float(c["rho_max"])}
        row.update({n: res["gains"][n] for n in names})
        row.update(rho_min=res["rho_min"], decay_rate=float(decay_rate(res["rho_min"], c["omega"])))
        for n in names:
            row[f"box_{n}_low"], row[f"box_{n}_high"] = box[n]
        if kw.get("torque_limit") is not None:
            row["peak_torque"] = float(res["peak_torque"])
        row.update(at_bound=",".join(res["at_bound"]), on_constraint=bool(res["on_constraint"]), note=res["note"],
                   active_multipliers=len(res["active"]),
                   active_moduli=",".join(f"{abs(z):.10g}" for z in res["active"]),
                   stationarity=float(res["stationarity"]), status=res["status"],
                   probe_decay_rate=float(decay_rate(res["probe_rho"], c["omega"])),
                   tolerant_decay_rate=float(decay_rate(res["tolerant_rho"], c["omega"])),
                   needle_decay_rate=float(decay_rate(res["needle_rho"], c["omega"])),
                   evaluations=int(res["evaluations"]), engine_calls=int(res["engine_calls"]),
                   liouville_residual=res["liouville_residual"], error_estimate=res["error_estimate"])
        rows.append(row)
    return pd.DataFrame(rows)


