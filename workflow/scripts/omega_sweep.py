"""|rho|max of the uncontrolled arm and of every case's designed gains versus Omega (rule omega_sweep)."""

import numpy as np

from flexstudy import load_arm
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.design.maps import omega_sweep
from flexstudy.design.study import gains_from_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
spec = dict(sm.params.spec)
lo, hi = (float(v) for v in spec["omega_over_pi"])
points = int(spec.get("points", 300))
omegas = np.pi * np.linspace(lo, hi, points)
designed = {case: gains_from_table(read_parquet(f), arm.gain_names) for case, f in zip(sm.params.cases, sm.input.gains)}
log.info("arm %s: %d frequencies Omega/pi in [%g, %g]; designed gains %s", arm.name, points, lo, hi, designed)
df = omega_sweep(arm, omegas, designed, tol=float(spec.get("tol", 1e-7)), logger=log)
none = df[df["controller"] == "none"]
log.info("%d Floquet problems in %.2f s; uncontrolled |rho|max in [%.6g, %.6g]; largest Liouville residual %.2e",
         len(df), df.attrs["seconds"], none["rho_max"].min(), none["rho_max"].max(), df["liouville_residual"].max())
meta = {"arm": arm.name, "omega_over_pi": [lo, hi], "points": points, "designed_gains": designed}
write_parquet(df, sm.output[0], metadata=meta, allow_null=("case",))
