"""Clamped-free assumed modes and their modal constants (flexstudy.models.modes)."""

import math

import numpy as np
import pytest

from flexstudy import ConfigError
from flexstudy.models.modes import clamped_free_roots, modal_constants, mode_shape

from flexstudy.papers.reference import PAPERS

# The papers' printed constants (from flexstudy.papers.reference, never retyped), all
# computed with beta_1 l = 1.875 (not the exact root).  Our names -> the reference's keys.
_KEYS = {"C1": "C", "D1": "D", "m11": "m", "k11": "k_star", "X1": "X_tip"}
SINGLE_LINK_PAPER = PAPERS["single_link_2023"]["modal_constants"]  # below Table I (l = 0.9 m)
TR_PAPER = PAPERS["tr_2022"]["modal_constants"]  # eq. (10) (l2 = 0.3 m)

#: first roots of cos(b) cosh(b) = -1 (to double precision)
EXACT_ROOTS = [1.8751040687119611, 4.6940911329741745, 7.8547574382376126, 10.995540734875467]


def _ours(mc):
    return {
        "C1": mc.C[0],
        "D1": mc.D[0],
        "m11": mc.m[0, 0],
        "k11": mc.k_star[0, 0],
        "X1": mc.X_tip[0],
    }


def _unit_in_9th_digit(value):
    """One unit in the 9th significant digit of ``value``."""
    return 10.0 ** (math.floor(math.log10(abs(value))) - 8)


@pytest.mark.parametrize(
    "length, paper, name",
    [(0.9, SINGLE_LINK_PAPER, n) for n in ("C1", "D1", "m11", "k11")]
    + [(0.3, TR_PAPER, n) for n in ("C1", "D1", "m11", "k11", "X1")],
    ids=lambda v: v if isinstance(v, str) else None,
)
def test_printed_modal_constants(length, paper, name):
    # The 9 constants the papers print to 9 or more digits agree to 9 significant digits.
    # The papers print 8 to 10 digits that are neither all correctly rounded nor all
    # truncated (m11 = 0.8998501520 against our 0.89985015250, a 5.0e-10 difference), so
    # "equal after rounding to 9 digits" would fail on a digit boundary although the values
    # agree to 5.6e-10 relative.  The honest criterion is a distance of at most 0.6 units in
    # the 9th significant digit of the printed value (largest observed: 0.50 units, m11; a
    # 1e-9 relative error would be about 1 unit).  The Gauss quadrature (200 nodes) is exact
    # to ~1e-15 here, so this measures the papers' rounding, not ours.
    ours = _ours(modal_constants(length, 1, [1.875]))[name]
    printed = paper[_KEYS[name]]
    assert abs(ours - printed) <= 0.6 * _unit_in_9th_digit(printed)


def test_single_link_x1_printed_rounded():
    # The single-link paper prints X1 = -2 (rounded to one digit); ours is -1.9998472 with
    # beta_1 l = 1.875, which rounds to the printed -2 but differs from it by 7.6e-5
    # relative, so it is not one of the constants that agree to 9 digits.
    printed = SINGLE_LINK_PAPER["X_tip"]
    assert printed == -2.0
    ours = modal_constants(0.9, 1, [1.875]).X_tip[0]
    assert round(ours) == printed
    assert abs(ours / printed - 1.0) > 1e-5
    # X1 = phi_1(l) does not depend on the length, and the T-R paper prints it to 10
    # digits (-1.999847202), which ours matches to 9 significant digits.
    assert abs(ours - TR_PAPER["X_tip"]) <= 0.6 * _unit_in_9th_digit(TR_PAPER["X_tip"])


def test_clamped_free_roots_exact():
    roots = clamped_free_roots(4)
    np.testing.assert_allclose(roots, EXACT_ROOTS, rtol=4e-16, atol=0)
    # they are roots: |d/db (cos b + 1/cosh b)| ~ 1, so the residual is a few ulps of b
    resid = np.abs(np.cos(roots) + 1.0 / np.cosh(roots))
    assert np.all(resid <= 4 * np.spacing(roots))


def test_clamped_free_roots_are_prefixes():
    np.testing.assert_array_equal(clamped_free_roots(2), clamped_free_roots(4)[:2])


@pytest.mark.parametrize("n", [0, -1, 1.5])
def test_clamped_free_roots_bad_count(n):
    with pytest.raises(ConfigError):
        clamped_free_roots(n)


