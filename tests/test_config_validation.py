"""Bad input is rejected before any job runs, with a message naming the file, the key, the expected
and the actual value, and nothing is written under results/."""

import copy
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from flexstudy.models.arms import load_arm, read_yaml
from flexstudy.config import check_config
from flexstudy.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "tests" / "data" / "smoke.yaml"
SL_ARM = ROOT / "config" / "arms" / "single_link.yaml"
TR_ARM = ROOT / "config" / "arms" / "tr_manipulator.yaml"


def _set(d, path, value):
    for k in path[:-1]:
        d = d[k]
    if value is _DELETE:
        del d[path[-1]]
    else:
        d[path[-1]] = value


_DELETE = object()

# (id, which file, key path, new value, substrings the message must contain)
CASES = [
    ("string_number", "sl_arm", ["parameters", "length"], "0.9", ["parameters.length", "expected number", "'0.9'"]),
    ("missing_key", "sl_arm", ["parameters", "density"], _DELETE, ["parameters", "missing required key", "density"]),
    ("unknown_key", "sl_arm", ["parameters", "lenght"], 0.9, ["parameters", "unknown key", "lenght"]),
    ("zero_length", "sl_arm", ["parameters", "length"], 0.0, ["parameters.length", "> 0", "got 0.0"]),
    ("negative_modulus", "sl_arm", ["parameters", "youngs_modulus"], -7.0e10, ["parameters.youngs_modulus", "> 0", "-70000000000.0"]),
    ("zero_inertia", "sl_arm", ["parameters", "hub_inertia"], 0, ["parameters.hub_inertia", "> 0", "got 0"]),
    ("nan_density", "sl_arm", ["parameters", "density"], math.nan, ["parameters.density", "finite number", "nan"]),
    ("inf_area", "sl_arm", ["parameters", "area"], math.inf, ["parameters.area", "finite number", "inf"]),
    ("motion_not_list", "sl_arm", ["motion"], {"offset": 0.0, "amplitude": 1.0, "waveform": "sin"}, ["motion", "expected array"]),
    ("unknown_model", "sl_arm", ["model"], "triple_link", ["model", "expected one of", "triple_link"]),
    ("bad_waveform", "sl_arm", ["motion", 0, "waveform"], "tan", ["motion[0].waveform", "expected one of", "tan"]),
    ("beta_count", "sl_arm", ["modes", "beta_l"], [1.875, 4.694], ["modes.beta_l", "expected 1 value", "got 2"]),
    ("tr_two_modes", "tr_arm", ["modes", "count"], 2, ["modes.count", "1", "2"]),
    ("rho_d_above_one", "config", ["studies", "single_link", "cases", "2pi", "rho_d"], 1.2, ["studies.single_link.cases.2pi.rho_d", "< 1", "1.2"]),
    ("rho_d_zero", "config", ["studies", "single_link", "cases", "2pi", "rho_d"], 0.0, ["studies.single_link.cases.2pi.rho_d", "> 0", "0.0"]),
    ("fastest_box_reversed", "config", ["studies", "single_link", "fastest_decay"],
     {"box": {"kp1": [1000.0, 0.5], "kd1": [0.1, 100.0]}},
     ["studies.single_link.fastest_decay.box.kp1", "0 < low < high", "[1000.0, 0.5]"]),
    ("fastest_box_missing_gain", "config", ["studies", "single_link", "fastest_decay"], {"box": {"kp1": [0.5, 1000.0]}},
     ["studies.single_link.fastest_decay.box", "enough properties"]),
    ("fastest_negative_torque", "config", ["studies", "single_link", "fastest_decay"],
     {"box": {"kp1": [0.5, 1000.0], "kd1": [0.1, 100.0]}, "torque_limit": -5.0},
     ["studies.single_link.fastest_decay.torque_limit", "> 0", "-5.0"]),
    ("fastest_no_box", "config", ["studies", "single_link", "fastest_decay"], {"starts": 2},
     ["studies.single_link.fastest_decay", "missing required key", "box"]),
    ("fastest_polish_zero_evaluations", "config", ["studies", "single_link", "fastest_decay"],
     {"box": {"kp1": [0.5, 1000.0], "kd1": [0.1, 100.0]}, "polish": {"evaluations": 0}},
     ["studies.single_link.fastest_decay.polish.evaluations", "10", "0"]),
    ("fastest_polish_unknown_key", "config", ["studies", "single_link", "fastest_decay"],
     {"box": {"kp1": [0.5, 1000.0], "kd1": [0.1, 100.0]}, "polish": {"budget": 100}},
     ["studies.single_link.fastest_decay.polish", "budget"]),
    ("fastest_polish_negative_refine", "config", ["studies", "single_link", "fastest_decay"],
     {"box": {"kp1": [0.5, 1000.0], "kd1": [0.1, 100.0]}, "polish": {"refine": -0.01}},
     ["studies.single_link.fastest_decay.polish.refine", "0", "-0.01"]),
    ("fastest_polish_negative_hops", "config", ["studies", "single_link", "fastest_decay"],
     {"box": {"kp1": [0.5, 1000.0], "kd1": [0.1, 100.0]}, "polish": {"refine": 0.01, "hops": -1}},
     ["studies.single_link.fastest_decay.polish.hops", "0", "-1"]),
    ("fastest_polish_hops_without_refine", "config", ["studies", "single_link", "fastest_decay"],
     {"box": {"kp1": [0.5, 1000.0], "kd1": [0.1, 100.0]}, "polish": {"hops": 8}},
     ["studies.single_link.fastest_decay.polish.hops", "refine", "8"]),
    ("levels_decreasing", "config", ["studies", "single_link", "taguchi", "levels", "kp1"], [5.0, 1.0, 25.0], ["levels.kp1", "three increasing numbers", "[5.0, 1.0, 25.0]"]),
    ("levels_two", "config", ["studies", "single_link", "taguchi", "levels", "kd1"], [0.5, 7.0], ["levels.kd1", "at least 3", "got 2"]),
    ("levels_missing_gain", "config", ["studies", "single_link", "taguchi", "levels", "kd1"], _DELETE, ["levels", "one entry per gain", "kd1"]),
    ("case_id_slash", "config", ["studies", "single_link", "cases", "2/pi"], {"omega_over_pi": 2, "rho_d": 0.3}, ["studies.single_link.cases", "^[a-z0-9_]+$", "2/pi"]),
    ("study_id_upper", "config", ["studies", "Single"], {"arm": "config/arms/single_link.yaml", "cases": {"a": {"omega": 1.0, "rho_d": 0.3}}}, ["studies", "^[a-z0-9_]+$", "Single"]),
    ("omega_string", "config", ["studies", "single_link", "cases", "2pi", "omega_over_pi"], "2", ["omega_over_pi", "expected number", "'2'"]),
    ("omega_negative", "config", ["studies", "single_link", "cases", "2pi", "omega_over_pi"], -2, ["omega_over_pi", "> 0", "-2"]),
    ("iterations_zero", "config", ["studies", "single_link", "taguchi", "iterations"], 0, ["taguchi.iterations", "> 0", "got 0"]),
    ("case_typo", "config", ["studies", "single_link", "cases", "2pi", "rho_target"], 0.3, ["cases.2pi", "unknown key", "rho_target"]),
    ("arm_missing_key", "config", ["studies", "single_link", "arm"], _DELETE, ["studies.single_link", "missing required key", "arm"]),
    ("arm_file_absent", "config", ["studies", "single_link", "arm"], "config/arms/nonexistent.yaml", ["studies.single_link.arm", "existing arm file", "nonexistent.yaml"]),
    ("cases_not_mapping", "config", ["studies", "single_link", "cases"], [{"omega": 1.0, "rho_d": 0.3}], ["studies.single_link.cases", "expected object"]),
    ("figure_unknown_case", "config", ["studies", "single_link", "figures", "smoke_sl_tip", "cases"], ["4pi"], ["figures.smoke_sl_tip", "expected a case", "'4pi'"]),
]


