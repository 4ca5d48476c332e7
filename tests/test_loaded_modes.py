"""Loaded assumed modes (``modes.shape: loaded``) and the finite-element reference (flexstudy.models.fe_beam).

The FE model is checked against exact answers (clamped-free roots; the loaded beam's frequency
equation); the loaded shapes against their own invariants (Rayleigh quotients, orthogonality with
respect to the loaded mass operator); the locked-joint frequencies of the assumed-mode models
against the FE model with 100 elements per flexible link.
"""

import copy
from pathlib import Path

import numpy as np
import pytest

from flexstudy import ConfigError
from flexstudy.models.arms import arm_from_dict, read_yaml
from flexstudy.models.fe_beam import locked_chain_fe, locked_reference, with_modes
from flexstudy.models.modes import (TipLoad, clamped_free_roots, loaded_frequency_equation, loaded_roots, modal_constants,
                             mode_shape)

DATA = Path(__file__).parent / "data"
ARMS = Path(__file__).parents[1] / "config" / "arms"

#: first roots of cos(b) cosh(b) = -1, as printed in every vibration handbook
HANDBOOK_ROOTS = [1.8751, 4.6941, 7.8548]
BEAM = {"kind": "flexible", "length": 0.5, "area": 1.2e-4, "density": 2700.0, "youngs_modulus": 6.9e10,
        "second_moment": 1.6e-10}
MU, EI, L = 2700.0 * 1.2e-4, 6.9e10 * 1.6e-10, 0.5


def _omega(b):
    return (np.asarray(b) / L) ** 2 * np.sqrt(EI / MU)


def _beam_with_tip_body(mass, offset, inertia):
    """A clamped beam carrying a rigid body of ``mass`` whose centre sits ``offset`` beyond the tip, on the axis."""
    return [{"joint": {"type": "revolute"}, "body": dict(BEAM)},
            {"joint": {"type": "revolute"},
             "body": {"kind": "rigid", "mass": mass, "length": 2 * offset, "com": [offset, 0.0], "inertia": inertia}}]


# -- the finite-element reference against exact answers -----------------------------------------


def test_fe_clamped_free_beam_gives_the_handbook_roots():
    fe = locked_chain_fe([{"joint": {"type": "revolute"}, "body": dict(BEAM)}], [0.0], elements=100)
    b = L * np.sqrt(fe.frequencies(3) / np.sqrt(EI / MU))
    np.testing.assert_allclose(b, clamped_free_roots(3), rtol=1e-7)
    np.testing.assert_allclose(b, HANDBOOK_ROOTS, atol=5e-5)


@pytest.mark.parametrize("mass, offset, inertia", [(0.1, 0.0, 0.0), (0.5, 0.0, 2e-4), (0.4, 0.05, 1e-3), (5.0, 0.1, 0.02)])
def test_fe_loaded_beam_matches_the_frequency_equation(mass, offset, inertia):
    # a rigid body on the axis beyond the tip: tip load m, s = m d, J = J_c + m d^2
    fe = locked_chain_fe(_beam_with_tip_body(mass, offset, inertia), [0.0, 0.0], elements=100)
    load = TipLoad(mass, mass * offset, inertia + mass * offset**2)
    b = loaded_roots(3, *load.ratios(MU, L))
    np.testing.assert_allclose(fe.frequencies(3), _omega(b), rtol=1e-6)


# -- the loaded shapes themselves ----------------------------------------------------------------


def test_loaded_roots_without_load_are_the_clamped_free_roots_bit_for_bit():
    assert np.array_equal(loaded_roots(4), clamped_free_roots(4))
    free = modal_constants(0.9, 3)
    unloaded = modal_constants(0.9, 3, shape="loaded", tip_load=TipLoad(), mass_per_length=1.0)
    for f in ("beta_l", "X_tip", "C", "D", "m", "k_star"):
        assert np.array_equal(getattr(free, f), getattr(unloaded, f))


def test_loaded_root_of_a_tip_mass_equal_to_the_beam_mass():
    # the handbook value (e.g. Blevins, Formulas for natural frequency, table 8-8): m_t = mu l -> b_1 = 1.2479
    assert loaded_roots(1, 1.0)[0] == pytest.approx(1.24792, abs=1e-5)
    assert abs(loaded_frequency_equation(loaded_roots(3, 1.0, 0.3, 0.2), 1.0, 0.3, 0.2)).max() < 1e-12


@pytest.mark.parametrize("load", [TipLoad(0.1), TipLoad(0.5, 0.05, 0.01), TipLoad(3.0, -0.2, 0.05)],
                         ids=["mass", "mass-moment-inertia", "inward-moment"])
