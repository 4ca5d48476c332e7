"""Assumed modes of a clamped-free Euler-Bernoulli beam and their modal constants.

The mode shapes are those of eq. (5) of the single-link paper,

.. math::
    X_i(x) = \\cos\\beta_i x - \\cosh\\beta_i x
             + \\sigma_i(\\sinh\\beta_i x - \\sin\\beta_i x),\\qquad
    \\sigma_i = \\frac{\\cos\\beta_i l + \\cosh\\beta_i l}{\\sin\\beta_i l + \\sinh\\beta_i l},

and the constants are those of eqs. (10) and (15): the tip value
:math:`X_i(l)`, :math:`C_i=\\int_0^l X_i\\,dx`, :math:`D_i=\\int_0^l xX_i\\,dx`,
:math:`m_{ij}=\\int_0^l X_iX_j\\,dx` and :math:`k^*_{ij}=\\int_0^l X_i''X_j''\\,dx`
(the T-R paper calls :math:`m_{11}` :math:`n_{11}`).

:func:`modal_constants` rejects modal input that would make the model singular or
meaningless before anything is computed with it: repeated :math:`\\beta_i l`, a modal
mass matrix :math:`m_{ij}` that is not positive definite and, on request, values that
are not roots of :math:`\\cos\\beta\\cosh\\beta=-1`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

__all__ = [
    "clamped_free_roots",
    "ModalConstants",
    "modal_constants",
    "mode_shape",
    "BETA_L_SEPARATION",
    "MASS_EIGENVALUE_RATIO",
    "ROOT_RTOL",
]

_GAUSS_NODES = 200

#: two :math:`\beta_i l` closer than this, relative to the larger, are one mode given twice
#: (dimensionless): the modal mass matrix :math:`m_{ij}` is then singular
BETA_L_SEPARATION = 1e-6
#: smallest accepted ratio of the smallest to the largest eigenvalue of :math:`m_{ij}`
#: (dimensionless); below it the modes are numerically dependent
MASS_EIGENVALUE_RATIO = 1e-10
#: ``check_roots``: largest accepted distance of a :math:`\beta_i l` from a root of
#: :math:`\cos\beta\cosh\beta=-1`, relative to the root (the papers' 1.875 is 5.5e-5 from it)
ROOT_RTOL = 1e-3


def clamped_free_roots(n: int) -> np.ndarray:
    """Return the first ``n`` roots :math:`\\beta_i l` of :math:`\\cos\\beta\\cosh\\beta = -1`.

    Parameters
    ----------
    n : int
        Number of roots, ``n >= 1``.

    Returns
    -------
    ndarray, shape (n,)
        The roots, to machine precision (1.8751040687..., 4.6940911329..., ...).
    """
    if int(n) != n or n < 1:
        raise ConfigError(f"`n` must be a whole number >= 1; got {n!r}")
    from scipy.optimize import brentq  # imported here: scipy.optimize is slow to import

    # cos(b) cosh(b) + 1 = 0  <=>  cos(b) + 1/cosh(b) = 0 (better scaled)
    f = lambda b: np.cos(b) + 1.0 / np.cosh(b)  # noqa: E731
    roots = []
    for i in range(1, int(n) + 1):
        # f changes sign exactly once on ((i - 1) pi, i pi): the i-th root, near (i - 1/2) pi
        lo, hi = (i - 1) * np.pi, i * np.pi
        roots.append(brentq(f, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200))
    return np.array(roots)


def mode_shape(x, beta_l: float, length: float, derivative: int = 0):
    """Evaluate the clamped-free mode shape of eq. (5) or its derivatives.

    Parameters
    ----------
    x : array_like
        Positions along the beam, m.
    beta_l : float
        Dimensionless wave number :math:`\\beta l`.
    length : float
        Beam length :math:`l`, m.
    derivative : {0, 1, 2}
        Order of the derivative with respect to ``x``.

    Returns
    -------
    ndarray
        :math:`X(x)`, :math:`X'(x)` (1/m) or :math:`X''(x)` (1/m^2).
    """
    beta = beta_l / length
    bx = beta * np.asarray(x, dtype=float)
    sigma = (np.cos(beta_l) + np.cosh(beta_l)) / (np.sin(beta_l) + np.sinh(beta_l))
    if derivative == 0:
        return np.cos(bx) - np.cosh(bx) + sigma * (np.sinh(bx) - np.sin(bx))
    if derivative == 1:
        return beta * (-np.sin(bx) - np.sinh(bx) + sigma * (np.cosh(bx) - np.cos(bx)))
    if derivative == 2:
        return beta**2 * (-np.cos(bx) - np.cosh(bx) + sigma * (np.sinh(bx) + np.sin(bx)))
    raise ConfigError(f"`derivative` must be 0, 1 or 2; got {derivative!r}")


@dataclass(frozen=True)
class ModalConstants:
    """Modal constants of N assumed modes (single-link eqs. 10 and 15).

    Attributes
    ----------
    beta_l : ndarray, shape (N,)
        Dimensionless wave numbers used.
    X_tip : ndarray, shape (N,)
        Tip values :math:`X_i(l)`.
    C, D : ndarray, shape (N,)
        :math:`\\int X_i\\,dx` (m) and :math:`\\int xX_i\\,dx` (m^2).
    m : ndarray, shape (N, N)
        :math:`\\int X_iX_j\\,dx` (m).
    k_star : ndarray, shape (N, N)
        :math:`\\int X_i''X_j''\\,dx` (1/m^3).
    length : float
        Beam length, m.
    """

    beta_l: np.ndarray
    X_tip: np.ndarray
    C: np.ndarray
    D: np.ndarray
    m: np.ndarray
    k_star: np.ndarray
    length: float

    @property
    def n_modes(self) -> int:
        return len(self.beta_l)

    def weighted_slope_products(self, weight) -> np.ndarray:
        """Return :math:`\\int_0^l w(x) X_i'(x) X_j'(x)\\,dx` for a weight function ``w``."""
        x, wq = _gauss(self.length)
        d1 = np.array([mode_shape(x, b, self.length, 1) for b in self.beta_l])
        return np.einsum("ik,jk,k->ij", d1, d1, wq * weight(x))


def _gauss(length: float):
    u, w = np.polynomial.legendre.leggauss(_GAUSS_NODES)
    return 0.5 * length * (u + 1.0), 0.5 * length * w


def modal_constants(length: float, n_modes: int = 1, beta_l=None, *, check_roots: bool = False,
                    source: str | None = None, key: str = "beta_l") -> ModalConstants:
    """Compute the modal constants of a clamped-free beam.

    Parameters
    ----------
    length : float
        Beam length :math:`l`, m, > 0.
    n_modes : int
        Number of assumed modes N >= 1.
    beta_l : sequence of float, optional
        Values of :math:`\\beta_i l` to use (both papers used 1.875 for mode 1).
        When omitted, the exact roots of :math:`\\cos\\beta\\cosh\\beta=-1` are used.
    check_roots : bool
        Also require every :math:`\\beta_i l` to lie within a relative :data:`ROOT_RTOL`
        of a root of :math:`\\cos\\beta\\cosh\\beta=-1` (arm-file key ``modes.check_roots``).
    source, key : str, optional
        The file and the key path of ``beta_l`` in it, for messages
        (``"config/arms/a.yaml: modes.beta_l: expected ...; got ..."``); without
        ``source`` the messages name the argument.

    Returns
    -------
    ModalConstants

    Raises
    ------
    ConfigError
        If ``length`` is not positive, ``beta_l`` does not have ``n_modes`` finite positive
        entries, two entries are equal within a relative :data:`BETA_L_SEPARATION`, the modal
        mass matrix :math:`m_{ij}` is not positive definite (smallest / largest eigenvalue
        below :data:`MASS_EIGENVALUE_RATIO`) or, with ``check_roots``, an entry is not close
        to a root.
    """
    if not np.isfinite(length) or length <= 0:
        raise ConfigError(f"`length` must be a finite number > 0 m; got {length!r}")
    where = f"{source}: {key}" if source is not None else f"`{key}`"
    if beta_l is None:
        bl = clamped_free_roots(n_modes)
    else:
        bl = np.asarray(beta_l, dtype=float).ravel()
        if bl.size != n_modes or not np.all(np.isfinite(bl)) or np.any(bl <= 0):
            got = bl.tolist()
            if source is None:
                raise ConfigError(f"`beta_l` must hold {n_modes} finite positive numbers; got {got!r}")
            raise ConfigError(f"{where}: expected {n_modes} finite number(s) > 0; got {got!r}")
        _check_distinct(bl, where)
        if check_roots:
            flag = f"{key.rpartition('.')[0]}.check_roots" if "." in key else "check_roots"
            _check_roots(bl, where, flag)
    x, wq = _gauss(length)
    with np.errstate(over="ignore", invalid="ignore"):  # huge beta_l: reported below, not warned
        X = np.array([mode_shape(x, b, length, 0) for b in bl])
        X2 = np.array([mode_shape(x, b, length, 2) for b in bl])
        X_tip = np.array([float(mode_shape(length, b, length, 0)) for b in bl])
    m = np.einsum("ik,jk,k->ij", X, X, wq)
    _check_mass(m, bl, where)
    return ModalConstants(
        beta_l=bl,
        X_tip=X_tip,
        C=X @ wq,
        D=X @ (wq * x),
        m=m,
        k_star=np.einsum("ik,jk,k->ij", X2, X2, wq),
        length=float(length),
    )


def _check_distinct(bl: np.ndarray, where: str) -> None:
    """Reject entries equal within a relative :data:`BETA_L_SEPARATION` (naming every such pair)."""
    close = np.abs(bl[:, None] - bl[None, :]) <= BETA_L_SEPARATION * np.maximum(bl[:, None], bl[None, :])
    pairs = np.argwhere(np.triu(close, k=1))
    if pairs.size:
        got = "; ".join(f"[{i}] = {float(bl[i])!r} and [{j}] = {float(bl[j])!r}" for i, j in pairs)
        raise ConfigError(
            f"{where}: expected distinct values (relative separation > {BETA_L_SEPARATION:g}; a repeated "
            f"mode makes the modal mass matrix singular); got entries {got}"
        )


def _check_roots(bl: np.ndarray, where: str, flag: str) -> None:
    """Reject entries farther than a relative :data:`ROOT_RTOL` from every root of cos(b) cosh(b) = -1."""
    # the i-th root lies in ((i - 1) pi, i pi): these cover the neighbours of every entry
    roots = clamped_free_roots(int(bl.max() // np.pi) + 2)
    nearest = roots[np.abs(bl[:, None] - roots[None, :]).argmin(axis=1)]
    far = np.flatnonzero(np.abs(bl - nearest) > ROOT_RTOL * nearest)
    if far.size:
        got = "; ".join(f"[{i}] = {float(bl[i])!r} (nearest root {nearest[i]:.10g})" for i in far)
        raise ConfigError(
            f"{where}: expected roots of cos(b) cosh(b) = -1 within a relative {ROOT_RTOL:g} "
            f"({flag} is true); got {got}"
        )


def _check_mass(m: np.ndarray, bl: np.ndarray, where: str) -> None:
    """Reject a modal mass matrix m_ij that is not finite or not positive definite."""
    if not np.all(np.isfinite(m)):
        raise ConfigError(
            f"{where}: expected values whose mode shapes can be evaluated (finite m_ij = int X_i X_j dx); "
            f"got non-finite m_ij for {bl.tolist()!r}"
        )
    ev = np.linalg.eigvalsh(m)
    ratio = ev[0] / np.abs(ev).max()
    if not ratio >= MASS_EIGENVALUE_RATIO:
        raise ConfigError(
            f"{where}: expected values whose modal mass matrix m_ij = int X_i X_j dx is positive definite "
            f"(smallest/largest eigenvalue >= {MASS_EIGENVALUE_RATIO:g}); got smallest/largest eigenvalue "
            f"{ratio:.3g} for {bl.tolist()!r}"
        )
