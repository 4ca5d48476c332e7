"""Benchmark: does the fastest decay move with the search budget?  Two budgets at every case and sweep point sampled.

Run from the repository root::

    python benchmarks/fastest_budgets.py [--sweep-points 6] [--seed 0] [--overlay F] [--study S] [--jobs 2]

``--overlay`` updates ``config/config.yaml`` with a YAML file key by key; ``--study`` keeps one
study's cases, and runs them also where the study's ``fastest_decay`` is switched off
(``enabled: false``, the T-R study of the default config); ``--jobs 2`` runs the two budgets of a study's
cases side by side in two processes (each timed on its own).

With BLAS/OpenMP pinned to one thread:

* **paper cases** (``config/config.yaml``, every case of every study with ``fastest_decay``): each
  case is designed as the workflow designs it (``flexstudy.design.study.design_gains``, not
  timed), then :func:`flexstudy.design.fastest.fastest_table` runs with the study's
  ``fastest_decay`` settings (the default budget) and with a larger one: 4 x the Sobol
  candidates (at least 64) and 4 x the starts, the same ``maxiter`` and ``xtol``, and with a
  polish twice the polished end points, each with twice the population, and 4 x its hops;
* **sweep points**: ``--sweep-points`` points of ``single_link_length_payload``
  (``config/sweeps.yaml``) drawn with ``--seed``, the sweep's ``fastest`` analysis alone
  (reference and Sobol starts) with the sweep's budget and with 4 x its candidates, 4 x its
  starts and a quarter of its ``xtol``.

sigma_min (1/s) is compared through the objective of the search, ln max(|rho|max, 100 tol) / T: a
|rho|max below the engine's resolution (100 x ``tol``) is not resolved, and two budgets that both
reach it agree.  Printed per row: both sigma_min, ``unresolved`` flags, the relative difference
and whether it is within 2 %; then the times (``time.perf_counter``) of both budgets and their
ratio to ``benchmarks/reference_workload.py`` measured in the same run.  A paper case whose row under
budget A is named a needle (its ``note``, a sweep point's ``reason``: gains within 1e-6 in ln k decay more than
2 % slower, so where the search stops on it decides its value) is marked ``needle``.  The last line is
``within_2pct=<rows>/<rows> needles=<rows> neither=<rows> default_s=<x> reference_s=<y>``, where
``neither`` counts the rows that are neither within 2 % nor named needles.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import copy  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from reference_workload import reference_seconds  # noqa: E402

from flexstudy.config import check_config  # noqa: E402
from flexstudy.design.fastest import FASTEST_TOL, RESOLUTION, check_polish, fastest_table  # noqa: E402
from flexstudy.design.study import design_gains  # noqa: E402
from flexstudy.plan import Plan  # noqa: E402
from flexstudy.sweeps.compute import ENGINE_DEFAULTS, FASTEST_DEFAULTS, compute_points  # noqa: E402
from flexstudy.sweeps.spec import resolve_sweep, sweep_points  # noqa: E402

SWEEP = "single_link_length_payload"
AGREE = 0.02


def resolved_sigma(rho, omega, floor):
    """ln max(|rho|max, floor) / T, 1/s: the search's objective as a decay rate."""
    return math.log(max(float(rho), floor)) * omega / (2 * math.pi)


def larger(spec: dict, xtol_factor: float = 1.0) -> dict:
    out = dict(spec)
    out["candidates"] = max(4 * int(spec.get("candidates", 0)), 64)
    out["starts"] = 4 * int(spec.get("starts", 1))
    if spec.get("polish") is not None:  # twice the polishes, each with twice the population
        pol = check_polish(spec["polish"])
        out["polish"] = {**pol, "starts": 2 * pol["starts"], "popsize": 2 * pol["popsize"], "hops": 4 * pol["hops"]}
    if xtol_factor != 1.0:
        out["xtol"] = float(spec.get("xtol", FASTEST_DEFAULTS["xtol"])) * xtol_factor
    return out


def timed_table(arm, cases, spec):
    """:func:`fastest_table` with ``spec`` and its time (``time.perf_counter``, s)."""
    t0 = time.perf_counter()
    table = fastest_table(arm, cases, **spec)
    return table, time.perf_counter() - t0


def paper_cases(overlay=None, study=None):
    from snakemake.utils import update_config

    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    if overlay:
        update_config(config, yaml.safe_load(Path(overlay).read_text()))
    arms = check_config(config, root=ROOT)
    plan = Plan(config["studies"], arms)
    out = {}
    # a study named by --study runs even where its fastest_decay is switched off (``enabled: false``)
    for sid in [study] if study else plan.fastest_studies:
        arm, cases = arms[sid], {}
        for cid, c in plan.design_cases(sid).items():
            s = plan.case_settings(sid, cid)
            _, _, g = design_gains(arm, cid, s["omega"], s["rho_d"], s["levels"], s["iterations"], tol=s["tolerance"],
                                   refine=s["refine"])
            cases[cid] = {"omega": c["omega"], "rho_d": c["rho_d"], "paper": c["paper"],
                          "designed": {k: float(g[k].iloc[0]) for k in arm.gain_names},
                          "rho_max": float(g["rho_max"].iloc[0])}
        spec = dict(config["studies"][sid]["fastest_decay"])
        spec.pop("enabled", None)
        out[sid] = (arm, cases, spec)
    return out


