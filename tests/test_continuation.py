"""Continuation of periodic orbits (flexstudy.response.continuation): folds, period doublings and
Neimark-Sacker points located to 1e-6 on systems whose bifurcation is known exactly, and bad input
rejected before any job, naming the key."""

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from flexstudy.config import check_config
from flexstudy.errors import ConfigError
from flexstudy.models.arms import load_arm
from flexstudy.response.continuation import FunctionField, check_continuation, continue_orbits, parameter_family, \
    test_functions as psi_of
from flexstudy.response.orbits import periodic_orbit

ROOT = Path(__file__).resolve().parents[1]


def _rotating(theta, b):
    """z' = (theta/T J + P(t) B P(t)^T) z + (cos 2 pi t, 0), P(t) the rotation by theta t / T, T = 1.

    z = P(t) w with w' = B w (+ forcing) gives the monodromy P(T) exp(B T): with theta = pi and
    B = diag(p, -1) the multipliers are exactly -e^p and -e^-1 (a period doubling at p = 0); with
    theta = 0.6 pi and B = diag(p + 1/2, p - 1/2) a complex pair of modulus e^p (Neimark-Sacker at p = 0)."""
    def make(p):
        b1, b2 = b(p)

        def rhs(t, X):
            c, s = np.cos(theta * t), np.sin(theta * t)
            m11, m22, m12 = b1 * c * c + b2 * s * s, b1 * s * s + b2 * c * c, (b1 - b2) * c * s
            return np.stack([m11 * X[0] + (m12 - theta) * X[1] + np.cos(2 * np.pi * t),
                             (m12 + theta) * X[0] + m22 * X[1]])
        return FunctionField(rhs, 1.0, 2)
    return make


def _saddle_node(p):
    """x' = p - x^2 (equilibria +-sqrt(p), multiplier exp(-2x): fold at p = 0) beside y' = -y + sin 2 pi t."""
    return FunctionField(lambda t, X: np.stack([p - X[0] ** 2, -X[1] + np.sin(2 * np.pi * t)]), 1.0, 2)


CASES = [
    ("period_doubling", _rotating(np.pi, lambda p: (p, -1.0)), -0.3, [-0.5, 0.5], 1, [0.0, 0.0], (-1.0, 0.0)),
    ("neimark_sacker", _rotating(0.6 * np.pi, lambda p: (p + 0.5, p - 0.5)), -0.3, [-0.5, 0.5], 1, [0.0, 0.0], None),
    ("fold", _saddle_node, 0.25, [-0.1, 0.3], -1, [0.5, 0.0], (1.0, 0.0)),
]


