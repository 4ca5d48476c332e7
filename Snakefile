# flexstudy: dynamic stability and inverse dynamics of flexible-link manipulators.
# `snakemake -j2` regenerates every study of config/config.yaml under results/;
# `snakemake -j2 --configfile my_studies.yaml` runs exactly the studies of my_studies.yaml instead.
import os

from snakemake.utils import min_version, validate

min_version("9.0")


# The default studies are read only when no config file names studies: a `configfile:` directive
# would be merged with the user's --configfile, scheduling the papers' studies as well.
if "studies" not in config and "sweeps" not in config:

    configfile: workflow.source_path("config/config.yaml")


# the report (`snakemake --report report.html`) opens on the reproduction at a glance (rule summary)
report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/dynamics.smk"
include: "workflow/rules/reports.smk"
include: "workflow/rules/maps.smk"
include: "workflow/rules/verification.smk"
include: "workflow/rules/fidelity.smk"
include: "workflow/rules/design.smk"
include: "workflow/rules/orbits.smk"
# the sweep rules are made per configured sweep: read only when the configuration has sweeps
if SWEEPS:

    include: "workflow/rules/sweeps.smk"

else:
    sweep_targets = lambda: []  # noqa: E731


# every target of the configuration; the manifest lists them, and every result file they are made from,
# with their digests
RESULTS = [*all_targets(), *design_targets(), *orbit_targets(), *(list(rules.summary.output) if STUDIES else []), *sweep_targets()]


rule all:
    default_target: True
    input:
        RESULTS,
        "results/manifest.parquet",


rule manifest:
    input:
        result_files(workflow.rules, RESULTS),
    output:
        "results/manifest.parquet",
    params:
        rules=lambda w, input: {str(f): producer_of(workflow.rules, f) for f in input},
    log:
        "logs/manifest.log",
    conda:
        "workflow/envs/flexstudy.yaml"
    script:
        "workflow/scripts/manifest.py"
