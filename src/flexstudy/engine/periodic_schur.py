"""Eigenvalues of a product of matrices without forming the product: the periodic Schur decomposition.

The multipliers of a periodic system are the eigenvalues of the monodromy
:math:`\\Phi(T) = F_{p-1}\\cdots F_1F_0`, a product of step maps.  ``eigvals`` of the
explicit product has a backward error of :math:`\\epsilon\\|\\Phi\\|`: every eigenvalue
below about :math:`10^{-16}|\\rho|_{\\max}` is round-off.  The periodic Schur
decomposition works on the factors instead,

.. math::  Q_{j+1}^H F_j Q_j = T_j, \\qquad j = 0..p-1,\\ Q_p = Q_0,

with every :math:`T_j` upper triangular, so that
:math:`Q_0^H\\Phi Q_0 = T_{p-1}\\cdots T_0` and the eigenvalues are the products of the
diagonal entries, :math:`\\rho_i = \\prod_j (T_j)_{ii}`, taken here as sums of
logarithms (no under- or overflow).  The algorithm is backward stable factor by
factor (each :math:`F_j` is perturbed by :math:`\\epsilon\\|F_j\\|`), so a multiplier's
relative error is about :math:`\\epsilon\\sum_j\\kappa(F_j)` times its condition as an
eigenvalue of the product, however small it is: a product of well-conditioned factors
keeps all its multipliers.

Steps
    1. Periodic Hessenberg reduction, SLICOT ``MB03VD`` (through ``slycot``): orthogonal
       :math:`Q_j` with :math:`F_{p-1}` upper Hessenberg and the other factors upper triangular.
    2. Implicit single-shift periodic QR in complex arithmetic (Bojanczyk, Golub & Van
       Dooren 1992): a Wilkinson shift from the trailing 2x2 block of the product, a
       bulge chased through all factors by Givens rotations, deflation where a
       subdiagonal entry of the Hessenberg factor falls below :math:`\\epsilon` times its norm.
       (SLICOT's ``MB03WD`` takes the eigenvalues of its 2x2 blocks from the explicit
       product of the blocks, with absolute accuracy only: it loses a small complex pair.)

References
----------
A. Bojanczyk, G. Golub, P. Van Dooren, "The periodic Schur decomposition. Algorithms and
applications", Proc. SPIE 1770 (1992) 31-42.
D. Kressner, "Numerical methods and software for general and structured eigenvalue
problems", PhD thesis, TU Berlin (2004), ch. 3.
"""

from __future__ import annotations

import numpy as np

from ..errors import NumericalError

__all__ = ["product_eigvals"]

_EPS = np.finfo(float).eps
#: QR sweeps per eigenvalue of a window before it counts as unresolved (converging windows take 2-4).
_MAX_SWEEPS = 12


def _givens(a: complex, b: complex):
    """(c, s), c real, of the rotation :math:`G = [[c, s], [-\\bar s, c]]` with :math:`G[a, b]^T = [r, 0]^T`
    (a and b scaled first: tiny or huge entries neither under- nor overflow)."""
    scale = max(abs(a), abs(b))
    if scale == 0.0 or not np.isfinite(scale):
        return 1.0, 0.0
    # componentwise: a complex division by a subnormal real overflows
    a, b = complex(a.real / scale, a.imag / scale), complex(b.real / scale, b.imag / scale)
    r = np.hypot(abs(a), abs(b))
    if a == 0:
        return 0.0, np.conj(b) / abs(b)
    return abs(a) / r, (a / abs(a)) * np.conj(b) / r


def _rot_rows(A, i, c, s, lo, hi):
    """``A[i:i+2, lo:hi] <- G A[i:i+2, lo:hi]``."""
    x, y = A[i, lo:hi].copy(), A[i + 1, lo:hi].copy()
    A[i, lo:hi] = c * x + s * y
    A[i + 1, lo:hi] = -np.conj(s) * x + c * y


def _rot_cols(A, i, c, s, lo, hi):
    """``A[lo:hi, i:i+2] <- A[lo:hi, i:i+2] G^H`` (the other side of the similarity)."""
    x, y = A[lo:hi, i].copy(), A[lo:hi, i + 1].copy()
    A[lo:hi, i] = c * x + np.conj(s) * y
    A[lo:hi, i + 1] = -s * x + c * y


