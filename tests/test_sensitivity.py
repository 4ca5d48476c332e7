"""Derivatives of the monodromy and of the multipliers: exact answers and central differences."""

import copy

import numpy as np
import pytest
from scipy.linalg import expm_frechet

from conftest import ARMS_DIR
from flexstudy.engine.armbatch import SampledArmsSystem
from flexstudy.engine.floquet import FunctionSystem, monodromies_at
from flexstudy.engine.sensitivity import monodromy_sensitivity, multiplier_derivatives, rho_sensitivity
from flexstudy.errors import ConfigError
from flexstudy.models.arms import arm_from_dict, parameter_path, read_yaml, set_path


def test_constant_system_is_the_frechet_derivative_of_expm():
    """P = A + p B constant: Phi = expm(P T), dPhi/dp = L(P T, B T) (scipy's expm_frechet)."""
    rng = np.random.default_rng(3)
    A, Bm = rng.normal(size=(2, 4, 4))
    T = 0.7
    system = FunctionSystem(lambda t: np.broadcast_to(A, (t.size, 4, 4)), T)
    sens = monodromy_sensitivity(system, lambda t, idx: np.broadcast_to(Bm, (t.size, len(idx), 1, 4, 4)), 1, tol=1e-12)
    exact_phi, exact_d = expm_frechet(A * T, Bm * T)
    assert np.allclose(sens.monodromy[0], exact_phi, rtol=0, atol=1e-12 * np.abs(exact_phi).max())
    assert np.allclose(sens.d_monodromy[0, 0], exact_d, rtol=0, atol=1e-11 * np.abs(exact_d).max())
    assert sens.converged.all()


def test_multiplier_derivative_of_a_diagonalisable_matrix():
    """d mu = v^H dPhi u / v^H u against the eigenvalues of Phi + eps dPhi (eps -> 0, Richardson)."""
    rng = np.random.default_rng(5)
    phi = rng.normal(size=(1, 5, 5))
    d = rng.normal(size=(1, 1, 5, 5))
    mult, dmult, cond = multiplier_derivatives(phi, d)

    def eig_sorted(x):
        return multiplier_derivatives(x, d)[0]

    eps = 1e-5
    fd = [(eig_sorted(phi + e * d[:, 0]) - eig_sorted(phi - e * d[:, 0])) / (2 * e) for e in (eps, eps / 2)]
    fd = (4 * fd[1] - fd[0]) / 3
    assert np.allclose(dmult[:, 0], fd, rtol=1e-7, atol=1e-9)
    assert np.all(cond >= 1.0 - 1e-12)


# the papers' arms and one chain: (file, Omega, gain ranges, arm-parameter ranges, points, the value's tol);
# the central differences are of the same discrete monodromy, so a coarser tol tests the same identity
CASES = {
    "single_link": ("single_link.yaml", 8 * np.pi, {"kp1": (2.0, 200.0), "kd1": (0.5, 30.0)},
                    {"length": (0.7, 1.1), "payload_mass": (0.05, 0.4)}, 80, 1e-7),
    "tr_manipulator": ("tr_manipulator.yaml", np.pi, {"kp1": (10.0, 100.0), "kp2": (10.0, 100.0),
                                                      "kd1": (1.0, 6.0), "kd2": (1.0, 6.0)},
                       {"length": (0.4, 0.6)}, 24, 1e-5),
    "rr_rigid_flexible": ("rr_rigid_flexible.yaml", np.pi, {"kp1": (2.0, 10.0), "kp2": (1.0, 6.0),
                                                            "kd1": (0.5, 2.0), "kd2": (0.2, 1.0)},
                          {"chain[1].body.length": (0.4, 0.6)}, 12, 1e-5),
}


def _fd_rho(data, omega, gains, values, which, steps):
    """Central differences (Richardson of h and h/2, h = 1e-4 |x|) of |rho|max of the engine's discrete
    monodromy at the step counts ``steps``, for parameter ``which`` at every point."""
    B = len(steps)
    model = arm_from_dict(data)
    x0 = np.asarray(gains[which] if which in gains else values[which], dtype=float)
    h = 1e-4 * np.abs(x0)
    arms, idx, kps, kds, ns = [], [], [], [], []
    offsets = (-2.0, -1.0, 1.0, 2.0)  # x0 + o h/2
    for b in range(B):
        for o in offsets:
            g = {k: np.array([v[b]]) for k, v in gains.items()}
            d = copy.deepcopy(data)
            vals = {k: v[b] for k, v in values.items()}
            if which in g:
                g[which] = g[which] + o * h[b] / 2
            else:
                vals[which] = vals[which] + o * h[b] / 2
            for k, v in vals.items():
                set_path(d, parameter_path(d, k)[0], float(v))
            arms.append(arm_from_dict(d))
            kp, kd = model.gain_matrices(g)
            kps.append(kp[0]), kds.append(kd[0]), ns.append(steps[b])
            idx.append(len(arms) - 1)
    sys = SampledArmsSystem(arms, omega, np.array(idx), np.array(kps), np.array(kds))
    rho = np.abs(np.linalg.eigvals(monodromies_at(sys, np.array(ns)))).max(axis=-1).reshape(B, 4)
    d_h = (rho[:, 3] - rho[:, 0]) / (2 * h)
    d_h2 = (rho[:, 2] - rho[:, 1]) / h
    return (4 * d_h2 - d_h) / 3


