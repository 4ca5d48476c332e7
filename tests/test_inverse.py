"""Inverse dynamics from the periodic response (flexstudy.response.inverse)."""

from types import SimpleNamespace

import numpy as np
import pytest

from flexstudy import ConfigError
from flexstudy.response.inverse import applied_actuator_forces, inverse_dynamics
from flexstudy.response.periodic import periodic_response

TWO_PI = 2.0 * np.pi


def _zero_response(arm, omega, points=41):
    t = np.linspace(0.0, TWO_PI / omega, points)
    z = np.zeros((points, arm.n))
    return SimpleNamespace(t=t, y=z, dy=z.copy(), ddy=z.copy())


def _single_link_rigid_torque(arm, t, omega):
    """eq. (20): alpha qd + J_O qdd + g l (m_OE/2 + m_E) cos q, from the parameters."""
    p = arm.params
    qa, qad, qadd = arm.laws[0](t, omega)
    l, mu, me = p["length"], p["density"] * p["area"], p["payload_mass"]
    J_O = p["hub_inertia"] + me * l**2 + mu * l**3 / 3.0
    return p["drag"] * qad + J_O * qadd + p["gravity"] * l * (0.5 * mu * l + me) * np.cos(qa)


def _tr_rigid_forces(arm, t, omega):
    p = arm.params
    (q1, q1d, q1dd), (q2, q2d, q2dd) = (law(t, omega) for law in arm.laws)
    g, r, l2 = p["gravity"], p["disc_radius"], p["length"]
    m2 = p["density"] * p["area"] * l2
    m_t = p["link1_mass"] + p["disc_mass"] + m2
    S = m2 * (r + l2 / 2.0)
    J = p["disc_inertia"] + m2 * (r**2 + r * l2 + l2**2 / 3.0)
    F = m_t * q1dd + S * (np.cos(q2) * q2dd - np.sin(q2) * q2d**2) + m_t * g + p["drag_1"] * q1d
    tau = S * np.cos(q2) * q1dd + J * q2dd + g * S * np.cos(q2) + p["drag_2"] * q2d
    return F, tau


