"""Iterated Taguchi design on the L9(3^4) array (flexstudy.design.taguchi)."""

import logging
from types import SimpleNamespace

import numpy as np
import pytest

import flexstudy
from flexstudy import ConfigError
from flexstudy.papers.reference import PAPERS
from flexstudy.design.taguchi import l9_array, level_means, refine_levels, run_taguchi, snr

TWO_PI = 2.0 * np.pi

#: the standard Taguchi L9(3^4) array, levels coded 0, 1, 2 (printed 1, 2, 3 in the papers)
L9_STANDARD = np.array(
    [
        [0, 0, 0, 0],
        [0, 1, 1, 1],
        [0, 2, 2, 2],
        [1, 0, 1, 2],
        [1, 1, 2, 0],
        [1, 2, 0, 1],
        [2, 0, 2, 1],
        [2, 1, 0, 2],
        [2, 2, 1, 0],
    ]
)

# single-link paper, Tables II and III
TABLE_II = {"kp1": [1.0, 5.0, 25.0], "kd1": [0.5, 7.0, 26.0]}
_SL_FIRST = PAPERS["single_link_2023"]["first_iteration"]  # printed, never retyped
TABLE_III_RHO = np.array(_SL_FIRST["rho_max"])
TABLE_III_SNR = np.array(_SL_FIRST["snr"])
TABLE_III_LEVEL_MEANS = _SL_FIRST["level_mean_snr"]


# ---------------------------------------------------------------- the array
def test_l9_array_four_columns_is_standard():
    d = l9_array(4)
    assert d.dtype.kind == "i"
    np.testing.assert_array_equal(d, L9_STANDARD)


def test_l9_array_is_orthogonal():
    # every pair of columns holds each of the 9 level pairs exactly once
    d = l9_array(4)
    for i in range(4):
        for j in range(i + 1, 4):
            pairs = set(zip(d[:, i].tolist(), d[:, j].tolist()))
            assert len(pairs) == 9


def test_l9_array_two_columns_is_full_factorial():
    expected = [[i, j] for i in range(3) for j in range(3)]  # (1,1), (1,2), (1,3), (2,1), ...
    np.testing.assert_array_equal(l9_array(2), expected)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_l9_array_prefix_columns(k):
    np.testing.assert_array_equal(l9_array(k), L9_STANDARD[:, :k])


@pytest.mark.parametrize("k", [0, 5])
def test_l9_array_bad_factor_count(k):
    with pytest.raises(ConfigError):
        l9_array(k)


# ---------------------------------------------------------------- SNR and ANOM
def test_snr_is_eq_49():
    rho = np.array([0.0, 0.25, 0.31, 2.0, 1.0 + 1e-3])
    rho_d = 0.3
    np.testing.assert_allclose(snr(rho, rho_d), -10.0 * np.log10((rho - rho_d) ** 2), rtol=1e-14)
    assert snr(0.4, 0.3) == pytest.approx(20.0, rel=1e-12)  # |0.1| -> 20 dB
    assert snr(0.301, 0.3) == pytest.approx(60.0, rel=1e-9)


def test_snr_reproduces_table_iii():
    # The printed |rho|max are rounded to 4 decimals, which moves the SNR by up to
    # 20/ln(10) * 5e-5 / |rho - rho_d| dB (3.8e-3 dB for trial 9).
    tol = 20.0 / np.log(10.0) * 5e-5 / np.abs(TABLE_III_RHO - 0.3) + 1e-4
    assert np.all(np.abs(snr(TABLE_III_RHO, 0.3) - TABLE_III_SNR) <= tol)


def test_snr_floor():
    # a deviation below 1e-15 counts as 1e-15: 300 dB, finite
    assert snr(0.3, 0.3) == pytest.approx(300.0)
    assert np.isfinite(snr(np.array([0.3]), 0.3)).all()


def test_level_means_table_iii():
    # the ANOM of the paper below Table III (from its printed SNRs)
    means = level_means(TABLE_III_SNR, l9_array(2))
    np.testing.assert_allclose(means[0], [-2.79447, 9.2091, 14.86973], atol=1e-4)
    np.testing.assert_allclose(means[1], [6.148867, 6.6393, 8.4962], atol=1e-4)


def test_level_means_l9_four_factors():
    eta = np.arange(9.0)
    means = level_means(eta, l9_array(4))
    assert means.shape == (4, 3)
    for f in range(4):
        for lv in range(3):
            assert means[f, lv] == pytest.approx(eta[L9_STANDARD[:, f] == lv].mean(), rel=1e-15)


