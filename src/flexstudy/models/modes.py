"""Assumed modes of a clamped Euler-Bernoulli beam (free or loaded tip) and their modal constants.

The mode shapes are those of eq. (5) of the single-link paper,

.. math::
    X_i(x) = \\cos\\beta_i x - \\cosh\\beta_i x
             + \\sigma_i(\\sinh\\beta_i x - \\sin\\beta_i x),\\qquad
    \\sigma_i = \\frac{\\cos\\beta_i l + \\cosh\\beta_i l}{\\sin\\beta_i l + \\sinh\\beta_i l},

and the constants are those of eqs. (10) and (15): the tip value
:math:`X_i(l)`, :math:`C_i=\\int_0^l X_i\\,dx`, :math:`D_i=\\int_0^l xX_i\\,dx`,
:math:`m_{ij}=\\int_0^l X_iX_j\\,dx` and :math:`k^*_{ij}=\\int_0^l X_i''X_j''\\,dx`
(the T-R paper calls :math:`m_{11}` :math:`n_{11}`).

Two families of shapes (arm-file key ``modes.shape``, registry :data:`MODE_SHAPES`):

``clamped_free`` (the default, the papers' choice)
    :math:`\\beta_i l` the roots of :math:`\\cos\\beta\\cosh\\beta=-1` (or the values given),
    :math:`\\sigma_i` as above.
``loaded``
    the eigenfunctions of the beam clamped at :math:`x=0` that carries at :math:`x=l` a rigid
    load (:class:`TipLoad`) of mass :math:`m_t`, first moment :math:`s_t` (about the tip, along
    the beam's axis) and rotary inertia :math:`J_t` (about the tip).  They have the form of
    eq. (5), with :math:`\\sigma_i` from the tip conditions (:func:`loaded_sigma`)
    :math:`EI\\,X''(l) = \\omega^2(s_tX(l) + J_tX'(l))` and
    :math:`-EI\\,X'''(l) = \\omega^2(m_tX(l) + s_tX'(l))`, and :math:`b_i = \\beta_i l` the
    roots of (:func:`loaded_frequency_equation`; :math:`a = m_t/\\mu l`, :math:`s = s_t/\\mu l^2`,
    :math:`j = J_t/\\mu l^3`, :math:`\\omega_i = \\beta_i^2\\sqrt{EI/\\mu}`)

    .. math::
        1 + \\cos b\\cosh b + ab(\\cos b\\sinh b - \\sin b\\cosh b)
        - jb^3(\\sin b\\cosh b + \\cos b\\sinh b)
        + (aj - s^2)b^4(1 - \\cos b\\cosh b) - 2sb^2\\sin b\\sinh b = 0.

    They are orthogonal with respect to the *loaded* mass operator (:math:`\\mu\\int X_iX_j\\,dx`
    plus the load's kinetic energy), so the beam's own :math:`m_{ij}` is full; the models use the
    full matrices, so their equations stay exact for these shapes.  Without a load they are the
    clamped-free shapes, bit for bit.

:func:`modal_constants` rejects modal input that would make the model singular or
meaningless before anything is computed with it: repeated :math:`\\beta_i l`, a modal
mass matrix :math:`m_{ij}` that is not positive definite and, on request, values that
are not roots of :math:`\\cos\\beta\\cosh\\beta=-1`.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from importlib import resources

import numpy as np

from ..errors import ConfigError

__all__ = [
    "clamped_free_roots",
    "clamped_free_sigma",
    "loaded_frequency_equation",
    "loaded_roots",
    "loaded_sigma",
    "TipLoad",
    "MODE_SHAPES",
    "ModalConstants",
    "modal_constants",
    "mode_shape",
    "BETA_L_SEPARATION",
    "MASS_EIGENVALUE_RATIO",
    "ROOT_RTOL",
    "LOAD_RTOL",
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
#: ``loaded``: largest accepted violation of :math:`m_tJ_t \ge s_t^2`, relative to :math:`m_tJ_t`
#: (rounding of a load summed from bodies; a real rigid load always meets it)
LOAD_RTOL = 1e-9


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


def clamped_free_sigma(beta_l):
    """:math:`\\sigma = (\\cos\\beta l + \\cosh\\beta l)/(\\sin\\beta l + \\sinh\\beta l)` of eq. (5)."""
    return (np.cos(beta_l) + np.cosh(beta_l)) / (np.sin(beta_l) + np.sinh(beta_l))


def mode_shape(x, beta_l: float, length: float, derivative: int = 0, sigma: float | None = None):
    """Evaluate the mode shape of eq. (5) or its derivatives.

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
    sigma : float, optional
        :math:`\\sigma` of eq. (5); omitted: the clamped-free value (:func:`clamped_free_sigma`).
        A ``loaded`` shape passes its own (:func:`loaded_sigma`).

    Returns
    -------
    ndarray
        :math:`X(x)`, :math:`X'(x)` (1/m) or :math:`X''(x)` (1/m^2).
    """
    beta = beta_l / length
    bx = beta * np.asarray(x, dtype=float)
    if sigma is None:
        sigma = clamped_free_sigma(beta_l)
    if derivative == 0:
        return np.cos(bx) - np.cosh(bx) + sigma * (np.sinh(bx) - np.sin(bx))
    if derivative == 1:
        return beta * (-np.sin(bx) - np.sinh(bx) + sigma * (np.cosh(bx) - np.cos(bx)))
    if derivative == 2:
        return beta**2 * (-np.cos(bx) - np.cosh(bx) + sigma * (np.sinh(bx) + np.sin(bx)))
    raise ConfigError(f"`derivative` must be 0, 1 or 2; got {derivative!r}")


@dataclass(frozen=True)
class TipLoad:
    """A rigid load carried at the tip of a clamped beam (``modes.shape: loaded``).

    For an inner link of a chain it is everything outboard of the link's tip, taken as one rigid
    body with the outboard joints locked in the mean configuration (flexible bodies undeformed).

    Attributes
    ----------
    mass : float
        :math:`m_t`, kg, >= 0.
    first_moment : float
        :math:`s_t = \\int \\xi\\,dm`, kg m: the first moment about the tip along the beam's axis
        (positive outwards).  The component normal to the axis couples the tip rotation only to the
        beam's axial motion, which the inextensible Euler-Bernoulli beam does not have.
    inertia : float
        :math:`J_t`, kg m^2, about the tip (>= :math:`s_t^2/m_t`).
    """

    mass: float = 0.0
    first_moment: float = 0.0
    inertia: float = 0.0

    def ratios(self, mass_per_length: float, length: float):
        """:math:`(a, s, j) = (m_t/\\mu l,\\; s_t/\\mu l^2,\\; J_t/\\mu l^3)`, dimensionless."""
        ml = mass_per_length * length
        return self.mass / ml, self.first_moment / (ml * length), self.inertia / (ml * length**2)

    @property
    def is_zero(self) -> bool:
        return self.mass == 0.0 and self.first_moment == 0.0 and self.inertia == 0.0


def loaded_frequency_equation(b, a: float = 0.0, s: float = 0.0, j: float = 0.0):
    """The frequency equation of the loaded clamped beam, divided by :math:`\\cosh b` (well scaled).

    .. math::
        f(b) = \\frac{1}{\\cosh b}\\Big[1 + \\cos b\\cosh b + ab(\\cos b\\sinh b - \\sin b\\cosh b)
        - jb^3(\\sin b\\cosh b + \\cos b\\sinh b) + (aj - s^2)b^4(1 - \\cos b\\cosh b)
        - 2sb^2\\sin b\\sinh b\\Big]

    (the determinant of the tip conditions over :math:`2b^5\\cosh b`; ``a = s = j = 0``: the
    clamped-free :math:`\\cos b + 1/\\cosh b`).

    Parameters
    ----------
    b : array_like
        :math:`\\beta l`, > 0.
    a, s, j : float
        Tip mass, first moment and inertia over :math:`\\mu l`, :math:`\\mu l^2`, :math:`\\mu l^3`.
    """
    b = np.asarray(b, dtype=float)
    c, sn, th, sech = np.cos(b), np.sin(b), np.tanh(b), 1.0 / np.cosh(b)
    return (sech + c + a * b * (c * th - sn) - j * b**3 * (sn + c * th)
            + (a * j - s * s) * b**4 * (sech - c) - 2.0 * s * b**2 * sn * th)


def loaded_roots(n: int, a: float = 0.0, s: float = 0.0, j: float = 0.0) -> np.ndarray:
    """The first ``n`` roots :math:`\\beta_i l` of :func:`loaded_frequency_equation`.

    Bracketed by sign changes on a grid (geometric near 0, where a heavy load puts the first
    root, then steps of 0.01) and refined by Brent's method.  A load only lowers the
    frequencies (Rayleigh), so the i-th root is at most the i-th clamped-free root; the grid is
    searched up to the n-th clamped-free root.

    Parameters
    ----------
    n : int
        Number of roots, >= 1.
    a, s, j : float
        Dimensionless load (:meth:`TipLoad.ratios`), ``a, j >= 0`` and ``a j >= s^2``.

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    ConfigError
        If ``n`` is not a whole number >= 1 or fewer than ``n`` roots were found.
    """
    if int(n) != n or n < 1:
        raise ConfigError(f"`n` must be a whole number >= 1; got {n!r}")
    if a == 0.0 and s == 0.0 and j == 0.0:
        return clamped_free_roots(n)
    from scipy.optimize import brentq

    top = clamped_free_roots(int(n))[-1] * (1.0 + 1e-9)
    grid = np.unique(np.concatenate([np.geomspace(1e-4, 0.5, 400), np.arange(0.5, top + 0.01, 0.01), [top]]))
    f = lambda b: float(loaded_frequency_equation(b, a, s, j))  # noqa: E731
    vals = loaded_frequency_equation(grid, a, s, j)
    roots = []
    for k in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0):
        if vals[k] == 0.0:
            roots.append(float(grid[k]))
        elif vals[k + 1] != 0.0:
            roots.append(brentq(f, grid[k], grid[k + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200))
        if len(roots) == n:
            break
    if len(roots) < n:
        raise ConfigError(
            f"loaded beam (a = {a:g}, s = {s:g}, j = {j:g}): expected {n} root(s) of the frequency equation "
            f"below the {n}-th clamped-free root {top:.6g}; found {len(roots)}"
        )
    return np.array(roots)


def loaded_sigma(beta_l, a: float = 0.0, s: float = 0.0, j: float = 0.0) -> np.ndarray:
    """:math:`\\sigma_i` of eq. (5) for the loaded beam: :math:`X = \\phi_1 - \\sigma\\phi_2` meets the tip conditions.

    With :math:`\\phi_1 = \\cos b\\xi - \\cosh b\\xi`, :math:`\\phi_2 = \\sin b\\xi - \\sinh b\\xi`
    (:math:`\\xi = x/l`), the moment condition :math:`R_1` and the shear condition :math:`R_2`
    are :math:`R_1(\\phi) = \\phi'' - b^4(s\\phi + j\\phi')` and
    :math:`R_2(\\phi) = \\phi''' + b^4(a\\phi + s\\phi')` at :math:`\\xi = 1`; at a root they are
    dependent, and :math:`\\sigma = R(\\phi_1)/R(\\phi_2)` is taken from the better conditioned one.
    """
    b = np.atleast_1d(np.asarray(beta_l, dtype=float))
    c, sn, ch, sh = np.cos(b), np.sin(b), np.cosh(b), np.sinh(b)
    b4 = b**4
    # phi, phi', phi'', phi''' at xi = 1 (derivatives in xi)
    p1 = (c - ch, -b * (sn + sh), -b**2 * (c + ch), b**3 * (sn - sh))
    p2 = (sn - sh, b * (c - ch), -b**2 * (sn + sh), -b**3 * (c + ch))
    r1 = [p[2] - b4 * (s * p[0] + j * p[1]) for p in (p1, p2)]
    r2 = [p[3] + b4 * (a * p[0] + s * p[1]) for p in (p1, p2)]
    scale1 = np.abs(r1[1]) / (b**2 * ch * (1.0 + b**2 * abs(s) + b**3 * j))
    scale2 = np.abs(r2[1]) / (b**3 * ch * (1.0 + b * a + b**2 * abs(s)))
    return np.where(scale1 >= scale2, r1[0] / r1[1], r2[0] / r2[1])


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
        :math:`\\int X_iX_j\\,dx` (m); full for ``loaded`` shapes.
    k_star : ndarray, shape (N, N)
        :math:`\\int X_i''X_j''\\,dx` (1/m^3); full for ``loaded`` shapes.
    length : float
        Beam length, m.
    sigma : ndarray, shape (N,), optional
        :math:`\\sigma_i` of eq. (5); None: the clamped-free values of ``beta_l``.
    shape : str
        ``"clamped_free"`` or ``"loaded"`` (a key of :data:`MODE_SHAPES`).
    tip_load : TipLoad, optional
        ``loaded``: the load the shapes carry.
    mass_per_length : float, optional
        ``loaded``: :math:`\\mu = \\rho A` the shapes were computed with, kg/m.
    """

    beta_l: np.ndarray
    X_tip: np.ndarray
    C: np.ndarray
    D: np.ndarray
    m: np.ndarray
    k_star: np.ndarray
    length: float
    sigma: np.ndarray | None = None
    shape: str = "clamped_free"
    tip_load: TipLoad | None = None
    mass_per_length: float | None = None

    @property
    def n_modes(self) -> int:
        return len(self.beta_l)

    def shape_values(self, x, derivative: int = 0) -> np.ndarray:
        """:math:`X_i^{(d)}(x)` of every mode, shape (N, len(x)) (units as :func:`mode_shape`)."""
        sig = [None] * self.n_modes if self.sigma is None else list(self.sigma)
        return np.array([mode_shape(x, b, self.length, derivative, sg) for b, sg in zip(self.beta_l, sig)])

    @property
    def X_slope(self) -> np.ndarray:
        """Tip slopes :math:`X_i'(l)` (1/m), shape (N,)."""
        return np.array([float(v) for v in self.shape_values(self.length, 1)])

    def weighted_slope_products(self, weight) -> np.ndarray:
        """Return :math:`\\int_0^l w(x) X_i'(x) X_j'(x)\\,dx` for a weight function ``w``."""
        x, wq = _gauss(self.length)
        d1 = self.shape_values(x, 1)
        return np.einsum("ik,jk,k->ij", d1, d1, wq * weight(x))


