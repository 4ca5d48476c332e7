"""The gain set on the target nearest to a reference gain set: the design rule of sweeps, schedules and rule designs.

The target :math:`|\\rho|_{\\max}(k) = \\rho_d` is one equation in the G gains, so it holds on a
(G-1)-dimensional set.  The **nearest** rule designs the gain set of that set, inside the gain box,
nearest in :math:`\\ln k` to the reference gains :math:`k_{\\mathrm{ref}}`:

.. math::
    x^* = \\arg\\min_x \\tfrac12\\|x - x_{\\mathrm{ref}}\\|^2\\quad\\text{s.t.}\\quad
    f(x) = \\ln|\\rho|_{\\max}(e^x) - \\ln\\rho_d = 0,\\quad \\ln k_{lo} \\le x \\le \\ln k_{hi},

unit-free (a relative change of each gain costs the same) and a function of the point alone.  The
distance is not convex on the set, and a local method converges to whichever stationary point is
near its start.  The nearest point is therefore found globally first, then converged:

1. **Rays.**  From :math:`x_{\\mathrm{ref}}`, ``rays`` fixed directions (G = 2: equally spaced
   angles; G > 2: the 2G coordinate directions and a scrambled Sobol' set mapped onto the sphere,
   seeded), each sampled at ``ray_points`` points up to the box boundary.  The nearest point
   :math:`x^*` is the first root of f on the ray through it (the open ball of radius
   :math:`\\|x^* - x_{\\mathrm{ref}}\\|` holds no point of the set), so the first sign change of
   f on every ray is located (one batched engine call of rays x points) and refined by the
   Illinois method to ``ray_tol`` in f.
2. **Converge** from the ``candidates`` ray roots nearest to :math:`x_{\\mathrm{ref}}`: projections
   of :math:`x_{\\mathrm{ref}}` onto the linearized target set with the **exact** gradient of f
   (:func:`flexstudy.engine.sensitivity.gain_sensitivity`, one batched call per iteration),

   .. math::
       y = x_{\\mathrm{ref}} - \\frac{f + g_F^T(x_{\\mathrm{ref}} - x_j)_F}{\\|g_F\\|^2}\\,g_F

   over the gains F not held at a bound (a gain that leaves the box is held at its bound, and
   released when its bound multiplier changes sign), the step :math:`x_j \\to x_j + \\alpha(y -
   x_j)` accepted when it lowers the exact penalty :math:`\\tfrac12\\|x - x_{\\mathrm{ref}}\\|^2 +
   \\mu|f|`, else :math:`\\alpha` halved.  A candidate has **converged** when
   :math:`|\\,|\\rho|_{\\max} - \\rho_d| \\le` ``tol`` and the last step is below ``xtol``; the
   design is the converged candidate nearest to :math:`x_{\\mathrm{ref}}`.

Otherwise the design is kept with ``converged = false`` and the reason (no ray of the box reaches
the target, iteration limit, line search).  The rays are a search, not a proof: a part of the set
that no ray meets before it leaves the box is not seen (``tests/test_nearest.py`` compares the
rule with a brute force over a fine grid of the box at random points of the sweep examples).

The **scale** rule: :math:`k = \\lambda k_{\\mathrm{ref}}` with the :math:`\\lambda` nearest to 1
where :math:`|\\rho|_{\\max} = \\rho_d`, inside the box (a grid of :math:`\\ln\\lambda` brackets
the roots, the bracket nearest to 1 is refined by the Illinois method).
"""

from __future__ import annotations

import math

import numpy as np

from ..engine.armbatch import SampledArmsSystem
from ..engine.floquet import balance_of, solve_floquet
from ..errors import ConfigError

__all__ = ["GainEngine", "DESIGN_DEFAULTS", "nearest_on_target", "scale_on_target", "nearest_design",
           "ray_directions", "ln_gradient", "correct_gains"]

#: Defaults of the design rules (``tol`` on |rho|max, ``xtol`` on the last step in ln k).
DESIGN_DEFAULTS = {"tol": 1e-6, "xtol": 1e-6, "max_iter": 60, "candidates": 4, "ray_tol": 1e-3}
#: ``rays`` and ``ray_points`` by the number of gains (G = 1, 2, more).
RAY_DEFAULTS = {1: (2, 24), 2: (32, 16)}
RAY_DEFAULTS_MANY = (96, 6)
#: relative step of the forward differences in ln k of :func:`correct_gains` without an exact gradient
_FD_STEP = 1e-6
#: f of a gain set whose |rho|max is not finite (unstable beyond measure): far above every target.
_F_UNSTABLE = 50.0