def _write_inputs(tmp_path, which, path, value, mutate=True):
    """Write a config and arm files with one mutation (none: ``mutate=False``) into tmp_path; return
    the config path."""
    cfg = read_yaml(SMOKE)
    arms = {"sl_arm": read_yaml(SL_ARM), "tr_arm": read_yaml(TR_ARM)}
    target = cfg if which == "config" else arms[which]
    if mutate:
        _set(target, path, value if value is _DELETE else copy.deepcopy(value))
    (tmp_path / "arms").mkdir(exist_ok=True)
    for key, fname in (("sl_arm", "single_link.yaml"), ("tr_arm", "tr_manipulator.yaml")):
        (tmp_path / "arms" / fname).write_text(yaml.safe_dump(arms[key], sort_keys=False))
    for sid, arm in (("single_link", "single_link.yaml"), ("tr_manipulator", "tr_manipulator.yaml")):
        st = cfg["studies"].get(sid)
        if isinstance(st, dict) and st.get("arm", "").startswith("config/arms/") and "nonexistent" not in st["arm"]:
            st["arm"] = str(tmp_path / "arms" / arm)
    cfgfile = tmp_path / "config.yaml"
    cfgfile.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return cfgfile


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_check_config_rejects(tmp_path, case):
    _, which, path, value, needles = case
    cfgfile = _write_inputs(tmp_path, which, path, value)
    with pytest.raises(ConfigError) as exc:
        check_config(read_yaml(cfgfile), source=str(cfgfile), root=ROOT)
    msg = str(exc.value)
    expected_file = "config.yaml" if which == "config" else ("single_link.yaml" if which == "sl_arm" else "tr_manipulator.yaml")
    assert expected_file in msg
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"


