"""Nonlinear closed loops settled on their periodic orbits, from the linear periodic states, every case
of a study (rule nonlinear_<study>; one file per case)."""

import time

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.response.nonlinear import nonlinear_settings, nonlinear_table
from flexstudy.design.study import gains_from_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
s = nonlinear_settings({"nonlinear": dict(sm.params.nonlinear)})
units = {"x_E": "m", "y_E": "m", **{f"tau{j + 1}": u for j, u in enumerate(arm.force_units)}}
for c, gains_file, periodic_file, out in zip(sm.params.cases, sm.input.gains, sm.input.periodic, sm.output):
    gains = gains_from_table(read_parquet(gains_file), arm.gain_names)
    start = time.perf_counter()
    table, meta = nonlinear_table(arm, c["omega"], gains, read_parquet(periodic_file), max_periods=s["max_periods"],
                                  rtol=s["rtol"], atol=s["atol"], logger=log)
    log.info("nonlinear simulation, %s: %s (%.2f s)", c["case"], meta, time.perf_counter() - start)
    write_parquet(table, out, metadata={"arm": arm.name, "case": c["case"], **meta, "units": units})
