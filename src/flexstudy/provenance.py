"""Where a result comes from: the provenance every Parquet file of the workflow carries.

A run's provenance is computed once, when the workflow reads its configuration
(:func:`run_provenance`, called from ``workflow/rules/common.smk``), and handed to every job in the
environment variable :data:`PROVENANCE_ENV` as JSON.  It holds

- ``flexstudy``: the package version (``flexstudy.__version__``);
- ``git``: the commit of the workflow's source tree and whether the tree had changes
  (``{"commit": ..., "dirty": ...}``), or None outside a git repository;
- ``config_sha256``: the SHA-256 of the configuration as the run read it (canonical JSON, keys
  sorted; before any default is filled in);
- ``engine``: the engine settings every arm's ``numerics`` starts from
  (:data:`flexstudy.models.arms.NUMERICS_DEFAULTS`) and the kernel sizes compiled on their own;
- ``versions``: Python, numpy, scipy, numba, pandas and pyarrow.

:func:`job_provenance` adds what depends on the job: the rule's name and the arm files the written
table depends on, each with its SHA-256 and its effective ``numerics`` (the engine settings of that
arm).  A job depends on an arm file when the file is one of its inputs, or when one of its Parquet
inputs depends on it (read from that file's provenance), so tables built from other tables name the
arm files they derive from.  :func:`flexstudy.io.write_parquet` stores the result under the schema
metadata key ``flexstudy.provenance``; :func:`read_provenance` reads it back.

Nothing here holds a time stamp or an absolute path: files written at the same commit from the same
inputs are byte-identical.  Outside the workflow (a notebook calling :func:`flexstudy.io.write_parquet`),
the provenance holds the package and library versions only.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from ._version import __version__

__all__ = ["PROVENANCE_ENV", "PROVENANCE_KEY", "run_provenance", "job_provenance", "read_provenance",
           "git_state", "file_sha256", "config_sha256", "library_versions", "producer_of", "manifest_table", "result_files"]

#: environment variable carrying the run's provenance (JSON) from the workflow to its jobs
PROVENANCE_ENV = "FLEXSTUDY_PROVENANCE"
#: Parquet schema metadata key of the provenance
PROVENANCE_KEY = b"flexstudy.provenance"

_LIBRARIES = ("numpy", "scipy", "numba", "pandas", "pyarrow")


def file_sha256(path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def config_sha256(config) -> str:
    """SHA-256 (hex) of a configuration: canonical JSON, keys sorted, compact separators."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str, ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def git_state(root) -> dict | None:
    """``{"commit": <hex>, "dirty": <bool>}`` of the git work tree holding ``root``, or None when
    ``root`` is not in a git repository or git is not installed.  ``dirty`` is True when a tracked
    file differs from the commit or an untracked file that is not ignored exists."""
    def _git(*args):
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30)

    try:
        head = _git("rev-parse", "HEAD")
        if head.returncode != 0:
            return None
        status = _git("status", "--porcelain")
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": head.stdout.strip(), "dirty": status.returncode != 0 or bool(status.stdout.strip())}


@functools.cache
def library_versions() -> dict:
    """Versions of Python and of the numerical libraries results depend on."""
    out = {"python": platform.python_version()}
    for name in _LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _label(path: Path, roots) -> str:
    """A path as it may be written into a result: relative to the first of ``roots`` holding it,
    else the file name (never an absolute path)."""
    for root in roots:
        if path.is_relative_to(root):
            return path.relative_to(root).as_posix()
    return path.name


def run_provenance(config: dict, arms: dict, root, engine: dict | None = None) -> dict:
    """The provenance of one workflow run (see the module's docstring).

    Parameters
    ----------
    config : dict
        The configuration as read (before defaults are filled in).
    arms : dict
        ``{arm file path: numerics}``: every arm file the run reads, with the effective engine
        settings of its arm (``arm.numerics``); ``numerics`` may be None where the run builds no
        arm from the file itself (a sweep's base arm).
    root : path
        The workflow's folder (``workflow.basedir``): the git state is read there; arm files under it
        or under the working directory are named relative to it.
    engine : dict, optional
        The engine settings of the run (the workflow gives the defaults every arm's ``numerics``
        starts from, :data:`flexstudy.models.arms.NUMERICS_DEFAULTS`, and the kernel sizes compiled
        on their own, :func:`flexstudy.engine.kernels.specialised_sizes`).
    """
    root = Path(root).resolve()
    roots = (Path.cwd().resolve(), root)
    files = {}
    for path, numerics in arms.items():
        p = Path(path).resolve()
        files[str(p)] = {"file": _label(p, roots), "sha256": file_sha256(p),
                         "numerics": None if numerics is None else dict(numerics)}
    return {
        "flexstudy": __version__,
        "git": git_state(root),
        "config_sha256": config_sha256(config),
        "engine": dict(engine or {}),
        "versions": library_versions(),
        "arm_files": files,
    }