def test_loaded_shapes_are_the_eigenfunctions_of_the_loaded_beam(load):
    mc = modal_constants(L, 4, shape="loaded", tip_load=load, mass_per_length=MU)
    x, xp = mc.X_tip, mc.X_slope
    m_loaded = (MU * mc.m + load.mass * np.outer(x, x) + load.first_moment * (np.outer(x, xp) + np.outer(xp, x))
                + load.inertia * np.outer(xp, xp))
    d = np.sqrt(np.diag(m_loaded))
    # orthogonal with respect to the loaded mass operator and the stiffness; the beam's own m_ij is full
    np.testing.assert_allclose(m_loaded / np.outer(d, d), np.eye(4), atol=1e-10)
    np.testing.assert_allclose(mc.k_star / np.sqrt(np.outer(np.diag(mc.k_star), np.diag(mc.k_star))), np.eye(4),
                               atol=1e-10)
    assert np.abs(mc.m - np.diag(np.diag(mc.m))).max() > 1e-3 * np.abs(mc.m).max()
    # Rayleigh quotient = the root's frequency
    np.testing.assert_allclose(np.sqrt(EI * np.diag(mc.k_star) / np.diag(m_loaded)), _omega(mc.beta_l), rtol=1e-10)


# -- locked-joint frequencies of the assumed-mode models against the FE model --------------------


@pytest.fixture(scope="module")
def examples():
    """The arm data and FE reference frequencies (rad/s) of the locked-chain examples."""
    out = {}
    for name, path in [("two_flexible", DATA / "loaded_two_flexible.yaml"),
                       ("flexible_rigid", DATA / "loaded_flexible_rigid.yaml"),
                       ("single_link", ARMS / "single_link.yaml")]:
        data = read_yaml(path)
        out[name] = (data, locked_reference(data, elements=100))
    return out


def test_fe_reference_of_the_issue_arm(examples):
    # the issue's converged 180-element reference: 14.50 / 76.43 / 368.4 rad/s
    f = examples["two_flexible"][1]
    np.testing.assert_allclose(f, [14.50, 76.43, 368.4], rtol=5e-4)  # the digits the issue prints


@pytest.mark.parametrize("name, frequencies", [("two_flexible", 2), ("flexible_rigid", 2), ("single_link", 2)])
def test_loaded_modes_at_n2_within_half_a_percent(examples, name, frequencies):
    data, ref = examples[name]
    f = arm_from_dict(with_modes(data, "loaded", 2)).locked_frequencies()[:frequencies]
    np.testing.assert_allclose(f, ref[:frequencies], rtol=5e-3)


@pytest.mark.xfail(strict=True, reason="two flexible links: the inner link's second loaded shape assumes a rigid "
                   "outer link, which at omega_3 (above the outer link's own first mode) it is not: +9.5 % at N = 2, "
                   "+0.10 % at N = 3 (docs/chains.md, loaded mode shapes)")
def test_loaded_modes_third_frequency_of_two_flexible_links_at_n2(examples):
    data, ref = examples["two_flexible"]
    f = arm_from_dict(with_modes(data, "loaded", 2)).locked_frequencies()[:3]
    np.testing.assert_allclose(f, ref, rtol=5e-3)


def _ritz_frequencies(data, shape, n, elements):
    """The FE model's Rayleigh-Ritz frequencies (rad/s) in the chain's own assumed modes (straight two-link chain).

    Each FE node takes the chain model's linear kinematics: on link 1 the deflection w1(x) = sum X_i(x) a_i and
    its slope; on link 2 the rigid motion of link 1's tip (w1(l1) + w1'(l1) s, slope w1'(l1)) plus w2(s). The
    projected (K, M) of the FE model then give the best frequencies those shapes can give, independently of the
    chain derivation.
    """
    from scipy.linalg import eigh

    arm = arm_from_dict(with_modes(data, shape, n))
    modes = arm.body_modes
    fe = locked_chain_fe(data["chain"], [0.0, 0.0], elements=elements)
    l1, l2 = (float(link["body"]["length"]) for link in data["chain"])
    x = l1 * np.arange(1, elements + 1) / elements          # free nodes of link 1, then of link 2
    s = l2 * np.arange(1, elements + 1) / elements
    cols = []
    for k, (mc, xs) in enumerate(((modes[1], x), (modes[2], s))):
        for i, b in enumerate(mc.beta_l):
            sig = None if mc.sigma is None else mc.sigma[i]
            w, dw = (mode_shape(xs, b, mc.length, d, sig) for d in (0, 1))
            col = np.zeros((2, elements, 3))
            if k == 0:
                w_tip, dw_tip = (float(mode_shape(l1, b, mc.length, d, sig)) for d in (0, 1))
                col[0, :, 1], col[0, :, 2] = w, dw
                col[1, :, 1], col[1, :, 2] = w_tip + dw_tip * s, dw_tip
            else:
                col[1, :, 1], col[1, :, 2] = w, dw
            cols.append(col.ravel())
    phi = np.array(cols).T
    lam = eigh(phi.T @ fe.K @ phi, phi.T @ fe.M @ phi, eigvals_only=True)
    return np.sqrt(lam), arm.locked_frequencies()