@functools.lru_cache(maxsize=4)
def _gauss_unit(nodes: int):
    """Gauss-Legendre nodes and weights on [-1, 1], once per process.

    The 200-node rule of the modal integrals is read from ``data/gauss_legendre_200.json``: numpy's
    ``leggauss(200)`` written out exactly (hex floats), so that no process solves its 200 x 200
    eigenproblem again (8 ms at every DAG build and in every job) and every machine integrates with
    the same bits (``tests/test_modes.py`` checks the table against ``leggauss(200)`` and exact
    integrals).  Other sizes are computed with ``leggauss``.
    """
    if nodes == _GAUSS_NODES:
        text = resources.files("flexstudy").joinpath("data", f"gauss_legendre_{nodes}.json").read_text()
        table = json.loads(text)
        u = np.array([float.fromhex(v) for v in table["nodes"]])
        w = np.array([float.fromhex(v) for v in table["weights"]])
    else:
        u, w = np.polynomial.legendre.leggauss(nodes)
    u.flags.writeable = w.flags.writeable = False
    return u, w


def _gauss(length: float):
    u, w = _gauss_unit(_GAUSS_NODES)
    return 0.5 * length * (u + 1.0), 0.5 * length * w


def _clamped_free_basis(length, n_modes, tip_load, mass_per_length):
    """``clamped_free``: the roots of cos(b) cosh(b) = -1 and eq. (5)'s own sigma (None)."""
    return clamped_free_roots(n_modes), None


