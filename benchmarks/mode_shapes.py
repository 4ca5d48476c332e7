"""Locked-joint frequencies with clamped-free and loaded assumed modes against a finite-element reference.

Run from the repository root::

    python benchmarks/mode_shapes.py [--elements 100] [--modes 3]

For each example arm it prints the first three natural frequencies with every joint locked
in the mean configuration (the motion offsets), from the assumed-mode model
(:meth:`flexstudy.models.base.ArmModel.locked_frequencies`: the elastic block of M and the
Hessian of the potential) with ``modes.shape`` clamped_free and loaded and N = 1 .. ``--modes``
modes per flexible link, and from :mod:`flexstudy.models.fe_beam` (``--elements`` Euler-Bernoulli
elements per flexible link), as a Markdown table (the table of docs/chains.md).  Gravity plays
no part (the examples have none, the FE model never).

The first run derives the chain structures it has not seen (about a minute for two flexible
links with three modes each); later runs take seconds.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from flexstudy.models.arms import arm_from_dict, read_yaml
from flexstudy.models.fe_beam import locked_reference, with_modes

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = [
    ("two-flexible-link test arm (straight)", ROOT / "tests" / "data" / "loaded_two_flexible.yaml"),
    ("rr_two_flexible (elbow 30°)", ROOT / "config" / "arms" / "rr_two_flexible.yaml"),
    ("flexible link + rigid link (elbow 1 rad)", ROOT / "tests" / "data" / "loaded_flexible_rigid.yaml"),
    ("single_link (paper arm, 0.1 kg payload)", ROOT / "config" / "arms" / "single_link.yaml"),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elements", type=int, default=100, help="FE elements per flexible link")
    ap.add_argument("--modes", type=int, default=3, help="largest N")
    args = ap.parse_args()
    t0 = time.perf_counter()
    print("| arm | shape | N | ω1 (rad/s) | ω2 (rad/s) | ω3 (rad/s) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for title, path in EXAMPLES:
        data = read_yaml(path)
        ref = locked_reference(data, args.elements)
        print(f"| {title} | FE, {args.elements} elements per link | | "
              + " | ".join(f"{w:.5g}" for w in ref) + " |")
        for shape in ("clamped_free", "loaded"):
            for n in range(1, args.modes + 1):
                f = arm_from_dict(with_modes(data, shape, n), str(path)).locked_frequencies()[:3]
                cells = [f"{w:.5g} ({100 * (w / r - 1):+.3f} %)" for w, r in zip(f, ref)]
                cells += ["–"] * (3 - len(cells))
                print(f"| | {shape} | {n} | " + " | ".join(cells) + " |", flush=True)
    print(f"\n{time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
