"""flexstudy.provenance: what every Parquet file says about where it comes from."""

import hashlib
import json
import subprocess
import sys
import types
from importlib import metadata
from pathlib import Path

import pandas as pd
import pytest

import flexstudy
from flexstudy import provenance as prov
from flexstudy.io import read_parquet, write_parquet

ROOT = Path(__file__).resolve().parents[1]
ARM = ROOT / "config" / "arms" / "single_link.yaml"


def _git(cwd, *args):
    return subprocess.run(["git", "-C", str(cwd), *args], capture_output=True, text=True, check=True).stdout.strip()


@pytest.fixture
def repo(tmp_path):
    if subprocess.run(["git", "--version"], capture_output=True).returncode != 0:
        pytest.skip("git is not installed")
    _git(tmp_path, "init", "-q")
    (tmp_path / "a.txt").write_text("one\n")
    _git(tmp_path, "add", "a.txt")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@example.org", "commit", "-q", "-m", "one")
    return tmp_path


def test_git_state_names_the_commit_and_sees_changes(repo, tmp_path_factory):
    head = _git(repo, "rev-parse", "HEAD")
    assert prov.git_state(repo) == {"commit": head, "dirty": False}
    (repo / "a.txt").write_text("two\n")  # a tracked file changed
    assert prov.git_state(repo) == {"commit": head, "dirty": True}
    _git(repo, "checkout", "-q", "a.txt")
    (repo / "new.txt").write_text("x")  # an untracked file
    assert prov.git_state(repo)["dirty"] is True
    (repo / ".gitignore").write_text("new.txt\n.gitignore\n")  # ignored files do not count
    assert prov.git_state(repo)["dirty"] is False
    assert prov.git_state(tmp_path_factory.mktemp("not_a_repo")) is None


def test_digests_are_sha256_of_bytes_and_of_canonical_config(tmp_path):
    f = tmp_path / "x.bin"
    f.write_bytes(b"flexstudy\n")
    assert prov.file_sha256(f) == hashlib.sha256(b"flexstudy\n").hexdigest()
    a = {"studies": {"s": {"arm": "a.yaml", "cases": {"2pi": {"rho_d": 0.3}}}}}
    b = {"studies": {"s": {"cases": {"2pi": {"rho_d": 0.3}}, "arm": "a.yaml"}}}
    assert prov.config_sha256(a) == prov.config_sha256(b)  # the order of keys does not matter
    b["studies"]["s"]["cases"]["2pi"]["rho_d"] = 0.4
    assert prov.config_sha256(a) != prov.config_sha256(b)
    text = json.dumps(a, sort_keys=True, separators=(",", ":"))
    assert prov.config_sha256(a) == hashlib.sha256(text.encode()).hexdigest()


def test_a_table_written_outside_the_workflow_names_the_versions(tmp_path, monkeypatch):
    monkeypatch.delenv(prov.PROVENANCE_ENV, raising=False)
    path = tmp_path / "t.parquet"
    write_parquet(pd.DataFrame({"x": [1.0]}), path, metadata={"arm": "a"})
    got = prov.read_provenance(path)
    assert got["flexstudy"] == flexstudy.__version__
    for lib in ("numpy", "scipy", "numba"):
        assert got["versions"][lib] == metadata.version(lib)
    assert "git" not in got and "rule" not in got
    assert read_parquet(path)["x"].tolist() == [1.0]


def test_a_job_names_its_rule_and_the_arm_files_it_depends_on(tmp_path, monkeypatch):
    """Directly (the arm file is an input) and through a Parquet input that depends on it."""
    run = prov.run_provenance({"studies": {}}, {str(ARM): {"tol": 1e-10}}, ROOT,
                              engine={"numerics_defaults": {"tol": 1e-10}})
    monkeypatch.setenv(prov.PROVENANCE_ENV, json.dumps(run))
    assert str(ROOT) not in json.dumps({k: v for k, v in run.items() if k != "arm_files"})
    main = sys.modules["__main__"]
    stage, table = tmp_path / "stage.parquet", tmp_path / "table.parquet"
    monkeypatch.setattr(main, "snakemake", types.SimpleNamespace(input=[str(ARM)], rule="stage_rule"), raising=False)
    write_parquet(pd.DataFrame({"x": [1.0]}), stage)
    monkeypatch.setattr(main, "snakemake", types.SimpleNamespace(input=[str(stage)], rule="table_rule"))
    write_parquet(pd.DataFrame({"x": [2.0]}), table)
    expected = {"config/arms/single_link.yaml": {"sha256": hashlib.sha256(ARM.read_bytes()).hexdigest(),
                                                 "numerics": {"tol": 1e-10}}}
    for path, rule in ((stage, "stage_rule"), (table, "table_rule")):
        got = prov.read_provenance(path)
        assert got["rule"] == rule
        assert got["arms"] == expected
        assert got["config_sha256"] == prov.config_sha256({"studies": {}})
        assert got["engine"]["numerics_defaults"]["tol"] == 1e-10
        assert "arm_files" not in got and str(ROOT) not in json.dumps(got)


class _Rule:
    def __init__(self, name, output, input=(), wildcards=False):
        self.name, self.output, self.input, self._wc = name, list(output), list(input), wildcards

    def has_wildcards(self):
        return self._wc


def test_result_files_follow_jobs_to_every_file_they_write_and_read():
    rules = [
        _Rule("design", ["results/s/gains.parquet", "results/s/trials.parquet"], ["config/arms/a.yaml"]),
        _Rule("check", ["results/s/check.parquet"], ["results/s/gains.parquet"]),
        _Rule("table", ["results/tables/t.parquet"], ["results/s/check.parquet", lambda w: "x"]),
        _Rule("modes", ["results/{study}/modes.parquet"], wildcards=True),
        _Rule("unused", ["results/other.parquet"]),
    ]
    got = prov.result_files(rules, ["results/tables/t.parquet", "results/s/modes.parquet"])
    assert got[:2] == ["results/tables/t.parquet", "results/s/modes.parquet"]
    assert set(got) == {"results/tables/t.parquet", "results/s/modes.parquet", "results/s/check.parquet",
                        "results/s/gains.parquet", "results/s/trials.parquet"}


def test_manifest_table_digests_every_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("results").mkdir()
    Path("results/b.txt").write_bytes(b"bb")
    Path("results/a.txt").write_bytes(b"a")
    table = prov.manifest_table(["results/b.txt", "results/a.txt"], {"results/a.txt": "ra", "results/b.txt": "rb"})
    assert table["path"].tolist() == ["results/a.txt", "results/b.txt"]
    assert table["rule"].tolist() == ["ra", "rb"]
    assert table["bytes"].tolist() == [1, 2]
    assert table["sha256"].tolist() == [hashlib.sha256(b"a").hexdigest(), hashlib.sha256(b"bb").hexdigest()]
