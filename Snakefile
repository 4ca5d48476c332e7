# flexstudy: dynamic stability and inverse dynamics of flexible-link manipulators.
# `snakemake -j2` regenerates every study of config/config.yaml under results/;
# `snakemake -j2 --configfile my_studies.yaml` runs exactly the studies of my_studies.yaml instead.
import gc
import os

from snakemake.utils import min_version, validate

min_version("9.0")

# Everything Snakemake allocated at start-up lives for the whole run: freezing it spares the
# collector from re-scanning it.  The collector is paused while the rule files are read (they
# allocate much and free little) and resumed at the end of this file, before the DAG is built.
gc.freeze()
gc.disable()


# The default studies are read only when no config file names studies: a `configfile:` directive
# would be merged with the user's --configfile, scheduling the papers' studies as well.
if "studies" not in config and "sweeps" not in config:

    configfile: os.path.join(workflow.basedir, "config", "config.yaml")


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


rule all:
    default_target: True
    input:
        all_targets(),
        design_targets(),
        orbit_targets(),
        rules.summary.output if STUDIES else [],
        sweep_targets(),


# what the rule files allocated lives for the whole run as well: frozen too, so the collections of
# the DAG build and of the run do not scan it again
gc.freeze()
gc.enable()
