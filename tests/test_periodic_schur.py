"""All multipliers from the step maps: the periodic Schur decomposition (flexstudy.engine.periodic_schur)."""

import numpy as np
import pytest

import flexstudy
from flexstudy.engine.floquet import FunctionSystem, _Engine, METHODS, periodic_factors, solve_floquet
from flexstudy.engine.linsys import closed_loop
from flexstudy.engine.periodic_schur import product_eigvals

PI = np.pi


def _assert_same_spectrum(actual, desired, rtol):
    """Every desired eigenvalue has an actual one within rtol (relative), one to one."""
    left = list(np.asarray(actual))
    for d in np.asarray(desired):
        k = int(np.argmin([abs(a - d) for a in left]))
        assert abs(left[k] - d) <= rtol * abs(d), (left[k], d)
        left.pop(k)


def _orthogonal(rng, m):
    q, _ = np.linalg.qr(rng.standard_normal((m, m)))
    return q


def _factors_with_known_spectrum(p=64, seed=0):
    """F_j = Q_{j+1} U_j Q_j^T, U_j quasi-triangular with a 2x2 rotation-scaling block: the eigenvalues
    of F_{p-1}...F_0 are those of U_{p-1}...U_0, known in closed form (products of the diagonals, and
    r^p e^{+-i p phi} for the block)."""
    rng = np.random.default_rng(seed)
    m = 5
    rates = np.array([0.03, -0.4, -1.3])  # log-moduli per factor of the three real eigenvalues
    r, phi = np.exp(-0.9), 0.05  # the complex pair: modulus r and angle phi per factor
    Q = [_orthogonal(rng, m) for _ in range(p)]
    F = []
    for j in range(p):
        U = np.triu(0.3 * rng.standard_normal((m, m)), 1)
        U[[0, 1, 2], [0, 1, 2]] = np.exp(rates) * np.array([1.0, -1.0, 1.0])
        U[3:, 3:] = r * np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
        F.append(Q[(j + 1) % p] @ U @ Q[j].T)
    log_exact = np.r_[p * rates, p * np.log(r), p * np.log(r)]
    return np.array(F), log_exact, p * phi


def test_product_of_known_matrices():
    F, log_exact, angle = _factors_with_known_spectrum()
    eig, logmod, unresolved = product_eigvals(F)
    assert not unresolved.any()
    # moduli from e^1.9 down to e^-83 = 1e-36 and e^-57.6, each to relative accuracy
    np.testing.assert_allclose(logmod, np.sort(log_exact)[::-1], rtol=0, atol=1e-10)
    pair = eig[np.isclose(logmod, log_exact[3], atol=1e-8)]
    assert pair.size == 2
    exact_pair = np.exp(log_exact[3] + 1j * np.array([angle, -angle]))  # p phi = 3.2 rad wraps past pi
    _assert_same_spectrum(pair, exact_pair, rtol=1e-10)
    # the real ones are exactly real, with the signs of the product of their diagonals
    real = eig[~np.isclose(logmod, log_exact[3], atol=1e-8)]
    assert np.all(real.imag == 0)
    np.testing.assert_array_equal(np.sign(real.real), [1.0, 1.0, 1.0])  # (-1)^64 for the second


def test_explicit_product_loses_what_the_decomposition_keeps():
    F, log_exact, _ = _factors_with_known_spectrum()
    P = np.eye(F.shape[1])
    for f in F:
        P = f @ P
    explicit = np.sort(np.abs(np.linalg.eigvals(P)))
    assert explicit[0] > 1e3 * np.exp(log_exact.min())  # round-off, not the eigenvalue


