"""The nonlinear closed loop (flexstudy.response.nonlinear): energy balance of the equations of motion,
agreement with the linearization as the perturbation shrinks, periodicity of the settled
solution, and the verification table."""

import copy
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flexstudy
from flexstudy.models.arms import read_yaml
from flexstudy.response.nonlinear import closed_loop_rhs, nonlinear_settings, nonlinear_table, simulate_nonlinear, \
    verification_rows, verification_table
from flexstudy.response.periodic import periodic_response
from flexstudy.design.study import inverse_table, periodic_table

ARMS_DIR = Path(__file__).parents[1] / "config" / "arms"
SINGLE_LINK_FILE = ARMS_DIR / "single_link.yaml"
TR_FILE = ARMS_DIR / "tr_manipulator.yaml"

# designed gains of the default study (results/*/gains), rounded; |rho|max ~ 0.4
SL_10PI = (10 * np.pi, {"kp1": 20.2156, "kd1": 5.44508})
TR_4PI = (4 * np.pi, {"kp1": 13.3714, "kp2": 0.194126, "kd1": 11.6575, "kd2": 0.0889450})


def _arm(path, **params):
    data = read_yaml(path)
    data["parameters"].update(params)
    return flexstudy.arm_from_dict(data, str(path))


# -- (a) energy balance of the equations of motion ------------------------------------------


def _energy(arm, q, qd):
    kin = 0.5 * np.einsum("ti,tij,tj->t", qd, arm.mass(q), qd)
    return kin, arm.potential(q)


@pytest.mark.parametrize("path, q0, qd0, drags", [
    (SINGLE_LINK_FILE, [np.pi / 3, 0.01], [1.0, 0.0], ("drag",)),
    (TR_FILE, [0.01, 0.3, 0.005], [0.1, 1.0, 0.0], ("drag_1", "drag_2")),
], ids=["single_link", "tr_manipulator"])
@pytest.mark.parametrize("damped", [False, True], ids=["undamped", "damped"])
def test_energy_balance_of_the_free_arm(path, q0, qd0, drags, damped):
    """Q = 0 (no actuator, no control): T + V is conserved without drag, and T + V + the work
    of the joint drag is conserved with it, over a quarter of a second (tens of elastic cycles)."""
    arm = _arm(path, **({} if damped else {d: 0.0 for d in drags}))
    n, a = arm.n, arm.n_actuated
    alpha = np.array([arm.params[d] for d in drags]) if damped else np.zeros(a)
    assert damped == bool(np.any(alpha > 0))

    def rhs(t, z):
        q, qd = z[None, :n], z[None, n:2 * n]
        qdd = np.linalg.solve(arm.mass(q)[0], -arm.bias(q, qd)[0])
        return np.concatenate([qd[0], qdd, [alpha @ qd[0, :a] ** 2]])  # last: dissipated energy

    z0 = np.concatenate([q0, qd0, [0.0]])
    sol = solve_ivp(rhs, (0.0, 0.25), z0, method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True)
    assert sol.status == 0
    z = sol.sol(np.linspace(0.0, 0.25, 1001)).T
    kin, pot = _energy(arm, z[:, :n], z[:, n:2 * n])
    total = kin + pot + z[:, -1]
    scale = kin.max()
    assert np.max(np.abs(total - total[0])) < 1e-8 * scale
    # the test is not vacuous: kinetic and potential energy are exchanged at the level of the total
    assert np.ptp(kin) > 1e-2 * scale and np.ptp(pot) > 1e-2 * scale
    if damped:
        assert z[-1, -1] > 1e-4 * scale


def test_potential_gradient_is_the_static_part_of_the_bias(single_link_arm, tr_arm):
    """dV/dq equals b(q, 0) (gravity + elastic forces; drag and Coriolis vanish at rest)."""
    rng = np.random.default_rng(1)
    for arm, spread in ((single_link_arm, [1.0, 0.02]), (tr_arm, [0.05, 1.0, 0.01])):
        q = rng.normal(size=(5, arm.n)) * spread
        h = 1e-6 * np.asarray(spread)
        grad = np.stack([(arm.potential(q + h[i] * np.eye(arm.n)[i]) - arm.potential(q - h[i] * np.eye(arm.n)[i]))
                         / (2 * h[i]) for i in range(arm.n)], axis=1)
        b0 = arm.bias(q, np.zeros_like(q))
        np.testing.assert_allclose(grad, b0, rtol=1e-7, atol=1e-9 * np.abs(b0).max())


# -- (b) agreement with the linearization as the perturbation shrinks ------------------------


def _relative_errors(arm, omega, gains, s, linear):
    """Componentwise max|x_nl - s x_lin| / max|s x_lin| of the settled loop with forcing scale s."""
    X = np.hstack([linear.y, linear.dy])
    res = simulate_nonlinear(arm, omega, gains, s * X[0], periods=40, rtol=1e-10, atol=s * 1e-12,
                             forcing_scale=s)
    assert res.converged and res.settle_residual < 1e-7
    Xn = np.hstack([res.y, res.dy])
    return np.max(np.abs(Xn - s * X), axis=0) / np.max(np.abs(s * X), axis=0)


