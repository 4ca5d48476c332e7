"""Stability maps and Omega sweeps (flexstudy.design.maps) against the Floquet engine."""

import numpy as np
import pytest

import flexstudy
from flexstudy.design import maps
from flexstudy.errors import ConfigError
from flexstudy.engine.floquet import required_steps
from flexstudy.engine.linsys import closed_loop

SL_KP = np.array([0.0, 7.5, 22.0, 41.0])
SL_KD = np.array([0.0, 4.0, 29.0])
TR_BASE = {"kp2": 0.19, "kd2": 0.089}


def _rho(arm, omega, gains, tol=maps.DEFAULT_TOL):
    return flexstudy.rho_max(arm, omega, {k: np.atleast_1d(v) for k, v in gains.items()}, tol=tol)


@pytest.fixture(scope="module")
def sl_map(single_link_arm):
    return maps.stability_map(single_link_arm, 6 * np.pi, None, "kp1", "kd1", SL_KP, SL_KD)


def test_map_layout(sl_map):
    assert list(sl_map.columns) == ["kp1", "kd1", "rho_max", "rho_max_error_estimate", "liouville_residual", "steps"]
    assert sl_map.attrs["tol"] == 1e-7 and np.all(sl_map["rho_max_error_estimate"] <= 1e-7)
    assert len(sl_map) == SL_KP.size * SL_KD.size
    np.testing.assert_array_equal(sl_map["kp1"].to_numpy()[: SL_KP.size], SL_KP)  # x varies fastest
    np.testing.assert_array_equal(np.unique(sl_map["kd1"]), SL_KD)
    assert np.all(np.isfinite(sl_map["rho_max"])) and sl_map["liouville_residual"].max() < 1e-7


@pytest.mark.parametrize("index", [0, 5, 7, 11])
def test_map_equals_rho_max_single_link(single_link_arm, sl_map, index):
    # the same engine call for one gain set: same steps, same value (to round-off)
    row = sl_map.iloc[index]
    r = flexstudy.floquet(single_link_arm, 6 * np.pi, {"kp1": [row.kp1], "kd1": [row.kd1]}, tol=1e-7)
    assert row.rho_max == pytest.approx(r.rho_max[0], rel=1e-12, abs=1e-13)
    assert row.steps == r.steps


def test_map_within_tol_of_tight_engine(single_link_arm, sl_map):
    # the map at its tol 1e-7 against the engine at 1e-11: within 1e-7 everywhere
    gains = {"kp1": sl_map["kp1"].to_numpy(), "kd1": sl_map["kd1"].to_numpy()}
    tight = flexstudy.floquet(single_link_arm, 6 * np.pi, gains, tol=1e-11)
    np.testing.assert_array_less(np.abs(sl_map["rho_max"].to_numpy() - tight.rho_max), 1e-7)


def test_tr_map_band_within_tol_of_tight_engine(tr_arm):
    # T-R at pi, kp2 = 0.02285, kd2 = 0.039231 (the designed 1pi values): in the band kd1 ~ 12 the
    # (16, 32) pair agrees by chance (estimate 4e-9) while 32 steps are 7e-7 off; an entry is now
    # accepted only on three counts
    kp1, kd1 = np.meshgrid(np.linspace(2.0, 18.0, 12), np.linspace(9.0, 13.0, 12))
    n = kp1.size
    gains = {"kp1": kp1.ravel(), "kp2": np.full(n, 0.02285), "kd1": kd1.ravel(), "kd2": np.full(n, 0.039231)}
    res = flexstudy.floquet(tr_arm, np.pi, gains, tol=1e-7)
    tight = flexstudy.floquet(tr_arm, np.pi, gains, tol=1e-11)
    np.testing.assert_array_less(np.abs(res.rho_max - tight.rho_max), 1e-7 * np.maximum(1.0, tight.rho_max))
    assert np.all(res.steps_used >= 64)


def test_map_equals_rho_max_tr(tr_arm):
    kp, kd = np.array([2.0, 13.0]), np.array([6.0, 28.0])
    df = maps.stability_map(tr_arm, 4 * np.pi, TR_BASE, "kp1", "kd1", kp, kd)
    assert list(df.columns) == ["kp1", "kd1", "kp2", "kd2", "rho_max", "rho_max_error_estimate",
                                "liouville_residual", "steps"]
    assert np.all(df["kp2"] == TR_BASE["kp2"])
    for _, row in df.iterrows():
        ref = _rho(tr_arm, 4 * np.pi, {"kp1": row.kp1, "kd1": row.kd1, **TR_BASE}, tol=1e-11)[0]
        assert abs(row.rho_max - ref) < 1e-7


def test_map_other_plane(tr_arm):
    """Mapping a pair other than (kp1, kd1): kp2 x kd2 with kp1, kd1 fixed."""
    base = {"kp1": 11.0, "kd1": 12.0}
    df = maps.stability_map(tr_arm, 2 * np.pi, base, "kp2", "kd2", [0.05, 0.4], [0.02])
    for _, row in df.iterrows():
        ref = _rho(tr_arm, 2 * np.pi, {**base, "kp2": row.kp2, "kd2": row.kd2}, tol=1e-11)[0]
        assert abs(row.rho_max - ref) < 1e-7


