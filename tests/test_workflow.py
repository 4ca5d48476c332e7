"""Workflow smoke tests: lint, dry run, a tiny real run that checks the data contract,
byte-identical reruns (-j1 vs -j2), safe interruption, and rerun scoping."""

import hashlib
import json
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


def _env(cache=None):
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    if cache is not None:  # every on-disk cache of the run (kernels, derivations) in that folder
        env.update(FLEXSTUDY_CACHE_DIR=str(cache), XDG_CACHE_HOME=str(cache))
    return env


def _snakemake_cmd(workdir, configfile=SMOKE, *extra):
    exe = Path(sys.executable).with_name("snakemake")
    exe = str(exe) if exe.exists() else shutil.which("snakemake")
    return [exe, "-s", str(ROOT / "Snakefile"), "-d", str(workdir), "--configfile", str(configfile), *extra]


def _run(workdir, *extra, configfile=SMOKE, timeout=600, cache=None):
    proc = subprocess.run(_snakemake_cmd(workdir, configfile, *extra), capture_output=True, text=True,
                          timeout=timeout, env=_env(cache))
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout + proc.stderr


def _job_counts(out):
    """{rule: count} from the "Job stats" table Snakemake prints (dry run or real run)."""
    lines = out.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("Job stats:"))
    counts = {}
    for ln in lines[start + 3:]:
        parts = ln.split()
        if len(parts) != 2 or not parts[1].isdigit():
            break
        counts[parts[0]] = int(parts[1])
    return counts


def _job_studies(out):
    """The `study` wildcard of every scheduled job of a dry run."""
    return {part.split("=", 1)[1].rstrip(",") for ln in out.splitlines() if "wildcards:" in ln
            for part in ln.split() if part.startswith("study=")}


def _digests(workdir):
    res = Path(workdir) / "results"
    return {str(p.relative_to(res)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(res.rglob("*.parquet"))}


def _content_digests(workdir):
    """Digests of every table's data and metadata except the run's ``config_sha256`` (of two runs with
    different configuration files that share the studies compared) and the manifest (digests of those)."""
    import json

    import pyarrow as pa

    res = Path(workdir) / "results"
    out = {}
    for p in sorted(res.rglob("*.parquet")):
        if p.name == "manifest.parquet":
            continue
        t = pq.read_table(p)
        meta = {k.decode(): v.decode() for k, v in (t.schema.metadata or {}).items()}
        if "flexstudy.provenance" in meta:
            prov = json.loads(meta["flexstudy.provenance"])
            prov.pop("config_sha256", None)
            meta["flexstudy.provenance"] = json.dumps(prov, sort_keys=True)
        sink = pa.BufferOutputStream()
        with pa.ipc.new_stream(sink, t.schema.remove_metadata()) as w:
            w.write_table(t.replace_schema_metadata(None))
        h = hashlib.sha256(sink.getvalue().to_pybytes())
        h.update(json.dumps(meta, sort_keys=True).encode())
        out[str(p.relative_to(res))] = h.hexdigest()
    return out


@pytest.fixture(scope="module")
def smoke_cache(tmp_path_factory):
    """The cache folder of the smoke runs: empty when the first one (``smoke_run``) starts."""
    return tmp_path_factory.mktemp("smoke_cache")


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory, smoke_cache):
    """The smoke workflow at -j2 from empty caches, as on a fresh machine (its jobs compile the kernels)."""
    work = tmp_path_factory.mktemp("smoke_j2")
    assert not any(smoke_cache.iterdir())
    out = _run(work, "-j2", cache=smoke_cache)
    assert "compiling the Floquet kernel for" in out  # the first run says why it waits
    return work


def test_lint_is_clean(tmp_path):
    exe = _snakemake_cmd(ROOT)[0]
    proc = subprocess.run([exe, "--lint", "--nolock"], capture_output=True, text=True, timeout=120, env=_env(), cwd=ROOT)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "Congratulations" in out or out.strip() == "", out


