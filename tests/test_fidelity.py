"""Model options of the single-link arm and the fidelity studies (flexstudy.response.fidelity, flexstudy.models.hifi).

* N = 1 without options is the paper's model, bit for bit.
* The options' equations of motion are the Lagrange equations of the link with the
  foreshortening u(x) = -1/2 int_0^x w'^2 in its kinematics, kept to second order in q_e:
  an independent Lagrangian built here with the *full* foreshortened kinematics (mass matrix
  by quadrature, Coriolis forces from its Christoffel symbols, potential by quadrature) is
  expanded in powers of the elastic amplitude, and its low-order part must be the model.
* The analytic linearization with options on matches central differences of the model.
* K_g equals int N X_i' X_j' with the axial force N(x) of the rigid motion integrated here by
  Newton's law, and a spinning beam's first frequency rises as Southwell's
  omega^2 = omega_0^2 + alpha Omega^2, alpha = 1.193 (the in-plane motion of the arm adds -Omega^2).
* The foreshortened tip is that of an inextensible curve of the same w(x).
"""

import copy
from pathlib import Path

import numpy as np
import pytest
from linearization import assert_mck_match
from scipy.integrate import quad
from scipy.linalg import eigh
from scipy.optimize import brentq

import flexstudy
from flexstudy import ConfigError
from flexstudy.models.arms import read_yaml
from flexstudy.response.fidelity import (MODEL_LEVELS, arm_variant, elastic_frequencies, fidelity_frame, fidelity_table,
                                mode_convergence_rows, variant_data)
from flexstudy.models.modes import clamped_free_roots, mode_shape
from flexstudy.papers.reference import PAPERS

ARMS_DIR = Path(__file__).parents[1] / "config" / "arms"
SL = ARMS_DIR / "single_link.yaml"
GS = {"geometric_stiffness": True, "foreshortening": False}
BEST = {"geometric_stiffness": True, "foreshortening": True}
OFF = {"geometric_stiffness": False, "foreshortening": False}


@pytest.fixture(scope="module")
def data():
    return read_yaml(SL)


# ---------------------------------------------------------------- the paper's model is the default
def test_paper_level_is_the_paper_model_exactly(data):
    ref = flexstudy.load_arm(SL)
    assert ref.options == OFF
    explicit = copy.deepcopy(data)
    explicit["options"] = dict(OFF)
    arms = [arm_variant(data, None, OFF), arm_variant(data, 1, OFF), flexstudy.arm_from_dict(explicit, "x")]
    rng = np.random.default_rng(0)
    q = rng.normal(size=(5, 2)) * [1.0, 0.02]
    qd = rng.normal(size=(5, 2))
    t = np.linspace(0.0, 0.5, 7)
    for arm in arms:
        assert arm.n_modes == 1 and arm.modes.beta_l[0] == 1.875
        np.testing.assert_array_equal(arm.mass(q), ref.mass(q))
        np.testing.assert_array_equal(arm.bias(q, qd), ref.bias(q, qd))
        np.testing.assert_array_equal(arm.potential(q), ref.potential(q))
        for a, b in zip(arm.linear_matrices(t, 6 * np.pi), ref.linear_matrices(t, 6 * np.pi)):
            np.testing.assert_array_equal(a, b)
        for a, b in zip(arm.tip(q), ref.tip(q)):
            np.testing.assert_array_equal(a, b)
    assert variant_data(data, 1, None) == data


def test_variant_modes_keep_the_configured_root_and_add_exact_ones(data):
    d = variant_data(data, 4, GS)
    assert d["modes"]["count"] == 4
    np.testing.assert_array_equal(d["modes"]["beta_l"][0], 1.875)
    np.testing.assert_allclose(d["modes"]["beta_l"][1:], clamped_free_roots(4)[1:], rtol=1e-15)
    assert d["options"] == GS and "options" not in data  # the input is not changed
    arm = arm_variant(data, 4, BEST)
    assert arm.n == 5 and arm.geometric_stiffness_on and arm.foreshortening_on


def test_options_schema(data):
    bad = copy.deepcopy(data)
    bad["options"] = {"geometric_stiffnes": True}
    with pytest.raises(ConfigError, match="options"):
        flexstudy.arm_from_dict(bad, "typo.yaml")
    bad["options"] = {"geometric_stiffness": "yes"}
    with pytest.raises(ConfigError, match="options"):
        flexstudy.arm_from_dict(bad, "notbool.yaml")
    tr = read_yaml(ARMS_DIR / "tr_manipulator.yaml")
    tr["options"] = {"geometric_stiffness": True}
    with pytest.raises(ConfigError, match="options"):
        flexstudy.arm_from_dict(tr, "tr.yaml")


