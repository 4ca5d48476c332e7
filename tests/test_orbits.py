"""The closed loop's own periodic orbit (flexstudy.response.orbits): multipliers against an independent
shooting computation, the small-amplitude limit (the linearization's multipliers), periodicity and
Liouville's identity, and the tolerances the orbit reports."""

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexstudy import load_arm
from flexstudy.engine.stability import floquet
from flexstudy.errors import ConfigError
from flexstudy.papers.reference import PAPERS
from flexstudy.response.periodic import periodic_response
from flexstudy.response.orbits import _scaled_arm, match_multipliers, orbit_case, periodic_orbit

ARMS = Path(__file__).parents[1] / "config" / "arms"
SL = load_arm(ARMS / "single_link.yaml")
TR = load_arm(ARMS / "tr_manipulator.yaml")
TABLE_VI = PAPERS["single_link_2023"]["gains"]
TR_4PI = {"kp1": 13.3714, "kp2": 0.194126, "kd1": 11.6575, "kd2": 0.0889450}  # designed, |rho|max 0.5


def _independent_rhs(arm, omega, gains):
    """First-order form of the closed loop written here from M(q), b(q, qd): copies of the state side by side."""
    n, a = arm.n, arm.n_actuated
    kp = np.array([gains[f"kp{j + 1}"] for j in range(a)])
    kd = np.array([gains[f"kd{j + 1}"] for j in range(a)])
    m = 2 * n

    def rhs(t, z):
        X = z.reshape(-1, m)
        qR, qdR, qddR = arm.fundamental(np.array([t]), omega)
        q = np.vstack([qR, qR + X[:, :n]])
        qd = np.vstack([qdR, qdR + X[:, n:]])
        M, b = arm.mass(q), arm.bias(q, qd)
        tau_r = M[0] @ qddR[0] + b[0]
        Q = np.zeros((X.shape[0], n))
        Q[:, :a] = tau_r[:a] - kp * X[:, :a] - kd * X[:, n:n + a]
        qdd = np.linalg.solve(M[1:], (Q - b[1:])[..., None])[..., 0]
        return np.concatenate([X[:, n:], qdd - qddR], axis=1).ravel()

    return rhs


def _independent_shooting(arm, omega, gains, x0, method, iterations, delta=1e-5, rtol=1e-11, atol=1e-13):
    """Newton shooting with an adaptive scipy integrator and the finite-difference monodromy (central
    differences of 2m perturbed trajectories integrated with the orbit, one step sequence for all)."""
    m = 2 * arm.n
    rhs = _independent_rhs(arm, omega, gains)
    period = 2 * np.pi / omega
    x = np.asarray(x0, dtype=float)
    for _ in range(iterations):
        z0 = np.vstack([x] + [x + delta * e for e in np.eye(m)] + [x - delta * e for e in np.eye(m)]).ravel()
        sol = solve_ivp(rhs, (0.0, period), z0, method=method, rtol=rtol, atol=atol)
        assert sol.success
        Z = sol.y[:, -1].reshape(-1, m)
        phi = ((Z[1:m + 1] - Z[m + 1:]) / (2 * delta)).T
        g = Z[0] - x
        if np.max(np.abs(g)) < 1e-12:
            break
        x = x + np.linalg.solve(np.eye(m) - phi, g)
    return x, np.linalg.eigvals(phi), float(np.max(np.abs(g)))


@pytest.mark.parametrize("case", ["10pi", "12pi"])
def test_multipliers_agree_with_independent_dop853_shooting(case):
    """Table VI gains: DOP853 shooting from the linear periodic response (the engine's periodic solver, not
    the orbit code), finite-difference monodromy, rtol 1e-11."""
    omega = float(case[:-2]) * np.pi
    orbit = periodic_orbit(SL, omega, TABLE_VI[case])
    assert orbit.converged, orbit.reason
    r = periodic_response(SL, omega, TABLE_VI[case])
    x0 = np.concatenate([r.y[0], r.dy[0]])
    x, mult, resid = _independent_shooting(SL, omega, TABLE_VI[case], x0, "DOP853", 8)
    assert resid < 1e-11
    assert match_multipliers(orbit.multipliers, mult) < 1e-6
    assert abs(orbit.mu_max - np.max(np.abs(mult))) < 1e-6
    np.testing.assert_allclose(orbit.x0, x, atol=1e-7)


