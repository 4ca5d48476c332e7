"""The Floquet engine (flexstudy.floquet, flexstudy.engine.expm) and the arms' multipliers.

Tolerances: the Magnus integrators are of order 4 / 6 and exact for constant
systems; the engine chooses its steps for a requested absolute accuracy ``tol``
of |rho|max, and the tests check the true error (against an independent or a
converged reference) below ``tol``.  The Liouville check compares two
independent computations of log det Phi(T) (log-determinants of step pairs,
quadrature of tr P) and is limited by round-off in log det, i.e. ~1e-15 relative
to |int tr P| (plus the conditioning of a step pair).
"""

import os
import warnings
import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

import flexstudy
from flexstudy import NumericalError
from flexstudy.engine.expm import expm_stack
from flexstudy.engine.floquet import (
    METHODS,
    AffineSystem,
    FunctionSystem,
    monodromy,
    propagators,
    required_steps,
    solve_floquet,
    tree_product,
)
from flexstudy.engine.linsys import closed_loop
from flexstudy.papers.reference import PAPERS
from flexstudy.design.taguchi import l9_array

TWO_PI = 2.0 * np.pi


def assert_liouville(res, atol=1e-9, rel=1e-13):
    """Liouville's formula: det Phi(T) = exp(int_0^T tr P dt).

    ``liouville_residual`` = |exp(log det Phi - int tr P) - 1| ~ |log det Phi - int tr P|.
    Both terms carry round-off of a few ulps of |int tr P|; for the stiff T-R trials
    |int tr P| = 5.65e5 (an ulp is 1.2e-10, and 47232 step log-determinants are summed),
    so an absolute 1e-9 is below what double precision can certify there.  The bound is
    therefore 1e-9 + 1e-13 |int tr P| (1e-13 ~ 450 eps; observed <= 8e-15 relative).
    """
    bound = atol + rel * np.abs(res.trace_integral)
    assert np.all(np.isfinite(res.liouville_residual))
    assert np.all(res.liouville_residual < bound), (res.liouville_residual, bound)


def _const_system(A):
    return lambda t: np.broadcast_to(A, (len(t),) + A.shape)


# ---------------------------------------------------------------- (a) constant coefficients
@pytest.mark.parametrize("method", ["magnus4", "magnus6"])
@pytest.mark.parametrize("seed", [0, 1])
def test_constant_system_is_exact(method, seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(4, 4))
    T = 1.3
    expected = scipy.linalg.expm(A * T)
    res = solve_floquet(FunctionSystem(_const_system(A), T), tol=1e-12, method=method)
    # a constant system is integrated exactly (the estimate is round-off); only round-off in the products remains
    assert res.error_estimate[0] < 1e-12 and res.converged[0]
    np.testing.assert_allclose(res.monodromy[0], expected, rtol=0, atol=1e-13 * np.abs(expected).max())
    assert res.rho_max[0] == pytest.approx(np.abs(np.linalg.eigvals(expected)).max(), rel=1e-12)
    assert res.trace_integral[0] == pytest.approx(np.trace(A) * T, rel=1e-13, abs=1e-13)
    assert_liouville(res)


def test_constant_system_monodromy_single_and_batch():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(3, 3, 3))  # batch of 3 systems
    T = 0.7
    res = monodromy(lambda t: np.broadcast_to(A, (len(t),) + A.shape), T, 8)
    assert res.monodromy.shape == (3, 3, 3)
    for b in range(3):
        expected = scipy.linalg.expm(A[b] * T)
        np.testing.assert_allclose(res.monodromy[b], expected, rtol=0, atol=1e-13 * np.abs(expected).max())
    # a single (nt, m, m) system gives a batch of one
    single = monodromy(_const_system(A[0]), T, 8)
    assert single.monodromy.shape == (1, 3, 3)
    np.testing.assert_allclose(single.monodromy[0], res.monodromy[0], rtol=1e-14, atol=1e-15)
    # multipliers sorted by decreasing modulus
    assert np.all(np.diff(np.abs(res.multipliers), axis=-1) <= 0)
    np.testing.assert_array_equal(res.rho_max, np.abs(res.multipliers[:, 0]))


# ---------------------------------------------------------------- (b) damped Mathieu equation
def mathieu(a, q, c):
    """x'' + c x' + (a + 2 q cos 2t) x = 0 as a first-order system, period pi."""

    def P(t):
        t = np.asarray(t)
        out = np.zeros((t.size, 2, 2))
        out[:, 0, 1] = 1.0
        out[:, 1, 0] = -(a + 2.0 * q * np.cos(2.0 * t))
        out[:, 1, 1] = -c
        return out

    return P


def _reference_monodromy(P, T, m):
    """Phi(T) by DOP853 (rtol 1e-12) on the m^2 columns."""

    def rhs(t, x):
        return (P(np.array([t]))[0] @ x.reshape(m, m)).ravel()

    sol = solve_ivp(rhs, (0.0, T), np.eye(m).ravel(), method="DOP853", rtol=1e-12, atol=1e-14)
    assert sol.success
    return sol.y[:, -1].reshape(m, m)


def _match(ours, ref):
    """Largest distance from each reference multiplier to its nearest one of ours."""
    return max(np.abs(ours - r).min() for r in ref)


MATHIEU_CASES = [
    (1.0, 0.3, 0.1),  # first resonance tongue: real negative multipliers, unstable (|rho| 1.36)
    (1.0, 0.6, 0.1),  # deeper in the tongue (|rho| 2.12)
    (2.5, 1.0, 0.2),  # stable: complex pair, |rho| 0.73
    (0.5, 0.5, 0.05),  # unstable, |rho| 1.24
]