def _shift_data(A, lo, hi):
    """The trailing 2x2 block of the window [lo, hi] of the product A[0] A[1] ... A[p-1], scaled to unit
    size, with the log of its scale, and the window's first column (entries lo, lo+1) scaled to unit
    size, with the log of its scale (products of hundreds of factors leave double precision)."""
    k0 = max(lo, hi - 2)
    R = np.eye(hi + 1 - k0, dtype=complex)
    log_r, log_R = 0.0, 0.0
    r = 1.0 + 0j  # (A[1] ... A[p-1])[lo, lo] / exp(log_r)
    for a in A[1:]:
        R = R @ a[k0:hi + 1, k0:hi + 1]
        r = r * a[lo, lo]
        nr = np.abs(R).max()
        if nr > 0:
            R /= nr
            log_R += np.log(nr)
        if abs(r) > 0:
            log_r += np.log(abs(r))
            r /= abs(r)
    H2 = A[0][hi - 1:hi + 1, k0:hi + 1] @ R[:, -2:]
    nh = np.abs(H2).max()
    if nh > 0:
        H2, log_R = H2 / nh, log_R + np.log(nh)
    x = np.array([A[0][lo, lo] * r, A[0][lo + 1, lo] * r])
    nx = np.abs(x).max()
    if nx > 0:
        x, log_r = x / nx, log_r + np.log(nx)
    return H2, log_R, x, log_r


def _sweep(A, lo, hi, exceptional=0.0):
    """One implicit single-shift QR sweep on the window [lo, hi] of A[0] (Hessenberg) A[1] ... (triangular)."""
    p = len(A)
    H2, log_h, x, log_x = _shift_data(A, lo, hi)
    a, b, c, d = H2[0, 0], H2[0, 1], H2[1, 0], H2[1, 1]
    disc = np.sqrt((0.5 * (a - d)) ** 2 + b * c)
    mu1, mu2 = 0.5 * (a + d) + disc, 0.5 * (a + d) - disc
    mu = mu1 if abs(mu1 - d) < abs(mu2 - d) else mu2  # Wilkinson's shift
    if exceptional:
        mu = d + exceptional * abs(c)  # breaks a cycle of the shifted iteration
    # x - mu e_1 in one scaling: the larger of the two scales is 1 (the other term may vanish)
    top = max(log_x, log_h)
    x0 = x[0] * np.exp(log_x - top) - mu * np.exp(log_h - top)
    x1 = x[1] * np.exp(log_x - top)
    n1 = hi + 1
    for k in range(lo, hi):
        if k == lo:
            ck, sk = _givens(x0, x1)
            _rot_rows(A[0], k, ck, sk, lo, n1)
        else:  # the bulge A[0][k+1, k-1] left by the previous column rotation
            ck, sk = _givens(A[0][k, k - 1], A[0][k + 1, k - 1])
            _rot_rows(A[0], k, ck, sk, lo, n1)
            A[0][k + 1, k - 1] = 0.0
        _rot_cols(A[p - 1], k, ck, sk, lo, n1)
        # chase the bulge A[j][k+1, k] from the last factor back to the Hessenberg one
        for j in range(p - 1, 0, -1):
            cj, sj = _givens(A[j][k, k], A[j][k + 1, k])
            _rot_rows(A[j], k, cj, sj, lo, n1)
            A[j][k + 1, k] = 0.0
            _rot_cols(A[j - 1], k, cj, sj, lo, n1)


def _hessenberg(factors: np.ndarray) -> np.ndarray:
    """Periodic Hessenberg form (SLICOT MB03VD) of F_{p-1} ... F_0: returns (p, m, m) complex,
    index 0 the Hessenberg factor (of F_{p-1}), then the triangular factors of F_{p-2}, ..., F_0."""
    from slycot import mb03vd

    p, m, _ = factors.shape
    A = np.asfortranarray(factors[::-1].transpose(1, 2, 0))
    HQ, _ = mb03vd(m, 1, m, A)
    out = np.empty((p, m, m), dtype=complex)
    out[0] = np.triu(HQ[:, :, 0], -1)
    for j in range(1, p):
        out[j] = np.triu(HQ[:, :, j])
    return out


