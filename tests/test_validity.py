"""The model's validity measures: K_ee(t) against its closed form, deflection and root stress against the
mode shape written out here, the thresholds and their checks, and the point of the single-link sweep at which
the papers' model fails (length 1.2 m, payload 0.5 kg, Omega = 12 pi) with and without geometric stiffening."""

import copy
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import quad

from flexstudy.errors import ConfigError
from flexstudy.models.arms import arm_from_dict, read_yaml
from flexstudy.sweeps.compute import compute_points
from flexstudy.sweeps.dataset import feasible, largest_feasible, summary_table
from flexstudy.sweeps.spec import resolve_sweep, sweep_points
from flexstudy.validity import (STIFFNESS_POINTS, THRESHOLDS, resolve_thresholds, stiffness_history,
                                validity_measures)

ROOT = Path(__file__).resolve().parents[1]
ARMS = ROOT / "config" / "arms"
OMEGA = 12.0 * math.pi
LENGTH, PAYLOAD = 1.2, 0.5


def _point(stiffened: bool) -> dict:
    d = read_yaml(ARMS / "single_link.yaml")
    d["parameters"].update(length=LENGTH, payload_mass=PAYLOAD)
    if stiffened:
        d["options"] = {"geometric_stiffness": True}
    return d


def _shape(x, bl, l, der=0):
    """The clamped-free shape of eq. (5), cos - cosh + sigma (sinh - sin), written out (not flexstudy's)."""
    b = bl / l
    s = (math.cos(bl) + math.cosh(bl)) / (math.sin(bl) + math.sinh(bl))
    z = b * x
    if der == 0:
        return math.cos(z) - math.cosh(z) + s * (math.sinh(z) - math.sin(z))
    if der == 1:
        return b * (-math.sin(z) - math.sinh(z) + s * (math.cosh(z) - math.cos(z)))
    return b * b * (-math.cos(z) - math.cosh(z) + s * (math.sinh(z) + math.sin(z)))


def _closed_form(d):
    """EI k11, m_ee, G_c, G_g of the one-mode single link by quadrature of the written-out shape."""
    p = d["parameters"]
    l, mu, me = p["length"], p["density"] * p["area"], p["payload_mass"]
    bl = d["modes"]["beta_l"][0]
    ei = p["youngs_modulus"] * p["second_moment"]
    k11 = quad(lambda x: _shape(x, bl, l, 2) ** 2, 0, l, epsabs=0, epsrel=1e-13)[0]
    m11 = quad(lambda x: _shape(x, bl, l) ** 2, 0, l, epsabs=0, epsrel=1e-13)[0]
    xl = _shape(l, bl, l)
    s = quad(lambda x: _shape(x, bl, l, 1) ** 2, 0, l, epsabs=0, epsrel=1e-13)[0]
    gc = mu * quad(lambda x: 0.5 * (l * l - x * x) * _shape(x, bl, l, 1) ** 2, 0, l, epsabs=0, epsrel=1e-13)[0] \
        + me * l * s
    gg = mu * quad(lambda x: (l - x) * _shape(x, bl, l, 1) ** 2, 0, l, epsabs=0, epsrel=1e-13)[0] + me * s
    return ei * k11, me * xl * xl + mu * m11, gc, gg, xl, bl / l


def test_k_ee_of_the_papers_model_at_the_sweep_point_is_spin_softened():
    """K_ee = EI k11 - qa'^2 m_ee with qa' = (pi/2) Omega cos(Omega t): negative where |cos| > c0,
    c0 = sqrt(EI k11 / m_ee) / ((pi/2) Omega), i.e. for 2 arccos(c0) / pi of the period (~45 %)."""
    d = _point(False)
    eik, mee, *_ = _closed_form(d)
    amp = d["motion"][0]["amplitude"] * OMEGA
    c0 = math.sqrt(eik / mee) / amp
    share = 2.0 * math.acos(c0) / math.pi
    assert 0.40 < share < 0.50
    arm = arm_from_dict(d, "point")
    _, lam = stiffness_history(arm, OMEGA)
    assert abs(lam.min() - (eik - amp**2 * mee)) <= 1e-9 * abs(eik)
    m = validity_measures(arm, OMEGA)
    assert abs(m["k_ee_negative_fraction"] - share) <= 2.0 / STIFFNESS_POINTS
    assert m["valid"] is False and "K_ee not positive definite for 44" in m["invalid_reason"]