def _snakemake_job():
    """The ``snakemake`` object of the Snakemake script running in this process, or None.

    Snakemake runs a ``script:`` as the main module with a global ``snakemake`` (its inputs,
    outputs, params and rule); reading it here lets every rule's tables carry their provenance
    without the scripts passing anything."""
    main = sys.modules.get("__main__")
    job = getattr(main, "snakemake", None)
    return job if job is not None and hasattr(job, "input") and hasattr(job, "rule") else None


def job_provenance() -> dict:
    """The provenance of a table written now (see the module's docstring): the run's, from
    :data:`PROVENANCE_ENV`, with the job's rule and arm files; outside a workflow run, the package
    and library versions."""
    raw = os.environ.get(PROVENANCE_ENV)
    run = json.loads(raw) if raw else {"flexstudy": __version__, "versions": library_versions()}
    arm_files = run.pop("arm_files", {})
    job = _snakemake_job()
    if job is None or not raw:
        return run
    arms = {}
    for f in job.input:
        f = str(f)
        entry = arm_files.get(str(Path(f).resolve()))
        if entry is not None:
            arms[entry["file"]] = {k: v for k, v in entry.items() if k != "file"}
        elif f.endswith(".parquet") and os.path.exists(f):
            arms.update(read_provenance(f).get("arms", {}))
    return {**run, "rule": str(job.rule), "arms": dict(sorted(arms.items()))}


def read_provenance(path) -> dict:
    """The provenance stored in a Parquet file's schema metadata (``{}`` if it has none)."""
    import pyarrow.parquet as pq

    meta = pq.read_schema(path).metadata or {}
    raw = meta.get(PROVENANCE_KEY)
    return json.loads(raw) if raw else {}


def producer_of(rules, path) -> str | None:
    """The name of the first rule among ``rules`` (Snakemake rule objects) whose outputs match
    ``path``, or None."""
    for rule in rules:
        if rule.is_producer(str(path)):
            return rule.name
    return None


def manifest_table(files, rules: dict):
    """The manifest of a run's result files: one row per file, sorted by path.

    Parameters
    ----------
    files : iterable of str
        Result files, as the workflow names them (relative to its working directory).
    rules : dict
        ``{file: name of the rule that wrote it}``.

    Returns
    -------
    DataFrame
        Columns ``path``, ``rule``, ``bytes`` and ``sha256`` (hex digest of the file's bytes).
    """
    import pandas as pd

    rows = [{"path": Path(f).as_posix(), "rule": rules.get(str(f)), "bytes": os.path.getsize(f), "sha256": file_sha256(f)}
            for f in sorted(set(map(str, files)))]
    return pd.DataFrame(rows, columns=["path", "rule", "bytes", "sha256"])


def result_files(rules, targets, prefix: str = "results/") -> list:
    """``targets`` and every file under ``prefix`` that the rules making them write or read.

    A rule without wildcards in its outputs runs as one job that writes all its outputs: when one of
    them is among the files so far, all of them are, and so are its inputs under ``prefix`` that are
    named in the rule (not computed by a function); repeated until nothing is added.  Rules with
    wildcards add nothing beyond the targets that name their files.

    Parameters
    ----------
    rules : iterable
        Snakemake rule objects (``workflow.rules``).
    targets : list of str
    """
    files = list(dict.fromkeys(map(str, targets)))
    have = set(files)
    concrete = []
    for rule in rules:
        if rule.has_wildcards():
            continue
        outs = [str(f) for f in rule.output if isinstance(f, str)]
        ins = [str(f) for f in rule.input if isinstance(f, str) and str(f).startswith(prefix)]
        if outs:
            concrete.append((outs, ins))
    grown = True
    while grown:
        grown = False
        for outs, ins in concrete:
            if have.isdisjoint(outs):
                continue
            for f in outs + ins:
                if f not in have and f.startswith(prefix):
                    have.add(f)
                    files.append(f)
                    grown = True
    return files