def product_eigvals(factors: np.ndarray, real: bool = True):
    """Eigenvalues of :math:`F_{p-1}\\cdots F_1F_0` from its factors, by the periodic Schur decomposition.

    Parameters
    ----------
    factors : ndarray, shape (p, m, m)
        :math:`F_0, \\dots, F_{p-1}` in the order they act (step maps in time order), real.
    real : bool
        The product is real: eigenvalues whose imaginary part is round-off are made real.

    Returns
    -------
    eigenvalues : ndarray, complex, shape (m,)
        Sorted by decreasing modulus (they may underflow to 0).
    log_moduli : ndarray, shape (m,)
        :math:`\\log|\\rho_i| = \\sum_j\\log|(T_j)_{ii}|`, same order (no underflow).
    unresolved : ndarray of bool, shape (m,)
        Eigenvalues the iteration could not separate (a window that does not split in
        :data:`_MAX_SWEEPS` sweeps per eigenvalue: eigenvalues at the factors' round-off); each gets
        the geometric mean of the window's :math:`|\\det|` as modulus, argument 0.

    Raises
    ------
    NumericalError
        If a factor is not finite.

    Notes
    -----
    A factor that is singular in floating point (a run of step maps of a very stiff loop whose
    smallest singular value is below its round-off) has a diagonal entry below
    :math:`\\epsilon\\|F_j\\|` in its triangular form; it is raised to that bound, a perturbation
    within the backward error.  The multipliers that carry it are then upper bounds, not values
    (multipliers far below the others', e.g. :math:`e^{-10^5}`); the others are unaffected.
    """
    F = np.asarray(factors, dtype=float)
    if F.ndim != 3 or F.shape[1] != F.shape[2] or F.shape[0] < 1:
        raise NumericalError(f"`factors` must have shape (p, m, m); got {F.shape}")
    if not np.isfinite(F).all():
        raise NumericalError("non-finite factor of the product")
    p, m, _ = F.shape
    A = list(_hessenberg(F)) if m > 1 else [f.astype(complex) for f in F[::-1]]
    # a diagonal entry of a triangular factor below its round-off (a numerically singular factor) is set
    # to that round-off, eps |A_j|: a perturbation within the backward error, which lets the QR iteration
    # deflate; the multiplier it carries is then a bound, not a value (the moduli residual shows it)
    for a in A[1:]:
        floor = _EPS * np.abs(a).max()
        d = np.diagonal(a)
        small = np.abs(d) < floor
        if small.any():
            idx = np.flatnonzero(small)
            a[idx, idx] = np.where(d[idx] == 0, floor, d[idx] / np.maximum(np.abs(d[idx]), 1e-300) * floor)
    hi, sweeps = m - 1, 0
    unresolved = np.zeros(m, dtype=bool)
    while hi > 0:
        # deflation: a negligible subdiagonal entry of the Hessenberg factor splits the window
        nrm = np.abs(A[0][: hi + 1, : hi + 1]).max()
        lo = hi
        while lo > 0 and abs(A[0][lo, lo - 1]) > _EPS * nrm:
            lo -= 1
        if lo > 0:
            A[0][lo, lo - 1] = 0.0
        if lo == hi:
            hi, sweeps = hi - 1, 0
            continue
        sweeps += 1
        if sweeps > _MAX_SWEEPS * (hi + 1 - lo):
            # a window that does not split: its eigenvalues are round-off in the factors (the stiff
            # loops' multipliers far below the others', each factor's small singular values at its
            # round-off); only their product is known, |det| of the window, shared out equally
            unresolved[lo:hi + 1] = True
            hi, sweeps = lo - 1, 0
            continue
        _sweep(A, lo, hi, 0.75 if sweeps % 11 == 0 else 0.0)
    diag = np.array([np.diagonal(a) for a in A])  # (p, m)
    with np.errstate(divide="ignore"):  # a numerically singular factor: log-modulus -inf, multiplier 0
        logmod = np.log(np.abs(diag)).sum(axis=0)
    phase = np.angle(diag).sum(axis=0)
    if unresolved.any():
        # windows: runs of unresolved indices split where the Hessenberg factor has a zero subdiagonal
        idx = np.flatnonzero(unresolved)
        starts = [i for i in idx if i == 0 or not unresolved[i - 1] or A[0][i, i - 1] == 0]
        for lo in starts:
            hi = lo
            while hi + 1 < m and unresolved[hi + 1] and A[0][hi + 1, hi] != 0:
                hi += 1
            w = slice(lo, hi + 1)
            total = np.linalg.slogdet(A[0][w, w])[1] + sum(np.log(np.abs(np.diagonal(a)[w])).sum() for a in A[1:])
            logmod[w] = total / (hi + 1 - lo)
            phase[w] = 0.0
    arg = np.angle(np.exp(1j * phase))
    if real:
        # a real eigenvalue's phase is round-off away from 0 or pi (p rotations of eps each)
        tol = 1e3 * _EPS * np.sqrt(p) * 8
        near0, nearpi = np.abs(arg) < tol, np.abs(np.abs(arg) - np.pi) < tol
        arg = np.where(near0, 0.0, np.where(nearpi, np.pi, arg))
    with np.errstate(under="ignore"):
        eig = np.exp(logmod) * np.exp(1j * arg)
    eig = np.where(np.abs(arg) == np.pi, -np.exp(logmod) + 0j, eig)
    eig = np.where(arg == 0.0, np.exp(logmod) + 0j, eig)
    order = np.argsort(-logmod, kind="stable")
    return eig[order], logmod[order], unresolved[order]
