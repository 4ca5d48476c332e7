"""Template of the compiled kernels (see :mod:`flexstudy.engine.kernels`); ``M`` is set per matrix size.

Not imported as it stands: :func:`flexstudy.engine.kernels.kernels` writes a copy with
``M = <m>`` and imports that, so that every loop has a constant trip count.
"""

import math

import numpy as np
from numba import njit

from flexstudy.engine._fma import fma

M = 0  # matrix size: replaced in each generated copy

_THETA = 0.75
_C = np.array([1.0 / math.factorial(k) for k in range(17)])
_S3 = math.sqrt(3.0)
_S15 = math.sqrt(15.0)


# <_mm> this definition is replaced in each generated copy by the same product written out for the
# size (every element of b and of a row of a loaded before any store, so that LLVM's SLP vectorizer
# packs the rows into SIMD registers; see flexstudy.engine.kernels._mm_source): same operations, same order,
# not inlined by Numba (LLVM inlines it)
@njit(cache=True, nogil=True)
def _mm(a, b, out):
    """out = a @ b (square; out may alias neither a nor b)."""
    for i in range(M):
        for j in range(M):
            acc = a[i, 0] * b[0, j]
            for k in range(1, M):
                acc = fma(a[i, k], b[k, j], acc)
            out[i, j] = acc
# </_mm>


# <_assemble> replaced in each generated copy by the same sums written out for the size (the M * M
# partial sums in locals, stored once per node: SIMD like the product; flexstudy.engine.kernels._assemble_source)
@njit(cache=True, nogil=True)
def _assemble(coef, G, e, k, buf):
    """buf[q] = sum_c coef[e, c] G[k, q, c] at every Gauss node q of step k (P of an affine system)."""
    K = coef.shape[1]
    for q in range(G.shape[1]):
        for i in range(M):
            for j in range(M):
                buf[q, i, j] = coef[e, 0] * G[k, q, 0, i, j]
        for c in range(1, K):
            cc = coef[e, c]
            for i in range(M):
                for j in range(M):
                    buf[q, i, j] = fma(cc, G[k, q, c, i, j], buf[q, i, j])
# </_assemble>


@njit(cache=True, nogil=True, inline="always")
def _comm_add(a, b, c, out, t1, t2):
    """out += c * (a @ b - b @ a)."""
    _mm(a, b, t1)
    _mm(b, a, t2)
    for i in range(M):
        for j in range(M):
            out[i, j] += c * (t1[i, j] - t2[i, j])


@njit(cache=True, nogil=True, inline="always")
def _fro(a):
    """Frobenius norm (real or complex)."""
    acc = 0.0
    for i in range(M):
        for j in range(M):
            v = a[i, j]
            acc += v.real * v.real + v.imag * v.imag
    return math.sqrt(acc)


@njit(cache=True, nogil=True, inline="always")
def _expm(a, out, w, logdet):
    """out = exp(a); w scratch of shape (6, M, M) (same dtype as a).

    The number of squarings s follows from :math:`\\alpha = \\max(\\|A^4\\|^{1/4}, \\|A^5\\|^{1/5})`
    (Frobenius norm, :math:`\\|A^5\\| \\le \\|A^4\\|\\|A\\|`; Al-Mohy & Higham 2009, thm 4.2):
    :math:`\\alpha 2^{-s} \\le 0.75` keeps the degree-16 truncation error below unit round-off.

    Returns :math:`\\log|\\det e^a|` when ``logdet`` (else 0): :math:`2^s\\log|\\det T|` of the
    Taylor factor :math:`T \\approx e^{a/2^s}` (LU; T is well conditioned, its singular values lie
    within :math:`e^{\\pm\\|a\\|/2^s}`, a few units at most), the exact determinant of :math:`T^{2^s}` at
    any stiffness, where an LU of the squared result would lose its small singular values.
    """
    nu = _fro(a)
    if not math.isfinite(nu):
        for i in range(M):
            for j in range(M):
                out[i, j] = np.nan
        return np.nan
    a1, a2, a3, a4, p, q = w[0], w[1], w[2], w[3], w[4], w[5]
    # the powers of the unscaled matrix; the scaling 2^-s is exact, so A^k 2^-ks are the powers of A 2^-s
    _mm(a, a, a2)
    _mm(a2, a2, a4)
    n4 = _fro(a4)
    # Al-Mohy & Higham (2009), thm 4.2: the Taylor remainder from degree 17 is bounded with
    # alpha = max(||A^4||^(1/4), ||A^5||^(1/5)) in place of ||A|| (here ||A^5|| <= ||A^4|| ||A||),
    # far smaller than ||A|| for the non-normal step exponents of the stiff loops
    # s: the smallest s >= 0 with min(||A||, max(||A^4||^(1/4), (||A^4|| ||A||)^(1/5))) <= theta 2^s,
    # by comparing powers of r = theta 2^s (no pow or log calls: they cost as much as a product)
    s = 0
    r = _THETA
    fin4 = math.isfinite(n4)
    while nu > r:
        r4 = (r * r) * (r * r)
        if fin4 and n4 <= r4 and n4 * nu <= r4 * r:
            break
        s += 1
        r *= 2.0
    f = math.ldexp(1.0, -s)
    f2 = f * f
    f4 = f2 * f2
    for i in range(M):
        for j in range(M):
            a1[i, j] = a[i, j] * f
            a2[i, j] *= f2
            a4[i, j] *= f4
    _mm(a2, a1, a3)
    c = _C
    # p = c16 A^4 + B_3,  B_j = c_{4j} I + c_{4j+1} A + c_{4j+2} A^2 + c_{4j+3} A^3
    for i in range(M):
        for j in range(M):
            p[i, j] = c[16] * a4[i, j] + (c[13] * a1[i, j] + c[14] * a2[i, j] + c[15] * a3[i, j])
        p[i, i] += c[12]
    for jb in (2, 1, 0):
        _mm(p, a4, q)
        for i in range(M):
            for j in range(M):
                q[i, j] += c[4 * jb + 1] * a1[i, j] + c[4 * jb + 2] * a2[i, j] + c[4 * jb + 3] * a3[i, j]
            q[i, i] += c[4 * jb]
        p, q = q, p
    ld = 0.0
    if logdet:
        ld = _logabsdet(p, q) * math.ldexp(1.0, s)
    for _ in range(s):
        _mm(p, p, q)
        p, q = q, p
    for i in range(M):
        for j in range(M):
            out[i, j] = p[i, j]
    return ld