def _loaded_basis(length, n_modes, tip_load, mass_per_length):
    """``loaded``: the roots of the loaded beam's frequency equation and their sigma (None if unloaded)."""
    if tip_load.is_zero:  # no load: the clamped-free shapes, computed by the same code
        return clamped_free_roots(n_modes), None
    a, s, j = tip_load.ratios(mass_per_length, length)
    bl = loaded_roots(n_modes, a, s, j)
    return bl, loaded_sigma(bl, a, s, j)


#: ``modes.shape`` -> function (length, n_modes, tip_load, mass_per_length) -> (beta_l, sigma or None)
MODE_SHAPES = {"clamped_free": _clamped_free_basis, "loaded": _loaded_basis}


def _check_load(tip_load, mass_per_length, where):
    """Reject a tip load that is not a physical rigid body, or a missing mass per length."""
    if not isinstance(tip_load, TipLoad):
        raise ConfigError(f"{where}: expected a TipLoad for shape 'loaded'; got {tip_load!r}")
    vals = (tip_load.mass, tip_load.first_moment, tip_load.inertia)
    if not all(np.isfinite(v) for v in vals) or tip_load.mass < 0 or tip_load.inertia < 0:
        raise ConfigError(f"{where}: expected a tip load with finite mass >= 0 kg and inertia >= 0 kg m^2; got {tip_load}")
    if tip_load.first_moment**2 > tip_load.mass * tip_load.inertia * (1.0 + LOAD_RTOL):
        raise ConfigError(
            f"{where}: expected a rigid tip load (first_moment^2 <= mass * inertia about the tip); got {tip_load}"
        )
    if mass_per_length is None or not np.isfinite(mass_per_length) or mass_per_length <= 0:
        raise ConfigError(f"{where}: expected a mass per length rho A > 0 kg/m for shape 'loaded'; got {mass_per_length!r}")