# ---------------------------------------------------------------- independent Lagrangian, foreshortened kinematics
_U, _W = np.polynomial.legendre.leggauss(48)


class FullLagrangian:
    """Link points at R(q_a) [x + u(x), w(x)], u = -1/2 int_0^x w'^2, tip payload, hub J1."""

    def __init__(self, arm):
        p = arm.params
        self.arm, self.l = arm, p["length"]
        self.mu, self.g, self.me = p["density"] * p["area"], p["gravity"], p["payload_mass"]
        l, bl = self.l, arm.modes.beta_l
        self.x = 0.5 * l * (_U + 1.0)
        self.wq = 0.5 * l * _W
        xs = np.append(self.x, l)  # quadrature nodes and the tip
        self.X = np.array([mode_shape(xs, b, l) for b in bl])  # (N, nx + 1)
        # S(x)_ij = int_0^x X_i' X_j', by its own Gauss rule on [0, x] at every node
        S = np.empty((xs.size, bl.size, bl.size))
        for k, xk in enumerate(xs):
            xi, wi = 0.5 * xk * (_U + 1.0), 0.5 * xk * _W
            d1 = np.array([mode_shape(xi, b, l, 1) for b in bl])
            S[k] = np.einsum("ik,jk,k->ij", d1, d1, wi)
        self.S = S

    def _points(self, q):
        qa, qe = q[0], q[1:]
        xs = np.append(self.x, self.l)
        w = qe @ self.X
        su = np.einsum("kij,j->ki", self.S, qe)  # (nx+1, N): -du/dq_e
        u = -0.5 * su @ qe
        c, s = np.cos(qa), np.sin(qa)
        pos = np.stack([(xs + u) * c - w * s, (xs + u) * s + w * c], axis=1)
        jac = np.zeros((xs.size, 2, q.size))
        jac[:, 0, 0] = -(xs + u) * s - w * c
        jac[:, 1, 0] = (xs + u) * c - w * s
        jac[:, 0, 1:] = -su * c - s * self.X.T
        jac[:, 1, 1:] = -su * s + c * self.X.T
        return pos, jac

    def mass(self, q):
        _, jac = self._points(q)
        M = self.mu * np.einsum("k,kai,kaj->ij", self.wq, jac[:-1], jac[:-1])
        M += self.me * jac[-1].T @ jac[-1]
        M[0, 0] += self.arm.params["hub_inertia"]
        return M

    def potential(self, q):
        pos, _ = self._points(q)
        p = self.arm.params
        qe = q[1:]
        return (self.mu * self.g * self.wq @ pos[:-1, 1] + self.me * self.g * pos[-1, 1]
                + 0.5 * p["youngs_modulus"] * p["second_moment"] * qe @ self.arm.modes.k_star @ qe)

    def forces(self, q, qd, qdd, h=1e-6):
        n = q.size
        dM = np.empty((n, n, n))
        dV = np.empty(n)
        for k in range(n):
            e = np.zeros(n)
            e[k] = h
            dM[k] = (self.mass(q + e) - self.mass(q - e)) / (2 * h)
            dV[k] = (self.potential(q + e) - self.potential(q - e)) / (2 * h)
        cor = np.einsum("kij,j,k->i", dM, qd, qd) - 0.5 * np.einsum("ijk,j,k->i", dM, qd, qd)
        drag = np.zeros(n)
        drag[0] = self.arm.params["drag"] * qd[0]
        return self.mass(q) @ qdd + cor + dV + drag


