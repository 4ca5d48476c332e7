# Configuration checks, the study lookups of the rules and every target list; everything here runs
# before any job is scheduled.  The DAG depends on the configuration only (never on which files exist).
import json
import os
import sys
from pathlib import Path

import flexstudy.config as fcfg
import flexstudy.provenance as fprov
from flexstudy.provenance import producer_of, result_files
from flexstudy.engine.kernels import specialised_sizes
from flexstudy.models.arms import NUMERICS_DEFAULTS, arm_file_path
from flexstudy.errors import ConfigError
from flexstudy.report.plots.labels import arm_labels
from flexstudy.plan import Plan
from flexstudy.report.tables import TABLE_KINDS
from flexstudy.validation import parameter_units

# one BLAS / OpenMP thread per job, so `-j2` uses two cores
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

# the workflow's own folder (the one holding the Snakefile), also when it is used as a module of
# another workflow, whose main Snakefile lives elsewhere
_ROOT = Path(workflow.current_basedir.get_path_or_uri(secret_free=False)).resolve().parents[1]
# every job imports flexstudy from this workflow's own source folder (the library of the same checkout as
# the rules, also in a conda environment of workflow/envs, which installs the dependencies only)
_PATH_VAR = "PYTHONPATH"
if (_ROOT / "src" / "flexstudy").is_dir():
    os.environ[_PATH_VAR] = os.pathsep.join([str(_ROOT / "src"), *filter(None, [os.environ.get(_PATH_VAR)])])
_SOURCES = ", ".join(str(p) for p in (getattr(workflow, "configfiles", None) or ["config/config.yaml"]))

# the configuration's digest is taken as read, before paths are resolved and defaults filled in
_CONFIG_SHA256 = fprov.config_sha256(config)

# arm files are looked up relative to the working directory, then to the workflow root
for _sid, _study in config.get("studies", {}).items() if isinstance(config.get("studies"), dict) else []:
    if isinstance(_study, dict) and isinstance(_study.get("arm"), str):
        _study["arm"] = str(arm_file_path(_study["arm"], _ROOT))

for _name, _swp in config.get("sweeps", {}).items() if isinstance(config.get("sweeps"), dict) else []:
    if isinstance(_swp, dict) and isinstance(_swp.get("arm"), str):
        _swp["arm"] = str(arm_file_path(_swp["arm"], _ROOT))

try:
    ARMS = fcfg.check_config(config, source=_SOURCES, root=_ROOT)
    SWEEPS = fcfg.check_sweeps(config, source=_SOURCES, root=_ROOT)
except ConfigError as _err:
    sys.stderr.write(f"flexstudy: invalid configuration: {_err}\n")
    sys.exit(1)

# Snakemake's validation of the config, which also fills in the schema's defaults
validate(config, str(_ROOT / "workflow" / "schemas" / "config.schema.json"))

# The run's provenance (flexstudy.provenance), once per run: every job inherits it in the environment
# and flexstudy.io.write_parquet stores it, with the job's rule and arm files, in every Parquet file.
_ARM_FILES = {str(a.source): a.numerics for a in ARMS.values()}
_ARM_FILES.update({str(s.arm_file): None for s in SWEEPS.values() if str(s.arm_file) not in _ARM_FILES})
PROVENANCE = fprov.run_provenance(config, _ARM_FILES, _ROOT, engine={
    "numerics_defaults": NUMERICS_DEFAULTS, "specialised_sizes": sorted(specialised_sizes())})
PROVENANCE["config_sha256"] = _CONFIG_SHA256
os.environ[fprov.PROVENANCE_ENV] = json.dumps(PROVENANCE, sort_keys=True)
STUDIES = config.get("studies", {})
if SWEEPS:
    import flexstudy.sweeps.spec as fsw

    SWEEP_BLOCKS = {_n: fsw.sweep_blocks(_s) for _n, _s in SWEEPS.items()}
    SWEEP_SETTINGS = {_n: fsw.settings_hash(_s) for _n, _s in SWEEPS.items()}
else:
    SWEEP_BLOCKS, SWEEP_SETTINGS = {}, {}


def caption_file(key, text):
    """The path of a report caption holding ``text`` (reStructuredText), for one report entry.

    Snakemake renders one caption file per entry, and a job's entries share its context, so an
    entry's own caption is a file of its own: written under .snakemake/flexstudy/captions/ of the
    working directory at every parse (only when its text changed), from the configuration."""
    path = Path(".snakemake", "flexstudy", "captions", f"{key}.rst").resolve()
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return str(path)


def sweep_figure_specs(name):
    import flexstudy.sweeps.spec as fsw

    return fsw.figure_specs(SWEEPS[name])



wildcard_constraints:
    study="[a-z0-9_]+",
    case="[a-z0-9_]+",


# -- lookups, targets, inputs and params: flexstudy.plan.Plan (the files the configuration produces and
# reads, from the configuration only); the names below are what the rule files use

PLAN = Plan(STUDIES, ARMS)
arm_file = PLAN.arm_file
case_settings = PLAN.case_settings
paper_gains = PLAN.paper_gains
study_of = PLAN.study_of
has_transient = PLAN.has_transient
cases_of = PLAN.cases_of
case_files = PLAN.case_files
all_targets = PLAN.all_targets
hifi_targets = PLAN.hifi_targets
table_inputs = PLAN.table_inputs
table_params = PLAN.table_params
figure_files = PLAN.figure_files
figure_inputs = PLAN.figure_inputs
map_figure_outputs = PLAN.map_figure_outputs
map_figure_inputs = PLAN.map_figure_inputs
map_figure_params = PLAN.map_figure_params
design_targets = PLAN.design_targets
MAP_STUDIES = PLAN.map_studies
SWEEP_STUDIES = PLAN.sweep_studies
VERIFICATION_STUDIES = PLAN.verification_studies
VERIFICATION_CASES = PLAN.verification_cases
FIDELITY_STUDIES = PLAN.fidelity_studies
CLOSED_LOOP_MODE_STUDIES = PLAN.closed_loop_mode_studies
FIDELITY_CASES = PLAN.fidelity_cases
HIFI_FILES = PLAN.hifi_files
TABLE_STUDIES = PLAN.table_studies
FIGURE_STUDIES = PLAN.figure_studies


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
            "`pip install exudyn==1.13.6` (the package's extra `hifi`; or run with `--sdm conda`, "
            "environment workflow/envs/hifi.yaml)"
        )
    return arm_file(wildcards.study)
