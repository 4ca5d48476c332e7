"""The workflow used from another folder as a Snakemake module (``module flexstudy:`` and
``use rule * from flexstudy``), with that folder's own config and arm file: a dry run and a small
real run.  Paths inside the workflow resolve relative to the workflow, the config's arm file
relative to the user's folder."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CONFIG = """\
studies:
  my_arm:
    arm: arms/my_arm.yaml
    taguchi:
      iterations: 2
      levels: {kp1: [1.0, 5.0, 25.0], kd1: [0.5, 7.0, 26.0]}
    cases:
      2pi: {omega_over_pi: 2, rho_d: 0.3}
    tables:
      my_gains: {kind: gains}
    nonlinear: {enabled: false}
    fidelity: {enabled: false}
"""

SNAKEFILE = """\
configfile: "config/studies.yaml"


module flexstudy:
    snakefile:
        {snakefile!r}
    config:
        config


use rule * from flexstudy
"""


def _snakemake(cwd, *args):
    exe = Path(sys.executable).with_name("snakemake")
    exe = str(exe) if exe.exists() else shutil.which("snakemake")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run([exe, "-j2", *args], cwd=cwd, capture_output=True, text=True, timeout=900, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory):
    """A user's folder: its own Snakefile, config and arm file (a copy of the single-link arm, renamed)."""
    work = tmp_path_factory.mktemp("module_user")
    (work / "config").mkdir()
    (work / "arms").mkdir()
    arm = (ROOT / "config" / "arms" / "single_link.yaml").read_text()
    (work / "arms" / "my_arm.yaml").write_text(arm)
    (work / "config" / "studies.yaml").write_text(CONFIG)
    (work / "Snakefile").write_text(SNAKEFILE.format(snakefile=str(ROOT / "Snakefile")))
    return work


def test_module_dry_run_plans_the_users_studies_only(user_folder):
    out = _snakemake(user_folder, "-n")
    assert "taguchi_my_arm" in out and "tables_my_arm" in out and "manifest" in out
    assert "single_link" not in out.replace("single_link.yaml", "")  # the papers' studies are not scheduled
    assert not (user_folder / "results").exists()


def test_module_real_run_writes_into_the_users_folder(user_folder):
    from flexstudy.io import read_parquet
    from flexstudy.provenance import file_sha256, read_provenance

    _snakemake(user_folder)
    res = user_folder / "results"
    table = read_parquet(res / "tables" / "my_gains.parquet")
    assert len(table) >= 1
    prov = read_provenance(res / "tables" / "my_gains.parquet")
    assert prov["rule"] == "tables_my_arm"
    assert prov["arms"] == {"arms/my_arm.yaml": {"sha256": file_sha256(user_folder / "arms" / "my_arm.yaml"),
                                                 "numerics": prov["arms"]["arms/my_arm.yaml"]["numerics"]}}
    manifest = read_parquet(res / "manifest.parquet")
    assert "results/tables/my_gains.parquet" in set(manifest["path"])
    assert not (ROOT / "results" / "my_arm").exists()  # nothing written into the workflow's folder
    assert "Nothing to be done" in _snakemake(user_folder)