@pytest.mark.parametrize("n_modes", [1, 3])
def test_option_equations_are_the_second_order_lagrangian(data, n_modes):
    # Scale the elastic state by eps: the full Lagrangian's forces are polynomials in eps
    # (degree <= 4).  The model must be their part through eps^2 (hub row) and eps^1
    # (elastic rows); the dropped rest is O(eps^3) / O(eps^2) there.
    arm = arm_variant(data, n_modes, GS)
    full = FullLagrangian(arm)
    rng = np.random.default_rng(7)
    n = arm.n
    for _ in range(2):
        qa, qad, qadd = rng.uniform(0, np.pi), 10 * rng.normal(), 100 * rng.normal()
        e, ed, edd = rng.normal(size=n - 1), 20 * rng.normal(size=n - 1), 1e3 * rng.normal(size=n - 1)
        e /= 10 ** np.arange(n - 1)  # higher modes smaller, as in the arm's motion
        scale = 0.03 / np.abs(e @ arm.modes.X_tip + 1e-3)  # eps = 1: a few cm of tip deflection
        eps = np.linspace(-1.0, 1.0, 9) * scale

        def st(k):
            return (np.r_[qa, k * e], np.r_[qad, k * ed], np.r_[qadd, k * edd])

        F = np.array([full.forces(*st(k)) for k in eps])
        V = np.vander(eps, 5, increasing=True)
        coef = np.linalg.lstsq(V, F, rcond=None)[0]  # (5, n)
        model = np.array([arm.generalized_forces(*(v[None] for v in st(k)))[0] for k in eps])
        keep = np.zeros((5, n))
        keep[:3, 0] = 1.0
        keep[:2, 1:] = 1.0
        expect = V @ (coef * keep)
        scale_f = np.abs(F).max(axis=0)
        np.testing.assert_allclose(model, expect, rtol=0, atol=2e-7 * scale_f.max())
        # and the dropped part is not negligible at this amplitude (the check has teeth)
        assert np.abs(F - expect).max() > 1e2 * 2e-7 * scale_f.max()
        # geometric stiffness and foreshortened inertia are visible: differ from the paper's model
        paper = arm_variant(data, n_modes, OFF)
        paper_f = np.array([paper.generalized_forces(*(v[None] for v in st(k)))[0] for k in eps])
        assert np.abs(paper_f - expect).max() > 1e2 * 2e-7 * scale_f.max()


def test_potential_with_options_is_consistent(data):
    arm = arm_variant(data, 2, GS)
    full = FullLagrangian(arm)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = np.r_[rng.uniform(0, np.pi), 1e-3 * rng.normal(size=2)]
        # u enters V linearly and is exactly quadratic in q_e: the model potential is exact here
        np.testing.assert_allclose(arm.potential(q[None])[0], full.potential(q), rtol=1e-11, atol=1e-12)


# ---------------------------------------------------------------- linearization with options on
@pytest.mark.parametrize("n_modes,options", [(1, GS), (4, BEST), (2, {"geometric_stiffness": False, "foreshortening": True})])
def test_linear_matrices_with_options_match_numerical_linearization(data, n_modes, options):
    arm = arm_variant(data, n_modes, options)
    omega = 6.0 * np.pi
    t = np.array([0.0, 0.13, 0.29, 0.5, 0.71, 0.87]) * 2 * np.pi / omega
    ML, CL, KL, hL = arm.linear_matrices(t, omega)
    qR, qdR, qddR = arm.fundamental(t, omega)
    paper = arm_variant(data, n_modes, OFF)
    KP = paper.linear_matrices(t, omega)[2]
    assert_mck_match(arm, t, omega, ML, CL, KL)
    for k in range(t.size):
        Q0 = arm.generalized_forces(qR[k : k + 1], qdR[k : k + 1], qddR[k : k + 1])[0]
        tauR = arm.rigid_actuator_forces(t[k : k + 1], omega)[0]
        np.testing.assert_allclose(hL[k], -(Q0 - np.r_[tauR, np.zeros(n_modes)]), rtol=1e-12,
                                   atol=1e-12 * np.abs(Q0).max())
    if options["geometric_stiffness"]:
        np.testing.assert_allclose(KL[:, 1:, 1:] - KP[:, 1:, 1:], arm.geometric_stiffness(qR[:, 0], qdR[:, 0]),
                                   rtol=1e-12, atol=1e-9)
        assert np.abs(KL - KP).max() > 1.0  # N/m: the option changes the stiffness
    else:
        np.testing.assert_array_equal(KL, KP)


