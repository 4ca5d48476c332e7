"""Periodic response of the forced closed loop (flexstudy.response.periodic)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flexstudy
from flexstudy import ConfigError, UnstableError
from flexstudy.engine.linsys import closed_loop
from flexstudy.papers.reference import PAPERS
from flexstudy.response.periodic import periodic_response, transient_response
from reference_monodromy import scipy_rho_max

TWO_PI = 2.0 * np.pi

# gains near the papers' Table VI (single link) and Table 7 (T-R)
CASES = {
    "sl_2pi": ("single_link", TWO_PI, (37.1192, 29.2008)),
    "sl_6pi": ("single_link", 6.0 * np.pi, (22.2910, 6.7290)),
    "sl_10pi": ("single_link", 10.0 * np.pi, (20.2156, 5.4451)),
    "tr_pi": ("tr", np.pi, (5.356, 0.02285, 12.34, 0.03923)),
}

# Magnus steps between output points: the arm files' periodic_substeps = 64.  At Omega = 2 pi
# 16 substeps (6400 steps per period) would leave a relative error of 5e-5 in the hub velocity
# (the elastic mode is resolved with h * omega_e ~ 0.1 and the hub velocity amplitude is only
# 3e-3 rad/s); 64 bring it to 2e-7 (test_16_substeps_are_not_enough_sl_2pi).


@pytest.fixture(scope="module")
def arms(single_link_arm, tr_arm):
    return {"single_link": single_link_arm, "tr": tr_arm}


def _gains(arm, values):
    return dict(zip(arm.gain_names, values))


def _radau(sys, x0, t_eval):
    """The forced closed loop integrated from x0 by scipy's Radau IIA (rtol 1e-11, atol 1e-14)."""

    def rhs(t, x):
        tt = np.array([t])
        return sys.P(tt)[0, 0] @ x + sys.f(tt)[0]

    def jac(t, x):
        return sys.P(np.array([t]))[0, 0]

    sol = solve_ivp(rhs, (t_eval[0], t_eval[-1]), x0, method="Radau", rtol=1e-11, atol=1e-14,
                    t_eval=t_eval, jac=jac)
    assert sol.success
    return sol.y.T


@pytest.fixture(scope="module")
def solved(arms):
    """Per case: (arm, omega, gains, response, Radau solution on the output grid)."""
    cache = {}

    def get(case):
        if case not in cache:
            name, omega, values = CASES[case]
            arm = arms[name]
            gains = _gains(arm, values)
            pr = periodic_response(arm, omega, gains)  # the arm file's substeps
            sys = closed_loop(arm, omega, gains)
            x0 = np.concatenate([pr.y[0], pr.dy[0]])
            cache[case] = (arm, omega, gains, pr, _radau(sys, x0, pr.t))
        return cache[case]

    return get


@pytest.mark.parametrize("case", list(CASES))
def test_periodic_response_is_periodic(solved, case):
    arm, omega, _, pr, _ = solved(case)
    n = arm.n
    assert pr.t.shape == (401,) and pr.t[0] == 0.0
    assert pr.t[-1] == pytest.approx(TWO_PI / omega, rel=1e-15)
    assert pr.y.shape == pr.dy.shape == pr.ddy.shape == (401, n)
    assert pr.rho_max < 1.0
    assert pr.relative_periodicity_residual < 1e-9
    X = np.hstack([pr.y, pr.dy])
    assert pr.periodicity_residual == pytest.approx(np.abs(X[-1] - X[0]).max(), rel=1e-12, abs=1e-300)
    assert arm.numerics["periodic_substeps"] == 64
    assert pr.steps >= 400 * 64


@pytest.mark.parametrize("case", list(CASES))
def test_periodic_response_solves_the_ode(solved, case):
    # Independent check: from x(0) the forced system integrated by Radau reproduces every
    # state on the output grid, each relative to its own amplitude, to 1e-6 (observed <= 2e-7;
    # Radau with rtol 1e-11 agrees with DOP853 at rtol 1e-13 to 8e-10).
    arm, _, _, pr, ref = solved(case)
    X = np.hstack([pr.y, pr.dy])
    amp = np.abs(X).max(axis=0)
    assert np.all(amp > 0)
    err = np.abs(ref - X).max(axis=0) / amp
    assert np.all(err < 1e-6), err
    # and the Radau trajectory closes on itself after one period
    assert np.abs(ref[-1] - ref[0]).max() / amp.max() < 1e-6


