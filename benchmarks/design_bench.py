"""Benchmark: cost of the design analyses (gain schedule, robustness, fastest decay) on one core.

Run from the repository root::

    python benchmarks/design_bench.py [--reps 3]

Measures, with BLAS/OpenMP pinned to one thread (best of ``--reps`` runs, CPU and wall time):

* a 40-point gain schedule of the single-link arm, Omega/pi from 2 to 12, rho_d = 0.3, seeded from
  the Taguchi design at 2 pi (the seed design is computed first and not timed);
* 1000 robustness samples (E +-10 %, payload 0..0.2 kg or 0..0.01 kg, joint drag +-50 %) of one
  designed case per arm: single-link 10 pi, T-R pi (its Taguchi design computed first, not timed);
* the fastest-decay search of those two cases with small fixed budgets (single-link 16 Sobol points, 2 starts,
  30 iterations; T-R 1 start, 5 iterations; no polish).

Targets: schedule <= 10 s, 1000 samples <= 2 s per case.  The last line is
``schedule_s=<x> robustness_sl_s=<y> robustness_tr_s=<z>`` (best CPU seconds).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import flexstudy  # noqa: E402
from flexstudy.design.fastest import fastest_table  # noqa: E402
from flexstudy.design.robustness import robustness_samples, sample_parameters  # noqa: E402
from flexstudy.design.schedule import gain_schedule  # noqa: E402
from flexstudy.design.study import design_gains  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SL_LEVELS = {"kp1": [1.0, 5.0, 25.0], "kd1": [0.5, 7.0, 26.0]}
TR_LEVELS = {"kp1": [0.1, 3.0, 10.0], "kp2": [0.01, 0.2, 25.0], "kd1": [0.01, 5.0, 30.0], "kd2": [0.01, 0.1, 35.0]}


def best(fn, reps):
    cpu, wall, out = [], [], None
    for _ in range(reps):
        c, w = time.process_time(), time.perf_counter()
        out = fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return min(cpu), min(wall), out


def design(arm, cid, omega, rho_d, levels):
    _, lv, g = design_gains(arm, cid, omega, rho_d, levels, 60)
    return {"omega": omega, "rho_d": rho_d, "levels": lv, "rho_max": float(g["rho_max"].iloc[0]),
            "designed": {k: float(g[k].iloc[0]) for k in arm.gain_names}, "gains": {k: float(g[k].iloc[0]) for k in arm.gain_names}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    args = ap.parse_args()
    sl = flexstudy.load_arm(ROOT / "config" / "arms" / "single_link.yaml")
    tr = flexstudy.load_arm(ROOT / "config" / "arms" / "tr_manipulator.yaml")
    seed = design(sl, "2pi", 2 * math.pi, 0.3, SL_LEVELS)
    omegas = math.pi * np.linspace(2.0, 12.0, 40)
    cpu_s, wall_s, sch = best(lambda: gain_schedule(sl, omegas, 0.3, SL_LEVELS, cases={"2pi": seed}), args.reps)
    print(f"schedule, single-link, 40 points: {cpu_s:.3f} s CPU ({wall_s:.3f} s wall); "
          f"{int(sch['converged'].sum())}/40 meet rho_d, {int(sch['evaluations'].sum())} gain sets evaluated")
    res = {}
    for name, arm, cid, w, rho_d, levels, spec in (
        ("sl", sl, "10pi", 10 * math.pi, 0.4, SL_LEVELS,
         {"youngs_modulus": {"relative": 0.1}, "payload_mass": {"range": [0.0, 0.2]}, "drag": {"relative": 0.5}}),
        ("tr", tr, "1pi", math.pi, 0.4, TR_LEVELS,
         {"youngs_modulus": {"relative": 0.1}, "payload_mass": {"range": [0.0, 0.01]}, "drag_1": {"relative": 0.5},
          "drag_2": {"relative": 0.5}}),
    ):
        d = design(arm, cid, w, rho_d, levels)
        vals = sample_parameters(arm, spec, 1000, seed=1)
        cpu_r, wall_r, df = best(lambda: robustness_samples(arm, w, {"designed": d["designed"]}, vals, rho_d), args.reps)
        res[name] = cpu_r
        print(f"robustness, {arm.name} {cid}, 1000 samples: {cpu_r:.3f} s CPU ({wall_r:.3f} s wall); "
              f"P(meets rho_d) = {df['meets_target'].mean():.3f}, steps {df['steps'].min()}..{df['steps'].max()}")
        kw = {"box": {"kp1": (0.5, 1000.0), "kd1": (0.1, 100.0)}, "candidates": 16, "starts": 2, "maxiter": 30} \
            if name == "sl" else {"box": {"kp1": (0.1, 30.0), "kp2": (0.01, 30.0), "kd1": (0.01, 40.0),
                                          "kd2": (0.01, 40.0)}, "candidates": 0, "starts": 1, "maxiter": 5}
        cpu_f, wall_f, ft = best(lambda: fastest_table(arm, {cid: d}, **kw), 1)
        print(f"fastest decay, {arm.name} {cid}: {cpu_f:.3f} s CPU ({wall_f:.3f} s wall); rho_min = "
              f"{ft['rho_min'].iloc[0]:.6g} ({int(ft['evaluations'].iloc[0])} gain sets)")
    print(f"schedule_s={cpu_s:.3f} robustness_sl_s={res['sl']:.3f} robustness_tr_s={res['tr']:.3f}")


if __name__ == "__main__":
    main()