@pytest.mark.parametrize("lam", [[-5.0, -40.0, -80.0], [-0.5, -60.0 + 7.0j, -60.0 - 7.0j]])
def test_constant_system_tiny_multipliers(lam):
    """x' = A x with A = V diag(lam) V^-1 (T = 1): multipliers exp(lam T), down to e^-80 = 1.8e-35."""
    rng = np.random.default_rng(1)
    lam = np.asarray(lam, dtype=complex)
    if np.all(lam.imag == 0):
        V = rng.standard_normal((3, 3)) + 3 * np.eye(3)
        A = (V @ np.diag(lam.real) @ np.linalg.inv(V))
    else:  # the real form of the pair: block [[a, b], [-b, a]]
        a, b = lam[1].real, lam[1].imag
        V = rng.standard_normal((3, 3)) + 3 * np.eye(3)
        A = V @ np.array([[lam[0].real, 0, 0], [0, a, b], [0, -b, a]]) @ np.linalg.inv(V)
    res = solve_floquet(FunctionSystem(lambda t: np.broadcast_to(A, (t.size, 3, 3)), 1.0), tol=1e-10,
                        all_multipliers=True)
    exact = np.exp(lam)
    exact = exact[np.argsort(-np.abs(exact), kind="stable")]
    np.testing.assert_allclose(res.log_moduli[0], np.log(np.abs(exact)), rtol=0, atol=1e-8)
    _assert_same_spectrum(res.multipliers[0], exact, rtol=1e-8)
    assert res.moduli_residual[0] < 1e-10
    assert res.multipliers_method == "periodic_schur"


@pytest.fixture(scope="module")
def tr_1pi(tr_arm):
    return (flexstudy.floquet(tr_arm, PI), flexstudy.floquet(tr_arm, PI, all_multipliers=True))


def test_tr_1pi_product_of_moduli_is_liouville(tr_1pi):
    """T-R, uncontrolled, Omega = pi: prod |rho_k| = exp int tr P (7.9e-71) to 1e-8 relative; the explicit
    product's eigenvalues give ~3e-38 (two moduli of ~7e-17 are round-off)."""
    explicit, schur = tr_1pi
    prod = np.exp(schur.log_moduli[0].sum())
    liouville = np.exp(schur.trace_integral[0])
    assert liouville == pytest.approx(7.86e-71, rel=1e-3)
    assert prod == pytest.approx(liouville, rel=1e-8)
    assert schur.moduli_residual[0] < 1e-8
    assert np.prod(np.abs(explicit.multipliers[0])) > 1e30 * liouville  # what the residual detects


def test_tr_1pi_largest_modulus_agrees_with_the_explicit_product(tr_1pi):
    explicit, schur = tr_1pi
    assert abs(np.abs(schur.multipliers[0, 0]) - explicit.rho_max[0]) <= explicit.tol
    np.testing.assert_allclose(np.abs(schur.multipliers[0, :4]), np.abs(explicit.multipliers[0, :4]), rtol=1e-9)
    assert schur.rho_max[0] == explicit.rho_max[0]  # rho_max stays the engine's


def test_tr_1pi_small_pair_against_extended_precision(tr_arm, tr_1pi):
    """The same step maps multiplied in 120-digit arithmetic (mpmath), eigenvalues there: the small
    complex pair (3.46e-33) agrees to 1e-8 relative."""
    mpmath = pytest.importorskip("mpmath")
    _, schur = tr_1pi
    eng = _Engine(closed_loop(tr_arm, PI, None), METHODS[tr_arm.numerics["method"]], "")
    fac = periodic_factors(eng, 0, int(schur.steps_used[0]))
    with mpmath.workdps(120):
        P = mpmath.eye(fac.shape[1])
        for f in fac:
            P = mpmath.matrix(f.tolist()) * P
        ref = np.sort([float(abs(v)) for v in mpmath.eig(P, left=False, right=False)])[::-1]
    ours = np.abs(product_eigvals(fac)[0])
    assert not schur.schur_unresolved[0].any()
    np.testing.assert_allclose(ours, ref, rtol=1e-8)
    assert ref[-1] == pytest.approx(3.456e-33, rel=1e-3)
    np.testing.assert_allclose(np.abs(schur.multipliers[0]), ref, rtol=1e-8)
