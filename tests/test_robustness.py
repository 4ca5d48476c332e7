"""Robustness of designed gains to sampled arm parameters (flexstudy.design.robustness) and its configuration checks."""

import copy
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import flexstudy
from flexstudy.models.arms import arm_from_dict, read_yaml
from flexstudy.config import check_config, resolve_study
from flexstudy.errors import ConfigError
from flexstudy.models.modes import modal_constants
from flexstudy.design.robustness import (engine_options, parameter_bounds, robust_design, robustness_case, robustness_samples, rho_on_arms,
                                  sample_parameters, sampled_arm)

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "tests" / "data" / "smoke.yaml"
OMEGA = 10 * math.pi
GAINS = {"kp1": 20.1903, "kd1": 5.4368}  # the printed 10 pi gains, only as a realistic gain set
SPEC = {"youngs_modulus": {"relative": 0.1}, "payload_mass": {"range": [0.0, 0.2]}, "drag": {"relative": 0.5}}


def test_nominal_sample_reproduces_nominal_rho_exactly(single_link_arm):
    arm = single_link_arm
    vals = sample_parameters(arm, SPEC, 40, seed=3)
    nominal = {k: arm.params[k] for k in SPEC}
    vals.loc[17, list(nominal)] = list(nominal.values())
    df = robustness_samples(arm, OMEGA, {"designed": GAINS}, vals, rho_d=0.4)
    ref = flexstudy.floquet(arm, OMEGA, {k: [v] for k, v in GAINS.items()}, **engine_options(None))
    # the engine evaluates the nominal arm through its cached gain-affine pieces and the sampled arms
    # through P(t), each with its own balancing: equal to round-off of the step products (measured
    # ~1e-14, five orders below the requested accuracy), with the same steps
    assert df.loc[17, "steps"] == ref.steps_used[0]
    assert abs(df.loc[17, "rho_max"] - ref.rho_max[0]) <= 1e-12
    # and a batch of only nominal arms gives one value, bit for bit, whatever the batch
    same = rho_on_arms(arm, OMEGA, pd.DataFrame([nominal] * 3), GAINS)["rho_max"][0]
    assert same[0] == same[1] == same[2] == df.loc[17, "rho_max"]


@pytest.mark.parametrize("changes", [{"youngs_modulus": 6.0e10}, {"payload_mass": 0.35}, {"drag": 0.2},
                                     {"density": 2500.0, "hub_inertia": 1e-4}, {"length": 0.8}])
def test_sampled_arm_equals_arm_built_from_its_file(single_link_arm, single_link_data, changes):
    """A sampled arm behaves as the arm file with those parameters (length: modal constants recomputed)."""
    data = copy.deepcopy(single_link_data)
    data["parameters"].update(changes)
    other = arm_from_dict(data, "edited copy")
    vals = pd.DataFrame([changes])
    got = rho_on_arms(single_link_arm, OMEGA, vals, GAINS)["rho_max"][0, 0]
    ref = flexstudy.floquet(other, OMEGA, {k: [v] for k, v in GAINS.items()}, **engine_options(None)).rho_max[0]
    assert got == pytest.approx(ref, rel=1e-12, abs=1e-13)
    nominal = flexstudy.floquet(single_link_arm, OMEGA, {k: [v] for k, v in GAINS.items()}).rho_max[0]
    assert abs(ref - nominal) > 1e-6  # the parameter does enter the model
    if "length" in changes:
        assert sampled_arm(single_link_arm, changes).modes.C == pytest.approx(modal_constants(0.8, 1, [1.875]).C)


def test_tr_sampled_arm_equals_arm_file(tr_arm, tr_data):
    data = copy.deepcopy(tr_data)
    data["parameters"].update({"drag_1": 0.05, "payload_mass": 0.004})
    g = {"kp1": 9.0838, "kp2": 0.1057, "kd1": 20.478, "kd2": 0.0026}
    got = rho_on_arms(tr_arm, math.pi, pd.DataFrame([{"drag_1": 0.05, "payload_mass": 0.004}]), g)["rho_max"][0, 0]
    ref = flexstudy.floquet(arm_from_dict(data, "copy"), math.pi, {k: [v] for k, v in g.items()},
                            **engine_options(None)).rho_max[0]
    assert got == pytest.approx(ref, rel=1e-12)


