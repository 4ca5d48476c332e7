"""Local sensitivities in the sweeps: the dsigma_d<axis> columns against central differences of the engine,
their bad input, rows without a gradient, the point store; DGSM against closed forms and beside the Sobol'
indices of the example sweep (c)."""

import copy
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from flexstudy.engine.stability import floquet
from flexstudy.errors import ConfigError
from flexstudy.models.arms import arm_from_dict, read_yaml
from flexstudy.sweeps.compute import compute_block, compute_points
from flexstudy.sweeps.dataset import dgsm_indices, sobol_indices
from flexstudy.sweeps.gradients import dgsm_derivatives
from flexstudy.sweeps.spec import resolve_sweep, salib_problem, sweep_points

ROOT = Path(__file__).resolve().parents[1]
ARM = str(ROOT / "config" / "arms" / "single_link.yaml")
BOX = {"kp1": [0.5, 500.0], "kd1": [0.1, 100.0]}
REF = {"kp1": 20.0, "kd1": 6.0}


def _spec(**over):
    spec = {"arm": ARM,
            "axes": {"length": {"values": [0.8, 1.1]}, "payload_mass": {"values": [0.1, 0.3]},
                     "omega_over_pi": {"values": [4.0]}},
            "analyses": {"evaluate": {"gains": dict(REF), "gradients": True}},
            "efforts": {"enabled": False}}
    spec.update(over)
    return spec


def _err(spec):
    with pytest.raises(ConfigError) as e:
        resolve_sweep("s", spec, source="cfg.yaml")
    return str(e.value)


def _sigma(data, omega, gains):
    """sigma = ln|rho|max / T of the arm file ``data`` with the engine at tol 1e-13."""
    rho = floquet(arm_from_dict(data), omega, {g: [v] for g, v in gains.items()}, tol=1e-13).rho_max[0]
    return math.log(rho) * omega / (2 * math.pi)


# -- the columns against central differences -----------------------------------------------------------


def test_dsigma_columns_match_central_differences_of_the_engine():
    """At every point (two of them at 8 pi, with E as a third axis): move the axis value by +-h, +-2h in the arm
    file, recompute sigma with the engine at tol 1e-13 and difference it (fourth order, h = 1e-3 |p|)."""
    spec = _spec(axes={"length": {"values": [0.8, 1.1]}, "payload_mass": {"values": [0.1, 0.3]},
                       "youngs_modulus": {"values": [6.5e10]}, "omega_over_pi": {"values": [4.0, 8.0]}})
    sw = resolve_sweep("s", spec)
    pts = sweep_points(sw)
    pts = pts[(pts["omega_over_pi"] == 4.0) | (pts["length"] == 1.1)]  # 6 points
    ev = compute_points(sw, pts)["evaluate"]
    assert ev["gradient_simple"].all() and (ev["gradient_reason"] == "").all()
    assert (ev["gradient_error"] < 1e-5).all()
    base = read_yaml(ARM)
    checked = 0
    for r in ev.to_dict("records"):
        data = copy.deepcopy(base)
        data["parameters"].update(length=r["length"], payload_mass=r["payload_mass"],
                                  youngs_modulus=r["youngs_modulus"])
        assert abs(_sigma(data, r["omega"], REF) - r["decay_rate"]) < 1e-7
        for col in ("length", "payload_mass", "youngs_modulus"):
            h = 1e-3 * abs(r[col])
            f = {}
            for k in (-2, -1, 1, 2):
                d = copy.deepcopy(data)
                d["parameters"][col] = r[col] + k * h
                f[k] = _sigma(d, r["omega"], REF)
            fd = (f[-2] - 8 * f[-1] + 8 * f[1] - f[2]) / (12 * h)
            got = r[f"dsigma_d{col}"]
            assert abs(got - fd) <= 1e-5 * abs(fd), (col, got, fd)
            # the |rho|max derivative is the same derivative, by the chain rule
            T = 2 * math.pi / r["omega"]
            assert r[f"drho_max_d{col}"] == pytest.approx(got * r["rho_max"] * T, rel=1e-8)
            checked += 1
    assert checked == 18


