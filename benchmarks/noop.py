"""What a no-op run costs, next to what Snakemake itself costs for a workflow that does nothing.

Times, alternating, ``--runs`` each (median and minimum), in one process tree:

* ``import``: ``python -c "import snakemake.cli"`` (Snakemake's own import);
* ``trivial``: a no-op of a 30-job workflow with one rule, a script, no config;
* ``trivial+params``: the same with a ``params:`` entry per job.  With pandas installed, Snakemake's
  params rerun trigger imports pandas to serialise the params (``persistence._serialize_param_pandas``),
  so every workflow with params and pandas pays that import;
* ``same shape``: the no-op of a workflow with this workflow's DAG and nothing else, built from the
  dry run of the default config: the same jobs, each a rule with the job's input and output files
  written out and ``touch`` for a command, ``rule all`` with the same inputs; no config, no params,
  no Python.  What Snakemake costs for a DAG of this size;
* ``flexstudy``: a no-op of the default config (run ``snakemake -j2`` first, so nothing is to be done);
* ``flexstudy, no profile``: the same no-op with the workflow profile switched off and its three
  settings given on the command line instead (``--workflow-profile none --rerun-incomplete
  --scheduler greedy``): what reading ``profiles/default`` costs (Snakemake parses its command line
  a second time with the profile's defaults).

Then, in one fresh process that has imported Snakemake's CLI and pandas (as every run has), the
workflow's own start-up steps, each timed once in the order the Snakefile runs them (median of
``--runs`` processes): Snakemake's loading of ``config/config.yaml``, the imports of
``workflow/rules/common.smk``, ``flexstudy.config``'s checks, and ``snakemake.utils.validate``.  The
rest of the difference to the trivial workflow with params is the parse of the rule files, the rules'
definitions and the DAG.

Usage (from the repository root, after a complete run)::

    python benchmarks/noop.py [--runs 7]

Prints the medians and the minima, each ratio to ``import`` (the minimum is the run least disturbed
by other work on the machine), the median of the paired ratios (each run divided by the ``import``
run of the same round, which keeps the ratio meaningful while the machine's speed drifts), and the
reference workload (``reference_workload.py``) before and after.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from reference_workload import reference_seconds

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))

RULES = """
rule all:
    input: expand("out/{{i}}.txt", i=range(30))

