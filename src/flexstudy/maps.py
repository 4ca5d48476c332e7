"""Where in the gain plane is the arm stable?  Stability maps and Floquet sweeps over Omega.

:func:`stability_map`
    :math:`|\\rho|_{\\max}` of the closed loop on a grid of two gains (the
    other gains fixed, e.g. at their designed values), as a tidy table.
:func:`omega_sweep`
    :math:`|\\rho|_{\\max}` of the uncontrolled and of designed closed loops
    versus the excitation frequency :math:`\\Omega` (the parametric-resonance
    tongues of the uncontrolled arm).

The sweep calls :func:`flexstudy.stability.floquet` once per :math:`\\Omega`
with the controllers as the batch.  A map has far more gain sets (a 120 x 120
grid is 14 400 monodromies of 512-1024 Magnus steps each), so by default it
uses a faster evaluation of the *same* scheme as the engine of
:mod:`flexstudy.floquet` (same Magnus method, same step count per gain set,
chosen by the same rule as :func:`flexstudy.floquet.required_steps`, same
Liouville diagnostic); only the arithmetic is organised differently:

* the parts of :math:`P(t)` that do not depend on the mapped gains
  (:math:`M_L^{-1}`, :math:`C_L`, :math:`K_L` and the fixed gains at the
  Magnus nodes, and the trace integral of each) are computed once per map and
  step count; :math:`P(t)` of a batch of gain sets is then one batched product
  of the gain values with the cached stack :math:`[P_0, \\partial P/\\partial g_x,
  \\partial P/\\partial g_y]` (the closed loop is affine in the gains);
* the system is scaled by a fixed diagonal similarity :math:`D` of powers of
  two (LAPACK ``gebal`` balancing of a representative :math:`|P|`), which is
  exact in floating point, leaves the multipliers and determinants unchanged
  and lowers the norm of the step exponents by two to three orders of
  magnitude (the modal and joint coordinates have very different scales:
  1-norms ~2600 become ~12 for the single-link arm at :math:`\\Omega = 2\\pi`);
* the step exponentials are taken by a degree-16 Taylor polynomial
  (Paterson-Stockmeyer: six matrix products) with scaling and squaring per
  matrix, truncation error below unit round-off, instead of the Pade(13)
  approximant with its linear solve;
* the gain sets are processed in small chunks (32 for 4 states, 14 for 6) and
  the period in aligned blocks of 64 steps, so the working arrays stay in the
  processor cache (memory ~200 MB whatever the grid); the product tree is
  that of :func:`flexstudy.floquet.tree_product` and the Liouville residual
  uses the determinant of every step propagator, as the engine does.

Against an extended-precision (80-bit) evaluation of the same Magnus product
the fast path is accurate to ~1e-13 in :math:`|\\rho|_{\\max}`, the default engine
to ~1e-10 (its Pade squarings of the unbalanced exponents lose digits); the
two agree to ~1e-10, below the step-discretization error of the scheme (~1e-9).

``engine="default"`` evaluates the map with :func:`flexstudy.stability.floquet`
instead, in chunks sized to ``max_bytes`` (:func:`chunk_size`; the step stacks
are (steps, B, m, m), peak memory ~550 MB with the default budget); the test
suite checks that both engines agree.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping

import numpy as np
import pandas as pd

from .errors import ConfigError, NumericalError
from .floquet import METHODS, _trace_integral, magnus_propagators, tree_product
from .stability import floquet

__all__ = ["stability_map", "omega_sweep", "chunk_size", "DEFAULT_MAX_BYTES"]

log = logging.getLogger(__name__)

#: Default memory budget of the step stacks of one chunk of the default engine, bytes.
DEFAULT_MAX_BYTES = 512 * 2**20

#: Live stacks of shape (steps, B, m, m) at the peak of a chunk (nodes, exponents, Taylor powers).
_LIVE_STACKS = 12

#: Magnus steps per block of the fast engine (a power of 2; the engine's step counts are multiples of 64).
_BLOCK = 64

#: Bytes of one (block steps, B, m, m) stack of the fast engine: an eighth of a per-core L2 cache.
_CACHE_BYTES = 2**18

#: Samples per period of the step-count rule (as :func:`flexstudy.floquet.required_steps`).
_SAMPLES = 64

# Taylor polynomial of degree 16: its truncation error sum_{k>16} v^k/k! is below
# 2^-53 * exp(-v) <= 2^-53 * ||e^A||_F for ||A||_F = v <= 0.75 (4.7e-17 at v = 0.75)
_TAYLOR_THETA = 0.75
_TAYLOR_C = np.array([1.0 / math.factorial(k) for k in range(17)])
_TAYLOR_PS = np.array([[_TAYLOR_C[4 * j + i] for i in (1, 2, 3)] for j in range(4)])


class _Workspace:
    """Reusable scratch arrays by name and shape (fresh large arrays cost page faults on every call)."""

    def __init__(self):
        self._bufs = {}

    def get(self, name: str, shape: tuple) -> np.ndarray:
        buf = self._bufs.get(name)
        if buf is None or buf.shape != shape:
            buf = self._bufs[name] = np.empty(shape)
        return buf


def _expm_taylor(a: np.ndarray, work: _Workspace | None = None) -> np.ndarray:
    """Exponentials of a stack of real matrices ``a`` (..., m, m); returns a new array.

    Degree-16 Taylor polynomial evaluated by Paterson-Stockmeyer with
    :math:`A^2, A^3, A^4` (six products), after scaling each matrix by
    :math:`2^{-s}` (exact) so that its Frobenius norm is at most 0.75, then
    :math:`s` squarings (the matrices are sorted by :math:`s`, so that every
    squaring acts on a contiguous tail of the stack).  For
    :math:`\\|A\\|_F = \\nu \\le 0.75` the truncation error
    :math:`\\sum_{k>16}\\nu^k/k!` is below :math:`2^{-53}e^{-\\nu} \\le 2^{-53}\\|e^A\\|_F`.
    The result of a matrix does not depend on the other matrices of the stack.
    """
    work = work or _Workspace()
    shape = a.shape
    m = shape[-1]
    a = np.asarray(a, dtype=float).reshape(-1, m, m)
    n = a.shape[0]
    nu = np.sqrt(np.einsum("nij,nij->n", a, a))
    with np.errstate(divide="ignore"):
        s = np.maximum(0, np.ceil(np.log2(nu / _TAYLOR_THETA))).astype(int)
    smax = int(s.max()) if n else 0
    pw = work.get("pw", (3, n, m, m))  # A, A^2, A^3 (sorted by s)
    if smax:
        order = np.argsort(s, kind="stable")
        s = s[order]
        np.take(a, order, axis=0, out=pw[0])
        pw[0] *= np.ldexp(1.0, -s)[:, None, None]
    else:
        pw[0] = a
    a1 = pw[0]
    np.matmul(a1, a1, out=pw[1])
    np.matmul(pw[1], a1, out=pw[2])
    a4 = np.matmul(pw[1], pw[1], out=work.get("a4", (n, m, m)))
    # the four Paterson-Stockmeyer blocks sum_i c_{4j+i} A^i (i = 1..3) in one small matrix product
    blocks = work.get("blocks", (4, n, m, m))
    np.matmul(_TAYLOR_PS, pw.reshape(3, -1), out=blocks.reshape(4, -1))
    np.einsum("jnii->jni", blocks)[...] += _TAYLOR_C[0:16:4][:, None, None]
    p = np.multiply(a4, _TAYLOR_C[16], out=work.get("p", (n, m, m)))
    p += blocks[3]
    q = work.get("q", (n, m, m))
    for j in (2, 1, 0):
        np.matmul(p, a4, out=q)
        q += blocks[j]
        p, q = q, p
    out = np.empty((n, m, m))
    if not smax:
        out[...] = p
        return out.reshape(shape)
    first = np.searchsorted(s, np.arange(1, smax + 1), side="left")  # first matrix needing j+1 squarings
    for j in range(smax):
        tail = slice(int(first[j]), n)
        np.matmul(p[tail], p[tail], out=q[tail])
        p[tail] = q[tail]
    out[order] = p
    return out.reshape(shape)


def _balance(r: np.ndarray) -> np.ndarray:
    """Powers of two :math:`d` such that :math:`D^{-1} R D` is balanced (LAPACK gebal, no permutation)."""
    from scipy.linalg import matrix_balance

    _, (d, _) = matrix_balance(r, permute=False, separate=True)
    d = np.asarray(d, dtype=float)
    d = np.where(np.isfinite(d) & (d > 0), d, 1.0)
    return np.ldexp(1.0, np.round(np.log2(d)).astype(int))  # exactly powers of two


def chunk_size(steps: int, m: int, max_bytes: int = DEFAULT_MAX_BYTES) -> int:
    """Gain sets per batch so that the step stacks of one batch fit in ``max_bytes``.

    Parameters
    ----------
    steps : int
        Magnus steps per period.
    m : int
        State dimension :math:`2n`.
    max_bytes : int
        Budget for the ~12 live float64 stacks of shape (steps, B, m, m).

    Returns
    -------
    int
        At least 1.
    """
    per_entry = _LIVE_STACKS * int(steps) * m * m * 8
    return max(1, int(max_bytes) // per_entry)


class _GridFloquet:
    """Floquet multipliers of one arm at one Omega for many values of a few gains.

    The closed loop is affine in the gains, :math:`P = P_0(t) + \\sum_v g_v G_v(t)`,
    with :math:`P_0` holding the fixed gains and :math:`G_v = \\partial P/\\partial g_v`;
    the stack :math:`[P_0, G_1, \\dots]` (scaled by the balancing similarity) is
    cached per time grid, so :math:`P` of a batch of gain sets is one batched
    matrix product.
    """

    def __init__(self, arm, omega: float, base_gains: Mapping, varying, g_max, method: str):
        if method not in METHODS:
            raise ConfigError(f"`method` must be one of {sorted(METHODS)}; got {method!r}")
        self.arm, self.omega, self.method = arm, float(omega), method
        self.period = 2.0 * np.pi / self.omega
        self.varying = list(varying)
        n = arm.n
        self.n, self.m = n, 2 * n
        names = arm.gain_names
        kp0, kd0 = arm.gain_matrices({g: float(base_gains.get(g, 0.0)) for g in names})
        self._kp0, self._kd0 = kp0[0], kd0[0]
        self._units = []
        for v in self.varying:
            kp_u, kd_u = arm.gain_matrices({g: 1.0 if g == v else 0.0 for g in names})
            self._units.append((kp_u[0], kd_u[0]))
        self._grids = {}
        self._work = _Workspace()
        self._scale = np.ones((self.m, self.m))
        # balancing from |P| at the sample times, for the fixed gains and for the largest mapped gains
        ts = (np.arange(_SAMPLES) + 0.5) * self.period / _SAMPLES
        raw = self._pieces(ts)
        gz = np.zeros((1, len(self.varying)))
        gm = np.asarray(g_max, dtype=float).reshape(1, -1)
        r = np.abs(self._assemble(raw, gz)).max(axis=(0, 1)) + np.abs(self._assemble(raw, gm)).max(axis=(0, 1))
        self.d = _balance(r)
        self._scale = self.d[None, :] / self.d[:, None]  # (D^-1 P D)_ij = P_ij d_j / d_i, exact (powers of 2)
        self._samples = self._pieces(ts)

    # -- cached pieces ---------------------------------------------------------
    def _pieces(self, t):
        """Scaled :math:`[P_0, G_1, ..., G_V]` at times ``t``: (nt, V+1, m*m)."""
        M, C, K, _ = self.arm.linear_matrices(t, self.omega)
        minv = np.linalg.inv(M)
        n, m = self.n, self.m
        out = np.zeros((minv.shape[0], len(self.varying) + 1, m, m))
        out[:, 0, np.arange(n), n + np.arange(n)] = 1.0
        out[:, 0, n:, :n] = -minv @ (K + self._kp0)
        out[:, 0, n:, n:] = -minv @ (C + self._kd0)
        for v, (kp_u, kd_u) in enumerate(self._units):
            out[:, v + 1, n:, :n] = -(minv @ kp_u)
            out[:, v + 1, n:, n:] = -(minv @ kd_u)
        out *= self._scale
        return out.reshape(out.shape[0], out.shape[1], m * m)

    def _grid(self, steps: int):
        """Pieces at the Magnus nodes of ``steps`` uniform steps, and the trace integral of every piece."""
        if steps not in self._grids:
            nodes, _ = METHODS[self.method]
            h = self.period / steps
            starts = 0.0 + h * np.arange(steps)  # the grid of magnus_propagators
            tt = (starts[:, None] + h * nodes[None, :]).ravel()
            pieces = self._pieces(tt)
            diag = np.arange(self.m) * (self.m + 1)
            # the engine's quadrature of tr P (the similarity leaves the diagonal unchanged)
            tint = _trace_integral(lambda t: self._pieces(t)[:, :, diag].sum(axis=-1), self.period,
                                   max(steps // 4, 64))
            self._grids[steps] = (pieces, np.asarray(tint))
        return self._grids[steps]

    def _assemble(self, pieces, g):
        """Scaled :math:`P` for gain values ``g`` (B, V) at the times of ``pieces``: (nt, B, m, m)."""
        g = np.asarray(g, dtype=float)
        coef = np.concatenate([np.ones((g.shape[0], 1)), g], axis=1)
        return np.matmul(coef[None], pieces).reshape(pieces.shape[0], g.shape[0], self.m, self.m)

    # -- the engine's rules ------------------------------------------------------
    def required_steps(self, g, min_steps: int, theta: float) -> np.ndarray:
        """Steps per gain set by the rule of :func:`flexstudy.floquet.required_steps`.

        The spectral radius is first bounded by the infinity norm of the scaled
        :math:`P` (an upper bound); eigenvalues are computed only where the bound
        could require more than ``min_steps``.
        """
        ps = self._assemble(self._samples, g)
        if not np.all(np.isfinite(ps)):
            raise NumericalError(f"non-finite state matrix P(t) for {self._context(g)}: cannot choose the step count")
        bound = np.abs(ps).sum(axis=-1).max(axis=-1).max(axis=0) * (1.0 + 1e-12)
        need = np.ceil(self.period * bound / theta)
        rad = np.zeros(len(need))
        check = need > min_steps
        if check.any():
            unscaled = ps[:, check] / self._scale
            rad[check] = np.abs(np.linalg.eigvals(unscaled)).max(axis=(0, 2))
        need = np.where(check, np.ceil(self.period * rad / theta), 0.0)
        steps = np.maximum(int(min_steps), need)
        return (np.ceil(steps / 64.0) * 64).astype(int)

    def _context(self, g):
        g = np.asarray(g)
        shown = {v: np.round(g[:3, i], 6).tolist() for i, v in enumerate(self.varying)}
        return f"arm '{self.arm.name}' at Omega = {self.omega:.6g} rad/s with gains {shown}{' ...' if len(g) > 3 else ''}"

    def solve(self, g, steps: int):
        """:math:`|\\rho|_{\\max}` and Liouville residual of gain sets ``g`` (B, V), all with ``steps`` steps.

        The period is processed in blocks of 64 steps (aligned, so the product
        tree is that of :func:`flexstudy.floquet.tree_product` over all steps)
        to keep the working arrays in the processor cache.
        """
        steps = int(steps)
        pieces, tint = self._grid(steps)
        g = np.asarray(g, dtype=float)
        b = g.shape[0]
        nn = len(METHODS[self.method][0])
        blk = _BLOCK if steps % _BLOCK == 0 else steps
        h = self.period / steps
        context = self._context(g)
        prods = np.empty((steps // blk, b, self.m, self.m))
        log_det = np.zeros(b)
        for k in range(steps // blk):
            a = self._assemble(pieces[k * blk * nn:(k + 1) * blk * nn], g)
            # [0, blk h] with blk steps has the step h of the full grid exactly (blk is a power of 2)
            om = magnus_propagators(lambda t, a=a: a, 0.0, blk * h, blk, self.method, context=context)
            e = _expm_taylor(om, self._work)
            log_det += np.linalg.slogdet(e)[1].sum(axis=0)
            prods[k] = tree_product(e)
        phi = tree_product(prods)
        if not np.all(np.isfinite(phi)):
            bad = np.where(~np.all(np.isfinite(phi), axis=(-2, -1)))[0]
            raise NumericalError(f"non-finite monodromy matrix for {context} (batch entries {bad.tolist()}); "
                                 f"method={self.method}, steps={steps}")
        rho = np.abs(np.linalg.eigvals(phi)).max(axis=-1)
        trace_int = tint[0] + g @ tint[1:]
        resid = np.abs(np.expm1(log_det - trace_int))
        return rho, resid


def _grid_values(values, name):
    v = np.asarray(values, dtype=float).ravel()
    if v.size < 1 or not np.all(np.isfinite(v)):
        raise ConfigError(f"`{name}` must be a non-empty array of finite gain values; got {values!r}")
    return v


def stability_map(arm, omega: float, base_gains: Mapping | None, x: str, y: str, x_values, y_values,
                  chunk: int | None = None, *, engine: str = "fast", steps: int | None = None,
                  method: str | None = None, max_bytes: int = DEFAULT_MAX_BYTES,
                  logger: logging.Logger | None = None) -> pd.DataFrame:
    """:math:`|\\rho|_{\\max}` of the closed loop on a grid of two gains.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega`, rad/s.
    base_gains : mapping or None
        ``{gain: float}`` values of the gains that are not mapped (e.g. the
        designed ``kp2``, ``kd2`` of the T-R arm); gains missing here are 0.
        Entries for ``x`` and ``y`` are ignored.
    x, y : str
        The two mapped gains (names of ``arm.gain_names``), e.g. ``"kp1"``, ``"kd1"``.
    x_values, y_values : array_like
        Grid values of ``x`` and ``y`` (SI units, e.g. N m/rad and N m s/rad).
    chunk : int, optional
        Gain sets per batched Floquet call.  Default: 32 (4 states) or 14 (6
        states) for the fast engine (cache-sized), :func:`chunk_size` of
        ``max_bytes`` for the default engine.  The results do not depend on it
        (to round-off).
    engine : {"fast", "default"}
        ``"fast"``: the cached, balanced evaluation of this module (see the
        module notes); ``"default"``: :func:`flexstudy.stability.floquet`.
    steps : int, optional
        Fixed Magnus steps per period for every gain set (default: the arm's
        ``numerics`` rule, as the engine).
    method : {"magnus4", "magnus6"}, optional
        Default: ``arm.numerics["method"]``.
    max_bytes : int
        Memory budget of the step stacks of one chunk of the default engine.
    logger : logging.Logger, optional
        Receives one progress line per chunk group.

    Returns
    -------
    DataFrame
        One row per grid point (``x`` varying fastest): the columns ``x`` and
        ``y`` (gain values), the fixed gains, ``rho_max`` (–),
        ``liouville_residual`` (–) and ``steps`` (Magnus steps per period).
        ``df.attrs`` holds ``omega``, ``engine``, ``method``, ``seconds``
        (wall time), ``cpu_seconds`` (process CPU time) and ``chunk`` (largest batch used).

    Raises
    ------
    ConfigError
        For unknown gain names, ``x == y``, empty or non-finite grids, an unknown engine.
    NumericalError
        If a state matrix or monodromy matrix is not finite.
    """
    logger = logger or log
    names = list(arm.gain_names)
    for g in (x, y):
        if g not in names:
            raise ConfigError(f"mapped gain {g!r} is not a gain of arm '{arm.name}' {names}")
    if x == y:
        raise ConfigError(f"the two mapped gains must differ; got x = y = {x!r}")
    if engine not in ("fast", "default"):
        raise ConfigError(f"`engine` must be 'fast' or 'default'; got {engine!r}")
    if not np.isfinite(omega) or omega <= 0:
        raise ConfigError(f"`omega` must be a finite number > 0 rad/s; got {omega!r}")
    if chunk is not None and (int(chunk) != chunk or chunk < 1):
        raise ConfigError(f"`chunk` must be a whole number >= 1; got {chunk!r}")
    base = {g: float((base_gains or {}).get(g, 0.0)) for g in names if g not in (x, y)}
    extra = [g for g in (base_gains or {}) if g not in names]
    if extra:
        raise ConfigError(f"base gains {extra} are not gains of arm '{arm.name}' {names}")
    xv, yv = _grid_values(x_values, "x_values"), _grid_values(y_values, "y_values")
    gx, gy = np.meshgrid(xv, yv, indexing="xy")
    g = np.stack([gx.ravel(), gy.ravel()], axis=-1)  # (N, 2), x fastest
    npts = g.shape[0]
    num = arm.numerics
    method = method or num["method"]
    m = 2 * arm.n
    rho = np.empty(npts)
    resid = np.empty(npts)
    t0, c0 = time.perf_counter(), time.process_time()
    used_chunk = 0
    if engine == "fast":
        eng = _GridFloquet(arm, omega, base, [x, y], np.abs(g).max(axis=0), method)
        size = int(chunk or max(1, _CACHE_BYTES // (_BLOCK * m * m * 8)))
        if steps:
            per = np.full(npts, int(steps))
        else:
            per = np.concatenate([eng.required_steps(g[i:i + size], num["min_steps"], num["stiffness_theta"])
                                  for i in range(0, npts, size)])
        for n_steps in np.unique(per):
            idx = np.where(per == n_steps)[0]
            used_chunk = max(used_chunk, min(size, idx.size))
            for i in range(0, idx.size, size):
                sel = idx[i:i + size]
                rho[sel], resid[sel] = eng.solve(g[sel], int(n_steps))
            logger.info("stability map at Omega = %.6g rad/s: %d gain sets with %d steps (chunks of %d)",
                        omega, idx.size, n_steps, size)
    else:
        per = np.empty(npts, dtype=int)
        size = int(chunk or chunk_size(max(num["min_steps"], steps or 0), m, max_bytes))
        used_chunk = min(size, npts)
        for i in range(0, npts, size):
            sl = slice(i, i + size)
            gains = {x: g[sl, 0], y: g[sl, 1]}
            gains.update({k: np.full(g[sl].shape[0], v) for k, v in base.items()})
            r = floquet(arm, omega, gains, steps=steps, method=method)
            rho[sl], resid[sl] = r.rho_max, r.liouville_residual
            per[sl] = getattr(r, "steps_used", np.full(g[sl].shape[0], r.steps))
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    cols = {x: g[:, 0], y: g[:, 1]}
    cols.update({k: np.full(npts, v) for k, v in base.items()})
    cols.update(rho_max=rho, liouville_residual=resid, steps=per.astype(np.int64))
    df = pd.DataFrame(cols)
    df.attrs.update(omega=float(omega), engine=engine, method=method, seconds=seconds, cpu_seconds=cpu,
                    chunk=int(used_chunk))
    logger.info("stability map at Omega = %.6g rad/s: %d x %d points in %.2f s wall, %.2f s CPU (%s engine)",
                omega, xv.size, yv.size, seconds, cpu, engine)
    return df


def _controllers(gains) -> list:
    """Normalise the ``gains`` argument of :func:`omega_sweep` to [(controller, case, gains or None)]."""
    if gains is None:
        return []
    if not isinstance(gains, Mapping):
        raise ConfigError(f"`gains` must be a mapping of gains or of cases to gains; got {type(gains).__name__}")
    if gains and all(isinstance(v, Mapping) or v is None for v in gains.values()):
        return [("designed" if v is not None else "none", str(k), v) for k, v in gains.items()]
    return [("designed", None, gains)]


def omega_sweep(arm, omegas, gains=None, uncontrolled: bool = True, *, steps: int | None = None,
                method: str | None = None, logger: logging.Logger | None = None) -> pd.DataFrame:
    """:math:`|\\rho|_{\\max}` versus :math:`\\Omega` for the uncontrolled and designed closed loops.

    One :func:`flexstudy.stability.floquet` call per :math:`\\Omega`, the
    controllers forming the batch, so every value equals
    :func:`flexstudy.rho_max` of that controller at that :math:`\\Omega`.

    Parameters
    ----------
    arm : ArmModel
    omegas : array_like
        Excitation frequencies, rad/s (> 0).
    gains : mapping, optional
        Either one gain set ``{"kp1": float, ...}`` (controller ``"designed"``)
        or ``{case: gain set}`` (one ``"designed"`` controller per case, e.g.
        the designed gains of every Omega case of a study).
    uncontrolled : bool
        Include the uncontrolled arm (all gains zero, controller ``"none"``).
    steps, method : optional
        Passed to :func:`flexstudy.stability.floquet`.
    logger : logging.Logger, optional

    Returns
    -------
    DataFrame
        omega (rad/s), omega_over_pi (–), controller (``"none"``/``"designed"``),
        case (the case of the designed gains, null for ``"none"`` or a single
        gain set), the gains, rho_max (–), liouville_residual (–), steps.

    Raises
    ------
    ConfigError
        For an empty or non-positive ``omegas``, no controller at all, or unknown gains.
    """
    logger = logger or log
    om = np.asarray(omegas, dtype=float).ravel()
    if om.size < 1 or not np.all(np.isfinite(om)) or np.any(om <= 0):
        raise ConfigError(f"`omegas` must be a non-empty array of finite frequencies > 0 rad/s; got {omegas!r}")
    names = list(arm.gain_names)
    ctrl = ([("none", None, None)] if uncontrolled else []) + _controllers(gains)
    if not ctrl:
        raise ConfigError("omega_sweep needs at least one controller (uncontrolled=True or some gains)")
    table = np.zeros((len(ctrl), len(names)))
    for i, (_, case, gs) in enumerate(ctrl):
        if gs is None:
            continue
        missing = [g for g in names if g not in gs]
        extra = [g for g in gs if g not in names]
        if missing or extra:
            raise ConfigError(f"controller {case or 'designed'!r}: gains must be exactly {names}; "
                              f"missing {missing}, unexpected {extra}")
        table[i] = [float(gs[g]) for g in names]
    batch = {g: table[:, j] for j, g in enumerate(names)}
    t0 = time.perf_counter()
    frames = []
    for w in om:
        r = floquet(arm, float(w), batch, steps=steps, method=method)
        per = getattr(r, "steps_used", np.full(len(ctrl), r.steps))
        f = pd.DataFrame({
            "omega": float(w),
            "omega_over_pi": float(w) / np.pi,
            "controller": [c[0] for c in ctrl],
            "case": pd.array([c[1] for c in ctrl], dtype="string"),
        })
        for j, g in enumerate(names):
            f[g] = table[:, j]
        f["rho_max"] = r.rho_max
        f["liouville_residual"] = r.liouville_residual
        f["steps"] = np.asarray(per, dtype=np.int64)
        frames.append(f)
    df = pd.concat(frames, ignore_index=True)
    df.attrs.update(seconds=time.perf_counter() - t0)
    logger.info("omega sweep: %d frequencies x %d controllers in %.2f s", om.size, len(ctrl), df.attrs["seconds"])
    return df