# ---------------------------------------------------------------- level refinement
def test_refine_levels_table_iv():
    # Table III chooses kp1 level 3 and kd1 level 3 -> Table IV.  The printed kd1 level 3
    # of Table IV, 35, is a misprint of 26 + (26 - 7)/2 = 35.5 (the rule the paper states).
    np.testing.assert_allclose(refine_levels(TABLE_II["kp1"], 2), [15.0, 25.0, 35.0], rtol=1e-15)
    np.testing.assert_allclose(refine_levels(TABLE_II["kd1"], 2), [16.5, 26.0, 35.5], rtol=1e-15)


@pytest.mark.parametrize(
    "levels, best, expected",
    [
        ([1.0, 5.0, 25.0], 1, [3.0, 5.0, 15.0]),  # middle optimal: halve both half-spacings
        ([1.0, 5.0, 25.0], 0, [-1.0, 1.0, 3.0]),  # first optimal: keep half the lower spacing
        ([0.5, 7.0, 26.0], 1, [3.75, 7.0, 16.5]),
        ([0.5, 7.0, 26.0], 0, [-2.75, 0.5, 3.75]),
        ([2.0, 4.0, 6.0], 2, [5.0, 6.0, 7.0]),
    ],
)
def test_refine_levels_rule(levels, best, expected):
    new = refine_levels(np.array(levels), best)
    np.testing.assert_allclose(new, expected, rtol=1e-15)
    assert new[1] == levels[best]


@pytest.mark.parametrize("best", [-1, 3, 1.5])
def test_refine_levels_bad_choice(best):
    with pytest.raises(ConfigError):
        refine_levels([1.0, 2.0, 3.0], best)


# ---------------------------------------------------------------- the iterated design
def _synthetic(calls=None):
    """rho = 0.1 + 0.05 |kp - 3| + 0.02 |kd - 2|: minimum 0.1 at (3, 2)."""

    def evaluate(gains):
        if calls is not None:
            calls.append({k: np.array(v, copy=True) for k, v in gains.items()})
        kp, kd = np.asarray(gains["kp1"]), np.asarray(gains["kd1"])
        rho = 0.1 + 0.05 * np.abs(kp - 3.0) + 0.02 * np.abs(kd - 2.0)
        return SimpleNamespace(rho_max=rho, liouville_residual=np.zeros_like(rho))

    return evaluate


def test_run_taguchi_converges_on_synthetic():
    res = run_taguchi(_synthetic(), TABLE_II, rho_d=0.2, iterations=40)
    assert res.converged
    assert abs(res.rho_max - 0.2) <= res.tol == 1e-6
    # the reported final rho_max is the evaluation of the reported gains
    rho_check = _synthetic()({k: np.array([v]) for k, v in res.gains.items()}).rho_max[0]
    assert res.rho_max == pytest.approx(rho_check, rel=1e-15)
    assert res.factors == ["kp1", "kd1"] and res.rho_d == 0.2
    assert len(res.iterations) == 40 and len(res.trials) == 40 * 9


def test_run_taguchi_too_few_iterations():
    res = run_taguchi(_synthetic(), TABLE_II, rho_d=0.2, iterations=3)
    assert not res.converged
    assert abs(res.rho_max - 0.2) > res.tol


def test_run_taguchi_records_and_calls():
    calls = []
    res = run_taguchi(_synthetic(calls), TABLE_II, rho_d=0.2, iterations=2)
    # first call: the L9 trials of the initial levels; last call: the final gains alone
    d = l9_array(2)
    np.testing.assert_array_equal(calls[0]["kp1"], np.array(TABLE_II["kp1"])[d[:, 0]])
    np.testing.assert_array_equal(calls[0]["kd1"], np.array(TABLE_II["kd1"])[d[:, 1]])
    assert len(calls) == 3 and calls[-1]["kp1"].shape == (1,)
    it1 = res.iterations[0]
    assert it1["levels"] == {k: list(v) for k, v in TABLE_II.items()}
    # the second iteration uses the levels refined around the chosen ones
    for f in ("kp1", "kd1"):
        best = it1["best_level"][f] - 1
        assert it1["best_snr"][f] == max(it1["mean_snr"][f])
        np.testing.assert_allclose(res.iterations[1]["levels"][f], refine_levels(TABLE_II[f], best), rtol=1e-15)
        assert res.gains[f] == pytest.approx(refine_levels(res.iterations[1]["levels"][f],
                                                           res.iterations[1]["best_level"][f] - 1)[1])
    t = res.trials[4]
    assert (t["iteration"], t["trial"], t["level_kp1"], t["level_kd1"]) == (1, 5, 2, 2)
    assert t["kp1"] == 5.0 and t["kd1"] == 7.0
    assert t["snr"] == pytest.approx(float(snr(t["rho_max"], 0.2)), rel=1e-14)
    assert t["steps"] == 0  # evaluate gave no steps_used


def test_run_taguchi_logs_progress(caplog):
    with caplog.at_level(logging.INFO, logger="flexstudy.design.taguchi"):
        run_taguchi(_synthetic(), TABLE_II, rho_d=0.2, iterations=2)
    assert sum("iteration" in r.getMessage() for r in caplog.records) == 2


