"""Arm models (flexstudy.models): equations of motion, linearization, rigid limit.

The nonlinear equations are checked against an independent Lagrangian built in
this file from the kinematics of the papers (single-link eqs. 1-9, T-R eqs. 39-40):
mass matrix by quadrature of the kinetic energy, Coriolis/centrifugal forces from
the Christoffel symbols of that mass matrix, conservative forces from the potential.
The analytic linearization is checked against central finite differences of the
nonlinear equations about the fundamental motion.
"""

import copy
from pathlib import Path

import numpy as np
import pytest
from linearization import assert_mck_match

import flexstudy
from flexstudy import ConfigError
from flexstudy.models.arms import read_yaml
from flexstudy.models import SingleLinkArm, TRManipulatorArm
from flexstudy.models.modes import modal_constants, mode_shape

ARMS_DIR = Path(__file__).parents[1] / "config" / "arms"
SINGLE_LINK_FILE = ARMS_DIR / "single_link.yaml"
TR_FILE = ARMS_DIR / "tr_manipulator.yaml"
TWO_PI = 2.0 * np.pi


# ---------------------------------------------------------------- arms under test
def _single_link_3_modes():
    data = read_yaml(SINGLE_LINK_FILE)
    data["modes"] = {"count": 3}  # exact roots of cos b cosh b = -1
    return flexstudy.arm_from_dict(data, "single_link_3_modes")


def _tr_with_payload():
    data = read_yaml(TR_FILE)
    data["parameters"]["payload_mass"] = 0.05
    return flexstudy.arm_from_dict(data, "tr_payload")


@pytest.fixture(scope="module")
def arms(single_link_arm, tr_arm):
    return {
        "single_link": (single_link_arm, TWO_PI),
        "single_link_N3": (_single_link_3_modes(), 6.0 * np.pi),
        "tr": (tr_arm, np.pi),
        "tr_payload": (_tr_with_payload(), TWO_PI),
    }


ARM_IDS = ["single_link", "single_link_N3", "tr", "tr_payload"]


def test_variant_arms_are_what_they_claim(arms):
    sl3 = arms["single_link_N3"][0]
    assert sl3.n_modes == 3 and sl3.n == 4
    np.testing.assert_allclose(sl3.modes.beta_l[0], 1.8751040687119611, rtol=1e-15)
    assert arms["tr_payload"][0].params["payload_mass"] == 0.05
    assert arms["tr"][0].params["payload_mass"] == 0.0


# ---------------------------------------------------------------- independent Lagrangian
_U, _W = np.polynomial.legendre.leggauss(64)


def _link_nodes(length):
    return 0.5 * length * (_U + 1.0), 0.5 * length * _W


def _kinematics(arm, q, x):
    """Position of link points at distances x, and its Jacobian d pos / d q, for one state q.

    Returns pos (nx, 2) and jac (nx, 2, n).
    """
    p, md = arm.params, arm.modes
    X = np.array([mode_shape(x, b, p["length"]) for b in md.beta_l])  # (N, nx)
    na = arm.n_actuated
    w = q[na:] @ X
    jac = np.zeros((x.size, 2, arm.n))
    if isinstance(arm, SingleLinkArm):
        qa = q[0]
        c, s = np.cos(qa), np.sin(qa)
        pos = np.stack([x * c - w * s, x * s + w * c], axis=1)
        jac[:, 0, 0] = -x * s - w * c
        jac[:, 1, 0] = x * c - w * s
    else:
        q1, q2 = q[0], q[1]
        c, s = np.cos(q2), np.sin(q2)
        rx = p["disc_radius"] + x
        pos = np.stack([p["link1_length"] + rx * c - w * s, q1 + rx * s + w * c], axis=1)
        jac[:, 1, 0] = 1.0
        jac[:, 0, 1] = -rx * s - w * c
        jac[:, 1, 1] = rx * c - w * s
    jac[:, 0, na:] = -s * X.T
    jac[:, 1, na:] = c * X.T
    return pos, jac


def _lumped(arm):
    """Rigid bodies outside the flexible link: (translating mass on q1, inertia on the rotation)."""
    p = arm.params
    if isinstance(arm, SingleLinkArm):
        return 0.0, p["hub_inertia"]
    return p["link1_mass"] + p["disc_mass"], p["disc_inertia"]


