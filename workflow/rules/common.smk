# Configuration checks, the study lookups of the rules and every target list; everything here runs
# before any job is scheduled.  The DAG depends on the configuration only (never on which files exist).
import os
import sys
from pathlib import Path

import flexstudy.config as fcfg
from flexstudy.errors import ConfigError
from flexstudy.papers.reference import PAPERS
from flexstudy.plots.labels import arm_labels
from flexstudy.plots.registry import figure_kind
from flexstudy.tables import TABLE_KINDS
from flexstudy.validation import parameter_units

# one BLAS / OpenMP thread per job, so `-j2` uses two cores
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

_ROOT = Path(workflow.basedir)
_SOURCES = ", ".join(str(p) for p in (getattr(workflow, "configfiles", None) or ["config/config.yaml"]))


def _arm_path(p):
    """Arm files are looked up relative to the working directory, then to the workflow root."""
    p = Path(p)
    return p if p.is_absolute() or p.exists() else _ROOT / p


for _sid, _study in config.get("studies", {}).items() if isinstance(config.get("studies"), dict) else []:
    if isinstance(_study, dict) and isinstance(_study.get("arm"), str):
        _study["arm"] = str(_arm_path(_study["arm"]))

for _name, _swp in config.get("sweeps", {}).items() if isinstance(config.get("sweeps"), dict) else []:
    if isinstance(_swp, dict) and isinstance(_swp.get("arm"), str):
        _swp["arm"] = str(_arm_path(_swp["arm"]))

try:
    ARMS = fcfg.check_config(config, source=_SOURCES, root=_ROOT)
    SWEEPS = fcfg.check_sweeps(config, source=_SOURCES, root=_ROOT)
except ConfigError as _err:
    sys.stderr.write(f"flexstudy: invalid configuration: {_err}\n")
    sys.exit(1)

validate(config, str(_ROOT / "workflow" / "schemas" / "config.schema.json"))
STUDIES = config.get("studies", {})
if SWEEPS:
    import flexstudy.sweeps as fsw

    SWEEP_BLOCKS = {_n: fsw.sweep_blocks(_s) for _n, _s in SWEEPS.items()}
    SWEEP_SETTINGS = {_n: fsw.settings_hash(_s) for _n, _s in SWEEPS.items()}
else:
    SWEEP_BLOCKS, SWEEP_SETTINGS = {}, {}


def sweep_figure_specs(name):
    import flexstudy.sweeps as fsw

    return fsw.figure_specs(SWEEPS[name])



wildcard_constraints:
    study="[a-z0-9_]+",
    case="[a-z0-9_]+",


# -- lookups ---------------------------------------------------------------------------------------


def arm_file(study):
    return STUDIES[study]["arm"]


def case_settings(study, case):
    return fcfg.resolve_study(STUDIES[study], case)


def paper_gains(study, case):
    ref = PAPERS.get(STUDIES[study].get("reference"), {})
    return ref.get("gains", {}).get(case)


def study_of(kind, name):
    for sid, st in STUDIES.items():
        if name in st.get(kind, {}):
            return sid, st[kind][name]
    raise ValueError(f"no study defines {kind} {name!r}")


def hifi_arm(wildcards):
    """The arm file of a `hifi` case, once Exudyn is known to be there: without it (and without
    `--sdm conda`, whose environment envs/hifi.yaml brings it) a run stops at the DAG, before any
    job; a dry run (`-n`) still shows the plan."""
    import importlib.util

    from snakemake.exceptions import WorkflowError
    from snakemake_interface_executor_plugins.settings import DeploymentMethod

    with_conda = DeploymentMethod.CONDA in workflow.deployment_settings.deployment_method
    if not with_conda and not workflow.dryrun and importlib.util.find_spec("exudyn") is None:
        raise WorkflowError(
            "flexstudy: the target `hifi` needs Exudyn, which is not installed: "
            "`pip install exudyn==1.13.6` (or run with `--sdm conda`, environment workflow/envs/hifi.yaml)"
        )
    return arm_file(wildcards.study)


def has_transient(study, case):
    return case_settings(study, case)["transient"] is not None


def cases_of(sids):
    """(study, case) pairs of the given studies, in configuration order."""
    return [(sid, cid) for sid in sids for cid in STUDIES[sid]["cases"]]


def case_files(stage, pairs):
    return [f"results/{sid}/{stage}/{cid}.parquet" for sid, cid in pairs]


# studies taking part in the optional analyses
MAP_STUDIES = [sid for sid, st in STUDIES.items() if "stability_map" in st]
SWEEP_STUDIES = [sid for sid, st in STUDIES.items() if "omega_sweep" in st]
# the nonlinear check: a study's `nonlinear: {enabled, max_periods, rtol, atol}` is optional; absent means
# enabled (the schema's default) with the settings of flexstudy.nonlinear.nonlinear_settings, which the
# job applies (importing flexstudy.nonlinear here would cost scipy.integrate on every DAG build)
VERIFICATION_STUDIES = [sid for sid, st in STUDIES.items() if (st.get("nonlinear") or {}).get("enabled", True)]
VERIFICATION_CASES = cases_of(VERIFICATION_STUDIES)
# model fidelity: every study whose arm is a single_link model, unless `fidelity: {enabled: false}`
FIDELITY_STUDIES = [
    sid
    for sid, st in STUDIES.items()
    if ARMS[sid].kind == "single_link" and (st.get("fidelity") or {}).get("enabled", True)
]
FIDELITY_CASES = cases_of(FIDELITY_STUDIES)
HIFI_FILES = case_files("hifi", FIDELITY_CASES)


# -- targets ---------------------------------------------------------------------------------------


