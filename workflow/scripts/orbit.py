"""The closed loop's own periodic orbit of every design case of a study and its multipliers (rule orbits_<study>)."""

from flexstudy import load_arm
from flexstudy.design.study import gains_from_table
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.response.orbits import orbit_case
from flexstudy.validity import NULLABLE as VALIDITY_NULLABLE

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
for c, gains_file, periodic_file, orbit_file, paths_file in zip(sm.params.cases, sm.input.gains, sm.input.periodic,
                                                                sm.output.orbits, sm.output.paths):
    gains = gains_from_table(read_parquet(gains_file), arm.gain_names)
    summary, paths = orbit_case(arm, c["omega"], gains, read_parquet(periodic_file), sm.params.study, c["case"],
                                dict(sm.params.orbits), logger=log, validity=sm.config.get("validity"))
    meta = {"arm": arm.name, "case": c["case"], "units": {"omega": "rad/s", "sigma": "1/s", "peak_deflection_m": "m",
                                                           **{f"peak_tau{j + 1}": u for j, u in enumerate(arm.force_units)}}}
    # multiplier_error / x0_error are null where the orbit did not converge (`reason` says why)
    write_parquet(summary, orbit_file, metadata=meta, allow_null=("multiplier_error", "x0_error", *VALIDITY_NULLABLE))
    write_parquet(paths, paths_file, metadata={"arm": arm.name, "case": c["case"], "units": {"t": "s", "w_E": "m"}})