# ---------------------------------------------------------------- the geometric stiffness itself
def test_geometric_stiffness_is_the_axial_force_of_the_rigid_motion(data):
    arm = arm_variant(data, 3, GS)
    p = arm.params
    mu, l, g, me = p["density"] * p["area"], p["length"], p["gravity"], p["payload_mass"]
    bl = arm.modes.beta_l
    for qa, qad in [(0.3, 0.0), (1.2, 7.0), (np.pi / 2, -20.0), (2.8, 40.0)]:
        # Newton for the part [x, l] of the link, along the link: -N(x) + gravity = mass x acceleration,
        # acceleration of a point at xi: -xi qad^2 along the link (qa'' acts across it)
        def N(x):
            body = quad(lambda xi: mu * (xi * qad**2 - g * np.sin(qa)), x, l, epsabs=1e-13)[0]
            return body + me * (l * qad**2 - g * np.sin(qa))

        Kg = np.array([[quad(lambda x: N(x) * mode_shape(x, bi, l, 1) * mode_shape(x, bj, l, 1), 0, l,
                             epsabs=1e-11, limit=200)[0] for bj in bl] for bi in bl])
        np.testing.assert_allclose(arm.geometric_stiffness(qa, qad)[0], Kg, rtol=1e-8, atol=1e-8 * np.abs(Kg).max())


@pytest.mark.parametrize("n_modes", [1, 4])
def test_southwell_coefficient_of_a_spinning_beam(data, n_modes):
    # uniform clamped-free beam spinning at a constant rate about its root, no tip mass, no gravity:
    # out of the plane of rotation (geometric stiffness alone) omega^2 = omega_0^2 + alpha Omega^2,
    # alpha = 1.193 for mode 1; in the plane (the arm's case) the rotating frame adds -Omega^2.
    d = copy.deepcopy(data)
    d["parameters"].update(payload_mass=0.0, gravity=0.0)
    d["modes"] = {"count": n_modes}  # exact roots
    d["options"] = dict(GS)
    rate = 1.0  # rad/s of the law's amplitude: qa' = a * Omega at t = 0 for a sin law
    d["motion"] = [{"joint": "q_a", "offset": 0.0, "amplitude": rate, "waveform": "sin"}]
    arm = flexstudy.arm_from_dict(d, "spinning")
    p = arm.params
    ei = p["youngs_modulus"] * p["second_moment"]
    M = arm.linear_matrices(np.array([0.0]), 1.0)[0][0, 1:, 1:]
    w0 = np.sqrt(eigh(ei * arm.modes.k_star, M, eigvals_only=True))
    for ratio in (0.02, 0.05):
        Om = ratio * w0[0]
        K = arm.linear_matrices(np.array([0.0]), Om / rate)[2][0, 1:, 1:]
        w_in = np.sqrt(eigh(K, M, eigvals_only=True))
        w_out = np.sqrt(eigh(ei * arm.modes.k_star + arm.geometric_stiffness(0.0, Om)[0], M, eigvals_only=True))
        alpha_out = (w_out[0] ** 2 - w0[0] ** 2) / Om**2
        alpha_in = (w_in[0] ** 2 - w0[0] ** 2) / Om**2
        assert alpha_out == pytest.approx(1.193, abs=1.5e-3)
        assert alpha_in == pytest.approx(1.193 - 1.0, abs=1.5e-3)
    # the paper's model (no geometric stiffness) only softens: omega^2 = omega_0^2 - Omega^2
    paper = arm_variant(d, n_modes, OFF)
    K = paper.linear_matrices(np.array([0.0]), Om / rate)[2][0, 1:, 1:]
    w_p = np.sqrt(eigh(K, M, eigvals_only=True))
    assert (w_p[0] ** 2 - w0[0] ** 2) / Om**2 == pytest.approx(-1.0, abs=1e-9)


def test_foreshortened_tip_is_that_of_an_inextensible_curve(data):
    arm = arm_variant(data, 2, BEST)
    l = arm.params["length"]
    bl = arm.modes.beta_l
    for qe, qa in [(np.array([0.004, -0.0005]), 0.4), (np.array([-0.01, 0.001]), 2.0)]:
        slope = lambda x: sum(c * mode_shape(x, b, l, 1) for c, b in zip(qe, bl))  # noqa: E731
        arc = lambda xs: quad(lambda x: np.sqrt(1.0 + slope(x) ** 2), 0, xs, epsabs=1e-14)[0] - l  # noqa: E731
        xs = brentq(arc, 0.9 * l, l, xtol=1e-15)
        ws = sum(c * mode_shape(xs, b, l) for c, b in zip(qe, bl))
        x, y = arm.tip(np.r_[qa, qe][None])
        local = np.array([x[0] * np.cos(qa) + y[0] * np.sin(qa), -x[0] * np.sin(qa) + y[0] * np.cos(qa)])
        we = qe @ arm.modes.X_tip
        # along the link: l + u_E matches the arc-length condition to O(w'^4); across it the
        # assumed-mode w_E is kept (the curve's w at its shortened abscissa differs at O(w'^2 w))
        u_err = abs(local[0] - xs)
        assert u_err < 0.05 * (l - xs)
        assert local[1] == pytest.approx(we, rel=1e-13)
        assert abs(ws - we) < 0.05 * abs(we)
        paper = arm_variant(data, 2, OFF)
        xp, yp = paper.tip(np.r_[qa, qe][None])
        assert np.hypot(xp[0] - x[0], yp[0] - y[0]) == pytest.approx(l - xs, rel=0.05)


