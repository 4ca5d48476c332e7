"""Chain arms (``model: chain``, flexstudy.models.chain): equations derived symbolically.

Checked against the hand-written models (the papers' two arms written as chains), and, where no
hand-written model exists, against invariants and independent answers: M(q) positive definite at
tip deflections up to 10 % of the links, a brute-force kinetic and potential energy by quadrature
of the deformed bodies (equal to rounding: the model is exact in its kinematics), the bias forces
against Lagrange's equations of the model's own energies, energy conservation of the free chain at
large amplitude, the second-order gap between the nonlinear and
the linearized equations (also at 10x the two-flexible arm's deflection), an independently written
rigid two-link formula, the beam formula of a cantilever under gravity and the Southwell
coefficient of a spinning beam.  Bad chain files are rejected with file, key, expected and found.
"""

import copy
import logging
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flexstudy
from flexstudy.models.arms import arm_from_dict, read_yaml
from flexstudy.errors import ConfigError
from flexstudy.models.modes import mode_shape
from flexstudy.models import symbolic

ARMS = Path(__file__).parents[1] / "config" / "arms"
PAIRS = [("single_link_chain", "single_link"), ("tr_manipulator_chain", "tr_manipulator")]
NEW = ["rr_rigid_flexible", "rr_two_flexible"]


@pytest.fixture(scope="module")
def arms():
    """Every chain arm file of the repository and the two hand-written references, without model options
    (:func:`_data`)."""
    names = [c for c, _ in PAIRS] + [h for _, h in PAIRS] + NEW
    return {n: arm_from_dict(_data(n), str(ARMS / f"{n}.yaml")) for n in names}


def _data(name):
    """The arm file's content without the bodies' model options: the derivation checks below compare with
    energies and formulas that have no axial shortening (u = 0).  The options are checked on their own
    (test_single_link_options_equal_the_hand_written_options, test_spinning_beam_southwell_coefficient)."""
    data = read_yaml(ARMS / f"{name}.yaml")
    for link in data.get("chain", []):
        link["body"].pop("options", None)
    return data


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max()


# -- (1) the papers' arms as chains equal the hand-written models ------------------------------


@pytest.mark.parametrize("chain, hand", PAIRS)
def test_linear_matrices_equal_the_hand_written_model(arms, chain, hand):
    """M_L, C_L, K_L, h_L at 50 random (t, Omega) agree to 1e-12 (relative to each matrix's largest entry)."""
    c, h = arms[chain], arms[hand]
    assert (c.n, c.n_actuated, c.gain_names) == (h.n, h.n_actuated, h.gain_names)
    rng = np.random.default_rng(11)
    t, omega = rng.uniform(0.0, 2.0, 50), rng.uniform(0.5, 40.0, 50)
    for tk, ok in zip(t, omega):
        for name, x, y in zip("MCKh", c.linear_matrices(np.array([tk]), ok), h.linear_matrices(np.array([tk]), ok)):
            assert _rel(x, y) < 1e-12, (name, tk, ok)


@pytest.mark.parametrize("chain, hand", PAIRS)
def test_nonlinear_equations_and_forces_equal_the_hand_written_model(arms, chain, hand):
    """M(q), b(q, qd), the actuator forces, the tip and the potential at random states."""
    c, h = arms[chain], arms[hand]
    rng = np.random.default_rng(12)
    q = rng.normal(size=(50, c.n)) * np.r_[np.ones(c.n_actuated), 0.05 * np.ones(c.n_modes)]
    qd, qdd = rng.normal(size=(2, 50, c.n))
    assert _rel(c.mass(q), h.mass(q)) < 1e-12
    assert _rel(c.bias(q, qd), h.bias(q, qd)) < 1e-12
    assert _rel(c.actuator_forces(q, qd, qdd), h.actuator_forces(q, qd, qdd)) < 1e-12
    t = rng.uniform(0, 2, 50)
    assert _rel(c.rigid_actuator_forces(t, 7.0), h.rigid_actuator_forces(t, 7.0)) < 1e-12
    assert _rel(np.array(c.tip(q)), np.array(h.tip(q))) < 1e-12
    assert np.abs(c.potential(q) - h.potential(q)).max() < 1e-12 * np.abs(h.potential(q)).max()