@pytest.mark.parametrize("case", sorted(CASES))
def test_gradient_against_central_differences(case):
    """At random points (gains and arm parameters) where the largest multiplier is simple, the exact
    gradient of |rho|max agrees with central differences of the same discrete monodromy to 1e-6."""
    fname, omega, gain_ranges, par_ranges, n, tol = CASES[case]
    data = read_yaml(ARMS_DIR / fname)
    rng = np.random.default_rng(sorted(CASES).index(case) + 11)
    gains = {k: np.exp(rng.uniform(np.log(lo), np.log(hi), n)) for k, (lo, hi) in gain_ranges.items()}
    values = {k: rng.uniform(lo, hi, n) for k, (lo, hi) in par_ranges.items()}
    params = list(gain_ranges)[:1] + list(gain_ranges)[-1:] + list(par_ranges)
    s = rho_sensitivity(data, omega, gains, params, values=values, tol=tol)
    assert s.converged.all()
    mod = np.abs(s.multipliers)
    # a simple largest multiplier (or pair) with a gap: central differences do not cross another one
    distinct = np.array([np.min(np.abs(mod[b, 1:][np.abs(s.multipliers[b, 1:] - np.conj(s.multipliers[b, 0]))
                                                  > 1e-9 * mod[b, 0]] - mod[b, 0]), initial=np.inf)
                         for b in range(n)])
    keep = s.simple & (distinct > 1e-3 * mod[:, 0])
    assert keep.sum() >= {"single_link": 70, "tr_manipulator": 20, "rr_rigid_flexible": 10}[case]  # >= 100 in all
    sub = np.where(keep)[0]
    g_sub = {k: v[sub] for k, v in gains.items()}
    v_sub = {k: v[sub] for k, v in values.items()}
    for j, p in enumerate(params):
        fd = _fd_rho(data, omega, g_sub, v_sub, p, s.sensitivity.steps_used[sub])
        rel = np.abs(s.gradient[sub, j] - fd) / np.maximum(np.abs(fd), 1e-12)
        assert rel.max() <= 1e-6, (p, rel.max(), sub[np.argmax(rel)])
        # the derivative's own error estimate (vs the continuous derivative) meets the request
        scale = np.abs(s.values[:, j]).max()
        bad = s.gradient_error[sub, j] > np.maximum(1e-6 * np.abs(s.gradient[sub, j]), tol / scale)
        assert not bad.any(), (p, s.gradient_error[sub, j][bad], s.gradient[sub, j][bad], scale, s.sensitivity.condition[sub][bad][:, 0], np.linalg.norm(s.sensitivity.d_monodromy[sub][bad][:, j], axis=(-2, -1)))


def test_refined_steps_confirm_the_error_estimate(single_link_data):
    """The derivative at the accepted count against one at four times the count (a refined run)."""
    g = {"kp1": np.array([20.0, 150.0]), "kd1": np.array([6.0, 2.0])}
    s = rho_sensitivity(single_link_data, 10 * np.pi, g, ["kp1", "kd1", "length"], tol=1e-9)
    fine = rho_sensitivity(single_link_data, 10 * np.pi, g, ["kp1", "kd1", "length"], tol=1e-13)
    assert np.all(fine.sensitivity.steps_used >= s.sensitivity.steps_used)
    err = np.abs(s.gradient - fine.gradient)
    assert np.all(err <= 10 * s.gradient_error + 1e-12 * np.abs(fine.gradient))
    assert np.all(err <= 1e-6 * np.abs(fine.gradient))


def test_active_set_of_a_complex_pair_is_one_multiplier(single_link_data):
    """A complex pair shares the largest modulus: one active multiplier (the pair's gradient is common)."""
    s = rho_sensitivity(single_link_data, 10 * np.pi, {"kp1": [100.0], "kd1": [3.0]}, ["kp1", "kd1"])
    m = s.multipliers[0]
    assert abs(m[0].imag) > 0 and np.isclose(m[1], np.conj(m[0]))
    assert s.simple[0] and s.active[0].size == 1
    assert np.allclose(s.active_gradients[0][0], s.gradient[0])


@pytest.mark.parametrize("bad", ["parameters.motion", "no_such_key", "chain[3].body.length"])
def test_a_parameter_that_is_not_numeric_is_rejected(single_link_data, bad):
    with pytest.raises(ConfigError, match="numeric parameter"):
        rho_sensitivity(single_link_data, np.pi, {"kp1": [20.0], "kd1": [6.0]}, ["kp1", bad])


def test_arm_parameters_need_the_arm_file(single_link_arm):
    # a key path that is not one of the model's own ``params`` needs the arm file's content
    with pytest.raises(ConfigError, match="arm file's content"):
        rho_sensitivity(single_link_arm, np.pi, {"kp1": [20.0], "kd1": [6.0]}, ["modes.count"])
    # the model's own parameters by name do not: the gradient equals the one from the file
    data = read_yaml(ARMS_DIR / "single_link.yaml")
    a = rho_sensitivity(single_link_arm, np.pi, {"kp1": [20.0], "kd1": [6.0]}, ["length"])
    b = rho_sensitivity(data, np.pi, {"kp1": [20.0], "kd1": [6.0]}, ["length"])
    assert a.gradient[0, 0] == pytest.approx(b.gradient[0, 0], rel=1e-9)
    s = rho_sensitivity(single_link_arm, np.pi, {"kp1": [20.0], "kd1": [6.0]}, ["kp1", "kd1"])
    assert s.gradient.shape == (1, 2) and s.converged.all()