def test_full_config_dry_run_lists_every_stage(tmp_path):
    out = _run(tmp_path, "-n", "-j2", configfile=ROOT / "config" / "config.yaml")
    counts = _job_counts(out)
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["studies"]
    # the designs: one job per study (one log and three files per case)
    assert {r for r in counts if r.startswith("taguchi_")} == {f"taguchi_{s}" for s in cfg}, counts
    assert all(counts[f"taguchi_{s}"] == 1 for s in cfg), counts
    # the closed-loop responses, the nonlinear check, the maps: one job per study
    for prefix, key in (("response_", None), ("nonlinear_", None), ("stability_maps_", "stability_map")):
        assert {r for r in counts if r.startswith(prefix)} == {f"{prefix}{s}" for s, st in cfg.items()
                                                              if key is None or key in st}, (prefix, counts)
    assert counts.get("modal_constants") == len(cfg)
    # one job per study builds its configured tables
    assert {r for r in counts if r.startswith("tables_")} == {f"tables_{s}" for s, st in cfg.items() if st.get("tables")}
    assert all(counts[r] == 1 for r in counts if r.startswith("tables_"))
    # one job per study draws its configured figures, one its maps and sweep figures
    assert {r for r in counts if r.startswith("figures_")} == {f"figures_{s}" for s, st in cfg.items() if st.get("figures")}
    assert all(counts[r] == 1 for r in counts if r.startswith(("figures_", "map_figures_")))
    assert {r for r in counts if r.startswith("map_figures_")} == {
        f"map_figures_{s}" for s, st in cfg.items() if "stability_map" in st or "omega_sweep" in st}
    # the orbit of every case, and one job per configured continuation
    assert {r for r in counts if r.startswith("orbits_")} == {f"orbits_{s}" for s in cfg}
    assert {r for r in counts if r.startswith("continuation_") and True} == {
        f"continuation_{s}_{n}" for s, st in cfg.items() for n in st.get("continuations", {})}


def test_default_config_runs_the_three_continuation_examples(tmp_path):
    """The default configuration runs the island, the designed 10pi and the T-R 1pi continuations: one job
    and one figure each."""
    out = _run(tmp_path, "-n", "-j2", configfile=ROOT / "config" / "config.yaml")
    counts = _job_counts(out)
    want = {"continuation_single_link_island", "continuation_single_link_designed_10pi",
            "continuation_tr_manipulator_designed_1pi"}
    assert {r for r in counts if r.startswith("continuation_") and True} == want
    # one figure job per study draws its orbits' and its continuations' figures
    assert {r for r in counts if r.startswith("orbit_figures_")} == {"orbit_figures_single_link",
                                                                    "orbit_figures_tr_manipulator"}


def test_configfile_selects_exactly_its_studies_in_an_empty_directory(tmp_path):
    """`--configfile` replaces the default studies (config/config.yaml is not merged in)."""
    examples = ROOT / "config" / "examples.yaml"
    out = _run(tmp_path, "-n", configfile=examples)
    assert _job_studies(out) == set(yaml.safe_load(examples.read_text())["studies"]), out[-3000:]
    smoke = _run(tmp_path, "-n", configfile=SMOKE)
    assert _job_studies(smoke) == {"single_link", "tr_manipulator"}
    assert {r for r in _job_counts(smoke) if r.startswith("taguchi_")} == {"taguchi_single_link", "taguchi_tr_manipulator"}
    assert "logs/single_link/taguchi/2pi.log" in smoke and "logs/single_link/taguchi/4pi.log" not in smoke  # one case
    assert not (tmp_path / "results").exists()