def test_valid_smoke_config_passes():
    arms = check_config(read_yaml(SMOKE), source=str(SMOKE), root=ROOT)
    assert set(arms) == {"single_link", "tr_manipulator"}


# -- modal input: rejected when the arm file is loaded, before any work ----------------------------

# (id, modes block, substrings the message must contain after "<file>: ")
MODAL_CASES = [
    ("repeated", {"count": 2, "beta_l": [1.875, 1.875]},
     ["modes.beta_l: expected distinct values", "[0] = 1.875 and [1] = 1.875"]),
    ("non_positive", {"count": 2, "beta_l": [1.875, -4.694]}, ["modes.beta_l[1]: expected a number > 0; got -4.694"]),
    ("nan", {"count": 2, "beta_l": [1.875, math.nan]}, ["modes.beta_l[1]: expected a finite number; got nan"]),
    ("dependent", {"count": 2, "beta_l": [1.875, 1.87501]},
     ["modes.beta_l: expected values whose modal mass matrix", "positive definite", "[1.875, 1.87501]"]),
    ("off_root", {"count": 2, "beta_l": [1.875, 4.0], "check_roots": True},
     ["modes.beta_l: expected roots of cos(b) cosh(b) = -1", "[1] = 4.0 (nearest root 4.694091133)"]),
    ("check_roots_not_boolean", {"count": 1, "check_roots": "yes"}, ["modes.check_roots: expected boolean", "'yes'"]),
]


def _arm_file(tmp_path, modes):
    arm = read_yaml(SL_ARM)
    arm["modes"] = copy.deepcopy(modes)
    path = tmp_path / "single_link.yaml"
    path.write_text(yaml.safe_dump(arm, sort_keys=False))
    return path