def test_zero_response_single_link(single_link_arm):
    arm, omega = single_link_arm, TWO_PI
    resp = _zero_response(arm, omega)
    out = inverse_dynamics(arm, omega, resp)
    assert set(out) == {"t", "x_E", "y_E", "x_E_rigid", "y_E_rigid", "d_e", "w_E", "tau1", "tau1_rigid"}
    np.testing.assert_array_equal(out["tau1"], out["tau1_rigid"])
    ref = _single_link_rigid_torque(arm, resp.t, omega)
    np.testing.assert_allclose(out["tau1_rigid"], ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    qR = arm.laws[0](resp.t, omega)[0]
    l = arm.params["length"]
    np.testing.assert_allclose(out["x_E_rigid"], l * np.cos(qR), rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(out["y_E_rigid"], l * np.sin(qR), rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(out["x_E"], out["x_E_rigid"])
    np.testing.assert_array_equal(out["y_E"], out["y_E_rigid"])
    np.testing.assert_array_equal(out["d_e"], 0.0)
    np.testing.assert_array_equal(out["w_E"], 0.0)
    np.testing.assert_array_equal(out["t"], resp.t)


def test_zero_response_tr(tr_arm):
    arm, omega = tr_arm, np.pi
    resp = _zero_response(arm, omega)
    out = inverse_dynamics(arm, omega, resp)
    assert {"tau1", "tau2", "tau1_rigid", "tau2_rigid"} <= set(out)
    F, tau = _tr_rigid_forces(arm, resp.t, omega)
    np.testing.assert_array_equal(out["tau1"], out["tau1_rigid"])
    np.testing.assert_array_equal(out["tau2"], out["tau2_rigid"])
    np.testing.assert_allclose(out["tau1_rigid"], F, rtol=1e-12)
    np.testing.assert_allclose(out["tau2_rigid"], tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())
    p = arm.params
    (q1, _, _), (q2, _, _) = (law(resp.t, omega) for law in arm.laws)
    rl = p["disc_radius"] + p["length"]
    np.testing.assert_allclose(out["x_E_rigid"], p["link1_length"] + rl * np.cos(q2), rtol=1e-15)
    np.testing.assert_allclose(out["y_E_rigid"], q1 + rl * np.sin(q2), rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(out["d_e"], 0.0)


def _eq16_torque(arm, q, qd, qdd, coriolis_factor=2.0):
    """The hub torque of eq. (16) (N = 1) written out by hand, M_d = alpha qd_a.

    tau = [J1 + m_E l^2 + rho A l^3/3 + (rho A m11 + m_E X1^2) qe^2] qdd_a
          + [rho A D1 + m_E l X1] qdd_e + f (m_E X1^2 + rho A m11) qd_a qd_e qe
          + m_OE g l cos qa / 2 - mu g sin qa C1 qe + m_E g [l cos qa - X1 qe sin qa] + alpha qd_a
    with f = 2 (eq. 16 and Lagrange's equations); the printed eq. (65) has f = 1.
    """
    p, md = arm.params, arm.modes
    l, mu, me, g = p["length"], p["density"] * p["area"], p["payload_mass"], p["gravity"]
    X1, C1, D1, m11 = md.X_tip[0], md.C[0], md.D[0], md.m[0, 0]
    qa, qe = q[:, 0], q[:, 1]
    qad, qed = qd[:, 0], qd[:, 1]
    qadd, qedd = qdd[:, 0], qdd[:, 1]
    return (
        (p["hub_inertia"] + me * l**2 + mu * l**3 / 3.0 + (mu * m11 + me * X1**2) * qe**2) * qadd
        + (mu * D1 + me * l * X1) * qedd
        + coriolis_factor * (me * X1**2 + mu * m11) * qad * qed * qe
        + 0.5 * mu * l * g * l * np.cos(qa)
        - mu * g * np.sin(qa) * C1 * qe
        + me * g * (l * np.cos(qa) - X1 * qe * np.sin(qa))
        + p["drag"] * qad
    )


def test_coriolis_factor_not_halved(single_link_arm):
    # Our torque carries 2 (m_E X1^2 + rho A m11) qd_a qd_e q_e (eq. 16, Lagrange), not the
    # halved coefficient of the printed eq. (65).
    arm = single_link_arm
    rng = np.random.default_rng(7)
    q = np.column_stack([rng.uniform(0, np.pi, 20), 0.05 * rng.normal(size=20)])
    qd = np.column_stack([5.0 * rng.normal(size=20), 2.0 * rng.normal(size=20)])
    qdd = 20.0 * rng.normal(size=(20, 2))
    tau = arm.actuator_forces(q, qd, qdd)[:, 0]
    full = _eq16_torque(arm, q, qd, qdd, 2.0)
    halved = _eq16_torque(arm, q, qd, qdd, 1.0)
    scale = np.abs(full).max()
    np.testing.assert_allclose(tau, full, rtol=1e-12, atol=1e-13 * scale)
    coriolis = np.abs(full - halved).max()
    assert coriolis > 1e-3 * scale  # the test can tell the two apart
    assert np.abs(tau - halved).max() > 1e6 * np.abs(tau - full).max()


CASES = [
    ("single_link", TWO_PI, (37.1192, 29.2008)),
    ("single_link", 6.0 * np.pi, (22.2910, 6.7290)),
    ("tr", np.pi, (5.356, 0.02285, 12.34, 0.03923)),
]


@pytest.mark.parametrize("name, omega, values", CASES, ids=["sl_2pi", "sl_6pi", "tr_pi"])
def test_force_perturbation_is_pd_law_to_first_order(single_link_arm, tr_arm, name, omega, values):
    # The actuated rows of the linearized closed loop read tau - tau^R = -kp y_a - kd dy_a
    # (eq. 37).  Scaling the periodic response by eps, the nonlinear inverse dynamics must
    # reproduce this with an error O(eps): checked at eps = 1e-4 (observed 1e-6 to 1e-5 relative).
    arm = single_link_arm if name == "single_link" else tr_arm
    gains = dict(zip(arm.gain_names, values))
    pr = periodic_response(arm, omega, gains)
    eps = 1e-4
    scaled = SimpleNamespace(t=pr.t, y=eps * pr.y, dy=eps * pr.dy, ddy=eps * pr.ddy)
    out = inverse_dynamics(arm, omega, scaled)
    na = arm.n_actuated
    for j in range(na):
        pd = -values[j] * pr.y[:, j] - values[na + j] * pr.dy[:, j]
        delta = (out[f"tau{j + 1}"] - out[f"tau{j + 1}_rigid"]) / eps
        np.testing.assert_allclose(delta, pd, rtol=0, atol=1e-3 * np.abs(pd).max())


def test_inverse_dynamics_of_periodic_response(single_link_arm):
    # tip motion of the real response: d_e = |E - E^R|, w_E = X1 q_e, and the tip stays
    # at distance sqrt(l^2 + w_E^2) from the hub (no axial shortening in the model)
    arm, omega = single_link_arm, 6.0 * np.pi
    pr = periodic_response(arm, omega, {"kp1": 22.2910, "kd1": 6.7290})
    out = inverse_dynamics(arm, omega, pr)
    np.testing.assert_allclose(out["d_e"], np.hypot(out["x_E"] - out["x_E_rigid"], out["y_E"] - out["y_E_rigid"]),
                               rtol=1e-15)
    np.testing.assert_allclose(out["w_E"], arm.modes.X_tip[0] * pr.y[:, 1], rtol=1e-15)
    l = arm.params["length"]
    np.testing.assert_allclose(np.hypot(out["x_E"], out["y_E"]), np.hypot(l, out["w_E"]), rtol=1e-14)
    assert np.all(np.isfinite(out["tau1"]))
    # periodic: first and last grid points coincide
    assert out["tau1"][-1] == pytest.approx(out["tau1"][0], rel=1e-8, abs=1e-8 * np.abs(out["tau1"]).max())


@pytest.mark.parametrize("name, omega, values", CASES, ids=["sl_2pi", "sl_6pi", "tr_pi"])
def test_applied_actuator_forces_are_the_pd_law(single_link_arm, tr_arm, name, omega, values):
    # eq. (37) / T-R eq. (12) written out joint by joint: tau_j = tau_j^R - kp_j y_j - kd_j dy_j,
    # with tau^R the rigid torque (the y = 0 limit of the inverse dynamics)
    arm = single_link_arm if name == "single_link" else tr_arm
    gains = dict(zip(arm.gain_names, values))
    pr = periodic_response(arm, omega, gains)
    tau = applied_actuator_forces(arm, omega, gains, pr.t, pr.y, pr.dy)
    rigid = inverse_dynamics(arm, omega, SimpleNamespace(t=pr.t, y=0 * pr.y, dy=0 * pr.dy, ddy=0 * pr.ddy))
    na = arm.n_actuated
    assert tau.shape == (pr.t.size, na)
    for j in range(na):
        law = rigid[f"tau{j + 1}"] - values[j] * pr.y[:, j] - values[na + j] * pr.dy[:, j]
        np.testing.assert_allclose(tau[:, j], law, rtol=1e-14, atol=1e-14 * np.abs(law).max())
    with pytest.raises(ConfigError, match="one gain set"):
        applied_actuator_forces(arm, omega, {k: [v, v] for k, v in gains.items()}, pr.t, pr.y, pr.dy)