# ---------------------------------------------------------------- study functions
def test_fidelity_frame_and_table(data):
    gains = dict(PAPERS["single_link_2023"]["gains"]["6pi"])
    omega = 6 * np.pi
    df, meta = fidelity_frame(data, omega, gains)
    assert list(df["model"].unique()) == list(MODEL_LEVELS)
    assert {"model", "t", "y1", "w_E", "x_E", "y_E", "tau1", "tau1_law"} <= set(df.columns)
    sizes = df.groupby("model").size()
    assert (sizes == sizes.iloc[0]).all()
    assert meta["best"]["n_modes"] == 4 and meta["best"]["options"] == BEST
    tab = fidelity_table({"6pi": df}, {"6pi": omega})
    assert set(tab["model"]) == {"paper", "gs"} and set(tab["reference"]) == {"best"}
    paper, gs = (tab.set_index("model").loc[m] for m in ("paper", "gs"))
    # the geometric stiffness carries most of the gap: gs is far closer to best than paper is
    assert gs["max_abs_diff_y1"] < 0.1 * paper["max_abs_diff_y1"]
    assert gs["max_abs_diff_tau1_law"] < 0.1 * paper["max_abs_diff_tau1_law"]  # 0.0053 vs 0.53 N m
    assert gs["max_abs_diff_tau1"] < 0.2 * paper["max_abs_diff_tau1"]  # reconstruction: 0.090 vs 0.64 N m
    # both torques of a level are compared with the reference's applied torque (best's law)
    best = df[df["model"] == "best"]
    sub = df[df["model"] == "paper"]
    assert paper["max_abs_diff_tau1_law"] == pytest.approx(np.abs(sub["tau1_law"].to_numpy() - best["tau1_law"].to_numpy()).max())
    assert paper["max_abs_diff_tau1"] == pytest.approx(np.abs(sub["tau1"].to_numpy() - best["tau1_law"].to_numpy()).max())
    with pytest.raises(ConfigError, match=r"missing columns \['tau1_law'\]"):
        fidelity_table({"6pi": df.drop(columns="tau1_law")}, {"6pi": omega})
    # a reference equal to a level gives zero for it
    ref = df[df["model"] == "gs"].drop(columns="model")
    tab2 = fidelity_table({"6pi": df}, {"6pi": omega}, {"6pi": ref})
    row = tab2.set_index("model").loc["gs"]
    assert row["max_abs_diff_y1"] == 0.0 and row["max_tip_distance"] == 0.0 and row["reference"] == "hifi"


def test_applied_law_torque_is_closer_to_the_nonlinear_truth(data):
    """For one model, its own nonlinear closed-loop simulation (flexstudy.response.nonlinear) applies the
    law to the true response: that torque is the truth for the model.  The applied-law torque on the
    linear response (tau1_law) is within 1.9 N m of it at 10 pi; the eq.-65 reconstruction (tau1),
    with the second-order terms the linearization drops, 8.8 N m (paper level, measured)."""
    from flexstudy.response.nonlinear import nonlinear_table
    from flexstudy.design.study import periodic_table

    omega = 10 * np.pi
    gains = dict(PAPERS["single_link_2023"]["gains"]["10pi"])
    arm = arm_variant(data, None, OFF)
    df, _ = fidelity_frame(data, omega, gains, levels={"paper": MODEL_LEVELS["paper"]})
    per, _ = periodic_table(arm, omega, gains)
    nl, meta = nonlinear_table(arm, omega, gains, per)
    assert meta["converged"]
    np.testing.assert_allclose(df["y1"], per["y1"], rtol=0, atol=0)  # the same linear response
    truth = nl["tau1"].to_numpy()
    err_law = np.abs(df["tau1_law"].to_numpy() - truth).max()
    err_rec = np.abs(df["tau1"].to_numpy() - truth).max()
    assert err_law < 0.3 * err_rec
    assert err_law < 0.1 * np.abs(truth - truth.mean()).max()