def modal_constants(length: float, n_modes: int = 1, beta_l=None, *, check_roots: bool = False,
                    source: str | None = None, key: str = "beta_l", shape: str = "clamped_free",
                    tip_load: TipLoad | None = None, mass_per_length: float | None = None) -> ModalConstants:
    """Compute the modal constants of a clamped beam, free (eq. 5) or carrying a tip load.

    Parameters
    ----------
    length : float
        Beam length :math:`l`, m, > 0.
    n_modes : int
        Number of assumed modes N >= 1.
    beta_l : sequence of float, optional
        ``clamped_free`` only: values of :math:`\\beta_i l` to use (both papers used 1.875 for
        mode 1).  When omitted, the exact roots of :math:`\\cos\\beta\\cosh\\beta=-1` are used.
    check_roots : bool
        ``clamped_free`` only: also require every :math:`\\beta_i l` to lie within a relative
        :data:`ROOT_RTOL` of a root of :math:`\\cos\\beta\\cosh\\beta=-1` (arm-file key
        ``modes.check_roots``).
    source, key : str, optional
        The file and the key path of ``beta_l`` in it, for messages
        (``"config/arms/a.yaml: modes.beta_l: expected ...; got ..."``); without
        ``source`` the messages name the argument.
    shape : {"clamped_free", "loaded"}
        The family of shapes (:data:`MODE_SHAPES`, arm-file key ``modes.shape``).
    tip_load : TipLoad
        ``loaded``: the rigid load at the tip.
    mass_per_length : float
        ``loaded``: :math:`\\mu = \\rho A`, kg/m.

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
        to a root; with ``shape="loaded"``, if ``beta_l`` is given or ``check_roots`` is true
        (the loaded beam's :math:`\\beta_i l` are the roots of its own frequency equation),
        or the load is not a rigid body (negative mass or inertia, :math:`s_t^2 > m_tJ_t`).
    """
    if not np.isfinite(length) or length <= 0:
        raise ConfigError(f"`length` must be a finite number > 0 m; got {length!r}")
    where = f"{source}: {key}" if source is not None else f"`{key}`"
    if shape not in MODE_SHAPES:
        raise ConfigError(f"{_sibling(source, key, 'shape')}: expected one of {sorted(MODE_SHAPES)}; got {shape!r}")
    sigma = None
    if shape != "clamped_free":
        if beta_l is not None:
            raise ConfigError(
                f"{where}: expected no beta_l with {_sibling(None, key, 'shape')} {shape!r} (its beta_i l are the "
                f"roots of the loaded beam's frequency equation, computed from the tip load; give beta_l only "
                f"with shape 'clamped_free'); got {np.asarray(beta_l, dtype=float).ravel().tolist()!r}"
            )
        if check_roots:
            raise ConfigError(
                f"{_sibling(source, key, 'check_roots')}: expected false with {_sibling(None, key, 'shape')} "
                f"{shape!r} (its roots are computed exactly; check_roots checks given beta_l against the "
                f"clamped-free roots); got true"
            )
        _check_load(tip_load, mass_per_length, _sibling(source, key, "shape"))
        bl, sigma = MODE_SHAPES[shape](float(length), int(n_modes), tip_load, float(mass_per_length))
    elif beta_l is None:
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
    sig = [None] * len(bl) if sigma is None else list(sigma)
    x, wq = _gauss(length)
    with np.errstate(over="ignore", invalid="ignore"):  # huge beta_l: reported below, not warned
        X = np.array([mode_shape(x, b, length, 0, sg) for b, sg in zip(bl, sig)])
        X2 = np.array([mode_shape(x, b, length, 2, sg) for b, sg in zip(bl, sig)])
        X_tip = np.array([float(mode_shape(length, b, length, 0, sg)) for b, sg in zip(bl, sig)])
    m = np.einsum("ik,jk,k->ij", X, X, wq)
    _check_mass(m, bl, where)
    loaded = shape != "clamped_free"
    return ModalConstants(
        beta_l=bl,
        X_tip=X_tip,
        C=X @ wq,
        D=X @ (wq * x),
        m=m,
        k_star=np.einsum("ik,jk,k->ij", X2, X2, wq),
        length=float(length),
        sigma=sigma,
        shape=shape,
        tip_load=tip_load if loaded else None,
        mass_per_length=float(mass_per_length) if loaded else None,
    )


def _sibling(source, key: str, name: str) -> str:
    """The key path of ``name`` next to ``key`` (``modes.beta_l`` -> ``modes.shape``), with the file if given."""
    path = f"{key.rpartition('.')[0]}.{name}" if "." in key else name
    if source is None:
        return path if "." in key else f"`{path}`"
    return f"{source}: {path}"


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
