"""Design-space sweeps: input checks naming the key path, point identity and blocks, results that depend on
their point only (bit for bit across blocks), honest and nearest designs, the point store, Sobol' indices."""

import copy
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

from flexstudy.models.arms import read_yaml
from flexstudy.errors import ConfigError
from flexstudy.engine.stability import floquet
from flexstudy.sweeps.compute import compute_block, compute_points
from flexstudy.sweeps.dataset import largest_feasible, sobol_indices
from flexstudy.sweeps.spec import arm_data_at, resolve_sweep, sweep_blocks, sweep_points

ROOT = Path(__file__).resolve().parents[1]
ARM = str(ROOT / "config" / "arms" / "single_link.yaml")
BOX = {"kp1": [0.5, 500.0], "kd1": [0.1, 100.0]}
REF = {"kp1": 20.0, "kd1": 6.0}


def _spec(**over):
    spec = {"arm": ARM,
            "axes": {"length": {"values": [0.8, 1.1]}, "payload_mass": {"values": [0.0, 0.3]},
                     "omega_over_pi": {"values": [4.0]}},
            "target": {"decay_rate": -3.0},
            "analyses": {"design": {"reference": dict(REF), "box": copy.deepcopy(BOX)}},
            "efforts": {"points": 41, "substeps": 8}}
    spec.update(over)
    return spec


def _err(spec):
    with pytest.raises(ConfigError) as e:
        resolve_sweep("s", spec, source="cfg.yaml")
    return str(e.value)


# -- bad input stops before any job, naming the key path --------------------------------------------


def test_axis_naming_no_parameter_is_rejected():
    msg = _err(_spec(axes={"lenght": {"values": [0.8]}, "omega_over_pi": {"values": [2]}}))
    assert "cfg.yaml: sweeps.s.axes.lenght: expected a numeric parameter of the arm" in msg and "length" in msg


def test_range_outside_the_parameter_domain_is_rejected():
    msg = _err(_spec(axes={"length": {"range": [-0.2, 1.0], "points": 3}, "omega_over_pi": {"values": [2]}}))
    assert "sweeps.s.axes.length: the value -0.2 is outside the parameter's domain" in msg
    assert "parameters.length" in msg


def test_empty_axis_is_rejected():
    assert "sweeps.s.axes.length.values: expected at least one value" in _err(
        _spec(axes={"length": {"values": []}, "omega_over_pi": {"values": [2]}}))
    assert "sweeps.s.axes.length: expected `values`" in _err(
        _spec(axes={"length": {}, "omega_over_pi": {"values": [2]}}))


def test_too_many_points_need_allow_large():
    big = {"length": {"range": [0.6, 1.2], "points": 400}, "payload_mass": {"range": [0.0, 0.5], "points": 300},
           "omega_over_pi": {"values": [2.0]}}
    assert "120000 points exceed the limit of 100000 points; set `sweeps.s.allow_large: true`" in _err(_spec(axes=big))


def test_design_needs_a_target_and_a_reference_inside_the_box():
    s = _spec()
    del s["target"]
    assert "sweeps.s.target: the design analysis needs a target" in _err(s)
    s = _spec()
    s["analyses"]["design"]["reference"]["kp1"] = 1000.0
    assert "sweeps.s.analyses.design.reference.kp1: expected a value inside the box [0.5, 500.0]; got 1000.0" in _err(s)


def test_gain_names_must_match_the_arm():
    s = _spec()
    s["analyses"]["design"]["box"] = {"kp1": [1, 2], "kp2": [1, 2]}
    assert "sweeps.s.analyses.design.box: expected one entry per gain of the arm ['kp1', 'kd1']" in _err(s)


def test_config_schema_names_the_sweep_key(tmp_path):
    from flexstudy.config import check_config

    cfg = {"sweeps": {"s": {**_spec(), "points": {"sample": "halton", "n": 4}}}}
    with pytest.raises(ConfigError, match=r"sweeps\.s\.points"):
        check_config(cfg, source="cfg.yaml", root=ROOT)


# -- points and blocks ----------------------------------------------------------------------------------


def test_point_ids_do_not_change_when_an_axis_grows():
    a = sweep_points(resolve_sweep("s", _spec()))
    s2 = _spec()
    s2["axes"]["payload_mass"]["values"] = [0.0, 0.3, 0.5]
    b = sweep_points(resolve_sweep("s", s2))
    assert set(a["point_id"]) < set(b["point_id"]) and len(b) == 6
    merged = a.merge(b, on="point_id", suffixes=("", "_b"))
    assert (merged["length"] == merged["length_b"]).all() and (merged["payload_mass"] == merged["payload_mass_b"]).all()