def test_single_link_options_equal_the_hand_written_options():
    """geometric_stiffness and foreshortening of a chain body equal the single-link model's options."""
    opts = {"geometric_stiffness": True, "foreshortening": True}
    dh, dc = _data("single_link"), _data("single_link_chain")
    dh["options"] = opts
    dc["chain"][0]["body"]["options"] = opts
    dh["modes"] = {"count": 2}
    dc["chain"][0]["body"]["modes"] = {"count": 2}
    h, c = arm_from_dict(dh), arm_from_dict(dc)
    rng = np.random.default_rng(13)
    for tk, ok in zip(rng.uniform(0, 2, 20), rng.uniform(1, 40, 20)):
        for x, y in zip(c.linear_matrices(np.array([tk]), ok), h.linear_matrices(np.array([tk]), ok)):
            assert _rel(x, y) < 1e-12
    q = rng.normal(size=(30, 3)) * [1.0, 0.05, 0.01]
    qd, qdd = rng.normal(size=(2, 30, 3))
    assert _rel(c.generalized_forces(q, qd, qdd), h.generalized_forces(q, qd, qdd)) < 1e-12
    assert _rel(np.array(c.tip(q)), np.array(h.tip(q))) < 1e-12


@pytest.mark.parametrize("study, chain, case, iterations", [("single_link", "single_link_chain", "2pi", None),
                                                            ("tr_manipulator", "tr_manipulator_chain", "1pi", 12)])
def test_studies_on_the_chain_arms_reproduce_the_designed_gains(arms, study, chain, case, iterations):
    """The iterated Taguchi design on the chain arm gives the hand-written arm's gains and |rho|max to 1e-9."""
    from flexstudy.config import resolve_study
    from flexstudy.design.study import design_gains

    cfg = read_yaml(Path(__file__).parents[1] / "config" / "config.yaml")
    c = resolve_study(cfg["studies"][study], case)
    it = iterations or c["iterations"]
    out = [design_gains(arms[a], case, c["omega"], c["rho_d"], c["levels"], it, c["tolerance"])[2]
           for a in (study, chain)]
    for col in arms[study].gain_names + ["rho_max", "taguchi_rho_max"]:
        ref, got = float(out[0][col].iloc[0]), float(out[1][col].iloc[0])
        assert abs(got - ref) <= 1e-9 * max(abs(ref), 1.0), (col, got, ref)


# -- (2) the new arms: structure and labels -----------------------------------------------------


@pytest.mark.parametrize("name", NEW)
def test_labels_and_gains_follow_the_chain(arms, name):
    arm = arms[name]
    assert arm.gain_names == ["kp1", "kp2", "kd1", "kd2"]
    assert arm.actuated_names == ("q_a1", "q_a2") and arm.joint_units == ("rad", "rad")
    assert arm.force_units == ("N m", "N m") and len(arm.coordinate_labels) == arm.n
    assert arm.n == 2 + (2 if name == "rr_rigid_flexible" else 4)
    # the hand-written kinds keep their class-level labels
    assert arms["tr_manipulator"].force_names == ("F", "τ")


def _elastic_states(arm, count, fraction, rng):
    """``count`` random states: joint angles in [-pi, pi], and per flexible body modal amplitudes with
    sum_i |X_i(l) q_ei| up to ``fraction`` of the body's length (at the bound for half the states); the
    clamped-free modes have |X_i(x)| <= 2 = |X_i(l)|, so the body deflects by at most that anywhere."""
    q = np.zeros((count, arm.n))
    q[:, :arm.n_actuated] = rng.uniform(-np.pi, np.pi, (count, arm.n_actuated))
    e = arm.n_actuated
    for _, mc in arm.body_modes.items():
        d = rng.uniform(-1, 1, (count, mc.n_modes))
        size = rng.uniform(0, 1, count)
        size[::2] = 1.0
        q[:, e:e + mc.n_modes] = d * (fraction * mc.length * size / (np.abs(d) @ np.abs(mc.X_tip)))[:, None]
        e += mc.n_modes
    return q


@pytest.mark.parametrize("name", NEW)
def test_mass_matrix_is_symmetric_positive_definite(arms, name):
    """M(q) is symmetric positive definite at random joint angles and modal amplitudes up to tip
    deflections of 10 % of each link's length: every body's kinetic energy is the exact quadratic form
    of its velocity field, M(q) = sum of the bodies' velocity Gram matrices."""
    arm = arms[name]
    q = _elastic_states(arm, 2000, 0.1, np.random.default_rng(14))
    md = arm.modes
    reach = np.abs(q[:, arm.n_actuated:] * md.X_tip) / md.length
    assert max(reach[:, md.body == b].sum(1).max() for b in md.body) == pytest.approx(0.1)  # the bound is reached
    M = arm.mass(q)
    np.testing.assert_array_equal(M, np.swapaxes(M, 1, 2))
    eig = np.linalg.eigvalsh(M)
    assert eig.min() > 1e-6 * eig.max()