def test_a_chain_axis_gets_its_column():
    """A chain's key path: its column name and a derivative that matches a central difference."""
    arm = str(ROOT / "config" / "arms" / "rr_rigid_flexible.yaml")
    gains = {"kp1": 5.0, "kp2": 3.0, "kd1": 1.0, "kd2": 0.5}
    s = {"arm": arm, "axes": {"chain[1].body.length": {"values": [0.5]}}, "omega_over_pi": 1.0,
         "engine": {"tol": 1e-8}, "efforts": {"enabled": False},
         "analyses": {"evaluate": {"gains": gains, "gradients": True}}}
    sw = resolve_sweep("c", s)
    r = compute_points(sw, sweep_points(sw))["evaluate"].iloc[0]
    assert "dsigma_dchain_1_body_length" in r.index
    data = read_yaml(arm)
    h = 1e-3 * 0.5
    f = {}
    for k in (-2, -1, 1, 2):
        d = copy.deepcopy(data)
        d["chain"][1]["body"]["length"] = 0.5 + k * h
        f[k] = _sigma(d, math.pi, gains)
    fd = (f[-2] - 8 * f[-1] + 8 * f[1] - f[2]) / (12 * h)
    assert r["gradient_simple"] and r["gradient_reason"] == ""
    assert abs(r["dsigma_dchain_1_body_length"] - fd) <= 1e-5 * abs(fd)


def test_gradients_are_opt_in_and_only_for_parameter_axes():
    s = _spec()
    s["analyses"]["evaluate"]["gradients"] = False
    sw = resolve_sweep("s", s)
    ev = compute_points(sw, sweep_points(sw).iloc[:1])["evaluate"]
    assert not [c for c in ev.columns if c.startswith(("dsigma", "drho", "gradient"))]
    sw = resolve_sweep("s", _spec())
    ev = compute_points(sw, sweep_points(sw).iloc[:1])["evaluate"]
    assert [c for c in ev.columns if c.startswith("dsigma")] == ["dsigma_dlength", "dsigma_dpayload_mass"]


def test_a_row_without_a_gradient_says_why():
    """An unconverged design has no designed gains: null gradient columns and the reason, never silent."""
    small = {"kp1": [0.5, 2.0], "kd1": [0.1, 0.5]}
    s = _spec(axes={"length": {"values": [0.9]}, "omega_over_pi": {"values": [4.0]}}, target={"decay_rate": -3.0},
              analyses={"design": {"box": small, "reference": {"kp1": 1.0, "kd1": 0.3}, "max_iter": 15,
                                   "gradients": True}})
    sw = resolve_sweep("s", s)
    d = compute_points(sw, sweep_points(sw))["design"]
    assert not d["converged"].iloc[0]
    assert np.isnan(d["dsigma_dlength"].iloc[0]) and np.isnan(d["gradient_error"].iloc[0])
    assert not d["gradient_simple"].iloc[0]
    assert d["gradient_reason"].iloc[0] == "no designed gains: the design did not converge"


def test_the_store_keeps_gradient_rows_bit_identical(tmp_path):
    """Gradients on one analysis only (design off, evaluate on): the stored rows equal fresh ones and each
    analysis has its own columns."""
    s = _spec(axes={"length": {"values": [0.9]}, "payload_mass": {"values": [0.0, 0.2]},
                    "omega_over_pi": {"values": [4.0]}}, target={"decay_rate": -3.0})
    s["analyses"]["design"] = {"reference": dict(REF), "box": copy.deepcopy(BOX)}
    sw = resolve_sweep("s", s)
    first = compute_block(sw, sweep_points(sw)["point_id"], store=tmp_path)
    assert first["_computed"] == 2
    s["axes"]["payload_mass"]["values"] = [0.0, 0.2, 0.4]
    sw2 = resolve_sweep("s", s)
    second = compute_block(sw2, sweep_points(sw2)["point_id"], store=tmp_path)
    assert second["_computed"] == 1
    fresh = compute_block(sw2, sweep_points(sw2)["point_id"], store=None)
    for an in ("design", "evaluate"):
        pd.testing.assert_frame_equal(second[an], fresh[an], check_exact=True)
    assert "gradient_simple" not in second["design"].columns
    assert second["evaluate"]["gradient_simple"].dtype == bool
    # payload 0: the one-sided stencil of the engine's derivative
    assert np.isfinite(second["evaluate"]["dsigma_dpayload_mass"]).all()


# -- bad input --------------------------------------------------------------------------------------------


def test_gradients_must_be_a_boolean():
    s = _spec()
    s["analyses"]["evaluate"]["gradients"] = "yes"
    assert "cfg.yaml: sweeps.s.analyses.evaluate.gradients: expected true or false; got 'yes'" in _err(s)


def test_config_schema_rejects_a_non_boolean_gradients_key():
    from flexstudy.config import check_config

    s = _spec()
    s["analyses"]["evaluate"]["gradients"] = 1
    with pytest.raises(ConfigError, match=r"sweeps\.s\.analyses\.evaluate\.gradients"):
        check_config({"sweeps": {"s": s}}, source="cfg.yaml", root=ROOT)