@njit(cache=True, nogil=True, inline="always")
def _logabsdet(a, lu):
    """log|det a| by LU with partial pivoting (a is not modified); -inf if singular."""
    for i in range(M):
        for j in range(M):
            lu[i, j] = a[i, j]
    acc = 0.0
    prod = 1.0  # product of the pivots' moduli, folded into acc before it could leave [1e-150, 1e150]
    for k in range(M):
        piv = k
        big = abs(lu[k, k])
        for i in range(k + 1, M):
            v = abs(lu[i, k])
            if v > big:
                big, piv = v, i
        if big == 0.0 or not math.isfinite(big):
            return -np.inf if big == 0.0 else np.nan
        if piv != k:
            for j in range(M):
                t = lu[k, j]
                lu[k, j] = lu[piv, j]
                lu[piv, j] = t
        if big > 1e150 or big < 1e-150 or prod > 1e150 or prod < 1e-150:
            acc += math.log(prod)
            prod = 1.0
        prod *= big
        inv = 1.0 / lu[k, k]
        for i in range(k + 1, M):
            f = lu[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, M):
                    lu[i, j] -= f * lu[k, j]
    return acc + math.log(prod)


@njit(cache=True, nogil=True, inline="always")
def _exponent(A, h, method, om, t1, t2, t3):
    """Magnus step exponent from the node values A (nn, M, M) into om."""
    if method == 4:
        a1, a2 = A[0], A[1]
        for i in range(M):
            for j in range(M):
                om[i, j] = 0.5 * h * (a1[i, j] + a2[i, j])
        _comm_add(a2, a1, _S3 * h * h / 12.0, om, t1, t2)
    else:
        a1, a2, a3 = A[0], A[1], A[2]
        # al1 = h a2, al2 = sqrt(15) h / 3 (a3 - a1), al3 = 10 h / 3 (a3 - 2 a2 + a1)
        al1, al2, al3 = t3[0], t3[1], t3[2]
        c1, x, y = t3[3], t3[4], t3[5]
        for i in range(M):
            for j in range(M):
                al1[i, j] = h * a2[i, j]
                al2[i, j] = (_S15 * h / 3.0) * (a3[i, j] - a1[i, j])
                al3[i, j] = (10.0 * h / 3.0) * (a3[i, j] - 2.0 * a2[i, j] + a1[i, j])
                c1[i, j] = 0.0
        _comm_add(al1, al2, 1.0, c1, t1, t2)  # c1 = [al1, al2]
        # c2 = -1/60 [al1, 2 al3 + c1]
        for i in range(M):
            for j in range(M):
                x[i, j] = 2.0 * al3[i, j] + c1[i, j]
                y[i, j] = 0.0
        _comm_add(al1, x, -1.0 / 60.0, y, t1, t2)  # y = c2
        # om = al1 + al3 / 12 + 1/240 [-20 al1 - al3 + c1, al2 + c2]
        for i in range(M):
            for j in range(M):
                om[i, j] = al1[i, j] + al3[i, j] / 12.0
                x[i, j] = -20.0 * al1[i, j] - al3[i, j] + c1[i, j]
                y[i, j] = al2[i, j] + y[i, j]
        _comm_add(x, y, 1.0 / 240.0, om, t1, t2)