def test_samples_deterministic_and_within_their_distributions(single_link_arm):
    a = sample_parameters(single_link_arm, SPEC, 2000, seed=11)
    b = sample_parameters(single_link_arm, SPEC, 2000, seed=11)
    c = sample_parameters(single_link_arm, SPEC, 2000, seed=12)
    pd.testing.assert_frame_equal(a, b)
    assert not np.allclose(a["youngs_modulus"], c["youngs_modulus"])
    e = single_link_arm.params["youngs_modulus"]
    assert a["youngs_modulus"].between(0.9 * e, 1.1 * e).all()
    assert a["payload_mass"].between(0.0, 0.2).all()
    # uniform on [0, 0.2]: mean 0.1, sd 0.2/sqrt(12); 2000 samples -> standard error 1.3e-3
    assert abs(a["payload_mass"].mean() - 0.1) < 5 * 0.2 / math.sqrt(12 * 2000)
    normal = sample_parameters(single_link_arm, {"drag": {"relative": 0.8, "distribution": "normal"}}, 4000, seed=1)
    assert (normal["drag"] >= 0).all()  # truncated to the parameter's domain (drag >= 0)
    assert parameter_bounds(single_link_arm, "drag") == (0.0, False)
    assert parameter_bounds(single_link_arm, "youngs_modulus") == (0.0, True)


def test_robust_design_meets_target_on_its_design_arms(single_link_arm):
    arm = single_link_arm
    spec = {"payload_mass": {"range": [0.05, 0.15]}}
    dvals = sample_parameters(arm, spec, 6, seed=5, stream=1)
    res = robust_design(arm, OMEGA, GAINS, dvals, rho_d=0.4, tol=1e-6)
    assert res["converged"]
    worst = rho_on_arms(arm, OMEGA, dvals, res["gains"])["rho_max"].max()
    assert worst == pytest.approx(0.4, abs=1e-6)


def test_robustness_case_tables(single_link_arm):
    spec = {"samples": 30, "seed": 1, "parameters": {"payload_mass": {"range": [0.05, 0.15]}}, "robust": True,
            "design_samples": 4, "sweep": {"parameter": "payload_mass", "range": [0.0, 1.0], "points": 6}}
    out = robustness_case(single_link_arm, OMEGA, 0.4, spec, GAINS, paper=GAINS)
    s = out["summary"].set_index("controller")
    assert list(s.index) == ["designed", "robust"]
    d = out["samples"]
    assert len(d) == 60 and set(d["controller"]) == {"designed", "robust"}
    for ctl in s.index:
        rho = d.loc[d["controller"] == ctl, "rho_max"].to_numpy()
        assert s.loc[ctl, "p_meets_target"] == pytest.approx(np.mean(rho <= 0.4 + 1e-6))
        assert s.loc[ctl, "rho_max_worst"] == rho.max()
        assert s.loc[ctl, "rho_max_q05"] <= s.loc[ctl, "rho_max_q50"] <= s.loc[ctl, "rho_max_q95"]
    lim = out["limits"].set_index("controller")
    # the ends of the interval where rho_d is met: |rho|max crosses rho_d + tol there (just inside / outside)
    gains = {"designed": GAINS, "robust": out["robust"]["gains"], "paper": GAINS}
    checked = 0
    for ctl, r in lim.iterrows():
        for key, sign in (("target_met_high", 1), ("target_met_low", -1)):
            v = r[key]
            if v is None or not np.isfinite(v) or v == r["nominal"]:
                continue
            rho = rho_on_arms(single_link_arm, OMEGA, pd.DataFrame({"payload_mass": [v - sign * 1e-4, v + sign * 1e-4]}),
                              gains[ctl])["rho_max"][0]
            assert rho[0] < 0.4 + 1e-6 < rho[1]
            checked += 1
    assert checked >= 2