def test_tiles_keep_old_blocks_when_values_are_appended_beyond_a_full_tile():
    s = _spec(block={"payload_mass": 2})
    old = sweep_blocks(resolve_sweep("s", s))
    s["axes"]["payload_mass"]["values"] = [0.0, 0.3, 0.5]
    new = sweep_blocks(resolve_sweep("s", s))
    for name, ids in old.items():
        assert new[name] == ids
    assert len(new) == len(old) + 1


def test_a_longer_sobol_sample_starts_with_the_shorter_one():
    def pts(n):
        return sweep_points(resolve_sweep("s", _spec(axes={"payload_mass": {"range": [0.0, 0.5]},
                                                           "length": {"range": [0.7, 1.0]},
                                                           "omega_over_pi": {"values": [2.0]}},
                                                     points={"sample": "sobol", "n": n, "seed": 3})))
    a, b = pts(8), pts(16)
    pd.testing.assert_frame_equal(a[["point_id", "payload_mass", "length"]],
                                  b[["point_id", "payload_mass", "length"]].iloc[:8])


def test_chain_parameter_paths_are_axes():
    s = {"arm": str(ROOT / "config" / "arms" / "rr_rigid_flexible.yaml"),
         "axes": {"chain[1].body.length": {"values": [0.4, 0.5]}, "chain[1].body.payload.mass": {"values": [0.0]}},
         "omega_over_pi": 1.0,
         "analyses": {"evaluate": {"gains": {"kp1": 5.0, "kp2": 3.0, "kd1": 1.0, "kd2": 0.5}}}}
    sw = resolve_sweep("c", s)
    pts = sweep_points(sw)
    assert list(pts.columns[2:4]) == ["chain_1_body_length", "chain_1_body_payload_mass"]
    d = arm_data_at(sw, pts.iloc[0].to_dict())
    assert d["chain"][1]["body"]["length"] == 0.4
    with pytest.raises(ConfigError, match=r"sweeps\.c\.axes\.chain\[1\]\.body\.lenght: expected a numeric parameter"):
        resolve_sweep("c", {**s, "axes": {"chain[1].body.lenght": {"values": [0.4]}}})


# -- results depend on their point only; designs are honest and nearest -----------------------------


@pytest.fixture(scope="module")
def grid():
    spec = _spec()
    spec["analyses"]["fastest"] = {"box": copy.deepcopy(BOX), "reference": dict(REF), "candidates": 4, "starts": 1,
                                   "xtol": 0.1}
    # the gradient columns of every analysis are a function of the point too (tests/test_sweep_gradients.py)
    for an in ("design", "fastest"):
        spec["analyses"][an]["gradients"] = True
    spec["analyses"]["evaluate"] = {"gains": dict(REF), "gradients": True}
    sw = resolve_sweep("s", spec)
    pts = sweep_points(sw)
    return sw, pts, compute_points(sw, pts)


def test_results_do_not_depend_on_the_block(grid):
    sw, pts, whole = grid
    for i in range(len(pts)):
        alone = compute_points(sw, pts.iloc[[i]])
        for an, df in alone.items():
            row = whole[an][whole[an]["point_id"] == pts["point_id"].iloc[i]].reset_index(drop=True)
            pd.testing.assert_frame_equal(df.reset_index(drop=True), row, check_exact=True)


def test_converged_designs_meet_the_target_on_a_tighter_engine(grid):
    from flexstudy.models.arms import arm_from_dict

    sw, pts, res = grid
    d = res["design"]
    assert d["converged"].all(), d[["reason"]]
    base = read_yaml(ARM)
    for r in d.itertuples():
        data = copy.deepcopy(base)
        data["parameters"].update(length=r.length, payload_mass=r.payload_mass)
        arm = arm_from_dict(data)
        rho = floquet(arm, r.omega, {"kp1": [r.kp1], "kd1": [r.kd1]}, tol=1e-12).rho_max[0]
        assert abs(rho - math.exp(-3.0 * 2 * math.pi / r.omega)) <= 1e-6
        assert r.liouville_residual < 1e-9
        assert r.periodicity_residual < 1e-9 and r.peak_force1 > 0 and r.peak_tip_deflection > 0