@pytest.fixture(scope="module")
def mathieu_reference():
    return {abc: np.linalg.eigvals(_reference_monodromy(mathieu(*abc), np.pi, 2)) for abc in MATHIEU_CASES}


@pytest.mark.parametrize("tol", [1e-6, 1e-8, 1e-10])
@pytest.mark.parametrize("method", ["magnus4", "magnus6"])
@pytest.mark.parametrize("a, q, c", MATHIEU_CASES)
def test_damped_mathieu(a, q, c, method, tol, mathieu_reference):
    P = mathieu(a, q, c)
    T = np.pi
    res = solve_floquet(FunctionSystem(P, T), tol=tol, method=method)
    # Liouville: tr P = -c, so det Phi = exp(-c T) exactly
    assert np.linalg.det(res.monodromy[0]) == pytest.approx(np.exp(-c * T), rel=1e-12)
    assert res.log_det[0] == pytest.approx(-c * T, rel=1e-12)
    assert res.trace_integral[0] == pytest.approx(-c * T, rel=1e-13)
    assert res.liouville_residual[0] < 1e-9
    # the true error against an independent tight explicit integration (DOP853, rtol 1e-12:
    # |rho| to ~1e-12) is below the requested tol, and so is the engine's estimate
    ref = mathieu_reference[(a, q, c)]
    # (the bound is absolute up to |rho| = 1 and relative above, as the engine documents)
    bound = tol * max(1.0, np.abs(ref).max())
    assert abs(res.rho_max[0] - np.abs(ref).max()) < bound
    assert res.error_estimate[0] <= bound and res.converged[0]
    # (tol bounds |rho|max only: the phase of a complex pair may be less accurate)


# ---------------------------------------------------------------- (c) known exponents 0 and -24
def _P_known(t):
    # A(t) = [[0, 1], [-10 cos t, -24 - 10 sin t]] has characteristic exponents 0 and -24
    # exactly: u'' + (24 + 10 sin t) u' + 10 cos t u = 0 is (u' + (24 + 10 sin t) u)' = 0, so
    # u' + (24 + 10 sin t) u = k; k = 0 gives u = exp(10 cos t - 24 t) (exponent -24) and
    # k != 0 a periodic solution (exponent 0)
    t = np.asarray(t)
    out = np.zeros((t.size, 2, 2))
    out[:, 0, 1] = 1.0
    out[:, 1, 0] = -10.0 * np.cos(t)
    out[:, 1, 1] = -24.0 - 10.0 * np.sin(t)
    return out


@pytest.mark.parametrize("method", ["magnus4", "magnus6"])
def test_known_exponents(method):
    # Exponents 0 and -24 over T = 2 pi: multipliers 1 and exp(-48 pi) = 3.2e-66.  The small
    # multiplier is below round-off relative to the large one (eigvals gives ~1e-18), so it is
    # checked through the determinant instead: log det Phi = -48 pi.
    res = solve_floquet(FunctionSystem(_P_known, TWO_PI), tol=1e-9, method=method)
    assert abs(res.rho_max[0] - 1.0) < 1e-9
    assert res.log_det[0] == pytest.approx(-48.0 * np.pi, rel=1e-13)
    assert res.trace_integral[0] == pytest.approx(-48.0 * np.pi, rel=1e-13)
    assert abs(res.multipliers[0, 1]) < 1e-12
    assert_liouville(res)


# ---------------------------------------------------------------- (d) order of convergence
def _P_smooth(t):
    """A smooth, non-stiff 2 pi-periodic 3x3 system."""
    t = np.asarray(t)
    out = np.zeros((t.size, 3, 3))
    out[:, 0, 0] = 0.1 * np.sin(t)
    out[:, 0, 1] = 1.0
    out[:, 1, 2] = 1.0
    out[:, 2, 0] = -1.0 - 0.5 * np.cos(t)
    out[:, 2, 1] = -2.0 + 0.3 * np.sin(2.0 * t)
    out[:, 2, 2] = -0.5 - 0.2 * np.cos(t) ** 2
    return out


@pytest.fixture(scope="module")
def smooth_reference():
    return monodromy(_P_smooth, TWO_PI, 4096, "magnus6").monodromy[0]


@pytest.mark.parametrize("method, order", [("magnus4", 4), ("magnus6", 6)])
def test_convergence_order(method, order, smooth_reference):
    # error ratio per step doubling should be 2^order (16x, 64x); observed orders
    # 3.97-3.99 and 5.99-6.00 on 16 -> 32 -> 64 steps
    errs = np.array(
        [np.abs(monodromy(_P_smooth, TWO_PI, n, method).monodromy[0] - smooth_reference).max() for n in (16, 32, 64)]
    )
    observed = np.log2(errs[:-1] / errs[1:])
    assert np.all(np.abs(observed - order) < 0.3), observed


# ---------------------------------------------------------------- (e) expm_stack, tree_product
def _random_stack(rng, m, norms):
    """Random m x m matrices with given 1-norms, shifted so the spectral abscissa is 0
    (exp(A) stays finite and O(1) to O(20) even for ||A|| = 1e3)."""
    A = rng.normal(size=(len(norms), m, m))
    A -= np.linalg.eigvals(A).real.max(axis=-1)[:, None, None] * np.eye(m)
    A *= (np.asarray(norms) / np.abs(A).sum(axis=-2).max(axis=-1))[:, None, None]
    return A


