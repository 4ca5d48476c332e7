"""Pseudo-arclength continuation of the closed loop's periodic orbit, with its bifurcations.

A branch of T-periodic orbits of :mod:`flexstudy.response.orbits` is followed
in one parameter p: :math:`\\Omega/\\pi`, a gain (``gains.kp1``) or a numeric arm
parameter (``parameters.payload_mass``).  The unknowns are the K segment start
states S and p, :math:`u = (S, p)`, in scaled form (each state component divided
by its amplitude on the starting orbit, p by the width of the range), and the
equations are the segment joins of :func:`flexstudy.response.orbits.flow`,

.. math::
    R_k(S, p) = x_k(\\text{end}; S_k, p) - S_{k+1} = 0,\\qquad k = 0..K-1 \\ (\\text{mod } K),

with the Jacobian :math:`[\\partial R/\\partial S \\mid \\partial R/\\partial p]` from the
variational equations (:math:`\\Phi_k` on the block diagonal, :math:`-I` beside it)
and :math:`\\partial R/\\partial p` from a central difference of two runs of the orbit alone
(the derivative of the discrete joins).

Predictor-corrector
-------------------
From a point :math:`u_j` with unit tangent :math:`t_j` (the null vector of the
Jacobian, oriented like :math:`t_{j-1}`), the predictor is :math:`u_j + \\Delta s\\, t_j`
and the corrector solves :math:`R(u) = 0`, :math:`t_j\\cdot(u - u_{pred}) = 0`
(Keller's pseudo-arclength), which passes folds, by Broyden and Newton stages
(:func:`_correct`).  Step control: a corrector that converges in few iterations
grows :math:`\\Delta s` by 1.6 or 1.3 up to ``ds_max``; one that fails halves it,
down to ``ds_min`` (the branch then stops with the reason recorded).

Bifurcations
------------
Test functions of the multipliers :math:`\\mu_i` of each point, as in MatCont:

* fold (a multiplier through +1, the branch turns back): :math:`\\psi_F = t_p`, the
  parameter component of the tangent;
* period doubling (a real multiplier through -1): :math:`\\psi_{PD} = \\prod_i (1 + \\mu_i)`;
* Neimark-Sacker (a complex pair through :math:`|\\mu| = 1`):
  :math:`\\psi_{NS} = \\prod_{i<j}(\\mu_i\\mu_j - 1)`, accepted only if the critical pair
  is complex (a real pair with :math:`\\mu_i\\mu_j = 1` is a neutral saddle, not a bifurcation).

A sign change between two points is located by the Illinois (regula falsi)
iteration on the chord between them: each trial point is corrected onto the
branch in the hyperplane orthogonal to the chord, until the bracket in p is
narrower than ``locate_tol`` (1e-7 in the parameter's unit).  After a period
doubling the T-periodic branch continues (unstable); the 2T orbit that branches
off is not followed.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..engine.stability import floquet
from ..errors import ConfigError
from .orbits import ORBIT_DEFAULTS, OrbitField, _ORDER, _scale, _sorted, flow, match_multipliers, monodromy, \
    orbit_problem, periodic_orbit, _stable_steps

__all__ = [
    "CONTINUATION_DEFAULTS",
    "FunctionField",
    "Branch",
    "parameter_family",
    "parameter_paths",
    "check_path",
    "start_value",
    "check_continuation",
    "continue_orbits",
    "test_functions",
    "arm_continuation",
    "merge_branches",
]

_LOG = logging.getLogger("flexstudy.response.continuation")

#: Settings of a continuation (an absent key means these); ``ds`` in units of the range width.
CONTINUATION_DEFAULTS = {"ds": 0.02, "ds_min": 1e-5, "ds_max": 0.05, "max_points": 200, "locate_tol": 1e-7,
                         "corrector_tol": 1e-9, "max_corrector": 8, "direction": 1, "x0_tol": 1e-7,
                         "multiplier_tol": 1e-8}

BIFURCATION_TYPES = ("fold", "period_doubling", "neimark_sacker")


class FunctionField:
    """A T-periodic vector field given as a function, in the protocol of :class:`OrbitField`.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, X)`` with t of shape (k,) (s) and X of shape (m, k), returning (m, k).
    period : float
        T (s).
    m : int
        State dimension.
    """

    def __init__(self, rhs, period: float, m: int):
        self.rhs, self.period, self.m = rhs, float(period), int(m)
        self.omega = 2.0 * np.pi / self.period
        self.gains, self.arm = {}, None

    def nodes(self, tau0: float, tau1: float, steps: int):
        from .orbits import _C
        h = (tau1 - tau0) / steps
        tau = tau0 + h * (np.arange(steps)[:, None] + _C[None, :])
        return ((tau * self.period)[..., None],)

    def __call__(self, ref, X):
        t = np.broadcast_to(np.asarray(ref[0], dtype=float).reshape(-1), (X.shape[1],))
        return self.period * self.rhs(t, X)

    def peak(self, t, states):
        """Amplitude of an orbit: max |x_1|."""
        return float(np.max(np.abs(states[:, 0])))


def _arm_peak(field: OrbitField):
    def peak(t, states):
        qR = field.arm.fundamental(t, field.omega)[0]
        return float(np.max(np.abs(field.arm.mode_tip_deflection(qR + states[:, :field.n]))))
    return peak


def parameter_family(arm, omega: float, gains: dict, path: str, source: str = "continuation"):
    """The vector field as a function of one parameter.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s (held fixed unless ``path`` is ``omega_over_pi``).
    gains : dict
        One gain set (held fixed except the one named by ``path``).
    path : str
        ``"omega_over_pi"``, ``"gains.<name>"`` (a name of ``arm.gain_names``) or
        ``"parameters.<name>"`` (a numeric key of the arm's parameters other than ``length``,
        on which the modal constants depend).
    source : str
        Where the path came from, for messages.

    Returns
    -------
    make : callable
        ``make(p) -> OrbitField``.
    p0 : float
        The parameter's value at (arm, omega, gains).
    linear : callable
        ``linear(p) -> float``, :math:`|\\rho|_{\\max}` of the linearization at p.

    Raises
    ------
    ConfigError
        Naming ``source`` and the path, on an unknown path.
    """
    check_path(arm, path, source)
    g = {k: float(np.atleast_1d(v)[0]) for k, v in gains.items()}
    kind, _, name = str(path).partition(".")

    def lin(a, om, gg):
        return float(floquet(a, om, {k: np.array([v]) for k, v in gg.items()}).rho_max[0])

    if path == "omega_over_pi":
        return (lambda p: orbit_problem(arm, p * np.pi, g)), omega / np.pi, (lambda p: lin(arm, p * np.pi, g))
    if kind == "gains":
        return ((lambda p: orbit_problem(arm, omega, {**g, name: p})), g[name],
                (lambda p: lin(arm, omega, {**g, name: p})))
    params = arm.params

    def with_p(p):
        return dataclasses.replace(arm, params={**params, name: float(p)})
    return ((lambda p: orbit_problem(with_p(p), omega, g)), float(params[name]),
            (lambda p: lin(with_p(p), omega, g)))


def parameter_paths(arm) -> list:
    """The parameter paths a continuation of ``arm`` accepts (:func:`parameter_family`)."""
    params = getattr(arm, "params", None) or {}
    return ["omega_over_pi"] + [f"gains.{k}" for k in arm.gain_names] + \
        [f"parameters.{k}" for k, v in params.items()
         if k != "length" and isinstance(v, (int, float)) and not isinstance(v, bool)]


def check_path(arm, path: str, source: str = "continuation") -> None:
    """Raise :class:`ConfigError` naming ``source`` unless ``path`` is one of :func:`parameter_paths`."""
    allowed = parameter_paths(arm)
    if path not in allowed:
        raise ConfigError(f"{source}.parameter: expected one of {allowed}; got {path!r}")


def start_value(arm, spec: dict, omega_over_pi: float | None, gains: dict | None):
    """The parameter's value at the start of a continuation, or None when only the design knows it
    (a gain path starting from a case's designed gains)."""
    path = spec["parameter"]
    kind, _, name = path.partition(".")
    if path == "omega_over_pi":
        return omega_over_pi
    if kind == "gains":
        return None if gains is None else float(gains[name])
    return float(arm.params[name])


def check_continuation(spec: dict, p0: float | None, source: str = "continuation") -> dict:
    """Library check of a continuation's settings (the workflow's schema checks the same).

    Parameters
    ----------
    spec : dict
        ``range`` [p_min, p_max] and the optional keys of :data:`CONTINUATION_DEFAULTS`.
    p0 : float or None
        The start's parameter value, which the range must contain (None: not known yet, not checked).
    source : str
        The key path, for messages.

    Returns
    -------
    dict
        The settings with the defaults filled in.

    Raises
    ------
    ConfigError
    """
    out = {**CONTINUATION_DEFAULTS, **{k: v for k, v in spec.items() if k in CONTINUATION_DEFAULTS}}
    rng = spec.get("range")
    if not (isinstance(rng, (list, tuple)) and len(rng) == 2 and all(np.isfinite(float(v)) for v in rng)
            and float(rng[0]) < float(rng[1])):
        raise ConfigError(f"{source}.range: expected [min, max] with min < max; got {rng!r}")
    lo, hi = float(rng[0]), float(rng[1])
    if p0 is not None and not lo <= p0 <= hi:
        raise ConfigError(f"{source}.range: must contain the start value {p0:.6g} of the parameter; got [{lo}, {hi}]")
    for key in ("ds", "ds_min", "ds_max", "locate_tol", "corrector_tol", "x0_tol", "multiplier_tol"):
        v = out[key]
        if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
            raise ConfigError(f"{source}.{key}: expected a number > 0; got {v!r}")
    if not out["ds_min"] <= out["ds"] <= out["ds_max"]:
        raise ConfigError(f"{source}: expected ds_min <= ds <= ds_max; got {out['ds_min']}, {out['ds']}, "
                          f"{out['ds_max']}")
    if int(out["max_points"]) < 2 or int(out["max_corrector"]) < 1:
        raise ConfigError(f"{source}: expected max_points >= 2 and max_corrector >= 1; got {out['max_points']}, "
                          f"{out['max_corrector']}")
    if out["direction"] not in (1, -1):
        raise ConfigError(f"{source}.direction: expected 1 or -1; got {out['direction']!r}")
    out["range"] = [lo, hi]
    return out


def test_functions(mult, tangent_p: float) -> dict:
    """The fold, period-doubling and Neimark-Sacker test functions of one point (module docstring)."""
    mu = np.asarray(mult, dtype=complex)
    i, j = np.triu_indices(mu.size, 1)
    return {"fold": float(tangent_p), "period_doubling": float(np.real(np.prod(1.0 + mu))),
            "neimark_sacker": float(np.real(np.prod(mu[i] * mu[j] - 1.0)))}


@dataclass
class Branch:
    """A continued branch: ``points`` (one row per point) and ``bifurcations`` (one row per located point)."""

    points: pd.DataFrame
    bifurcations: pd.DataFrame
    stop: str


class _Problem:
    """The scaled continuation equations of one family."""

    def __init__(self, make, p0, width, K, per, sc):
        self.make, self.p0, self.width, self.K, self.per, self.sc = make, p0, width, K, per, sc
        self.m = sc.size
        self.dxdp = None

    def p_of(self, u):
        return self.p0 + u[-1] * self.width

    def state(self, u):
        return u[:-1].reshape(self.K, self.m) * self.sc

    def evaluate(self, u):
        """The joins, their Jacobian and the run at u (None if the integration is not finite): the state
        columns from the variational equations, the parameter column dR/dp from a central difference of two
        orbit-only runs at p +- 1e-6 width (the derivative of the discrete joins)."""
        p = self.p_of(u)
        d = 1e-6 * self.width
        f, fp, fm = self.field(p), self.field(p + d), self.field(p - d)
        if f is None or fp is None or fm is None:
            return None
        S = self.state(u)
        run = flow(f, S, self.per, self.K)
        if not (np.all(np.isfinite(run["x"])) and np.all(np.isfinite(run["phi"]))):
            return None
        xp = flow(fp, S, self.per, self.K, variational=False)["x"]
        xm = flow(fm, S, self.per, self.K, variational=False)["x"]
        dxdp = (xp - xm) / (2.0 * d)
        if not np.all(np.isfinite(dxdp)):
            return None
        self.dxdp = dxdp
        R = (run["x"] - np.roll(S, -1, axis=0)) / self.sc
        return {"R": R.ravel(), "J": self.jacobian(run), "run": run, "field": f, "p": p, "u": u}

    def field(self, p):
        """The vector field at p, or None where the family has none (e.g. a corrector iterate at Omega <= 0)."""
        try:
            return self.make(p)
        except ConfigError:
            return None

    def residual(self, u):
        """The scaled joins at u from the orbit alone (no variational equations), or None if not finite."""
        S, f = self.state(u), self.field(self.p_of(u))
        if f is None:
            return None
        run = flow(f, S, self.per, self.K, variational=False)
        if not np.all(np.isfinite(run["x"])):
            return None
        return ((run["x"] - np.roll(S, -1, axis=0)) / self.sc).ravel()

    def jacobian(self, run):
        """[dR/dS | dR/dp] in the current scaling, from a run with its variational equations and the
        parameter column of the last evaluation."""
        K, m, sc = self.K, self.m, self.sc
        J = np.zeros((K * m, K * m + 1))
        for k in range(K):
            J[k * m:(k + 1) * m, k * m:(k + 1) * m] = run["phi"][k] * sc[None, :] / sc[:, None]
            j = (k + 1) % K
            J[k * m:(k + 1) * m, j * m:(j + 1) * m] -= np.eye(m)
        J[:, -1] = (self.dxdp / sc).ravel() * self.width
        return J


def _tangent(J, prev):
    A = np.vstack([J, prev[None]])
    rhs = np.zeros(A.shape[0])
    rhs[-1] = 1.0
    t = np.linalg.solve(A, rhs)
    t /= np.linalg.norm(t)
    return t if t @ prev >= 0 else -t


#: Broyden iterations of the corrector before it falls back to Newton, and the contraction per iteration below
#: which it does
_MAX_CHORD, _CHORD_RATE = 15, 0.7


def _chord(prob, u_pred, normal, tol, jac, anchor=None):
    """Broyden's method from the Jacobian ``jac`` of a nearby point: each iteration integrates the orbit alone
    (about a seventh of the cost of a Newton iteration with the variational equations) and updates the inverse
    of the bordered Jacobian by rank one ("good" Broyden).  Returns (u, iterations) at a point whose joins hold
    to tol, or (None, iterations) when the joins grow or do not hold after ``_MAX_CHORD`` iterations.
    ``anchor``: the point of the hyperplane ``normal . (u - anchor) = 0`` (default ``u_pred``)."""
    anchor = u_pred if anchor is None else anchor
    try:
        H = np.linalg.inv(np.vstack([jac, normal[None]]))
    except np.linalg.LinAlgError:
        return None, 0
    if not np.all(np.isfinite(H)):
        return None, 0
    u = u_pred.copy()
    R = prob.residual(u)
    if R is None:
        return None, 1
    g = np.concatenate([R, [normal @ (u - anchor)]])
    last = np.inf
    for it in range(1, _MAX_CHORD + 1):
        size = float(np.max(np.abs(g[:-1])))
        if size < tol:
            return u, it
        if size > _CHORD_RATE * last:  # not contracting: Newton instead
            return None, it
        last = size
        du = -H @ g
        u = u + du
        R = prob.residual(u)
        if R is None or not np.all(np.isfinite(u)):
            return None, it
        gn = np.concatenate([R, [normal @ (u - anchor)]])
        Hy = H @ (gn - g)
        den = du @ Hy
        if den != 0.0 and np.isfinite(den):
            H += np.outer(du - Hy, du @ H) / den
        g = gn
    return (u, _MAX_CHORD) if float(np.max(np.abs(g[:-1]))) < tol else (None, _MAX_CHORD)


def _correct(prob, u_pred, normal, tol, max_it, jac=None):
    """The point of the branch on the hyperplane ``normal . (u - u_pred) = 0``.

    First Broyden from ``jac`` (a nearby point's Jacobian) when given; else, or if that does not contract,
    Newton: one full evaluation at the predictor and its Newton step, then Broyden from that fresh Jacobian,
    and full Newton iterations only if Broyden stalls again.  Returns ((u, ev), iterations, kind) or
    (None, iterations, kind): ev is the full evaluation at u (its Jacobian for the tangent and the
    multipliers); kind is ``"chord"`` (Broyden from ``jac``), ``"newton+chord"`` or ``"newton"``."""
    if jac is not None:
        u, its = _chord(prob, u_pred, normal, tol, jac)
        if u is not None:
            ev = prob.evaluate(u)
            if ev is not None and np.max(np.abs(ev["R"])) < tol:
                return (u, ev), its, "chord"
    u = u_pred.copy()
    last = np.inf
    for it in range(1, max_it + 1):
        ev = prob.evaluate(u)
        if ev is None:
            return None, it, "newton"
        g = np.concatenate([ev["R"], [normal @ (u - u_pred)]])
        size = float(np.max(np.abs(ev["R"])))
        # converged: the joins hold to tol (scaled) after at least one Newton step; the next step
        # would be of the order of this residual
        if it > 1 and size < tol:
            return (u, ev), it, "newton"
        if it > 2 and size > 0.5 * last:  # Newton is not converging from this predictor: a smaller step
            return None, it, "newton"
        last = size
        try:
            du = np.linalg.solve(np.vstack([ev["J"], normal[None]]), -g)
        except np.linalg.LinAlgError:
            return None, it, "newton"
        u = u + du
        if not np.all(np.isfinite(u)):
            return None, it, "newton"
        if it == 1:  # Broyden from the predictor's own Jacobian
            uc, its = _chord(prob, u, normal, tol, ev["J"], anchor=u_pred)
            if uc is not None:
                evc = prob.evaluate(uc)
                if evc is not None and np.max(np.abs(evc["R"])) < tol:
                    return (uc, evc), 1 + its, "newton+chord"
    ev = prob.evaluate(u)
    if ev is not None and np.max(np.abs(ev["R"])) < tol:
        return (u, ev), max_it, "newton"
    return None, max_it, "newton"


def _point_info(prob, u, ev, tangent):
    mult = _sorted(np.linalg.eigvals(monodromy(ev["run"]["phi"])))
    psi = test_functions(mult, tangent[-1])
    return mult, psi


def continue_orbits(make, p0: float, spec: dict, starts, steps: int, *, peak=None, linear=None, columns=None,
                    path: str = "p", logger: logging.Logger | None = None) -> Branch:
    """Follow the branch of periodic orbits through ``starts`` at p0 over ``spec['range']``.

    Parameters
    ----------
    make : callable
        ``make(p) -> field`` (:class:`OrbitField` or :class:`FunctionField`).
    p0 : float
        Parameter at the start.
    spec : dict
        Checked by :func:`check_continuation` (``range``, ``ds``, ...).
    starts : ndarray (K, m)
        Segment start states of a converged orbit at p0 (:attr:`PeriodicOrbit.starts`).
    steps : int
        Runge-Kutta steps per segment (:attr:`PeriodicOrbit.steps` / K); re-checked against the
        stiffness at every point and doubled when needed.
    peak : callable, optional
        ``peak(field, t, states) -> float``, the amplitude column (default max |x_1|).
    linear : callable, optional
        ``linear(p) -> float``, the linearized |rho|max column (default NaN).
    columns : callable, optional
        ``columns(field, t, states) -> dict``: further columns of each point (e.g. the model's validity).
    path : str
        The parameter's name, written into the tables.

    Returns
    -------
    Branch
    """
    log = logger or _LOG
    s = check_continuation(spec, p0, f"continuation over {path}")
    lo, hi = s["range"]
    width = hi - lo
    S0 = np.asarray(starts, dtype=float)
    K, m = S0.shape
    f0 = make(p0)
    run0 = flow(f0, S0, steps, K)
    # states scaled by their amplitude times sqrt(K m): a change of the whole orbit by a fraction r
    # counts as r in the arclength, as a change of the parameter by r times the range width does
    sc = _scale(run0["states"]) * np.sqrt(K * m)
    prob = _Problem(make, p0, width, K, int(steps), sc)
    u = np.concatenate([(S0 / sc).ravel(), [0.0]])
    ev = prob.evaluate(u)
    # the start's tangent: dS/dp from the Jacobian, oriented by `direction`
    J = ev["J"]
    dS = np.linalg.lstsq(J[:, :-1], -J[:, -1], rcond=None)[0]
    t = np.concatenate([dS, [1.0]])
    t = s["direction"] * t / np.linalg.norm(t)
    ds = float(s["ds"])
    rows, bifs, stop = [], [], "max_points"
    mult, psi = _point_info(prob, u, ev, t)

    def error(ev, mult):
        """The multipliers' error estimate at a point: the difference from the same joins integrated with half
        the steps per segment, / 255 for the order-8 method; where that is above ``multiplier_tol`` (or half
        the steps leave the stability region, or a segment has one step), the difference from twice the steps,
        which bounds the error of these steps."""
        f, S = ev["field"], prob.state(ev["u"])

        def diff(per):
            other = flow(f, S, per, K)
            if not (np.all(np.isfinite(other["phi"])) and np.all(np.isfinite(other["x"]))):
                return np.inf
            return float(match_multipliers(mult, np.linalg.eigvals(monodromy(other["phi"]))))

        est = diff(prob.per // 2) / (2.0 ** _ORDER - 1.0) if prob.per >= 2 else np.inf
        return est if est <= s["multiplier_tol"] else diff(2 * prob.per)

    def record(u, ev, t, mult, its, corrector):
        f, run = ev["field"], ev["run"]
        states = np.vstack([run["states"][:, :-1].reshape(-1, m), run["x"][-1:]])
        tt = np.linspace(0.0, f.period, states.shape[0])
        row = {"path": path, "point": len(rows), "parameter": ev["p"], "mu_max": float(np.abs(mult[0])),
               "sigma": float(np.log(np.abs(mult[0])) / f.period),
               "amplitude": float(peak(f, tt, states)) if peak else float(np.max(np.abs(states[:, 0]))),
               "rho_max_linear": float(linear(ev["p"])) if linear else float("nan"),
               "stable": bool(np.abs(mult[0]) < 1.0), "residual": float(np.max(np.abs(ev["R"]))),
               "tangent_p": float(t[-1]), "ds": float(ds), "corrector_iterations": int(its), "corrector": corrector,
               "steps": int(prob.per * K), "multiplier_error": error(ev, mult)}
        if columns is not None:
            row.update(columns(f, tt, states))
        for i, mu in enumerate(mult):
            row[f"mu_re_{i + 1}"], row[f"mu_im_{i + 1}"] = float(mu.real), float(mu.imag)
        rows.append(row)

    record(u, ev, t, mult, 0, "start")
    jac, skip_chord = ev["J"], 0
    while len(rows) < int(s["max_points"]):
        u_pred = u + ds * t
        # Broyden first unless it failed within the last 3 points (a branch whose Jacobian turns fast with the
        # parameter, e.g. a lightly damped fast mode over a long period, needs Newton at every point)
        got, its, corr = _correct(prob, u_pred, t, s["corrector_tol"], int(s["max_corrector"]),
                                  jac if skip_chord == 0 else None)
        skip_chord = max(skip_chord - 1, 0) if corr == "chord" or skip_chord else 3
        if got is None:
            ds *= 0.5
            if ds < s["ds_min"]:
                stop = f"step below ds_min = {s['ds_min']:g} at parameter {prob.p_of(u):.8g}"
                break
            continue
        un, evn = got
        pn = evn["p"]
        last = False
        if not lo <= pn <= hi:  # the last point: on the end of the range (corrector at fixed p)
            bound = hi if pn > hi else lo
            pu = prob.p_of(u)
            guess = u + (bound - pu) / (pn - pu) * (un - u)
            e_p = np.zeros_like(u)
            e_p[-1] = 1.0
            got, its, corr = _correct(prob, guess, e_p, s["corrector_tol"], int(s["max_corrector"]), jac)
            if got is None:
                stop = f"left the range (no orbit found at its end {bound:g})"
                break
            un, evn = got
            last = True
            stop = f"reached the end of the range, {bound:g}"
        tn = _tangent(evn["J"], t)
        multn, psin = _point_info(prob, un, evn, tn)
        for kind in BIFURCATION_TYPES:
            if np.sign(psi[kind]) != np.sign(psin[kind]) and psi[kind] != 0.0:
                b = _locate(prob, kind, u, un, psi[kind], psin[kind], t, s, log, jac)
                if b is not None:
                    b["path"] = path
                    bifs.append(b)
        u, ev, t, mult, psi = un, evn, tn, multn, psin
        jac = ev["J"]
        record(u, ev, t, mult, its, corr)
        log.info("point %d: %s = %.8g, |mu|max %.6f, %d iterations (%s), ds %.3g, %d steps", len(rows) - 1,
                 path, ev["p"], float(np.abs(mult[0])), its, corr, ds, prob.per * K)
        if last:
            break
        # step control: chord iterations contract linearly (about ds per iteration), Newton's quadratically
        grow = (1.6 if its <= 5 else 1.3 if its <= 8 else 1.0) if corr != "newton" else (
            1.6 if its <= 3 else 1.3 if its <= 4 else 1.0)
        ds = min(ds * grow, s["ds_max"])
        # the states' scale follows the orbit: a component that has grown (or shrunk) by more than 2x since
        # the scale was set is rescaled, so that the arclength keeps measuring relative changes of the orbit
        # (a scale fixed at the start lets a growing component absorb every step)
        new_sc = _scale(ev["run"]["states"]) * np.sqrt(K * m)
        ratio = new_sc / prob.sc
        if np.any(ratio > 2.0) or np.any(ratio < 0.5):
            S_now = prob.state(u)
            tS = t[:-1].reshape(K, m) * prob.sc
            prob.sc = new_sc
            u = np.concatenate([(S_now / new_sc).ravel(), u[-1:]])
            t = np.concatenate([(tS / new_sc).ravel(), t[-1:]])
            t /= np.linalg.norm(t)
            jac = prob.jacobian(ev["run"])
        # the multipliers' error control: twice the steps for the next points when this point's estimate is
        # above multiplier_tol (the row keeps its own estimate)
        if rows[-1]["multiplier_error"] > s["multiplier_tol"]:
            prob.per *= 2
            jac = None
            log.info("multiplier error %.2e above %.1e: %d steps per period from here", rows[-1]["multiplier_error"],
                     s["multiplier_tol"], prob.per * K)
        # keep the step count inside the stability region as the parameter moves
        need = _stable_steps(ev["field"], prob.state(u), 1, K)
        if need > prob.per:
            prob.per = need
    points = pd.DataFrame(rows)
    cols = ["path", "type", "parameter", "bracket", "iterations", "mu_re", "mu_im", "mu_abs", "mu_max", "test_value",
            "note"]
    table = pd.DataFrame(bifs, columns=cols) if bifs else pd.DataFrame({c: pd.Series(dtype=object if c in (
        "path", "type", "note") else float) for c in cols})
    log.info("continuation over %s: %d points, %d bifurcations, stop: %s", path, len(rows), len(bifs), stop)
    return Branch(points=points, bifurcations=table, stop=stop)


def _locate(prob, kind, ua, ub, fa, fb, t, s, log, jac=None):
    """Illinois iteration on the chord ua -> ub for the zero of one test function."""
    d = ub - ua
    normal = d / np.linalg.norm(d)
    lo, hi, flo, fhi = 0.0, 1.0, fa, fb
    pa, pb = prob.p_of(ua), prob.p_of(ub)
    best, side, it = None, 0, 0
    for it in range(1, 61):
        th = (lo * fhi - hi * flo) / (fhi - flo)
        got, _, _ = _correct(prob, ua + th * d, normal, s["corrector_tol"], int(s["max_corrector"]), jac)
        if got is None:
            th = 0.5 * (lo + hi)
            got, _, _ = _correct(prob, ua + th * d, normal, s["corrector_tol"], int(s["max_corrector"]), jac)
            if got is None:
                log.warning("%s between %.8g and %.8g: the corrector failed; not located", kind, pa, pb)
                return None
        u, ev = got
        jac = ev["J"]
        tt = _tangent(ev["J"], t)
        mult, psi = _point_info(prob, u, ev, tt)
        f = psi[kind]
        best = (u, ev, mult, f)
        if np.sign(f) == np.sign(flo):
            lo, flo = th, f
            if side == -1:
                fhi *= 0.5
            side = -1
        else:
            hi, fhi = th, f
            if side == 1:
                flo *= 0.5
            side = 1
        plo, phi_ = prob.p_of(ua + lo * d), prob.p_of(ua + hi * d)
        if abs(phi_ - plo) < s["locate_tol"] or f == 0.0:
            break
    u, ev, mult, f = best
    p = ev["p"]
    bracket = abs(prob.p_of(ua + hi * d) - prob.p_of(ua + lo * d))
    if kind == "fold":
        crit = mult[np.argmin(np.abs(mult - 1.0))]
        note = "the branch turns back"
    elif kind == "period_doubling":
        crit = mult[np.argmin(np.abs(mult + 1.0))]
        note = "a 2T orbit branches off (not followed)"
    else:
        i, j = np.triu_indices(mult.size, 1)
        k = int(np.argmin(np.abs(mult[i] * mult[j] - 1.0)))
        crit = mult[i[k]] if mult[i[k]].imag >= 0 else mult[j[k]]
        if abs(crit.imag) < 1e-6 * max(1.0, abs(crit)):
            log.info("neutral saddle (real pair with product 1) at %.8g: not a bifurcation", p)
            return None
        note = f"torus: rotation number {np.angle(crit) / (2 * np.pi):.6f}"
    log.info("%s at parameter %.9g (bracket %.1e, %d iterations): critical multiplier %.6f%+.6fj", kind, p, bracket,
             it, crit.real, crit.imag)
    return {"type": kind, "parameter": float(p), "bracket": float(bracket), "iterations": int(it),
            "mu_re": float(crit.real), "mu_im": float(crit.imag), "mu_abs": float(abs(crit)),
            "mu_max": float(np.max(np.abs(mult))), "test_value": float(f), "note": note}


def arm_continuation(arm, omega: float, gains: dict, path: str, spec: dict, *, orbit: dict | None = None,
                     source: str = "continuation", validity: dict | None = None,
                     logger: logging.Logger | None = None) -> Branch:
    """Continue the orbit of an arm's closed loop from (omega, gains) in one parameter.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s: the start (with ``path = "omega_over_pi"``: the start value Omega/pi is omega/pi).
    gains : dict
        One gain set.
    path : str
        See :func:`parameter_family`.
    spec : dict
        See :func:`check_continuation`.
    orbit : dict, optional
        Settings of :func:`flexstudy.response.orbits.periodic_orbit` for the start.
    source : str
        The key path of the continuation, for messages.
    validity : dict, optional
        Thresholds of the model's validity (:func:`flexstudy.validity.resolve_thresholds`): every point
        carries the validity columns of its orbit (:data:`flexstudy.validity.COLUMNS`).

    Returns
    -------
    Branch

    Raises
    ------
    ConfigError
        On a bad path or settings (before any integration), or if the start orbit does not converge.
    """
    make, p0, linear = parameter_family(arm, omega, gains, path, source)
    checked = check_continuation(spec, p0, source)
    f0 = make(p0)
    # the start orbit: the study's orbit settings, with the continuation's own tolerances
    settings = {k: v for k, v in (orbit or {}).items() if k in ORBIT_DEFAULTS}
    settings.update(x0_tol=checked["x0_tol"], multiplier_tol=checked["multiplier_tol"])
    o = periodic_orbit(arm, f0.omega, f0.gains, field=f0, **settings, logger=logger)
    if not o.converged:
        raise ConfigError(f"{source}: the start orbit at {path} = {p0:.6g} did not converge: {o.reason}")
    K = o.starts.shape[0]
    lo, hi = float(spec["range"][0]), float(spec["range"][1])
    first = int(spec.get("direction", 1))
    from ..validity import COLUMNS as VALIDITY_COLUMNS, resolve_thresholds, validity_measures
    thresholds = resolve_thresholds(validity)

    def columns(f, t, states):
        # the point's own arm (a parameter path may change it) and Omega; the elastic coordinates of the orbit
        v = validity_measures(f.arm, f.omega, states[:, f.arm.n_actuated:f.n], thresholds)
        return {k: (np.nan if v[k] is None else v[k]) for k in VALIDITY_COLUMNS}

    kw = dict(peak=lambda f, t, x: _arm_peak(f)(t, x), linear=linear, columns=columns, path=path, logger=logger)
    a = continue_orbits(make, p0, {**spec, "direction": first}, o.starts, o.steps // K, **kw)
    if not lo < p0 < hi:  # the start at an end of the range: one direction only
        return a
    b = continue_orbits(make, p0, {**spec, "direction": -first}, o.starts, o.steps // K, **kw)
    return merge_branches(a, b)


def merge_branches(a: Branch, b: Branch) -> Branch:
    """One branch from two halves continued from the same start in opposite directions: b reversed, then a
    (the start once); ``point`` renumbered along the branch."""
    pb = b.points.iloc[:0:-1] if len(b.points) > 1 else b.points.iloc[:0]
    pts = pd.concat([pb, a.points], ignore_index=True)
    pts["point"] = np.arange(len(pts))
    bifs = pd.concat([d for d in (b.bifurcations, a.bifurcations) if len(d)], ignore_index=True) \
        if len(a.bifurcations) or len(b.bifurcations) else a.bifurcations
    return Branch(points=pts, bifurcations=bifs, stop=f"{b.stop} | {a.stop}")
