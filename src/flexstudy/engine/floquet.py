"""The Floquet engine: monodromy matrices and multipliers of periodic linear systems to a requested accuracy.

One engine serves every arm and every study (designs, tables, maps, sweeps,
periodic responses).  It integrates :math:`\\dot\\Phi = P(t)\\Phi`,
:math:`\\Phi(0) = I`, over one period for a whole batch of systems with a
Magnus exponential integrator from the registry :data:`METHODS`:

* ``magnus4``: two Gauss-Legendre nodes per step,
  :math:`\\Omega = \\tfrac h2(A_1 + A_2) + \\tfrac{\\sqrt3 h^2}{12}[A_2, A_1]` (order 4);
* ``magnus6``: three Gauss nodes, the sixth-order scheme of Blanes, Casas & Ros (2000).

Accuracy on request
    :func:`solve_floquet` takes ``tol``, a bound on the error of
    :math:`|\\rho|_{\\max}` (absolute up to 1, relative above: an unstable loop's
    :math:`|\\rho|_{\\max}` may be 1e80), and chooses the steps of every batch entry: a coarse
    pair of step counts :math:`(N_0, 2N_0)` gives the Richardson estimate
    :math:`|\\rho_{2N_0} - \\rho_{N_0}|/(2^p - 1)` of the finer one's error
    (:math:`p` the method's order); from it the step count that meets ``tol``
    is predicted (with a safety factor, at most 8 times the previous count),
    computed, and verified against the previous count; if the verified
    estimate is still above ``tol`` the cycle repeats.  No entry is accepted on
    the first pair alone (a pre-asymptotic coarse count can agree with the next by
    chance): acceptance needs three counts, so the accepted count is at least
    ``4 * min_steps``.  Once three counts are
    known the observed order of convergence replaces :math:`p` where it is lower
    (pre-asymptotic behaviour, or an :math:`O(h^{p/2})` nearly defective
    multiplier), so the estimate stays conservative.  Every result carries
    ``error_estimate`` (the estimate for the accepted count) and ``steps_used``.
Stability of the product
    Each step propagator is :math:`e^{\\Omega_k}`.  At too coarse steps on the stiff
    closed loops (h rho(P) of tens to hundreds) both methods return spurious
    multipliers (``magnus4`` 1e69 at 16 steps on the T-R trials with kd2 = 35, ``magnus6``
    1e13 still at 1024), which make the estimate large or infinite, i.e. ask for more
    steps; a count whose result is not finite gets a fresh partner at half of it.
    ``magnus4`` converges monotonically once its commutator term is small (from 128
    steps on those trials, against ~47 000 that :math:`h\\max_t\\rho(P) \\le \\theta` would ask),
    so its counts come from the error estimate alone.  ``magnus6``'s nested commutators
    grow like :math:`\\|hP\\|^3` and keep spurious values far longer; its accepted count
    also satisfies :math:`h\\max_t\\rho(P(t)) \\le \\theta` (``MagnusMethod.stiffness_rule``,
    :func:`required_steps`).
Arithmetic
    * The system is scaled by a fixed diagonal similarity :math:`D` of powers of
      two (LAPACK ``gebal`` balancing of a representative :math:`|P|`): exact in
      floating point, it leaves multipliers and determinants unchanged and lowers
      the norm of the step exponents by two to three orders of magnitude.
    * Systems affine in their parameters, :math:`P_b(t) = \\sum_k c_{bk} G_k(t)`
      (a closed loop is affine in the PD gains, see
      :meth:`flexstudy.engine.linsys.ClosedLoopSystem.affine`), are evaluated from the
      cached pieces :math:`G_k` at the Magnus nodes, inside the kernel.
    * The compiled kernels (:mod:`flexstudy.engine.kernels`, Numba, specialised per matrix
      size) form, per batch entry and step, :math:`P` at the nodes, the exponent, its
      exponential (Taylor, truncation below round-off; the one of
      :func:`flexstudy.engine.expm.expm_stack`), the step determinant and the product with the
      propagator so far; the period is processed in blocks of steps whose pieces stay
      in cache while the kernel runs through the entries of equal step count.

All multipliers
    ``eigvals`` of the explicit product is backward stable for :math:`\\Phi` as a whole, so
    multipliers below about :math:`10^{-16}|\\rho|_{\\max}` are round-off.  With
    ``all_multipliers=True`` they come instead from the step maps of the accepted count by the
    periodic Schur decomposition (:mod:`flexstudy.engine.periodic_schur`), each to relative
    accuracy.  Its factors are runs of consecutive step maps (:func:`periodic_factors`): a run's
    condition number enters the error of the small multipliers (about
    :math:`\\epsilon\\cdot\\text{factors}\\cdot\\kappa`), so runs are kept short enough that
    :math:`\\kappa \\le 10^4` where the step count allows, and between 32 and 1024 factors.

Diagnostics returned with every result: the Liouville residual
:math:`|\\prod \\det / \\exp(\\int_0^T \\mathrm{tr} P\\,dt) - 1|`, each step determinant
taken by LU of the Taylor factor :math:`T \\approx e^{\\Omega/2^s}` of its exponential
(:math:`\\log|\\det e^{\\Omega}| = 2^s \\log|\\det T|`, exact for :math:`T^{2^s}`; T is well
conditioned however stiff the step, where an LU of the squared propagator would lose its
small singular values, e.g. :math:`e^{-3000}` over the period on the stiff closed loops),
the trace integral by composite Gauss-Legendre quadrature (8 nodes per panel).  The residual
detects an error of the trace quadrature or of a step determinant; it cannot detect lost small
multipliers (:math:`\\det e^{\\Omega} = e^{\\mathrm{tr}\\,\\Omega}` holds whatever ``eigvals`` of the
product returns): ``moduli_residual``, the product of the periodic Schur moduli against
:math:`\\exp\\int\\mathrm{tr}P`, does.

The system protocol
    Any object with ``period`` (s), ``batch`` (B), ``P(t)`` (``t`` of shape
    (nt,) -> (nt, B, m, m)), ``trace(t)`` (-> (nt, B)) and ``subset(index)``
    (the systems of some batch entries).  Optionally ``affine()`` returning an
    :class:`AffineSystem` (or None), which the engine then uses instead of
    ``P``.  :class:`FunctionSystem` wraps a function, :class:`AffineSystem` a
    set of pieces and coefficients; the batch entries may differ in anything
    (gains, arm parameters), only ``period`` and ``m`` are shared.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError, NumericalError
from . import kernels as _kernels

__all__ = [
    "FloquetResult",
    "FunctionSystem",
    "AffineSystem",
    "MagnusMethod",
    "METHODS",
    "DEFAULT_TOL",
    "solve_floquet",
    "monodromy",
    "monodromies_at",
    "propagators",
    "required_steps",
    "tree_product",
    "periodic_factors",
]

#: Default requested accuracy of |rho|max (designs and tables; maps and sweeps use 1e-7).
DEFAULT_TOL = 1e-10

_S3 = np.sqrt(3.0)
_S15 = np.sqrt(15.0)

#: Samples per period of the balancing and of the stiffness rule.
_SAMPLES = 64
#: Bytes of the pieces (or node values) of one block of steps: they stay in the per-core L2 cache
#: while the kernel runs through the batch entries.
_BLOCK_BYTES = 2**20
#: Largest cache of affine pieces at the Magnus nodes within one call, bytes.
_PIECE_CACHE_BYTES = 2**26
#: Largest step count whose pieces are cached across calls.
_RAW_MAX_STEPS = 8192
#: Up front, the stiffness rule takes eigenvalues only where the norm bound asks for more steps than
#: this; the other entries are checked against their accepted count at the end (rarely binding).
_EIG_CHECK_STEPS = 256
#: Safety factor of the predicted step count (aim at tol / _SAFETY) and largest growth per round.
_SAFETY = 2.0
_MAX_RATIO = 8.0
_MAX_ROUNDS = 8
#: Step ratio of the first estimate where the stiffness rule sets the count.
_STIFF_PARTNER = 8
#: Largest step count per period the adaptive rule will use.
MAX_STEPS = 2**21


#: Cache of affine pieces across calls (same arm, Omega and time grid), bytes.
_RAW_LIMIT = 2**27
_RAW_CACHE: OrderedDict = OrderedDict()
#: Bytes held by ``_RAW_CACHE`` (kept with it: summing the entries at every insertion was quadratic).
_RAW_BYTES = [0]


def _cached(aff, tag, compute):
    """``compute()`` (an array), cached across calls under ``(aff.key, tag)`` when the system has a ``key``."""
    key = getattr(aff, "key", None)
    if key is None:
        return compute()
    full = (key, tag)
    owner = getattr(aff, "owner", None)
    hit = _RAW_CACHE.get(full)
    if hit is not None and hit[0] is owner:
        _RAW_CACHE.move_to_end(full)
        return hit[1]
    g = compute()
    if g.nbytes <= _RAW_LIMIT // 8:
        # kept writable: the kernels, their only readers, are compiled for writable arrays alone
        replaced = _RAW_CACHE.pop(full, None)
        if replaced is not None:
            _RAW_BYTES[0] -= replaced[1].nbytes
        _RAW_CACHE[full] = (owner, g)
        _RAW_BYTES[0] += g.nbytes
        while _RAW_BYTES[0] > _RAW_LIMIT and len(_RAW_CACHE) > 1:
            _, (_, old) = _RAW_CACHE.popitem(last=False)
            _RAW_BYTES[0] -= old.nbytes
    return g


def _scaled(g, scale):
    """(nt, K, m, m) pieces with the balancing similarity applied (contiguous, the kernels' layout)."""
    return np.ascontiguousarray(g * scale)


@dataclass(frozen=True)
class MagnusMethod:
    """A Magnus integrator: Gauss nodes in [0, 1], order, and its step exponent in the kernels.

    ``kernel_id`` selects the step exponent in the compiled kernels
    (:mod:`flexstudy.engine.kernels`, ``_exponent``), from the values of :math:`P` at the
    nodes of each step.  ``stiffness_rule``: whether the
    accepted step count must also satisfy :math:`h\\max_t\\rho(P) \\le \\theta`
    (see the module notes).
    """

    name: str
    nodes: np.ndarray
    order: int
    kernel_id: int
    stiffness_rule: bool = False


#: Registry of integrators: name -> MagnusMethod.
METHODS = {
    "magnus4": MagnusMethod("magnus4", np.array([0.5 - _S3 / 6.0, 0.5 + _S3 / 6.0]), 4, 4),
    "magnus6": MagnusMethod("magnus6", np.array([0.5 - _S15 / 10.0, 0.5, 0.5 + _S15 / 10.0]), 6, 6,
                            stiffness_rule=True),
}


def _method(method) -> MagnusMethod:
    if isinstance(method, MagnusMethod):
        return method
    try:
        return METHODS[method]
    except (KeyError, TypeError):
        raise ConfigError(f"`method` must be one of {sorted(METHODS)}; got {method!r}") from None


def tree_product(E: np.ndarray, axis: int = 0) -> np.ndarray:
    """Return :math:`E_{N-1}\\cdots E_1 E_0` of the matrices along ``axis`` of ``E`` (..., m, m), by a balanced tree."""
    E = np.moveaxis(E, axis, 0) if axis else E
    while E.shape[0] > 1:
        if E.shape[0] % 2:
            last = E[-1:]
            E = np.concatenate([E[1:-1:2] @ E[0:-1:2], last], axis=0)
        else:
            E = E[1::2] @ E[0::2]
    return E[0]


# ------------------------------------------------------------------------------------------ systems
class FunctionSystem:
    """A batch of periodic linear systems given by a function ``P(t)``.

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
        a = np.asarray(self._P(np.asarray(t, dtype=float)))
        if self._single:
            a = a[:, None]
        return a if self._index is None else a[:, self._index]

    def trace(self, t):
        if self._trace is None:
            return np.trace(self.P(t), axis1=-2, axis2=-1)
        v = np.asarray(self._trace(np.asarray(t, dtype=float)))
        if v.ndim == 1:
            v = v[:, None]
        return v if self._index is None else v[:, self._index]

    def subset(self, index):
        base = np.arange(self.batch) if self._index is None else np.asarray(self._index)
        return FunctionSystem(self._P, self.period, self._trace, base[np.asarray(index)])


class AffineSystem:
    """A batch of systems affine in their parameters: :math:`P_b(t) = \\sum_k c_{bk} G_k(t)`.

    Parameters
    ----------
    pieces : callable
        ``pieces(t)``, ``t`` (nt,), returns :math:`G_k(t)`, shape (nt, K, m, m).
    coef : array_like, shape (B, K)
        Coefficients :math:`c_{bk}` (e.g. 1 for the gain-free part, then the gains).
    period : float
        T, s.

    key : hashable, optional
        Identifies ``pieces`` across calls (e.g. arm, Omega and the gain entries):
        the engine then caches the pieces at its time grids between calls.
    owner : object, optional
        The object ``key`` refers to (a cached entry is used only for the same object).
    """

    def __init__(self, pieces, coef, period: float, key=None, owner=None):
        self.pieces = pieces
        self.coef = np.atleast_2d(np.asarray(coef, dtype=float))
        self.period = float(period)
        self.batch = self.coef.shape[0]
        self.key, self.owner = key, owner

    def P(self, t):
        return np.einsum("bk,tkij->tbij", self.coef, self.pieces(np.asarray(t, dtype=float)))

    def trace(self, t):
        g = self.pieces(np.asarray(t, dtype=float))
        return np.einsum("tkii->tk", g) @ self.coef.T

    def subset(self, index):
        return AffineSystem(self.pieces, self.coef[np.asarray(index)], self.period, self.key, self.owner)


# ------------------------------------------------------------------------------------------ result
@dataclass
class FloquetResult:
    """Monodromy matrices, multipliers and diagnostics of a batch of periodic systems.

    Attributes
    ----------
    monodromy : ndarray, shape (B, m, m)
        :math:`\\Phi(T)`.
    multipliers : ndarray, complex, shape (B, m)
        Eigenvalues of :math:`\\Phi(T)`, sorted by decreasing modulus.
    rho_max : ndarray, shape (B,)
        :math:`|\\rho|_{\\max}`.
    error_estimate : ndarray, shape (B,)
        Estimated absolute error of ``rho_max`` (Richardson, from the accepted
        step count and the previous one; see the module notes).
    steps_used : ndarray of int, shape (B,)
        Magnus steps per period of each entry's accepted result.
    log_det : ndarray, shape (B,)
        :math:`\\log|\\det\\Phi(T)|` (sum of block or step log-determinants).
    trace_integral : ndarray, shape (B,)
        :math:`\\int_0^T \\mathrm{tr}P\\,dt` by composite Gauss-Legendre quadrature.
    liouville_residual : ndarray, shape (B,)
        :math:`|\\exp(\\log|\\det\\Phi| - \\int \\mathrm{tr}P) - 1|`.
    period : float
    method : str
    tol : float or None
        The requested accuracy (None for a fixed step count).
    rho_max_coarse : ndarray, shape (B,)
        :math:`|\\rho|_{\\max}` at the coarser step count of the error estimate.
    multipliers_method : str
        ``"eigvals"`` (eigenvalues of the explicit product: multipliers below about
        :math:`10^{-16}|\\rho|_{\\max}` are round-off) or ``"periodic_schur"`` (all multipliers
        from the step maps, :mod:`flexstudy.engine.periodic_schur`; ``all_multipliers=True``).
    log_moduli : ndarray, shape (B, m), or None
        :math:`\\log|\\rho_i|` of ``multipliers`` (periodic Schur only: no underflow).
    moduli_residual : ndarray, shape (B,), or None
        :math:`|\\exp(\\sum_i\\log|\\rho_i| - \\int\\mathrm{tr}P) - 1|` (periodic Schur only): the
        product of the multipliers' moduli against Liouville's formula.  Unlike
        ``liouville_residual`` (step determinants, exact for Magnus steps whatever the
        multipliers), it sees a lost small multiplier.
    schur_factors : ndarray of int, shape (B,), or None
        Factors of the periodic Schur decomposition (products of consecutive step maps).
    schur_unresolved : ndarray of bool, shape (B, m), or None
        Multipliers the decomposition could not separate (at the step maps' round-off, e.g. beside
        the :math:`e^{-10^5}` one of a stiff loop): their moduli share their product equally.
    """

    monodromy: np.ndarray
    multipliers: np.ndarray
    rho_max: np.ndarray
    error_estimate: np.ndarray
    steps_used: np.ndarray
    log_det: np.ndarray
    trace_integral: np.ndarray
    liouville_residual: np.ndarray
    period: float
    method: str
    tol: float | None = None
    rho_max_coarse: np.ndarray = field(default=None, repr=False)
    multipliers_method: str = "eigvals"
    log_moduli: np.ndarray | None = field(default=None, repr=False)
    moduli_residual: np.ndarray | None = None
    schur_factors: np.ndarray | None = field(default=None, repr=False)
    schur_unresolved: np.ndarray | None = field(default=None, repr=False)

    @property
    def steps(self) -> int:
        """Largest step count of the batch."""
        return int(self.steps_used.max())

    @property
    def converged(self) -> np.ndarray:
        """``error_estimate <= tol * max(1, rho_max)`` per entry (all True for a fixed step count)."""
        if self.tol is None:
            return np.ones(self.rho_max.shape, dtype=bool)
        return self.error_estimate <= _tol_scale(self.tol, self.rho_max)


# ------------------------------------------------------------------------------------------ the engine
def _balance(r: np.ndarray) -> np.ndarray:
    """Powers of two :math:`d` such that :math:`D^{-1} R D` is balanced (LAPACK gebal, no permutation)."""
    from scipy.linalg import matrix_balance

    _, (d, _) = matrix_balance(r, permute=False, separate=True)
    d = np.asarray(d, dtype=float)
    d = np.where(np.isfinite(d) & (d > 0), d, 1.0)
    return np.ldexp(1.0, np.round(np.log2(d)).astype(int))  # exactly powers of two


def balance_of(system) -> np.ndarray:
    """The engine's diagonal scaling (powers of two) of ``system``: :math:`D` balancing the largest
    :math:`|P_{ij}(t)|` over the period and the batch.  A system with a ``balance`` attribute (e.g.
    :class:`flexstudy.design.robustness.SampledArmsSystem`) is scaled by that instead, so that an entry's result
    does not depend on the other entries of its batch."""
    ts = (np.arange(_SAMPLES) + 0.5) * float(system.period) / _SAMPLES
    return _balance(np.abs(np.asarray(system.P(ts), dtype=float)).max(axis=(0, 1)))


def _round_steps(n) -> np.ndarray:
    """Round up to the step grid c * 2^k, c in 8..15 (at most 12.5 % more; doubling stays on the grid)."""
    n = np.maximum(np.asarray(n, dtype=float), 8.0)
    _, e = np.frexp(n)  # n = f 2^e, f in [0.5, 1): floor(log2 n) = e - 1, exactly
    k = e - 4
    return (np.ceil(np.ldexp(n, -k) - 1e-9) * np.ldexp(1.0, k)).astype(np.int64)


class _Engine:
    """One system prepared for integration: balancing, optional affine pieces, chunked kernels."""

    def __init__(self, system, method: MagnusMethod, context):
        self.system, self.method, self._context = system, method, context
        self.period = float(system.period)
        self.batch = int(system.batch)
        aff = getattr(system, "affine", None)
        aff = aff() if callable(aff) else None
        if aff is None and isinstance(system, AffineSystem):
            aff = system
        self.aff = aff
        self._piece_cache = {}
        self._piece_bytes = 0
        ts = (np.arange(_SAMPLES) + 0.5) * self.period / _SAMPLES
        self._ts = ts
        if aff is not None:
            g = _cached(aff, ("samples", _SAMPLES), lambda: np.asarray(aff.pieces(ts), dtype=float))
            self._check(g, "state matrix P(t)")
            self.m = g.shape[-1]
            self._coef = aff.coef
            # unit coefficients: D does not depend on the batch (so it is cached with the pieces)
            self.d = _cached(aff, ("balance", _SAMPLES), lambda: _balance(np.abs(g).sum(axis=1).max(axis=0)))
        elif getattr(system, "balance", None) is not None:
            # the system's own scaling (powers of two): results then do not depend on the batch's content
            self.d = np.asarray(system.balance, dtype=float)
            self.m = self.d.size
        else:
            r = None
            for idx in self._chunks(np.arange(self.batch), 4096):
                p = self._raw_P(idx, ts)
                self._check(p, "state matrix P(t)", idx)
                p = np.abs(p).max(axis=(0, 1))
                r = p if r is None else np.maximum(r, p)
            self.m = r.shape[-1]
            self.d = _balance(r)
        self.scale = self.d[None, :] / self.d[:, None]  # (D^-1 P D)_ij = P_ij d_j / d_i, exact

    # -- helpers -------------------------------------------------------------------------------
    @property
    def context(self) -> str:
        """The case description for messages (``context`` may be a callable, evaluated only here)."""
        c = self._context
        return c() if callable(c) else c

    def _check(self, a, what, idx=None):
        if not np.all(np.isfinite(a)):
            extra = "" if idx is None else f" (batch entries {np.asarray(idx)[:10].tolist()} ...)"
            raise NumericalError(f"non-finite {what} for {self.context or 'this system'}{extra}; "
                                 f"method={self.method.name}")

    @staticmethod
    def _chunks(idx, size):
        for i in range(0, len(idx), size):
            yield idx[i:i + size]

    def _raw_P(self, idx, t):
        sub = self.system if len(idx) == self.batch and np.all(idx == np.arange(self.batch)) else self.system.subset(idx)
        return np.asarray(sub.P(t), dtype=float)

    def _pieces(self, t, tag=None):
        """Scaled affine pieces at times ``t`` (an array, or a callable giving it), laid out for the
        kernels: (nt, K, m, m).

        With a ``tag`` they are cached across calls (the scaling depends on the system only);
        they are checked for non-finite values when computed.
        """
        def compute():
            g = _scaled(np.asarray(self.aff.pieces(t() if callable(t) else t), dtype=float), self.scale)
            self._check(g, "state matrix P(t)")
            return g

        return _cached(self.aff, ("scaled",) + tag, compute) if tag is not None else compute()

    def nodes_P(self, idx, t, pieces=None):
        """Scaled :math:`P` of entries ``idx`` at times ``t``: (b, nt, m, m)."""
        if self.aff is not None:
            if pieces is None:
                pieces = self._pieces(t)
            return np.tensordot(self._coef[idx], pieces, axes=([1], [1]))
        p = self._raw_P(idx, t)
        self._check(p, "state matrix P(t)", idx)
        return np.ascontiguousarray(p.transpose(1, 0, 2, 3)) * self.scale

    # -- stiffness rule ------------------------------------------------------------------------
    def stiff_steps(self, theta: float, idx=None, exact_above=0.0):
        """Smallest steps per period with :math:`h\\max_t\\rho(P) \\le \\theta`, per entry (not rounded).

        The infinity norm of the scaled :math:`P` bounds the spectral radius; the
        eigenvalues are taken only where that bound asks for more than
        ``exact_above`` steps.  Returns the counts and a mask of the exact ones
        (the others are upper bounds).
        """
        idx = np.arange(self.batch) if idx is None else np.asarray(idx)
        above = np.broadcast_to(np.asarray(exact_above, dtype=float), idx.shape)
        out = np.empty(idx.size)
        exact = np.zeros(idx.size, dtype=bool)
        pieces = self._pieces(self._ts, ("samples", _SAMPLES)) if self.aff is not None else None
        for c0 in range(0, idx.size, 1024):
            sel = idx[c0:c0 + 1024]
            ps = self.nodes_P(sel, self._ts, pieces)
            self._check(ps, "state matrix P(t): cannot choose the step count", sel)
            mag = np.abs(ps)
            bound_t = np.minimum(mag.sum(axis=-1).max(axis=-1), mag.sum(axis=-2).max(axis=-1)) * (1.0 + 1e-12)
            need_t = self.period * bound_t / theta  # (b, samples), upper bounds
            lim = above[c0:c0 + sel.size]
            check = need_t.max(axis=1) > lim
            need = need_t.max(axis=1)
            if check.any():
                # eigenvalues only at the samples whose bound exceeds the limit (the others cannot
                # ask for more than the limit); an entry whose exact count stays below the limit
                # keeps the limit as its (upper) bound
                sub = need_t[check] > lim[check][:, None]
                rows, cols = np.nonzero(sub)
                rad = np.abs(np.linalg.eigvals(ps[check][rows, cols] / self.scale)).max(axis=-1)
                got = np.zeros(sub.shape)
                got[rows, cols] = self.period * rad / theta
                got = got.max(axis=1)
                binding = got > lim[check]
                need[check] = np.where(binding, got, lim[check])
                check[check] = binding
            out[c0:c0 + sel.size] = need
            exact[c0:c0 + sel.size] = check
        return out, exact

    # -- the kernel ----------------------------------------------------------------------------
    def _cached_pieces(self, key, times):
        """Scaled pieces of the grid ``key`` = (steps, t0, h, k0, k1); ``times()`` gives its node times
        (called only where neither this call's nor the cross-call cache holds them)."""
        if self.aff is None:
            return None
        if key in self._piece_cache:
            return self._piece_cache[key]
        # across calls only the grids of moderate step counts are kept (a stiff count's pieces are big)
        tag = (self.method.name,) + key if key[0] <= _RAW_MAX_STEPS else None
        pieces = self._pieces(times, tag)
        if pieces.nbytes + self._piece_bytes <= _PIECE_CACHE_BYTES:
            self._piece_cache[key] = pieces
            self._piece_bytes += pieces.nbytes
        return pieces

    def _block(self, steps: int):
        """Steps per block of the kernel: the block's pieces (or values) stay in the L2 cache."""
        per_step = self.method.nodes.size * self.m * self.m * 8 * (self._coef.shape[1] if self.aff is not None else 1)
        return max(16, _BLOCK_BYTES // per_step)

    def _propagate(self, idx, t0, steps, k0, k1, h, group, phi, ld, out, logdet):
        """Advance entries ``idx`` (their ``phi``, ``ld``, ``out`` rows) over steps k0..k1 of a grid from t0."""
        meth, m = self.method, self.m
        nodes = meth.nodes
        nn = nodes.size
        mid = meth.kernel_id
        def times():
            return (t0 + h * (np.arange(k0, k1)[:, None] + nodes[None, :])).ravel()

        if self.aff is not None:
            pieces = self._cached_pieces((steps, t0, h, k0, k1), times)
            G = pieces.reshape(k1 - k0, nn, pieces.shape[1], m, m)
            coef = np.ascontiguousarray(self._coef[idx])
            _kernels.kernels(m).propagate(coef, G, _kernels.no_values(m), h, mid, k0, group, phi, ld, out, logdet)
        else:
            tt = times()
            for c0 in range(0, len(idx), 256):
                sel = idx[c0:c0 + 256]
                V = self.nodes_P(sel, tt).reshape(len(sel), k1 - k0, nn, m, m)
                sl = slice(c0, c0 + len(sel))  # views: the kernel writes into phi, ld, out
                _kernels.kernels(m).propagate(_kernels.NO_COEF, _kernels.no_values(m), V, h, mid, k0, group,
                                              phi[sl], ld[sl], out[sl], logdet)

    def products(self, idx, t0: float, t1: float, steps: int, group: int):
        """Scaled products of runs of ``group`` step propagators over [t0, t1] (``steps`` uniform steps).

        Returns
        -------
        ndarray, shape (b, steps // group, m, m)
            Product ``k`` propagates from :math:`t_0 + k\\,\\text{group}\\,h` over ``group`` steps.
        """
        m = self.m
        h = (t1 - t0) / steps
        per = max(group, (self._block(steps) // group) * group)
        idx = np.asarray(idx)
        out = np.empty((len(idx), steps // group, m, m))
        phi = np.empty((len(idx), m, m))
        ld = np.zeros(len(idx))
        with np.errstate(over="ignore", invalid="ignore"):
            for k0 in range(0, steps, per):
                self._propagate(idx, t0, steps, k0, min(steps, k0 + per), h, group, phi, ld, out, False)
        return out

    def monodromies(self, idx, n_per, logdet=True):
        """Scaled :math:`\\Phi(T)` and :math:`\\log|\\det\\Phi|` of entries ``idx``, entry ``i`` with ``n_per[i]`` steps.

        Entries of equal step count share the pieces of each block of steps; the
        compiled kernel (:mod:`flexstudy.engine.kernels`) advances one entry at a time over
        a block (exponent, exponential, log-determinant of the step propagator by
        LU, product).  A result does not depend on the other entries.  ``logdet``
        (a bool, or one per entry) asks for the step determinants; a group of equal
        counts takes them if any of its entries asks (the others' are ignored).
        """
        m = self.m
        idx, n_per = np.asarray(idx), np.asarray(n_per, dtype=np.int64)
        want = np.broadcast_to(np.asarray(logdet, dtype=bool), idx.shape)
        phi = np.empty((len(idx), m, m))
        ld = np.zeros(len(idx))
        phi[:] = np.eye(m)
        counts = np.unique(n_per)
        with np.errstate(over="ignore", invalid="ignore"):  # a coarse count may blow up: est = inf
            for n in counts.tolist():
                if counts.size == 1:
                    pos, ent, p, l = slice(None), idx, phi, ld
                else:
                    pos = np.flatnonzero(n_per == n)
                    ent, p, l = idx[pos], phi[pos], ld[pos]
                h = self.period / n
                per = self._block(n)
                dummy = np.empty((len(ent), 0, m, m))
                take = bool(want[pos].any())
                for k0 in range(0, n, per):
                    self._propagate(ent, 0.0, n, k0, min(n, k0 + per), h, 0, p, l, dummy, take)
                if counts.size > 1:
                    phi[pos], ld[pos] = p, l
        return phi, ld

    def unscale(self, a):
        """:math:`D\\tilde A D^{-1}` (exact)."""
        return a / self.scale

    # -- trace integral ------------------------------------------------------------------------
    def trace_integral(self, idx, panels: int, t0: float = 0.0, t1: float | None = None):
        t1 = self.period if t1 is None else t1

        def grid():
            u, w = _GAUSS8
            h = (t1 - t0) / panels
            tt = (t0 + h * np.arange(panels)[:, None] + 0.5 * h * (u[None, :] + 1.0)).ravel()
            return tt, np.tile(0.5 * h * w, panels)

        if self.aff is not None:
            def integrals():  # of the pieces' traces (K,)
                tt, ww = grid()
                return ww @ np.einsum("tkii->tk", np.asarray(self.aff.pieces(tt), dtype=float))

            integ = _cached(self.aff, ("trace", panels, t0, t1), integrals)
            return np.array([float(np.dot(c, integ)) for c in self.aff.coef[idx]])
        tt, ww = grid()
        sub = self.system.subset(idx)
        tr = np.asarray(sub.trace(tt), dtype=float)
        # one dot product per entry (a matrix-vector product's rounding depends on the batch's shape)
        return np.array([float(np.dot(ww, np.ascontiguousarray(tr[:, b]))) for b in range(tr.shape[1])])


def _sorted_by_modulus(mult):
    order = np.argsort(-np.abs(mult), axis=-1, kind="stable")
    return mult[np.arange(mult.shape[0])[:, None], order]


_GAUSS8 = np.polynomial.legendre.leggauss(8)


def _spectrum(phi):
    """Eigenvalues (b, m) and |rho|max (b,) of each (scaled) monodromy matrix; NaN eigenvalues and
    |rho|max = inf where it is not finite (a coarse count that blew up).  The scaling is an exact
    diagonal similarity: the eigenvalues are those of the unscaled matrix."""
    fin = np.isfinite(phi).all(axis=(-2, -1))
    if fin.all():
        eig = np.linalg.eigvals(phi).astype(complex, copy=False)  # numpy: real if all are
        return eig, np.abs(eig).max(axis=-1)
    eig = np.full(phi.shape[:2], np.nan, dtype=complex)
    rho = np.full(phi.shape[0], np.inf)
    if fin.any():
        eig[fin] = np.linalg.eigvals(phi[fin])
        rho[fin] = np.abs(eig[fin]).max(axis=-1)
    return eig, rho


def _rho_of(phi):
    """|rho|max of each (scaled) monodromy matrix; inf where it is not finite."""
    return _spectrum(phi)[1]


def _observed_order(d1, r1, d2, r2, p, m):
    """Order q with d1/d2 = (r1^q - 1)/(1 - r2^-q) (Richardson model), clipped to [1, p]; p where
    undetermined, 1 where the differences change sign (compiled: ``observed_order`` of the kernels)."""
    d1 = np.array(d1, dtype=float)  # writable copies: the kernel's one signature
    out = np.empty(d1.shape)
    _kernels.kernels(m).observed_order(d1, np.array(np.broadcast_to(r1, d1.shape), dtype=float),
                                       np.array(d2, dtype=float), np.array(np.broadcast_to(r2, d1.shape), dtype=float),
                                       float(p), out)
    return out


def _tol_scale(tol: float, rho: np.ndarray) -> np.ndarray:
    """Error bound per entry: ``tol`` absolute for :math:`|\\rho|_{\\max} \\le 1`, relative above 1.

    An unstable closed loop's :math:`|\\rho|_{\\max}` may be 1e80 (a negative gain of the
    Taguchi level rule); only its order of magnitude matters (the SNR of eq. 49 takes its
    logarithm, a stability verdict only needs > 1), and an absolute bound would ask for
    millions of steps to resolve digits far below its own round-off.
    """
    return tol * np.maximum(1.0, np.where(np.isfinite(rho), np.abs(rho), 1.0))


def solve_floquet(system, tol: float | None = DEFAULT_TOL, method: str = "magnus4", theta: float = 12.0,
                  min_steps: int = 16, steps: int | None = None, max_steps: int = MAX_STEPS,
                  context: str = "", all_multipliers: bool = False) -> FloquetResult:
    """Floquet analysis of a batch of periodic systems :math:`\\dot x = P(t)x` (single-link eq. 46) to accuracy ``tol``.

    Parameters
    ----------
    system : object
        ``period``, ``batch``, ``P(t)``, ``trace(t)``, ``subset(index)``, optionally
        ``affine()`` (the protocol of the module notes).
    tol : float
        Requested accuracy of :math:`|\\rho|_{\\max}` per entry (> 0): absolute where
        :math:`|\\rho|_{\\max} \\le 1`, relative (``tol * |rho|max``) above 1 (:func:`_tol_scale`).
    method : str
        A name of :data:`METHODS`.
    theta : float
        Largest :math:`h\\max_t\\rho(P(t))` of the accepted step count.
    min_steps : int
        Smallest step count used (the coarse member of the first estimate).
    steps : int, optional
        Fixed step count for every entry instead of the adaptive choice; the
        error estimate then compares with ``steps // 2``.
    max_steps : int
        Largest step count the adaptive choice may use.
    context : str or callable
        Case description for error messages (a callable returning it is called only for a message).
    all_multipliers : bool
        Take the multipliers from the step maps of the accepted count by the periodic Schur
        decomposition (:func:`periodic_multipliers`), every one to relative accuracy, instead of
        ``eigvals`` of the explicit product (accurate only above about
        :math:`10^{-16}|\\rho|_{\\max}`).  Costs one more pass over the period and the
        decomposition; ``rho_max`` and its error estimate stay those of the explicit product.

    Returns
    -------
    FloquetResult

    Raises
    ------
    ConfigError
        For a bad ``tol``, ``method``, ``steps``, ``theta`` or ``min_steps``.
    NumericalError
        If a state matrix or the accepted monodromy matrix is not finite.
    """
    meth = _method(method)
    if steps is not None and (int(steps) != steps or steps < 2):
        raise ConfigError(f"`steps` must be a whole number >= 2; got {steps!r}")
    if steps is None and (tol is None or not np.isfinite(tol) or tol <= 0):
        raise ConfigError(f"`tol` must be a finite number > 0 (absolute accuracy of |rho|max); got {tol!r}")
    if theta is not None and not (np.isfinite(theta) and theta > 0):
        raise ConfigError(f"`theta` must be a finite number > 0 or None; got {theta!r}")
    if int(min_steps) != min_steps or min_steps < 2:
        raise ConfigError(f"`min_steps` must be a whole number >= 2; got {min_steps!r}")
    eng = _Engine(system, meth, context)
    B, m, p = eng.batch, eng.m, meth.order
    all_idx = np.arange(B)

    def run(n_per, logdet=True):
        """Monodromy (scaled), log det and rho for every entry at its step count n_per (B,).

        A coarse partner, never accepted, skips the step determinants (``logdet=False``)."""
        phi, ld = eng.monodromies(all_idx, n_per, logdet)
        eig, rho = _spectrum(phi)
        return phi, ld, rho, eig

    if steps is not None:
        n1 = np.full(B, int(steps))
        n0 = np.full(B, int(steps) // 2)
        phi0, _, rho0, _ = run(n0)
        phi, ld, rho, eig = run(n1)
        r = n1 / n0
        est = np.abs(rho - rho0) / (r**p - 1.0)
        tol_out = None
    else:
        # the stiffness rule: exact where the norm bound asks for many steps; elsewhere checked at the end
        if theta is None or not meth.stiffness_rule:
            theta = None
            stiff, exact = np.zeros(B), np.zeros(B, dtype=bool)
        else:
            stiff, exact = eng.stiff_steps(theta, exact_above=_EIG_CHECK_STEPS)
        n1 = _round_steps(np.maximum(2 * int(min_steps), np.where(exact, stiff, 0.0)))
        n1 = np.minimum(n1, _round_steps(max_steps))
        # where the stiffness rule sets the count it is far finer than the accuracy needs: the
        # coarse partner of the estimate is then an eighth of it (h rho <= 8 theta), else a half
        r0 = np.where(exact & (n1 >= 8 * _round_steps(2 * int(min_steps))), _STIFF_PARTNER, 2).astype(np.int64)
        n0 = n1 // r0
        # the pair in one pass (the coarse partner, never accepted, without step determinants)
        phi2, ld2 = eng.monodromies(np.concatenate([all_idx, all_idx]), np.concatenate([n0, n1]),
                                    np.repeat([False, True], B))
        eig2, rho2 = _spectrum(phi2)
        rho0 = rho2[:B]
        phi, ld, rho, eig = phi2[B:], ld2[B:], rho2[B:], eig2[B:]
        est = np.abs(rho - rho0) / ((n1 / n0) ** p - 1.0)
        d_prev = np.where(np.isfinite(rho0 - rho), rho0 - rho, np.nan)  # last difference, for the observed order
        r_prev = (n1 / n0).astype(float)
        est = np.where(np.isfinite(est), est, np.inf)
        q = np.full(B, float(p))
        cap = int(_round_steps(max_steps))
        done = np.zeros(B, dtype=bool)
        # an entry is accepted only on an estimate from its last two differences (three counts): the
        # first pair's estimate only predicts, since a pre-asymptotic coarse count can agree with the
        # next by chance (at tol 1e-7, 32 steps were accepted with an estimate 4e-9 and an error 7e-7)
        verified = np.zeros(B, dtype=bool)
        for _ in range(_MAX_ROUNDS):
            tol_b = _tol_scale(tol, rho)
            active = ~done & ((est > tol_b) | ~verified) & (n1 < cap)
            if not active.any():
                break
            sub = np.where(active)[0]
            grow = np.clip((_SAFETY * est[sub] / tol_b[sub]) ** (1.0 / q[sub]), 2.0, _MAX_RATIO)
            n_new = np.minimum(_round_steps(n1[sub] * np.where(np.isfinite(grow), grow, 2.0)), cap)
            # where the current count blew up (a stiff loop at too coarse steps) it cannot be the
            # partner of the estimate: the new count gets a fresh partner at half of it
            blown = ~np.isfinite(rho[sub])
            verified[sub] = True
            if blown.any():
                bsub, half = sub[blown], n_new[blown] // 2
                rho[bsub], n1[bsub], d_prev[bsub] = _rho_of(eng.monodromies(bsub, half, False)[0]), half, np.nan
                verified[bsub] = False  # a fresh pair: one difference only
            phi_a, ld_a = eng.monodromies(sub, n_new)
            eig_a, rho_a = _spectrum(phi_a)
            ratio = n_new / n1[sub]
            d = rho[sub] - rho_a
            # observed order from the last two differences where both stand above round-off
            floor = 1e3 * np.finfo(float).eps * np.maximum(1.0, np.abs(rho_a))
            both = (np.abs(d) > floor) & (np.abs(d_prev[sub]) > floor)
            qa = q[sub].copy()
            if both.any():
                qa[both] = _observed_order(d_prev[sub][both], r_prev[sub][both], d[both], ratio[both], p, m)
            with np.errstate(invalid="ignore"):
                est_a = np.abs(d) / (ratio**qa - 1.0)
            est_a = np.where(np.isfinite(est_a), est_a, np.inf)
            # no progress at the round-off floor: keep the finer count and stop refining this entry
            # (above the floor a slow round is pre-asymptotic, e.g. two multipliers swapping as the
            # largest, and refinement goes on)
            stalled = (est_a > _tol_scale(tol, rho_a)) & ~(est_a < 0.5 * est[sub]) & (est_a <= 10 * floor) \
                & np.isfinite(rho_a)
            rho0[sub] = rho[sub]
            phi[sub], ld[sub], rho[sub], eig[sub], n1[sub] = phi_a, ld_a, rho_a, eig_a, n_new
            d_prev[sub], r_prev[sub], q[sub], est[sub] = d, ratio, qa, est_a
            done[sub[stalled]] = True
        # entries whose bound (not yet their exact spectral radius) exceeds the accepted count
        cand = np.where(~exact & (stiff > n1))[0] if theta is not None else np.zeros(0, dtype=int)
        if cand.size:
            need, _ = eng.stiff_steps(theta, cand, exact_above=n1[cand])
            more = need > n1[cand]
            if more.any():
                sub = cand[more]
                n_new = np.minimum(_round_steps(need[more]), cap)
                phi_a, ld_a = eng.monodromies(sub, n_new)
                eig_a, rho_a = _spectrum(phi_a)
                ratio = n_new / n1[sub]
                with np.errstate(invalid="ignore"):
                    est_a = np.abs(rho[sub] - rho_a) / (ratio ** q[sub] - 1.0)
                rho0[sub] = rho[sub]
                phi[sub], ld[sub], rho[sub], eig[sub], n1[sub] = phi_a, ld_a, rho_a, eig_a, n_new
                est[sub] = np.where(np.isfinite(est_a), est_a, np.inf)
        tol_out = float(tol)
    fin = np.all(np.isfinite(phi), axis=(-2, -1))
    if not fin.all():
        bad = np.where(~fin)[0]
        raise NumericalError(f"non-finite monodromy matrix for {eng.context or 'this system'} (batch entries "
                             f"{bad[:10].tolist()}); method={meth.name}, steps={np.unique(n1[bad]).tolist()}")
    phi = eng.unscale(phi)
    mult = _sorted_by_modulus(eig)  # the accepted matrices' eigenvalues (invariant under the scaling)
    # the trace integral of each entry on a grid of its own steps (so an entry's Liouville residual does not
    # depend on the other entries of its batch), entries with equal grids in one evaluation
    tint = np.empty(B)
    panels = np.clip(n1 // 4, 64, 1024).astype(np.int64)
    for pc in np.unique(panels):
        idx = np.where(panels == pc)[0]
        tint[idx] = eng.trace_integral(idx, int(pc))
    with np.errstate(over="ignore"):
        resid = np.abs(np.expm1(ld - tint))
    rho_max = np.abs(mult[:, 0])
    extra = {}
    if all_multipliers:
        mult, logmod, nfac, unres = _periodic_spectra(eng, n1)
        with np.errstate(over="ignore"):
            extra = dict(multipliers_method="periodic_schur", log_moduli=logmod, schur_factors=nfac,
                         schur_unresolved=unres,
                         moduli_residual=np.abs(np.expm1(logmod.sum(axis=1) - tint)))
    return FloquetResult(monodromy=phi, multipliers=mult, rho_max=rho_max, error_estimate=est,
                         steps_used=n1.astype(np.int64), log_det=ld, trace_integral=tint,
                         liouville_residual=resid, period=eng.period, method=meth.name, tol=tol_out,
                         rho_max_coarse=rho0, **extra)


#: Periodic Schur factors: products of consecutive step maps, at least this many per period (fewer
#: factors cost less; each factor's condition number enters the error of the small multipliers) ...
_SCHUR_MIN_FACTORS = 32
#: ... each factor's condition number at most this where the step count allows (relative error of
#: every multiplier about eps * factors * condition: 64 * 2.2e-16 * 1e4 = 1.4e-10) ...
_SCHUR_MAX_COND = 1e4
#: ... and at most this many factors (the cost of the decomposition is linear in their number).
_SCHUR_MAX_FACTORS = 1024


def periodic_factors(eng, b: int, steps: int):
    """Scaled factors of entry ``b``'s monodromy for the periodic Schur decomposition.

    Runs of ``g`` consecutive step maps (``steps`` steps per period), ``g`` the largest power of two
    dividing ``steps`` that leaves at least :data:`_SCHUR_MIN_FACTORS` factors, halved while a
    factor's 2-norm condition number exceeds :data:`_SCHUR_MAX_COND` and the factors stay at most
    :data:`_SCHUR_MAX_FACTORS`; of the groupings tried, the one with the smallest error bound
    (factors times the largest condition number) is returned.  The balancing similarity of the
    engine is exact and leaves the multipliers unchanged.

    Returns
    -------
    ndarray, shape (steps // g, m, m)
        The factors in time order.
    """
    g = 1
    while steps % (2 * g) == 0 and steps // (2 * g) >= _SCHUR_MIN_FACTORS:
        g *= 2
    best, best_bound = None, np.inf
    while True:
        fac = eng.products(np.array([b]), 0.0, eng.period, int(steps), group=g)[0]
        eng._check(fac, "step map")
        bound = fac.shape[0] * np.linalg.cond(fac).max()
        if bound < best_bound:
            best, best_bound = fac, bound
        if g == 1 or bound <= fac.shape[0] * _SCHUR_MAX_COND or 2 * fac.shape[0] > _SCHUR_MAX_FACTORS:
            return best
        g //= 2


def _periodic_spectra(eng, steps):
    """Multipliers (B, m), log-moduli (B, m) and factor counts (B,) of every entry by the periodic Schur
    decomposition of its step maps at its step count."""
    from .periodic_schur import product_eigvals

    B, m = eng.batch, eng.m
    mult = np.empty((B, m), dtype=complex)
    logmod = np.empty((B, m))
    nfac = np.empty(B, dtype=np.int64)
    unres = np.zeros((B, m), dtype=bool)
    for b in range(B):
        fac = periodic_factors(eng, b, int(steps[b]))
        mult[b], logmod[b], unres[b] = product_eigvals(fac)
        nfac[b] = fac.shape[0]
    return mult, logmod, nfac, unres

def monodromy(P, period: float, steps: int, method: str = "magnus4", trace=None, context: str = "") -> FloquetResult:
    """Monodromy matrix and multipliers of :math:`\\dot x = P(t)x` with a fixed step count.

    The engine of :func:`solve_floquet` with ``steps`` given, for a plain function.

    Parameters
    ----------
    P : callable
        ``P(t)``, ``t`` shape (nt,), returns (nt, B, m, m) (or (nt, m, m) for one system).
    period : float
        :math:`T`, s.
    steps : int
        Magnus steps per period.
    method : str
        A name of :data:`METHODS`.
    trace : callable, optional
        ``trace(t)`` returning (nt, B) values of :math:`\\mathrm{tr}P`; default: the trace of ``P(t)``.
    context : str
        Text naming the case for error messages.
    """
    return solve_floquet(FunctionSystem(P, period, trace), method=method, steps=steps, context=context)


def monodromies_at(system, steps, method: str = "magnus4", context: str = "") -> np.ndarray:
    """Monodromy matrices of the entries of ``system``, entry ``b`` with ``steps[b]`` Magnus steps, no step control.

    The engine's arithmetic (balancing, kernels) at the step counts given, e.g. a
    :class:`FloquetResult`'s ``steps_used``: :mod:`flexstudy.engine.sensitivity` integrates
    its tangent systems with the steps the engine chose for the value.

    Returns
    -------
    ndarray, shape (B, m, m)
    """
    eng = _Engine(system, _method(method), context)
    n = np.broadcast_to(np.asarray(steps, dtype=np.int64), (eng.batch,))
    if np.any(n < 1):
        raise ConfigError(f"`steps` must be whole numbers >= 1; got a minimum of {int(n.min())}")
    phi, _ = eng.monodromies(np.arange(eng.batch), n, False)
    eng._check(phi, "monodromy matrix")
    return eng.unscale(phi)


def required_steps(system, min_steps: int = 16, theta: float = 12.0, method: str = "magnus4",
                   context: str = "") -> np.ndarray:
    """Steps per period for each batch entry so that :math:`h\\,\\max_t\\rho(P(t)) \\le \\theta` (the stiffness rule).

    With this step the fastest decaying component of a step propagator,
    :math:`e^{-h|\\lambda|} \\ge e^{-\\theta}`, is still resolved in double precision, so
    the propagators keep their determinants (the Liouville check holds) and the
    commutator terms of the Magnus exponent stay bounded.  The spectral radius is
    sampled at 64 points per period; the count is at least ``min_steps`` and on
    the engine's step grid (:math:`c\\,2^k`, :math:`c = 8..15`).

    Returns
    -------
    ndarray of int, shape (B,)
    """
    eng = _Engine(system, _method(method), context)
    return _round_steps(np.maximum(int(min_steps), eng.stiff_steps(theta)[0]))


def propagators(system, t0: float, t1: float, intervals: int, substeps: int, method: str = "magnus4",
                context: str = "") -> np.ndarray:
    """Propagators of consecutive output intervals of [t0, t1], ``substeps`` Magnus steps each.

    Used for responses on a time grid (:mod:`flexstudy.response.periodic`): interval ``k``
    maps :math:`x(t_k)` to :math:`x(t_{k+1})`, :math:`t_k = t_0 + k(t_1 - t_0)/\\text{intervals}`.

    Returns
    -------
    ndarray, shape (B, intervals, m, m)
    """
    if int(intervals) != intervals or intervals < 1 or int(substeps) != substeps or substeps < 1:
        raise ConfigError(f"`intervals` and `substeps` must be whole numbers >= 1; got {intervals!r}, {substeps!r}")
    eng = _Engine(system, _method(method), context)
    out = eng.products(np.arange(eng.batch), float(t0), float(t1), int(intervals) * int(substeps),
                       group=int(substeps))
    eng._check(out, "interval propagator")
    return eng.unscale(out)
