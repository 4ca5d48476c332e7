"""Evidence for the disagreements with the T-R paper (flexstudy.report.papers.discrepancies)."""

import numpy as np
import pytest

import flexstudy
from reference_monodromy import scipy_rho_max

from flexstudy import ConfigError, NumericalError
from flexstudy.report.papers import discrepancies as D
from flexstudy.papers.reference import PAPERS

PI = np.pi


@pytest.fixture(scope="module")
def table4_as_implemented(tr_arm):
    return D.tr_model_variants(tr_arm, variants=["as_implemented"])


# ------------------------------------------------------------------ variants
def test_variant_arm_rejects_unknown_name_and_other_arms(tr_arm, single_link_arm):
    with pytest.raises(ConfigError, match="unknown variant"):
        D.variant_arm(tr_arm, "no_such_variant")
    with pytest.raises(ConfigError, match="T-R manipulator"):
        D.variant_arm(single_link_arm, "as_implemented")


@pytest.mark.parametrize("name", sorted(D.VARIANTS))
def test_every_variant_builds_a_tr_arm(tr_arm, name):
    arm = D.variant_arm(tr_arm, name)
    M, C, K, h = arm.linear_matrices(np.linspace(0.0, 2.0, 5), PI)
    assert M.shape == C.shape == K.shape == (5, 3, 3) and h.shape == (5, 3)
    assert tr_arm.params["drag_2"] == 0.01  # the base arm is left untouched


def test_as_implemented_reproduces_trials_1_to_6_and_8(table4_as_implemented, tr_table4_trials_7_9_dop853):
    df = table4_as_implemented
    assert list(df.columns) == ["variant", "trial", "rho_max", "paper_rho_max", "rel_dev"]
    agree = df[df["trial"].isin([1, 2, 3, 4, 5, 6, 8])]
    assert np.all(np.abs(agree["rel_dev"]) < 5e-3)
    assert np.all(np.abs(agree["rho_max"] - agree["paper_rho_max"]) < 1.5e-4)  # within 1 in the 4th decimal
    off = df[df["trial"].isin([7, 9])].set_index("trial")
    # trials 7 and 9 (printed 0.8405, 0.9473) against an independent integration of the same
    # model (scipy DOP853 at rtol 1e-12; observed difference <= 3e-11): 0.828761, 0.893392
    np.testing.assert_allclose(off["rho_max"].to_numpy(), tr_table4_trials_7_9_dop853, rtol=0, atol=1e-9)
    assert np.all(np.abs(off["rel_dev"]) > 0.01)


def test_soft_link_without_revolute_drag_reproduces_all_nine(tr_arm):
    df = D.tr_model_variants(tr_arm, variants=["soft_link_no_revolute_drag"])
    assert np.all(np.abs(df["rel_dev"]) < 6e-4)


def test_sine_law_is_a_time_shift_with_the_same_multipliers(tr_arm):
    g = {f: v[[6, 8]] for f, v in D._l9_gains().items()}
    cos = flexstudy.floquet(tr_arm, PI, g).rho_max
    sin = flexstudy.floquet(D.variant_arm(tr_arm, "sine_law"), PI, g).rho_max
    np.testing.assert_allclose(sin, cos, rtol=1e-9)


def test_mode_attribution_only_trials_7_and_9_probe_the_flexible_link(tr_arm):
    df = D.mode_attribution(tr_arm).set_index("trial")
    assert set(df.index[df["dominated_by"] == "revolute_flexible"]) == {7, 9}
    assert set(df.loc[[1, 2, 3, 5, 6], "dominated_by"]) == {"prismatic"}
    assert set(df.loc[[4, 8], "dominated_by"]) == {"revolute_overdamped"}


def test_prismatic_rho_matches_the_full_model_for_a_prismatic_trial(tr_arm):
    # trial 5 (kp1 = 3, kd1 = 30): the slow real root of the prismatic joint
    full = flexstudy.floquet(tr_arm, PI, {"kp1": [3.0], "kp2": [0.2], "kd1": [30.0], "kd2": [0.01]}).rho_max[0]
    assert D.prismatic_rho(tr_arm, PI, 3.0, 30.0) == pytest.approx(full, rel=1e-5)