def lagrange_mass(arm, q):
    """M(q) = int mu J^T J dx + m_E J_E^T J_E + lumped bodies."""
    p = arm.params
    mu = p["density"] * p["area"]
    x, wq = _link_nodes(p["length"])
    _, jac = _kinematics(arm, q, x)
    M = mu * np.einsum("k,kai,kaj->ij", wq, jac, jac)
    _, jac_e = _kinematics(arm, q, np.array([p["length"]]))
    M += p["payload_mass"] * jac_e[0].T @ jac_e[0]
    m_trans, inertia = _lumped(arm)
    rot = 0 if isinstance(arm, SingleLinkArm) else 1
    M[rot, rot] += inertia
    if m_trans:
        M[0, 0] += m_trans
    return M


def lagrange_potential(arm, q):
    """Gravity (y up) of link, payload and lumped translating mass, plus strain energy."""
    p, md = arm.params, arm.modes
    mu, g = p["density"] * p["area"], p["gravity"]
    x, wq = _link_nodes(p["length"])
    pos, _ = _kinematics(arm, q, x)
    pos_e, _ = _kinematics(arm, q, np.array([p["length"]]))
    qe = q[arm.n_actuated :]
    V = mu * g * wq @ pos[:, 1] + p["payload_mass"] * g * pos_e[0, 1]
    V += 0.5 * p["youngs_modulus"] * p["second_moment"] * qe @ md.k_star @ qe
    m_trans, _ = _lumped(arm)
    if m_trans:
        V += m_trans * g * q[0]
    return V


def lagrange_forces(arm, q, qd, h=1e-6):
    """Velocity and conservative forces of the Lagrangian, by finite differences of M and V.

    Returns (c + D qd, dV/dq): c_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) qd_j qd_k (the
    Christoffel form of the Coriolis/centrifugal forces), D the joint drag.
    """
    n = arm.n
    dM = np.empty((n, n, n))  # dM[k] = dM/dq_k
    dV = np.empty(n)
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        dM[k] = (lagrange_mass(arm, q + e) - lagrange_mass(arm, q - e)) / (2 * h)
        dV[k] = (lagrange_potential(arm, q + e) - lagrange_potential(arm, q - e)) / (2 * h)
    cor = np.einsum("kij,j,k->i", dM, qd, qd) - 0.5 * np.einsum("ijk,j,k->i", dM, qd, qd)
    p = arm.params
    drag = np.zeros(n)
    if isinstance(arm, SingleLinkArm):
        drag[0] = p["drag"] * qd[0]
    else:
        drag[0], drag[1] = p["drag_1"] * qd[0], p["drag_2"] * qd[1]
    return cor + drag, dV


def _random_states(arm, rng, count=4):
    n, na = arm.n, arm.n_actuated
    q = rng.normal(size=(count, n))
    q[:, na:] *= 0.02  # elastic coordinates (m): a few cm of tip deflection
    qd = rng.normal(size=(count, n))
    qd[:, na:] *= 0.5
    qdd = 10.0 * rng.normal(size=(count, n))
    return q, qd, qdd


@pytest.mark.parametrize("name", ARM_IDS)
def test_mass_matrix_from_kinetic_energy(arms, name):
    arm, _ = arms[name]
    rng = np.random.default_rng(1)
    q, _, _ = _random_states(arm, rng)
    M = arm.mass(q)
    for k in range(q.shape[0]):
        ref = lagrange_mass(arm, q[k])
        np.testing.assert_allclose(M[k], ref, rtol=1e-12, atol=1e-13 * np.abs(ref).max())


@pytest.mark.parametrize("name", ARM_IDS)
def test_equations_of_motion_from_lagrangian(arms, name):
    # generalized_forces = M qdd + bias; its velocity part Q(q, qd, 0) - Q(q, 0, 0) and its
    # conservative part Q(q, 0, 0) are compared separately with the Lagrangian (each part
    # on its own scale, so the small Coriolis terms are not hidden behind EI k* q_e).
    # The finite differences of M and V (h = 1e-6) are accurate to ~1e-9 relative;
    # observed <= 5e-9.  Halving the Coriolis term of the hub (the misprint of eq. 65)
    # changes the velocity part by > 5e-2 relative.
    arm, _ = arms[name]
    rng = np.random.default_rng(2)
    q, qd, qdd = _random_states(arm, rng)
    zero = np.zeros_like(qd)
    Q_qdd = arm.generalized_forces(q, zero, qdd) - arm.generalized_forces(q, zero, zero)
    Q_vel = arm.generalized_forces(q, qd, zero) - arm.generalized_forces(q, zero, zero)
    Q_pot = arm.generalized_forces(q, zero, zero)
    for k in range(q.shape[0]):
        vel, pot = lagrange_forces(arm, q[k], qd[k])
        np.testing.assert_allclose(Q_qdd[k], lagrange_mass(arm, q[k]) @ qdd[k], rtol=1e-11,
                                   atol=1e-11 * np.abs(Q_qdd[k]).max())
        np.testing.assert_allclose(Q_vel[k], vel, rtol=1e-7, atol=1e-7 * np.abs(vel).max())
        np.testing.assert_allclose(Q_pot[k], pot, rtol=1e-7, atol=1e-7 * np.abs(pot).max())


