"""The closed loop's own periodic orbit and its Floquet multipliers.

The papers (and :mod:`flexstudy.engine`) judge stability from the equations
*linearized about the rigid reference motion* :math:`q^R(t)`.  Under PD control
the nonlinear closed loop of :mod:`flexstudy.response.nonlinear`,

.. math::
    \\dot x = f(t, x),\\qquad x = [y; \\dot y],\\quad q = q^R(t) + y,\\qquad
    M(q)\\ddot q + b(q, \\dot q) = Q(t, y, \\dot y),

with :math:`Q_{act} = \\tau^R(t) - K_P y_{act} - K_D\\dot y_{act}`, :math:`Q_e = 0`,
runs on its own T-periodic orbit :math:`x^*(t)` with the link deflected; the
stability of the arm is that of this orbit: the eigenvalues (multipliers
:math:`\\mu`) of its monodromy :math:`\\Phi(T) = \\partial x(T; x_0)/\\partial x_0`.

Shooting
--------
The orbit is the root of :math:`G(x_0) = x(T; x_0) - x_0`.  Newton's step (see
Segments below for the form actually solved) is
:math:`(I - \\Phi)\\,\\Delta = G(x_0)`, :math:`x_0 \\leftarrow x_0 + \\Delta`, with
:math:`\\Phi` from the **variational equations** integrated with the orbit,

.. math::
    \\dot\\Phi = J(t, x(t))\\,\\Phi,\\quad \\Phi(0) = I,\\qquad
    \\dot s = \\operatorname{tr} J(t, x(t)),\\quad s(0) = 0,

(:math:`J = \\partial f/\\partial x`, :math:`s` for Liouville's identity
:math:`\\det\\Phi(T) = e^{s(T)}`).  Every stage of the integrator evaluates
:math:`f` at the stage state and at the 4m states :math:`x \\pm \\epsilon_j e_j`,
:math:`x \\pm 2\\epsilon_j e_j` in one vectorized call; :math:`J` is the fourth-order
central difference of :math:`f` (:math:`\\epsilon_j = 10^{-4}\\max(1, |x_j|)`;
truncation error :math:`O(\\epsilon^4)`, rounding about 1e-12 relative), so the
monodromy is that of the discretized variational system, not a difference of
perturbed trajectories.  The default start is the rigid motion, y = 0: the first
Newton step from it is the periodic response of the linearization about the
orbit through y = 0, i.e. nearly the papers' linear periodic response.

Integrator and tolerances
-------------------------
A fixed-step explicit Runge-Kutta method of order 8 (the 12-stage
Dormand-Prince 8(5,3) tableau used as a fixed-step method) on the orbit, the
variational and the trace equations together, N steps per period.  The
tolerances are met as follows:

* on :math:`x_0` (``x0_tol``, default 1e-9): Newton stops when the scaled
  periodicity residual :math:`\\max_i |G_i|/s_i` and the last Newton step are below
  ``x0_tol`` (:math:`s_i` the amplitude of component i over the orbit, floor 1e-12),
  the correction computed from the last integration, so no extra period is integrated;
* on the multipliers (``multiplier_tol``, default 1e-8 absolute): after
  convergence with N steps, x(T) and the multipliers are recomputed with N/2
  steps; for an order-8 method the error of the N-step result is about the
  difference / 255 (``multiplier_error``, ``x0_error``).  If either estimate is
  above its tolerance, N is doubled and Newton resumed from the current
  :math:`x_0`.

Segments
--------
The period is cut into K segments (``segments``, default 16) integrated side by
side as one batch, so one period costs N/K sequential steps instead of N (the
vector field's cost is dominated by the per-call overhead, not the batch size).
The unknowns are the segment starts :math:`S_k`, the equations the joins
:math:`R_k = x_k(\\text{end}) - S_{k+1} = 0` (k mod K), and the Newton step is
condensed onto the start state (:func:`newton_step`): with
:math:`\\Phi = \\Phi_{K-1}\\cdots\\Phi_0`, :math:`(I - \\Phi)\\Delta_0 = r`; K = 1 is single
shooting on :math:`G(x_0) = x(T; x_0) - x_0`.  At convergence the segments join
into one orbit, and its monodromy is the product of the segment matrices.

Fallbacks
---------
If a full Newton step does not reduce the residual it is halved (damped Newton,
up to 10 times).  If damped Newton stalls, Newton is restarted with 4K segments
(shorter segments: less nonlinearity per segment), ``method =
"multiple_shooting"``.  When neither converges, :class:`PeriodicOrbit` carries ``converged = False``
and ``reason`` says why; nothing is silently returned as an orbit.

Parameters of the problem
-------------------------
:func:`orbit_problem` builds the vector field for Omega, a gain set and an
``amplitude`` scale of the reference motion (1: the physical motion; small:
the orbit tends to the linearization's response and its multipliers to the
linear ones).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.integrate._ivp import dop853_coefficients as _dop

from ..engine.stability import floquet
from ..errors import ConfigError, NumericalError
from .periodic import periodic_response, single_gain_set

__all__ = [
    "ORBIT_DEFAULTS",
    "OrbitField",
    "PeriodicOrbit",
    "orbit_problem",
    "flow",
    "periodic_orbit",
    "newton_step",
    "monodromy",
    "orbit_peaks",
    "orbit_table",
    "orbit_summary",
    "orbit_settings",
    "orbit_case",
    "match_multipliers",
]

_LOG = logging.getLogger("flexstudy.response.orbits")

#: Tolerances and limits of :func:`periodic_orbit` (an absent key means these).
ORBIT_DEFAULTS = {"x0_tol": 1e-9, "multiplier_tol": 1e-8, "max_newton": 12, "min_steps": 64,
                  "max_steps": 16384, "segments": 16}

# the 12 stages of the order-8 Dormand-Prince tableau, used as a fixed-step method
_S = _dop.N_STAGES
_A = np.asarray(_dop.A[:_S, :_S], dtype=float)
_B = np.asarray(_dop.B, dtype=float)
_C = np.asarray(_dop.C[:_S], dtype=float)
_ORDER = 8
_FD_REL = 1e-4


def _scaled_arm(arm, amplitude: float):
    if amplitude == 1.0:
        return arm
    laws = [dataclasses.replace(law, amplitude=law.amplitude * amplitude) for law in arm.laws]
    return dataclasses.replace(arm, laws=laws)


#: mass matrices up to this size are solved by :func:`solve_mass`'s own elimination, larger ones by LAPACK
_SMALL_MASS = 6


def solve_mass(M, r):
    """:math:`M^{-1} r` for a batch of symmetric positive definite mass matrices M (k, n, n), r (k, n).

    For n <= 6 Gaussian elimination without pivoting (stable for symmetric positive definite
    matrices, like Cholesky) vectorized over the batch: a few array operations instead of one LAPACK
    call per matrix, which is what the vector field of a small arm spends most of its time on.  Larger
    n: :func:`numpy.linalg.solve`.  A singular or indefinite M gives non-finite entries, which the
    integrators report."""
    n = M.shape[-1]
    if n > _SMALL_MASS:
        return np.linalg.solve(M, r[..., None])[..., 0]
    A = np.ascontiguousarray(np.moveaxis(np.asarray(M, dtype=float), 0, -1))  # (n, n, k): rows contiguous
    b = np.ascontiguousarray(np.asarray(r, dtype=float).T)  # (n, k)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(n - 1):
            inv = 1.0 / A[k, k]
            for i in range(k + 1, n):
                f = A[i, k] * inv
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
                b[i] -= f * b[k]
        x = np.empty_like(b)
        for i in range(n - 1, -1, -1):
            acc = b[i].copy()
            for j in range(i + 1, n):
                acc -= A[i, j] * x[j]
            x[i] = acc / A[i, i]
    return x.T


class OrbitField:
    """The nonlinear closed loop in normalized time :math:`\\tau = t/T \\in [0, 1]`:
    :math:`dx/d\\tau = T f(\\tau T, x)`.

    The reference quantities (:math:`q^R, \\dot q^R, \\ddot q^R` and the rigid-motion
    forces :math:`M(q^R)\\ddot q^R + b(q^R, \\dot q^R)`) are evaluated once, vectorized,
    at every stage time of a step count and cached, so that a stage costs one call
    of ``arm.mass`` and ``arm.bias`` on a batch of states.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s.
    gains : dict
        One gain set ``{"kp1": float, ...}``.
    """

    def __init__(self, arm, omega: float, gains: dict):
        self.arm, self.omega = arm, float(omega)
        self.period = 2.0 * np.pi / self.omega
        self.gains = dict(gains)
        kp, kd = arm.gain_matrices({k: np.array([v]) for k, v in self.gains.items()})
        a = arm.n_actuated
        self.kpa, self.kda = kp[0, :a, :a].copy(), kd[0, :a, :a].copy()
        self.n, self.a, self.m = arm.n, a, 2 * arm.n
        self._cache = {}

    def nodes(self, tau0: float, tau1: float, steps: int):
        """Reference quantities at the stage times of ``steps`` steps over [tau0, tau1] (cached)."""
        key = (float(tau0), float(tau1), int(steps))
        got = self._cache.get(key)
        if got is None:
            h = (tau1 - tau0) / steps
            tau = tau0 + h * (np.arange(steps)[:, None] + _C[None, :])  # (steps, S)
            t = tau.ravel() * self.period
            qR, qdR, qddR = self.arm.fundamental(t, self.omega)
            rigid = np.einsum("tij,tj->ti", self.arm.mass(qR), qddR) + self.arm.bias(qR, qdR)
            shape = (steps, _S, self.n)
            got = tuple(v.reshape(shape) for v in (qR, qdR, qddR, rigid))
            if len(self._cache) > 8:
                self._cache.clear()
            self._cache[key] = got
        return got

    def __call__(self, ref, X):
        """:math:`T f` at one stage time for a batch of states.

        Parameters
        ----------
        ref : tuple of ndarray (n,)
            qR, qdR, qddR, rigid at that time (from :meth:`nodes`).
        X : ndarray (m, k)

        Returns
        -------
        ndarray (m, k)
        """
        qR, qdR, qddR, rigid = ref
        n, a = self.n, self.a
        q = qR + X[:n].T
        qd = qdR + X[n:].T
        M = self.arm.mass(q)
        b = self.arm.bias(q, qd)
        Q = np.zeros_like(b)
        Q[:, :a] = rigid[..., :a] - X[:a].T @ self.kpa.T - X[n:n + a].T @ self.kda.T
        qdd = solve_mass(M, Q - b)
        out = np.empty_like(X)
        out[:n] = X[n:]
        out[n:] = (qdd - qddR).T
        return self.period * out

    def applied(self, t, y, dy):
        """Actuator forces :math:`\\tau^R(t) - K_P y_{act} - K_D\\dot y_{act}`, shape (nt, A)."""
        tau_r = self.arm.rigid_actuator_forces(t, self.omega)
        return tau_r - np.asarray(y)[:, :self.a] @ self.kpa.T - np.asarray(dy)[:, :self.a] @ self.kda.T


def orbit_problem(arm, omega: float, gains: dict | None, amplitude: float = 1.0) -> OrbitField:
    """The vector field of the closed loop for Omega, one gain set and a scale of the reference motion.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega` > 0, rad/s.
    gains : dict or None
        One gain set; ``None``: uncontrolled (all gains 0).
    amplitude : float
        Factor on the amplitude of every motion law (1: the arm's motion).

    Returns
    -------
    OrbitField

    Raises
    ------
    ConfigError
        On a non-positive Omega or amplitude, or a bad gain set.
    """
    if not (np.isfinite(omega) and omega > 0):
        raise ConfigError(f"`omega` must be a finite number > 0 rad/s; got {omega!r}")
    if not (np.isfinite(amplitude) and amplitude > 0):
        raise ConfigError(f"`amplitude` must be a finite number > 0; got {amplitude!r}")
    g1 = single_gain_set(gains or {}, "periodic orbit")
    g1 = {k: float(np.atleast_1d(v)[0]) for k, v in g1.items()} or {k: 0.0 for k in arm.gain_names}
    return OrbitField(_scaled_arm(arm, float(amplitude)), omega, g1)


@np.errstate(all="ignore")  # a step count outside the stability region: checked by the callers
def flow(field: OrbitField, x0, steps: int, segments: int = 1, *, variational: bool = True):
    """Integrate the orbit with its variational equations over the K segments of one period, as one batch.

    Segment k covers :math:`\\tau \\in [k/K, (k+1)/K]` with ``steps`` fixed steps of the
    order-8 Runge-Kutta method and starts from ``x0[k]``; all segments advance
    together, so every stage is one vectorized call of the vector field on
    K (1 + 2m) states.  K = 1 is single shooting.

    Parameters
    ----------
    field : OrbitField
    x0 : ndarray (K, m) or (m,)
    steps : int
        Steps per segment (the period has ``steps * segments``).
    segments : int
        K.
    variational : bool
        False: the orbit alone (``phi``, ``logdet`` and ``trace`` are None), about a tenth
        of the cost for a few hundred segments; for the chord iterations of a corrector.

    Returns
    -------
    dict
        ``x`` (K, m) segment ends, ``phi`` (K, m, m) segment variational matrices,
        ``logdet`` (K,) :math:`\\sum \\ln|\\det|` of the step matrices, ``trace`` (K,)
        :math:`\\int \\operatorname{tr}J\\,d\\tau`, ``states``
        (K, steps + 1, m) the states at the step ends.
    """
    m, K = field.m, int(segments)
    x = np.array(x0, dtype=float).reshape(K, m)
    h = 1.0 / (steps * K)
    ref = [v.reshape(K, steps, _S, -1) for v in field.nodes(0.0, 1.0, steps * K)]
    phi = np.broadcast_to(np.eye(m), (K, m, m)).copy()
    logdet = np.zeros(K)
    trace = np.zeros(K)
    states = np.empty((K, steps + 1, m))
    states[:, 0] = x
    kx = np.empty((_S, K, m))
    kp = np.empty((_S, K, m, m))
    kt = np.empty((_S, K))
    eye = np.eye(m)
    cols = 1 + 4 * m if variational else 1
    # the reference quantities of every stage, each segment's repeated for its `cols` states: one repeat per
    # run, arranged (steps, S, K cols, .) so that a stage reads a contiguous block
    rep = [np.ascontiguousarray(np.repeat(v, cols, axis=0).transpose(1, 2, 0, 3)) for v in ref]
    kx2, kp2 = kx.reshape(_S, K * m), kp.reshape(_S, K * m * m)
    for i in range(steps):
        for s in range(_S):
            xs = x + h * (_A[s, :s] @ kx2[:s]).reshape(K, m) if s else x
            r = tuple(v[i, s] for v in rep)
            if not variational:
                kx[s] = field(r, xs.T).T
                continue
            eps = _FD_REL * np.maximum(1.0, np.abs(xs))  # (K, m)
            X = np.empty((m, K, cols))
            X[:, :, 0] = xs.T
            for c, sgn in enumerate((1.0, -1.0, 2.0, -2.0)):
                X[:, :, 1 + c * m:1 + (c + 1) * m] = (xs[:, :, None] + sgn * eye[None] * eps[:, None, :]).transpose(1, 0, 2)
            F = field(r, X.reshape(m, K * cols)).reshape(m, K, cols)
            kx[s] = F[:, :, 0].T
            Fp, Fm = F[:, :, 1:m + 1], F[:, :, m + 1:2 * m + 1]
            F2p, F2m = F[:, :, 2 * m + 1:3 * m + 1], F[:, :, 3 * m + 1:]
            J = ((8.0 * (Fp - Fm) - (F2p - F2m)) / (12.0 * eps[None, :, :])).transpose(1, 0, 2)  # (K, m, m)
            ps = eye + h * (_A[s, :s] @ kp2[:s]).reshape(K, m, m) if s else np.broadcast_to(eye, (K, m, m))
            kp[s] = J @ ps
            kt[s] = np.trace(J, axis1=1, axis2=2)
        x = x + h * (_B @ kx2).reshape(K, m)
        states[:, i + 1] = x
        if not np.all(np.isfinite(x)):
            states[:, i + 1:] = np.nan
            break
        if not variational:
            continue
        step_phi = eye + h * (_B @ kp2).reshape(K, m, m)
        phi = step_phi @ phi
        logdet += np.linalg.slogdet(step_phi)[1]
        trace += h * (_B @ kt)
    if not variational:
        return {"x": x, "phi": None, "logdet": None, "trace": None, "states": states}
    return {"x": x, "phi": phi, "logdet": logdet, "trace": trace, "states": states}


def monodromy(phi):
    """:math:`\\Phi = \\Phi_{K-1}\\cdots\\Phi_0` of the segment matrices (K, m, m)."""
    out = phi[0]
    for k in range(1, phi.shape[0]):
        out = phi[k] @ out
    return out


def match_multipliers(a, b) -> float:
    """Largest distance from a multiplier of ``a`` to the nearest one of ``b`` and vice versa."""
    a, b = np.asarray(a), np.asarray(b)
    d = np.abs(a[:, None] - b[None, :])
    return float(max(d.min(axis=1).max(), d.min(axis=0).max()))


def _sorted(mult):
    return mult[np.lexsort((-mult.imag, -np.abs(mult)))]


@dataclass
class PeriodicOrbit:
    """A T-periodic orbit of the nonlinear closed loop with its Floquet multipliers.

    Attributes
    ----------
    omega, period : float
        rad/s, s.
    x0 : ndarray (m,)
        Orbit state :math:`[y; \\dot y]` at t = 0.
    residual : float
        Scaled periodicity residual :math:`\\max_i |x_i(T) - x_{0,i}|/s_i` (module docstring).
    converged : bool
        Residual and last Newton step below ``x0_tol`` and the error estimates below their tolerances.
    reason : str
        ``""`` when converged, else why not.
    method : str
        ``"newton"``, ``"damped_newton"`` or ``"multiple_shooting"``.
    iterations : int
        Newton iterations (all step counts).
    steps : int
        Runge-Kutta steps per period of the result.
    monodromy : ndarray (m, m)
    multipliers : ndarray (m,) complex
        Eigenvalues of the monodromy, by decreasing modulus.
    mu_max, sigma : float
        :math:`|\\mu|_{\\max}` and :math:`\\sigma = \\ln|\\mu|_{\\max}/T` (1/s).
    multiplier_error, x0_error : float
        Step-halving estimates of the absolute error of the multipliers and the
        scaled error of x(T) (module docstring).
    liouville_residual : float
        :math:`|\\exp(\\ln|\\det\\Phi| - \\int_0^T\\operatorname{tr}J\\,dt) - 1|`.
    t : ndarray (N + 1,)
        s, the step ends over [0, T].
    states : ndarray (N + 1, m)
        The orbit at ``t``.
    starts : ndarray (K, m)
        The segment start states (the continuation's unknowns).
    rho_max_linear : float
        :math:`|\\rho|_{\\max}` of the linearization about the rigid motion (Floquet engine).
    x0_tol, multiplier_tol : float
        The tolerances requested.
    """

    omega: float
    period: float
    x0: np.ndarray
    residual: float
    converged: bool
    reason: str
    method: str
    iterations: int
    steps: int
    monodromy: np.ndarray
    multipliers: np.ndarray
    mu_max: float
    sigma: float
    multiplier_error: float
    x0_error: float
    liouville_residual: float
    t: np.ndarray
    states: np.ndarray
    starts: np.ndarray
    rho_max_linear: float
    x0_tol: float
    multiplier_tol: float


def _scale(states):
    amp = np.nanmax(np.abs(states.reshape(-1, states.shape[-1])), axis=0)
    return np.maximum(amp, 1e-12)


def _evaluate(field, S, steps):
    """Segment integration, the join defects R_k = x_k(end) - S_{k+1} and their scaled maximum."""
    K = S.shape[0]
    run = flow(field, S, steps, K)
    if not np.all(np.isfinite(run["x"])) or not np.all(np.isfinite(run["phi"])):
        return run, None, np.inf
    R = run["x"] - np.roll(S, -1, axis=0)
    return run, R, float(np.max(np.abs(R) / _scale(run["states"])))


def newton_step(phi, R):
    """Newton step of the K-segment shooting system, condensed onto the start state.

    The linearized joins :math:`\\Delta_{k+1} = \\Phi_k\\Delta_k + R_k` (k mod K) give
    :math:`(I - \\Phi)\\Delta_0 = r` with :math:`\\Phi = \\Phi_{K-1}\\cdots\\Phi_0` and r the
    defects carried to the end; then the other :math:`\\Delta_k` follow.  K = 1 is the
    single-shooting step :math:`(I - \\Phi)\\Delta_0 = x(T) - x_0`.

    Returns
    -------
    ndarray (K, m)

    Raises
    ------
    numpy.linalg.LinAlgError
        If :math:`I - \\Phi` is singular.
    """
    K, m = R.shape
    r = np.zeros(m)
    for k in range(K):
        r = phi[k] @ r + R[k]
    d = np.empty((K, m))
    d[0] = np.linalg.solve(np.eye(m) - monodromy(phi), r)
    for k in range(K - 1):
        d[k + 1] = phi[k] @ d[k] + R[k]
    return d


def _solve(field, S, steps, tol, max_newton, log):
    """Damped Newton on the segment joins at a fixed step count.

    Returns (S, run, resid, iterations, damped, reason)."""
    run, R, resid = _evaluate(field, S, steps)
    if R is None:
        return S, run, np.inf, 1, False, f"the integration with {steps * S.shape[0]} steps per period is not finite"
    damped, it = False, 1
    while True:
        try:
            d = newton_step(run["phi"], R)
        except np.linalg.LinAlgError:
            return S, run, resid, it, damped, "I - monodromy is singular (a multiplier at 1)"
        # converged: the defect and the Newton correction it implies (no further integration) below tol
        if resid < tol and float(np.max(np.abs(d) / _scale(run["states"]))) < tol:
            return S, run, resid, it, damped, ""
        if it >= max_newton:
            return S, run, resid, it, damped, f"no convergence in {max_newton} Newton iterations (residual {resid:.3e})"
        lam, accepted = 1.0, False
        for _ in range(11):
            Sn = S + lam * d
            rn, Rn, resn = _evaluate(field, Sn, steps)
            it += 1
            if Rn is not None and (resn < resid or resn < tol):
                accepted = True
                break
            lam *= 0.5
            damped = True
        if not accepted:
            return S, run, resid, it, damped, f"damped Newton stalled at residual {resid:.3e} (10 halvings)"
        S, run, R, resid = Sn, rn, Rn, resn
        log.debug("newton: residual %.3e (lambda %.3g)", resid, lam)


def _linear_starts(arm, omega, gains, amplitude, K):
    scaled = _scaled_arm(arm, amplitude)
    r = periodic_response(scaled, omega, gains)
    x = np.concatenate([r.y, r.dy], axis=1)
    tk = np.arange(K) * (r.t[-1] / K)
    return np.stack([np.interp(tk, r.t, x[:, j]) for j in range(x.shape[1])], axis=1)


def _stable_steps(field, S, min_steps, K):
    """Steps per segment: a power of two with h rho(J) <= 3 at the start states (the order-8
    method's real stability interval is about [-6, 0]) and at least ``min_steps`` per period."""
    m = field.m
    ref = field.nodes(0.0, 1.0, K)  # (K, S, .): stage 0 of step k is the start of segment k
    eps = _FD_REL * np.maximum(1.0, np.abs(S))  # (K, m)
    plus = S[:, :, None] + np.eye(m)[None] * eps[:, None, :]  # (K, m, m): column j perturbed
    minus = S[:, :, None] - np.eye(m)[None] * eps[:, None, :]
    X = np.concatenate([plus, minus], axis=2).transpose(1, 0, 2).reshape(m, -1)
    F = field(tuple(np.repeat(v[:, 0], 2 * m, axis=0) for v in ref), X).reshape(m, K, 2 * m)
    J = ((F[:, :, :m] - F[:, :, m:]) / (2.0 * eps[None])).transpose(1, 0, 2)
    rho = float(np.max(np.abs(np.linalg.eigvals(J))))
    need = max(min_steps / K, rho / 3.0 / K, 2.0)
    return int(2 ** np.ceil(np.log2(need)))


#: steps per segment aimed at, and the most segments: a stage is one call of the vector field on
#: K (1 + 4m) states, whose cost is mostly overhead, so more segments make a period cheaper
_PER_SEGMENT = 8
_MAX_SEGMENTS = 256


def _split(total: int, least: int):
    """(K, steps per segment) for ``total`` steps per period: K = total / 8 within [least, 256]."""
    K = int(np.clip(total // _PER_SEGMENT, least, _MAX_SEGMENTS))
    K = max(K, 1)
    while total % K:
        K -= 1
    return K, total // K


def _refine(field, S, K, per, run):
    """Twice the steps per period: twice the segments (starts from the current orbit's states at
    the new boundaries) while K < 256, else twice the steps per segment."""
    if K * 2 > _MAX_SEGMENTS or run is None or not np.all(np.isfinite(run["states"])):
        return S, K, per * 2
    traj = np.vstack([run["states"][:, :-1].reshape(-1, S.shape[1])])  # (K per, m), t = j T / (K per)
    K2 = 2 * K
    step = (K * per) // K2
    if step < 1 or (K * per) % K2:
        return S, K, per * 2
    return traj[::step][:K2].copy(), K2, per


def periodic_orbit(arm, omega: float, gains: dict | None, x0=None, *, amplitude: float = 1.0,
                   x0_tol: float = ORBIT_DEFAULTS["x0_tol"], multiplier_tol: float = ORBIT_DEFAULTS["multiplier_tol"],
                   max_newton: int = ORBIT_DEFAULTS["max_newton"], min_steps: int = ORBIT_DEFAULTS["min_steps"],
                   max_steps: int = ORBIT_DEFAULTS["max_steps"], segments: int = ORBIT_DEFAULTS["segments"],
                   field: OrbitField | None = None, starts=None, steps: int | None = None,
                   rho_linear: float | None = None, logger: logging.Logger | None = None) -> PeriodicOrbit:
    """The T-periodic orbit of the nonlinear closed loop by Newton shooting, with its multipliers.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega`, rad/s (T = 2 pi / Omega).
    gains : dict or None
        One gain set.
    x0 : array_like (m,), optional
        Start of Newton; default the rigid motion (y = 0, module docstring).
    amplitude : float
        Scale of the reference motion (:func:`orbit_problem`).
    x0_tol, multiplier_tol : float
        Tolerances on the periodicity (scaled) and on the multipliers (absolute).
    max_newton : int
        Newton iterations per step count.
    min_steps, max_steps : int
        Least and largest Runge-Kutta step count per period.
    segments : int
        Shooting segments K integrated as one batch (module docstring); the fallback uses 4K.
    field : OrbitField, optional
        A prepared field (continuation); else built by :func:`orbit_problem`.
    starts : array_like (K, m), optional
        Segment start states (continuation); overrides ``x0``.
    steps : int, optional
        Steps per segment to start from (continuation); default from the stiffness at the start.
    rho_linear : float, optional
        The linearized |rho|max if known; else computed by the Floquet engine.

    Returns
    -------
    PeriodicOrbit

    Raises
    ------
    ConfigError
        On a bad argument.
    """
    log = logger or _LOG
    for name, v in (("x0_tol", x0_tol), ("multiplier_tol", multiplier_tol)):
        if not (np.isfinite(v) and v > 0):
            raise ConfigError(f"`{name}` must be a finite number > 0; got {v!r}")
    if int(min_steps) < 2 or int(max_steps) < int(min_steps) or int(max_newton) < 1 or int(segments) < 1:
        raise ConfigError(f"orbit limits: need 2 <= min_steps <= max_steps, max_newton >= 1, segments >= 1; got "
                          f"min_steps={min_steps}, max_steps={max_steps}, max_newton={max_newton}, segments={segments}")
    f = field if field is not None else orbit_problem(arm, omega, gains, amplitude)
    m, K = f.m, int(segments)
    if starts is not None:
        S = np.asarray(starts, dtype=float).copy()
        K = S.shape[0]
    elif x0 is None:  # the rigid motion, y = 0: the first Newton step is the linear periodic response
        S = np.zeros((K, m))
    else:
        x = np.asarray(x0, dtype=float).copy()
        if x.shape != (m,) or not np.all(np.isfinite(x)):
            raise ConfigError(f"`x0` must hold {m} finite entries [y; dy] for arm '{arm.name}'; got {x0!r}")
        n1 = _stable_steps(f, x[None], min_steps, 1)
        S = flow(f, x, n1)["states"][0][:: max(n1 // K, 1)][:K] if n1 >= K else np.repeat(x[None], K, axis=0)
    if rho_linear is None:
        rho_linear = float(floquet(f.arm, f.omega, {k: np.array([v]) for k, v in f.gains.items()}).rho_max[0])
    per = int(steps) if steps else _stable_steps(f, S, min_steps, K)
    if starts is None and x0 is None:  # more segments rather than longer ones (S = 0 fits any K)
        K, per = _split(per * K, K)
        S = np.zeros((K, m))
    total, method, reason, converged = 0, "newton", "", False
    mu_err = x_err = np.inf
    fell_back = False
    while True:
        S, run, resid, it, damped, reason = _solve(f, S, per, x0_tol, int(max_newton), log)
        total += it
        if damped and method == "newton":
            method = "damped_newton"
        if not np.isfinite(resid) and per * K * 2 <= max_steps:
            S, K, per = _refine(f, S, K, per, None)
            continue
        if reason and not fell_back:
            fell_back = True  # more segments: less nonlinearity per segment
            states = run["states"]
            if np.all(np.isfinite(states)):
                sub = max(per // 4, 1)
                S4 = states[:, :-1][:, ::sub][:, :4].reshape(-1, m) if per >= 4 else S
                S2, run2, resid2, it2, _, reason2 = _solve(f, S4, max(per // 4, 1), x0_tol, int(max_newton), log)
                total += it2
                if not reason2:
                    S, run, resid, reason, K, per, method = S2, run2, resid2, "", S2.shape[0], max(per // 4, 1), \
                        "multiple_shooting"
                else:
                    reason = f"{reason}; with {S4.shape[0]} segments: {reason2}"
        if reason:
            break
        if per < 2:
            S, K, per = _refine(f, S, K, per, run)
            continue
        coarse = flow(f, S, per // 2, K)
        mult = _sorted(np.linalg.eigvals(monodromy(run["phi"])))
        factor = 2.0 ** _ORDER - 1.0
        if np.all(np.isfinite(coarse["phi"])) and np.all(np.isfinite(coarse["x"])):
            mu_err = match_multipliers(mult, np.linalg.eigvals(monodromy(coarse["phi"]))) / factor
            x_err = float(np.max(np.abs(run["x"] - coarse["x"]) / _scale(run["states"]))) / factor
        else:  # the half step count is outside the stability region
            mu_err = x_err = np.inf
        if mu_err <= multiplier_tol and x_err <= x0_tol:
            converged = True
            break
        if 2 * per * K > max_steps:
            reason = (f"error estimates (multipliers {mu_err:.2e}, x(T) {x_err:.2e}) above tolerance at "
                      f"max_steps = {max_steps}")
            break
        # the error falls as N^-8: the doublings that bring both estimates below their tolerances
        worst = max(mu_err / multiplier_tol, x_err / x0_tol)
        doublings = int(np.clip(np.ceil(np.log2(worst) / _ORDER + 1e-9), 1, 4)) if np.isfinite(worst) else 1
        while doublings and 2 * per * K <= max_steps:
            S, K, per = _refine(f, S, K, per, run)
            run = None
            doublings -= 1
    phi = monodromy(run["phi"])
    mult = _sorted(np.linalg.eigvals(phi)) if np.all(np.isfinite(phi)) else np.full(m, np.nan + 0j)
    mu_max = float(np.abs(mult[0]))
    with np.errstate(over="ignore", invalid="ignore"):
        liou = float(abs(np.expm1(np.sum(run["logdet"]) - np.sum(run["trace"]))))
    states = run["states"][:, :-1].reshape(-1, m)
    states = np.vstack([states, run["x"][-1:]])
    log.info("orbit at Omega = %.6g rad/s: %s, |mu|max %.10f (linear %.10f), residual %.2e, %d x %d steps, "
             "%d iterations, multiplier error %.1e, Liouville %.1e%s", f.omega, method, mu_max, rho_linear, resid,
             K, per, total, mu_err, liou, "" if converged else f" NOT CONVERGED: {reason}")
    return PeriodicOrbit(omega=f.omega, period=f.period, x0=S[0].copy(), residual=float(resid),
                         converged=bool(converged), reason=reason, method=method, iterations=int(total),
                         steps=int(per * K), monodromy=phi, multipliers=mult, mu_max=mu_max,
                         sigma=float(np.log(mu_max) / f.period), multiplier_error=float(mu_err),
                         x0_error=float(x_err), liouville_residual=liou,
                         t=np.linspace(0.0, f.period, per * K + 1), states=states, starts=S.copy(),
                         rho_max_linear=float(rho_linear), x0_tol=float(x0_tol),
                         multiplier_tol=float(multiplier_tol))


def orbit_peaks(arm, field: OrbitField, orbit: PeriodicOrbit) -> dict:
    """Peak tip deflection (m) and peak actuator forces of an orbit."""
    n = arm.n
    y, dy = orbit.states[:, :n], orbit.states[:, n:]
    qR = field.arm.fundamental(orbit.t, field.omega)[0]
    w = arm.mode_tip_deflection(qR + y)
    tau = field.applied(orbit.t, y, dy)
    out = {"peak_deflection_m": float(np.max(np.abs(w)))}
    for j in range(arm.n_actuated):
        out[f"peak_tau{j + 1}"] = float(np.max(np.abs(tau[:, j])))
    return out, w, tau


def orbit_table(arm, omega: float, gains: dict | None, study: str = "", case: str = "", validity: dict | None = None,
                **kw):
    """One case's orbit as tidy tables.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s.
    gains : dict
        One gain set.
    study, case : str
        Identifiers written into the rows.
    validity : dict, optional
        Thresholds of the model's validity (:func:`flexstudy.validity.resolve_thresholds`; default
        its defaults): the orbit's own elastic coordinates are judged (a converged orbit), else
        :math:`K_{ee}(t)` alone.
    **kw
        Passed on to :func:`periodic_orbit`.

    Returns
    -------
    summary : DataFrame
        One row per multiplier (``index``, ``mu_re``, ``mu_im``, ``mu_abs``) with the case columns
        ``study``, ``case``, ``omega`` (rad/s), ``omega_over_pi``, ``mu_max``, ``sigma`` (1/s),
        ``rho_max_linear``, ``rho_diff`` (mu_max - rho_max_linear), ``residual``,
        ``converged``, ``reason``, ``method``, ``iterations``, ``steps``, ``multiplier_error``,
        ``x0_error``, ``liouville_residual``, ``peak_deflection_m``, ``peak_tau<j>``, the validity
        columns of :data:`flexstudy.validity.COLUMNS` of the orbit and its initial state ``x0_<i>``
        (i = 1..2n, [y; dy]).
    trajectory : DataFrame
        ``t`` (s), ``y1..yn``, ``dy1..dyn``, ``w_E`` (tip deflection, m), ``tau1..tauA``.
    orbit : PeriodicOrbit
    """
    field = orbit_problem(arm, omega, gains, kw.pop("amplitude", 1.0))
    orbit = periodic_orbit(arm, omega, gains, field=field, **kw)
    peaks, w, tau = orbit_peaks(arm, field, orbit)
    n, m = arm.n, 2 * arm.n
    mult = orbit.multipliers
    df = pd.DataFrame({"index": np.arange(1, m + 1), "mu_re": mult.real, "mu_im": mult.imag,
                       "mu_abs": np.abs(mult)})
    const = {"study": study, "case": case, "omega": orbit.omega, "omega_over_pi": orbit.omega / np.pi,
             "mu_max": orbit.mu_max, "sigma": orbit.sigma, "rho_max_linear": orbit.rho_max_linear,
             "rho_diff": orbit.mu_max - orbit.rho_max_linear, "residual": orbit.residual,
             "converged": orbit.converged, "reason": orbit.reason, "method": orbit.method,
             "iterations": orbit.iterations, "steps": orbit.steps,
             # null (not inf) where no estimate exists: the orbit did not converge (`reason` says why)
             "multiplier_error": orbit.multiplier_error if np.isfinite(orbit.multiplier_error) else np.nan,
             "x0_error": orbit.x0_error if np.isfinite(orbit.x0_error) else np.nan, "liouville_residual": orbit.liouville_residual, **peaks}
    from ..validity import COLUMNS as VALIDITY_COLUMNS, resolve_thresholds, validity_measures

    elastic = orbit.states[:, arm.n_actuated:n] if orbit.converged and np.all(np.isfinite(orbit.states)) else None
    v = validity_measures(arm, orbit.omega, elastic, resolve_thresholds(validity))
    const.update({k: (np.nan if v[k] is None else v[k]) for k in VALIDITY_COLUMNS})
    for i in range(m):
        const[f"x0_{i + 1}"] = float(orbit.x0[i])
    for k, v in const.items():
        df[k] = v
    df = df[list(const)[:4] + ["index", "mu_re", "mu_im", "mu_abs"] + list(const)[4:]]
    traj = {"t": orbit.t}
    for i in range(n):
        traj[f"y{i + 1}"] = orbit.states[:, i]
    for i in range(n):
        traj[f"dy{i + 1}"] = orbit.states[:, n + i]
    traj["w_E"] = w
    for j in range(arm.n_actuated):
        traj[f"tau{j + 1}"] = tau[:, j]
    return df, pd.DataFrame(traj), orbit


def orbit_summary(tables) -> pd.DataFrame:
    """The table "linearized vs orbit": one row per case from :func:`orbit_table` summaries.

    Returns
    -------
    DataFrame
        ``study``, ``case``, ``omega_over_pi``, ``rho_max_linear``, ``mu_max``, ``rho_diff``,
        ``rel_diff`` (rho_diff / rho_max_linear), ``sigma``, ``peak_deflection_m``, ``residual``,
        ``multiplier_error``, ``liouville_residual``, ``converged``, ``method``, ``start`` (Newton's start,
        :func:`orbit_case`), and of the orbit's
        validity ``peak_deflection_ratio``, ``k_ee_min``, ``valid``, ``invalid_reason``.
    """
    rows = []
    for df in tables:
        r = df.iloc[0]
        rows.append({"study": r["study"], "case": r["case"], "omega_over_pi": float(r["omega_over_pi"]),
                     "rho_max_linear": float(r["rho_max_linear"]), "mu_max": float(r["mu_max"]),
                     "rho_diff": float(r["rho_diff"]), "rel_diff": float(r["rho_diff"] / r["rho_max_linear"]),
                     "sigma": float(r["sigma"]), "peak_deflection_m": float(r["peak_deflection_m"]),
                     "residual": float(r["residual"]), "multiplier_error": float(r["multiplier_error"]),
                     "liouville_residual": float(r["liouville_residual"]), "converged": bool(r["converged"]),
                     "method": str(r["method"]), "start": str(r.get("start", "rigid motion")),
                     "peak_deflection_ratio": float(r["peak_deflection_ratio"]),
                     "k_ee_min": float(r["k_ee_min"]), "valid": bool(r["valid"]),
                     "invalid_reason": str(r["invalid_reason"])})
    return pd.DataFrame(rows)


def orbit_settings(study: dict) -> dict:
    """The ``orbits`` settings of a study with :data:`ORBIT_DEFAULTS` filled in (``enabled`` default True)."""
    given = dict(study.get("orbits") or {})
    out = {"enabled": bool(given.pop("enabled", True))}
    for key in ("x0_tol", "multiplier_tol", "segments"):
        out[key] = given.get(key, ORBIT_DEFAULTS[key])
    return out


def orbit_case(arm, omega: float, gains: dict, periodic: pd.DataFrame, study: str, case: str,
               settings: dict | None = None, logger: logging.Logger | None = None, validity: dict | None = None):
    """The orbit of one design case, with its deflection beside the linear periodic response's.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s.
    gains : dict
        The case's designed gains.
    periodic : DataFrame
        The linear periodic table (``t``, ``y1..yn``, ``rho_max``) of the case.
    study, case : str
    settings : dict, optional
        :func:`orbit_settings` of the study.
    validity : dict, optional
        The validity thresholds (:func:`orbit_table`).

    Returns
    -------
    summary : DataFrame
        :func:`orbit_table`'s multiplier rows, with ``start``: Newton's start, ``"rigid motion"`` (y = 0), or,
        where no orbit converged from there, ``"linear periodic response at t = 0"``; and ``first_reason``:
        why the rigid motion's attempt failed where the second start was taken (else empty).
    paths : DataFrame
        Tidy: ``response`` ("orbit" or "linear"), ``t`` (s), ``w_E`` (tip deflection, m), ``y1..yn``,
        with the case columns ``study``, ``case``, ``omega_over_pi``.
    """
    s = {k: v for k, v in (settings or orbit_settings({})).items() if k != "enabled"}
    rho = float(periodic["rho_max"].iloc[0]) if "rho_max" in periodic else None
    n = arm.n
    ycols = [f"y{i + 1}" for i in range(n)]
    dycols = [f"dy{i + 1}" for i in range(n)]
    missing = [c for c in ["t"] + ycols + dycols if c not in periodic.columns]
    if missing:
        raise ConfigError(f"{study}/{case}: periodic table: missing columns {missing}")
    summary, traj, orbit = orbit_table(arm, omega, gains, study=study, case=case, rho_linear=rho, logger=logger,
                                       validity=validity, **s)
    start, first_reason = "rigid motion", ""
    if not orbit.converged and float(periodic["t"].iloc[0]) == 0.0:
        # Newton again from the linear periodic response at t = 0, where a stable orbit of small deflection lies
        # close (the nonlinear check starts there too)
        x_lin = periodic[ycols + dycols].iloc[0].to_numpy(dtype=float)
        (logger or _LOG).info("%s/%s: no orbit from the rigid motion (%s): Newton from the linear periodic response "
                              "at t = 0", study, case, orbit.reason)
        s2, t2, o2 = orbit_table(arm, omega, gains, study=study, case=case, rho_linear=rho, logger=logger,
                                 validity=validity, x0=x_lin, **s)
        if o2.converged:
            summary, traj = s2, t2
            start, first_reason = "linear periodic response at t = 0", orbit.reason
        else:
            summary["reason"] = f"{orbit.reason}; from the linear periodic response at t = 0: {o2.reason}"
    summary["start"], summary["first_reason"] = start, first_reason
    lin = periodic[["t"] + ycols].copy()
    lin["w_E"] = arm.mode_tip_deflection(lin[ycols].to_numpy(float))
    lin.insert(0, "response", "linear")
    orb = traj[["t"] + ycols + ["w_E"]].copy()
    orb.insert(0, "response", "orbit")
    paths = pd.concat([orb, lin[orb.columns]], ignore_index=True)
    paths["study"], paths["case"], paths["omega_over_pi"] = study, case, omega / np.pi
    paths["valid"], paths["invalid_reason"] = bool(summary["valid"].iloc[0]), str(summary["invalid_reason"].iloc[0])
    return summary, paths