def sweep_rows(n: int, seed: int):
    """The sweep's fastest analysis alone at ``n`` seeded points: (label, omega, rho, rho') rows, times."""
    spec = yaml.safe_load((ROOT / "config" / "sweeps.yaml").read_text())["sweeps"][SWEEP]
    spec = copy.deepcopy(spec)
    spec["analyses"] = {"fastest": spec["analyses"]["fastest"]}
    spec.pop("readings", None)
    spec["efforts"] = {"enabled": False}
    big = copy.deepcopy(spec)
    big["analyses"]["fastest"] = larger(spec["analyses"]["fastest"], xtol_factor=0.25)
    sw, swb = (resolve_sweep(SWEEP, s, root=ROOT) for s in (spec, big))
    pts = sweep_points(sw)
    pick = np.sort(np.random.default_rng(seed).choice(len(pts), size=n, replace=False))
    pts = pts.iloc[pick]
    t0 = time.perf_counter()
    a = compute_points(sw, pts)["fastest"]
    t1 = time.perf_counter()
    b = compute_points(swb, pts)["fastest"]
    t2 = time.perf_counter()
    floor = RESOLUTION * float(ENGINE_DEFAULTS["tol"])
    rows = []
    for (_, ra), (_, rb) in zip(a.iterrows(), b.iterrows()):
        label = f"l={ra['length']:.3g} m, m_E={ra['payload_mass']:.3g} kg, {ra['omega_over_pi']:g}pi"
        rows.append((label, float(ra["omega"]), float(ra["rho_min"]), float(rb["rho_min"]), floor,
                     "a needle" in str(ra["reason"])))
    return rows, t1 - t0, t2 - t1, sw.analyses["fastest"], swb.analyses["fastest"]


def show(title, rows, budget_a, budget_b):
    print(f"\n{title}\n  budget A: {budget_a}\n  budget B: {budget_b}")
    print(f"  {'case':<44} {'sigma_min A':>12} {'sigma_min B':>12} {'rel. diff':>10}  within 2 %")
    ok = needles = neither = 0
    for label, omega, ra, rb, floor, needle in rows:
        sa, sb = resolved_sigma(ra, omega, floor), resolved_sigma(rb, omega, floor)
        rel = abs(sa - sb) / max(abs(sa), abs(sb))
        ok += rel <= AGREE
        needles += needle
        neither += rel > AGREE and not needle
        raw = ""
        if min(ra, rb) < floor:  # the unresolved values themselves (upper bounds)
            raw = f"  unresolved: A {'yes' if ra < floor else 'no'} ({math.log(ra) * omega / (2 * math.pi):.2f}), " \
                  f"B {'yes' if rb < floor else 'no'} ({math.log(rb) * omega / (2 * math.pi):.2f})"
        print(f"  {label:<44} {sa:12.3f} {sb:12.3f} {100 * rel:9.2f}%  {rel <= AGREE}{raw}{'  needle' if needle else ''}")
    return ok, needles, neither


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep-points", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-cases", action="store_true", help="only the sweep points")
    ap.add_argument("--overlay", help="a YAML file updating config/config.yaml key by key")
    ap.add_argument("--study", help="only this study's cases")
    ap.add_argument("--jobs", type=int, choices=(1, 2), default=1, help="2: the two budgets of a study side by side")
    args = ap.parse_args()
    counts, total = np.zeros(3, dtype=int), 0
    default_s = 0.0
    floor = RESOLUTION * FASTEST_TOL
    for sid, (arm, cases, spec) in ({} if args.no_cases else paper_cases(args.overlay, args.study)).items():
        big = larger(spec)
        if args.jobs > 1:
            from concurrent.futures import ProcessPoolExecutor

            with ProcessPoolExecutor(2) as pool:
                fa, fb = (pool.submit(timed_table, arm, cases, s_) for s_ in (spec, big))
                (ta, da), (tb, db) = fa.result(), fb.result()
        else:
            (ta, da), (tb, db) = timed_table(arm, cases, spec), timed_table(arm, cases, big)
        default_s += da
        rows = [(f"{sid} {ra['case']} ({ra['status']}; {rb['status']})", ra["omega"], ra["rho_min"], rb["rho_min"],
                 floor, "needle" in ra["note"]) for (_, ra), (_, rb) in zip(ta.iterrows(), tb.iterrows())]
        counts += show(f"{sid}: fastest_table, {len(rows)} cases", rows, spec, big)
        total += len(rows)
        print(f"  time: A {da:.2f} s, B {db:.2f} s{' (side by side)' if args.jobs > 1 else ''}")
    if args.sweep_points:
        rows, sa, sb, ba, bb = sweep_rows(args.sweep_points, args.seed)
        counts += show(f"sweep {SWEEP}: fastest analysis, {len(rows)} points (seed {args.seed})", rows, ba, bb)
        total += len(rows)
        print(f"  time: A {sa:.2f} s, B {sb:.2f} s")
    ref = reference_seconds()
    print(f"\nreference workload {ref:.3f} s; default budget of the paper cases {default_s:.2f} s "
          f"= {default_s / ref:.1f} x the reference")
    ok, needles, neither = counts.tolist()
    print(f"within_2pct={ok}/{total} needles={needles} neither={neither} default_s={default_s:.2f} reference_s={ref:.3f}")


if __name__ == "__main__":
    main()
