# Configuration checks, the study lookups of the rules and every target list; everything here runs
# before any job is scheduled.  The DAG depends on the configuration only (never on which files exist).
import os
import sys
from pathlib import Path

import flexstudy.config as fcfg
from flexstudy.models.arms import arm_file_path
from flexstudy.errors import ConfigError
from flexstudy.report.plots.labels import arm_labels
from flexstudy.plan import Plan
from flexstudy.report.tables import TABLE_KINDS
from flexstudy.validation import parameter_units, remember_validations, remembered

# one BLAS / OpenMP thread per job, so `-j2` uses two cores
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

_ROOT = Path(workflow.basedir)
_SOURCES = ", ".join(str(p) for p in (getattr(workflow, "configfiles", None) or ["config/config.yaml"]))


# arm files are looked up relative to the working directory, then to the workflow root
for _sid, _study in config.get("studies", {}).items() if isinstance(config.get("studies"), dict) else []:
    if isinstance(_study, dict) and isinstance(_study.get("arm"), str):
        _study["arm"] = str(arm_file_path(_study["arm"], _ROOT))

for _name, _swp in config.get("sweeps", {}).items() if isinstance(config.get("sweeps"), dict) else []:
    if isinstance(_swp, dict) and isinstance(_swp.get("arm"), str):
        _swp["arm"] = str(arm_file_path(_swp["arm"], _ROOT))

# the JSON Schema validations below are remembered (flexstudy.validation): a config and arm files that
# passed them are not validated against their schemas again; the other checks run every time
remember_validations()
try:
    ARMS = fcfg.check_config(config, source=_SOURCES, root=_ROOT)
    SWEEPS = fcfg.check_sweeps(config, source=_SOURCES, root=_ROOT)
except ConfigError as _err:
    sys.stderr.write(f"flexstudy: invalid configuration: {_err}\n")
    sys.exit(1)

# Snakemake's validation of the config, which also fills in the schema's defaults; remembered like
# flexstudy's own: a later run of the same config takes the config with its defaults from the memo
_CONFIG_SCHEMA = _ROOT / "workflow" / "schemas" / "config.schema.json"
remembered("snakemake", config, _CONFIG_SCHEMA.read_text(encoding="utf-8"),
           lambda c: validate(c, str(_CONFIG_SCHEMA)), packages=("snakemake", "jsonschema", "referencing"))
STUDIES = config.get("studies", {})
if SWEEPS:
    import flexstudy.sweeps.spec as fsw

    SWEEP_BLOCKS = {_n: fsw.sweep_blocks(_s) for _n, _s in SWEEPS.items()}
    SWEEP_SETTINGS = {_n: fsw.settings_hash(_s) for _n, _s in SWEEPS.items()}
else:
    SWEEP_BLOCKS, SWEEP_SETTINGS = {}, {}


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
            "`pip install exudyn==1.13.6` (or run with `--sdm conda`, environment workflow/envs/hifi.yaml)"
        )
    return arm_file(wildcards.study)
