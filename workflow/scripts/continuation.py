"""Pseudo-arclength continuation of a periodic orbit with its bifurcations (rule continuation_<study>_<name>)."""

import numpy as np

from flexstudy import load_arm
from flexstudy.design.study import gains_from_table
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.response.continuation import arm_continuation
from flexstudy.validity import NULLABLE as VALIDITY_NULLABLE

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
spec = dict(sm.params.spec)
gains = dict(spec["gains"]) if "gains" in spec else gains_from_table(read_parquet(sm.input.gains), arm.gain_names)
branch = arm_continuation(arm, np.pi * sm.params.omega_over_pi, gains, spec["parameter"], spec,
                          orbit=dict(sm.params.orbits), source=sm.params.source, validity=sm.config.get("validity"),
                          logger=log)
meta = {"arm": arm.name, "continuation": sm.params.name, "parameter": spec["parameter"], "stop": branch.stop,
        "gains": gains}
# stress_ratio is null where the arm file gives no yield strength
write_parquet(branch.points, sm.output.branch, metadata=meta, allow_null=VALIDITY_NULLABLE)
write_parquet(branch.bifurcations, sm.output.bifurcations, metadata=meta)