# -- (3) brute-force energies of the deformed chain ---------------------------------------------


def _brute_energies(data, q, qd, nodes=60):
    """T and V (gravity only) of a chain by Gauss quadrature of its deformed bodies, written
    independently of the derivation: exact planar kinematics (frames turned by the tip slope),
    velocities by a complex step along qd, u = 0 (no options)."""
    g = np.array(data.get("gravity", {}).get("direction", [0.0, -1.0]), float)
    g = data.get("gravity", {}).get("magnitude", 9.81) * g / np.hypot(*g)
    chain = data["chain"]
    na = len(chain)
    xg, wg = np.polynomial.legendre.leggauss(nodes)

    def points(qv):
        """[(mass, position (2,), angle, inertia)] of every mass element, and the bodies' beam points."""
        out = []
        p, phi = np.zeros(2, dtype=complex), 0.0
        e = na
        for k, link in enumerate(chain):
            j, b = link["joint"], link["body"]
            if j["type"] == "revolute":
                phi += qv[k]
            else:
                d = np.array(j["direction"], float)
                d /= np.hypot(*d)
                p = p + qv[k] * np.array([np.cos(phi) * d[0] - np.sin(phi) * d[1], np.sin(phi) * d[0] + np.cos(phi) * d[1]])
            R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
            hub = b.get("hub", {})
            out.append((hub.get("mass", 0.0), p.copy(), phi, hub.get("inertia", 0.0)))
            if b["kind"] == "rigid":
                com = np.array(b.get("com", [b["length"] / 2, 0.0]), float)
                out.append((b["mass"], p + R @ com, phi, b.get("inertia", 0.0)))
                tip, slope = np.array([b["length"], 0.0]), 0.0
            else:
                nm = b.get("modes", {}).get("count", 1)
                bl = b.get("modes", {}).get("beta_l") or symbolic_roots(nm)
                l, r, mu = b["length"], hub.get("radius", 0.0), b["density"] * b["area"]
                qe = qv[e:e + nm]
                e += nm
                x = 0.5 * l * (xg + 1)
                w = sum(qe[i] * mode_shape(x, bl[i], l) for i in range(nm))
                for xi, wi, wq in zip(x, w, 0.5 * l * wg):
                    out.append((mu * wq, p + R @ np.array([r + xi, wi]), phi, 0.0))
                tip = np.array([r + l, sum(qe[i] * mode_shape(l, bl[i], l) for i in range(nm))])
                slope = sum(qe[i] * mode_shape(l, bl[i], l, 1) for i in range(nm))
            p = p + R @ tip
            phi += slope
            pay = b.get("payload", {})
            out.append((pay.get("mass", 0.0), p.copy(), phi, pay.get("inertia", 0.0)))
        return out

    h = 1e-30
    T = V = 0.0
    for m, x, a, j in points(q + 1j * h * qd):
        v, om = x.imag / h, np.imag(a) / h
        T += 0.5 * m * v @ v + 0.5 * j * om**2
        V -= m * g @ x.real
    return T, V


def symbolic_roots(n):
    from flexstudy.models.modes import clamped_free_roots

    return list(clamped_free_roots(n))


def _strain(arm, q):
    """1/2 EI q_e^T k* q_e per body (the brute force above has no strain energy)."""
    out, e = 0.0, arm.n_actuated
    for k, mc in arm.body_modes.items():
        qe = q[e:e + mc.n_modes]
        out += 0.5 * arm.params[f"EI_{k}"] * qe @ mc.k_star @ qe
        e += mc.n_modes
    return out


@pytest.mark.parametrize("name", NEW + ["tr_manipulator_chain"])
def test_energies_equal_brute_force_quadrature(name):
    """T = 1/2 qd^T M qd and V of the derived model equal the energies of the deformed chain by
    quadrature (to rounding, 1e-12) at random states with tip deflections up to 10 % of each link's
    length: the model is exact in its kinematics (frames turned by the tip slopes, no expansion in the
    elastic coordinates).  Gravity on, so that every body's potential is checked."""
    data = _data(name)
    data["gravity"]["magnitude"] = 9.81
    arm = arm_from_dict(data)
    rng = np.random.default_rng(15)
    q = _elastic_states(arm, 20, 0.1, rng)
    qd = rng.normal(size=q.shape) * np.r_[np.ones(arm.n_actuated), 0.1 * np.ones(arm.n_modes)]
    T_model = arm.kinetic(q, qd)
    V_model = arm.potential(q) - np.array([_strain(arm, x) for x in q])
    for k in range(len(q)):
        T, V = _brute_energies(data, q[k], qd[k])
        assert abs(T_model[k] - T) < 1e-12 * abs(T), (k, T_model[k], T)
        assert abs(V_model[k] - V) < 1e-12 * max(abs(V), 1.0), (k, V_model[k], V)


