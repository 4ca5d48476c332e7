"""Refinement of stalled Taguchi gains (flexstudy.design.refine)."""

from types import SimpleNamespace

import numpy as np
import pytest
from reference_monodromy import scipy_rho_max

import flexstudy
from flexstudy import ConfigError
from flexstudy.papers.reference import PAPERS
from flexstudy.design.refine import GAIN_FLOOR, refine_gains


def _analytic(gains):
    """|rho|max = 1 / (1 + kp kd): rho_d = 0.5 is reached exactly on the curve kp kd = 1."""
    kp = np.asarray(gains["kp1"], dtype=float)
    kd = np.asarray(gains["kd1"], dtype=float)
    rho = 1.0 / (1.0 + np.abs(kp * kd))
    return SimpleNamespace(rho_max=rho, liouville_residual=np.zeros_like(rho), steps_used=np.ones(rho.shape, int))


def test_nelder_mead_reaches_rho_d_of_an_analytic_function():
    r = refine_gains(_analytic, {"kp1": 4.0, "kd1": 2.0}, 0.5, "nelder_mead", tol=1e-8)
    assert r["refine_success"] and r["converged"] and r["start_clamped"] == []
    # the exact answer: kp kd = 1 (any point of the curve)
    assert r["gains"]["kp1"] * r["gains"]["kd1"] == pytest.approx(1.0, abs=1e-7)
    assert r["rho_max"] == pytest.approx(0.5, abs=1e-8)
    assert "terminated successfully" in r["message"]


def test_a_failed_nelder_mead_says_so(caplog):
    # 5 evaluations cannot converge: the old code returned no word of scipy's failure
    with caplog.at_level("WARNING", logger="flexstudy.design.refine"):
        r = refine_gains(_analytic, {"kp1": 4.0, "kd1": 2.0}, 0.5, "nelder_mead", maxiter=5)
    assert r["refine_success"] is False and r["converged"] is False
    assert "Maximum number of function evaluations" in r["message"]
    assert "refinement (nelder_mead) failed" in caplog.text
    assert r["evaluations"] <= 7  # maxfev, plus one final evaluation


def test_non_positive_start_gains_are_not_clamped_silently(caplog):
    with caplog.at_level("WARNING", logger="flexstudy.design.refine"):
        r = refine_gains(_analytic, {"kp1": -0.5, "kd1": 2.0}, 0.5, "nelder_mead", tol=1e-8)
    assert r["start_clamped"] == ["kp1"]
    assert "starting gains ['kp1'] <= 0 replaced by 1e-12" in r["message"]
    assert "['kp1'] are <= 0" in caplog.text and f"{GAIN_FLOOR:g}" in caplog.text
    # it still refines from the floor, and every refined gain is positive
    assert r["converged"] and r["gains"]["kp1"] > 0


@pytest.mark.parametrize("restarts, iterations", [(1, 1), (3, 30)])
def test_restart_reports_success_only_when_converged(caplog, restarts, iterations):
    with caplog.at_level("WARNING", logger="flexstudy.design.refine"):
        r = refine_gains(_analytic, {"kp1": 4.0, "kd1": 2.0}, 0.5, "restart", restarts=restarts,
                         iterations=iterations)
    assert r["refine_success"] == r["converged"] == (abs(r["rho_max"] - 0.5) <= 1e-6)
    assert r["rho_max"] == pytest.approx(_analytic({k: [v] for k, v in r["gains"].items()}).rho_max[0], rel=1e-15)
    assert ("refinement (restart) failed" in caplog.text) is (not r["converged"])
    if restarts == 1 and iterations == 1:
        assert not r["converged"] and "no restart of 1 reached" in r["message"]


def test_unknown_method():
    with pytest.raises(ConfigError, match="'restart' or 'nelder_mead'"):
        refine_gains(_analytic, {"kp1": 4.0, "kd1": 2.0}, 0.5, "simplex")


@pytest.mark.parametrize("key", ["restarts", "iterations", "maxiter"])
def test_bad_counts(key):
    with pytest.raises(ConfigError, match=f"`{key}` must be an integer >= 1; got 0"):
        refine_gains(_analytic, {"kp1": 4.0, "kd1": 2.0}, 0.5, "restart", **{key: 0})


def test_tr_4pi_from_the_printed_gains(tr_arm):
    # The T-R Table 7 gains at Omega = 4 pi have |rho|max = 0.5421 in our model, not the printed
    # rho_d = 0.5 (docs/tr_discrepancies.md); Nelder-Mead from them reaches 0.5 (371 evaluations,
    # ~3 s).  The refined gains are checked by an independent integrator (scipy DOP853).
    omega = 4.0 * np.pi
    start = dict(PAPERS["tr_2022"]["gains"]["4pi"])
    r = refine_gains(lambda g: flexstudy.floquet(tr_arm, omega, g), start, 0.5, "nelder_mead")
    assert r["refine_success"] and r["converged"]
    assert abs(r["rho_max"] - 0.5) <= 1e-6
    assert scipy_rho_max(tr_arm, omega, r["gains"]) == pytest.approx(0.5, abs=1e-6)
    assert r["liouville_residual"] < 1e-9


def test_gains_table_carries_the_refinement_status(single_link_arm):
    from flexstudy.design.study import design_gains

    levels = {"kp1": [1.0, 5.0, 25.0], "kd1": [0.5, 7.0, 26.0]}  # Table II
    _, _, plain = design_gains(single_link_arm, "2pi", 2 * np.pi, 0.3, levels, iterations=2)
    assert plain["refine_status"].iloc[0] == "not_run" and plain["refinement"].iloc[0] == "none"
    _, _, failed = design_gains(single_link_arm, "2pi", 2 * np.pi, 0.3, levels, iterations=2,
                                refine={"method": "nelder_mead", "maxiter": 3})
    row = failed.iloc[0]
    assert row["refinement"] == "nelder_mead" and row["refine_status"] == "failed" and not row["converged"]
    assert "Maximum number of function evaluations" in row["refine_message"]
