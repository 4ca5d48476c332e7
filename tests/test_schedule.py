"""Gain schedules over Omega (flexstudy.design.schedule) and decay-rate targets (flexstudy.design.targets)."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp

import flexstudy
from flexstudy.config import resolve_schedule, resolve_study
from flexstudy.errors import ConfigError
from flexstudy.engine.linsys import closed_loop
from flexstudy.design.schedule import correct_gains, gain_schedule, seed_from_cases
from flexstudy.design.nearest import ln_gradient
from flexstudy.engine.stability import floquet
from flexstudy.design.study import design_gains
from flexstudy.design.targets import decay_rate, resolve_target, rho_from_decay_rate

LEVELS = {"kp1": [1.0, 5.0, 25.0], "kd1": [0.5, 7.0, 26.0]}
SEED = {"10pi": {"omega": 10 * math.pi, "rho_d": 0.4, "gains": {"kp1": 20.1903, "kd1": 5.4368}}}


def _rho_dop853(arm, omega, gains):
    """|rho|max by scipy's DOP853 on the columns of Phi (independent of the Magnus engine)."""
    sys = closed_loop(arm, omega, {k: [v] for k, v in gains.items()})
    m = 2 * arm.n

    def rhs(t, y):
        return (sys.P(np.array([t]))[0, 0] @ y.reshape(m, m)).ravel()

    sol = solve_ivp(rhs, (0.0, 2 * math.pi / omega), np.eye(m).ravel(), method="DOP853", rtol=1e-11, atol=1e-13)
    return float(np.abs(np.linalg.eigvals(sol.y[:, -1].reshape(m, m))).max())


@pytest.fixture(scope="module")
def schedule(single_link_arm):
    return gain_schedule(single_link_arm, math.pi * np.linspace(9.0, 11.0, 9), 0.4, LEVELS, cases=SEED)


def test_schedule_points_meet_the_target_by_an_independent_integrator(single_link_arm, schedule):
    assert schedule["converged"].all()
    for j in (0, 3, 8):  # continuation points on both sides of the seed (10 pi is index 4)
        r = schedule.iloc[j]
        g = {k: r[k] for k in single_link_arm.gain_names}
        assert _rho_dop853(single_link_arm, r["omega"], g) == pytest.approx(0.4, abs=2e-6)
        assert r["method"] == "continuation"


def test_schedule_point_equals_an_independent_design_at_that_omega(single_link_arm, schedule):
    """The seed point is the case design itself; any point is reproduced by correcting from its neighbour."""
    seed = schedule.iloc[4]
    assert seed["method"] == "seed:10pi"
    ev = lambda w: (lambda g: floquet(single_link_arm, w, g))  # noqa: E731
    j = 6
    nb = {k: schedule.iloc[j - 1][k] for k in single_link_arm.gain_names}
    w = schedule.iloc[j]["omega"]
    again = correct_gains(ev(w), nb, 0.4, gradient=ln_gradient(single_link_arm, w))
    for k in single_link_arm.gain_names:
        assert again["gains"][k] == schedule.iloc[j][k]
    # the same correction with forward differences of the value (no exact gradient) lands on the same
    # point of the target to the differences' accuracy, in more gain sets
    fd = correct_gains(ev(w), nb, 0.4)
    for k in single_link_arm.gain_names:
        assert fd["gains"][k] == pytest.approx(again["gains"][k], rel=1e-4)
    assert again["evaluations"] < fd["evaluations"]
    # a schedule of its own, seeded by the plain Taguchi design at its first Omega, starts with that design
    w0 = 3 * math.pi
    own = gain_schedule(single_link_arm, [w0, 3.1 * math.pi], 0.3, LEVELS, iterations=60)
    _, _, ref = design_gains(single_link_arm, "3pi", w0, 0.3, LEVELS, 60)
    for k in single_link_arm.gain_names:
        assert own.iloc[0][k] == pytest.approx(ref[k].iloc[0], rel=1e-6)
    assert own["converged"].all()


def test_schedule_is_smooth(single_link_arm, schedule):
    """Second differences of ln k scale as h^2 (a smooth curve; a jump or kink would not)."""
    coarse = gain_schedule(single_link_arm, math.pi * np.linspace(9.0, 11.0, 5), 0.4, LEVELS, cases=SEED)
    for k in ("kp1", "kd1"):
        fine = np.abs(np.diff(np.log(schedule[k].to_numpy()), 2)).max()
        wide = np.abs(np.diff(np.log(coarse[k].to_numpy()), 2)).max()
        assert 3.0 < wide / fine < 5.0  # 4 for h -> h/2
        # and the coarse points lie on the fine curve (every other point of the same grid)
        assert coarse[k].to_numpy() == pytest.approx(schedule[k].to_numpy()[::2], rel=1e-3)


def test_unreachable_target_is_flagged_not_hidden(single_link_arm):
    # rho_d = 1e-6 at 10 pi is far below the fastest decay the arm allows in this gain range (~0.16)
    df = gain_schedule(single_link_arm, [10 * math.pi, 10.5 * math.pi], 1e-6, LEVELS, iterations=8, max_newton=3)
    assert not df["converged"].any()
    assert (df["rho_max"] > 1e-3).all()
    assert (df["distance"] > 0).all()