# -- configuration: unknown names and bad ranges are rejected before any job, naming the key -------------
BAD = [
    ("unknown_param", {"parameters": {"youngs_modulos": {"relative": 0.1}}},
     ["cases.2pi.robustness.parameters.youngs_modulos", "numeric parameter", "'youngs_modulos'"]),
    ("range_reversed", {"parameters": {"payload_mass": {"range": [0.2, 0.1]}}},
     ["cases.2pi.robustness.parameters.payload_mass.range", "low < high", "[0.2, 0.1]"]),
    ("range_negative", {"parameters": {"payload_mass": {"range": [-0.1, 0.1]}}},
     ["cases.2pi.robustness.parameters.payload_mass.range", ">= 0", "[-0.1, 0.1]"]),
    ("range_zero_modulus", {"parameters": {"youngs_modulus": {"range": [0.0, 1.0e11]}}},
     ["cases.2pi.robustness.parameters.youngs_modulus.range", "> 0", "[0.0, 100000000000.0]"]),
    ("relative_too_wide", {"parameters": {"youngs_modulus": {"relative": 1.5}}},
     ["cases.2pi.robustness.parameters.youngs_modulus.relative", "nominal * (1 - relative)", "1.5"]),
    ("normal_with_range", {"parameters": {"drag": {"range": [0.0, 0.1], "distribution": "normal"}}},
     ["cases.2pi.robustness.parameters.drag.range", "normal", "relative"]),
    ("unknown_key", {"parameters": {"drag": {"relative": 0.1}}, "sampels": 10},
     ["cases.2pi.robustness", "unknown key", "sampels"]),
    ("bad_distribution", {"parameters": {"drag": {"relative": 0.1, "distribution": "cauchy"}}},
     ["robustness.parameters.drag.distribution", "expected one of", "cauchy"]),
    ("sweep_unknown", {"parameters": {"drag": {"relative": 0.1}}, "sweep": {"parameter": "mass", "range": [0, 1]}},
     ["cases.2pi.robustness.sweep.parameter", "'mass'"]),
    ("samples_zero", {"parameters": {"drag": {"relative": 0.1}}, "samples": 0},
     ["cases.2pi.robustness.samples", ">= 1", "0"]),
]


def _config(tmp_path, robustness):
    cfg = read_yaml(SMOKE)
    st = cfg["studies"]["single_link"]
    st.pop("robustness", None)
    st["cases"]["2pi"]["robustness"] = robustness
    for s in cfg["studies"].values():
        s["arm"] = str(ROOT / s["arm"])
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


@pytest.mark.parametrize("case", BAD, ids=[b[0] for b in BAD])
def test_check_config_rejects_bad_robustness(tmp_path, case):
    _, block, needles = case
    path = _config(tmp_path, block)
    with pytest.raises(ConfigError) as exc:
        check_config(read_yaml(path), source=str(path), root=ROOT)
    msg = str(exc.value)
    assert "config.yaml" in msg
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"


def test_workflow_rejects_bad_robustness_before_any_job(tmp_path):
    path = _config(tmp_path, BAD[0][1])
    work = tmp_path / "work"
    work.mkdir()
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run([str(Path(sys.executable).with_name("snakemake")), "-s", str(ROOT / "Snakefile"), "-d", str(work),
                           "--configfile", str(path), "-j1"], capture_output=True, text=True, timeout=120, env=env)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "invalid configuration" in out and "youngs_modulos" in out
    assert not (work / "results").exists()


def test_case_block_updates_study_block():
    study = {"robustness": {"samples": 50, "parameters": {"drag": {"relative": 0.5}}},
             "cases": {"a": {"omega": 1.0, "rho_d": 0.3, "robustness": {"robust": True}}, "b": {"omega": 2.0, "rho_d": 0.3}}}
    a, b = resolve_study(study, "a")["robustness"], resolve_study(study, "b")["robustness"]
    assert a["samples"] == b["samples"] == 50 and a["robust"] and not b["robust"]
    assert a["parameters"] == {"drag": {"distribution": "uniform", "relative": 0.5}}


def test_case_block_inherits_after_the_workflows_validation():
    """Snakemake's validation fills schema defaults in; a case block must still inherit the study's values."""
    from snakemake.utils import validate

    cfg = read_yaml(ROOT / "config" / "config.yaml")
    validate(cfg, str(ROOT / "workflow" / "schemas" / "config.schema.json"))
    for sid, st in cfg["studies"].items():
        for cid in st["cases"]:
            r = resolve_study(st, cid)["robustness"]
            if r is not None and "robustness" in st:
                assert r["samples"] == st["robustness"]["samples"] and r["seed"] == st["robustness"]["seed"]