@pytest.mark.parametrize("name", NEW + ["tr_manipulator_chain"])
def test_bias_forces_are_lagranges_equations_of_the_energies(name):
    """b(q, qd) (Kane's method) equals Lagrange's equations of the model's own T = 1/2 qd^T M(q) qd and
    V(q), b_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) qd_j qd_k + dV/dq_i + alpha_i qd_i, with M and V
    differentiated by central differences (h = 1e-6), at tip deflections up to 10 % of each link:
    energy conservation alone would miss an error that does no work (a wrong gyroscopic term)."""
    data = _data(name)
    data["gravity"]["magnitude"] = 9.81
    arm = arm_from_dict(data)
    n = arm.n
    rng = np.random.default_rng(17)
    q = _elastic_states(arm, 40, 0.1, rng)
    qd = rng.normal(size=q.shape) * np.r_[np.ones(arm.n_actuated), 0.1 * np.ones(arm.n_modes)]
    h = 1e-6
    dM, dV = np.empty((len(q), n, n, n)), np.empty((len(q), n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        dM[:, k] = (arm.mass(q + e) - arm.mass(q - e)) / (2 * h)
        dV[:, k] = (arm.potential(q + e) - arm.potential(q - e)) / (2 * h)
    alpha = np.array([arm.params[f"alpha_{i + 1}"] if i < arm.n_actuated else 0.0 for i in range(n)])
    lagrange = (np.einsum("tkij,tj,tk->ti", dM, qd, qd) - 0.5 * np.einsum("tijk,tj,tk->ti", dM, qd, qd)
                + dV + alpha * qd)
    assert _rel(arm.bias(q, qd), lagrange) < 1e-8


# -- (4) energy conservation of the free, undamped chain -----------------------------------------


@pytest.mark.parametrize("name", NEW)
def test_undamped_uncontrolled_chain_conserves_energy_at_large_amplitude(name):
    """No drag, no actuation, gravity on: T + V drifts by < 1e-8 of the energy over 0.25 s (DOP853,
    rtol 1e-10), starting from elastic deflections of 5 % of each link's length, which reach ~9 %.

    0.25 s covers about one period of the slowest elastic mode and 15-20 of the stiffest (~360-540 rad/s)."""
    data = _data(name)
    for link in data["chain"]:
        link["joint"]["drag"] = 0.0
    data["gravity"]["magnitude"] = 9.81
    arm = arm_from_dict(data)
    n = arm.n
    q0 = _elastic_states(arm, 1, 0.05, np.random.default_rng(3))[0]
    q0[:2] = [0.3, 0.6]
    x0 = np.r_[q0, 1.0, -1.5, 0.5 * np.ones(n - 2)]

    def rhs(t, x):
        q, qd = x[None, :n], x[None, n:]
        return np.r_[x[n:], np.linalg.solve(arm.mass(q)[0], -arm.bias(q, qd)[0])]

    def energy(x):
        return float(arm.kinetic(x[None, :n], x[None, n:])[0] + arm.potential(x[None, :n])[0])

    sol = solve_ivp(rhs, (0.0, 0.25), x0, method="DOP853", rtol=1e-10, atol=1e-13, dense_output=True)
    assert sol.success
    e = np.array([energy(x) for x in sol.sol(np.linspace(0, 0.25, 50)).T])
    scale = float(arm.kinetic(x0[None, :n], x0[None, n:])[0]) + abs(float(arm.potential(x0[None, :n])[0]))
    assert np.abs(e - e[0]).max() < 1e-8 * scale
    md = arm.modes
    reach = np.abs(sol.y[n - arm.n_modes:n].T * md.X_tip) / md.length
    assert max(reach[:, md.body == b].sum(1).max() for b in md.body) > 0.08  # large amplitude indeed


# -- (5) linearization consistent with the nonlinear equations -----------------------------------


def test_nonlinear_minus_linear_is_second_order_on_a_chain():
    """As tests/test_nonlinear.py: with forcing scale s = 0.1 -> 0.001 the relative nonlinear-linear
    gap falls 100x in every coordinate (rr_rigid_flexible, Omega = pi, a stable gain set)."""
    from flexstudy.response.nonlinear import simulate_nonlinear
    from flexstudy.response.periodic import periodic_response

    # 4x the Magnus substeps of the arm file: the linear periodic velocities of the stiff second mode
    # (~540 rad/s) then carry ~1e-9 relative error instead of ~3e-7, below the gap at s = 0.001
    data = _data("rr_rigid_flexible")
    data["numerics"]["periodic_substeps"] = 256
    arm = arm_from_dict(data)
    omega, gains = math.pi, {"kp1": 5.0, "kp2": 3.0, "kd1": 1.0, "kd2": 0.5}
    linear = periodic_response(arm, omega, gains)
    assert linear.rho_max < 0.9
    X = np.hstack([linear.y, linear.dy])

    def rel(s):
        res = simulate_nonlinear(arm, omega, gains, s * X[0], periods=40, rtol=1e-10, atol=s * 1e-12,
                                 forcing_scale=s)
        assert res.converged
        Xn = np.hstack([res.y, res.dy])
        return np.max(np.abs(Xn - s * X), axis=0) / np.max(np.abs(s * X), axis=0)

    big, small = rel(0.1), rel(0.001)
    ratio = big / small
    assert np.all(big > 1e-5)
    assert np.all((ratio > 85) & (ratio < 115)), ratio


def test_nonlinear_check_of_the_two_flexible_chain_at_ten_times_its_deflection():
    """rr_two_flexible at Omega = pi under its designed gains (docs/chains.md), forcing scale s = 10:
    link 1's tip deflects by ~4 cm (8 % of its length; a model truncated at second order in the
    elastic coordinates has no positive definite M(q) there).  Over one period from the linear
    periodic state the nonlinear closed loop stays regular (M(q) positive definite) and its gap to
    the linear response is second order: relative to the response, 10x the gap at s = 1."""
    from flexstudy.response.nonlinear import simulate_nonlinear
    from flexstudy.response.periodic import periodic_response

    data = _data("rr_two_flexible")
    data["numerics"]["periodic_substeps"] = 16  # the linear response to ~1e-6: far below the gaps (>= 1e-3)
    arm = arm_from_dict(data)
    omega, gains = math.pi, {"kp1": 9.860, "kp2": 2.111, "kd1": 0.1001, "kd2": 1.048}
    linear = periodic_response(arm, omega, gains)
    X = np.hstack([linear.y, linear.dy])
    rel, deflection = {}, {}
    for s in (1.0, 10.0):
        res = simulate_nonlinear(arm, omega, gains, s * X[0], periods=1, rtol=1e-7, atol=s * 1e-11,
                                 forcing_scale=s, accelerate=False, logger=logging.getLogger("quiet"))
        q = arm.fundamental(res.t, omega)[0] + res.y
        assert np.linalg.eigvalsh(arm.mass(q)).min() > 0
        rel[s] = np.max(np.abs(np.hstack([res.y, res.dy]) - s * X), axis=0) / np.max(np.abs(s * X), axis=0)
        deflection[s] = np.abs(res.y[:, 2:4] @ arm.modes.X_tip[:2]).max()
    assert deflection[10.0] > 0.035
    ratio = rel[10.0] / rel[1.0]
    assert rel[10.0].max() < 0.3 and np.all((ratio > 8) & (ratio < 15)), (rel, ratio)


# -- (6) the rigid limit: an independently written rigid two-link formula -------------------------


def _rigid_two_link(data, q, qd, qdd):
    """Joint torques of a rigid revolute-revolute arm, written by hand:
    link a (inertia J_a about joint 1, first moment S_a, joint 2 at distance L_a),
    link b (mass m_b incl. the hub at joint 2, first moment S_b and inertia J_b about joint 2),
    gravity g along -y, angles from the x axis.

    M11 = J_a + m_b L_a^2 + J_b + 2 S_b L_a cos q2,  M12 = J_b + S_b L_a cos q2,  M22 = J_b,
    tau1 = M11 q1'' + M12 q2'' - S_b L_a sin q2 (2 q1' q2' + q2'^2) + g ((S_a + m_b L_a) cos q1 + S_b cos(q1 + q2)),
    tau2 = M12 q1'' + M22 q2'' + S_b L_a sin q2 q1'^2 + g S_b cos(q1 + q2),
    plus the joint drag alpha_i q_i'."""
    g = data["gravity"]["magnitude"]
    a, b = data["chain"][0]["body"], data["chain"][1]["body"]

    def props(body):
        hub, pay = body.get("hub", {}), body.get("payload", {})
        if body["kind"] == "rigid":
            L, cx = body["length"], body.get("com", [body["length"] / 2, 0])[0]
            m = body["mass"]
            J, S, mass = body.get("inertia", 0.0) + m * cx**2, m * cx, m
        else:
            L, r, m = body["length"] + hub.get("radius", 0.0), hub.get("radius", 0.0), body["density"] * body["area"] * body["length"]
            l = body["length"]
            J, S, mass = m * (r**2 + r * l + l**2 / 3), m * (r + l / 2), m
        J += hub.get("inertia", 0.0) + pay.get("mass", 0.0) * L**2 + pay.get("inertia", 0.0)
        S += pay.get("mass", 0.0) * L
        mass += hub.get("mass", 0.0) + pay.get("mass", 0.0)
        return L, mass, S, J

    La, _, Sa, Ja = props(a)
    _, mb, Sb, Jb = props(b)
    q1, q2 = q[:, 0], q[:, 1]
    c2, s2 = np.cos(q2), np.sin(q2)
    M11 = Ja + mb * La**2 + Jb + 2 * Sb * La * c2
    M12 = Jb + Sb * La * c2
    tau1 = (M11 * qdd[:, 0] + M12 * qdd[:, 1] - Sb * La * s2 * (2 * qd[:, 0] * qd[:, 1] + qd[:, 1] ** 2)
            + g * ((Sa + mb * La) * np.cos(q1) + Sb * np.cos(q1 + q2)))
    tau2 = M12 * qdd[:, 0] + Jb * qdd[:, 1] + Sb * La * s2 * qd[:, 0] ** 2 + g * Sb * np.cos(q1 + q2)
    tau1 = tau1 + data["chain"][0]["joint"]["drag"] * qd[:, 0]  # viscous joint drag
    tau2 = tau2 + data["chain"][1]["joint"]["drag"] * qd[:, 1]
    M = np.stack([np.stack([M11, M12], -1), np.stack([M12, np.full_like(M12, Jb)], -1)], -2)
    return np.stack([tau1, tau2], -1), M


@pytest.mark.parametrize("name", NEW)
def test_rigid_limit_equals_the_rigid_two_link_formula(arms, name):
    """With the elastic coordinates at rest (the E -> oo limit: K_ee ~ E forces q_e -> 0) the joint
    block of M and the joint torques equal the hand-written rigid two-link formula; and the
    quasi-static deflection K_ee^-1 h_e of the fundamental motion vanishes like 1/E."""
    data = copy.deepcopy(_data(name))
    data["gravity"]["magnitude"] = 9.81
    arm = arm_from_dict(data)
    rng = np.random.default_rng(16)
    q = np.zeros((40, arm.n))
    q[:, :2] = rng.uniform(-3, 3, (40, 2))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    qd[:, :2], qdd[:, :2] = rng.normal(size=(2, 40, 2))
    tau, M = _rigid_two_link(data, q, qd, qdd)
    assert _rel(arm.actuator_forces(q, qd, qdd), tau) < 1e-12
    assert _rel(arm.mass(q)[:, :2, :2], M) < 1e-12
    defl = []
    for scale in (1e4, 1e6):
        d = copy.deepcopy(data)
        for link in d["chain"]:
            if link["body"]["kind"] == "flexible":
                link["body"]["youngs_modulus"] *= scale
        a = arm_from_dict(d)
        _, _, K, h = a.linear_matrices(np.linspace(0, 1, 5), 2 * np.pi)
        y = np.linalg.solve(K[:, 2:, 2:], h[:, 2:, None])[..., 0]
        defl.append(np.abs(y).max())
    assert defl[1] / defl[0] == pytest.approx(1e-2, rel=1e-3)


# -- (7) a horizontal cantilever under gravity ----------------------------------------------------


def _cantilever(n_modes, **body):
    d = _data("single_link_chain")
    b = d["chain"][0]["body"]
    b.pop("payload")
    b["modes"] = {"count": n_modes}
    b.update(body)
    d["motion"][0].update(offset=0.0, amplitude=0.0)  # held horizontal
    return arm_from_dict(d), b


@pytest.mark.parametrize("n_modes, tol", [(2, 1e-2), (3, 1e-3)])
def test_cantilever_static_tip_deflection(n_modes, tol):
    """K_ee q_e = h_e of the link held horizontal gives w(l) = -rho A g l^4 / (8 E I) within the modal
    truncation error (<= 1 % with N = 2)."""
    arm, b = _cantilever(n_modes)
    _, _, K, h = arm.linear_matrices(np.zeros(1), 1.0)
    qe = np.linalg.solve(K[0, 1:, 1:], h[0, 1:])
    w_tip = arm.mode_tip_deflection(np.r_[0.0, qe][None])[0]
    exact = -b["density"] * b["area"] * 9.81 * b["length"] ** 4 / (8 * b["youngs_modulus"] * b["second_moment"])
    assert abs(w_tip / exact - 1) < tol


# -- (8) a spinning beam: the Southwell coefficient ------------------------------------------------

#: Southwell coefficient of mode 1 of a uniform clamped-free beam spinning about its root
#: (omega^2 = omega_0^2 + k Omega^2 for bending out of the plane of rotation; zero hub radius):
#: 1.1933 (Wright, Smith, Thresher & Wang 1982, J. Appl. Mech. 49; Hodges & Rutkowski 1981).
SOUTHWELL_1 = 1.1933


def _first_frequency_sq(arm, rate):
    p = arm._pvec
    M, _, K, _ = arm.equations.linear(np.zeros((1, 1)), np.full((1, 1), rate), np.zeros((1, 1)), p)
    return np.linalg.eigvals(np.linalg.solve(M[0, 1:, 1:], K[0, 1:, 1:])).real.min()


@pytest.mark.parametrize("n_modes", [1, 3])
def test_spinning_beam_southwell_coefficient(n_modes):
    """Locked-joint frequency of a beam spinning at a constant rate in its own plane, no gravity:
    the geometric stiffness of the centrifugal tension adds k Omega^2 (k = 1.1933), and the in-plane
    centrifugal softening -Omega^2 leaves omega^2 = omega_0^2 + (k - 1) Omega^2."""
    on, _ = _cantilever(n_modes, options={"geometric_stiffness": True})
    off, _ = _cantilever(n_modes)
    for arm in (on, off):
        arm.gravity[:] = 0.0
    on.params["gy"] = off.params["gy"] = 0.0
    on._pvec[-1] = off._pvec[-1] = 0.0
    w0 = _first_frequency_sq(on, 0.0)
    rate = 0.05 * math.sqrt(w0)  # small rate: the quadratic law, not its higher-order corrections
    k_on = (_first_frequency_sq(on, rate) - w0) / rate**2
    k_off = (_first_frequency_sq(off, rate) - w0) / rate**2
    assert k_off == pytest.approx(-1.0, abs=2e-3)
    assert k_on == pytest.approx(SOUTHWELL_1 - 1.0, abs=5e-4)
    assert k_on - k_off == pytest.approx(SOUTHWELL_1, abs=5e-4)


# -- (9) bad chain files ---------------------------------------------------------------------------


def _bad(edit):
    d = _data("rr_rigid_flexible")
    edit(d)
    return d


BAD = {
    "prismatic_without_direction": (lambda d: d["chain"][0]["joint"].update(type="prismatic"),
                                    ["chain[0].joint", "direction"]),
    "flexible_without_E": (lambda d: d["chain"][1]["body"].pop("youngs_modulus"),
                           ["chain[1].body", "youngs_modulus"]),
    "zero_modes": (lambda d: d["chain"][1]["body"]["modes"].update(count=0), ["chain[1].body.modes.count", ">= 1", "got 0"]),
    "motion_mismatch": (lambda d: d["motion"].pop(), ["motion", "expected 2", "got 1"]),
    "unknown_body_kind": (lambda d: d["chain"][1]["body"].update(kind="elastic"),
                          ["chain[1].body.kind", "rigid", "flexible", "'elastic'"]),
    "negative_length": (lambda d: d["chain"][1]["body"].update(length=-0.5), ["chain[1].body.length", "> 0", "-0.5"]),
    "negative_rigid_length": (lambda d: d["chain"][0]["body"].update(length=-0.3),
                              ["chain[0].body.length", ">= 0", "-0.3"]),
    "zero_direction": (lambda d: d["chain"][0]["joint"].update(type="prismatic", direction=[0.0, 0.0]),
                       ["chain[0].joint.direction", "non-zero", "[0.0, 0.0]"]),
    "beta_l_count": (lambda d: d["chain"][1]["body"]["modes"].update(beta_l=[1.875]),
                     ["chain[1].body.modes.beta_l", "expected 2", "got 1"]),
    "parameters_with_chain": (lambda d: d.update(parameters={"length": 1.0}), ["parameters"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_chain_files_are_rejected_with_file_key_expected_found(case):
    edit, needles = BAD[case]
    with pytest.raises(ConfigError) as err:
        arm_from_dict(_bad(edit), "config/arms/bad_chain.yaml")
    msg = str(err.value)
    assert msg.startswith("config/arms/bad_chain.yaml: ")
    for needle in needles:
        assert needle in msg, (needle, msg)


# -- (10) the derivation is done once per structure ---------------------------------------------------


def test_derivation_is_cached_in_memory_and_on_disk(tmp_path, monkeypatch):
    monkeypatch.setenv(symbolic.CACHE_ENV, str(tmp_path))
    structure = flexstudy.load_arm(ARMS / "single_link_chain.yaml").structure
    key = symbolic.structure_key(structure)
    monkeypatch.delitem(symbolic._MEMORY, key, raising=False)
    first = symbolic.compile_chain(structure)
    assert (tmp_path / f"chain_{key}.py").is_file()
    assert symbolic.compile_chain(structure) is first  # memory
    symbolic._MEMORY.pop(key)

    def no_derivation(_):
        raise AssertionError("derived again")

    monkeypatch.setattr(symbolic, "_generate", no_derivation)
    again = symbolic.compile_chain(structure)  # disk
    assert again.source == first.source
    # a different structure has a different key
    other = (symbolic.LinkStructure("revolute", symbolic.BodyStructure("rigid")),)
    assert symbolic.structure_key(other) != key


# -- (11) bad modal input of a flexible body is rejected at construction ------------------------------


def _modes(name, k, modes):
    d = _data(name)
    d["chain"][k]["body"]["modes"] = modes
    return d


MODAL_BAD = {
    # rr_rigid_flexible: chain[0] rigid, chain[1] flexible; rr_two_flexible: both flexible
    "repeated": ("rr_rigid_flexible", 1, {"count": 2, "beta_l": [1.875, 1.875]},
                 ["chain[1].body.modes.beta_l: expected distinct values", "[0] = 1.875 and [1] = 1.875"]),
    "repeated_first_body": ("rr_two_flexible", 0, {"count": 2, "beta_l": [4.694, 4.694]},
                            ["chain[0].body.modes.beta_l: expected distinct values", "[0] = 4.694 and [1] = 4.694"]),
    "repeated_second_body": ("rr_two_flexible", 1, {"count": 2, "beta_l": [1.875, 1.875]},
                             ["chain[1].body.modes.beta_l: expected distinct values"]),
    "non_positive": ("rr_rigid_flexible", 1, {"count": 2, "beta_l": [1.875, -4.694]},
                     ["chain[1].body.modes.beta_l[1]: expected a number > 0; got -4.694"]),
    "dependent": ("rr_rigid_flexible", 1, {"count": 2, "beta_l": [1.875, 1.87501]},
                  ["chain[1].body.modes.beta_l: expected values whose modal mass matrix", "positive definite"]),
    "off_root": ("rr_rigid_flexible", 1, {"count": 2, "beta_l": [1.875, 4.0], "check_roots": True},
                 ["chain[1].body.modes.beta_l: expected roots of cos(b) cosh(b) = -1",
                  "chain[1].body.modes.check_roots is true", "[1] = 4.0 (nearest root 4.694091133)"]),
}


@pytest.mark.parametrize("case", sorted(MODAL_BAD))
def test_chain_bad_modal_input_rejected(case):
    name, k, modes, needles = MODAL_BAD[case]
    with pytest.raises(ConfigError) as err:
        arm_from_dict(_modes(name, k, modes), "config/arms/bad_chain.yaml")
    msg = str(err.value)
    assert msg.startswith("config/arms/bad_chain.yaml: "), msg
    for needle in needles:
        assert needle in msg, (needle, msg)


@pytest.mark.parametrize("modes", [{"count": 2, "beta_l": [1.8751, 4.6941], "check_roots": True},
                                   {"count": 2, "beta_l": [1.875, 4.0]}])  # check_roots is false by default
def test_chain_good_modal_input_accepted(modes):
    arm = arm_from_dict(_modes("rr_rigid_flexible", 1, modes), "config/arms/good_chain.yaml")
    np.testing.assert_array_equal(arm.modes.beta_l, modes["beta_l"])
