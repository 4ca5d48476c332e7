"""Benchmark: the symbolic derivation and the compiled equations of chain arms (``model: chain``).

Run from the repository root::

    python benchmarks/chain_bench.py [--reps N]

For each chain arm of ``config/arms`` it measures

* the derivation (SymPy: kinematics, Kane's equations, linearization, code generation) from
  scratch, with an empty cache (one run; SymPy imported before, its import timed apart);
* loading the generated code from the on-disk cache (what every later process does);
* ``linear_matrices`` (M_L, C_L, K_L, h_L) at 1000 time nodes (best of ``--reps``);
* one ``mass`` + ``bias`` call at a single state (what the nonlinear integrators do);
* the Floquet monodromy of one 9-trial L9 batch of PD gains (best of ``--reps``), per
  state and Magnus step, beside the same for the hand-written T-R arm (6 states).

Every time is also printed as a multiple of the reference workload (``reference_workload.py``),
measured before and after the timings (the mean of the two is the divisor).

Targets: derivation of the two-flexible-link chain <= 5 s; M_L..h_L at 1000 times
<= 10 ms; Floquet of the 6-coordinate chains at the engine's usual cost per state.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from reference_workload import best_of, reference_seconds  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ARMS = ROOT / "config" / "arms"
CHAINS = ["single_link_chain", "tr_manipulator_chain", "rr_rigid_flexible", "rr_two_flexible"]


def _l9_gains(arm):
    from flexstudy.design.taguchi import l9_array

    a = arm.n_actuated
    names = arm.gain_names
    design = l9_array(len(names))
    levels = {g: ([1.0, 5.0, 20.0] if g.startswith("kp") else [0.1, 1.0, 5.0]) for g in names}
    return {g: np.array([levels[g][lv] for lv in design[:, j]]) for j, g in enumerate(names)}, a


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    args = ap.parse_args()

    ref0 = reference_seconds()
    t0 = time.perf_counter()
    import sympy  # noqa: F401  (its import is not the derivation's cost)
    sympy_import = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as cache:
        os.environ["FLEXSTUDY_CACHE_DIR"] = cache
        import flexstudy
        from flexstudy.models import symbolic

        rows = []
        for name in CHAINS:
            arm = flexstudy.load_arm(ARMS / f"{name}.yaml")
            symbolic._MEMORY.clear()
            t0 = time.perf_counter()
            arm.equations  # derive (cache empty) and write the cache file
            derive = time.perf_counter() - t0
            symbolic._MEMORY.clear()
            fresh = flexstudy.load_arm(ARMS / f"{name}.yaml")
            t0 = time.perf_counter()
            fresh.equations  # from disk
            load = time.perf_counter() - t0
            t = np.linspace(0.0, 2.0, 1000)
            lin = best_of(lambda: arm.linear_matrices(t, np.pi), max(args.reps, 5))
            q, qd = np.zeros((1, arm.n)), np.ones((1, arm.n))
            one = best_of(lambda: (arm.mass(q), arm.bias(q, qd)), 50)
            gains, _ = _l9_gains(arm)
            res = {}
            fl = best_of(lambda: res.update(r=flexstudy.floquet(arm, np.pi, gains)), args.reps)
            steps = int(res["r"].steps)
            rows.append((name, arm.n, derive, load, lin, one, fl, steps))

        tr = flexstudy.load_arm(ARMS / "tr_manipulator.yaml")
        gains, _ = _l9_gains(tr)
        res = {}
        fl_tr = best_of(lambda: res.update(r=flexstudy.floquet(tr, np.pi, gains)), args.reps)
        per_tr = fl_tr / (2 * tr.n * int(res["r"].steps))

    ref = 0.5 * (ref0 + reference_seconds())
    print(f"reference workload: {ref0:.3f} s before, {ref:.3f} s mean (CPU, best of 3); "
          f"SymPy import {sympy_import:.2f} s")
    print(f"{'arm':24s} {'n':>2s} {'derive s':>9s} {'(x ref)':>7s} {'load s':>7s} {'lin 1000 ms':>11s} "
          f"{'M+b 1 state ms':>14s} {'Floquet L9 s':>12s} {'steps':>6s} {'us/state/step':>13s}")
    for name, n, derive, load, lin, one, fl, steps in rows:
        print(f"{name:24s} {n:2d} {derive:9.2f} {derive / ref:7.2f} {load:7.3f} {1e3 * lin:11.2f} {1e3 * one:14.3f} "
              f"{fl:12.3f} {steps:6d} {1e6 * fl / (2 * n * steps):13.3f}")
    print(f"{'tr_manipulator (hand)':24s} {tr.n:2d} {'':>9s} {'':>7s} {'':>7s} {'':>11s} {'':>14s} {fl_tr:12.3f} "
          f"{int(res['r'].steps):6d} {1e6 * per_tr:13.3f}")
    two = [r for r in rows if r[0] == "rr_two_flexible"][0]
    print(f"reference_s={ref:.3f} derive_two_flexible={two[2]:.2f}s ({two[2] / ref:.2f} x reference) "
          f"lin1000_max={1e3 * max(r[4] for r in rows):.2f}ms ({max(r[4] for r in rows) / ref:.4f} x reference) "
          f"floquet_per_state_step_6coord/tr={max(r[6] / (2 * r[1] * r[7]) for r in rows if r[1] == 6) / per_tr:.2f}")

if __name__ == "__main__":
    main()
