"""Benchmark: how the cost of the Floquet engine grows with the size of a study.

Run from the repository root::

    python benchmarks/scaling.py [--quick]

Single thread (BLAS/OpenMP set to 1 before numpy is imported); times are
process CPU seconds (``time.process_time``), best of ``--reps`` where cheap.
It prints, as Markdown tables:

1. stability-map time for 60 x 60, 120 x 120 and 240 x 240 gain grids (tol 1e-7,
   the maps' default) of the single-link arm (Omega = 2 pi, kp1 in [0, 50],
   kd1 in [0, 35]) and of the T-R arm (Omega = pi, kp1 in [0, 20], kd1 in [0, 35],
   kp2 = 0.19, kd2 = 0.089);
2. design time (iterated Taguchi, 60 L9 iterations, tol 1e-10) for 6, 12 and 24
   Omega cases of the single-link arm (Omega/pi evenly in [2, 12], Table II levels,
   rho_d = 0.3);
3. time per monodromy of the 9-trial Table II batch (single-link, 2 pi) and of the
   six non-stiff Table 3 trials (T-R, pi) versus tol = 1e-6 ... 1e-11;
4. time per monodromy versus the number of assumed modes N = 1 ... 4 of the
   single-link arm (Table II batch, 2 pi, tol 1e-10).

``--quick`` skips the 240 x 240 maps and the 24-case design.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import copy  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import flexstudy  # noqa: E402
from flexstudy.models.arms import arm_from_dict, read_yaml  # noqa: E402
from flexstudy.design.maps import stability_map  # noqa: E402
from flexstudy.design.study import design_gains  # noqa: E402
from flexstudy.design.taguchi import l9_array  # noqa: E402

ARM_DIR = Path(__file__).resolve().parent.parent / "config" / "arms"
SL_LEVELS = {"kp1": [1.0, 5.0, 25.0], "kd1": [0.5, 7.0, 26.0]}
TR_LEVELS = {"kp1": [0.1, 3.0, 10.0], "kp2": [0.01, 0.2, 25.0], "kd1": [0.01, 5.0, 30.0], "kd2": [0.01, 0.1, 35.0]}


def l9_gains(levels: dict) -> dict:
    design = l9_array(len(levels))
    return {g: np.asarray(lv, dtype=float)[design[:, i]] for i, (g, lv) in enumerate(levels.items())}


def cpu(fn, reps=1):
    """Best-of-``reps`` process CPU time of ``fn()`` and its last result."""
    best, out = np.inf, None
    for _ in range(reps):
        c = time.process_time()
        out = fn()
        best = min(best, time.process_time() - c)
    return best, out


def section_maps(sl, tr, sizes):
    print("\n### Stability maps (tol 1e-7)\n")
    print("| grid | single-link 2π: CPU s | ms per point | T-R π: CPU s | ms per point | largest error estimate |")
    print("| --- | --- | --- | --- | --- | --- |")
    for n in sizes:
        row, worst = [f"{n} × {n}"], 0.0
        for arm, om, base, xr in ((sl, 2 * np.pi, None, 50.0), (tr, np.pi, {"kp2": 0.19, "kd2": 0.089}, 20.0)):
            t, df = cpu(lambda: stability_map(arm, om, base, "kp1", "kd1", np.linspace(0, xr, n),
                                              np.linspace(0, 35.0, n)))
            worst = max(worst, float(df["rho_max_error_estimate"].max()))
            row += [f"{t:.2f}", f"{1e3 * t / n**2:.3f}"]
        print("| " + " | ".join(row + [f"{worst:.1e}"]) + " |", flush=True)


def section_designs(sl, counts):
    print("\n### Designs (60 L9 iterations each, tol 1e-10)\n")
    print("| Ω cases | CPU s | s per case |")
    print("| --- | --- | --- |")
    for k in counts:
        omegas = np.pi * np.linspace(2.0, 12.0, k)
        t, _ = cpu(lambda: [design_gains(sl, f"c{i}", w, 0.3, SL_LEVELS, 60) for i, w in enumerate(omegas)])
        print(f"| {k} | {t:.2f} | {t / k:.3f} |", flush=True)


def section_tol(sl, tr, tols, reps):
    print("\n### Time per monodromy versus tol (best of %d)\n" % reps)
    print("| tol | single-link 2π (9 trials): ms | mean steps | T-R π (6 non-stiff trials): ms | mean steps |")
    print("| --- | --- | --- | --- | --- |")
    g_sl = l9_gains(SL_LEVELS)
    g_tr = l9_gains(TR_LEVELS)
    keep = g_tr["kd2"] < 1.0  # drop the stiff kd2 = 35 trials (max|eig P| ~ 2.8e5 1/s)
    g_tr = {k: v[keep] for k, v in g_tr.items()}
    for tol in tols:
        row = [f"{tol:.0e}"]
        for arm, om, g in ((sl, 2 * np.pi, g_sl), (tr, np.pi, g_tr)):
            t, r = cpu(lambda: flexstudy.floquet(arm, om, g, tol=tol), reps)
            row += [f"{1e3 * t / r.rho_max.size:.3f}", f"{r.steps_used.mean():.0f}"]
        print("| " + " | ".join(row) + " |", flush=True)


def section_modes(reps):
    print("\n### Time per monodromy versus assumed modes (single-link 2π, Table II batch, tol 1e-10)\n")
    print("| N modes | states | ms per monodromy | mean steps |")
    print("| --- | --- | --- | --- |")
    data = read_yaml(ARM_DIR / "single_link.yaml")
    g = l9_gains(SL_LEVELS)
    for n in (1, 2, 3, 4):
        d = copy.deepcopy(data)
        d.setdefault("modes", {})["count"] = n
        d["modes"].pop("beta_l", None)
        arm = arm_from_dict(d, f"single_link with {n} modes")
        t, r = cpu(lambda: flexstudy.floquet(arm, 2 * np.pi, g), reps)
        print(f"| {n} | {2 * arm.n} | {1e3 * t / 9:.3f} | {r.steps_used.mean():.0f} |", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="skip the 240 x 240 maps and the 24-case design")
    ap.add_argument("--reps", type=int, default=5, help="repetitions of the per-monodromy timings (default 5)")
    args = ap.parse_args(argv)
    print(f"flexstudy {flexstudy.__version__}, numpy {np.__version__}, Python {platform.python_version()}, "
          f"threads=1, CPU seconds")
    sl = flexstudy.load_arm(ARM_DIR / "single_link.yaml")
    tr = flexstudy.load_arm(ARM_DIR / "tr_manipulator.yaml")
    section_tol(sl, tr, [1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11], args.reps)
    section_modes(args.reps)
    section_maps(sl, tr, [60, 120] if args.quick else [60, 120, 240])
    section_designs(sl, [6, 12] if args.quick else [6, 12, 24])


if __name__ == "__main__":
    main()
