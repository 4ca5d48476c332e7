"""The design analyses through the workflow: a small real run of their rules and the tables' contract."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "tests" / "data" / "design_smoke.yaml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    work = tmp_path_factory.mktemp("design")
    exe = Path(sys.executable).with_name("snakemake")
    exe = str(exe) if exe.exists() else shutil.which("snakemake")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run([exe, "-s", str(ROOT / "Snakefile"), "-d", str(work), "--configfile", str(CONFIG), "-j2",
                           "design_report"], capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return work


def test_design_outputs_exist(run):
    for f in ("single_link/schedule.parquet", "single_link/robustness/10pi.parquet", "single_link/fastest_decay.parquet",
              "single_link/figures/schedule.png", "single_link/figures/robustness.png",
              "single_link/figures/fastest_decay.png", "tables/robustness.parquet", "tables/robustness.html",
              "tables/robustness_limits.parquet", "tables/fastest_decay.parquet", "tables/fastest_decay.md"):
        assert (run / "results" / f).stat().st_size > 0, f


def test_design_tables_contract(run):
    sch = pd.read_parquet(run / "results/single_link/schedule.parquet")
    assert len(sch) == 5 and sch["converged"].all()
    assert np.allclose(sch["decay_rate_d"], -4.5) and np.allclose(sch["decay_rate"], -4.5, atol=1e-4)
    assert (sch["liouville_residual"] < 1e-8).all()
    rob = pd.read_parquet(run / "results/tables/robustness.parquet")
    assert list(rob["controller"]) == ["designed", "robust"] and (rob["samples"] == 12).all()
    assert {"worst_payload_mass", "worst_youngs_modulus", "p_stable", "p_meets_target"} <= set(rob.columns)
    fast = pd.read_parquet(run / "results/tables/fastest_decay.parquet")
    assert (fast["rho_min"] <= fast["rho_max_designed"]).all()
    # the fastest gains are a design: the row says whether the model holds there, from its own periodic
    # response (deflection over the link length, recomputed here from an independent periodic response)
    from flexstudy import load_arm
    from flexstudy.response.periodic import periodic_response

    arm = load_arm(ROOT / "config" / "arms" / "single_link.yaml")
    for _, r in fast.iterrows():
        assert isinstance(r["valid"], (bool, np.bool_)) and (r["valid"] or r["invalid_reason"])
        resp = periodic_response(arm, r["omega"], {g: float(r[g]) for g in arm.gain_names}, points=2001, substeps=8)
        tip = np.max(np.abs(arm.mode_tip_deflection(resp.y[:, :arm.n])))
        assert r["peak_deflection_ratio"] == pytest.approx(tip / arm.params["length"], rel=1e-3)
    lim = pd.read_parquet(run / "results/tables/robustness_limits.parquet")
    assert set(lim["controller"]) == {"designed", "robust", "paper"}
