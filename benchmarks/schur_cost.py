"""Cost of every multiplier by the periodic Schur decomposition against |rho|max from the explicit product.

For the T-R arm uncontrolled at pi (Table 2: multipliers down to 1e-33) and the single-link arm with its
designed 2 pi gains: :func:`flexstudy.engine.stability.floquet` as the designs call it (explicit product)
and with ``all_multipliers=True`` (:mod:`flexstudy.engine.periodic_schur`), each the best of
``--repeat`` warm runs, beside :func:`reference_workload.reference_seconds` measured in the same run.

Usage::

    python benchmarks/schur_cost.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from reference_workload import best_of, reference_seconds

from flexstudy import load_arm
from flexstudy.engine.stability import floquet

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    tr = load_arm(ROOT / "config" / "arms" / "tr_manipulator.yaml")
    sl = load_arm(ROOT / "config" / "arms" / "single_link.yaml")
    cases = [("T-R, uncontrolled, pi", tr, math.pi, None),
             ("single-link, 2 pi, kp1 37.12, kd1 29.20", sl, 2 * math.pi, {"kp1": [37.1192], "kd1": [29.2008]})]
    ref0 = reference_seconds()
    rows = []
    for name, arm, w, g in cases:
        floquet(arm, w, g)
        floquet(arm, w, g, all_multipliers=True)  # warm
        a = best_of(lambda: floquet(arm, w, g), args.repeat)
        b = best_of(lambda: floquet(arm, w, g, all_multipliers=True), args.repeat)
        rows.append((name, a, b))
    ref = 0.5 * (ref0 + reference_seconds())
    print(f"reference workload {ref:.3f} s")
    print("| system | explicit product, s | periodic Schur, s | ratio | Schur / reference |")
    print("|---|---|---|---|---|")
    for name, a, b in rows:
        print(f"| {name} | {a:.4f} | {b:.4f} | {b / a:.2f} | {b / ref:.3f} |")


if __name__ == "__main__":
    main()