# ---------------------------------------------------------------- linearization
def _rigid_closed_form(arm, t, omega):
    """Rigid actuator forces in closed form, from the parameters only.

    Single link, eq. (20)/(22): tau^R = alpha qd + J_O qdd + g l (m_OE/2 + m_E) cos q,
    J_O = J1 + m_E l^2 + rho A l^3 / 3, m_OE = rho A l.
    T-R (rigid link DE, plus a tip mass m_E when present):
    F^R = m_t qdd1 + S (cos q2 qdd2 - sin q2 qd2^2) + m_t g + alpha1 qd1,
    tau^R = S cos q2 qdd1 + J qdd2 + g S cos q2 + alpha2 qd2,
    m_t = m1 + mB + m2 (+ m_E), S = m2 (r + l2/2) (+ m_E (r + l2)),
    J = J_B + m2 (r^2 + r l2 + l2^2/3) (+ m_E (r + l2)^2).
    """
    p = arm.params
    g = p["gravity"]
    q = [law(t, omega) for law in arm.laws]
    if isinstance(arm, SingleLinkArm):
        qa, qad, qadd = q[0]
        l, mu, me = p["length"], p["density"] * p["area"], p["payload_mass"]
        J_O = p["hub_inertia"] + me * l**2 + mu * l**3 / 3.0
        tau = p["drag"] * qad + J_O * qadd + g * l * (0.5 * mu * l + me) * np.cos(qa)
        return tau[:, None]
    (q1, q1d, q1dd), (q2, q2d, q2dd) = q
    r, l2, me = p["disc_radius"], p["length"], p["payload_mass"]
    m2 = p["density"] * p["area"] * l2
    m_t = p["link1_mass"] + p["disc_mass"] + m2 + me
    S = m2 * (r + l2 / 2.0) + me * (r + l2)
    J = p["disc_inertia"] + m2 * (r**2 + r * l2 + l2**2 / 3.0) + me * (r + l2) ** 2
    F = m_t * q1dd + S * (np.cos(q2) * q2dd - np.sin(q2) * q2d**2) + m_t * g + p["drag_1"] * q1d
    tau = S * np.cos(q2) * q1dd + J * q2dd + g * S * np.cos(q2) + p["drag_2"] * q2d
    return np.stack([F, tau], axis=1)


TIMES = np.array([0.0, 0.13, 0.29, 0.5, 0.71, 0.87])  # fractions of the period


@pytest.mark.parametrize("name", ARM_IDS)
def test_linear_matrices_match_numerical_linearization(arms, name):
    arm, omega = arms[name]
    T = TWO_PI / omega
    t = TIMES * T
    ML, CL, KL, hL = arm.linear_matrices(t, omega)
    qR, qdR, qddR = arm.fundamental(t, omega)
    tauR = _rigid_closed_form(arm, t, omega)
    na = arm.n_actuated
    assert_mck_match(arm, t, omega, ML, CL, KL)
    for k in range(t.size):
        Q0 = arm.generalized_forces(qR[k : k + 1], qdR[k : k + 1], qddR[k : k + 1])[0]
        expected_h = -(Q0 - np.concatenate([tauR[k], np.zeros(arm.n_modes)]))
        np.testing.assert_allclose(hL[k], expected_h, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(Q0).max()))
        assert np.all(hL[k, :na] == 0.0)


@pytest.mark.parametrize("name", ARM_IDS)
def test_linear_matrices_periodic_and_shapes(arms, name):
    arm, omega = arms[name]
    T = TWO_PI / omega
    t = np.array([0.1, 0.4]) * T
    a = arm.linear_matrices(t, omega)
    b = arm.linear_matrices(t + T, omega)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(x).max()))
    M, C, K, h = a
    n = arm.n
    assert M.shape == C.shape == K.shape == (2, n, n) and h.shape == (2, n)