def test_the_design_is_the_nearest_point_of_the_target_set(grid):
    """Brute force in the (ln kp1, ln kd1) plane: along 48 rays from the reference, the distance at which
    |rho|max first reaches rho_d (brentq); the design's distance equals the smallest of them."""
    from flexstudy.models.arms import arm_from_dict

    sw, pts, res = grid
    r = res["design"].iloc[0]
    data = read_yaml(ARM)
    data["parameters"].update(length=float(r["length"]), payload_mass=float(r["payload_mass"]))
    arm = arm_from_dict(data)
    rho_d = math.exp(-3.0 * 2 * math.pi / r["omega"])
    x0 = np.log([REF["kp1"], REF["kd1"]])

    def f(X):
        rr = floquet(arm, r["omega"], {"kp1": np.exp(X[:, 0]), "kd1": np.exp(X[:, 1])}, tol=1e-11).rho_max
        return np.log(rr) - math.log(rho_d)

    th = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    radii = np.linspace(0.0, 1.5, 61)
    X = x0 + radii[None, :, None] * np.stack([np.cos(th), np.sin(th)], -1)[:, None, :]
    F = f(X.reshape(-1, 2)).reshape(th.size, radii.size)
    best = np.inf
    for i in range(th.size):
        k = np.where(np.sign(F[i]) != np.sign(F[i, 0]))[0]
        if k.size:
            u = np.array([np.cos(th[i]), np.sin(th[i])])
            rr = brentq(lambda s: f((x0 + s * u)[None])[0], radii[k[0] - 1], radii[k[0]], xtol=1e-10)
            best = min(best, rr)
    # the rays sample the directions every 7.5 deg: the true minimum is at most best and at least best cos(3.75 deg)
    assert best * math.cos(math.radians(3.75)) - 1e-6 <= r["distance_ln"] <= best + 1e-6


def test_fastest_is_never_slower_than_the_design(grid):
    sw, pts, res = grid
    m = res["design"].merge(res["fastest"], on="point_id", suffixes=("_d", "_f"))
    assert (m["rho_max_f"] <= m["rho_max_d"] + 1e-12).all()
    assert (res["design"]["rho_min"].to_numpy() == res["fastest"]["rho_max"].to_numpy()).all()


def test_an_unreachable_target_is_kept_with_its_reason():
    s = _spec(target={"decay_rate": -3.0})
    s["axes"] = {"length": {"values": [0.9]}, "omega_over_pi": {"values": [4.0]}}
    small = {"kp1": [0.5, 2.0], "kd1": [0.1, 0.5]}
    s["analyses"]["design"].update(box=small, reference={"kp1": 1.0, "kd1": 0.3})
    s["analyses"]["fastest"] = {"box": small, "candidates": 4, "starts": 1, "xtol": 0.2, "reference": {"kp1": 1.0, "kd1": 0.3}}
    s["analyses"]["design"]["max_iter"] = 15
    sw = resolve_sweep("s", s)
    d = compute_points(sw, sweep_points(sw))["design"]
    assert not d["converged"].iloc[0]
    assert "below the fastest decay of the box" in d["reason"].iloc[0]
    assert np.isnan(d["peak_force1"].iloc[0])


def test_the_store_serves_known_points_and_computes_the_new_ones(tmp_path):
    s = _spec(axes={"length": {"values": [0.9]}, "payload_mass": {"values": [0.0, 0.2]},
                    "omega_over_pi": {"values": [4.0]}})
    sw = resolve_sweep("s", s)
    first = compute_block(sw, sweep_points(sw)["point_id"], store=tmp_path)
    assert first["_computed"] == 2
    s["axes"]["payload_mass"]["values"] = [0.0, 0.2, 0.4]
    sw2 = resolve_sweep("s", s)
    second = compute_block(sw2, sweep_points(sw2)["point_id"], store=tmp_path)
    assert second["_computed"] == 1
    fresh = compute_block(sw2, sweep_points(sw2)["point_id"], store=None)
    pd.testing.assert_frame_equal(second["design"], fresh["design"], check_exact=True)


# -- readings and sensitivity ---------------------------------------------------------------------------


def test_largest_feasible_reads_the_contiguous_feasible_range():
    df = pd.DataFrame({"length": [1, 1, 1, 2, 2, 2], "payload_mass": [0.0, 0.1, 0.2] * 2,
                       "converged": [True, True, False, True, False, True], "peak_force1": [1.0, 5.0, 1.0, 1.0, 1.0, 1.0]})
    t = largest_feasible(df, "payload_mass", ["length"])
    assert t["largest_payload_mass"].tolist() == [0.1, 0.0]
    assert t["first_infeasible_payload_mass"].tolist() == [0.2, 0.1]
    t = largest_feasible(df, "payload_mass", ["length"], {"peak_force1": 2.0})
    assert t["largest_payload_mass"].tolist() == [0.0, 0.0]