@pytest.mark.parametrize("length", [0.3, 0.9, 2.0])
def test_orthogonality_with_exact_roots(length):
    # With the exact roots the modes are orthogonal: m_ij = l delta_ij and
    # k*_ij = (beta_i l)^4 / l^3 delta_ij.  The 200-node Gauss rule integrates the
    # products to ~1e-13 relative (cosh cancellation grows with the mode number).
    n = 4
    mc = modal_constants(length, n)
    np.testing.assert_allclose(mc.beta_l, EXACT_ROOTS, rtol=4e-16)
    np.testing.assert_allclose(mc.m, length * np.eye(n), rtol=0, atol=1e-11 * length)
    k_exact = np.diag(mc.beta_l**4 / length**3)
    np.testing.assert_allclose(mc.k_star, k_exact, rtol=0, atol=1e-11 * k_exact.max())
    assert mc.n_modes == n and mc.length == length


@pytest.mark.parametrize("i", range(4))
def test_mode_shape_boundary_conditions(i):
    # clamped at 0 (X = X' = 0), free at l (X'' = 0) and, for this normalization, X(l) = 2 (-1)^(i+1)
    length = 1.3
    b = EXACT_ROOTS[i]
    beta = b / length
    assert mode_shape(0.0, b, length) == pytest.approx(0.0, abs=1e-15)
    assert mode_shape(0.0, b, length, 1) == pytest.approx(0.0, abs=1e-15 * beta)
    assert mode_shape(length, b, length, 2) == pytest.approx(0.0, abs=1e-10 * beta**2)
    assert mode_shape(length, b, length) == pytest.approx(2.0 * (-1) ** (i + 1), rel=1e-10)


