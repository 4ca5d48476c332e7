"""One block of a design-space sweep: its points' analyses, one Parquet file per analysis (rule sweep_block_<sweep>)."""

import os
import time
from pathlib import Path

from flexstudy.io import setup_logging, write_parquet
from flexstudy.sweeps.compute import NULLABLE, compute_block
from flexstudy.sweeps.gradients import gradient_null_ok
from flexstudy.sweeps.spec import resolve_sweep

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
t0 = time.perf_counter()
sw = resolve_sweep(sm.params.sweep, dict(sm.config["sweeps"][sm.params.sweep]), source="config", check=False)
if sw.engine.get("specialise"):
    # a Floquet kernel specialised for this sweep's closed-loop size: compiled once per machine, faster in
    # every later run; bit-identical results (docs/performance.md)
    from flexstudy.models.arms import arm_from_dict
    from flexstudy.engine.kernels import SPECIALISE_ENV, specialised_sizes

    m = 2 * arm_from_dict(sw.arm_data, sw.arm_file).n
    os.environ[SPECIALISE_ENV] = ",".join(str(k) for k in sorted(specialised_sizes() | {m}))
    log.info("engine.specialise: %s = %s", SPECIALISE_ENV, os.environ[SPECIALISE_ENV])
store = Path(sm.output[0]).parent.parent / "_store"
res = compute_block(sw, list(sm.params.points), store=store, logger=log)
meta = {"sweep": sw.name, "block": sm.wildcards.block, "points": len(sm.params.points), "computed": res["_computed"],
        "settings": sm.params.settings}
for an, path in zip(sw.analyses, sm.output):
    write_parquet(res[an], path, metadata={**meta, "analysis": an}, allow_null=NULLABLE,
                  null_ok=gradient_null_ok(res[an]))
log.info("block %s: %d points (%d computed, %d from the store) in %.2f s", sm.wildcards.block, len(sm.params.points),
         res["_computed"], len(sm.params.points) - res["_computed"], time.perf_counter() - t0)