@pytest.mark.slow
def test_multipliers_agree_with_independent_shooting_at_2pi():
    """The stiff 2pi gains (DOP853 needs 1.4e5 evaluations per period there): the independent shooting
    uses Radau instead, started from the rigid motion."""
    omega = 2 * np.pi
    orbit = periodic_orbit(SL, omega, TABLE_VI["2pi"])
    assert orbit.converged, orbit.reason
    x, mult, resid = _independent_shooting(SL, omega, TABLE_VI["2pi"], np.zeros(4), "Radau", 6)
    assert resid < 1e-11
    assert match_multipliers(orbit.multipliers, mult) < 1e-6
    np.testing.assert_allclose(orbit.x0, x, atol=1e-7)


def test_twelve_pi_orbit_is_less_stable_than_the_linearization():
    """With Table VI's 12pi gains the orbit's |mu|max is 0.41198, the linearization's |rho|max 0.40106
    (both computed here; the DOP853 test above confirms the orbit's)."""
    orbit = periodic_orbit(SL, 12 * np.pi, TABLE_VI["12pi"])
    assert orbit.mu_max == pytest.approx(0.411985, abs=2e-6)
    assert orbit.rho_max_linear == pytest.approx(0.401059, abs=2e-6)


TR_LINEARIZATION = pytest.mark.xfail(strict=True, reason=(
    "the T-R linearization (paper eqs. 6-9) differs from the Jacobian of the exact nonlinear model at y = 0 "
    "by 0.3 % in d(ddq2)/dq_e, so the orbit's multipliers tend to those of the exact Jacobian, 4.7e-3 away"))


@pytest.mark.parametrize("arm, omega, gains", [(SL, 10 * np.pi, TABLE_VI["10pi"]),
                                               pytest.param(TR, 4 * np.pi, TR_4PI, marks=TR_LINEARIZATION)],
                         ids=["single_link_10pi", "tr_4pi"])
def test_small_amplitude_orbit_tends_to_the_linearization(arm, omega, gains):
    """Reference motion scaled by s: the orbit's multipliers approach those of the linearization about
    the (scaled) rigid motion, the difference falling at least linearly in s."""
    diffs = []
    for s in (0.1, 0.01):
        orbit = periodic_orbit(arm, omega, gains, amplitude=s)
        assert orbit.converged, orbit.reason
        scaled = _scaled_arm(arm, s)
        lin = floquet(scaled, omega, {k: np.array([v]) for k, v in gains.items()}).multipliers[0]
        diffs.append(match_multipliers(orbit.multipliers, lin))
    assert diffs[1] < 0.15 * diffs[0]
    assert diffs[1] < 1e-4


@pytest.mark.parametrize("arm, omega, gains", [(SL, 12 * np.pi, TABLE_VI["12pi"]), (TR, 4 * np.pi, TR_4PI)],
                         ids=["single_link_12pi", "tr_4pi"])
def test_orbit_diagnostics_meet_their_tolerances(arm, omega, gains):
    """Periodicity below x0_tol, the multipliers' error estimate below multiplier_tol and confirmed by a
    run with twice the steps, Liouville's identity, and sigma = ln|mu|max / T."""
    orbit = periodic_orbit(arm, omega, gains)
    assert orbit.converged and orbit.residual < orbit.x0_tol
    assert orbit.multiplier_error < orbit.multiplier_tol and orbit.x0_error < orbit.x0_tol
    finer = periodic_orbit(arm, omega, gains, min_steps=2 * orbit.steps, segments=32)
    assert match_multipliers(orbit.multipliers, finer.multipliers) < max(10 * orbit.multiplier_error, 1e-10)
    assert orbit.liouville_residual < 1e-5
    assert orbit.sigma == pytest.approx(np.log(orbit.mu_max) / orbit.period)


def test_orbit_case_tables():
    summary, paths = orbit_case(TR, 4 * np.pi, TR_4PI, _linear_table(TR, 4 * np.pi, TR_4PI), "tr", "4pi")
    assert len(summary) == 6 and set(paths["response"]) == {"orbit", "linear"}
    assert summary["mu_abs"].iloc[0] == pytest.approx(summary["mu_max"].iloc[0])
    assert summary["rho_diff"].iloc[0] == pytest.approx(summary["mu_max"].iloc[0] - summary["rho_max_linear"].iloc[0])
    assert summary["peak_deflection_m"].iloc[0] > 0 and bool(summary["converged"].iloc[0])