def test_mode_convergence_rows_start_from_the_paper_model(data):
    gains = dict(PAPERS["single_link_2023"]["gains"]["2pi"])
    tab = mode_convergence_rows(data, "2pi", 2 * np.pi, gains, modes=(1, 2))
    assert list(tab["n_modes"]) == [1, 2]
    arm = flexstudy.load_arm(SL)
    fl = flexstudy.engine.stability.floquet(arm, 2 * np.pi, {k: np.array([v]) for k, v in gains.items()})
    assert tab["rho_max"].iloc[0] == pytest.approx(float(fl.rho_max[0]), rel=1e-12)
    np.testing.assert_allclose(tab["omega_e1"].iloc[0], elastic_frequencies(arm)[0], rtol=1e-15)
    assert np.isnan(tab["omega_e2"].iloc[0]) and tab["omega_e2"].iloc[1] > 5 * tab["omega_e1"].iloc[1]
    # hub held: the clamped-free beam with its payload; mode 1 at 1.875 close to the classical value
    p = arm.params
    mu = p["density"] * p["area"]
    assert 100.0 < tab["omega_e1"].iloc[0] < 1.875**2 * np.sqrt(p["youngs_modulus"] * p["second_moment"] / (mu * p["length"] ** 4))


# ---------------------------------------------------------------- optional high-fidelity reference
def test_hifi_ancf_model_agrees_with_the_best_level(data):
    pytest.importorskip("exudyn")
    from flexstudy.models.hifi import hifi_response

    arm = flexstudy.load_arm(SL)
    omega, gains = 6 * np.pi, dict(PAPERS["single_link_2023"]["gains"]["6pi"])
    hf, meta = hifi_response(arm, omega, gains, elements=8, steps_per_period=1200, tol=1e-5)
    assert meta["periodicity_residual_y1"] < 1e-5 and meta["elements"] == 8
    df, _ = fidelity_frame(data, omega, gains)
    tab = fidelity_table({"6pi": df}, {"6pi": omega}, {"6pi": hf}).set_index("model")
    # the paper's model is ~5% off in Delta q_a; gs and best are within ~1% of the ANCF model
    assert tab.loc["paper", "rel_diff_y1"] > 0.03
    assert tab.loc["gs", "rel_diff_y1"] < 0.015 and tab.loc["best", "rel_diff_y1"] < 0.015
    assert tab.loc["best", "max_tip_distance"] < 0.2 * tab.loc["paper", "max_tip_distance"]
    # the ANCF model's torque is the same law with the same rigid torque (observed 3e-12 N m) ...
    from flexstudy.response.inverse import applied_actuator_forces

    law = applied_actuator_forces(arm, omega, gains, hf["t"].to_numpy(), hf[["y1"]].to_numpy(), hf[["dy1"]].to_numpy())
    np.testing.assert_allclose(hf["tau1"], law[:, 0], rtol=0, atol=1e-9 * np.abs(law).max())
    # ... and the applied-law torque of every level is closer to it than the eq.-65 reconstruction
    # (observed: paper 0.52 vs 0.63, gs 0.030 vs 0.078, best 0.035 vs 0.079 N m)
    assert np.all(tab["max_abs_diff_tau1_law"] < tab["max_abs_diff_tau1"])
    assert np.all(tab.loc[["gs", "best"], "max_abs_diff_tau1_law"] < 0.6 * tab.loc[["gs", "best"], "max_abs_diff_tau1"])


def test_hifi_target_without_exudyn_stops_before_any_job(tmp_path):
    # `snakemake hifi` where Exudyn is not installed: one clear line naming the package and its pin, from
    # the DAG, before any job runs (instead of a ModuleNotFoundError inside the first hifi job)
    import importlib.util
    import os
    import subprocess
    import sys

    if importlib.util.find_spec("exudyn") is not None:
        pytest.skip("Exudyn is installed: the target runs")
    root = Path(__file__).parents[1]
    exe = Path(sys.executable).with_name("snakemake")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run([str(exe), "-s", str(root / "Snakefile"), "-d", str(tmp_path), "--configfile",
                           str(root / "tests" / "data" / "smoke_single.yaml"), "-j1", "hifi"],
                          capture_output=True, text=True, timeout=120, env=env)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "the target `hifi` needs Exudyn" in out and "pip install exudyn==1.13.6" in out
    assert not (tmp_path / "results").exists()  # nothing ran
