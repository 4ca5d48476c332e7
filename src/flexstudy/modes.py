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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

__all__ = ["clamped_free_roots", "ModalConstants", "modal_constants", "mode_shape"]

_GAUSS_NODES = 200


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


def modal_constants(length: float, n_modes: int = 1, beta_l=None) -> ModalConstants:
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

    Returns
    -------
    ModalConstants

    Raises
    ------
    ConfigError
        If ``length`` is not positive or ``beta_l`` does not have ``n_modes`` positive entries.
    """
    if not np.isfinite(length) or length <= 0:
        raise ConfigError(f"`length` must be a finite number > 0 m; got {length!r}")
    if beta_l is None:
        bl = clamped_free_roots(n_modes)
    else:
        bl = np.asarray(beta_l, dtype=float).ravel()
        if bl.size != n_modes or not np.all(np.isfinite(bl)) or np.any(bl <= 0):
            raise ConfigError(
                f"`beta_l` must hold {n_modes} finite positive numbers; got {list(np.atleast_1d(beta_l))!r}"
            )
    x, wq = _gauss(length)
    X = np.array([mode_shape(x, b, length, 0) for b in bl])
    X2 = np.array([mode_shape(x, b, length, 2) for b in bl])
    return ModalConstants(
        beta_l=bl,
        X_tip=np.array([float(mode_shape(length, b, length, 0)) for b in bl]),
        C=X @ wq,
        D=X @ (wq * x),
        m=np.einsum("ik,jk,k->ij", X, X, wq),
        k_star=np.einsum("ik,jk,k->ij", X2, X2, wq),
        length=float(length),
    )