def _linear_table(arm, omega, gains):
    from flexstudy.design.study import periodic_table
    out = periodic_table(arm, omega, gains)
    return out[0] if isinstance(out, tuple) else out


@pytest.mark.parametrize("kw, needle", [({"x0_tol": 0.0}, "x0_tol"), ({"multiplier_tol": -1.0}, "multiplier_tol"),
                                        ({"segments": 0}, "segments"), ({"x0": [0.0, 1.0]}, "x0"),
                                        ({"amplitude": 0.0}, "amplitude")])
def test_bad_arguments_are_rejected(kw, needle):
    with pytest.raises(ConfigError, match=needle):
        periodic_orbit(SL, 10 * np.pi, TABLE_VI["10pi"], **kw)


def test_orbit_carries_the_models_validity():
    """The paper's 12 pi design: the orbit's peak tip deflection over the link length, from the orbit's own
    tip path (w_E of orbit_peaks) and from the validity measures (the sections' tip mode shapes), agree and
    exceed the 10 % of the default thresholds: the row and its paths say it lies outside the model."""
    omega = 12 * np.pi
    summary, paths = orbit_case(SL, omega, TABLE_VI["12pi"], _linear_table(SL, omega, TABLE_VI["12pi"]), "sl", "12pi")
    r = summary.iloc[0]
    tip = np.abs(paths.loc[paths["response"] == "orbit", "w_E"].to_numpy(float)).max()
    assert r["peak_deflection_ratio"] == pytest.approx(tip / SL.params["length"], rel=1e-9)
    assert not bool(r["valid"]) and "deflection" in r["invalid_reason"]
    assert not paths["valid"].any() and (paths["invalid_reason"] == r["invalid_reason"]).all()
    # a looser threshold makes it valid: the flag follows the stated thresholds
    summary, _ = orbit_case(SL, omega, TABLE_VI["12pi"], _linear_table(SL, omega, TABLE_VI["12pi"]), "sl", "12pi",
                            validity={"deflection_ratio": 0.5})
    assert bool(summary["valid"].iloc[0])


def test_an_orbit_not_found_from_the_rigid_motion_is_sought_from_the_linear_response(monkeypatch):
    """Where Newton from y = 0 fails (forced here), orbit_case starts again from the linear periodic response at
    t = 0 and says so in ``start``; that orbit is the one Newton finds from y = 0 (multipliers within the tolerance)."""
    import dataclasses

    import flexstudy.response.orbits as orbits

    omega, gains = 10 * np.pi, TABLE_VI["10pi"]
    direct = periodic_orbit(SL, omega, gains)
    assert direct.converged
    real = orbits.periodic_orbit
    starts = []

    def failing_from_rest(*a, **kw):
        starts.append(kw.get("x0"))
        o = real(*a, **kw)
        return dataclasses.replace(o, converged=False, reason="forced") if kw.get("x0") is None else o

    monkeypatch.setattr(orbits, "periodic_orbit", failing_from_rest)
    lin = _linear_table(SL, omega, gains)
    summary, paths = orbit_case(SL, omega, gains, lin, "sl", "10pi")
    assert starts[0] is None and np.array_equal(starts[1], lin[["y1", "y2", "dy1", "dy2"]].iloc[0].to_numpy(float))
    r = summary.iloc[0]
    assert bool(r["converged"]) and r["reason"] == ""
    assert r["start"] == "linear periodic response at t = 0" and r["first_reason"] == "forced"
    assert match_multipliers(summary["mu_re"].to_numpy() + 1j * summary["mu_im"].to_numpy(),
                             direct.multipliers) <= 10 * direct.multiplier_tol
    assert orbits.orbit_summary([summary])["start"].iloc[0] == "linear periodic response at t = 0"
    # both starts fail: the row keeps the first orbit and both reasons
    monkeypatch.setattr(orbits, "periodic_orbit",
                        lambda *a, **kw: dataclasses.replace(real(*a, **kw), converged=False, reason="forced"))
    r = orbit_case(SL, omega, gains, lin, "sl", "10pi")[0].iloc[0]
    assert not r["converged"] and r["start"] == "rigid motion" and r["first_reason"] == ""
    assert r["reason"] == "forced; from the linear periodic response at t = 0: forced"