def test_sampled_arm_recomputes_loaded_shapes():
    """A sampled arm with loaded mode shapes equals the arm read from a file with the sampled values
    (the loaded roots depend on the length and the payload, not only on the nominal arm)."""
    import copy

    from flexstudy.models.arms import arm_from_dict, read_yaml
    from flexstudy.design.robustness import sampled_arm

    d = read_yaml("config/arms/single_link.yaml")
    d["modes"] = {"count": 2, "shape": "loaded"}
    arm = arm_from_dict(d)
    for values in ({"length": 0.8}, {"payload_mass": 0.3}, {"length": 1.0, "density": 2500.0}):
        ref = copy.deepcopy(d)
        ref["parameters"].update(values)
        want = arm_from_dict(ref)
        got = sampled_arm(arm, values)
        np.testing.assert_array_equal(got.modes.beta_l, want.modes.beta_l)
        np.testing.assert_array_equal(got.modes.m, want.modes.m)
        np.testing.assert_array_equal(got.modes.k_star, want.modes.k_star)


def test_clopper_pearson_upper_bound():
    """0 of 1000 at 95 %: 1 - 0.05^(1/1000) = 2.99e-3; for k > 0 the bound is where the binomial cdf is 5 %."""
    from scipy.stats import binom

    from flexstudy.design.robustness import clopper_pearson_upper

    assert clopper_pearson_upper(0, 1000) == pytest.approx(1 - 0.05 ** (1 / 1000), rel=1e-12)
    assert clopper_pearson_upper(0, 1000) <= 3.0e-3
    for k, n in ((1, 1000), (7, 200), (50, 60)):
        pu = clopper_pearson_upper(k, n)
        assert binom.cdf(k, n, pu) == pytest.approx(0.05, rel=1e-9)
    assert clopper_pearson_upper(5, 5) == 1.0


def test_worst_case_by_gradient_ascent_beats_the_samples_and_a_grid(single_link_arm):
    """Single-link 10 pi, gains (20, 6), E +-10 % and payload 0..0.2 kg: the ascent from the worst samples is
    never below the worst sample and reaches the largest |rho|max of a 15 x 15 grid of the box (a corner)."""
    from flexstudy.design.robustness import (rho_on_arms, robustness_samples, sample_parameters, uncertainty_box,
                                             worst_case)

    w = 10 * math.pi
    spec = {"youngs_modulus": {"relative": 0.1}, "payload_mass": {"range": [0.0, 0.2]}}
    vals = sample_parameters(single_link_arm, spec, 100, seed=1)
    g = {"kp1": 20.0, "kd1": 6.0}
    rho = robustness_samples(single_link_arm, w, {"d": g}, vals, 0.5)["rho_max"].to_numpy()
    r = worst_case(single_link_arm, w, g, spec, vals, rho)
    assert r["rho_max_worst"] >= rho.max()
    box = uncertainty_box(single_link_arm, spec)
    E, m = np.meshgrid(np.linspace(*box["youngs_modulus"], 15), np.linspace(*box["payload_mass"], 15))
    grid = pd.DataFrame({"sample": np.arange(E.size), "youngs_modulus": E.ravel(), "payload_mass": m.ravel()})
    gr = rho_on_arms(single_link_arm, w, grid, {"kp1": np.array([20.0]), "kd1": np.array([6.0])})["rho_max"]
    assert r["rho_max_worst"] >= gr.max() - 1e-7
    assert sorted(r["at_bound"]) == ["payload_mass", "youngs_modulus"]


def test_robustness_case_marks_the_worst_case(single_link_arm):
    spec = {"samples": 20, "seed": 1, "parameters": {"payload_mass": {"range": [0.05, 0.15]}}, "robust": False,
            "design_samples": 4, "worst_case_starts": 2}
    out = robustness_case(single_link_arm, OMEGA, 0.4, spec, GAINS)
    s = out["summary"].set_index("controller")
    assert s.loc["designed", "rho_max_worst_case"] >= s.loc["designed", "rho_max_worst"]
    assert 0.05 <= s.loc["designed", "worst_case_payload_mass"] <= 0.15
    assert 0 <= s.loc["designed", "p_unstable_upper95"] <= 1