def test_16_substeps_are_not_enough_sl_2pi(solved):
    # why the arm files ask for 64: 16 substeps miss the Radau reference by more than 1e-6
    # (observed 5e-5 in the hub velocity), the default 64 does not (test above)
    arm, omega, gains, _, ref = solved("sl_2pi")
    pr = periodic_response(arm, omega, gains, substeps=16)
    X = np.hstack([pr.y, pr.dy])
    err = np.abs(ref - X).max(axis=0) / np.abs(X).max(axis=0)
    assert np.max(err) > 1e-6, err


def test_periodic_response_converges_with_order_4(arms):
    # more substeps: error falls ~16x per doubling (Magnus-4), measured on the hub velocity
    name, omega, values = CASES["sl_2pi"]
    arm = arms[name]
    gains = _gains(arm, values)
    X = {}
    for s in (16, 32, 256):
        pr = periodic_response(arm, omega, gains, substeps=s)
        X[s] = np.hstack([pr.y, pr.dy])
    e16 = np.abs(X[16] - X[256]).max()
    e32 = np.abs(X[32] - X[256]).max()
    assert 12.0 < e16 / e32 < 20.0


@pytest.mark.parametrize("case", list(CASES))
def test_accelerations_satisfy_linear_equation(solved, case):
    # M_L ddy + (C_L + K_D) dy + (K_L + K_P) y = h_L on the grid
    arm, omega, gains, pr, _ = solved(case)
    M, C, K, h = arm.linear_matrices(pr.t, omega)
    kp, kd = arm.gain_matrices(gains)
    lhs = (np.einsum("tij,tj->ti", M, pr.ddy) + np.einsum("tij,tj->ti", C + kd[0], pr.dy)
           + np.einsum("tij,tj->ti", K + kp[0], pr.y))
    np.testing.assert_allclose(lhs, h, rtol=0, atol=1e-12 * np.abs(h).max())


@pytest.mark.parametrize("case", list(CASES))
def test_state_derivative_matches_state_equation(solved, case):
    # [dy; ddy] is the right-hand side P x + f of the first-order system on the grid
    # (P uses inv(M_L), ddy a solve with M_L: they differ by round-off times cond(M_L),
    # up to 1.2e4 for the T-R arm)
    arm, omega, gains, pr, _ = solved(case)
    sys = closed_loop(arm, omega, gains)
    n = arm.n
    xdot = np.einsum("tij,tj->ti", sys.P(pr.t)[:, 0], np.hstack([pr.y, pr.dy])) + sys.f(pr.t)
    np.testing.assert_array_equal(xdot[:, :n], pr.dy)
    np.testing.assert_allclose(pr.ddy, xdot[:, n:], rtol=0, atol=1e-10 * np.abs(pr.ddy).max())


def test_unstable_gains_raise(single_link_arm):
    # the uncontrolled single-link arm at Omega = 2 pi has |rho|max = 13.7839 (scipy DOP853 at
    # rtol 1e-12, independent of the Magnus engine)
    omega = TWO_PI
    rho = flexstudy.rho_max(single_link_arm, omega, {"kp1": [0.0], "kd1": [0.0]})[0]
    assert rho == pytest.approx(scipy_rho_max(single_link_arm, omega, {"kp1": 0.0, "kd1": 0.0}), rel=1e-9)
    with pytest.raises(UnstableError) as info:
        periodic_response(single_link_arm, omega, {"kp1": 0.0, "kd1": 0.0})
    msg = str(info.value)
    assert f"{omega:.6g}" in msg and "|rho|max" in msg and "13.78" in msg
    assert isinstance(info.value, flexstudy.NumericalError)


def test_points_argument(single_link_arm):
    pr = periodic_response(single_link_arm, 6.0 * np.pi, _gains(single_link_arm, CASES["sl_6pi"][2]), points=801)
    assert pr.t.shape == (801,) and pr.y.shape == (801, 2)
    base = periodic_response(single_link_arm, 6.0 * np.pi, _gains(single_link_arm, CASES["sl_6pi"][2]))
    # every other point of the finer grid is a point of the default grid
    np.testing.assert_allclose(pr.y[::2], base.y, rtol=0, atol=1e-7 * np.abs(base.y).max())
    with pytest.raises(ConfigError, match="points"):
        periodic_response(single_link_arm, 6.0 * np.pi, _gains(single_link_arm, CASES["sl_6pi"][2]), points=2)


def test_transient_response_homogeneous_is_monodromy(single_link_arm):
    # the homogeneous transient after one period is Phi(T) x0
    omega = 6.0 * np.pi
    gains = _gains(single_link_arm, CASES["sl_6pi"][2])
    x0 = np.array([1e-3, 2e-3, 0.0, 0.0])
    t, X = transient_response(single_link_arm, omega, gains, x0, periods=1.0, points_per_period=100)
    assert t.shape == (101,) and X.shape == (101, 4)
    # (a fixed, fine step count: the engine's tol bounds |rho|max, not every entry of Phi)
    phi = flexstudy.floquet(single_link_arm, omega, {k: [v] for k, v in gains.items()}, steps=4096).monodromy[0]
    np.testing.assert_allclose(X[-1], phi @ x0, rtol=0, atol=1e-8 * np.abs(x0).max())
    np.testing.assert_array_equal(X[0], x0)