def test_k_ee_with_geometric_stiffening_stays_positive_definite_at_the_sweep_point():
    """K_ee = EI k11 + qa'^2 (G_c - m_ee) - g sin(qa) G_g > 0 over the period (closed form on 20001 nodes)."""
    d = _point(True)
    eik, mee, gc, gg, *_ = _closed_form(d)
    law = d["motion"][0]
    t = np.linspace(0.0, 2 * math.pi / OMEGA, 20001)
    qa = law["offset"] + law["amplitude"] * np.sin(OMEGA * t)
    qad = law["amplitude"] * OMEGA * np.cos(OMEGA * t)
    k = eik + qad**2 * (gc - mee) - 9.81 * np.sin(qa) * gg
    assert k.min() > 0
    m = validity_measures(arm_from_dict(d, "point"), OMEGA)
    assert m["k_ee_negative_fraction"] == 0.0
    assert abs(m["k_ee_min"] - k.min()) <= 1e-6 * k.min()


def test_deflection_and_root_stress_of_a_given_elastic_history():
    """|w_E|/l = |X(l)| max|q|/l; sigma = E c |X''(0)| max|q| with c = sqrt(3 I / A) (10 mm: the 20 mm
    square section of Table I) or section_height / 2, X''(0) = -2 beta^2; the ratio to yield_strength."""
    d = read_yaml(ARMS / "single_link.yaml")
    p = d["parameters"]
    *_, xl, beta = _closed_form(d)
    q = 1e-3 * np.sin(np.linspace(0, 2 * np.pi, 401))[:, None]
    arm = arm_from_dict(d, "x")
    m = validity_measures(arm, 2 * math.pi, q)
    assert m["peak_deflection_ratio"] == pytest.approx(abs(xl) * 1e-3 / p["length"], rel=1e-12)
    c = math.sqrt(3 * p["second_moment"] / p["area"])
    assert c == pytest.approx(0.01, rel=1e-5)
    assert m["peak_root_stress"] == pytest.approx(p["youngs_modulus"] * c * 2 * beta**2 * 1e-3, rel=1e-12)
    assert m["stress_ratio"] is None and m["valid"]
    d["parameters"].update(section_height=0.03, yield_strength=5.0e6)
    m = validity_measures(arm_from_dict(d, "x"), 2 * math.pi, q)
    sig = p["youngs_modulus"] * 0.015 * 2 * beta**2 * 1e-3
    assert m["peak_root_stress"] == pytest.approx(sig, rel=1e-12)
    assert m["stress_ratio"] == pytest.approx(sig / 5.0e6, rel=1e-12) and m["stress_ratio"] > 1
    assert m["valid"] is False and "peak root stress" in m["invalid_reason"]
    # the thresholds decide: 5 x the deflection limit fails at the default, passes at deflection_ratio = 1
    big = q * 0.5 * p["length"] / (abs(xl) * 1e-3)
    assert not validity_measures(arm, 2 * math.pi, big)["valid"]
    assert validity_measures(arm, 2 * math.pi, big, {"deflection_ratio": 1.0, "stress_ratio": 1.0})["valid"]


@pytest.mark.parametrize("spec, msg", [({"deflection_ratio": 0.0}, "v.deflection_ratio: expected a number in (0, 1]"),
                                       ({"stress_ratio": 1.5}, "v.stress_ratio: expected a number in (0, 1]"),
                                       ({"deflection_ratio": True}, "v.deflection_ratio"),
                                       ({"strain": 0.1}, "v: expected keys among")])