# ------------------------------------------------------------------ SNR / rho_d
def test_printed_snrs_are_those_of_rho_d_0p9():
    df = D.table4_snr_targets()
    at09 = df[df["rho_d"] == 0.9]
    assert np.all(np.abs(at09["diff_db"]) < 0.01)
    assert np.all(np.abs(at09["diff_db"]) <= at09["rounding_bound_db"])
    at04 = df[df["rho_d"] == 0.4]
    assert np.all(np.abs(at04["diff_db"]) > 14.0)


def test_table5_follows_rho_d_0p9_and_table6_row1_rho_d_0p4():
    df = D.table4_anom()
    at09 = df[df["rho_d"] == 0.9]
    np.testing.assert_array_equal(at09["best_level"], at09["paper_table5_level"])
    at04 = df[df["rho_d"] == 0.4]
    np.testing.assert_allclose(at04["best_mean_snr"], at04["paper_table6_row1"], atol=5e-3)
    assert list(at04["best_level"]) != list(at04["paper_table5_level"])


# ------------------------------------------------------------------ Liouville
def test_liouville_bound_holds_for_us_and_fails_for_table2_at_pi(tr_arm):
    row = D.uncontrolled_liouville(tr_arm, [PI]).iloc[0]
    assert row["abs_det_phi"] <= 1.0
    assert row["abs_det_phi"] == pytest.approx(row["exp_trace_integral"], rel=1e-8)
    assert row["liouville_residual"] < 1e-8
    assert row["paper_product"] == pytest.approx(np.prod(PAPERS["tr_2022"]["uncontrolled"]["1pi"]), rel=1e-12)
    assert row["paper_product"] == pytest.approx(2.4824, abs=1e-4)  # the number the docs quote
    assert row["paper_product"] > 1.0


def test_table2_products_imply_a_negative_or_tiny_revolute_drag(tr_arm):
    df = D.uncontrolled_liouville(tr_arm).set_index("omega_over_pi")
    assert df.loc[1.0, "paper_implied_drag_2"] < 0 and df.loc[8.0, "paper_implied_drag_2"] < 0
    assert 0 < df.loc[2.0, "paper_implied_drag_2"] < 1e-5 and 0 < df.loc[4.0, "paper_implied_drag_2"] < 1e-5
    assert np.all(df["abs_det_phi"] <= 1.0)


@pytest.mark.parametrize("name", ["as_implemented", "sine_law", "no_joint_drag"])
@pytest.mark.parametrize("k", [1, 2, 4, 8])
def test_gyroscopic_trace_integrates_to_zero(tr_arm, name, k):
    drag, gyro = D._trace_parts(D.variant_arm(tr_arm, name), k * PI)
    assert abs(gyro) < 1e-12
    assert drag <= 0.0


def test_table2_product_of_our_moduli_is_liouville(tr_arm):
    """Every modulus from the periodic Schur decomposition: their product is exp int tr P (down to e^-161)."""
    df = D.uncontrolled_liouville(tr_arm)
    np.testing.assert_allclose(df["product_moduli"], df["exp_trace_integral"], rtol=1e-8)
    assert np.all(df["moduli_residual"] < 1e-8)


def test_without_drag_the_monodromy_is_volume_preserving(tr_arm):
    df = D.uncontrolled_liouville(D.variant_arm(tr_arm, "no_joint_drag"), [PI, 2 * PI])
    np.testing.assert_allclose(df["abs_det_phi"], 1.0, atol=1e-9)