def _expm_extended(a):
    """exp(a) by scaled Taylor series and squaring in extended precision (np.longdouble)."""
    a = np.asarray(a, dtype=np.longdouble)
    nrm = float(np.abs(a).sum(axis=-2).max())
    s = max(0, int(np.ceil(np.log2(nrm / 0.01)))) if nrm > 0 else 0
    b = a / np.longdouble(2) ** s
    e = np.eye(a.shape[-1], dtype=np.longdouble)
    term = e.copy()
    for k in range(1, 30):
        term = term @ b / np.longdouble(k)
        e = e + term
    for _ in range(s):
        e = e @ e
    return e


NORMS = np.logspace(-6, 3, 19)  # 1e-6 ... 1e3, half a decade apart, in ONE stack (per-matrix scaling)


def _rel_err(E, R):
    R = np.asarray(R, dtype=np.longdouble)
    num = np.abs(np.asarray(E, dtype=np.longdouble) - R).sum(axis=-2).max(axis=-1)
    return (num / np.abs(R).sum(axis=-2).max(axis=-1)).astype(float)


@pytest.mark.parametrize("m", [2, 4, 6])
def test_expm_stack_vs_scipy(m):
    # Against scipy.linalg.expm the normwise relative difference is < 1e-12 up to
    # ||A|| ~ 1e2.  At ||A|| = 1e3 scipy's own error (measured against the extended
    # precision reference below) reaches 4e-12 for 2x2 matrices while ours stays
    # below 5e-13, so there the bound is the sum of both methods' error, 1e-11.
    rng = np.random.default_rng(10 + m)
    A = _random_stack(rng, m, NORMS)
    E = expm_stack(A)
    R = scipy.linalg.expm(A)
    err = _rel_err(E, R)
    bound = np.where(NORMS <= 1e2, 1e-12, 1e-11)
    assert np.all(err < bound), err


@pytest.mark.skipif(np.finfo(np.longdouble).eps > 1e-18, reason="np.longdouble is not extended precision here")
@pytest.mark.parametrize("m", [2, 4, 6])
def test_expm_stack_vs_extended_precision(m):
    # The engine's own promise (Taylor 16, truncation below round-off, then squarings):
    # relative error ~ unit round-off times the conditioning, < 1e-12 normwise over
    # 1e-6 <= ||A|| <= 1e3.
    rng = np.random.default_rng(20 + m)
    A = _random_stack(rng, m, NORMS)
    E = expm_stack(A)
    R = np.array([_expm_extended(a) for a in A])
    err = _rel_err(E, R)
    assert np.all(err < 1e-12), err
    # tiny norms: essentially exact (I + A)
    assert np.all(err[NORMS < 1e-2] < 1e-15)


