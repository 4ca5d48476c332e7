"""Monodromy matrices and Floquet multipliers of periodic linear systems.

One engine serves every arm: it integrates :math:`\\dot\\Phi = P(t)\\Phi`,
:math:`\\Phi(0) = I`, over one period for a whole batch of systems at once,
with a commutator-free-of-drift Magnus exponential integrator:

* ``magnus4``: two Gauss-Legendre nodes per step,
  :math:`\\Omega = \\tfrac h2(A_1 + A_2) + \\tfrac{\\sqrt3 h^2}{12}[A_2, A_1]` (order 4);
* ``magnus6``: three Gauss nodes, the sixth-order scheme of Blanes, Casas & Ros (2000).

Each step propagator is :math:`e^{\\Omega_k}`, exact for a system frozen over
the step.  That makes ``magnus4`` robust on stiff closed loops, but not
unconditionally: the commutator terms grow with :math:`\\|hP\\|^2` (``magnus4``) and
:math:`\\|hP\\|^3` (``magnus6``), and with coarse fixed steps on the stiffest T-R
trials ``magnus6`` returns spurious multipliers of 1e68.  The default therefore
gives every gain set enough steps that :math:`h\\max_t\\rho(P(t)) \\le \\theta`
(:func:`required_steps`), and the pipeline reports a step-halving error estimate.
All step exponentials are independent of the solution, so they are computed
in one vectorized pass (:func:`flexstudy.expm.expm_stack`) and multiplied in a
balanced binary tree.

Diagnostics returned with every result: the Liouville residual
:math:`|\\prod_k \\det e^{\\Omega_k} / \\exp(\\int_0^T \\mathrm{tr} P\\,dt) - 1|`
(the determinant of each step propagator is taken by LU, the trace integral by
adaptive quadrature; :math:`\\det\\Phi(T)` itself is the product of the step
determinants, because for the stiff closed loops it underflows, e.g. to
:math:`e^{-3000}`), and optionally a step-halving estimate of the error in
:math:`|\\rho|_{\\max}`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError, NumericalError
from .expm import expm_stack

__all__ = [
    "FloquetResult",
    "FunctionSystem",
    "monodromy",
    "solve_floquet",
    "required_steps",
    "magnus_propagators",
    "tree_product",
    "METHODS",
]

_S3 = np.sqrt(3.0)
_S15 = np.sqrt(15.0)

#: method name -> (Gauss nodes in [0, 1], order)
METHODS = {
    "magnus4": (np.array([0.5 - _S3 / 6.0, 0.5 + _S3 / 6.0]), 4),
    "magnus6": (np.array([0.5 - _S15 / 10.0, 0.5, 0.5 + _S15 / 10.0]), 6),
}


def _comm(a, b):
    return a @ b - b @ a


def magnus_propagators(P, t0: float, t1: float, steps: int, method: str = "magnus4", context: str = ""):
    """Return the Magnus step exponents :math:`\\Omega_k` on a uniform grid.

    Parameters
    ----------
    P : callable
        ``P(t)`` with ``t`` of shape (nt,) returns an array (nt, ..., m, m).
    t0, t1 : float
        Interval, s.
    steps : int
        Number of uniform steps.
    method : {"magnus4", "magnus6"}

    Returns
    -------
    ndarray, shape (steps, ..., m, m)
        The exponents; the propagators are their exponentials.
    """
    if method not in METHODS:
        raise ConfigError(f"`method` must be one of {sorted(METHODS)}; got {method!r}")
    if int(steps) != steps or steps < 1:
        raise ConfigError(f"`steps` must be a whole number >= 1; got {steps!r}")
    steps = int(steps)
    nodes, _ = METHODS[method]
    h = (t1 - t0) / steps
    starts = t0 + h * np.arange(steps)
    tt = (starts[:, None] + h * nodes[None, :]).ravel()
    A = np.asarray(P(tt))
    if not np.all(np.isfinite(A)):
        raise NumericalError(
            f"non-finite state matrix P(t) for {context or 'this system'}; method={method}, steps={steps}"
        )
    A = A.reshape((steps, len(nodes)) + A.shape[1:])
    if method == "magnus4":
        a1, a2 = A[:, 0], A[:, 1]
        return 0.5 * h * (a1 + a2) + (_S3 * h * h / 12.0) * _comm(a2, a1)
    a1, a2, a3 = A[:, 0], A[:, 1], A[:, 2]
    al1 = h * a2
    al2 = (_S15 * h / 3.0) * (a3 - a1)
    al3 = (10.0 * h / 3.0) * (a3 - 2.0 * a2 + a1)
    c1 = _comm(al1, al2)
    c2 = -(1.0 / 60.0) * _comm(al1, 2.0 * al3 + c1)
    return al1 + al3 / 12.0 + (1.0 / 240.0) * _comm(-20.0 * al1 - al3 + c1, al2 + c2)


def tree_product(E: np.ndarray) -> np.ndarray:
    """Return :math:`E_{N-1}\\cdots E_1 E_0` for a stack ``E`` of shape (N, ..., m, m)."""
    while E.shape[0] > 1:
        if E.shape[0] % 2:
            last = E[-1:]
            E = np.concatenate([E[1:-1:2] @ E[0:-1:2], last], axis=0)
        else:
            E = E[1::2] @ E[0::2]
    return E[0]


@dataclass
class FloquetResult:
    """Monodromy matrices and multipliers of a batch of periodic systems.

    Attributes
    ----------
    monodromy : ndarray, shape (B, m, m)
        :math:`\\Phi(T)`.
    multipliers : ndarray, complex, shape (B, m)
        Eigenvalues of :math:`\\Phi(T)`, sorted by decreasing modulus.
    rho_max : ndarray, shape (B,)
        :math:`|\\rho|_{\\max}`.
    log_det : ndarray, shape (B,)
        :math:`\\log|\\det\\Phi(T)|` (sum of the step log-determinants).
    trace_integral : ndarray, shape (B,)
        :math:`\\int_0^T \\mathrm{tr}P\\,dt` by adaptive quadrature.
    liouville_residual : ndarray, shape (B,)
        :math:`|\\exp(\\log|\\det\\Phi| - \\int \\mathrm{tr}P) - 1|`.
    period : float
    steps : int
    method : str
    """

    monodromy: np.ndarray
    multipliers: np.ndarray
    rho_max: np.ndarray
    log_det: np.ndarray
    trace_integral: np.ndarray
    liouville_residual: np.ndarray
    period: float
    steps: int
    method: str


def _trace_integral(trace, period: float, steps: int, nodes: int = 8):
    """Composite Gauss-Legendre (8 nodes per panel, ``steps`` panels) of ``trace(t)``."""
    u, w = np.polynomial.legendre.leggauss(nodes)
    h = period / steps
    tt = (h * np.arange(steps)[:, None] + 0.5 * h * (u[None, :] + 1.0)).ravel()
    vals = np.asarray(trace(tt))  # (nt, B)
    vals = vals.reshape((steps, nodes) + vals.shape[1:])
    return 0.5 * h * np.einsum("sn...,n->...", vals, w)


def monodromy(P, period: float, steps: int, method: str = "magnus4", trace=None, context: str = "") -> FloquetResult:
    """Monodromy matrix and Floquet multipliers of :math:`\\dot x = P(t)x` (single-link eq. 46).

    Parameters
    ----------
    P : callable
        ``P(t)``, ``t`` shape (nt,), returns (nt, B, m, m) (or (nt, m, m) for one system).
    period : float
        :math:`T = 2\\pi/\\Omega`, s.
    steps : int
        Magnus steps per period.
    method : {"magnus4", "magnus6"}
    trace : callable, optional
        ``trace(t)`` returning (nt, B) values of :math:`\\mathrm{tr}P`; by default
        the trace of ``P(t)`` is used.
    context : str
        Text naming the case (Omega, gains) for error messages.

    Returns
    -------
    FloquetResult

    Raises
    ------
    NumericalError
        If the monodromy matrix is not finite.
    """
    Om = magnus_propagators(P, 0.0, period, steps, method, context=context)
    single = Om.ndim == 3
    if single:
        Om = Om[:, None]
    E = expm_stack(Om)
    sign, logdet_steps = np.linalg.slogdet(E)
    phi = tree_product(E)
    if not np.all(np.isfinite(phi)):
        bad = np.where(~np.all(np.isfinite(phi), axis=(-2, -1)))[0]
        raise NumericalError(
            f"non-finite monodromy matrix for {context or 'this system'} (batch entries {bad.tolist()}); "
            f"method={method}, steps={steps}"
        )
    mult = np.linalg.eigvals(phi)
    order = np.argsort(-np.abs(mult), axis=-1, kind="stable")
    mult = np.take_along_axis(mult, order, axis=-1)
    if trace is None:
        def trace(t):  # noqa: E306
            a = np.asarray(P(t))
            tr = np.trace(a, axis1=-2, axis2=-1)
            return tr[:, None] if single else tr
    tint = _trace_integral(trace, period, max(steps // 4, 64))
    log_det = logdet_steps.sum(axis=0)
    resid = np.abs(np.expm1(log_det - tint))
    res = FloquetResult(
        monodromy=phi,
        multipliers=mult,
        rho_max=np.abs(mult[:, 0]),
        log_det=log_det,
        trace_integral=np.broadcast_to(tint, log_det.shape).copy(),
        liouville_residual=resid,
        period=float(period),
        steps=int(steps),
        method=method,
    )
    return res


class FunctionSystem:
    """A batch of periodic linear systems given by a function ``P(t)``.

    The engine accepts any object with ``period``, ``batch``, ``P(t)`` (nt, B, m, m),
    ``trace(t)`` (nt, B) and ``subset(index)``; this class wraps a plain function.

    Parameters
    ----------
    P : callable
        ``P(t)``, ``t`` of shape (nt,), returns (nt, B, m, m) or (nt, m, m).
    period : float
        T, s.
    trace : callable, optional
        ``trace(t)`` (nt, B); default: the trace of ``P(t)``.
    """

    def __init__(self, P, period: float, trace=None, index=None):
        self._P, self._trace, self.period, self._index = P, trace, float(period), index
        probe = np.asarray(P(np.array([0.0])))
        self._single = probe.ndim == 3
        full = 1 if self._single else probe.shape[1]
        self.batch = full if index is None else len(index)

    def P(self, t):
        a = np.asarray(self._P(t))
        if self._single:
            a = a[:, None]
        return a if self._index is None else a[:, self._index]

    def trace(self, t):
        if self._trace is None:
            return np.trace(self.P(t), axis1=-2, axis2=-1)
        v = np.asarray(self._trace(t))
        if v.ndim == 1:
            v = v[:, None]
        return v if self._index is None else v[:, self._index]

    def subset(self, index):
        base = np.arange(self.batch) if self._index is None else np.asarray(self._index)
        return FunctionSystem(self._P, self.period, self._trace, base[np.asarray(index)])


def required_steps(system, min_steps: int, theta: float, samples: int = 64, context: str = "") -> np.ndarray:
    """Steps per period for each batch entry so that :math:`h\\,\\max_t\\rho(P(t)) \\le \\theta`.

    With this step the fastest decaying component of a step propagator,
    :math:`e^{-h|\\lambda|} \\ge e^{-\\theta}`, is still resolved in double precision, so
    the propagators keep their determinants (the Liouville check holds) and their
    small multipliers.  The count is at least ``min_steps`` and a multiple of 64.

    Returns
    -------
    ndarray of int, shape (B,)
    """
    t = (np.arange(samples) + 0.5) * system.period / samples
    Pt = system.P(t)
    if not np.all(np.isfinite(Pt)):
        raise NumericalError(f"non-finite state matrix P(t) for {context or 'this system'}: cannot choose the step count")
    rad = np.abs(np.linalg.eigvals(Pt)).max(axis=(0, 2))
    need = np.ceil(system.period * rad / theta)
    steps = np.maximum(int(min_steps), need)
    return (np.ceil(steps / 64.0) * 64).astype(int)


def solve_floquet(system, min_steps: int = 256, method: str = "magnus4", theta: float = 12.0,
                  steps: int | None = None, context: str = "") -> FloquetResult:
    """Floquet analysis of a batch of systems, each with the step count it needs.

    Entries are grouped by :func:`required_steps` (or all use ``steps`` when given)
    and each group is integrated by :func:`monodromy`; the results are reassembled
    in batch order.

    Parameters
    ----------
    system : object
        ``period``, ``batch``, ``P(t)``, ``trace(t)``, ``subset(index)`` (see :class:`FunctionSystem`).
    min_steps : int
        Smallest number of Magnus steps per period.
    method : {"magnus4", "magnus6"}
    theta : float
        Largest :math:`h\\rho(P)` allowed.
    steps : int, optional
        Fixed step count for every entry (overrides the automatic choice).
    context : str
        Case description for error messages.

    Returns
    -------
    FloquetResult
        ``steps`` holds the largest count used; ``steps_used`` (array) the count per entry.
    """
    b = system.batch
    per = np.full(b, int(steps)) if steps else required_steps(system, min_steps, theta, context=context)
    parts = {}
    for n in np.unique(per):
        idx = np.where(per == n)[0]
        sub = system if len(idx) == b else system.subset(idx)
        parts[int(n)] = (idx, monodromy(sub.P, system.period, int(n), method, trace=sub.trace, context=context))
    m = next(iter(parts.values()))[1].monodromy.shape[-1]
    phi = np.empty((b, m, m))
    mult = np.empty((b, m), dtype=complex)
    fields = {k: np.empty(b) for k in ("rho_max", "log_det", "trace_integral", "liouville_residual")}
    for idx, r in parts.values():
        phi[idx], mult[idx] = r.monodromy, r.multipliers
        for k in fields:
            fields[k][idx] = getattr(r, k)
    res = FloquetResult(monodromy=phi, multipliers=mult, period=system.period, steps=int(per.max()), method=method, **fields)
    res.steps_used = per
    return res