@pytest.mark.parametrize("kind, make, p0, rng, direction, x0, critical", CASES, ids=[c[0] for c in CASES])
def test_known_bifurcation_is_located_to_1e_6(kind, make, p0, rng, direction, x0, critical):
    f = make(p0)
    orbit = periodic_orbit(None, f.omega, {}, x0=np.array(x0), field=f, rho_linear=np.nan, segments=16)
    assert orbit.converged, orbit.reason
    branch = continue_orbits(make, p0, {"range": rng, "direction": direction, "ds": 0.05, "ds_max": 0.1},
                             orbit.starts, orbit.steps // 16, path="p")
    found = branch.bifurcations
    assert list(found["type"]) == [kind]
    assert abs(found["parameter"].iloc[0]) < 1e-6
    mu = complex(found["mu_re"].iloc[0], found["mu_im"].iloc[0])
    assert abs(abs(mu) - 1.0) < 1e-6
    if critical is not None:
        assert abs(mu - complex(*critical)) < 1e-5
    else:  # the pair e^{p}(cos 0.6 pi +- i sin 0.6 pi)-like: on the circle, away from the real axis
        assert abs(mu.imag) > 0.1
    pts = branch.points
    assert pts["stable"].iloc[0] != pts["stable"].iloc[-1] or kind == "fold"
    assert (pts["residual"] < 1e-9).all()


def test_period_doubling_branch_multipliers_are_exact():
    """Along the period-doubling branch the multipliers are -e^p and -e^-1 to the orbit tolerance."""
    make = CASES[0][1]
    f = make(-0.3)
    orbit = periodic_orbit(None, f.omega, {}, x0=np.zeros(2), field=f, rho_linear=np.nan, segments=16)
    branch = continue_orbits(make, -0.3, {"range": [-0.5, 0.5], "ds": 0.05, "ds_max": 0.1}, orbit.starts,
                             orbit.steps // 16)
    p = branch.points["parameter"].to_numpy()
    mu = np.stack([branch.points["mu_re_1"], branch.points["mu_re_2"]], axis=1)
    exact = np.sort(np.stack([-np.exp(p), -np.exp(-np.ones_like(p))], axis=1), axis=1)
    np.testing.assert_allclose(np.sort(mu, axis=1), exact, atol=1e-8)
    assert p[-1] == pytest.approx(0.5, abs=1e-12) and branch.stop.startswith("reached the end of the range")


def test_test_functions_change_sign_at_their_events():
    assert psi_of([-0.9, 0.1], 1.0)["period_doubling"] > 0 > psi_of([-1.1, 0.1], 1.0)["period_doubling"]
    inside = psi_of([0.9 * np.exp(2j), 0.9 * np.exp(-2j)], 1.0)["neimark_sacker"]
    outside = psi_of([1.1 * np.exp(2j), 1.1 * np.exp(-2j)], 1.0)["neimark_sacker"]
    assert inside * outside < 0


# -- bad input, before any job --------------------------------------------------------------------

def _config(tmp_path, spec):
    cfg = yaml.safe_load((ROOT / "tests" / "data" / "smoke.yaml").read_text())
    cfg = copy.deepcopy(cfg)
    cfg["studies"]["single_link"]["continuations"] = {"bad": spec}
    for st in cfg["studies"].values():
        st["arm"] = str(ROOT / st["arm"])
    return cfg


GOOD = {"parameter": "omega_over_pi", "case": "2pi", "range": [1.0, 3.0]}
BAD = [
    ("range_without_start", {**GOOD, "range": [2.5, 3.0]}, ["continuations.bad.range", "start value 2", "[2.5, 3.0]"]),
    ("zero_step", {**GOOD, "ds": 0.0}, ["continuations.bad.ds", "0"]),
    ("unknown_path", {**GOOD, "parameter": "gains.kp7"}, ["continuations.bad.parameter", "gains.kp1", "gains.kp7"]),
    ("unknown_parameter", {**GOOD, "parameter": "parameters.colour"}, ["continuations.bad.parameter", "colour"]),
    ("unknown_case", {**GOOD, "case": "3pi"}, ["continuations.bad.case", "3pi"]),
    ("inverted_range", {**GOOD, "range": [3.0, 1.0]}, ["continuations.bad.range", "min < max"]),
    ("missing_start", {"parameter": "omega_over_pi", "range": [1.0, 3.0]}, ["continuations.bad", "case"]),
]


@pytest.mark.parametrize("spec, needles", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_continuation_is_rejected_naming_the_key(tmp_path, spec, needles):
    with pytest.raises(ConfigError) as exc:
        check_config(_config(tmp_path, spec), source="my.yaml", root=ROOT)
    msg = str(exc.value)
    assert "my.yaml" in msg
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"


def test_good_continuation_passes(tmp_path):
    check_config(_config(tmp_path, GOOD), source="my.yaml", root=ROOT)


def test_library_checks():
    arm = load_arm(ROOT / "config" / "arms" / "single_link.yaml")
    with pytest.raises(ConfigError, match="parameter"):
        parameter_family(arm, 2 * np.pi, {"kp1": 1.0, "kd1": 1.0}, "omega")
    with pytest.raises(ConfigError, match="ds_min <= ds <= ds_max"):
        check_continuation({"range": [1, 3], "ds": 1.0}, 2.0)


def test_a_growing_orbit_passes_its_hysteresis_folds():
    """Single-link arm at kp1 = 16, kd1 = 0.1 near its hub resonance (Omega/pi ~ 1.9): the hub's share of the
    orbit grows tenfold along the branch.  The states' scale follows the orbit, so the arclength keeps measuring
    relative change and the branch passes the resonance: a hysteresis loop, two folds (|mu| = 1 at +1) with the
    branch between them unstable, and the end of the range reached."""
    import math

    from flexstudy.response.continuation import arm_continuation

    arm = load_arm(ROOT / "config" / "arms" / "single_link.yaml")
    spec = {"parameter": "omega_over_pi", "range": [1.85, 1.95], "ds": 0.1, "ds_max": 0.5, "max_points": 60}
    b = arm_continuation(arm, 1.85 * math.pi, {"kp1": 16.0, "kd1": 0.1}, "omega_over_pi", spec)
    assert b.stop.startswith("reached the end of the range")
    folds = b.bifurcations[b.bifurcations["type"] == "fold"]
    assert len(folds) == 2, b.bifurcations
    p_hi, p_lo = sorted(folds["parameter"], reverse=True)
    assert 1.85 < p_lo < p_hi < 1.95
    assert np.allclose(folds["mu_abs"], 1.0, atol=1e-5)
    # along the branch, the points between the first fold and the second are the unstable middle branch
    pts = b.points.reset_index(drop=True)
    assert (~pts["stable"]).any() and pts["stable"].iloc[0] and pts["stable"].iloc[-1]
    unstable = pts.loc[~pts["stable"], "parameter"]
    assert unstable.between(p_lo - 1e-6, p_hi + 1e-6).all()


def test_branch_points_agree_with_independent_shooting():
    """The designed-10pi branch of the single-link arm (Table VI gains) over Omega/pi in [9.5, 10.5]: at its
    points away from the start, the multipliers agree with an independent DOP853 shooting computation at the
    same Omega (first-order form written in the test, finite-difference monodromy, rtol 1e-11) to 1e-6, and
    every row's own multiplier error estimate is below the branch's multiplier_tol, 1e-8."""
    import math

    from flexstudy.papers.reference import PAPERS
    from flexstudy.response.continuation import arm_continuation
    from flexstudy.response.orbits import match_multipliers
    from flexstudy.response.periodic import periodic_response
    from test_orbits import _independent_shooting

    arm = load_arm(ROOT / "config" / "arms" / "single_link.yaml")
    gains = PAPERS["single_link_2023"]["gains"]["10pi"]
    spec = {"parameter": "omega_over_pi", "range": [9.5, 10.5], "ds": 0.3, "ds_max": 0.5, "max_points": 20}
    b = arm_continuation(arm, 10 * math.pi, gains, "omega_over_pi", spec)
    pts = b.points
    assert b.stop == "reached the end of the range, 9.5 | reached the end of the range, 10.5"
    assert (pts["multiplier_error"] < 1e-8).all()
    checked = 0
    for _, row in pts[pts["corrector"] != "start"].iloc[[0, -1]].iterrows():
        omega = row["parameter"] * math.pi
        r = periodic_response(arm, omega, gains)
        x, mult, resid = _independent_shooting(arm, omega, gains, np.concatenate([r.y[0], r.dy[0]]), "DOP853", 8)
        assert resid < 1e-11
        branch = np.array([row[f"mu_re_{i}"] + 1j * row[f"mu_im_{i}"] for i in range(1, 2 * arm.n + 1)])
        assert match_multipliers(branch, mult) < 1e-6
        assert abs(row["mu_max"] - np.max(np.abs(mult))) < 1e-6
        checked += 1
    assert checked == 2