def test_expm_stack_shapes_zero_and_complex():
    rng = np.random.default_rng(5)
    A = rng.normal(size=(2, 3, 4, 4))
    E = expm_stack(A)
    assert E.shape == A.shape
    np.testing.assert_allclose(E[1, 2], scipy.linalg.expm(A[1, 2]), rtol=1e-13, atol=1e-14)
    # exp(0) = I
    np.testing.assert_allclose(expm_stack(np.zeros((3, 2, 2))), np.broadcast_to(np.eye(2), (3, 2, 2)),
                               rtol=0, atol=2.3e-16)
    Z = rng.normal(size=(5, 3, 3)) + 1j * rng.normal(size=(5, 3, 3))
    np.testing.assert_allclose(expm_stack(Z), scipy.linalg.expm(Z), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("N", [1, 2, 3, 5, 8, 13, 64, 100])
def test_tree_product_vs_sequential(N):
    rng = np.random.default_rng(N)
    E = np.eye(3) + 0.3 * rng.normal(size=(N, 2, 3, 3))  # with a batch axis
    seq = E[0].copy()
    for k in range(1, N):
        seq = E[k] @ seq  # E_{N-1} ... E_1 E_0
    tree = tree_product(E.copy())
    scale = np.abs(seq).max()
    np.testing.assert_allclose(tree, seq, rtol=0, atol=1e-13 * scale * N)


def test_tree_product_order_matters():
    # non-commuting factors: the product must be E1 @ E0, not E0 @ E1
    E0 = np.array([[1.0, 1.0], [0.0, 1.0]])
    E1 = np.array([[1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_array_equal(tree_product(np.stack([E0, E1])), E1 @ E0)


# ---------------------------------------------------------------- engine plumbing
def test_bad_arguments():
    sys = FunctionSystem(_P_smooth, 1.0)
    with pytest.raises(flexstudy.ConfigError, match="method"):
        solve_floquet(sys, method="rk4")
    for steps in (0, -3, 2.5):
        with pytest.raises(flexstudy.ConfigError, match="steps"):
            solve_floquet(sys, steps=steps)
    for tol in (0.0, -1e-8, np.nan, None):
        with pytest.raises(flexstudy.ConfigError, match="tol"):
            solve_floquet(sys, tol=tol)
    assert set(METHODS) == {"magnus4", "magnus6"}
    assert [METHODS[k].order for k in ("magnus4", "magnus6")] == [4, 6]


def test_required_steps_rule(single_link_arm):
    sys = closed_loop(single_link_arm, TWO_PI, {"kp1": [1.0, 25.0, 25.0], "kd1": [0.5, 26.0, 300.0]})
    steps = required_steps(sys, 256, 12.0)
    assert steps.dtype.kind == "i"
    assert np.all(steps >= 256)
    t = (np.arange(512) + 0.5) * sys.period / 512
    rad = np.abs(np.linalg.eigvals(sys.P(t))).max(axis=(0, 2))
    # h * rho(P) <= theta on the sampling grid (up to the sampling, checked on a finer grid: 1%)
    assert np.all(sys.period / steps * rad <= 12.0 * 1.01)
    assert steps[2] > steps[1]  # stiffer gain set, more steps


def test_solve_floquet_groups_reassemble_in_batch_order(single_link_arm):
    gains = {"kp1": [25.0, 1.0, 5.0], "kd1": [300.0, 0.5, 7.0]}  # the first one needs many more steps
    res = flexstudy.floquet(single_link_arm, TWO_PI, gains)
    assert len(np.unique(res.steps_used)) >= 2
    assert res.steps == res.steps_used.max()
    for b in range(3):
        one = flexstudy.floquet(single_link_arm, TWO_PI, {k: [v[b]] for k, v in gains.items()})
        assert one.steps_used[0] == res.steps_used[b]
        np.testing.assert_allclose(res.monodromy[b], one.monodromy[0], rtol=1e-12, atol=1e-14)
        assert res.rho_max[b] == pytest.approx(one.rho_max[0], rel=1e-12)
    np.testing.assert_array_equal(flexstudy.rho_max(single_link_arm, TWO_PI, gains), res.rho_max)
    np.testing.assert_array_equal(flexstudy.multipliers(single_link_arm, TWO_PI, gains), res.multipliers)


def test_function_system_subset():
    A = np.stack([np.eye(2) * k for k in range(4)])
    sys = FunctionSystem(lambda t: np.broadcast_to(A, (len(t),) + A.shape), 1.0)
    assert sys.batch == 4
    sub = sys.subset([3, 1])
    assert sub.batch == 2
    t = np.array([0.0, 0.5])
    np.testing.assert_array_equal(sub.P(t)[0], A[[3, 1]])
    np.testing.assert_array_equal(sub.trace(t)[1], [6.0, 2.0])
    np.testing.assert_array_equal(sub.subset([1]).P(t)[0, 0], A[1])


# ---------------------------------------------------------------- (f) non-finite P
def _P_nan(t):
    out = _P_known(t)
    out[len(t) // 2, 1, 1] = np.nan
    return out


def _P_inf(t):
    out = _P_known(t)
    out[len(t) // 2, 1, 1] = np.inf
    return out


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("P", [_P_nan, _P_inf], ids=["nan", "inf"])
def test_non_finite_P_raises_numerical_error(P):
    # numpy warns (invalid value in cast / matmul) on the way; those warnings are
    # ignored here, see test_non_finite_P_under_warnings_as_errors for the strict case
    with pytest.raises(NumericalError, match="case Omega=7 XYZ"):
        monodromy(P, TWO_PI, 16, context="case Omega=7 XYZ")


def test_non_finite_P_under_warnings_as_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(NumericalError, match="XYZ"):
            monodromy(_P_nan, TWO_PI, 16, context="XYZ")


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_non_finite_P_automatic_steps():
    with pytest.raises(NumericalError, match="XYZ"):
        solve_floquet(FunctionSystem(_P_nan, TWO_PI), context="XYZ")
    with pytest.raises(NumericalError, match="XYZ"):
        required_steps(FunctionSystem(_P_nan, TWO_PI), context="XYZ")


# ---------------------------------------------------------------- (g) single-link, Table III
SL_KP = np.array([1.0, 5.0, 25.0])  # Table II
SL_KD = np.array([0.5, 7.0, 26.0])
TABLE_III_RHO = np.array(PAPERS["single_link_2023"]["first_iteration"]["rho_max"])  # printed


def _sl_table_ii_gains():
    # the L9 array restricted to 2 columns is the full 3x3 factorial in row order (1,1), (1,2), ...
    kp = np.repeat(SL_KP, 3)
    kd = np.tile(SL_KD, 3)
    return {"kp1": kp, "kd1": kd}


@pytest.fixture(scope="module")
def sl_table_iii(single_link_arm):
    gains = _sl_table_ii_gains()
    return (
        flexstudy.floquet(single_link_arm, TWO_PI, gains),
        flexstudy.floquet(single_link_arm, TWO_PI, gains, steps=4096, method="magnus6"),
    )


def test_single_link_table_iii_converged(sl_table_iii, single_link_arm):
    res, ref = sl_table_iii
    # Default engine (numerics.tol = 1e-10) against magnus6 with 4096 steps (error ~1e-15;
    # it agrees with its own 2048-step partner to ~1e-14): the true error is below tol.
    tol = single_link_arm.numerics["tol"]
    assert np.all(ref.error_estimate < 1e-13)
    bound = tol * np.maximum(1.0, ref.rho_max)  # absolute up to |rho| = 1, relative above
    assert np.all(np.abs(res.rho_max - ref.rho_max) < bound)
    assert np.all(res.error_estimate <= bound)
    assert_liouville(res)
    assert_liouville(ref)
    assert np.all(res.liouville_residual < 1e-9)


def test_single_link_table_iii_paper(sl_table_iii):
    res, _ = sl_table_iii
    # the paper's Table III to 1.5% (observed: at most 0.37%, trial 1)
    np.testing.assert_allclose(res.rho_max, TABLE_III_RHO, rtol=0.015)


def test_l9_two_columns_is_full_factorial():
    d = l9_array(2)
    g = _sl_table_ii_gains()
    np.testing.assert_array_equal(SL_KP[d[:, 0]], g["kp1"])
    np.testing.assert_array_equal(SL_KD[d[:, 1]], g["kd1"])


# ---------------------------------------------------------------- (h) T-R arm, Table 4
TR_LEVELS = {  # T-R paper, Table 3
    "kp1": [0.1, 3.0, 10.0],
    "kp2": [0.01, 0.2, 25.0],
    "kd1": [0.01, 5.0, 30.0],
    "kd2": [0.01, 0.1, 35.0],
}
TABLE_4_RHO = np.array(PAPERS["tr_2022"]["first_iteration"]["rho_max"])  # printed


def _tr_table_3_gains(arm):
    d = l9_array(4)
    assert list(TR_LEVELS) == arm.gain_names
    return {k: np.array(v)[d[:, i]] for i, (k, v) in enumerate(TR_LEVELS.items())}


@pytest.fixture(scope="module")
def tr_table_4(tr_arm):
    return flexstudy.floquet(tr_arm, np.pi, _tr_table_3_gains(tr_arm))


def test_tr_table_4_paper(tr_table_4, tr_table4_trials_7_9_dop853):
    rho = tr_table_4.rho_max
    agree = [0, 1, 2, 3, 4, 5, 7]  # trials 1-6 and 8: within 0.5% (observed <= 0.008%)
    np.testing.assert_allclose(rho[agree], TABLE_4_RHO[agree], rtol=0.005)
    # Known discrepancy: trials 7 and 9 (kp1 = 10) give 0.8288 and 0.8934 here against the
    # printed 0.8405 and 0.9473 (-1.4% and -5.7%).  Our values agree with an independent
    # integration of the same model (scipy DOP853, rtol 1e-12; observed <= 3e-11), see
    # docs/tr_discrepancies.md for the cause.
    for j, ref in zip((6, 8), tr_table4_trials_7_9_dop853):
        assert abs(rho[j] / TABLE_4_RHO[j] - 1.0) > 0.01
        assert rho[j] == pytest.approx(ref, abs=1e-9)


def test_tr_table_4_liouville(tr_arm, tr_table_4):
    assert_liouville(tr_table_4)
    # magnus4 has no stiffness rule: the stiff trials 3, 4 and 8 (kd2 = 35) get their steps from
    # the error estimate, fewer than h rho(P) <= theta would ask (~47000), and keep the Liouville
    # identity (step determinants from the Taylor factors)
    steps = tr_table_4.steps_used
    assert np.all(steps >= 2 * tr_arm.numerics["min_steps"])
    gains = {g: np.asarray(v)[[2, 3, 7]] for g, v in _tr_table_3_gains(tr_arm).items()}
    rule = required_steps(closed_loop(tr_arm, np.pi, gains), theta=tr_arm.numerics["stiffness_theta"])
    assert np.all(rule > 40000)
    assert np.all(steps[[2, 3, 7]] < rule)
    assert np.all(tr_table_4.error_estimate <= tr_arm.numerics["tol"])


@pytest.mark.slow
def test_tr_table_4_converged(tr_arm, tr_table_4):
    # Reference: magnus6 with twice the steps each trial used (and its own half-step partner
    # within 1e-12); the true error of the default engine is below numerics.tol = 1e-10,
    # the stiff trials 3, 4, 8 (kd2 = 35) included.  (About 10 s.)
    ref = _converged_rho(tr_arm, np.pi, _tr_table_3_gains(tr_arm), tr_table_4.steps_used, tr_arm.numerics["tol"])
    np.testing.assert_array_less(np.abs(tr_table_4.rho_max - ref), tr_arm.numerics["tol"])


# ---------------------------------------------------------------- (i) independent stiff check
def test_stiff_trial_against_radau(single_link_arm):
    # Table III trial 9 (kp1 = 25, kd1 = 26): Phi(T) by scipy's implicit Radau IIA
    # integrating the 2n columns, |rho|max to 1e-6 (observed 4e-11)
    gains = {"kp1": [25.0], "kd1": [26.0]}
    sys = closed_loop(single_link_arm, TWO_PI, gains)
    m = 2 * single_link_arm.n

    def rhs(t, x):
        return (sys.P(np.array([t]))[0, 0] @ x.reshape(m, m)).ravel()

    def jac(t, x):
        return np.kron(sys.P(np.array([t]))[0, 0], np.eye(m))

    sol = solve_ivp(rhs, (0.0, sys.period), np.eye(m).ravel(), method="Radau", rtol=1e-10, atol=1e-12, jac=jac)
    assert sol.success
    rho_ref = np.abs(np.linalg.eigvals(sol.y[:, -1].reshape(m, m))).max()
    res = flexstudy.floquet(single_link_arm, TWO_PI, gains)
    assert res.rho_max[0] == pytest.approx(rho_ref, abs=1e-6)


# ---------------------------------------------------------------- (j) the papers' optimal gains
@pytest.mark.parametrize(
    "omega, gains",
    [
        (np.pi, tuple(PAPERS["tr_2022"]["gains"]["1pi"].values())),  # T-R Table 7
        (TWO_PI, tuple(PAPERS["tr_2022"]["gains"]["2pi"].values())),
    ],
    ids=["pi", "2pi"],
)
def test_tr_table_7_gains(tr_arm, omega, gains):
    res = flexstudy.floquet(tr_arm, omega, dict(zip(tr_arm.gain_names, ([g] for g in gains))))
    assert res.rho_max[0] == pytest.approx(0.400, abs=0.002)
    assert_liouville(res)


def test_single_link_optimal_gains(single_link_arm):
    # eq. (53): kp1 = 37.1617, kd1 = 29.241 at Omega = 2 pi -> rho_1 = 0.3
    res = flexstudy.floquet(single_link_arm, TWO_PI, {k: [v] for k, v in PAPERS["single_link_2023"]["gains"]["2pi"].items()})
    assert res.rho_max[0] == pytest.approx(0.300, abs=0.002)
    assert_liouville(res)


def test_floquet_result_for_evaluate_protocol(single_link_arm):
    # run_taguchi needs rho_max, liouville_residual and steps_used of length B
    res = flexstudy.floquet(single_link_arm, TWO_PI, _sl_table_ii_gains())
    for name in ("rho_max", "liouville_residual", "steps_used", "log_det", "trace_integral"):
        assert getattr(res, name).shape == (9,)
    assert res.multipliers.shape == (9, 2 * single_link_arm.n)
    assert res.period == pytest.approx(1.0)


# ---------------------------------------------------------------- (k) the error estimate is honest
def _converged_rho(arm, omega, gains, steps_used, tol):
    """|rho|max by magnus6 at four times the accepted step count of each entry, and at least the
    count of its stiffness rule (h rho(P) <= theta, which magnus6 needs on the stiff loops).

    Its own error estimate (against its half-step partner) must be below tol / 100; the count is
    doubled (up to 4 times) until it is.
    """
    out = np.empty(len(steps_used))
    rule = required_steps(closed_loop(arm, omega, gains), theta=arm.numerics["stiffness_theta"], method="magnus6")
    ref_steps = np.maximum(4 * np.asarray(steps_used), rule)
    for n in np.unique(ref_steps):
        idx = np.where(ref_steps == n)[0]
        sub = {k: np.asarray(v)[idx] for k, v in gains.items()}
        for k in range(5):
            r = flexstudy.floquet(arm, omega, sub, steps=int(n) * 2**k, method="magnus6")
            if np.all(r.error_estimate < tol / 100 * np.maximum(1.0, r.rho_max)):
                break
        assert np.all(r.error_estimate < tol / 100 * np.maximum(1.0, r.rho_max)), r.error_estimate
        out[idx] = r.rho_max
    return out


def _random_gains(rng, ranges, count):
    return {k: rng.uniform(lo, hi, count) for k, (lo, hi) in ranges.items()}


SL_RANGES = {"kp1": (0.0, 50.0), "kd1": (0.0, 35.0)}
TR_RANGES = {"kp1": (0.0, 20.0), "kp2": (0.0, 1.0), "kd1": (0.0, 35.0), "kd2": (0.0, 0.5)}


@pytest.mark.parametrize("tol", [1e-7, 1e-10])
@pytest.mark.parametrize("method", ["magnus4", "magnus6"])
@pytest.mark.parametrize("omega_over_pi", [2.0, 6.0, 10.0])
def test_error_below_tol_single_link(single_link_arm, omega_over_pi, method, tol):
    rng = np.random.default_rng(int(omega_over_pi * 10) + (tol < 1e-8))
    gains = _random_gains(rng, SL_RANGES, 12)
    omega = omega_over_pi * np.pi
    res = flexstudy.floquet(single_link_arm, omega, gains, tol=tol, method=method)
    ref = _converged_rho(single_link_arm, omega, gains, res.steps_used, tol)
    bound = tol * np.maximum(1.0, ref)  # absolute up to |rho| = 1, relative above
    assert np.all(res.error_estimate <= bound)
    np.testing.assert_array_less(np.abs(res.rho_max - ref), bound)
    # log det of the computed Phi is the steps' Gauss quadrature of tr P: at coarse steps
    # (tol 1e-7) it carries that quadrature error (observed <= 1.4e-9), so the bound follows tol
    assert_liouville(res, atol=max(1e-9, tol / 10))


@pytest.mark.slow
@pytest.mark.parametrize("tol", [1e-7, 1e-10])
@pytest.mark.parametrize("omega_over_pi", [1.0, 4.0])
def test_error_below_tol_tr(tr_arm, omega_over_pi, tol):
    rng = np.random.default_rng(int(omega_over_pi) + 100 * (tol < 1e-8))
    gains = _random_gains(rng, TR_RANGES, 10)
    omega = omega_over_pi * np.pi
    res = flexstudy.floquet(tr_arm, omega, gains, tol=tol)
    ref = _converged_rho(tr_arm, omega, gains, res.steps_used, tol)
    bound = tol * np.maximum(1.0, ref)  # absolute up to |rho| = 1, relative above
    assert np.all(res.error_estimate <= bound)
    np.testing.assert_array_less(np.abs(res.rho_max - ref), bound)
    assert_liouville(res, atol=max(1e-9, tol / 10))


def test_steps_follow_tol(single_link_arm):
    # magnus4: error ~ N^-4, so 1000x tighter asks for ~1000^(1/4) = 5.6x the steps (from 1e-9: at
    # 1e-7 the count is the floor of the three-count verification, 64 = 4 min_steps)
    g = {"kp1": [20.0], "kd1": [10.0]}
    n = [int(flexstudy.floquet(single_link_arm, 6 * np.pi, g, tol=t).steps_used[0]) for t in (1e-9, 1e-12)]
    assert 3.0 <= n[1] / n[0] <= 10.0, n


def test_affine_and_function_systems_agree(tr_arm):
    # the engine's affine path (cached pieces) and its plain path (P(t) of the system)
    gains = _random_gains(np.random.default_rng(5), TR_RANGES, 4)
    sys = closed_loop(tr_arm, 2 * np.pi, gains)
    a = solve_floquet(sys, tol=1e-10)
    f = solve_floquet(FunctionSystem(sys.P, sys.period, sys.trace), tol=1e-10)
    assert isinstance(sys.affine(), AffineSystem)
    np.testing.assert_allclose(a.rho_max, f.rho_max, rtol=0, atol=2e-10)
    np.testing.assert_allclose(a.monodromy, f.monodromy, rtol=1e-8, atol=1e-10 * np.abs(f.monodromy).max())


def test_batch_entries_are_independent(single_link_arm):
    # a gain set's result does not depend on the rest of the batch (same steps, same value)
    gains = {"kp1": np.array([3.0, 30.0, 12.0]), "kd1": np.array([1.0, 20.0, 2.0])}
    full = flexstudy.floquet(single_link_arm, 4 * np.pi, gains)
    for b in range(3):
        one = flexstudy.floquet(single_link_arm, 4 * np.pi, {k: v[b:b + 1] for k, v in gains.items()})
        assert one.steps_used[0] == full.steps_used[b]
        assert one.rho_max[0] == pytest.approx(full.rho_max[b], rel=1e-13, abs=1e-15)


def test_propagators_compose_to_monodromy(single_link_arm):
    sys = closed_loop(single_link_arm, 6 * np.pi, {"kp1": [20.0], "kd1": [6.0]})
    G = propagators(sys, 0.0, sys.period, 16, 64)
    assert G.shape == (1, 16, 4, 4)
    phi = tree_product(G[0])
    ref = solve_floquet(sys, steps=1024).monodromy[0]
    np.testing.assert_allclose(phi, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_unstable_loop_relative_tolerance(tr_arm):
    """An exploding closed loop (the negative kd2 of the T-R level rule, |rho|max ~ 1e81) is
    resolved to ``tol`` relative, in a modest step count, not to an absolute 1e-10 (which once
    took 1 048 576 steps); checked against a fixed 4x finer magnus6 run."""
    g = {"kp1": [6.5], "kp2": [0.2], "kd1": [17.5], "kd2": [-0.035]}
    sys = closed_loop(tr_arm, np.pi, g)
    res = solve_floquet(sys, tol=1e-10)
    assert res.rho_max[0] > 1e60
    assert res.steps_used[0] <= 16384
    assert res.converged[0]
    ref = solve_floquet(sys, steps=4 * int(res.steps_used[0]), method="magnus6")
    assert abs(res.rho_max[0] / ref.rho_max[0] - 1.0) < 1e-9


def test_kernels_compile_into_the_cache_folder_and_say_so(tmp_path):
    # a fresh process with an empty cache folder writes the generic copy of the kernel template there
    # (size 2 is not specialised), compiles it, says so on stderr, and gets the exponential right; a
    # second process loads it (same file, same result, no compile message)
    import subprocess
    import sys

    code = ("import numpy as np, scipy.linalg\n"
            "from flexstudy.engine.expm import expm_stack\n"
            "a = np.array([[[0.3, -1.2], [2.0, -0.4]]])\n"
            "print(abs(expm_stack(a)[0] - scipy.linalg.expm(a[0])).max())\n")
    env = {**os.environ, "FLEXSTUDY_CACHE_DIR": str(tmp_path)}
    env.pop("FLEXSTUDY_SPECIALISE", None)
    said = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
        assert out.returncode == 0, out.stderr
        assert float(out.stdout) < 1e-14
        said.append("compiling the Floquet kernel for systems of any size, once per machine" in out.stderr)
    assert said == [True, False]
    files = list((tmp_path / "kernels").glob("flexstudy_kernels_generic_*.py"))
    assert len(files) == 1 and "\nM = " not in files[0].read_text().split("def _mm")[0]


def test_generic_source_reads_the_size_in_every_function_that_uses_it():
    # the generic copy assigns M from the arguments in each function of the template that uses M, and
    # nowhere else defines it (a function added to the template without an entry in _SIZE_OF fails)
    import ast

    from flexstudy.engine import kernels as K

    tree = ast.parse(K._generic_source())
    assert not any(isinstance(n, ast.Assign) and any(getattr(t, "id", None) == "M" for t in n.targets)
                   for n in tree.body)
    for fn in (n for n in tree.body if isinstance(n, ast.FunctionDef)):
        uses = any(isinstance(n, ast.Name) and n.id == "M" for n in ast.walk(fn))
        assigns = any(isinstance(n, ast.Assign) and any(getattr(t, "id", None) == "M" for t in n.targets)
                      for n in fn.body)
        assert uses == assigns, fn.name


def _kernel_outputs(mod, m, seed):
    # every path of the entry points: affine and by values, Magnus 4 and 6, whole product and groups,
    # real and complex exponentials
    from flexstudy.engine.kernels import NO_COEF, no_values

    rng = np.random.default_rng(seed)
    L, b = 24, 3
    G = rng.standard_normal((L, 3, 3, m, m)) * 0.4
    coef = rng.standard_normal((b, 3))
    res = []
    for method, nn in ((4, 2), (6, 3)):
        Gm = np.ascontiguousarray(G[:, :nn])
        V = np.ascontiguousarray(np.einsum("ec,kqcij->ekqij", coef, Gm))
        for group in (0, 8):
            for args in ((coef, Gm, no_values(m)), (NO_COEF, no_values(m), V)):
                phi, ld = np.tile(np.eye(m), (b, 1, 1)), np.zeros(b)
                out = np.zeros((b, L // 8 if group else 0, m, m))
                mod.propagate(*args, 0.05, method, 0, group, phi, ld, out, True)
                res += [phi, ld, out]
    a = rng.standard_normal((4, m, m)) * np.array([0.1, 1.0, 5.0, 40.0])[:, None, None]
    for x in (a, a + 1j * rng.standard_normal(a.shape)):
        e = np.empty_like(x)
        mod.expm_many(x, e)
        res.append(e)
    return res


@pytest.mark.parametrize("m", sorted(__import__("flexstudy.engine.kernels", fromlist=["SPECIALISED"]).SPECIALISED))
def test_specialised_and_generic_kernels_are_bit_identical(m):
    # the set of specialised sizes trades compilation time for speed only: a specialised kernel and
    # the generic one give the same bits on every path (no FMA contraction, same operation order)
    from flexstudy.engine import kernels as K

    spec = K.kernels(m)
    gen = K._generic()
    assert spec.propagate is not gen.propagate
    for x, y in zip(_kernel_outputs(spec, m, m), _kernel_outputs(gen, m, m)):
        assert np.array_equal(x, y)


def test_specialise_setting_is_validated(monkeypatch):
    from flexstudy.engine import kernels as K

    monkeypatch.setenv(K.SPECIALISE_ENV, "4, 12")
    assert K.specialised_sizes() == {4, 12}
    monkeypatch.setenv(K.SPECIALISE_ENV, "none")
    assert K.specialised_sizes() == frozenset()
    monkeypatch.setenv(K.SPECIALISE_ENV, "four")
    with pytest.raises(ValueError, match="FLEXSTUDY_SPECIALISE.*'four'"):
        K.specialised_sizes()


@pytest.mark.parametrize("m", [1, 3, 4, 6, 9])
def test_written_out_product_is_the_templates_loop(m):
    # the generated _mm of each size (what the kernels compile) equals a @ b to rounding, as plain
    # Python arithmetic: a wrong index in the generator fails here for some size
    from flexstudy.engine.kernels import _mm_source

    from flexstudy.engine._fma import fma

    src = _mm_source(m).replace("@njit", "# @njit")
    ns = {"fma": fma}
    exec(src, ns)
    rng = np.random.default_rng(m)
    a, b = rng.standard_normal((2, m, m))
    out = np.empty((m, m))
    ns["_mm"](a, b, out)
    assert np.abs(out - a @ b).max() <= 1e-14 * m
    assert src.count("out[") == m * m


def test_a_wrong_kernel_is_refused_before_use(monkeypatch):
    # _self_check compares a loaded kernel with scipy: a kernel whose step exponential is off (here the
    # product left at the identity for the large step) raises with the file named, instead of
    # producing results
    from flexstudy.engine import kernels as K

    mod = K.kernels(4)

    class Broken:
        def propagate(self, coef, G, V, h, *rest):
            mod.propagate(coef, G, V, h, *rest)
            if h > 1.0:
                rest[3][:] = np.eye(4)

    with pytest.raises(RuntimeError, match="disagrees with scipy"):
        K._self_check(Broken(), 4, "kernel.py")
    K._self_check(mod, 4, "kernel.py")  # the real one passes


def test_observed_order_recovers_the_model_order():
    # differences of a model error C N^-q: successive differences between counts N0 < N1 < N2 give
    # back q (closed form for equal ratios, bisection otherwise), 1 on a sign change, p undetermined
    from flexstudy.engine.floquet import _observed_order

    def diffs(q, n0, n1, n2, c=3.0):
        e = [c * n ** -q for n in (n0, n1, n2)]
        return e[0] - e[1], e[1] - e[2]

    cases = [(4.0, 16, 32, 64), (4.0, 32, 256, 704), (2.5, 16, 32, 256), (1.3, 64, 128, 1024)]
    d1 = np.array([diffs(*c)[0] for c in cases])
    d2 = np.array([diffs(*c)[1] for c in cases])
    r1 = np.array([c[2] / c[1] for c in cases])
    r2 = np.array([c[3] / c[2] for c in cases])
    q = _observed_order(d1, r1, d2, r2, 4, 4)
    assert np.allclose(q, [c[0] for c in cases], atol=2e-3)
    odd = _observed_order(np.array([1e-6, 1e-6, np.nan]), 2.0, np.array([-1e-7, 0.0, 1e-7]), 2.0, 4, 4)
    assert odd.tolist() == [1.0, 4.0, 4.0]


@pytest.mark.parametrize("m", [1, 4, 6, 9])
def test_written_out_node_sums_are_the_templates_loop(m):
    # the generated _assemble (P at the Gauss nodes of an affine system, sum_c coef[e, c] G[k, q, c])
    # equals the sum by numpy for every node, entry and step
    from flexstudy.engine.kernels import _assemble_source

    from flexstudy.engine._fma import fma

    ns = {"fma": fma}
    exec(_assemble_source(m).replace("@njit", "# @njit"), ns)
    rng = np.random.default_rng(10 + m)
    coef = rng.standard_normal((3, 4))
    G = rng.standard_normal((5, 2, 4, m, m))
    buf = np.empty((2, m, m))
    for e in range(3):
        for k in range(5):
            ns["_assemble"](coef, G, e, k, buf)
            assert np.abs(buf - np.einsum("c,qcij->qij", coef[e], G[k])).max() <= 1e-14
