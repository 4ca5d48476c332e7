"""Cost of the sweeps' nearest design rule per design, beside the reference workload.

At ``--points`` random points of the single-link sweep of ``config/sweeps.yaml`` (length, payload,
Omega; sigma_d = -3 1/s), one design each (:func:`flexstudy.design.nearest.nearest_design`): the gain sets
valued per design (and of them with their exact gradient), the batched engine calls, the wall time, the
ln-distance reached and whether it converged.  The times are printed with their ratio to
:func:`reference_workload.reference_seconds` measured in the same run.

The script also runs against an older tree whose rule lived in ``flexstudy.sweeps.compute`` (no
``engine_calls`` in its result: its calls were one per iteration plus one), for a side-by-side count.

Usage::

    python benchmarks/nearest_bench.py [--points 12] [--seed 2026]
"""

from __future__ import annotations

import argparse
import copy
import math
import time
from pathlib import Path

import numpy as np

from reference_workload import reference_seconds

from flexstudy.models.arms import arm_from_dict, read_yaml

try:
    from flexstudy.design.nearest import nearest_design
except ImportError:  # an older tree
    from flexstudy.sweeps.compute import nearest_design

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=12)
    ap.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args(argv)
    sweeps = read_yaml(ROOT / "config" / "sweeps.yaml")["sweeps"]["single_link_length_payload"]
    data0 = read_yaml(ROOT / sweeps["arm"])
    spec = sweeps["analyses"]["design"]
    rng = np.random.default_rng(args.seed)
    pts = [(float(rng.uniform(0.6, 1.2)), float(rng.uniform(0.0, 0.5)), float(rng.choice([2, 4, 6, 8, 10, 12])))
           for _ in range(args.points)]
    # warm: kernels loaded
    nearest_design(arm_from_dict(data0, "warm"), 2 * math.pi, math.exp(-3.0), spec)
    ref0 = reference_seconds()
    rows = []
    t_all = time.perf_counter()
    for length, payload, w_pi in pts:
        data = copy.deepcopy(data0)
        data["parameters"].update(length=length, payload_mass=payload)
        arm = arm_from_dict(data, "bench")
        omega = w_pi * math.pi
        rho_d = math.exp(-3.0 * 2.0 * math.pi / omega)
        t = time.perf_counter()
        r = nearest_design(arm, omega, rho_d, spec)
        dt = time.perf_counter() - t
        calls = r.get("engine_calls", r["iterations"] + 1)
        rows.append((length, payload, w_pi, r["evaluations"], r.get("gradient_evaluations", 0), calls, dt,
                     r["distance_ln"], r["converged"]))
    total = time.perf_counter() - t_all
    ref1 = reference_seconds()
    ref = 0.5 * (ref0 + ref1)
    print("| length m | payload kg | Omega/pi | gain sets | of them with gradient | engine calls | s | distance ln k | converged |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]:.3f} | {r[1]:.3f} | {r[2]:g} | {r[3]} | {r[4]} | {r[5]} | {r[6]:.3f} | {r[7]:.6f} | {r[8]} |")
    ev = np.array([r[3] for r in rows])
    calls = np.array([r[5] for r in rows])
    print(f"\nper design: median {np.median(ev):.0f} gain sets, {np.median(calls):.0f} engine calls; "
          f"{total / len(rows):.3f} s = {total / len(rows) / ref:.2f} x the reference workload ({ref:.3f} s)")
    print(f"gain_sets_median={np.median(ev):.0f} calls_median={np.median(calls):.0f} "
          f"seconds_per_design={total / len(rows):.4f} ratio_to_reference={total / len(rows) / ref:.3f} "
          f"converged={sum(r[8] for r in rows)}/{len(rows)}")


if __name__ == "__main__":
    main()