@pytest.mark.parametrize("path, case", [(SINGLE_LINK_FILE, SL_10PI), (TR_FILE, TR_4PI)],
                         ids=["single_link_10pi", "tr_4pi"])
def test_nonlinear_minus_linear_is_second_order(path, case):
    """Shrinking the forcing s = 0.1 -> 0.001 (100x) with the linear operator unchanged makes
    ||y_nl - y_lin|| / ||y_lin|| fall 100x (the absolute difference 10^4x) in every coordinate.

    ``forcing_scale`` feeds forward a fraction 1 - s of the rigid-motion residual of the elastic
    rows, so the linear system about q^R keeps its matrices and gets the forcing s h_L: its
    response is exactly s times the physical one.  Scaling the amplitude or gravity instead would
    also shrink the g- and q^R-dependent terms of K_L and C_L, and an error in them would then be
    second order too and go unnoticed.
    """
    arm = flexstudy.load_arm(path)
    omega, gains = case
    linear = periodic_response(arm, omega, gains)
    assert linear.rho_max < 0.6
    big = _relative_errors(arm, omega, gains, 0.1, linear)
    small = _relative_errors(arm, omega, gains, 0.001, linear)
    assert np.all(big > 1e-4)  # the nonlinearity is visible at s = 0.1 ...
    ratio = big / small
    assert np.all((ratio > 90) & (ratio < 110)), ratio  # ... and second order


def test_an_inconsistent_linearization_is_detected(single_link_arm):
    """The same check fails when one term of K_L (the centrifugal softening of the link) is dropped."""
    class Broken(type(single_link_arm)):
        def linear_matrices(self, t, omega):
            M, C, K, h = super().linear_matrices(t, omega)
            qd = self.fundamental(t, omega)[1][:, 0]
            _, m_ee = self._blocks()
            K[:, 1:, 1:] += (qd**2)[:, None, None] * m_ee
            return M, C, K, h

    broken = copy.copy(single_link_arm)
    broken.__class__ = Broken
    omega, gains = SL_10PI
    linear = periodic_response(broken, omega, gains)
    big = _relative_errors(broken, omega, gains, 0.1, linear)
    small = _relative_errors(broken, omega, gains, 0.001, linear)
    assert np.max(big / small) < 3.0
    assert np.max(small) > 1e-3


# -- (c) the settled nonlinear solution ----------------------------------------------------


@pytest.fixture(scope="module")
def settled(single_link_arm):
    omega, gains = SL_10PI
    per, _ = periodic_table(single_link_arm, omega, gains)
    nl, meta = nonlinear_table(single_link_arm, omega, gains, per)
    return single_link_arm, omega, gains, per, nl, meta


def test_settled_solution_is_periodic(settled):
    """Settle residual below 1e-8, and an independent Radau integration of one period from the
    returned initial state reproduces the returned period and comes back to its start."""
    arm, omega, gains, per, nl, meta = settled
    n = arm.n
    assert meta["converged"] and meta["stop"] == "settled" and meta["settle_residual"] < 1e-8
    assert 1 < meta["periods"] < 20
    cols = [f"y{i + 1}" for i in range(n)] + [f"dy{i + 1}" for i in range(n)]
    X = nl[cols].to_numpy()
    t = nl["t"].to_numpy()
    assert t.size == len(per) and np.allclose(t, per["t"]) and t[-1] == pytest.approx(2 * np.pi / omega)
    rhs, _ = closed_loop_rhs(arm, omega, gains)
    ref = solve_ivp(rhs, (0.0, t[-1]), X[0], method="Radau", t_eval=t, rtol=1e-11, atol=1e-13, vectorized=True)
    amp = np.abs(X).max(axis=0)
    assert np.max(np.abs(ref.y.T - X) / amp) < 1e-6
    assert np.max(np.abs(ref.y[:, -1] - ref.y[:, 0]) / amp) < 1e-7
    # and it is a different orbit from the linear one (the check is not trivially satisfied)
    assert np.max(np.abs(X - per[cols].to_numpy()) / amp) > 1e-3


def test_nonlinear_table_columns(settled):
    arm, omega, gains, per, nl, meta = settled
    qR = arm.fundamental(nl["t"].to_numpy(), omega)[0]
    y = nl[["y1", "y2"]].to_numpy()
    xe, ye = arm.tip(qR + y)
    np.testing.assert_allclose(nl["x_E"], xe)
    np.testing.assert_allclose(nl["y_E"], ye)
    law = arm.rigid_actuator_forces(nl["t"].to_numpy(), omega)[:, 0] - gains["kp1"] * nl["y1"] - gains["kd1"] * nl["dy1"]
    np.testing.assert_allclose(nl["tau1"], law, rtol=1e-12, atol=1e-12)
    assert {"ddy1", "ddy2", "omega", "periods", "settle_residual", "converged", "rho_max"} <= set(nl.columns)
    assert np.isfinite(nl.select_dtypes("number").to_numpy()).all()