rule one:
    output: "out/{{i}}.txt"
{params}    script: "s.py"
"""


def _trivial(folder: Path, params: bool) -> Path:
    folder.mkdir(parents=True)
    extra = '    params: case=lambda w: {"case": w.i, "omega": 2.0}\n' if params else ""
    (folder / "Snakefile").write_text(RULES.format(params=extra))
    (folder / "s.py").write_text('open(snakemake.output[0], "w").write("x")\n')
    subprocess.run([SNAKEMAKE, "-j1", "-q"], cwd=folder, check=True, capture_output=True)
    return folder


def _same_shape(folder: Path) -> Path:
    """A workflow with the default config's DAG (jobs, their input and output files) and nothing else."""
    dry = subprocess.run([SNAKEMAKE, "-n", "-F", "-j2"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    jobs = []
    for block in re.split(r"\n(?=(?:local)?rule \w+:)", dry):
        head = re.match(r"(?:local)?rule (\w+):", block)
        if not head:
            continue
        files = {k: (m.group(1).split(", ") if (m := re.search(rf"\n\s*{k}: (.*)", block)) else []) for k in ("input", "output")}
        jobs.append((head.group(1), files["input"], files["output"]))
    if len(jobs) < 2:
        raise SystemExit(f"could not read the jobs of the dry run:\n{dry[-2000:]}")
    produced = {f for _, _, out in jobs for f in out}
    lines = []
    for i, (name, inp, out) in enumerate(sorted(jobs, key=lambda j: j[0] != "all")):
        lines += [f"rule {name}_{i}:" if name != "all" else "rule all:", "    input:"] + [f"        {f!r}," for f in inp]
        if name != "all":
            lines += ["    output:"] + [f"        {f!r}," for f in out] + ["    shell: 'touch {output}'"]
        lines.append("")
        for f in inp:  # source files (arm files): present, never produced
            if f not in produced and not Path(f).is_absolute():
                (folder / f).parent.mkdir(parents=True, exist_ok=True)
                (folder / f).touch()
    (folder / "Snakefile").write_text("\n".join(lines))
    subprocess.run([SNAKEMAKE, "-j2", "-q"], cwd=folder, check=True, capture_output=True)
    return folder


STEPS = r"""
import json, sys, time
import snakemake.cli, pandas  # what every run has imported before the Snakefile
from snakemake.common.configfile import load_configfile
root = sys.argv[1]
out = {}
t = time.perf_counter(); config = load_configfile(root + "/config/config.yaml"); out["config load"] = time.perf_counter() - t
imports = [ln for ln in open(root + "/workflow/rules/common.smk") if ln.startswith(("import flexstudy", "from flexstudy"))]
t = time.perf_counter()
exec("".join(imports))  # the module-level flexstudy imports of common.smk, as written there
out["imports of common.smk"] = time.perf_counter() - t
import flexstudy.config as fcfg
from flexstudy.models.arms import arm_file_path
for study in config["studies"].values():
    study["arm"] = str(arm_file_path(study["arm"], root))  # as common.smk does
t = time.perf_counter()
fcfg.check_config(config, source="config/config.yaml", root=root); fcfg.check_sweeps(config, root=root)
out["flexstudy checks"] = time.perf_counter() - t
from snakemake.utils import validate
schema = root + "/workflow/schemas/config.schema.json"
t = time.perf_counter()
validate(config, schema)
out["Snakemake's validation"] = time.perf_counter() - t
print(json.dumps(out))
"""


def _steps(runs: int) -> dict:
    """Median seconds of the workflow's own start-up steps, each in a fresh process."""
    import json

    per = []
    for _ in range(runs):
        proc = subprocess.run([sys.executable, "-c", STEPS, str(ROOT)], capture_output=True, text=True, cwd=ROOT)
        if proc.returncode != 0:
            raise SystemExit(f"start-up steps failed:\n{proc.stderr[-2000:]}")
        per.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return {k: statistics.median(p[k] for p in per) for k in per[0]}


def _time(cmd, cwd) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    ref0 = reference_seconds()
    with tempfile.TemporaryDirectory() as tmp:
        cases = {
            "import": ([sys.executable, "-c", "import snakemake.cli"], ROOT),
            "trivial": ([SNAKEMAKE, "-j2", "-q"], _trivial(Path(tmp) / "plain", False)),
            "trivial+params": ([SNAKEMAKE, "-j2", "-q"], _trivial(Path(tmp) / "params", True)),
            "same shape": ([SNAKEMAKE, "-j2", "-q"], _same_shape(Path(tmp) / "shape")),
            "flexstudy": ([SNAKEMAKE, "-j2", "-q"], ROOT),
            "flexstudy, no profile": ([SNAKEMAKE, "-j2", "-q", "--workflow-profile", "none", "--rerun-incomplete",
                                       "--scheduler", "greedy"], ROOT),
        }
        out = _time(*cases["flexstudy"])  # warm-up, and the check that nothing is to be done
        times = {k: [] for k in cases}
        for _ in range(args.runs):
            for k, (cmd, cwd) in cases.items():
                times[k].append(_time(cmd, cwd))
    ref1 = reference_seconds()
    med = {k: statistics.median(v) for k, v in times.items()}
    low = {k: min(v) for k, v in times.items()}
    print(f"reference workload: {ref0:.3f} s before, {ref1:.3f} s after (warm-up no-op {out:.2f} s)")
    paired = {k: statistics.median(a / b for a, b in zip(v, times["import"])) for k, v in times.items()}
    for k, m in med.items():
        print(f"{k:22s} median {m:6.3f} s  ({m / med['import']:.2f} x import)"
              f"   minimum {low[k]:6.3f} s  ({low[k] / low['import']:.2f} x import)"
              f"   paired {paired[k]:.2f} x import")
    base = med["trivial+params"]
    print(f"flexstudy / trivial+params: {med['flexstudy'] / base:.2f}")
    steps = _steps(args.runs)
    print(f"flexstudy - trivial+params: {med['flexstudy'] - base:.3f} s, of which:")
    for k, v in steps.items():
        print(f"  {k:30s} {v:6.3f} s")
    print(f"  {'rule files, rules and DAG':30s} {med['flexstudy'] - base - sum(steps.values()):6.3f} s (the rest)")


if __name__ == "__main__":
    main()
