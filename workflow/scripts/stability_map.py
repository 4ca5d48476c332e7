"""|rho|max over a grid of two gains for every case of a study, the other gains at their designed
values (rule stability_maps_<study>; one file per case).

The configured ranges are widened (5 % margin) where the Taguchi path, the designed gains
or the paper's gains fall outside them (flexstudy.design.gain_plane.map_grid).
"""

from flexstudy import load_arm
from flexstudy.design.gain_plane import gain_map
from flexstudy.io import read_parquet, setup_logging, write_parquet
from flexstudy.design.study import gains_from_table

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = setup_logging(sm.log[0])
arm = load_arm(sm.input.arm)
for case, gains_file, levels_file, paper, out in zip(sm.params.cases, sm.input.gains, sm.input.levels,
                                                     sm.params.paper_gains, sm.output):
    designed = gains_from_table(read_parquet(gains_file), arm.gain_names)
    df, meta = gain_map(arm, case, dict(sm.params.spec), designed, read_parquet(levels_file), paper=paper, logger=log)
    write_parquet(df, out, metadata=meta)
