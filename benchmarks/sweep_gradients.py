"""Cost of the sweeps' gradient columns, and DGSM beside the Sobol' indices of sweep (c) (docs/sweeps.md).

Computes one block of a sweep of ``config/sweeps.yaml`` with ``compute_points`` (no Snakemake, one
process) twice, with the gradients of the named analysis off and on, and prints both times, their
ratio and the reference workload before and after.  With ``--dgsm`` it computes every point of the
Saltelli-sampled sweep (c) with gradients and prints its Sobol' indices with the DGSM columns.

Usage::

    python benchmarks/sweep_gradients.py single_link_length_payload design --omega-over-pi 2
    python benchmarks/sweep_gradients.py single_link_10pi_sensitivity evaluate --dgsm
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import copy  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from reference_workload import reference_seconds  # noqa: E402


def main() -> None:
    from flexstudy.sweeps.compute import compute_points
    from flexstudy.sweeps.dataset import dgsm_indices, sobol_indices
    from flexstudy.sweeps.gradients import dgsm_derivatives
    from flexstudy.sweeps.spec import resolve_sweep, salib_problem, sweep_blocks, sweep_points

    ap = argparse.ArgumentParser()
    ap.add_argument("sweep")
    ap.add_argument("analysis")
    ap.add_argument("--omega-over-pi", type=float, default=None, help="the block at this Omega/pi (grid sweeps)")
    ap.add_argument("--dgsm", action="store_true")
    args = ap.parse_args()
    cfg = yaml.safe_load((ROOT / "config" / "sweeps.yaml").read_text())["sweeps"][args.sweep]

    def sweep(on: bool):
        spec = copy.deepcopy(cfg)
        spec["analyses"][args.analysis]["gradients"] = on
        if not on and spec.get("sensitivity"):
            spec["sensitivity"].pop("dgsm", None)
        return resolve_sweep(args.sweep, spec, source="config/sweeps.yaml", root=ROOT)

    sw_on = sweep(True)
    pts = sweep_points(sw_on)
    if args.omega_over_pi is not None:
        pts = pts[pts["omega_over_pi"] == args.omega_over_pi]
    elif not args.dgsm:  # the first block; DGSM takes the whole sample
        ids = next(iter(sweep_blocks(sw_on, pts).values()))
        pts = pts[pts["point_id"].isin(set(ids))]
    pts = pts.drop(columns=[c for c in pts.columns if c.startswith("tile_")])
    compute_points(sw_on, pts.iloc[:1])  # warm the kernel caches for both runs
    ref0 = reference_seconds()
    times = {}
    res = {}
    for on in (False, True):
        sw = sw_on if on else sweep(False)
        t = time.perf_counter()
        res[on] = compute_points(sw, pts)
        times[on] = time.perf_counter() - t
    ref1 = reference_seconds()
    print(f"{args.sweep}: {len(pts)} points, analyses {list(sw_on.analyses)}; gradients of {args.analysis}: "
          f"off {times[False]:.2f} s, on {times[True]:.2f} s, ratio {times[True] / times[False]:.3f}; "
          f"reference workload {ref0:.3f} / {ref1:.3f} s")
    df = res[True][args.analysis]
    print(f"gradient_simple: {int(df['gradient_simple'].sum())} of {len(df)}; gradient_reason non-empty: "
          f"{int((df['gradient_reason'] != '').sum())}; max gradient_error {df['gradient_error'].max():.3g}")
    if args.dgsm:
        spec = sw_on.sensitivity
        prob = salib_problem(sw_on)
        tab = sobol_indices(df, prob, spec["outputs"], resamples=spec.get("resamples", 1000),
                            confidence=spec.get("confidence", 0.95), seed=sw_on.seed)
        dg = dgsm_indices(df, prob, dgsm_derivatives(sw_on, spec["outputs"]),
                          {a.column: a.scale for a in sw_on.sampled_axes})
        tab = tab.merge(dg, on=["parameter", "output"])
        tab["bound_minus_ST"] = tab["dgsm_bound"] - tab["ST"]
        # the same bound from the N rows of SALib's matrix A alone (a plain uniform sample: 1/(D + 2) of the gradients)
        d = prob["num_vars"]
        a_rows = df.sort_values("sample_index").iloc[::d + 2]
        ab = df.sort_values("sample_index")["sample_index"].to_numpy() % (d + 2)
        y_ab = {o: df.sort_values("sample_index")[o].to_numpy()[(ab == 0) | (ab == d + 1)] for o in spec["outputs"]}
        der = dgsm_derivatives(sw_on, spec["outputs"])
        tab["dgsm_bound_A"] = [float(np.mean((a_rows[der[o][p]].to_numpy() * (hi - lo)) ** 2))
                               / (np.pi ** 2 * np.var(y_ab[o]))
                               for p, o, lo, hi in zip(tab["parameter"], tab["output"], tab["low"], tab["high"])]
        print(tab.to_markdown(index=False, floatfmt=".4g"))


if __name__ == "__main__":
    main()
