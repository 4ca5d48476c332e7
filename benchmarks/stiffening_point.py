"""The papers' model and the model with geometric stiffening side by side at one single-link sweep point.

    python benchmarks/stiffening_point.py [--length 1.2] [--payload 0.5] [--omega-over-pi 12]

Run it from the repository root. At the point (default: the longest, heaviest and fastest point of
``config/sweeps.yaml`` (a)) it designs the sweep's rule (sigma_d = -3 1/s, the gains nearest to
kp1 = 20, kd1 = 6 in ln k inside the sweep's box) on two arms: ``single_link.yaml`` (the papers' model)
and ``single_link_stiffened.yaml`` (geometric stiffening, the model of the sweeps), both with the point's
length and payload.  It prints one Markdown table: the range of the smallest eigenvalue of K_ee(t) over
the period and the share of the period where K_ee is not positive definite, the design, the peak hub
torque and tip deflection of the periodic response (201 points, 8 Magnus substeps, as the sweeps'
efforts) with its periodicity residual, the peak root stress and the validity verdict.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--length", type=float, default=1.2)
    ap.add_argument("--payload", type=float, default=0.5)
    ap.add_argument("--omega-over-pi", type=float, default=12.0)
    args = ap.parse_args()

    from flexstudy.design.targets import resolve_target
    from flexstudy.models.arms import arm_from_dict, read_yaml
    from flexstudy.response.inverse import inverse_dynamics
    from flexstudy.response.periodic import periodic_response
    from flexstudy.design.nearest import nearest_design
    from flexstudy.validity import stiffness_history, validity_of_response

    omega = math.pi * args.omega_over_pi
    rho_d = resolve_target({"decay_rate": -3.0}, omega, "target")[0]
    spec = {"reference": {"kp1": 20.0, "kd1": 6.0}, "box": {"kp1": [0.5, 500.0], "kd1": [0.1, 100.0]}}
    print(f"single link, length {args.length:g} m, payload {args.payload:g} kg, Omega = {args.omega_over_pi:g} pi rad/s, "
          f"sigma_d = -3 1/s (rho_d = {rho_d:.6g})\n")
    print("| model | min eig K_ee(t) over the period (N/m) | K_ee not positive definite | kp1, kd1 | \\|ρ\\|max "
          "| peak \\|τ1\\| (N·m) | peak \\|w_E\\| / l | peak root stress (MPa) | periodicity residual | valid |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, name in (("papers' (no stiffening)", "single_link"), ("geometric stiffening", "single_link_stiffened")):
        d = read_yaml(ROOT / "config" / "arms" / f"{name}.yaml")
        d["parameters"].update(length=args.length, payload_mass=args.payload)
        arm = arm_from_dict(d, f"{name}.yaml at the point")
        _, lam = stiffness_history(arm, omega)
        des = nearest_design(arm, omega, rho_d, spec)
        resp = periodic_response(arm, omega, des["gains"], points=201, substeps=8)
        inv = inverse_dynamics(arm, omega, resp)
        v = validity_of_response(arm, omega, resp)
        verdict = "yes" if v["valid"] else f"no: {v['invalid_reason']}"
        print(f"| {label} | {lam.min():.4g} … {lam.max():.4g} | {100 * v['k_ee_negative_fraction']:.1f} % "
              f"| {des['gains']['kp1']:.4g}, {des['gains']['kd1']:.4g} | {des['rho_max']:.4g} "
              f"| {np.max(np.abs(inv['tau1'])):.3g} | {v['peak_deflection_ratio']:.3g} "
              f"| {v['peak_root_stress'] / 1e6:.3g} | {resp.periodicity_residual:.1e} | {verdict} |")


if __name__ == "__main__":
    main()