# ------------------------------------------------------------------ Table 7
def test_paper_gains_rho(tr_arm):
    df = D.paper_gains_rho(tr_arm).set_index("omega_over_pi")
    # every row against an independent integration (scipy DOP853, rtol 1e-12; observed
    # difference <= 2e-12): 0.39997, 0.39998, 0.54215, 0.74963, 0.89475
    for k, row in df.iterrows():
        gains = {f: D.PAPER_TABLE7[int(k)][f] for f in D.FACTORS}
        assert row["rho_max"] == pytest.approx(scipy_rho_max(tr_arm, k * PI, gains), abs=1e-9)
    np.testing.assert_allclose(df.loc[[1, 2], "rho_max"], 0.4, atol=1e-4)  # printed rho_d reached
    assert df.loc[4, "rho_max"] - D.PAPER_TABLE7[4]["rho_d"] > 0.04  # printed rho_d = 0.5 missed
    soft = D.paper_gains_rho(D.variant_arm(tr_arm, "soft_link_no_revolute_drag"), cases=[4, 8])
    np.testing.assert_allclose(soft["deviation"], 0.0, atol=5e-4)


def test_fit_link_stiffness(tr_arm):
    row = D.fit_link_stiffness(tr_arm).iloc[0]
    assert 0.25 < row["modulus_ratio"] < 0.32
    assert row["drag_2"] < 1e-3
    assert max(abs(row["res_trial7"]), abs(row["res_trial9"]), abs(row["res_4pi"])) < 1e-3
    assert row["success"], row["message"]


# ------------------------------------------------------------------ Taguchi
def test_taguchi_stall_reach_and_prismatic_floor_short_run(tr_arm):
    final, hist = D.taguchi_stall(tr_arm, 4 * PI, 0.5, iterations=3)
    assert len(final) == 4 and len(hist) == 12
    it1 = hist[hist["iteration"] == 1].set_index("factor")
    assert it1.loc["kp2", "reach_high"] == pytest.approx(2 * 25.0 - 0.2)
    assert it1["chosen_is_best_trial_level"].all()  # iteration 1 copies the best trial's levels
    it3 = hist[hist["iteration"] == 3].set_index("factor")
    assert it3.loc["kd1", "reach_low"] == pytest.approx(17.5)
    assert it3["prismatic_floor"].iloc[0] > 0.5  # rho_d = 0.5 is out of reach from iteration 3


@pytest.mark.slow
@pytest.mark.parametrize("k, rho_d, distance", [(4, 0.5, 0.2175), (8, 0.75, 0.0911)])
def test_taguchi_stalls_at_4pi_and_8pi(tr_arm, k, rho_d, distance):
    final, _ = D.taguchi_stall(tr_arm, k * PI, rho_d)
    f = final.set_index("factor")
    assert not f["converged"].any()
    # the stalled gains' |rho|max, checked by an independent integration (scipy DOP853)
    g = {name: float(f.loc[name, "gain"]) for name in D.FACTORS}
    assert f["rho_max"].iloc[0] == pytest.approx(scipy_rho_max(tr_arm, k * PI, g), abs=1e-9)
    # regression pin: where the Taguchi path stalls (the values the README and docs quote)
    assert f["distance"].iloc[0] == pytest.approx(distance, abs=1e-3)
    assert f.loc["kd1", "gain"] == pytest.approx(17.5) and f.loc["kd1", "pinned"] == "lower"
    assert f.loc["kp2", "pinned"] == "upper"


# ------------------------------------------------------------------ integrators
def test_integrators_agree_on_trial_7(tr_arm, tr_table4_trials_7_9_dop853):
    df = D.integrator_check(tr_arm, trials=[7], radau_rtol=1e-8)
    assert np.all(np.abs(df["diff"]) < 1e-8)
    np.testing.assert_allclose(df["rho_max"], tr_table4_trials_7_9_dop853[0], rtol=0, atol=1e-8)


def test_integrator_check_reports_a_failed_radau_run(tr_arm, monkeypatch):
    class Failed:
        success, status, message = False, -1, "Required step size is less than spacing between numbers."
        t = np.array([0.0, 1e-3])
        y = np.full((36, 2), np.nan)

    monkeypatch.setattr(D, "solve_ivp", lambda *a, **k: Failed())
    with pytest.raises(NumericalError, match="Radau .* failed for Table 4 trial 7"):
        D.integrator_check(tr_arm, trials=[7], radau_rtol=1e-8)