def test_decay_rate_and_rho_d_give_the_same_gains(single_link_arm):
    w = 2 * math.pi
    sigma = math.log(0.3) * w / (2 * math.pi)
    a = resolve_study({"cases": {"c": {"omega": w, "rho_d": 0.3}}}, "c")
    b = resolve_study({"cases": {"c": {"omega": w, "decay_rate": sigma}}}, "c")
    assert b["rho_d"] == pytest.approx(0.3, rel=1e-15) and a["decay_rate_d"] == pytest.approx(sigma, rel=1e-15)
    ga = design_gains(single_link_arm, "c", w, a["rho_d"], LEVELS, 60)[2]
    gb = design_gains(single_link_arm, "c", w, b["rho_d"], LEVELS, 60)[2]
    for k in ("kp1", "kd1"):
        assert gb[k].iloc[0] == pytest.approx(ga[k].iloc[0], rel=1e-9)
    assert gb["decay_rate"].iloc[0] == pytest.approx(sigma, abs=1e-5)
    # the same for a schedule: a decay-rate target is a list of rho_d values exp(sigma T)
    st = {"taguchi": {"levels": LEVELS}, "schedule": {"omega_over_pi": [9.5, 10.5], "points": 3, "decay_rate": -4.0},
          "cases": {}}
    s = resolve_schedule(st)
    st["schedule"] = {"omega_over_pi": [9.5, 10.5], "points": 3, "rho_d": 0.5}
    assert s["rho_d"] == pytest.approx([math.exp(-4.0 * 2 / w) for w in (9.5, 10.0, 10.5)], rel=1e-14)
    s1 = gain_schedule(single_link_arm, s["omega"], s["rho_d"], LEVELS, cases=SEED)
    s2 = gain_schedule(single_link_arm, s["omega"], list(rho_from_decay_rate(-4.0, np.array(s["omega"]))), LEVELS, cases=SEED)
    assert np.array_equal(s1[["kp1", "kd1"]].to_numpy(), s2[["kp1", "kd1"]].to_numpy())
    assert s1["decay_rate"].to_numpy() == pytest.approx(-4.0, abs=1e-4)


def test_decay_rate_definition():
    # |rho| = e^{sigma T}: a perturbation decays by rho per period T = 2 pi / Omega
    assert decay_rate(math.exp(-2.0), 2 * math.pi) == pytest.approx(-2.0, rel=1e-15)
    assert float(rho_from_decay_rate(-2.0, math.pi)) == pytest.approx(math.exp(-4.0), rel=1e-15)
    with pytest.raises(ConfigError, match="decay_rate"):
        resolve_target({"decay_rate": 0.5}, 1.0, "cases.x")
    with pytest.raises(ConfigError, match="exactly one"):
        resolve_target({"decay_rate": -0.5, "rho_d": 0.3}, 1.0, "cases.x")


def test_seed_prefers_the_case_with_the_schedules_target():
    cases = {"a": {"omega": 2.0, "rho_d": 0.3, "gains": {}}, "b": {"omega": 3.0, "rho_d": 0.4, "gains": {}},
             "c": {"omega": 9.0, "rho_d": 0.4, "gains": {}}}
    assert seed_from_cases(cases, [2.0, 2.5, 3.0, 3.5], [0.4] * 4)[:2] == (2, "b")
    assert seed_from_cases(cases, [2.0, 2.5, 3.0, 3.5], [0.3] * 4)[:2] == (0, "a")
    assert seed_from_cases(cases, [5.0, 6.0], [0.3, 0.3]) is None


def test_rule_schedule_does_not_depend_on_its_grid():
    """Every Omega of a rule schedule is designed on its own: the 4 pi design alone equals the 4 pi entry of a
    grid bit for bit, meets the target on a tighter engine, and lies nearer to the reference than the
    paper's Table VI gains at 4 pi (which meet the same target)."""
    import math

    from flexstudy import load_arm
    from flexstudy.papers.reference import PAPERS
    from flexstudy.design.schedule import rule_schedule
    from flexstudy.engine.stability import floquet

    arm = load_arm("config/arms/single_link.yaml")
    rule = {"reference": {"kp1": 20.0, "kd1": 6.0}, "box": {"kp1": [0.5, 500.0], "kd1": [0.1, 100.0]}}
    grid = rule_schedule(arm, math.pi * np.array([3.0, 4.0, 5.0]), 0.3, rule)
    alone = rule_schedule(arm, [4 * math.pi], 0.3, rule)
    pd.testing.assert_frame_equal(grid.iloc[[1]].reset_index(drop=True), alone, check_exact=True)
    row = alone.iloc[0]
    assert row["converged"] and row["method"] == "nearest"
    assert abs(floquet(arm, 4 * math.pi, {"kp1": [row["kp1"]], "kd1": [row["kd1"]]}, tol=1e-12).rho_max[0] - 0.3) < 1e-6
    paper = PAPERS["single_link_2023"]["gains"]["4pi"]
    d_paper = math.hypot(math.log(paper["kp1"] / 20.0), math.log(paper["kd1"] / 6.0))
    assert row["distance_ln"] < d_paper