def study_targets():
    """The compute stages of every case, and the configured tables and figures."""
    out = []
    for sid, st in STUDIES.items():
        out.append(f"results/{sid}/modal_constants.parquet")
        for cid in st["cases"]:
            for stage in ("gains", "floquet", "periodic", "inverse"):
                out.append(f"results/{sid}/{stage}/{cid}.parquet")
            if has_transient(sid, cid):
                out.append(f"results/{sid}/transient/{cid}.parquet")
        for name in st.get("tables", {}):
            out += [f"results/tables/{name}.{ext}" for ext in ("parquet", "md", "html")]
        for name in st.get("figures", {}):
            out.append(f"results/figures/{name}.png")
    return out


def maps_targets():
    """Stability maps per case and Omega sweeps per study, with their figures."""
    out = []
    for sid in MAP_STUDIES:
        out += case_files("stability", cases_of([sid]))
    out += [f"results/{sid}/omega_sweep.parquet" for sid in SWEEP_STUDIES]
    for sid in STUDIES:
        out += map_figure_outputs(sid)
    return out


def verification_targets():
    if not VERIFICATION_CASES:
        return []
    return ["results/tables/verification.parquet", "results/tables/verification.md"]


def fidelity_targets():
    if not FIDELITY_CASES:
        return []
    return case_files("fidelity", FIDELITY_CASES) + [
        "results/tables/fidelity.parquet",
        "results/tables/fidelity.md",
        "results/tables/mode_convergence.parquet",
        "results/tables/mode_convergence.md",
        "results/figures/mode_convergence.png",
    ]


def hifi_targets():
    """The optional high-fidelity reference (target `hifi`, needs Exudyn)."""
    if not FIDELITY_CASES:
        return []
    return HIFI_FILES + ["results/tables/fidelity_hifi.parquet", "results/tables/fidelity_hifi.md"]


def all_targets():
    return study_targets() + maps_targets() + verification_targets() + fidelity_targets()


# -- inputs and params of the table and figure rules -------------------------


TABLE_STUDIES = [sid for sid, st in STUDIES.items() if st.get("tables")]


def table_files(sid):
    """``{table: {input key: file or [files]}}`` of the configured tables of a study (their kinds' inputs)."""
    out = {}
    for name, spec in STUDIES[sid]["tables"].items():
        cases = spec.get("cases", list(STUDIES[sid]["cases"]))
        files = {
            "modal": lambda: f"results/{sid}/modal_constants.parquet",
            "trials": lambda: f"results/{sid}/taguchi/{spec['case']}.parquet",
            "levels": lambda: f"results/{sid}/taguchi_levels/{spec['case']}.parquet",
            "gains": lambda: [f"results/{sid}/gains/{c}.parquet" for c in cases],
            "floquet": lambda: [f"results/{sid}/floquet/{c}.parquet" for c in cases],
        }
        out[name] = {key: files[key]() for key in TABLE_KINDS[spec["kind"]].inputs}
    return out


def table_inputs(sid):
    """Every stage file any configured table of the study reads, once."""
    flat = []
    for keys in table_files(sid).values():
        for f in keys.values():
            flat += f if isinstance(f, list) else [f]
    return list(dict.fromkeys(flat))


def table_params(sid):
    """``{table: {study, spec, cases, rho_d, reference, files}}`` for the tables job of a study."""
    st = STUDIES[sid]
    files = table_files(sid)
    out = {}
    for name, spec in st["tables"].items():
        rho_d = case_settings(sid, spec["case"])["rho_d"] if "case" in spec else None
        out[name] = {"study": sid, "spec": spec, "cases": spec.get("cases", list(st["cases"])), "rho_d": rho_d,
                     "reference": st.get("reference"), "files": files[name]}
    return out


FIGURE_STUDIES = [sid for sid, st in STUDIES.items() if st.get("figures")]


def figure_files(sid):
    """``{figure: {stage: [file per case]}}`` of the configured figures of a study (their kinds' stages)."""
    return {
        name: {s: [f"results/{sid}/{s}/{c}.parquet" for c in spec["cases"]] for s in figure_kind(spec["kind"]).inputs}
        for name, spec in STUDIES[sid]["figures"].items()
    }


def figure_inputs(sid):
    """Every stage file any configured figure of the study reads, once."""
    return list(dict.fromkeys(f for stages in figure_files(sid).values() for files in stages.values() for f in files))


def map_figure_outputs(sid):
    """The figures of a study's stability maps and Omega sweep, in drawing order."""
    out = []
    if sid in MAP_STUDIES:
        out += [f"results/{sid}/figures/stability_{cid}.png" for cid in STUDIES[sid]["cases"]]
    if sid in SWEEP_STUDIES:
        out.append(f"results/{sid}/figures/omega_sweep.png")
    return out


def map_figure_inputs(sid):
    out = {}
    if sid in MAP_STUDIES:
        pairs = cases_of([sid])
        out.update(map=case_files("stability", pairs), gains=case_files("gains", pairs),
                   levels=case_files("taguchi_levels", pairs))
    if sid in SWEEP_STUDIES:
        out["sweep"] = f"results/{sid}/omega_sweep.parquet"
    return out


def map_figure_params(sid):
    cases = list(STUDIES[sid]["cases"])
    return {
        "study": sid,
        "labels": arm_labels(ARMS[sid]),
        "cases": {c: case_settings(sid, c) for c in cases},
        "paper_gains": {c: paper_gains(sid, c) for c in cases},
        "stability_map": STUDIES[sid].get("stability_map"),
        "omega_sweep": "omega_sweep" in STUDIES[sid],
    }