def _sampled(**sens):
    s = _spec(axes={"length": {"range": [0.8, 1.0]}, "payload_mass": {"range": [0.0, 0.2]}}, omega_over_pi=4.0,
              points={"sample": "saltelli", "n": 4, "seed": 1})
    s["sensitivity"] = {"analysis": "evaluate", "outputs": ["rho_max", "decay_rate"], "dgsm": True, **sens}
    return s


def test_dgsm_needs_its_gradients_and_fixed_gains():
    resolve_sweep("s", _sampled())
    s = _sampled()
    s["analyses"]["evaluate"]["gradients"] = False
    assert ("cfg.yaml: sweeps.s.sensitivity.dgsm: DGSM needs the gradients of its analysis; set "
            "`sweeps.s.analyses.evaluate.gradients: true`") in _err(s)
    s = _sampled(dgsm="on")
    assert "cfg.yaml: sweeps.s.sensitivity.dgsm: expected true or false; got 'on'" in _err(s)
    s = _sampled(outputs=["rho_max", "rho_min"])
    assert "sweeps.s.sensitivity.dgsm: DGSM is defined for the outputs ['decay_rate', 'rho_max'] (their " \
           "derivatives are columns); got ['rho_min']" in _err(s)
    s = _sampled(analysis="design")
    s["analyses"]["design"] = {"reference": dict(REF), "box": copy.deepcopy(BOX), "gradients": True}
    s["target"] = {"decay_rate": -3.0}
    assert "sweeps.s.sensitivity.dgsm: DGSM needs `sensitivity.analysis: evaluate`" in _err(s)
    s = _sampled()
    s["axes"]["omega_over_pi"] = {"range": [3.0, 5.0]}
    del s["omega_over_pi"]
    assert "sweeps.s.sensitivity.dgsm: every sampled axis needs a derivative column" in _err(s)


# -- DGSM -------------------------------------------------------------------------------------------------


def _saltelli(bounds, n, seed=1):
    from SALib.sample import sobol as sample

    prob = {"num_vars": len(bounds), "names": [f"x{i + 1}" for i in range(len(bounds))], "bounds": bounds}
    X = sample.sample(prob, n, calc_second_order=False, seed=seed)
    df = pd.DataFrame(X, columns=prob["names"])
    df.insert(0, "sample_index", np.arange(len(X)))
    return prob, X, df


def test_dgsm_of_a_linear_function_is_exact():
    """f = sum c_i x_i: df/dx_i = c_i, so nu_i = c_i^2 exactly; S_Ti = c_i^2 (b_i - a_i)^2 / (12 Var f), so the
    bound is 12 / pi^2 S_Ti (up to the sample's variance); a log axis bounds through u = ln(x/a) / ln(b/a)."""
    c = np.array([2.0, -0.5, 3.0])
    bounds = [[0.0, 1.0], [-2.0, 2.0], [1.0, 1.5]]
    prob, X, df = _saltelli(bounds, 1024)
    df["y"] = X @ c
    for i in range(3):
        df[f"dy_dx{i + 1}"] = c[i]
    deriv = {"y": {f"x{i + 1}": f"dy_dx{i + 1}" for i in range(3)}}
    t = dgsm_indices(df, prob, deriv).set_index("parameter")
    np.testing.assert_allclose(t["dgsm_nu"], c ** 2, rtol=1e-15)
    w = np.array([b - a for a, b in bounds])
    d = len(c)
    ab = (np.arange(len(df)) % (d + 2) == 0) | (np.arange(len(df)) % (d + 2) == d + 1)
    np.testing.assert_allclose(t["dgsm_bound"], c ** 2 * w ** 2 / (math.pi ** 2 * np.var(df["y"].to_numpy()[ab])),
                               rtol=1e-12)
    st = c ** 2 * w ** 2 / np.sum(c ** 2 * w ** 2)
    np.testing.assert_allclose(t["dgsm_bound"], 12 / math.pi ** 2 * st, rtol=0.02)
    assert (t["dgsm_rows"] == len(df)).all()
    # a log axis: x3 = a (b/a)^u; df/du = c3 x3 ln(b/a)
    t = dgsm_indices(df, prob, deriv, {"x3": "log"}).set_index("parameter")
    du = c[2] * df["x3"].to_numpy() * math.log(1.5)
    assert t.loc["x3", "dgsm_nu"] == pytest.approx(c[2] ** 2, rel=1e-15)
    var = np.var(df["y"].to_numpy()[ab])
    assert t.loc["x3", "dgsm_bound"] == pytest.approx(np.mean(du ** 2) / (math.pi ** 2 * var), rel=1e-12)