def test_bad_thresholds_are_rejected_naming_the_key(spec, msg):
    with pytest.raises(ConfigError, match=msg.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")):
        resolve_thresholds(spec, "v")
    assert resolve_thresholds(None) == THRESHOLDS


def test_bad_validity_input_stops_before_any_job():
    """A threshold outside (0, 1] in the workflow config or a sweep, a yield strength <= 0 in an arm file."""
    from flexstudy.config import check_config

    cfg = read_yaml(ROOT / "config" / "config.yaml")
    cfg["validity"] = {"deflection_ratio": 1.5}
    with pytest.raises(ConfigError, match=r"cfg\.yaml: validity\.deflection_ratio: expected a number <= 1; got 1\.5"):
        check_config(cfg, "cfg.yaml", root=ROOT)
    spec = {"arm": str(ARMS / "single_link_stiffened.yaml"), "axes": {"omega_over_pi": {"values": [2.0]}},
            "analyses": {"evaluate": {"gains": {"kp1": 20.0, "kd1": 6.0}}}, "validity": {"stress_ratio": 0.0}}
    with pytest.raises(ConfigError, match=r"sweeps\.s\.validity\.stress_ratio: expected a number in \(0, 1\]"):
        resolve_sweep("s", spec, source="cfg.yaml")
    d = read_yaml(ARMS / "single_link.yaml")
    d["parameters"]["yield_strength"] = -2.0e8
    with pytest.raises(ConfigError, match=r"arm\.yaml: parameters\.yield_strength: expected a number > 0"):
        arm_from_dict(d, "arm.yaml")


@pytest.fixture(scope="module")
def sweep_point():
    """The sweep point with the papers' model and with geometric stiffening: design rows with efforts."""
    out = {}
    for name in ("single_link", "single_link_stiffened"):
        spec = {"arm": str(ARMS / f"{name}.yaml"),
                "axes": {"length": {"values": [LENGTH]}, "payload_mass": {"values": [PAYLOAD]},
                         "omega_over_pi": {"values": [12.0]}},
                "target": {"decay_rate": -3.0},
                "analyses": {"design": {"reference": {"kp1": 20.0, "kd1": 6.0},
                                        "box": {"kp1": [0.5, 500.0], "kd1": [0.1, 100.0]}}},
                "efforts": {"points": 201, "substeps": 8}}
        sw = resolve_sweep("s", spec, source="cfg.yaml", root=ROOT)
        out[name] = compute_points(sw, sweep_points(sw))["design"].iloc[0]
    return out


def test_the_papers_model_at_the_sweep_point_is_flagged_invalid(sweep_point):
    """The design converges (|rho|max far from 1), but K_ee < 0 for ~45 % of the period and the linear
    response blows up: deflection hundreds of link lengths, torque far beyond 1e4 N m; flagged."""
    r = sweep_point["single_link"]
    assert r["converged"] and r["rho_max"] < 0.7
    assert r["k_ee_min"] < 0 and 0.40 < r["k_ee_negative_fraction"] < 0.50
    assert r["peak_force1"] > 1e9 and r["peak_deflection_ratio"] > 100
    assert not r["valid"] and "K_ee not positive definite" in r["invalid_reason"]
    assert r["peak_deflection_ratio"] == pytest.approx(r["peak_tip_deflection"] / LENGTH, rel=1e-12)


def test_geometric_stiffening_at_the_sweep_point_gives_a_finite_torque_and_a_stated_reason(sweep_point):
    """With stiffening K_ee stays positive definite, the torque is finite and below 1e4 N m, of the order of
    the rigid torque J_O a Omega^2; the point is still outside the linear model (deflection > 10 % of l, root
    stress above the assumed yield strength) and says so."""
    r = sweep_point["single_link_stiffened"]
    d = _point(True)["parameters"]
    j_o = d["hub_inertia"] + PAYLOAD * LENGTH**2 + d["density"] * d["area"] * LENGTH**3 / 3
    rigid = j_o * (math.pi / 2) * OMEGA**2
    assert r["converged"] and r["k_ee_min"] > 0 and r["k_ee_negative_fraction"] == 0.0
    assert np.isfinite(r["peak_force1"]) and r["peak_force1"] < 1e4 and 0.5 < r["peak_force1"] / rigid < 2.0
    assert r["peak_deflection_ratio"] > THRESHOLDS["deflection_ratio"]
    assert not r["valid"] and "peak tip deflection" in r["invalid_reason"]
    assert "K_ee" not in r["invalid_reason"]
    assert r["stress_ratio"] > 1 and "peak root stress" in r["invalid_reason"]


def test_invalid_points_are_infeasible_in_readings_and_summaries():
    df = pd.DataFrame({"analysis": "design", "omega_over_pi": 2.0, "length": [0.6, 0.8, 1.0, 1.2],
                       "converged": [True, True, True, False], "valid": [True, True, False, True],
                       "rho_max": 0.5, "decay_rate": -1.0, "rho_min": np.nan, "decay_rate_min": np.nan,
                       "liouville_residual": 0.0, "periodicity_residual": 0.0})
    assert feasible(df).tolist() == [True, True, False, False]
    assert feasible(df, include_invalid=True).tolist() == [True, True, True, False]
    assert largest_feasible(df, "length", [])["largest_length"].iloc[0] == 0.8
    assert largest_feasible(df, "length", [], include_invalid=True)["largest_length"].iloc[0] == 1.0
    s = summary_table(df, ["length", "omega_over_pi"]).iloc[0]
    assert (s["converged"], s["invalid"], s["feasible"]) == (3, 1, 2)


def test_design_rows_get_validity_from_a_grid_independent_response():
    """with_validity on design rows: the 201-point peaks agree with a 1601-point response to 1e-3
    (the peak of a smooth periodic signal sampled on a grid of h is low by O(h^2)); an unstable row
    (no damping on the hub) is judged on K_ee alone with null deflection, stress and residual."""
    from flexstudy.response.periodic import periodic_response, with_validity
    from flexstudy.validity import validity_of_response

    d = read_yaml(ARMS / "single_link.yaml")
    d["parameters"]["drag"] = 0.0
    arm = arm_from_dict(d, "x")
    omega = 6 * math.pi
    df = pd.DataFrame({"case": ["a", "b"], "omega": [omega, omega], "kp1": [22.2666, 5.0], "kd1": [6.7208, 0.0]})
    out = with_validity(df, arm)
    fine = validity_of_response(arm, omega, periodic_response(arm, omega, {"kp1": 22.2666, "kd1": 6.7208},
                                                              points=1601, substeps=8))
    for c in ("peak_deflection_ratio", "peak_root_stress"):
        assert out[c].iloc[0] == pytest.approx(fine[c], rel=1e-3)
    assert out["periodicity_residual"].iloc[0] < 1e-10
    assert out["valid"].tolist() == [True, True] and out["invalid_reason"].tolist() == ["", ""]
    assert out[["peak_deflection_ratio", "peak_root_stress", "periodicity_residual"]].iloc[1].isna().all()


def test_sampled_arms_get_their_own_k_ee():
    """with_stiffness_validity: K_ee min of each sampled arm is EI k11 - ((pi/2) Omega)^2 m_ee of its E."""
    from flexstudy.validity import with_stiffness_validity

    d = _point(False)
    arm = arm_from_dict(d, "point")
    df = pd.DataFrame({"controller": "designed", "youngs_modulus": [5e10, 7.11e10, 2e11]})
    out = with_stiffness_validity(df, arm, OMEGA)
    eik, mee, *_ = _closed_form(d)
    amp = d["motion"][0]["amplitude"] * OMEGA
    want = eik * df["youngs_modulus"] / d["parameters"]["youngs_modulus"] - amp**2 * mee
    np.testing.assert_allclose(out["k_ee_min"], want, rtol=1e-9)
    assert out["valid"].tolist() == [bool(w > 0) for w in want] == [False, False, True]
    assert out["peak_deflection_ratio"].isna().all()


def test_heatmap_hatches_invalid_cells_and_scales_colour_on_feasible_ones():
    """One hatched patch per converged-but-invalid cell (none with include_invalid's colouring left out of
    the count); the colour range spans the feasible cells only, so an invalid 1e12 N m does not set it."""
    from matplotlib.patches import Rectangle

    from flexstudy.report.plots.sweeps import fig_sweep_heatmap

    x, y = np.meshgrid([0.6, 0.9, 1.2], [0.0, 0.5])
    df = pd.DataFrame({"length": x.ravel(), "payload_mass": y.ravel(), "converged": True,
                       "valid": [True, True, True, True, False, False],
                       "peak_force1": [1.0, 2.0, 3.0, 4.0, 1e9, 1e12]})
    fig = fig_sweep_heatmap(df, "length", "payload_mass", "peak_force1", sigma=None)
    ax = fig.axes[0]
    hatched = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_hatch()]
    assert len(hatched) == 2
    assert ax.collections[1].norm.vmin == 1.0 and ax.collections[1].norm.vmax == 4.0
    assert "outside the model's validity (2 points)" in fig._suptitle.get_text()
    fig = fig_sweep_heatmap(df, "length", "payload_mass", "peak_force1", sigma=None, include_invalid=True)
    assert fig.axes[0].collections[1].norm.vmax == 1e12