def test_transient_response_forced_from_periodic_state(single_link_arm):
    # starting on the periodic solution, the forced transient stays on it
    omega = 6.0 * np.pi
    gains = _gains(single_link_arm, CASES["sl_6pi"][2])
    pr = periodic_response(single_link_arm, omega, gains)
    x0 = np.concatenate([pr.y[0], pr.dy[0]])
    t, X = transient_response(single_link_arm, omega, gains, x0, periods=1.0, points_per_period=400, forced=True)
    P = np.hstack([pr.y, pr.dy])
    assert t.shape == (401,)
    assert np.all(np.abs(X - P) <= 1e-7 * np.abs(P).max(axis=0))
    with pytest.raises(ConfigError, match="x0"):
        transient_response(single_link_arm, omega, gains, np.zeros(3))


def test_a_batch_of_gain_sets_is_rejected(single_link_arm):
    # one gain set only: the old code silently kept the first of a batch
    gains = {"kp1": [22.2910, 30.0], "kd1": [6.7290, 6.7290]}
    with pytest.raises(ConfigError, match=r"periodic_response: gain `kp1` must be one value .* got 2 values"):
        periodic_response(single_link_arm, 6.0 * np.pi, gains)
    with pytest.raises(ConfigError, match="transient_response: gain `kp1`"):
        transient_response(single_link_arm, 6.0 * np.pi, gains, np.zeros(4))
    one = periodic_response(single_link_arm, 6.0 * np.pi, {"kp1": [22.2910], "kd1": np.array([6.7290])})
    assert one.y.shape == (401, 2)


def _tr_pi_gains(kp1):
    g = dict(PAPERS["tr_2022"]["gains"]["1pi"])  # Table 7 at Omega = pi, |rho|max = 0.4
    g["kp1"] = kp1  # a slow prismatic root: multiplier exp(-kp1 / kd1 T) -> 1 as kp1 -> 0
    return g


def _cond_bounds(arm, omega, gains):
    phi = flexstudy.floquet(arm, omega, {k: [v] for k, v in gains.items()}).monodromy[0]
    d = np.abs(1.0 - np.linalg.eigvals(phi))
    # cond(A) = s_max / s_min >= max|lambda(A)| / min|lambda(A)| for A = I - Phi
    return np.linalg.cond(np.eye(phi.shape[0]) - phi), d.max() / d.min()


@pytest.mark.parametrize("kp1, ill", [(PAPERS["tr_2022"]["gains"]["1pi"]["kp1"], False), (1e-6, True)])
def test_condition_number_of_i_minus_phi(tr_arm, caplog, kp1, ill):
    gains = _tr_pi_gains(kp1)
    with caplog.at_level("WARNING", logger="flexstudy.response.periodic"):
        pr = periodic_response(tr_arm, np.pi, gains)
    direct, lower = _cond_bounds(tr_arm, np.pi, gains)
    # the same number from the homogeneous engine's Phi (not the augmented one) ...
    assert pr.condition_number == pytest.approx(direct, rel=1e-4)
    # ... and above the eigenvalue bound (1.04e7 >= 1.02e7 for kp1 = 1e-6)
    assert pr.condition_number >= lower * (1 - 1e-6)
    assert pr.ill_conditioned is ill
    assert ("ill-conditioned" in caplog.text) is ill
    if ill:
        assert pr.condition_number > 1e6 and 1.0 - pr.rho_max < 1e-6
    else:
        assert pr.condition_number < 10.0


def test_nearly_singular_i_minus_phi_raises(tr_arm):
    # |rho|max = 1 - 5e-14: cond(I - Phi) ~ 1e11 > CONDITION_MAX, no periodic solution returned
    with pytest.raises(flexstudy.NumericalError, match=r"cond\(I - Phi\) = .* ill-conditioned"):
        periodic_response(tr_arm, np.pi, _tr_pi_gains(1e-12))


def test_periodic_table_reports_the_condition_number(single_link_arm):
    from flexstudy.design.study import periodic_table

    df, meta = periodic_table(single_link_arm, 6.0 * np.pi, {"kp1": 22.2910, "kd1": 6.7290})
    assert df["condition_number"].nunique() == 1
    assert df["condition_number"].iloc[0] == meta["condition_number"] >= 1.0
    assert meta["ill_conditioned"] is False
