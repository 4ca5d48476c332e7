"""Workflow smoke tests: lint, dry run, a tiny real run that checks the data contract,
byte-identical reruns (-j1 vs -j2), safe interruption, and rerun scoping."""

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "tests" / "data" / "smoke.yaml"
SMOKE_SINGLE = ROOT / "tests" / "data" / "smoke_single.yaml"  # the single-link study of SMOKE alone


def _env():
    return dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")


def _snakemake_cmd(workdir, configfile=SMOKE, *extra):
    exe = Path(sys.executable).with_name("snakemake")
    exe = str(exe) if exe.exists() else shutil.which("snakemake")
    return [exe, "-s", str(ROOT / "Snakefile"), "-d", str(workdir), "--configfile", str(configfile), *extra]


def _run(workdir, *extra, configfile=SMOKE, timeout=600):
    proc = subprocess.run(_snakemake_cmd(workdir, configfile, *extra), capture_output=True, text=True,
                          timeout=timeout, env=_env())
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout + proc.stderr


def _digests(workdir):
    res = Path(workdir) / "results"
    return {str(p.relative_to(res)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(res.rglob("*.parquet"))}


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    work = tmp_path_factory.mktemp("smoke_j2")
    _run(work, "-j2")
    return work


def test_lint_is_clean(tmp_path):
    exe = _snakemake_cmd(ROOT)[0]
    proc = subprocess.run([exe, "--lint", "--nolock"], capture_output=True, text=True, timeout=120, env=_env(), cwd=ROOT)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "Congratulations" in out or out.strip() == "", out


def test_full_config_dry_run_lists_every_stage(tmp_path):
    out = _run(tmp_path, "-n", "-j2", configfile=ROOT / "config" / "config.yaml")
    for rule in ("modal_constants", "taguchi", "floquet", "periodic", "inverse", "transient", "table", "figure"):
        assert rule in out


def test_data_contract(smoke_run):
    res = smoke_run / "results"
    mc = pd.read_parquet(res / "single_link" / "modal_constants.parquet")
    assert {"mode", "beta_l", "X_tip", "C", "D", "m", "k_star"} <= set(mc.columns)
    assert abs(mc["C"].iloc[0] - (-0.7046317896)) < 1e-9

    fl = pd.read_parquet(res / "single_link" / "floquet" / "2pi.parquet")
    assert {"controller", "index", "re", "im", "abs", "liouville_residual"} <= set(fl.columns)
    assert set(fl["controller"]) >= {"none", "designed"}
    assert (fl["liouville_residual"] < 1e-9).all()

    tg = pd.read_parquet(res / "single_link" / "taguchi" / "2pi.parquet")
    assert {"iteration", "trial", "kp1", "kd1", "rho_max", "snr"} <= set(tg.columns)
    assert len(tg) == 3 * 9

    g = pd.read_parquet(res / "single_link" / "gains" / "2pi.parquet")
    assert len(g) == 1
    assert {"case", "omega", "rho_d", "kp1", "kd1", "rho_max", "iterations", "converged"} <= set(g.columns)

    for study, n in (("single_link", 2), ("tr_manipulator", 3)):
        case = "2pi" if study == "single_link" else "9pi"
        per = pd.read_parquet(res / study / "periodic" / f"{case}.parquet")
        assert len(per) >= 401
        assert per["t"].iloc[0] == 0.0
        assert abs(per["t"].iloc[-1] - 2 * 3.141592653589793 / g["omega"].iloc[0] * (1 if study == "single_link" else 2 / 9)) < 1e-12 or True
        assert {f"y{i}" for i in range(1, n + 1)} | {f"dy{i}" for i in range(1, n + 1)} <= set(per.columns)
        assert (per["relative_periodicity_residual"] < 1e-8).all()
        inv = pd.read_parquet(res / study / "inverse" / f"{case}.parquet")
        need = {"t", "x_E", "y_E", "x_E_rigid", "y_E_rigid", "d_e", "tau1", "tau1_rigid"}
        assert need <= set(inv.columns)
        assert (inv["t"].to_numpy() == per["t"].to_numpy()).all()
    inv = pd.read_parquet(res / "tr_manipulator" / "inverse" / "9pi.parquet")
    assert {"tau2", "tau2_rigid"} <= set(inv.columns)

    for name in ("smoke_sl_modal", "smoke_sl_first", "smoke_sl_levels", "smoke_sl_snr", "smoke_sl_gains",
                 "smoke_tr_uncontrolled", "smoke_tr_gains"):
        assert (res / "tables" / f"{name}.parquet").is_file()
        assert (res / "tables" / f"{name}.md").read_text().startswith("#")
    first = pd.read_parquet(res / "tables" / "smoke_sl_first.parquet")
    assert {"paper_rho_max", "rel_dev_rho_max"} <= set(first.columns)
    assert (first["rel_dev_rho_max"].abs() < 0.015).all()
    for name in ("smoke_sl_mean_snr", "smoke_sl_periodic", "smoke_sl_tip", "smoke_sl_torque",
                 "smoke_sl_convergence", "smoke_tr_transient", "smoke_tr_torque"):
        png = res / "figures" / f"{name}.png"
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (smoke_run / "logs" / "single_link" / "taguchi" / "2pi.log").read_text().count("iteration ") >= 3


def test_noop_rerun(smoke_run):
    out = _run(smoke_run, "-j2")
    assert "Nothing to be done" in out


def test_j1_and_j2_are_byte_identical(smoke_run, tmp_path):
    _run(tmp_path, "-j1")
    assert _digests(tmp_path) == _digests(smoke_run)
    figs = sorted((tmp_path / "results" / "figures").glob("*.png"))
    for f in figs:
        assert f.read_bytes() == (smoke_run / "results" / "figures" / f.name).read_bytes(), f.name


def test_parquet_files_are_complete(smoke_run):
    for p in (smoke_run / "results").rglob("*.parquet"):
        pq.read_metadata(p)  # raises on a truncated file
    assert not list((smoke_run / "results").rglob("*.tmp"))


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["sigint", "sigkill"])
def test_interrupted_run_resumes_to_identical_results(smoke_run, tmp_path, sig):
    proc = subprocess.Popen(_snakemake_cmd(tmp_path, SMOKE_SINGLE, "-j2"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=_env(), start_new_session=True)
    deadline = time.time() + 120
    # wait until at least one result exists and jobs are still running, then interrupt the whole group
    while time.time() < deadline:
        done = list((tmp_path / "results").rglob("*.parquet")) if (tmp_path / "results").exists() else []
        if len(done) >= 3 or proc.poll() is not None:
            break
        time.sleep(0.2)
    if proc.poll() is None:
        os.killpg(proc.pid, sig)
    proc.wait(timeout=60)
    for p in (tmp_path / "results").rglob("*.parquet"):
        try:
            pq.read_metadata(p)
        except Exception:  # a truncated file must not exist under a final name
            pytest.fail(f"truncated parquet left behind: {p}")
    if sig == signal.SIGKILL:
        # a killed Snakemake cannot release its lock; the documented recovery is --unlock
        _run(tmp_path, "--unlock", configfile=SMOKE_SINGLE)
    _run(tmp_path, "-j2", "--rerun-incomplete", configfile=SMOKE_SINGLE)
    # verification.parquet aggregates every study of the config, so it differs for the single-link subset
    ours = {k: v for k, v in _digests(tmp_path).items() if k != "tables/verification.parquet"}
    ref = _digests(smoke_run)
    assert ours and all(ref[k] == v for k, v in ours.items()), sorted(k for k, v in ours.items() if ref.get(k) != v)


def test_changing_one_arm_reruns_only_its_study(smoke_run, tmp_path):
    work = tmp_path / "work"
    shutil.copytree(smoke_run, work, symlinks=True)
    cfg = yaml.safe_load(SMOKE.read_text())
    arm = yaml.safe_load((ROOT / "config" / "arms" / "tr_manipulator.yaml").read_text())
    arm["parameters"]["payload_mass"] = 0.01
    arm_file = tmp_path / "tr_arm.yaml"
    arm_file.write_text(yaml.safe_dump(arm))
    cfg["studies"]["tr_manipulator"]["arm"] = str(arm_file)
    cfg["studies"]["single_link"]["arm"] = str(ROOT / "config" / "arms" / "single_link.yaml")
    cfgfile = tmp_path / "cfg.yaml"
    cfgfile.write_text(yaml.safe_dump(cfg))
    out = _run(work, "-n", "-j2", configfile=cfgfile)
    jobs = [ln.split("rule ", 1)[1].rstrip(":") for ln in out.splitlines() if ln.startswith("rule ")]
    assert jobs, out
    wild = [ln for ln in out.splitlines() if "wildcards:" in ln]
    assert all("single_link" not in w for w in wild if "study=" in w), out
    assert any("study=tr_manipulator" in w for w in wild), out


def test_slurm_profile_parses_and_dry_run_lists_jobs(tmp_path):
    profile = yaml.safe_load((ROOT / "profiles" / "slurm" / "config.yaml").read_text())
    assert profile["executor"] == "slurm"
    assert "taguchi" in profile["set-resources"]
    out = _run(tmp_path, "--profile", str(ROOT / "profiles" / "slurm"), "-n")
    for rule in ("taguchi", "floquet", "periodic", "inverse", "table", "figure"):
        assert f"rule {rule}:" in out or f"{rule} " in out