def test_heatmap_dots_unresolved_and_needle_cells_and_says_so():
    """A fastest row below the engine's resolution and one named a needle are drawn white and dotted (one
    patch each), and the title names both kinds; a row whose reason is empty is coloured."""
    from matplotlib.patches import Rectangle

    from flexstudy.report.plots.sweeps import fig_sweep_heatmap

    x, y = np.meshgrid([0.6, 0.9], [0.0, 0.5])
    reasons = ["", "|rho|max below the engine's resolution (1e-07): rho_min and the decay rate are upper bounds",
               "a needle: gains within 1e-06 in ln k decay up to 7.1 % slower: where the search stops on it decides "
               "the decay rate found", ""]
    df = pd.DataFrame({"length": x.ravel(), "payload_mass": y.ravel(), "converged": True, "valid": True,
                       "reason": reasons, "decay_rate_min": [-5.0, -16.0, -7.0, -6.0]})
    fig = fig_sweep_heatmap(df, "length", "payload_mass", "decay_rate_min", sigma=None)
    dotted = [p for p in fig.axes[0].patches if isinstance(p, Rectangle) and p.get_hatch() == ".."]
    assert np.allclose(sorted((p.get_x(), p.get_y()) for p in dotted), [(0.45, 0.25), (0.75, -0.25)])
    text = fig._suptitle.get_text()
    assert "below the engine's resolution" in text and "or a needle" in text and "(2 points)" in text
    df["reason"] = [reasons[0], reasons[1], "", ""]
    text = fig_sweep_heatmap(df, "length", "payload_mass", "decay_rate_min", sigma=None)._suptitle.get_text()
    assert "(1 point)" in text and "needle" not in text


def test_heatmap_contours_skip_the_cells_outside_the_model():
    """sigma contours are drawn over the coloured cells only: where sigma varies only across hatched (invalid)
    cells there is no contour, and with include_invalid, which colours them, there is."""
    from matplotlib.contour import ContourSet

    from flexstudy.report.plots.sweeps import fig_sweep_heatmap

    x, y = np.meshgrid([0.6, 0.8, 1.0], [0.0, 0.25, 0.5])
    valid = np.ones(9, dtype=bool)
    valid[[2, 5, 8]] = False  # the longest links
    sigma = np.where(valid, -5.0, -5.0 - x.ravel() * 10)
    df = pd.DataFrame({"length": x.ravel(), "payload_mass": y.ravel(), "converged": True, "valid": valid,
                       "decay_rate": sigma})

    def contours(fig):  # the white sigma contours (the black feasibility line is a contour too)
        return [c for c in fig.axes[0].collections if isinstance(c, ContourSet) and len(c.levels) > 1]

    assert contours(fig_sweep_heatmap(df, "length", "payload_mass", "decay_rate", sigma="decay_rate")) == []
    assert contours(fig_sweep_heatmap(df, "length", "payload_mass", "decay_rate", sigma="decay_rate",
                                      include_invalid=True))