def test_map_independent_of_grid(single_link_arm, sl_map):
    """A point's value does not depend on the rest of the grid (each gain set is its own problem)."""
    df = maps.stability_map(single_link_arm, 6 * np.pi, None, "kp1", "kd1", SL_KP[1:3], SL_KD[1:])
    sub = sl_map[sl_map["kp1"].isin(SL_KP[1:3]) & sl_map["kd1"].isin(SL_KD[1:])]
    np.testing.assert_allclose(df["rho_max"].to_numpy(), sub["rho_max"].to_numpy(), rtol=1e-12, atol=0)
    np.testing.assert_array_equal(df["steps"].to_numpy(), sub["steps"].to_numpy())


def test_stiff_gains_accuracy(single_link_arm):
    """A very stiff gain set (kd1 = 3000): magnus4 takes its steps from the error estimate alone
    (no stiffness rule) and agrees with magnus6 under its stiffness rule (h rho(P) <= theta)."""
    gains = {"kp1": [10.0, 10.0], "kd1": [5.0, 3000.0]}
    df = maps.stability_map(single_link_arm, 2 * np.pi, None, "kp1", "kd1", [10.0], [5.0, 3000.0])
    r = flexstudy.floquet(single_link_arm, 2 * np.pi, gains, tol=1e-7)
    np.testing.assert_array_equal(df["steps"], r.steps_used)
    np.testing.assert_allclose(df["rho_max"], r.rho_max, rtol=1e-12, atol=1e-13)
    ref = flexstudy.floquet(single_link_arm, 2 * np.pi, gains, tol=1e-10, method="magnus6")
    rule = required_steps(closed_loop(single_link_arm, 2 * np.pi, gains), method="magnus6")
    assert np.all(ref.steps_used >= rule) and rule[1] > 1000
    np.testing.assert_array_less(np.abs(df["rho_max"] - ref.rho_max), 1e-7)
    assert np.all(df["liouville_residual"] < 1e-8)


def test_fixed_steps(single_link_arm):
    df = maps.stability_map(single_link_arm, 8 * np.pi, None, "kp1", "kd1", [20.0], [6.0], steps=256)
    ref = flexstudy.rho_max(single_link_arm, 8 * np.pi, {"kp1": [20.0], "kd1": [6.0]}, steps=256)
    assert df["steps"].iloc[0] == 256
    assert df["rho_max"].iloc[0] == pytest.approx(ref[0], rel=1e-12)


@pytest.mark.parametrize("kw, match", [
    ({"x": "kp9"}, "not a gain"),
    ({"y": "kp1"}, "must differ"),
    ({"tol": 0.0}, "tol"),
    ({"x_values": []}, "x_values"),
    ({"y_values": [1.0, np.nan]}, "y_values"),
    ({"base_gains": {"kq1": 1.0}}, "base gains"),
])
def test_map_errors(single_link_arm, kw, match):
    args = {"base_gains": None, "x": "kp1", "y": "kd1", "x_values": [1.0], "y_values": [1.0]}
    args.update(kw)
    with pytest.raises(ConfigError, match=match):
        maps.stability_map(single_link_arm, 2 * np.pi, **args)


# -- Omega sweep -------------------------------------------------------------------
def test_sweep_equals_rho_max(single_link_arm):
    designed = {"2pi": {"kp1": 37.1, "kd1": 29.2}, "6pi": {"kp1": 22.3, "kd1": 6.7}}
    om = np.pi * np.array([1.0, 3.5, 6.0])
    df = maps.omega_sweep(single_link_arm, om, designed)
    assert len(df) == 3 * 3
    assert set(df["controller"]) == {"none", "designed"}
    assert df.loc[df["controller"] == "none", "case"].isna().all()
    np.testing.assert_allclose(df["omega_over_pi"], df["omega"] / np.pi)
    for w in om:
        sub = df[df["omega"] == w]
        none = sub[sub["controller"] == "none"]["rho_max"].iloc[0]
        assert none == pytest.approx(flexstudy.rho_max(single_link_arm, w, tol=1e-7)[0], rel=1e-12)
        for case, g in designed.items():
            got = sub[sub["case"] == case]["rho_max"].iloc[0]
            assert got == pytest.approx(_rho(single_link_arm, w, g)[0], rel=1e-12)


def test_sweep_single_gain_set(tr_arm):
    g = {"kp1": 9.0, "kp2": 0.1, "kd1": 20.0, "kd2": 0.01}
    df = maps.omega_sweep(tr_arm, [np.pi], g, uncontrolled=False)
    assert df["controller"].tolist() == ["designed"] and df["case"].isna().all()
    assert df["rho_max"].iloc[0] == pytest.approx(_rho(tr_arm, np.pi, g)[0], rel=1e-12)


def test_uncontrolled_has_rigid_body_multiplier(tr_arm):
    """Without control the prismatic joint has no stiffness: a multiplier 1, so |rho|max >= 1."""
    df = maps.omega_sweep(tr_arm, np.pi * np.array([2.0, 4.0]))
    assert np.all(df["rho_max"] >= 1.0 - 1e-9)


@pytest.mark.parametrize("kw, match", [
    ({"omegas": []}, "omegas"),
    ({"omegas": [-1.0]}, "omegas"),
    ({"omegas": [1.0], "uncontrolled": False}, "at least one controller"),
    ({"omegas": [1.0], "gains": {"kp1": 1.0}}, "exactly"),
])
def test_sweep_errors(single_link_arm, kw, match):
    with pytest.raises(ConfigError, match=match):
        maps.omega_sweep(single_link_arm, **kw)
