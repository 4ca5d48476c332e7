"""Cost of |rho|max with its exact gradient against |rho|max alone, in one process, beside the reference workload.

Batches of random gain sets of the single-link arm at 10 pi (and, with ``--chain``, the RR chain at pi):
the value by :func:`flexstudy.engine.stability.floquet`, the value and gradient by
:func:`flexstudy.engine.sensitivity.rho_sensitivity` for the gains alone (G = 2 or 4) and with one arm
parameter (G + 1).  Each timing is the best of ``--repeat`` warm runs, printed with its ratio to
:func:`reference_workload.reference_seconds` measured in the same run.

Usage::

    python benchmarks/sensitivity_cost.py [--points 100] [--repeat 3] [--chain]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from reference_workload import reference_seconds

from flexstudy.engine.sensitivity import rho_sensitivity
from flexstudy.engine.stability import floquet
from flexstudy.models.arms import arm_from_dict, read_yaml

ROOT = Path(__file__).resolve().parents[1]


def _best(fn, repeat):
    fn()  # warm (kernel loading, caches)
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return min(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--chain", action="store_true")
    a = ap.parse_args()
    cases = [("single_link.yaml", 10 * math.pi, {"kp1": (1.0, 500.0), "kd1": (0.3, 50.0)}, "length")]
    if a.chain:
        cases.append(("rr_rigid_flexible.yaml", math.pi, {"kp1": (2.0, 10.0), "kp2": (1.0, 6.0), "kd1": (0.5, 2.0),
                                                          "kd2": (0.2, 1.0)}, "chain[1].body.length"))
    ref = reference_seconds()
    print(f"reference_workload_s={ref:.3f}")
    for fname, omega, ranges, par in cases:
        data = read_yaml(ROOT / "config" / "arms" / fname)
        arm = arm_from_dict(data)
        rng = np.random.default_rng(7)
        gains = {k: np.exp(rng.uniform(np.log(lo), np.log(hi), a.points)) for k, (lo, hi) in ranges.items()}
        names = list(ranges)
        tv = _best(lambda: floquet(arm, omega, gains), a.repeat)
        tg = _best(lambda: rho_sensitivity(data, omega, gains, names), a.repeat)
        tp = _best(lambda: rho_sensitivity(data, omega, gains, names + [par]), a.repeat)
        G = len(names)
        print(f"{fname}: {a.points} points; value {tv:.3f} s ({tv / ref:.2f} ref); value+gradient G={G} {tg:.3f} s "
              f"({tg / ref:.2f} ref, {tg / tv:.2f} x value; target {1 + 0.5 * G:.1f}); G={G + 1} with {par} {tp:.3f} s "
              f"({tp / ref:.2f} ref, {tp / tv:.2f} x value; target {1 + 0.5 * (G + 1):.1f})")


if __name__ == "__main__":
    main()