def test_first_iteration_single_link_matches_paper(single_link_arm):
    # Table III / eq. (50): mean SNR of every level.  Our |rho|max differ from Table III by at
    # most 0.37 % (trial 1), which moves a trial's SNR by 20/ln(10) |d rho| / |rho - rho_d|; the
    # level means must agree within the mean of that first-order bound over the level's three
    # trials (plus the printed rounding), and do (observed: 0.019 and 0.005 dB for the chosen
    # levels, 0.044 dB at most, kd1 level 1 which holds trial 1).
    res = run_taguchi(lambda g: flexstudy.floquet(single_link_arm, TWO_PI, g), TABLE_II, rho_d=0.3, iterations=2)
    it1 = res.iterations[0]
    assert it1["best_level"] == {"kp1": 3, "kd1": 3}
    ours = np.array([t["rho_max"] for t in res.trials if t["iteration"] == 1])
    per_trial = 20.0 / np.log(10.0) * (np.abs(ours - TABLE_III_RHO) + 5e-5) / np.abs(TABLE_III_RHO - 0.3)
    design = l9_array(2)
    for i, f in enumerate(TABLE_II):
        for lv in range(3):
            bound = 1.05 * per_trial[design[:, i] == lv].mean() + 1e-5
            assert abs(it1["mean_snr"][f][lv] - TABLE_III_LEVEL_MEANS[f][lv]) <= bound, (f, lv, bound)
        np.testing.assert_allclose(it1["mean_snr"][f], TABLE_III_LEVEL_MEANS[f], rtol=0, atol=0.05)
    assert it1["best_snr"]["kp1"] == pytest.approx(TABLE_III_LEVEL_MEANS["kp1"][2], abs=0.025)
    assert it1["best_snr"]["kd1"] == pytest.approx(TABLE_III_LEVEL_MEANS["kd1"][2], abs=0.025)
    # the second iteration runs on Table IV (with kd1 level 3 = 35.5, see test_refine_levels_table_iv)
    np.testing.assert_allclose(res.iterations[1]["levels"]["kp1"], [15.0, 25.0, 35.0])
    np.testing.assert_allclose(res.iterations[1]["levels"]["kd1"], [16.5, 26.0, 35.5])
    assert all(np.isfinite(t["liouville_residual"]) and t["liouville_residual"] < 1e-9 for t in res.trials)
    # every trial carries the engine's step count and its error estimate, below numerics.tol
    # (absolute up to |rho| = 1, relative above: trial 1 of Table III is unstable, |rho| = 4.07)
    assert all(t["steps"] >= 32 for t in res.trials)
    tol = single_link_arm.numerics["tol"]
    assert all(t["rho_max_error_estimate"] <= tol * max(1.0, t["rho_max"]) for t in res.trials)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "levels",
    [
        {"kp1": [1.0, 1.0, 2.0], "kd1": [0.5, 7.0, 26.0]},  # not strictly increasing
        {"kp1": [25.0, 5.0, 1.0], "kd1": [0.5, 7.0, 26.0]},  # decreasing
        {"kp1": [1.0, 5.0], "kd1": [0.5, 7.0]},  # two levels each
        {"kp1": [1.0, 5.0, 25.0, 30.0]},  # four levels
        {"kp1": 5.0},  # a single number
        {"kp1": [1.0, float("nan"), 25.0]},
    ],
)
def test_bad_levels(levels):
    with pytest.raises(ConfigError, match="levels"):
        run_taguchi(_synthetic(), levels, rho_d=0.2, iterations=1)


def test_bad_levels_ragged():
    with pytest.raises(ValueError) as info:
        run_taguchi(_synthetic(), {"kp1": [1.0, 5.0, 25.0], "kd1": [0.5, 7.0]}, rho_d=0.2, iterations=1)
    assert isinstance(info.value, ConfigError), repr(info.value)


@pytest.mark.parametrize("rho_d", [0.0, 1.0, -0.1, 1.5, float("nan")])
def test_bad_rho_d(rho_d):
    with pytest.raises(ConfigError, match="rho_d"):
        run_taguchi(_synthetic(), TABLE_II, rho_d=rho_d, iterations=1)


def test_l9_array_is_pydoe3s():
    # the array is read from pyDOE3's data file without importing the package; it must be the
    # array pyDOE3's own API returns (zero-based levels), and orthogonal: every pair of columns
    # holds each of the 9 level pairs once
    from pyDOE3 import get_orthogonal_array

    np.testing.assert_array_equal(l9_array(4), np.asarray(get_orthogonal_array("L9(3^4)"), dtype=int))
    a = l9_array(4)
    for i in range(4):
        for j in range(i + 1, 4):
            assert len({(x, y) for x, y in zip(a[:, i], a[:, j])}) == 9