def test_dgsm_of_the_ishigami_function():
    """Ishigami (a = 7, b = 0.1) on [-pi, pi]^3: nu_1 = (1 + 2 b pi^4/5 + b^2 pi^8/9)/2, nu_2 = a^2/2,
    nu_3 = 8 b^2 pi^6/7 (E[x^2k] = pi^2k/(2k + 1)); each bound 4 nu_i / Var f lies above the analytic S_Ti."""
    a, b = 7.0, 0.1
    prob, X, df = _saltelli([[-math.pi, math.pi]] * 3, 4096)
    x1, x2, x3 = X.T
    df["y"] = np.sin(x1) + a * np.sin(x2) ** 2 + b * x3 ** 4 * np.sin(x1)
    df["d1"] = np.cos(x1) * (1 + b * x3 ** 4)
    df["d2"] = 2 * a * np.sin(x2) * np.cos(x2)
    df["d3"] = 4 * b * x3 ** 3 * np.sin(x1)
    t = dgsm_indices(df, prob, {"y": {"x1": "d1", "x2": "d2", "x3": "d3"}}).set_index("parameter")
    pi = math.pi
    nu = [0.5 * (1 + 2 * b * pi ** 4 / 5 + b ** 2 * pi ** 8 / 9), a ** 2 / 2, 8 * b ** 2 * pi ** 6 / 7]
    np.testing.assert_allclose(t["dgsm_nu"], nu, rtol=0.01)
    var = a ** 2 / 8 + b * pi ** 4 / 5 + b ** 2 * pi ** 8 / 18 + 0.5
    np.testing.assert_allclose(t["dgsm_bound"], 4 * np.array(nu) / var, rtol=0.02)
    assert (t["dgsm_bound"].to_numpy() >= np.array([0.5576, 0.4424, 0.2437])).all()


def test_dgsm_rejects_rows_without_a_gradient():
    prob, X, df = _saltelli([[0.0, 1.0]] * 2, 8)
    df["y"] = X.sum(axis=1)
    df["g"] = 1.0
    df.loc[3, "g"] = np.nan
    with pytest.raises(ConfigError, match="column 'g' holds 1 null or non-finite value"):
        dgsm_indices(df, prob, {"y": {"x1": "g", "x2": "g"}})


@pytest.fixture(scope="module")
def example_c():
    """Sweep (c) of config/sweeps.yaml with N = 32 (224 arms) instead of 256."""
    cfg = yaml.safe_load((ROOT / "config" / "sweeps.yaml").read_text())["sweeps"]["single_link_10pi_sensitivity"]
    cfg["points"]["n"] = 32
    sw = resolve_sweep("c", cfg, source="config/sweeps.yaml", root=ROOT)
    ev = compute_points(sw, sweep_points(sw))["evaluate"]
    return sw, ev


def test_dgsm_bounds_the_total_indices_of_the_example(example_c):
    sw, ev = example_c
    assert sw.sensitivity["dgsm"] and (ev["gradient_reason"] == "").all()
    prob = salib_problem(sw)
    outs = sw.sensitivity["outputs"]
    tab = sobol_indices(ev, prob, outs, resamples=200, seed=sw.seed).merge(
        dgsm_indices(ev, prob, dgsm_derivatives(sw, outs), {a.column: a.scale for a in sw.sampled_axes}),
        on=["parameter", "output"])
    assert len(tab) == 2 * 5
    assert (tab["dgsm_bound"] >= tab["ST"] - tab["ST_conf"]).all(), tab
    # the derivative of sigma and of |rho|max give the same ranking
    r = tab.pivot(index="parameter", columns="output", values="dgsm_bound")
    assert list(r["rho_max"].sort_values().index) == list(r["decay_rate"].sort_values().index)


def test_the_dataset_reads_as_one_table_when_only_some_analyses_have_gradients(tmp_path):
    """pyarrow.dataset takes the first file's columns unless told otherwise: the reader unifies them."""
    from flexstudy.io import write_parquet
    from flexstudy.sweeps.dataset import read_dataset, read_files

    write_parquet(pd.DataFrame({"point_id": ["a", "b"], "x": [1.0, 2.0]}), tmp_path / "analysis=design" / "b.parquet")
    write_parquet(pd.DataFrame({"point_id": ["a", "b"], "x": [1.0, 2.0], "dsigma_dx": [0.5, 0.25],
                                "gradient_simple": [True, False]}), tmp_path / "analysis=fastest" / "b.parquet")
    for df in (read_dataset(tmp_path), read_files(tmp_path, sorted(tmp_path.glob("analysis=*/*.parquet")))):
        f = df[df["analysis"] == "fastest"]
        assert f["dsigma_dx"].tolist() == [0.5, 0.25] and f["gradient_simple"].tolist() == [True, False]
        assert df[df["analysis"] == "design"]["dsigma_dx"].isna().all()