@pytest.mark.parametrize("shape", ["loaded", "clamped_free"])
def test_two_flexible_links_at_n2_give_the_ritz_values_of_their_shapes(examples, shape):
    # The gap of omega_3 at N = 2 is the shapes', not the chain derivation's: the FE model projected on the same
    # four shapes gives the chain's frequencies (to the FE discretisation of the shapes: 2e-8 at 100 elements).
    data, ref = examples["two_flexible"]
    ritz, chain = _ritz_frequencies(data, shape, 2, elements=100)
    np.testing.assert_allclose(chain, ritz, rtol=1e-6)
    if shape == "loaded":
        assert ritz[2] / ref[2] - 1 > 0.05  # the +9.5 % of docs/chains.md, an upper bound as every Ritz value


@pytest.mark.parametrize("name", ["two_flexible", "flexible_rigid"])
def test_loaded_modes_beat_clamped_free_on_the_first_two_frequencies(examples, name):
    data, ref = examples[name]
    err = {s: np.abs(arm_from_dict(with_modes(data, s, 2)).locked_frequencies()[:2] / ref[:2] - 1)
           for s in ("clamped_free", "loaded")}
    assert np.all(err["loaded"] < err["clamped_free"])
    assert err["clamped_free"][0] > 5e-3  # the issue's complaint: +2.3 % / +1.9 % on omega_1 at N = 2


def test_outboard_load_follows_a_stated_configuration(examples):
    # the loaded shapes in the stated configuration are the exact locked-chain modes there
    data = with_modes(examples["flexible_rigid"][0], "loaded", 1)
    data["chain"][0]["body"]["modes"]["configuration"] = [-0.5]
    fe = locked_chain_fe(data["chain"], [0.0, -0.5], elements=100).frequencies(1)
    data["motion"][1]["offset"] = -0.5
    np.testing.assert_allclose(arm_from_dict(data).locked_frequencies(), fe, rtol=1e-4)


# -- bad input -------------------------------------------------------------------------------------


def test_default_and_explicit_clamped_free_are_identical(single_link_data):
    explicit = copy.deepcopy(single_link_data)
    explicit["modes"]["shape"] = "clamped_free"
    a, b = arm_from_dict(single_link_data), arm_from_dict(explicit)
    for f in ("beta_l", "X_tip", "C", "D", "m", "k_star"):
        assert np.array_equal(getattr(a.modes, f), getattr(b.modes, f))


def test_loaded_with_beta_l_rejected_naming_file_and_key(single_link_data):
    single_link_data["modes"]["shape"] = "loaded"  # the file pins beta_l: [1.875]
    with pytest.raises(ConfigError, match=r"^arm\.yaml: modes\.beta_l: expected no beta_l with modes\.shape 'loaded'"
                                          r".*got \[1\.875\]"):
        arm_from_dict(single_link_data, "arm.yaml")


def test_loaded_with_check_roots_rejected(single_link_data):
    single_link_data["modes"] = {"count": 1, "shape": "loaded", "check_roots": True}
    with pytest.raises(ConfigError, match=r"^arm\.yaml: modes\.check_roots: expected false with modes\.shape 'loaded'"):
        arm_from_dict(single_link_data, "arm.yaml")


def test_unknown_shape_rejected_by_the_schema(single_link_data):
    single_link_data["modes"] = {"count": 1, "shape": "pinned"}
    with pytest.raises(ConfigError, match=r"arm\.yaml: modes\.shape"):
        arm_from_dict(single_link_data, "arm.yaml")


def test_chain_configuration_checked(examples):
    data = with_modes(examples["flexible_rigid"][0], "loaded", 1)
    data["chain"][0]["body"]["modes"]["configuration"] = [0.1, 0.2]
    with pytest.raises(ConfigError, match=r"^a\.yaml: chain\[0\]\.body\.modes\.configuration: expected 1 value\(s\).*got 2"):
        arm_from_dict(data, "a.yaml")
    data["chain"][0]["body"]["modes"] = {"count": 1, "configuration": [0.1]}
    with pytest.raises(ConfigError, match=r"configuration: expected only with modes\.shape 'loaded'"):
        arm_from_dict(data, "a.yaml")


def test_non_rigid_tip_load_rejected():
    with pytest.raises(ConfigError, match=r"expected a rigid tip load"):
        modal_constants(L, 1, shape="loaded", tip_load=TipLoad(0.1, 0.1, 0.01), mass_per_length=MU)