@pytest.mark.parametrize("case", MODAL_CASES, ids=[c[0] for c in MODAL_CASES])
def test_load_arm_rejects_bad_modal_input(tmp_path, case):
    _, modes, needles = case
    path = _arm_file(tmp_path, modes)
    with pytest.raises(ConfigError) as exc:
        load_arm(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: "), msg
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"


@pytest.mark.parametrize("modes", [{"count": 2, "beta_l": [1.8751, 4.6941], "check_roots": True},
                                   {"count": 2, "beta_l": [1.875, 4.0]},  # check_roots is false by default
                                   {"count": 2, "check_roots": True}])  # exact roots
def test_load_arm_accepts_good_modal_input(tmp_path, modes):
    arm = load_arm(_arm_file(tmp_path, modes))
    assert arm.n_modes == 2


def test_check_config_rejects_repeated_beta_l_before_any_job(tmp_path):
    # check_config is what workflow/rules/common.smk calls before the DAG is built
    cfgfile = _write_inputs(tmp_path, "sl_arm", ["modes"], {"count": 2, "beta_l": [1.875, 1.875]})
    with pytest.raises(ConfigError) as exc:
        check_config(read_yaml(cfgfile), source=str(cfgfile), root=ROOT)
    msg = str(exc.value)
    assert msg.startswith(f"{tmp_path / 'arms' / 'single_link.yaml'}: modes.beta_l: expected distinct values"), msg
    assert "[0] = 1.875 and [1] = 1.875" in msg


@pytest.mark.parametrize("path", sorted((ROOT / "config" / "arms").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_arm_file_of_the_repository_loads(path):
    # the papers' files pin the printed beta_1 l = 1.875 (not the exact root): they must still load
    arm = load_arm(path)
    assert arm.n_modes >= 1


def _snakemake():
    exe = Path(sys.executable).with_name("snakemake")
    return str(exe) if exe.exists() else shutil.which("snakemake")


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_workflow_rejects_before_any_job(tmp_path, case):
    _, which, path, value, needles = case
    cfgfile = _write_inputs(tmp_path, which, path, value)
    work = tmp_path / "work"
    work.mkdir()
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run(
        [_snakemake(), "-s", str(ROOT / "Snakefile"), "-d", str(work), "--configfile", str(cfgfile), "-j1"],
        capture_output=True, text=True, timeout=120, env=env,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "invalid configuration" in out
    for needle in needles:
        assert needle in out
    assert not (work / "results").exists()


def test_arm_file_in_the_working_directory_is_found_first(tmp_path):
    # docs/configuration.md: with `-d my_folder`, arm files are looked up in my_folder first, then in the
    # repository.  An arm that exists only in the working directory, under a relative path, is the one used.
    work = tmp_path / "work"
    work.mkdir()
    arm = read_yaml(ROOT / "config" / "arms" / "single_link.yaml")
    arm["name"] = "my_single_link"
    arm["parameters"]["payload_mass"] = 0.2
    (work / "my_arm.yaml").write_text(yaml.safe_dump(arm))
    cfg = {"studies": {"mine": {"arm": "my_arm.yaml", "cases": {"2pi": {"omega_over_pi": 2, "rho_d": 0.3}},
                                "taguchi": {"iterations": 2, "levels": {"kp1": [1.0, 5.0, 25.0],
                                                                        "kd1": [0.5, 7.0, 26.0]}}}}}
    cfgfile = work / "my_studies.yaml"
    cfgfile.write_text(yaml.safe_dump(cfg))
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run(
        [_snakemake(), "-s", str(ROOT / "Snakefile"), "-d", str(work), "--configfile", str(cfgfile), "-n", "-j1"],
        capture_output=True, text=True, timeout=120, env=env,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-2000:]
    assert "input: my_arm.yaml" in out  # the working directory's file, as a relative path
    # and the Python API finds it relative to the working directory, whatever `root` is
    cwd = os.getcwd()
    try:
        os.chdir(work)
        arms = check_config(read_yaml(cfgfile), source=str(cfgfile), root=ROOT)
    finally:
        os.chdir(cwd)
    assert arms["mine"].params["payload_mass"] == 0.2