# ---------------------------------------------------------------- rigid limit
@pytest.mark.parametrize("name", ARM_IDS)
def test_rigid_actuator_forces_closed_form(arms, name):
    arm, omega = arms[name]
    t = np.linspace(0.0, TWO_PI / omega, 37)
    tau = arm.rigid_actuator_forces(t, omega)
    ref = _rigid_closed_form(arm, t, omega)
    assert tau.shape == (t.size, arm.n_actuated)
    np.testing.assert_allclose(tau, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_single_link_eq_22(single_link_arm):
    # eq. (22): the rigid torque written out for q^R = pi/2 + pi/2 sin(Omega t)
    arm, omega = single_link_arm, 4.0 * np.pi
    p = arm.params
    l, mu, me = p["length"], p["density"] * p["area"], p["payload_mass"]
    t = np.linspace(0.0, 0.5, 25)
    tau22 = (
        p["drag"] * np.pi * omega / 2.0 * np.cos(omega * t)
        - np.pi * omega**2 / 2.0 * (mu * l**3 / 3.0 + me * l**2 + p["hub_inertia"]) * np.sin(omega * t)
        + p["gravity"] * l * (0.5 * mu * l + me) * np.cos(np.pi / 2 + np.pi / 2 * np.sin(omega * t))
    )
    np.testing.assert_allclose(arm.rigid_actuator_forces(t, omega)[:, 0], tau22, rtol=1e-12, atol=1e-12)
    assert arm.rigid_inertia == pytest.approx(p["hub_inertia"] + me * l**2 + mu * l**3 / 3.0, rel=1e-15)


@pytest.mark.parametrize("name", ARM_IDS)
def test_rigid_tip_positions(arms, name):
    arm, omega = arms[name]
    t = np.linspace(0.0, TWO_PI / omega, 9)
    qR, _, _ = arm.fundamental(t, omega)
    x, y = arm.tip(qR)
    p = arm.params
    if isinstance(arm, SingleLinkArm):
        np.testing.assert_allclose(x, p["length"] * np.cos(qR[:, 0]), rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(y, p["length"] * np.sin(qR[:, 0]), rtol=1e-15, atol=1e-15)
    else:
        rl = p["disc_radius"] + p["length"]
        np.testing.assert_allclose(x, p["link1_length"] + rl * np.cos(qR[:, 1]), rtol=1e-15)
        np.testing.assert_allclose(y, qR[:, 0] + rl * np.sin(qR[:, 1]), rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(arm.mode_tip_deflection(qR), 0.0)


@pytest.mark.parametrize("name", ARM_IDS)
def test_tip_with_deflection_matches_kinematics(arms, name):
    arm, _ = arms[name]
    q, _, _ = _random_states(arm, np.random.default_rng(4))
    x, y = arm.tip(q)
    for k in range(q.shape[0]):
        pos, _ = _kinematics(arm, q[k], np.array([arm.params["length"]]))
        np.testing.assert_allclose([x[k], y[k]], pos[0], rtol=1e-13, atol=1e-15)


def test_fundamental_motion_laws(single_link_arm, tr_arm):
    t = np.linspace(0.0, 1.0, 11)
    q, qd, qdd = single_link_arm.fundamental(t, TWO_PI)
    np.testing.assert_allclose(q[:, 0], np.pi / 2 + np.pi / 2 * np.sin(TWO_PI * t), rtol=1e-15)
    np.testing.assert_allclose(qd[:, 0], np.pi / 2 * TWO_PI * np.cos(TWO_PI * t), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(qdd[:, 0], -np.pi / 2 * TWO_PI**2 * np.sin(TWO_PI * t), rtol=1e-14, atol=1e-13)
    assert np.all(q[:, 1:] == 0) and np.all(qd[:, 1:] == 0) and np.all(qdd[:, 1:] == 0)
    q, qd, qdd = tr_arm.fundamental(t, np.pi)
    np.testing.assert_allclose(q[:, 0], 0.025 * np.cos(np.pi * t), rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(q[:, 1], np.pi / 4 * np.cos(np.pi * t), rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(qdd[:, 1], -np.pi / 4 * np.pi**2 * np.cos(np.pi * t), rtol=1e-14, atol=1e-14)


# ---------------------------------------------------------------- mass matrix along the motion
@pytest.mark.parametrize("name", ARM_IDS)
def test_mass_matrix_spd_along_motion(arms, name):
    arm, omega = arms[name]
    t = np.linspace(0.0, TWO_PI / omega, 101)
    qR, _, _ = arm.fundamental(t, omega)
    rng = np.random.default_rng(5)
    q_pert = qR + np.concatenate([np.zeros((t.size, arm.n_actuated)),
                                  0.02 * rng.normal(size=(t.size, arm.n_modes))], axis=1)
    ML = arm.linear_matrices(t, omega)[0]
    for M in (arm.mass(qR), arm.mass(q_pert), ML):
        np.testing.assert_array_equal(M, np.swapaxes(M, 1, 2))
        assert np.all(np.linalg.eigvalsh(M) > 0)
    # at q_e = 0 the nonlinear mass matrix is M_L
    np.testing.assert_allclose(arm.mass(qR), ML, rtol=1e-14, atol=0)


# ---------------------------------------------------------------- gains and configuration
def test_gain_matrices(tr_arm):
    kp, kd = tr_arm.gain_matrices({"kp1": [1.0, 2.0], "kp2": 3.0, "kd1": [4.0, 5.0], "kd2": 6.0})
    assert kp.shape == kd.shape == (2, 3, 3)
    np.testing.assert_array_equal(kp[1], np.diag([2.0, 3.0, 0.0]))
    np.testing.assert_array_equal(kd[0], np.diag([4.0, 6.0, 0.0]))
    assert tr_arm.gain_names == ["kp1", "kp2", "kd1", "kd2"]
    with pytest.raises(ConfigError, match="missing"):
        tr_arm.gain_matrices({"kp1": 1.0, "kp2": 1.0, "kd1": 1.0})
    with pytest.raises(ConfigError, match="finite"):
        tr_arm.gain_matrices({"kp1": np.nan, "kp2": 1.0, "kd1": 1.0, "kd2": 1.0})


@pytest.mark.parametrize("modes", [{"count": 2}, {"count": 2, "beta_l": [1.875, 4.694]}])
def test_tr_rejects_two_modes(tr_data, modes):
    tr_data["modes"] = modes
    with pytest.raises(ConfigError, match=r"modes\.count"):
        flexstudy.arm_from_dict(tr_data, "tr_two_modes.yaml")


def test_tr_direct_construction_rejects_two_modes(tr_arm):
    with pytest.raises(ConfigError, match=r"modes\.count"):
        TRManipulatorArm(name="x", params=dict(tr_arm.params), modes=modal_constants(0.3, 2),
                         laws=list(tr_arm.laws), source="direct")


def test_beta_l_count_mismatch(single_link_data):
    single_link_data["modes"] = {"count": 2, "beta_l": [1.875]}
    with pytest.raises(ConfigError, match=r"modes\.beta_l"):
        flexstudy.arm_from_dict(single_link_data, "sl.yaml")


def test_arm_from_dict_does_not_mutate_input(single_link_data):
    before = copy.deepcopy(single_link_data)
    flexstudy.arm_from_dict(single_link_data, "sl.yaml")
    assert single_link_data == before


def test_model_kinds_are_imported_only_when_an_arm_names_them():
    """Checking a configuration builds only the models its arm files name: a T-R arm in a fresh process
    leaves the chain model and its derivation unimported; a chain arm imports it."""
    import subprocess
    import sys

    code = ("import sys, flexstudy; flexstudy.load_arm({path!r}); "
            "print(sorted(m for m in sys.modules if m.startswith('flexstudy.models.')))")
    out = {}
    for name in ("tr_manipulator.yaml", "rr_two_flexible.yaml"):
        proc = subprocess.run([sys.executable, "-c", code.format(path=str(ARMS_DIR / name))],
                              capture_output=True, text=True, check=True)
        out[name] = proc.stdout.strip()
    assert "flexstudy.models.tr_manipulator" in out["tr_manipulator.yaml"]
    assert "flexstudy.models.chain" not in out["tr_manipulator.yaml"]
    assert "flexstudy.models.symbolic" not in out["tr_manipulator.yaml"]
    assert "flexstudy.models.chain" in out["rr_two_flexible.yaml"]
    from flexstudy.models import MODEL_KINDS, ChainArm

    assert MODEL_KINDS["chain"] is ChainArm and sorted(MODEL_KINDS) == ["chain", "single_link", "tr_manipulator"]