def test_verification_rows(settled):
    arm, omega, gains, per, nl, meta = settled
    inv = inverse_table(arm, omega, per)
    row = verification_rows(arm, "single_link", "10pi", per, inv, nl)
    assert len(row) == 1
    r = row.iloc[0]
    assert r["study"] == "single_link" and r["case"] == "10pi" and r["omega_over_pi"] == pytest.approx(10)
    assert r["max_abs_diff_y1"] == pytest.approx(np.max(np.abs(nl["y1"] - per["y1"])))
    assert r["rel_diff_y2"] == pytest.approx(r["max_abs_diff_y2"] / np.max(np.abs(per["y2"])))
    tip = np.hypot(nl["x_E"] - inv["x_E"], nl["y_E"] - inv["y_E"]).max()
    assert r["max_tip_diff_m"] == pytest.approx(tip)
    assert r["max_torque_diff_1"] == pytest.approx(np.max(np.abs(nl["tau1"] - inv["tau1"])))
    assert 0 < r["max_torque_diff_1"] < r["max_abs_tau_flex_1"]
    assert r["periods"] == meta["periods"] and r["converged"]
    with pytest.raises(flexstudy.ConfigError, match="time grid"):
        verification_rows(arm, "single_link", "10pi", per, inv, nl.iloc[::2])
    # rows of arms with more coordinates and actuators: the union of the columns, in order
    wide = row.assign(study="other", max_abs_y3=1.0, max_abs_diff_y3=0.1, rel_diff_y3=0.1,
                      max_abs_tau_flex_2=1.0, max_torque_diff_2=0.5)
    both = verification_table([row, wide])
    cols = list(both.columns)
    assert len(both) == 2 and cols[:2] == ["study", "case"]
    assert cols.index("rel_diff_dy2") < cols.index("max_abs_y3") < cols.index("max_tip_diff_m") < cols.index("max_abs_tau1")
    assert cols.index("max_torque_diff_1") < cols.index("max_torque_diff_2")
    assert both["max_abs_y3"].isna().tolist() == [True, False]


def test_contraction_proxy_alone_is_not_convergence(settled, caplog):
    """Plain iteration stopped by the linear proxy |rho|max^k < contraction_tol after one period:
    the nonlinear period does not repeat to settle_tol, so the run is not converged (the old
    code reported converged=True whenever the proxy held)."""
    arm, omega, gains, per, _, _ = settled
    x0 = np.concatenate([per[["y1", "y2"]].to_numpy()[0], per[["dy1", "dy2"]].to_numpy()[0]])
    with caplog.at_level("WARNING", logger="flexstudy.response.nonlinear"):
        res = simulate_nonlinear(arm, omega, gains, x0, periods=5, accelerate=False, contraction_tol=0.99)
    assert res.stop == "contracted" and res.periods == 1
    assert res.settle_residual > 1e-8
    assert not res.converged
    assert "not converged" in caplog.text


def test_relative_difference_against_zero_amplitude_is_not_zero(settled, caplog):
    """A zero linear amplitude with a nonzero difference gives an undefined (null) ratio, named
    in ``undefined_ratios``; the old code returned a silent 0.  Zero against zero stays 0."""
    arm, omega, gains, per, nl, _ = settled
    inv = inverse_table(arm, omega, per)
    per0 = per.assign(y2=0.0)
    with caplog.at_level("WARNING", logger="flexstudy.response.nonlinear"):
        r = verification_rows(arm, "single_link", "10pi", per0, inv, nl).iloc[0]
    assert r["max_abs_y2"] == 0.0 and r["max_abs_diff_y2"] > 0
    assert r["rel_diff_y2"] is None or np.isnan(r["rel_diff_y2"])
    assert r["undefined_ratios"] == "rel_diff_y2"
    assert "rel_diff_y2" in caplog.text
    both0 = verification_rows(arm, "single_link", "10pi", per0, inv, nl.assign(y2=0.0)).iloc[0]
    assert both0["rel_diff_y2"] == 0.0 and both0["undefined_ratios"] == ""
    ok = verification_rows(arm, "single_link", "10pi", per, inv, nl).iloc[0]
    assert ok["undefined_ratios"] == "" and ok["stop"] == "settled"


def test_settings_and_bad_input(single_link_arm):
    assert nonlinear_settings({}) == {"enabled": True, "max_periods": 60, "rtol": 1e-10, "atol": 1e-12}
    assert nonlinear_settings({"nonlinear": {"enabled": False, "rtol": 1e-8}})["enabled"] is False
    omega, gains = SL_10PI
    with pytest.raises(flexstudy.ConfigError, match="x0"):
        simulate_nonlinear(single_link_arm, omega, gains, [0.0, 0.0, 0.0])
    with pytest.raises(flexstudy.ConfigError, match="omega"):
        simulate_nonlinear(single_link_arm, -1.0, gains, np.zeros(4))
    with pytest.raises(flexstudy.ConfigError, match="rtol"):
        simulate_nonlinear(single_link_arm, omega, gains, np.zeros(4), rtol=0.0)
