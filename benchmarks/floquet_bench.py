"""Benchmark: the flexstudy Floquet engine against a plain scipy DOP853 integration.

Run from the repository root::

    python benchmarks/floquet_bench.py [--budget SECONDS] [--reps N] [--expm-size N] [--map-points N]

For each arm it measures the cost of the monodromy matrices of one 9-trial L9
batch of PD gains:

* single-link arm, Omega = 2 pi, Table II levels (kp1 x kd1 on ``l9_array(2)``);
* T-R arm, Omega = pi, Table 3 levels (kp1, kp2, kd1, kd2 on ``l9_array(4)``);

once with ``flexstudy.floquet(arm, omega, gains, tol=1e-10)`` (the designs'
accuracy; best of ``--reps`` runs, also timed for the non-stiff trials alone,
i.e. without the stiff T-R kd2 = 35 trials) and
once with ``scipy.integrate.solve_ivp(method="DOP853", rtol=1e-10, atol=1e-12)``
on the flattened matrix ODE Phi' = P(t) Phi, one solve per trial (a single
run).  A solve that exceeds ``--budget`` seconds of wall clock is aborted; its
time is then a lower bound and so is the speedup.

Then, side by side in the same run: a ``--map-points`` squared stability map of
each arm at the maps' tol 1e-7 (CPU seconds), and ``flexstudy.engine.expm.expm_stack``
against ``scipy.linalg.expm`` on the same stacks of matrices.

The last line of the output is ``speedup=<x> max_abs_diff=<e>``: the smallest
of the two per-arm time ratios (DOP853 wall seconds over engine CPU seconds, both
single-threaded) and the largest |rho|max difference over the trials that both
methods completed.
"""

from __future__ import annotations

import os

# One thread everywhere, set before numpy is imported, so the timings are comparable.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.linalg  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

import flexstudy  # noqa: E402
from flexstudy.engine.expm import expm_stack  # noqa: E402
from flexstudy.engine.floquet import METHODS  # noqa: E402
from flexstudy.engine.linsys import closed_loop  # noqa: E402
from flexstudy.design.maps import stability_map  # noqa: E402
from flexstudy.design.taguchi import l9_array  # noqa: E402

ARM_DIR = Path(__file__).resolve().parent.parent / "config" / "arms"

RTOL, ATOL = 1e-10, 1e-12
TOL = 1e-10  # the engine's requested accuracy of |rho|max (designs and tables)


def l9_gains(levels: dict) -> dict:
    """The 9 trials of an L9 design: ``{gain: array (9,)}`` from three levels per gain."""
    design = l9_array(len(levels))
    return {g: np.asarray(lv, dtype=float)[design[:, i]] for i, (g, lv) in enumerate(levels.items())}


CASES = [
    # (label, arm file, Omega, levels, map: (x range, y range, fixed gains))
    ("single-link, Omega=2pi, Table II", "single_link.yaml", 2.0 * np.pi,
     {"kp1": [1.0, 5.0, 25.0], "kd1": [0.5, 7.0, 26.0]}, ((0.0, 50.0), (0.0, 35.0), None)),
    ("T-R, Omega=pi, Table 3", "tr_manipulator.yaml", np.pi,
     {"kp1": [0.1, 3.0, 10.0], "kp2": [0.01, 0.2, 25.0], "kd1": [0.01, 5.0, 30.0], "kd2": [0.01, 0.1, 35.0]},
     ((0.0, 20.0), (0.0, 35.0), {"kp2": 0.19, "kd2": 0.089})),
]


# --------------------------------------------------------------------------- engine side

def time_engine(arm, omega, gains, reps):
    """Best-of-``reps`` CPU time of ``flexstudy.floquet(..., tol=TOL)`` on the whole batch, and its result."""
    best, res = np.inf, None
    for _ in range(reps):
        t0 = time.process_time()
        res = flexstudy.floquet(arm, omega, gains, tol=TOL)
        best = min(best, time.process_time() - t0)
    return best, res


# --------------------------------------------------------------------------- scipy side

class _Budget(Exception):
    """Raised from the right-hand side when a solve exceeds its wall-clock budget."""