def test_sobol_indices_of_the_ishigami_function():
    """Analytic first-order and total indices of Ishigami (a = 7, b = 0.1): S1 = 0.3139, 0.4424, 0;
    ST = 0.5576, 0.4424, 0.2437."""
    from SALib.sample import sobol as sample

    prob = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-math.pi, math.pi]] * 3}
    X = sample.sample(prob, 4096, calc_second_order=False, seed=1)
    y = np.sin(X[:, 0]) + 7 * np.sin(X[:, 1]) ** 2 + 0.1 * X[:, 2] ** 4 * np.sin(X[:, 0])
    df = pd.DataFrame({"sample_index": np.arange(len(y)), "y": y})
    t = sobol_indices(df, prob, ["y"], resamples=200).set_index("parameter")
    np.testing.assert_allclose(t["S1"], [0.3139, 0.4424, 0.0], atol=0.03)
    np.testing.assert_allclose(t["ST"], [0.5576, 0.4424, 0.2437], atol=0.03)
    assert (t["S1_conf"] > 0).all()


def test_the_fast_arm_path_builds_the_arm_of_the_file():
    """A point's arm by parameter replacement equals the arm read from the point's file content."""
    from flexstudy.models.arms import arm_from_dict
    from flexstudy.sweeps.compute import _arm_index, _fast_path

    s = _spec(axes={"length": {"values": [0.7]}, "payload_mass": {"values": [0.25]}, "youngs_modulus": {"values": [6.5e10]},
                    "omega_over_pi": {"values": [4.0]}})
    sw = resolve_sweep("s", s)
    assert _fast_path(sw)
    row = sweep_points(sw).iloc[0].to_dict()
    arms = []
    _arm_index(sw, row, arms, {}, arm_from_dict(sw.arm_data))
    ref = arm_from_dict(arm_data_at(sw, row))
    t = np.linspace(0, 0.5, 7)
    for a, b in zip(arms[0].linear_matrices(t, 4 * math.pi), ref.linear_matrices(t, 4 * math.pi)):
        np.testing.assert_array_equal(a, b)


def test_fastest_rows_carry_their_checks_and_active_set(grid):
    """The fastest rows have their periodic response; their active multipliers are those of an independent Floquet evaluation at their gains; the
    tolerance check agrees with an independent brute force within 1e-3 in ln k; the other rows carry none."""
    from flexstudy.design.fastest import TOLERANCE_RADIUS
    from flexstudy.engine.sensitivity import ACTIVE_RTOL
    from flexstudy.models.arms import arm_from_dict

    sw, pts, res = grid
    f = res["fastest"]
    assert (f["active_multipliers"] >= 1).all() and f["stationarity"].notna().all()
    # the fastest gains' own periodic response judges them: deflection and stress, not K_ee alone
    assert f[["peak_force1", "peak_tip_deflection", "peak_deflection_ratio", "peak_root_stress"]].notna().all().all()
    for other in ("design", "evaluate"):
        d = res[other]
        assert (d["active_multipliers"] == 0).all() and (d["active_moduli"] == "").all()
        assert d[["probe_decay_rate", "tolerant_decay_rate", "needle_decay_rate", "stationarity"]].isna().all().all()
    rng = np.random.default_rng(5)
    for _, r in f.iterrows():
        arm = arm_from_dict(arm_data_at(sw, pts.set_index("point_id").loc[r["point_id"]].to_dict()), "pt")
        x = np.log([r["kp1"], r["kd1"]])
        m = floquet(arm, r["omega"], {"kp1": np.array([r["kp1"]]), "kd1": np.array([r["kd1"]])}, tol=1e-12)
        mu = m.multipliers[0]
        top = np.abs(mu).max()
        # one of each conjugate pair within ACTIVE_RTOL of the largest modulus
        want = sorted(abs(z) for z in mu if abs(z) >= top * (1 - ACTIVE_RTOL) and z.imag >= -1e-12 * top)
        got = sorted(float(v) for v in r["active_moduli"].split(","))
        assert r["active_multipliers"] == len(got) == len(want)
        assert np.allclose(got, want, rtol=1e-6) and max(got) == pytest.approx(r["rho_max"], abs=1e-9)  # the engine's tol
        if r["rho_max"] < 1e-7:  # below the resolution: the checks see a flat objective
            continue
        # the slowest decay within TOLERANCE_RADIUS: where ln|rho|max is locally convex (linear on a slope, the
        # largest of smooth branches at a meeting point) its largest value on the box sits at a corner, so the
        # four corners give it; the 64 Sobol points of the check approach it from below
        X = x + np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]]) * TOLERANCE_RADIUS
        k = np.exp(X)
        rb = floquet(arm, r["omega"], {"kp1": k[:, 0], "kd1": k[:, 1]}, tol=1e-12).rho_max
        corner = float(np.log(rb.max()) * r["omega"] / (2 * math.pi))
        assert r["needle_decay_rate"] <= r["tolerant_decay_rate"] + 1e-9
        assert r["decay_rate"] + 0.75 * (corner - r["decay_rate"]) <= r["tolerant_decay_rate"] <= corner + 1e-6