@njit(cache=True, nogil=True, inline="always")
def _advance(A, h, method, phi, group_out, k, group, work, logdet):
    """One step: E = exp(Omega(A)), phi <- E phi (reset every ``group`` steps when group > 0); returns log|det E|."""
    om, E, t1, t2 = work[0], work[1], work[2], work[3]
    _exponent(A, h, method, om, t1, t2, work[4:10])
    ld = _expm(om, E, work[10:16], logdet)
    if group > 0 and k % group == 0:
        for i in range(M):
            for j in range(M):
                phi[i, j] = E[i, j]
    else:
        _mm(E, phi, t1)
        for i in range(M):
            for j in range(M):
                phi[i, j] = t1[i, j]
    if group > 0 and (k + 1) % group == 0:
        for i in range(M):
            for j in range(M):
                group_out[(k + 1) // group - 1, i, j] = phi[i, j]
    return ld


@njit(cache=True, nogil=True)
def propagate(coef, G, V, h, method, k0, group, phi, ld, out, logdet):
    """Advance batch entries over a block of L steps (the one entry point of the engine).

    Parameters
    ----------
    coef, G : affine systems, :math:`P = \\sum_c` ``coef[e, c] * G[k, q, c]``: coef (b, K) and the
        pieces G (L, nn, K, M, M) at the Gauss nodes of the block's steps (scaled); with b rows
        in coef.  For a system given by its values, coef has no rows and
    V : (b, L, nn, M, M) the values at the nodes (else a dummy).
    h : step, s.  method : 4 or 6.  k0 : index of the block's first step.
    group : 0 to accumulate the whole product in ``phi`` (b, M, M); else the
        products of runs of ``group`` steps go to ``out`` (b, steps // group, M, M),
        run j = (k0 + local step) // group.
    ld : (b,) running sum of log|det| of the step propagators (when ``logdet``).
    """
    affine = coef.shape[0] > 0
    b = phi.shape[0]
    L, nn = (G.shape[0], G.shape[1]) if affine else (V.shape[1], V.shape[2])
    work = np.empty((16, M, M))
    buf = np.empty((nn, M, M))
    for e in range(b):
        pe = phi[e]
        oe = out[e]
        acc = 0.0
        for k in range(L):
            if affine:
                _assemble(coef, G, e, k, buf)
                A = buf
            else:
                A = V[e, k]
            acc += _advance(A, h, method, pe, oe, k0 + k, group, work, logdet)
        ld[e] += acc


@njit(cache=True, nogil=True)
def expm_many(a, out):
    """out[k] = exp(a[k]) for a stack (n, M, M), real or complex."""
    n = a.shape[0]
    w = np.empty((6, M, M), dtype=a.dtype)
    for k in range(n):
        _expm(a[k], out[k], w, False)


@njit(cache=True, nogil=True)
def observed_order(d1, r1, d2, r2, p, out):
    """Order q with ``d1/d2 = (r1^q - 1)/(1 - r2^-q)`` (the Richardson model of two successive
    differences, step ratios r1 then r2) per entry, clipped to [1, p]; p where undetermined, 1 where
    the differences change sign (not yet asymptotic).  Equal ratios: q = log(d1/d2)/log(r) in closed
    form; otherwise bisection to 1e-3 (the model ratio grows with q)."""
    for i in range(d1.shape[0]):
        a1, a2 = d1[i], d2[i]
        if not (math.isfinite(a1) and math.isfinite(a2) and a2 != 0.0):
            out[i] = p
            continue
        target = abs(a1) / abs(a2)
        if r1[i] == r2[i]:
            est = p
            if target > 0.0:
                qc = math.log(target) / math.log(r1[i])
                if math.isfinite(qc):
                    est = qc
        else:
            a, b = r1[i], r2[i]
            lo, hi = 0.25, p + 2.0
            for _ in range(14):
                mid = 0.5 * (lo + hi)
                if (a ** mid - 1.0) / (1.0 - b ** (-mid)) < target:
                    lo = mid
                else:
                    hi = mid
            est = 0.5 * (lo + hi)
        q = min(max(est, 1.0), p)
        if (a1 > 0.0) != (a2 > 0.0) or a1 == 0.0:
            q = 1.0
        out[i] = q