def dop853_trial(system, j, budget):
    """Monodromy of batch entry ``j`` by DOP853 on the flattened Phi' = P(t) Phi.

    Returns (seconds, rho_max or None, status, nfev); status is "ok", "aborted" or
    "failed: <message>".
    """
    m = system.P(np.array([0.0])).shape[-1]
    nfev = 0
    t_start = time.perf_counter()

    def rhs(t, y):
        nonlocal nfev
        nfev += 1
        if (nfev & 255) == 0 and time.perf_counter() - t_start > budget:
            raise _Budget
        A = system.P(np.array([t]))[0, j]
        return (A @ y.reshape(m, m)).ravel()

    y0 = np.eye(m).ravel()
    try:
        sol = solve_ivp(rhs, (0.0, system.period), y0, method="DOP853", rtol=RTOL, atol=ATOL)
    except _Budget:
        return time.perf_counter() - t_start, None, "aborted", nfev
    elapsed = time.perf_counter() - t_start
    if not sol.success:
        return elapsed, None, f"failed: {sol.message}", nfev
    phi = sol.y[:, -1].reshape(m, m)
    return elapsed, float(np.abs(np.linalg.eigvals(phi)).max()), "ok", nfev


# --------------------------------------------------------------------------- per arm

def bench_arm(label, arm_file, omega, levels, mapspec, reps, budget):
    arm = flexstudy.load_arm(ARM_DIR / arm_file)
    gains = l9_gains(levels)
    print(f"\n=== {label}  ({arm_file}, n={arm.n}, state {2 * arm.n}x{2 * arm.n}, "
          f"method={arm.numerics['method']}, tol={TOL:g})")

    t_eng, res = time_engine(arm, omega, gains, reps)
    calm = gains[list(gains)[-1]] < 1.0 if "kd2" in gains else np.ones(9, dtype=bool)  # non-stiff trials
    t_calm, _ = time_engine(arm, omega, {k: v[calm] for k, v in gains.items()}, reps)
    system = closed_loop(arm, omega, gains)

    print(f"{'trial':>5} {'gains':<44} {'steps':>6} {'err. est.':>9} {'rho_max (engine)':>18} "
          f"{'rho_max (DOP853)':>18} {'|diff|':>9} {'DOP853 s':>10} {'nfev':>9}")
    t_ivp, diffs, aborted = 0.0, [], []
    for j in range(system.batch):
        secs, rho, status, nfev = dop853_trial(system, j, budget)
        t_ivp += secs
        g = " ".join(f"{k}={gains[k][j]:g}" for k in gains)
        r_eng = float(res.rho_max[j])
        if rho is None:
            aborted.append(j + 1)
            print(f"{j + 1:>5} {g:<44} {int(res.steps_used[j]):>6} {res.error_estimate[j]:>9.1e} "
                  f"{r_eng:>18.12f} {status:>18} {'-':>9} "
                  f"{'>=' + format(secs, '.1f'):>10} {nfev:>9}", flush=True)
        else:
            d = abs(rho - r_eng)
            diffs.append(d)
            print(f"{j + 1:>5} {g:<44} {int(res.steps_used[j]):>6} {res.error_estimate[j]:>9.1e} "
                  f"{r_eng:>18.12f} {rho:>18.12f} {d:>9.2e} "
                  f"{secs:>10.2f} {nfev:>9}", flush=True)

    ratio = t_ivp / t_eng
    bound = ">= " if aborted else ""
    print(f"engine  flexstudy.floquet (9 trials, tol {TOL:g}, best of {reps}): {t_eng:.4f} s CPU, "
          f"{1e3 * t_eng / 9:.3f} ms per monodromy (max Liouville residual {res.liouville_residual.max():.1e})")
    print(f"engine  non-stiff trials only ({int(calm.sum())}): {1e3 * t_calm / calm.sum():.3f} ms per monodromy")
    if aborted:
        print(f"scipy   DOP853 (9 trials, 1 run): >= {t_ivp:.2f} s, aborted "
              f"(trials {aborted} hit the {budget:g} s budget or failed; time is a lower bound)")
    else:
        print(f"scipy   DOP853 (9 trials, 1 run): {t_ivp:.2f} s")
    print(f"ratio   DOP853 / engine = {bound}{ratio:.1f}x" + ("  (lower bound)" if aborted else ""))
    md = max(diffs) if diffs else float("nan")
    print(f"max |rho_max difference| over the {len(diffs)} completed trials: {md:.2e}")
    return {"label": label, "ratio": ratio, "lower_bound": bool(aborted), "max_diff": md,
            "arm": arm, "omega": omega, "gains": gains, "result": res, "mapspec": mapspec,
            "ms_per_monodromy": 1e3 * t_eng / 9, "ms_non_stiff": 1e3 * t_calm / calm.sum()}


def bench_map(case, points):
    """CPU seconds of a points x points stability map at the maps' tol 1e-7."""
    (x0, x1), (y0, y1), base = case["mapspec"]
    c0 = time.process_time()
    df = stability_map(case["arm"], case["omega"], base, "kp1", "kd1", np.linspace(x0, x1, points),
                       np.linspace(y0, y1, points))
    secs = time.process_time() - c0
    print(f"{case['label']}: {points} x {points} map at tol 1e-7: {secs:.2f} s CPU "
          f"({1e3 * secs / points**2:.3f} ms per point; steps {df['steps'].min()}-{df['steps'].max()}, "
          f"largest error estimate {df['rho_max_error_estimate'].max():.1e})")
    return secs


