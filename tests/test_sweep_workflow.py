"""The sweep workflow: the dataset (rows sorted) is byte-identical for two block sizes and for -j1 vs -j2;
extending an axis runs only the new blocks; bad sweep input stops the run before any job."""

import io
import subprocess

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml

from flexstudy.sweeps.dataset import read_dataset
from test_workflow import ROOT, _env, _snakemake_cmd

SMOKE = ROOT / "tests" / "data" / "sweep_smoke.yaml"


def _config(tmp_path, name, **changes):
    cfg = yaml.safe_load(SMOKE.read_text())
    sw = cfg["sweeps"]["smoke"]
    sw["arm"] = str(ROOT / sw["arm"])
    for k, v in changes.items():
        if k == "payload":
            sw["axes"]["payload_mass"]["values"] = v
        else:
            sw[k] = v
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def _run(work, cfg, *extra, ok=True):
    proc = subprocess.run(_snakemake_cmd(work, cfg, *extra), capture_output=True, text=True, timeout=600, env=_env())
    if ok:
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc


def _dataset_bytes(work):
    df = read_dataset(work / "results" / "sweeps" / "smoke")
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), buf)
    return df, buf.getvalue()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("sweep_cfg")
    whole = _config(base, "whole")
    tiles = _config(base, "tiles", block={"payload_mass": 1})
    out = {}
    for name, cfg, j in (("whole_j2", whole, "-j2"), ("tiles_j1", tiles, "-j1"), ("tiles_j2", tiles, "-j2")):
        work = tmp_path_factory.mktemp(name)
        _run(work, cfg, j)
        out[name] = work
    out["cfg"] = base
    return out


def test_dataset_is_byte_identical_for_block_sizes_and_job_counts(runs):
    df, ref = _dataset_bytes(runs["whole_j2"])
    assert len(df) == 8 and set(df["analysis"]) == {"design", "fastest"}
    # the smoke sweep's design has gradients on: its columns are in the byte-identical comparison too
    des = df[df["analysis"] == "design"]
    assert des["dsigma_dlength"].notna().all() and des["gradient_simple"].astype(bool).all()
    assert df[df["analysis"] == "fastest"]["dsigma_dlength"].isna().all()
    assert len(list((runs["tiles_j1"] / "results" / "sweeps" / "smoke").glob("analysis=design/*.parquet"))) == 2
    for name in ("tiles_j1", "tiles_j2"):
        assert _dataset_bytes(runs[name])[1] == ref, name


def test_extending_an_axis_runs_only_the_new_block(runs):
    work = runs["tiles_j2"]
    files = sorted((work / "results" / "sweeps" / "smoke").glob("analysis=*/*.parquet"))
    before = {f: f.read_bytes() for f in files}
    cfg = _config(runs["cfg"], "tiles_more", block={"payload_mass": 1}, payload=[0.0, 0.2, 0.4])
    out = _run(work, cfg, "-j2")
    log = out.stdout + out.stderr
    assert log.count("rule sweep_block_smoke:") == 1, log[-3000:]
    for f, b in before.items():
        assert f.read_bytes() == b, f
    df, _ = _dataset_bytes(work)
    assert len(df) == 12
    new_log = next((work / "logs" / "sweeps" / "smoke").glob("*payload_mass2*.log")).read_text()
    assert "(2 computed, 0 from the store)" in new_log


def test_bad_sweep_input_stops_before_any_job(tmp_path):
    cfg = yaml.safe_load(SMOKE.read_text())
    cfg["sweeps"]["smoke"]["arm"] = str(ROOT / "config" / "arms" / "single_link.yaml")
    cfg["sweeps"]["smoke"]["axes"]["payload_mas"] = {"values": [0.1]}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(cfg))
    proc = _run(tmp_path, path, "-j1", ok=False)
    assert proc.returncode != 0
    assert "sweeps.smoke.axes.payload_mas: expected a numeric parameter of the arm" in proc.stderr
    assert not (tmp_path / "results").exists()


def test_a_killed_sweep_resumes_and_loses_nothing(runs, tmp_path):
    """SIGKILL while a block runs, then `snakemake --unlock` and the same command: the dataset equals the
    uninterrupted run's, byte for byte, and the blocks that had finished are not run again."""
    import os
    import signal
    import time

    from test_workflow import _incomplete_markers

    cfg = _config(runs["cfg"], "tiles_kill", block={"payload_mass": 1, "length": 1})  # 4 blocks of 2 rows
    for attempt in range(4):
        work = tmp_path / f"attempt{attempt}"
        work.mkdir()
        proc = subprocess.Popen(_snakemake_cmd(work, cfg, "-j1"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                env=_env(), start_new_session=True)
        deadline = time.time() + 180
        base = work / "results" / "sweeps" / "smoke"
        while time.time() < deadline and proc.poll() is None:
            done = list(base.glob("analysis=design/*.parquet")) if base.exists() else []
            if len(done) >= 2 and _incomplete_markers(work):  # -j1: the first block has finished
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        if _incomplete_markers(work):
            break
    assert _incomplete_markers(work), "no block was interrupted: the test would not exercise the resume"
    # blocks run one at a time: every block with a design file but the last has finished
    designs = sorted(base.glob("analysis=design/*.parquet"), key=lambda f: f.stat().st_mtime)
    finished = {f: f.read_bytes() for d in designs[:-1] for f in base.glob(f"analysis=*/{d.name}")}
    assert len(finished) >= 2
    _run(work, cfg, "--unlock")
    out = _run(work, cfg, "-j2")
    log = out.stdout + out.stderr
    assert log.count("rule sweep_block_smoke:") <= 4 - len(finished) // 2
    for f, b in finished.items():
        assert f.read_bytes() == b, f
    assert _dataset_bytes(work)[1] == _dataset_bytes(runs["whole_j2"])[1]


def test_sensitivity_with_dgsm_writes_the_bounds_beside_the_indices(tmp_path):
    """A Saltelli sweep with gradients and `dgsm: true`: the table has the DGSM columns beside the Sobol' indices."""
    cfg = {"sweeps": {"salt": {
        "arm": str(ROOT / "config" / "arms" / "single_link.yaml"), "omega_over_pi": 4.0,
        "axes": {"length": {"relative": 0.05}, "payload_mass": {"range": [0.0, 0.2]}},
        "points": {"sample": "saltelli", "n": 8, "seed": 1},
        "analyses": {"evaluate": {"gains": {"kp1": 20.0, "kd1": 6.0}, "gradients": True}},
        "efforts": {"enabled": False}, "block": {"sample": 16},
        "sensitivity": {"analysis": "evaluate", "outputs": ["rho_max", "decay_rate"], "dgsm": True,
                        "resamples": 50}}}}
    path = tmp_path / "salt.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    work = tmp_path / "work"
    _run(work, path, "-j2")
    tab = pq.read_table(work / "results" / "sweep_tables" / "salt" / "sensitivity.parquet").to_pandas()
    assert len(tab) == 4 and {"S1", "ST", "dgsm_nu", "dgsm_bound"} <= set(tab.columns)
    assert (tab["dgsm_bound"] > 0).all()
    assert "DGSM" in (work / "results" / "sweep_tables" / "salt" / "sensitivity.md").read_text()
    df = read_dataset(work / "results" / "sweeps" / "salt")
    assert len(df) == 32 and df["dsigma_dlength"].notna().all() and (df["gradient_reason"] == "").all()