def test_mode_shape_derivatives_match_finite_differences():
    length, b = 0.9, 1.875
    x = np.linspace(0.05, 0.85, 9)
    h = 1e-5
    d1 = (mode_shape(x + h, b, length) - mode_shape(x - h, b, length)) / (2 * h)
    d2 = (mode_shape(x + h, b, length, 1) - mode_shape(x - h, b, length, 1)) / (2 * h)
    np.testing.assert_allclose(mode_shape(x, b, length, 1), d1, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(mode_shape(x, b, length, 2), d2, rtol=1e-8, atol=1e-9)


def test_mode_shape_bad_derivative():
    with pytest.raises(ConfigError):
        mode_shape(0.1, 1.875, 0.9, derivative=3)


@pytest.mark.parametrize("length", [0.0, -0.5, float("nan"), float("inf")])
def test_invalid_length(length):
    with pytest.raises(ConfigError, match="length"):
        modal_constants(length, 1, [1.875])


@pytest.mark.parametrize(
    "n_modes, beta_l",
    [
        (1, [1.875, 4.694]),  # wrong count
        (2, [1.875]),  # wrong count
        (1, [0.0]),  # not positive
        (1, [-1.875]),
        (1, [float("nan")]),
        (2, [1.875, float("inf")]),
    ],
)
def test_invalid_beta_l(n_modes, beta_l):
    with pytest.raises(ConfigError, match="beta_l"):
        modal_constants(0.9, n_modes, beta_l)


def test_weighted_slope_products_unit_weight_symmetric():
    # int X_i' X_j' dx is symmetric positive definite
    mc = modal_constants(0.9, 3)
    s = mc.weighted_slope_products(lambda x: np.ones_like(x))
    np.testing.assert_allclose(s, s.T, rtol=1e-14, atol=0)
    assert np.all(np.linalg.eigvalsh(s) > 0)


# -- modal input that makes the model singular or is not what it claims ---------------------------


@pytest.mark.parametrize(
    "beta_l, i, j",
    [([1.875, 1.875], 0, 1), ([1.875, 1.875 * (1 + 5e-7)], 0, 1), ([4.694, 1.875, 4.694], 0, 2)],
)
def test_repeated_beta_l_rejected_naming_both_entries(beta_l, i, j):
    # two equal modes: m_ij = int X_i X_j dx is singular, the first Floquet solve would fail
    with pytest.raises(ConfigError) as err:
        modal_constants(0.9, len(beta_l), beta_l, source="arm.yaml", key="modes.beta_l")
    msg = str(err.value)
    assert msg.startswith("arm.yaml: modes.beta_l: expected distinct values"), msg
    assert f"[{i}] = {beta_l[i]!r} and [{j}] = {beta_l[j]!r}" in msg, msg


def test_repeated_beta_l_without_source_names_the_argument():
    with pytest.raises(ConfigError, match=r"^`beta_l`: expected distinct values"):
        modal_constants(0.9, 2, [1.875, 1.875])


def test_nearly_dependent_modes_rejected_by_the_mass_matrix():
    # 5.3e-6 apart: distinct, but m_ij is numerically singular (smallest/largest eigenvalue ~8e-14)
    beta_l = [1.875, 1.87501]
    with pytest.raises(ConfigError) as err:
        modal_constants(0.9, 2, beta_l, source="arm.yaml", key="modes.beta_l")
    msg = str(err.value)
    assert msg.startswith("arm.yaml: modes.beta_l: expected values whose modal mass matrix"), msg
    assert "positive definite" in msg and "[1.875, 1.87501]" in msg
    ratio = float(msg.split("smallest/largest eigenvalue ")[-1].split(" for")[0])
    assert 0 <= ratio < 1e-10


def test_well_separated_modes_pass_the_mass_matrix_check():
    # the first value 1.875 is the papers'; 1.9 is 1.3 % away: m_ij is ill-conditioned but positive definite
    mc = modal_constants(0.9, 2, [1.875, 1.9])
    ev = np.linalg.eigvalsh(mc.m)
    assert ev[0] / ev[-1] > 1e-10


def test_huge_beta_l_rejected_without_overflow_warning():
    # cosh(1000) overflows: a ConfigError, not a RuntimeWarning (warnings are errors) nor a NaN
    with pytest.raises(ConfigError, match=r"non-finite m_ij for \[1\.875, 1000\.0\]"):
        modal_constants(0.9, 2, [1.875, 1000.0], source="arm.yaml", key="modes.beta_l")


def test_check_roots_rejects_a_value_off_the_roots_naming_the_nearest_root():
    with pytest.raises(ConfigError) as err:
        modal_constants(0.9, 2, [1.875, 4.0], check_roots=True, source="arm.yaml", key="modes.beta_l")
    msg = str(err.value)
    assert msg.startswith("arm.yaml: modes.beta_l: expected roots of cos(b) cosh(b) = -1"), msg
    assert "modes.check_roots is true" in msg
    assert "[1] = 4.0 (nearest root 4.694091133)" in msg
    assert "[0]" not in msg  # 1.875 is 5.5e-5 from the first root: accepted


@pytest.mark.parametrize("beta_l", [[1.8751, 4.6941], [1.875, 4.694], EXACT_ROOTS])
def test_check_roots_accepts_values_near_the_roots(beta_l):
    mc = modal_constants(0.9, len(beta_l), beta_l, check_roots=True)
    np.testing.assert_array_equal(mc.beta_l, beta_l)


def test_check_roots_is_off_by_default():
    # [1.875, 4.0] is distinct with a positive definite m_ij: only check_roots rejects it
    mc = modal_constants(0.9, 2, [1.875, 4.0])
    assert mc.n_modes == 2


def test_the_tabulated_200_node_rule_is_gauss_legendre():
    """The 200-node rule the modal integrals use (read from the package's table) against numpy's
    leggauss(200), and against exact integrals: sum_k w_k P_n(u_k) = 2 for n = 0 and 0 for
    1 <= n <= 399 (a 200-node Gauss rule is exact to degree 399)."""
    from flexstudy.models.modes import _GAUSS_NODES, _gauss_unit

    u, w = _gauss_unit(_GAUSS_NODES)
    assert u.shape == w.shape == (200,) and np.all(np.diff(u) > 0) and np.all(w > 0)
    ref_u, ref_w = np.polynomial.legendre.leggauss(200)
    np.testing.assert_allclose(u, ref_u, rtol=0, atol=4 * np.finfo(float).eps)
    np.testing.assert_allclose(w, ref_w, rtol=8 * np.finfo(float).eps, atol=0)
    np.testing.assert_array_equal(u, -u[::-1])  # symmetric, as leggauss makes it
    moments = np.polynomial.legendre.legvander(u, 399).T @ w
    assert abs(moments[0] - 2.0) < 1e-14
    assert np.max(np.abs(moments[1:])) < 1e-13