class GainEngine:
    """:math:`|\\rho|_{\\max}` (and its exact gradient in :math:`\\ln k`) of (arm, gains) pairs at one
    :math:`\\Omega`, one batched engine call per request.

    The engine's scaling is that of ``nominal`` at this :math:`\\Omega` with ``gains0``, the same for every
    request: a pair's result does not depend on the other pairs of its batch.

    Attributes
    ----------
    calls : int
        Batched engine calls (values and gradients).
    values, gradients : int
        Gain sets evaluated for their value alone, and with their gradient.
    """

    def __init__(self, arms, omega, names, tol, nominal, gains0):
        from ..engine.linsys import closed_loop

        self.arms, self.omega, self.names, self.tol = list(arms), float(omega), list(names), float(tol)
        self.calls = self.values = self.gradients = 0
        self.balance = balance_of(closed_loop(nominal, self.omega, {g: [float(gains0[g])] for g in self.names}))
        self._cache = {}

    def _system(self, idx, X):
        gains = {g: np.exp(X[:, i]) for i, g in enumerate(self.names)}
        kp, kd = self.arms[0].gain_matrices(gains)
        return SampledArmsSystem(self.arms, self.omega, idx, kp, kd, _cache=self._cache, balance=self.balance)

    @property
    def context(self) -> str:
        return f"arm '{self.arms[0].name}' at Omega = {self.omega:.6g} rad/s"

    def __call__(self, idx, X):
        """``idx`` (B,) arm indices, ``X`` (B, G) ln-gains -> rho_max, Liouville residual, steps (B,)."""
        idx = np.asarray(idx)
        if idx.size == 0:
            return np.zeros(0), np.zeros(0), np.zeros(0, dtype=int)
        num = self.arms[0].numerics
        r = solve_floquet(self._system(idx, np.asarray(X, dtype=float)), tol=self.tol, method=num["method"],
                          theta=num["stiffness_theta"], min_steps=num["min_steps"], context=self.context)
        self.calls += 1
        self.values += idx.size
        return (np.asarray(r.rho_max, dtype=float), np.asarray(r.liouville_residual, dtype=float),
                np.asarray(r.steps_used, dtype=int))

    def sensitivity(self, idx, X):
        """The :func:`flexstudy.engine.sensitivity.gain_sensitivity` result of the pairs (its multipliers, the
        gradient of :math:`|\\rho|_{\\max}` in k, the active set); ``idx`` (B,) not empty."""
        from ..engine.sensitivity import gain_sensitivity

        s = gain_sensitivity(self.arms, self.omega, np.asarray(idx), np.exp(np.asarray(X, dtype=float)), self.names,
                             tol=self.tol, balance=self.balance, cache=self._cache, context=self.context)
        self.calls += s.engine_calls
        self.gradients += np.asarray(idx).size
        return s

    def gradient(self, idx, X):
        """As ``__call__``, and :math:`\\partial\\ln|\\rho|_{\\max}/\\partial\\ln k` (B, G) (exact, that of the
        largest multiplier) and whether that multiplier is simple (B,)."""
        idx = np.asarray(idx)
        G = len(self.names)
        if idx.size == 0:
            return (np.zeros(0), np.zeros((0, G)), np.zeros(0, dtype=bool), np.zeros(0), np.zeros(0, dtype=int))
        gains = np.exp(np.asarray(X, dtype=float))
        s = self.sensitivity(idx, X)
        rho = np.asarray(s.rho_max, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            g = s.gradient * gains / rho[:, None]
        return rho, g, np.asarray(s.simple), np.asarray(s.liouville_residual, dtype=float), s.extra["steps"]


def ln_gradient(arm, omega: float, tol: float | None = None):
    """``grad(gains)`` for one arm at one :math:`\\Omega`: ``gains`` a dict of arrays (B,) -> |rho|max (B,),
    the exact :math:`\\partial\\ln|\\rho|_{\\max}/\\partial\\ln k` (B, G) in ``arm.gain_names`` order (that of the
    largest multiplier, :func:`flexstudy.engine.sensitivity.gain_sensitivity`) and the Liouville residuals (B,).
    ``tol``: the value's accuracy (default: the arm's ``numerics.tol``)."""
    from ..engine.sensitivity import gain_sensitivity

    names = list(arm.gain_names)

    def grad(gains):
        K = np.stack([np.atleast_1d(np.asarray(gains[g], dtype=float)) for g in names], axis=1)
        s = gain_sensitivity([arm], omega, np.zeros(K.shape[0], dtype=np.int64), K, names, tol=tol)
        rho = np.asarray(s.rho_max, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return rho, s.gradient * K / rho[:, None], np.asarray(s.liouville_residual, dtype=float)

    return grad


def ray_directions(G: int, n: int, seed: int = 0) -> np.ndarray:
    """``n`` unit directions in :math:`\\mathbb R^G` (module notes), (n, G)."""
    if G == 1:
        return np.array([[1.0], [-1.0]])
    if G == 2:
        a = 2.0 * math.pi * np.arange(n) / n
        return np.stack([np.cos(a), np.sin(a)], axis=1)
    from scipy.stats import norm, qmc

    eye = np.vstack([np.eye(G), -np.eye(G)])
    m = max(n - 2 * G, 0)
    if m == 0:
        return eye[:n]
    u = qmc.Sobol(d=G, scramble=True, seed=seed).random(int(2 ** math.ceil(math.log2(m))))[:m]
    z = norm.ppf(np.clip(u, 1e-12, 1 - 1e-12))
    return np.vstack([eye, z / np.linalg.norm(z, axis=1, keepdims=True)])


def _box(spec, names):
    lo = np.log([float(spec["box"][g][0]) for g in names])
    hi = np.log([float(spec["box"][g][1]) for g in names])
    xref = np.clip(np.log([float(spec["reference"][g]) for g in names]), lo, hi)
    return lo, hi, xref


def _f(rho, ln_rho_d):
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.log(rho) - ln_rho_d
    return np.where(np.isfinite(f), f, _F_UNSTABLE)


def _illinois_update(a, b, fa, fb, side, i, c, fc):
    """Replace the end of bracket i on c's side by (c, fc), halving the kept end's value when the same end
    is kept twice in a row (the Illinois modification of regula falsi); arrays updated in place."""
    if np.sign(fc) == np.sign(fb[i]):
        b[i], fb[i] = c, fc
        if side[i] == -1:
            fa[i] *= 0.5
        side[i] = -1
    else:
        a[i], fa[i] = c, fc
        if side[i] == 1:
            fb[i] *= 0.5
        side[i] = 1


def _ray_roots(engine, idx, ln_rho_d, xref, lo, hi, dirs, npts, ftol, max_iter=30):
    """First root of f on every ray of every point: t (p, D) (inf where none), the value at xref, f samples."""
    p, D = len(idx), len(dirs)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_hi = np.where(dirs > 0, (hi - xref) / dirs, np.where(dirs < 0, (lo - xref) / dirs, np.inf))
    tmax = np.min(t_hi, axis=1)  # (D,)
    T = tmax[:, None] * (np.arange(1, npts + 1) / npts)[None, :]  # (D, n)
    pts = xref[None, None, :] + T[:, :, None] * dirs[:, None, :]
    Xs = np.concatenate([xref[None, :], pts.reshape(-1, len(xref))])
    rho, _, _ = engine(np.repeat(idx, Xs.shape[0]), np.tile(Xs, (p, 1)))
    count = np.full(p, Xs.shape[0])
    F = _f(rho, np.repeat(ln_rho_d, Xs.shape[0])).reshape(p, Xs.shape[0])
    f0 = F[:, 0]
    Fr = np.concatenate([np.repeat(f0[:, None, None], D, axis=1), F[:, 1:].reshape(p, D, npts)], axis=2)
    Tr = np.concatenate([np.zeros((D, 1)), T], axis=1)
    change = (np.sign(Fr[:, :, :-1]) != np.sign(Fr[:, :, 1:])) | (Fr[:, :, :-1] == 0.0)
    has = change.any(axis=2)
    k = np.argmax(change, axis=2)  # first change
    P_, D_ = np.nonzero(has)
    a = Tr[D_, k[P_, D_]]
    b = Tr[D_, k[P_, D_] + 1]
    fa = Fr[P_, D_, k[P_, D_]].copy()
    fb = Fr[P_, D_, k[P_, D_] + 1].copy()
    t = np.full((p, D), np.inf)
    # Illinois on every bracket, all rays of all points in one call per iteration
    c = np.where(fa == 0.0, a, 0.5 * (a + b))
    done = (fa == 0.0) | (np.abs(fa) <= ftol)
    c = np.where(np.abs(fa) <= ftol, a, c)
    side = np.zeros(a.size, dtype=int)
    for _ in range(max_iter):
        act = np.where(~done)[0]
        if act.size == 0:
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            cc = (a[act] * fb[act] - b[act] * fa[act]) / (fb[act] - fa[act])
        lo_, hi_ = np.minimum(a[act], b[act]), np.maximum(a[act], b[act])
        cc = np.where(np.isfinite(cc) & (cc > lo_) & (cc < hi_), cc, 0.5 * (a[act] + b[act]))
        r, _, _ = engine(idx[P_[act]], xref[None, :] + cc[:, None] * dirs[D_[act]])
        np.add.at(count, P_[act], 1)
        fc = _f(r, ln_rho_d[P_[act]])
        c[act] = cc
        for j, i in enumerate(act):
            if abs(fc[j]) <= ftol or abs(b[i] - a[i]) < 1e-12:
                done[i] = True
            else:
                _illinois_update(a, b, fa, fb, side, i, cc[j], fc[j])
    t[P_, D_] = c
    return t, f0, F, count


def _kkt_step(H, g, r, f, free):
    """SQP step of min 1/2|x - xref|^2 s.t. f = 0 in the free gains: [[H, g], [g^T, 0]] [d; lam] = [-r; -f]."""
    G = g.size
    d = np.zeros(G)
    fr = np.where(free)[0]
    if fr.size == 0:
        return d, 0.0
    Hf = H[np.ix_(fr, fr)]
    gf = g[fr]
    K = np.zeros((fr.size + 1, fr.size + 1))
    K[:-1, :-1], K[:-1, -1], K[-1, :-1] = Hf, gf, gf
    rhs = np.concatenate([-r[fr], [-f]])
    try:
        sol = np.linalg.solve(K, rhs)
    except np.linalg.LinAlgError:
        sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
    d[fr] = sol[:-1]
    return d, float(sol[-1])


def _converge(engine, idx, X, ln_rho_d, rho_d, xref, lo, hi, tol, xtol, max_iter):
    """Converge the candidates X (q, G) (points ``idx`` (q,)) to the nearest point of the target set: SQP on
    min 1/2|x - x_ref|^2 s.t. f(x) = 0 with the exact gradient of f, a damped BFGS estimate of the Lagrangian's
    Hessian (the identity at the start: the first step is the projection of the module notes), gains that
    leave the box held at their bound, and the exact penalty 1/2|x - x_ref|^2 + mu|f| as merit."""
    q, G = X.shape
    eps = 1e-12
    X = np.clip(X, lo, hi)
    R, Gr, simple, L, S = engine.gradient(idx, X)
    F = _f(R, ln_rho_d)
    held = (X <= lo + eps) | (X >= hi - eps)
    H = np.tile(np.eye(G), (q, 1, 1))
    lam = np.zeros(q)
    mu = np.ones(q)
    alpha = np.ones(q)
    D = np.zeros((q, G))
    last = np.full(q, np.inf)
    it = np.zeros(q, dtype=int)
    status = np.array([""] * q, dtype=object)
    done = ~np.isfinite(R) | ~np.all(np.isfinite(Gr), axis=1)
    status[done] = "the engine gave no finite |rho|max or gradient at the start"
    fresh = np.ones(q, dtype=bool)  # a new iterate: its SQP step is computed
    while not done.all():
        act = np.where(~done)[0]
        it[act] += 1
        for a in act:
            if fresh[a]:
                d, lam[a] = _kkt_step(H[a], Gr[a], X[a] - xref, F[a], ~held[a])
                D[a] = d
                mu[a] = max(mu[a], 2.0 * abs(lam[a]) + 1e-3)
                fresh[a] = False
        T = np.clip(X[act] + alpha[act, None] * D[act], lo, hi)
        Rt, Gt, st, Lt, St = engine.gradient(idx[act], T)
        Ft = _f(Rt, ln_rho_d[act])
        phi0 = 0.5 * np.sum((X[act] - xref) ** 2, axis=1) + mu[act] * np.abs(F[act])
        phi1 = 0.5 * np.sum((T - xref) ** 2, axis=1) + mu[act] * np.abs(Ft)
        stepn = np.linalg.norm(T - X[act], axis=1)
        ok = np.isfinite(Rt) & np.all(np.isfinite(Gt), axis=1) & ((phi1 < phi0) | (stepn <= xtol))
        for k, a in enumerate(act):
            if ok[k]:
                s_ = T[k] - X[a]
                y_ = s_ + lam[a] * (Gt[k] - Gr[a])  # change of the Lagrangian's gradient
                Hs = H[a] @ s_
                sHs, sy = float(s_ @ Hs), float(s_ @ y_)
                if sHs > 1e-300:
                    if sy < 0.2 * sHs:  # Powell's damping keeps H positive definite
                        th = 0.8 * sHs / (sHs - sy)
                        y_ = th * y_ + (1.0 - th) * Hs
                        sy = float(s_ @ y_)
                    H[a] = H[a] - np.outer(Hs, Hs) / sHs + np.outer(y_, y_) / sy
                newly = (np.abs(T[k] - np.clip(X[a] + alpha[a] * D[a], -np.inf, np.inf)) > eps) & ~held[a]
                held[a] = held[a] | newly | (T[k] <= lo + eps) & (D[a] < 0) | (T[k] >= hi - eps) & (D[a] > 0)
                X[a], F[a], Gr[a], R[a], L[a], S[a], simple[a] = T[k], Ft[k], Gt[k], Rt[k], Lt[k], St[k], st[k]
                last[a], alpha[a], fresh[a] = stepn[k], 1.0, True
                if abs(R[a] - rho_d[a]) <= tol and last[a] <= xtol:
                    # a held gain is released when its bound multiplier has the wrong sign
                    fr = ~held[a]
                    gf = Gr[a][fr]
                    lam_a = -float(np.dot((X[a] - xref)[fr], gf) / max(float(np.dot(gf, gf)), 1e-300)) if fr.any() else 0.0
                    nu = (X[a] - xref) + lam_a * Gr[a]
                    at_lo = held[a] & (X[a] <= lo + 1e-9)
                    wrong = (at_lo & (nu < -1e-9)) | (held[a] & ~at_lo & (nu > 1e-9))
                    if wrong.any():
                        held[a] = held[a] & ~wrong
                        last[a] = np.inf
                    else:
                        done[a] = True
                        continue
            else:
                alpha[a] *= 0.5
                if alpha[a] < 2.0 ** -12:
                    if not np.allclose(H[a], np.eye(G)):  # a poor Hessian estimate: restart from the identity
                        H[a], alpha[a], fresh[a] = np.eye(G), 1.0, True
                    else:
                        status[a], done[a] = "line search failed", True
                        continue
            if it[a] >= max_iter and not done[a]:
                status[a], done[a] = f"iteration limit ({max_iter}) reached", True
    conv = (np.abs(R - rho_d) <= tol) & (last <= xtol)
    return {"X": X, "rho": R, "liou": L, "steps": S, "converged": conv, "status": status, "iterations": it,
            "simple": simple}


def nearest_on_target(engine: GainEngine, idx, rho_d, spec: dict, rho_min=None) -> dict:
    """The nearest rule (module notes) for the points ``idx`` (arm indices into ``engine.arms``), vectorized.

    Returns
    -------
    dict
        Arrays per point: ``X`` (ln gains), ``rho``, ``liou``, ``steps``, ``converged``, ``reason``,
        ``iterations``, ``evaluations`` (gain sets valued), ``gradient_evaluations``, ``distance``
        (in ln k), ``on_bound``, ``simple``.
    """
    names = engine.names
    G = len(names)
    s = {**DESIGN_DEFAULTS, **spec}
    nr, npts = RAY_DEFAULTS.get(G, RAY_DEFAULTS_MANY)
    nr, npts = int(s.get("rays") or nr), int(s.get("ray_points") or npts)
    tol, xtol, max_iter = float(s["tol"]), float(s["xtol"]), int(s["max_iter"])
    ncand = int(s["candidates"])
    lo, hi, xref = _box(spec, names)
    idx = np.asarray(idx)
    rho_d = np.asarray(rho_d, dtype=float)
    p = len(idx)
    ln_rho_d = np.log(rho_d)
    dirs = ray_directions(G, nr)
    t, f0, Fs, ray_count = _ray_roots(engine, idx, ln_rho_d, xref, lo, hi, dirs, npts, float(s["ray_tol"]))
    order = np.argsort(t, axis=1, kind="stable")[:, :ncand]
    tk = np.take_along_axis(t, order, axis=1)
    owner, slot = np.nonzero(np.isfinite(tk))
    X0 = xref[None, :] + tk[owner, slot][:, None] * dirs[order[owner, slot]]
    res = _converge(engine, idx[owner], X0, ln_rho_d[owner], rho_d[owner], xref, lo, hi, tol, xtol, max_iter)
    X = np.tile(xref, (p, 1))
    R = np.exp(f0 + ln_rho_d)
    L = np.zeros(p)
    S = np.zeros(p, dtype=int)
    conv = np.zeros(p, dtype=bool)
    it = np.zeros(p, dtype=int)
    simple = np.zeros(p, dtype=bool)
    reasons = [""] * p
    dist_c = np.linalg.norm(res["X"] - xref, axis=1)
    for a in range(p):
        mine = np.where(owner == a)[0]
        if mine.size == 0:
            fmin, fmax = float(Fs[a].min()), float(Fs[a].max())
            why = (f"|rho|max = rho_d on no ray of the box (|rho|max sampled from {math.exp(fmin) * rho_d[a]:.6g} "
                   f"to {math.exp(min(fmax, 30.0)) * rho_d[a]:.6g})")
            if rho_min is not None and np.isfinite(rho_min[a]) and rho_min[a] > rho_d[a]:
                why = f"rho_d = {rho_d[a]:.6g} is below the fastest decay of the box (rho_min = {rho_min[a]:.6g})"
            reasons[a] = why
            continue
        good = mine[res["converged"][mine]]
        pick = good[np.argmin(dist_c[good])] if good.size else mine[np.argmin(np.abs(res["rho"][mine] - rho_d[a]))]
        X[a], R[a], L[a], S[a], simple[a] = res["X"][pick], res["rho"][pick], res["liou"][pick], res["steps"][pick], \
            res["simple"][pick]
        it[a] = int(res["iterations"][mine].max())
        conv[a] = bool(res["converged"][pick])
        if not conv[a]:
            reasons[a] = res["status"][pick] or f"|rho|max = {R[a]:.8g} misses rho_d = {rho_d[a]:.6g}"
    on_bound = np.any((X <= lo + 1e-12) | (X >= hi - 1e-12), axis=1)
    # gain sets per point: its share of the rays, and its candidates' iterations (a value and a gradient each)
    grads = np.zeros(p, dtype=int)
    np.add.at(grads, owner, res["iterations"] + 1)
    return {"X": X, "rho": R, "liou": L, "steps": S, "converged": conv, "reason": reasons, "iterations": it,
            "evaluations": ray_count + grads, "gradient_evaluations": grads,
            "distance": np.linalg.norm(X - xref, axis=1), "on_bound": on_bound, "simple": simple}


def scale_on_target(engine: GainEngine, idx, rho_d, spec: dict, grid_points: int = 17, max_iter: int = 40,
                    rho_min=None) -> dict:
    r"""The ``scale`` rule (module notes) for the points ``idx``; the keys of :func:`nearest_on_target`."""
    names = engine.names
    tol = float(spec.get("tol", DESIGN_DEFAULTS["tol"]))
    lo, hi, xref = _box(spec, names)
    s_lo, s_hi = float(np.max(lo - xref)), float(np.min(hi - xref))
    idx = np.asarray(idx)
    rho_d = np.asarray(rho_d, dtype=float)
    p = len(idx)
    ln_rho_d = np.log(rho_d)
    S = np.unique(np.concatenate([np.linspace(s_lo, s_hi, grid_points), [0.0]]))
    m = S.size
    rho, liou, steps = engine(np.repeat(idx, m), (xref[None, None, :] + S[None, :, None]).repeat(p, 0).reshape(-1, len(names)))
    F = _f(rho, np.repeat(ln_rho_d, m)).reshape(p, m)
    evals = np.full(p, m)
    a = np.full(p, np.nan)
    b = np.full(p, np.nan)
    fa, fb = np.full(p, np.nan), np.full(p, np.nan)
    for i in range(p):
        ch = np.where(np.sign(F[i, :-1]) * np.sign(F[i, 1:]) <= 0)[0]
        if ch.size:
            j = ch[np.argmin(np.minimum(np.abs(S[ch]), np.abs(S[ch + 1])))]
            a[i], b[i], fa[i], fb[i] = S[j], S[j + 1], F[i, j], F[i, j + 1]
    ok = np.isfinite(a)
    x = np.where(ok, 0.5 * (a + b), 0.0)
    R = np.full(p, np.nan)
    L = np.full(p, np.nan)
    St = np.zeros(p, dtype=int)
    it = np.zeros(p, dtype=int)
    done = ~ok
    side = np.zeros(p, dtype=int)
    while not done.all():
        act = np.where(~done)[0]
        it[act] += 1
        with np.errstate(divide="ignore", invalid="ignore"):
            c = (a[act] * fb[act] - b[act] * fa[act]) / (fb[act] - fa[act])
        c = np.where(np.isfinite(c) & (c > np.minimum(a[act], b[act])) & (c < np.maximum(a[act], b[act])), c,
                     0.5 * (a[act] + b[act]))
        r, li, st = engine(idx[act], xref[None, :] + c[:, None])
        evals[act] += 1
        fc = _f(r, ln_rho_d[act])
        x[act], R[act], L[act], St[act] = c, r, li, st
        for k, i in enumerate(act):
            if abs(r[k] - rho_d[i]) <= 0.1 * tol or abs(b[i] - a[i]) < 1e-13 or it[i] >= max_iter:
                done[i] = True
                continue
            _illinois_update(a, b, fa, fb, side, i, c[k], fc[k])
    X = xref[None, :] + x[:, None]
    conv = ok & (np.abs(R - rho_d) <= tol)
    reasons = []
    for i in range(p):
        if conv[i]:
            reasons.append("")
        elif not ok[i]:
            if rho_min is not None and np.isfinite(rho_min[i]) and rho_min[i] > rho_d[i]:
                reasons.append(f"rho_d = {rho_d[i]:.6g} is below the fastest decay of the box (rho_min = {rho_min[i]:.6g})")
            else:
                reasons.append(f"|rho|max = rho_d on no scaled reference gain set inside the box (|rho|max from "
                               f"{np.exp(F[i].min()) * rho_d[i]:.6g} to {np.exp(min(F[i].max(), 30.0)) * rho_d[i]:.6g})")
        else:
            reasons.append(f"iteration limit ({max_iter}) reached at |rho|max = {R[i]:.8g}")
    return {"X": X, "rho": np.where(ok, R, np.exp(F[:, np.argmin(np.abs(S))]) * rho_d), "liou": np.nan_to_num(L),
            "steps": St, "converged": conv, "reason": reasons, "iterations": it, "evaluations": evals,
            "gradient_evaluations": np.zeros(p, dtype=int), "distance": np.linalg.norm(X - xref, axis=1),
            "on_bound": np.zeros(p, dtype=bool), "simple": np.zeros(p, dtype=bool)}


RULES = {"nearest": nearest_on_target, "scale": scale_on_target}


def nearest_design(arm, omega: float, rho_d: float, spec: dict, tol: float | None = None) -> dict:
    """The design rule (module notes) for one arm at one Omega, e.g. for a gain schedule.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s.
    rho_d : float
        Target in (0, 1).
    spec : dict
        ``reference`` and ``box`` gain sets, optional ``rule`` (``nearest``, default, or ``scale``),
        ``tol``, ``xtol``, ``max_iter``, ``rays``, ``ray_points``, ``candidates``.
    tol : float, optional
        Engine accuracy of |rho|max (default 1e-9).

    Returns
    -------
    dict
        ``gains``, ``rho_max``, ``converged``, ``reason``, ``distance_ln``, ``iterations``, ``evaluations``
        (gain sets valued), ``gradient_evaluations`` (of them, with their exact gradient), ``engine_calls``,
        ``steps``, ``liouville_residual``.
    """
    names = list(arm.gain_names)
    rule = spec.get("rule", "nearest")
    if rule not in RULES:
        raise ConfigError(f"design `rule` must be one of {sorted(RULES)}; got {rule!r}")
    eng = GainEngine([arm], omega, names, float(tol or 1e-9), arm, spec["reference"])
    r = RULES[rule](eng, np.zeros(1, dtype=int), np.array([float(rho_d)]), spec)
    return {"gains": {g: float(v) for g, v in zip(names, np.exp(r["X"][0]))}, "rho_max": float(r["rho"][0]),
            "converged": bool(r["converged"][0]), "reason": r["reason"][0], "distance_ln": float(r["distance"][0]),
            "iterations": int(r["iterations"][0]), "evaluations": int(r["evaluations"][0]),
            "gradient_evaluations": int(r["gradient_evaluations"][0]), "engine_calls": int(eng.calls),
            "steps": int(r["steps"][0]), "liouville_residual": float(r["liou"][0])}


def _batch(names, X):
    return {g: np.exp(X[:, i]) for i, g in enumerate(names)}


def correct_gains(evaluate, gains: dict, rho_d: float, tol: float = 1e-6, max_newton: int = 12,
                  gradient=None) -> dict:
    """Correct ``gains`` onto :math:`|\\rho|_{\\max} = \\rho_d` by minimum-norm Newton steps in :math:`\\ln k`.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(gains)``, ``gains`` a dict of arrays (B,), returns an object with arrays
        ``rho_max`` and ``liouville_residual`` (e.g. :func:`flexstudy.engine.stability.floquet` bound to
        an arm and :math:`\\Omega`).
    gains : dict
        Start ``{name: float}`` (all > 0), e.g. the neighbour's gains.
    rho_d : float
        Target in (0, 1).
    tol : float
        Convergence: :math:`|\\,|\\rho|_{\\max} - \\rho_d| \\le` ``tol``.
    max_newton : int
        Newton steps allowed.
    gradient : callable, optional
        ``gradient(gains)`` -> (|rho|max, :math:`\\partial\\ln|\\rho|_{\\max}/\\partial\\ln k` (B, G),
        Liouville residual), e.g. :func:`flexstudy.design.nearest.ln_gradient`: the exact gradient.
        Without it, forward differences of ``evaluate`` (step 1e-6 in ln k).

    Returns
    -------
    dict
        ``gains``, ``rho_max``, ``liouville_residual``, ``converged``, ``iterations`` (Newton steps
        taken), ``evaluations`` (gain sets evaluated).
    """
    names = list(gains)
    g = len(names)
    x = np.log(np.maximum(np.array([float(gains[n]) for n in names]), 1e-300))
    target = math.log(rho_d)
    evals = 0

    def probe(x0):
        """f and the gradient at x0: exact (one gain set), else forward differences (1 + G gain sets)."""
        nonlocal evals
        if gradient is not None:
            rho_, g_, liou_ = gradient(_batch(names, x0[None, :]))
            evals += 1
            with np.errstate(divide="ignore", invalid="ignore"):
                return float(np.log(rho_[0]) - target), np.asarray(g_[0], dtype=float), float(rho_[0]), float(liou_[0])
        X = np.repeat(x0[None, :], g + 1, axis=0)
        X[1:] += _FD_STEP * np.eye(g)
        r = evaluate(_batch(names, X))
        evals += g + 1
        rho = np.asarray(r.rho_max, dtype=float)
        f = np.log(rho) - target
        return f[0], (f[1:] - f[0]) / _FD_STEP, float(rho[0]), float(np.asarray(r.liouville_residual)[0])

    f, grad, rho, liou = probe(x)
    it = 0
    while abs(rho - rho_d) > 1e-3 * tol and it < max_newton:  # one step past tol: smoother curves
        it += 1
        nrm = float(grad @ grad)
        if not (np.isfinite(nrm) and nrm > 0):
            break
        step = -f * grad / nrm
        accepted = False
        for _ in range(8):  # halve until |f| decreases
            f1, grad1, rho1, liou1 = probe(x + step)
            if np.isfinite(f1) and abs(f1) < abs(f):
                accepted = True
                break
            step *= 0.5
        if not accepted:
            break
        x, f, grad, rho, liou = x + step, f1, grad1, rho1, liou1
    return {"gains": {n: float(np.exp(v)) for n, v in zip(names, x)}, "rho_max": rho, "liouville_residual": liou,
            "converged": bool(abs(rho - rho_d) <= tol), "iterations": it, "evaluations": evals}