# --------------------------------------------------------------------------- expm

def _time(fn, reps):
    best, out = np.inf, None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench_expm(stack, label, reps):
    t_ours, e_ours = _time(lambda: expm_stack(stack), reps)
    t_sp, e_sp = _time(lambda: scipy.linalg.expm(stack), reps)
    scale = np.maximum(np.abs(e_sp).max(axis=(-2, -1)), 1e-300)
    rel = (np.abs(e_ours - e_sp).max(axis=(-2, -1)) / scale).max()
    print(f"{label}: expm_stack {t_ours:.3f} s, scipy.linalg.expm {t_sp:.3f} s, "
          f"ratio {t_sp / t_ours:.2f}x, max rel. diff {rel:.1e}")


def expm_section(size, reps, tr_case):
    print(f"\n=== matrix exponentials of a stack (best of {reps})")
    rng = np.random.default_rng(20240501)
    a = rng.standard_normal((size, 6, 6))
    target = 10.0 ** rng.uniform(0.0, 1.0, size)  # 1-norms log-uniform in [1, 10]
    a *= (target / np.abs(a).sum(axis=-2).max(axis=-1))[:, None, None]
    bench_expm(a, f"{size} random 6x6, 1-norm 1-10", reps)
    # Step matrices h P(t) of the T-R batch at its largest step count (balancing aside).
    res = tr_case["result"]
    steps = int(res.steps_used.max())
    idx = np.where(res.steps_used == steps)[0]
    sub = closed_loop(tr_case["arm"], tr_case["omega"], tr_case["gains"]).subset(idx)
    meth = METHODS[tr_case["arm"].numerics["method"]]
    h = sub.period / steps
    tt = (h * (np.arange(steps)[:, None] + meth.nodes[None, :])).ravel()
    A = sub.P(tt)  # (steps * nodes, B, m, m)
    A = A.reshape(steps, meth.nodes.size, *A.shape[1:]).swapaxes(1, 2)
    om = np.ascontiguousarray((0.5 * h * (A[..., 0, :, :] + A[..., -1, :, :])).reshape(-1, A.shape[-2], A.shape[-1]))
    norms = np.abs(om).sum(axis=-2).max(axis=-1)
    bench_expm(om, f"{om.shape[0]} T-R step matrices h P {om.shape[-1]}x{om.shape[-1]} "
                   f"(1-norm {norms.min():.3g}-{norms.max():.3g})", reps)


# --------------------------------------------------------------------------- main

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--budget", type=float, default=120.0, help="wall-clock seconds per DOP853 solve (default 120)")
    ap.add_argument("--reps", type=int, default=3, help="repetitions of the engine side, best taken (default 3)")
    ap.add_argument("--expm-size", type=int, default=100_000, help="random matrices in the expm stack (default 100000)")
    ap.add_argument("--map-points", type=int, default=120, help="grid points per axis of the maps (default 120)")
    args = ap.parse_args(argv)

    print(f"flexstudy {flexstudy.__version__}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"Python {platform.python_version()}, threads=1")
    print(f"scipy side: solve_ivp DOP853 rtol={RTOL:g} atol={ATOL:g}, budget {args.budget:g} s per trial")

    cases = [bench_arm(*c, reps=args.reps, budget=args.budget) for c in CASES]
    print("\n=== stability maps (CPU seconds, one thread)")
    maps = [bench_map(c, args.map_points) for c in cases]
    expm_section(args.expm_size, args.reps, cases[1])

    worst = min(cases, key=lambda c: c["ratio"])
    speedup = worst["ratio"]
    max_diff = max(c["max_diff"] for c in cases)
    print("\n=== summary")
    for c, secs in zip(cases, maps):
        print(f"{c['label']}: speedup {'>= ' if c['lower_bound'] else ''}{c['ratio']:.1f}x, "
              f"max |diff| {c['max_diff']:.2e}; {c['ms_per_monodromy']:.3f} ms per monodromy "
              f"({c['ms_non_stiff']:.3f} ms non-stiff); {args.map_points}^2 map {secs:.2f} s CPU")
    if worst["lower_bound"]:
        print("the worst-case speedup is a lower bound (some DOP853 solves were aborted)")
    print(f"speedup={speedup:.1f} max_abs_diff={max_diff:.2e}")


if __name__ == "__main__":
    main()