def test_default_config_runs_from_an_empty_directory(tmp_path):
    """Without --configfile the papers' studies are read from the workflow's config/config.yaml."""
    exe = _snakemake_cmd(tmp_path)[0]
    proc = subprocess.run([exe, "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), "-n"], capture_output=True,
                          text=True, timeout=300, env=_env(), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["studies"]
    assert _job_studies(proc.stdout) == set(cfg)
    assert {r for r in _job_counts(proc.stdout) if r.startswith("taguchi_")} == {f"taguchi_{s}" for s in cfg}


def test_data_contract(smoke_run):
    res = smoke_run / "results"
    mc = pd.read_parquet(res / "single_link" / "modal_constants.parquet")
    assert {"mode", "beta_l", "X_tip", "C", "D", "m", "k_star"} <= set(mc.columns)
    from flexstudy.papers.reference import PAPERS  # printed values come from the reference module only

    assert abs(mc["C"].iloc[0] - PAPERS["single_link_2023"]["modal_constants"]["C"]) < 1e-9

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
        omega = pd.read_parquet(res / study / "gains" / f"{case}.parquet")["omega"].iloc[0]
        assert omega == pytest.approx(3.141592653589793 * (2 if study == "single_link" else 9), rel=1e-15)
        assert abs(per["t"].iloc[-1] - 2 * 3.141592653589793 / omega) < 1e-12  # one period T = 2 pi / Omega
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
    # the T-R orbit (the smoke config switches the single-link one off): converged, multipliers, diagnostics
    orb = pd.read_parquet(res / "tr_manipulator" / "orbits" / "9pi.parquet")
    assert len(orb) == 6 and orb["converged"].all()
    assert (orb["residual"] < 1e-9).all() and (orb["multiplier_error"] < 1e-8).all()
    assert orb["mu_max"].iloc[0] == pytest.approx(orb["mu_abs"].max())
    table = pd.read_parquet(res / "tables" / "orbits.parquet")
    assert list(table["case"]) == ["9pi"] and (table["multiplier_error"] < 1e-8).all()
    assert not (res / "single_link" / "orbits").exists()
    assert (res / "figures" / "tr_manipulator_orbit_deflection.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_noop_rerun(smoke_run):
    out = _run(smoke_run, "-j2")
    assert "Nothing to be done" in out


def test_empty_and_warm_caches_give_the_same_bytes(smoke_run, smoke_cache, tmp_path):
    # --forceall with the caches the first run filled (every job loads the kernels instead of
    # compiling them) rewrites every Parquet file with the same bytes
    work = tmp_path / "warm"
    shutil.copytree(smoke_run, work, symlinks=True)
    out = _run(work, "-j2", "--forceall", cache=smoke_cache)
    assert "compiling the Floquet kernel" not in out
    assert _digests(work) == _digests(smoke_run)
    assert len(_digests(smoke_run)) > 20


def test_j1_and_j2_are_byte_identical(smoke_run, smoke_cache, tmp_path):
    _run(tmp_path, "-j1", cache=smoke_cache)
    assert _digests(tmp_path) == _digests(smoke_run)
    figs = sorted((tmp_path / "results" / "figures").glob("*.png"))
    for f in figs:
        assert f.read_bytes() == (smoke_run / "results" / "figures" / f.name).read_bytes(), f.name


def test_every_parquet_file_carries_its_provenance(smoke_run):
    """The package and library versions, the commit (when the workflow is in a git repository), the
    digests of the config and of the arm files each table depends on, the engine settings, the rule;
    no absolute path."""
    from importlib import metadata

    import flexstudy
    from flexstudy.provenance import config_sha256, read_provenance

    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    arms = {f"config/arms/{n}.yaml": hashlib.sha256((ROOT / "config" / "arms" / f"{n}.yaml").read_bytes()).hexdigest()
            for n in ("single_link", "tr_manipulator")}
    files = sorted((smoke_run / "results").rglob("*.parquet"))
    assert len(files) > 20
    for p in files:
        got = read_provenance(p)
        assert got["flexstudy"] == flexstudy.__version__, p
        assert {k: got["versions"][k] for k in ("numpy", "scipy", "numba")} == \
            {k: metadata.version(k) for k in ("numpy", "scipy", "numba")}, p
        if head.returncode == 0:
            assert got["git"]["commit"] == head.stdout.strip() and isinstance(got["git"]["dirty"], bool), p
        assert got["config_sha256"] == config_sha256(yaml.safe_load(SMOKE.read_text())), p
        assert got["engine"]["numerics_defaults"]["tol"] > 0, p
        assert got["rule"], p
        assert got["arms"], p  # every table depends on an arm file, directly or through its inputs
        for name, arm in got["arms"].items():
            assert arm["sha256"] == arms[name], (p, name)
        assert str(ROOT) not in json.dumps(got) and str(smoke_run) not in json.dumps(got), p
        study = p.relative_to(smoke_run / "results").parts[0]
        if study in ("single_link", "tr_manipulator"):
            assert list(got["arms"]) == [f"config/arms/{study}.yaml"], p


def test_manifest_lists_every_result_file(smoke_run):
    """Every file under results/ but the manifest itself, once, with its digest, size and the rule that
    wrote it (the rule recorded in each Parquet file's provenance)."""
    from flexstudy.io import read_parquet
    from flexstudy.provenance import read_provenance

    man = read_parquet(smoke_run / "results" / "manifest.parquet")
    res = smoke_run / "results"
    files = {f"results/{p.relative_to(res).as_posix()}" for p in res.rglob("*") if p.is_file()} - {"results/manifest.parquet"}
    assert sorted(man["path"]) == man["path"].tolist() == sorted(files)
    for row in man.itertuples():
        data = (smoke_run / row.path).read_bytes()
        assert row.sha256 == hashlib.sha256(data).hexdigest() and row.bytes == len(data), row.path
        if row.path.endswith(".parquet"):
            assert row.rule == read_provenance(smoke_run / row.path)["rule"], row.path
        else:
            assert isinstance(row.rule, str) and row.rule, row.path


def test_parquet_files_are_complete(smoke_run):
    for p in (smoke_run / "results").rglob("*.parquet"):
        pq.read_metadata(p)  # raises on a truncated file
    assert not list((smoke_run / "results").rglob("*.tmp"))


def _incomplete_markers(workdir):
    inc = Path(workdir) / ".snakemake" / "incomplete"
    return [p for p in inc.rglob("*") if p.is_file()] if inc.exists() else []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["sigint", "sigkill"])
def test_interrupted_run_resumes_with_the_readme_commands(smoke_run, smoke_cache, tmp_path, sig):
    """Interrupt while jobs run; then exactly the README's commands finish with identical results.

    README: after Ctrl-C `snakemake -j2`; after a SIGKILL `snakemake --unlock`, then `snakemake -j2`
    (the workflow profile profiles/default supplies rerun-incomplete).
    """
    # the interruption must land while a job runs.  After SIGKILL its outputs stay marked incomplete;
    # after SIGINT Snakemake stops with an error and may clean up after the killed jobs itself.  Either
    # way the resume must have work left; a signal that lands between two jobs leaves nothing to
    # resume, so that case is retried in a new folder (timing, not behaviour)
    for attempt in range(4):
        work = tmp_path / f"attempt{attempt}"
        work.mkdir()
        # SIGINT restored to its default in the child: a test run started in the background of a
        # non-interactive shell inherits SIGINT ignored, and Snakemake would then never see the Ctrl-C
        proc = subprocess.Popen(_snakemake_cmd(work, SMOKE_SINGLE, "-j2"), stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=_env(smoke_cache), start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        deadline = time.time() + 120
        # wait until results exist and a job is running (its outputs are marked incomplete), then
        # interrupt the group
        while time.time() < deadline:
            done = list((work / "results").rglob("*.parquet")) if (work / "results").exists() else []
            if (len(done) >= 2 and _incomplete_markers(work)) or proc.poll() is not None:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        os.killpg(proc.pid, sig)
        proc.wait(timeout=60)
        if _incomplete_markers(work) if sig == signal.SIGKILL else proc.returncode != 0:
            break
    if sig == signal.SIGKILL:
        assert _incomplete_markers(work), "no job was interrupted: the test would not exercise the resume"
    else:
        assert proc.returncode != 0, "the run finished: the test would not exercise the resume"
    tmp_path = work
    before = {p.relative_to(work) for p in (work / "results").rglob("*.parquet")}
    for p in (tmp_path / "results").rglob("*.parquet"):
        try:
            pq.read_metadata(p)
        except Exception:  # a truncated file must not exist under a final name
            pytest.fail(f"truncated parquet left behind: {p}")
    if sig == signal.SIGKILL:
        _run(tmp_path, "--unlock", configfile=SMOKE_SINGLE, cache=smoke_cache)
    _run(tmp_path, "-j2", configfile=SMOKE_SINGLE, cache=smoke_cache)
    # verification.parquet aggregates every study of the config, so it differs for the single-link subset;
    # the provenance names the configuration file's digest, which differs too
    ours = {k: v for k, v in _content_digests(tmp_path).items() if k != "tables/verification.parquet"}
    ref = _content_digests(smoke_run)
    assert ours and all(ref[k] == v for k, v in ours.items()), sorted(k for k, v in ours.items() if ref.get(k) != v)
    assert "Nothing to be done" in _run(tmp_path, "-j2", configfile=SMOKE_SINGLE, cache=smoke_cache)
    after = {p.relative_to(work) for p in (work / "results").rglob("*.parquet")}
    assert before < after, "the resume had nothing to do"


def test_workflow_profile_sets_the_documented_defaults():
    profile = yaml.safe_load((ROOT / "profiles" / "default" / "config.yaml").read_text())
    assert profile == {"cores": 2, "rerun-incomplete": True, "scheduler": "greedy"}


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
    assert "set-resources" not in profile  # the rules declare their own runtime and memory
    out = _run(tmp_path, "--profile", str(ROOT / "profiles" / "slurm"), "-n")
    counts = _job_counts(out)
    for rule in ("taguchi_single_link", "response_single_link", "tables_single_link", "figures_single_link"):
        assert counts.get(rule, 0) >= 1, (rule, counts)
    assert "slurm" in out.lower()


def test_hifi_target_is_its_own_dag(tmp_path):
    """The optional Exudyn reference is reached only through the target `hifi`, never by files existing."""
    default = _job_counts(_run(tmp_path, "-n"))
    assert "hifi_case" not in default and "fidelity_hifi_table" not in default and default["fidelity_table"] == 1
    hifi = _job_counts(_run(tmp_path, "-n", "hifi"))
    assert hifi["hifi_case"] == 1 and hifi["fidelity_hifi_table"] == 1  # the smoke config's one single-link case
    assert "fidelity_table" not in hifi
    # an existing high-fidelity file changes nothing in the default DAG
    (tmp_path / "results" / "single_link" / "hifi").mkdir(parents=True)
    (tmp_path / "results" / "single_link" / "hifi" / "2pi.parquet").write_bytes(b"")
    assert _job_counts(_run(tmp_path, "-n")) == default


def test_summary_is_generated_from_the_tables(smoke_run):
    """results/summary.md is flexstudy.report.summary of the configured tables, byte for byte; rows of tables
    without printed values (T-R Table 2 has no 9pi column) are left out."""
    from flexstudy.io import read_parquet
    from flexstudy.report.summary import summary_rows, to_markdown

    studies = yaml.safe_load(SMOKE.read_text())["studies"]
    tables = [(name, {**spec, "study": sid}, read_parquet(smoke_run / "results" / "tables" / f"{name}.parquet"))
              for sid, st in studies.items() for name, spec in st.get("tables", {}).items()]
    text = (smoke_run / "results" / "summary.md").read_text(encoding="utf-8")
    assert text == to_markdown(summary_rows(tables))
    items = [ln.split(" | ")[0] for ln in text.splitlines()[4:] if ln.startswith("| ")]
    assert {i.split(":")[0][2:] for i in items} == {
        "single_link smoke_sl_modal", "single_link smoke_sl_first", "single_link smoke_sl_levels",
        "single_link smoke_sl_snr", "single_link smoke_sl_gains", "tr_manipulator smoke_tr_gains"}
    for name in ("summary.rst", "summary.html"):
        assert (smoke_run / "results" / name).is_file()


def test_report_opens_on_the_summary_and_labels_every_entry(smoke_run, tmp_path):
    import json
    import re

    report = tmp_path / "report.html"
    _run(smoke_run, "--report", str(report))
    html = report.read_text(encoding="utf-8")
    desc = json.loads(re.search(r"var workflow_desc = (.*?);\n", html).group(1))
    assert "flexstudy reproduces two papers" in desc and "Reproduction at a glance" in desc
    assert "smoke_sl_first: |ρ|max of the 9 trials" in desc
    assert "system-message" not in desc  # docutils renders its errors into the page
    results = json.loads(re.search(r"var results = (\{.*?\});\n", html).group(1))
    assert "results/summary.html" in results and "results/figures/smoke_sl_periodic.png" in results
    for path, entry in results.items():
        labels = entry["labels"] or {}
        assert "study" in labels and ({"reproduces", "analysis"} & set(labels)), (path, labels)
    categories = json.loads(re.search(r"var categories = (\{.*?\});\n", html).group(1))
    assert set(categories["single_link"]) == {"Tables", "Figures"}
    assert results["results/tables/smoke_sl_first.html"]["labels"]["case"] == "2pi"
