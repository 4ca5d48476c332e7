"""Cost of the closed loop's periodic orbit and of a continuation, as ratios to the reference workload.

Usage::

    python benchmarks/orbit_bench.py [--points 100]

Times (CPU seconds of this process, after one warm-up call of each, so the engine's compiled kernels
and the imports are not counted), each with the reference workload measured right before it:

* ``single_link_12pi``: the single-link orbit with its multipliers at 12 pi, Table VI gains;
* ``tr_4pi``: the T-R orbit at 4 pi with the designed gains (|rho|max 0.5);
* ``continuation``: a continuation of ``--points`` points (single-link, Table VI 12pi gains, over
  Omega/pi in [11, 13], one direction, ``ds = ds_max`` small enough that the range holds the points).

Each line: ``<name>_s=<seconds> ratio=<seconds / reference>`` and the result's accuracy figures.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from reference_workload import reference_seconds  # noqa: E402

from flexstudy import load_arm  # noqa: E402
from flexstudy.papers.reference import PAPERS  # noqa: E402
from flexstudy.response.continuation import continue_orbits, parameter_family  # noqa: E402
from flexstudy.response.orbits import periodic_orbit  # noqa: E402

ARMS = Path(__file__).resolve().parents[1] / "config" / "arms"


def _cpu(fn):
    fn()  # warm-up
    ref = reference_seconds()
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, ref, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=100)
    args = ap.parse_args(argv)
    sl = load_arm(ARMS / "single_link.yaml")
    tr = load_arm(ARMS / "tr_manipulator.yaml")
    g12 = PAPERS["single_link_2023"]["gains"]["12pi"]
    g_tr = {"kp1": 13.3714, "kp2": 0.194126, "kd1": 11.6575, "kd2": 0.0889450}
    for name, fn in (("single_link_12pi", lambda: periodic_orbit(sl, 12 * np.pi, g12)),
                     ("tr_4pi", lambda: periodic_orbit(tr, 4 * np.pi, g_tr))):
        sec, ref, o = _cpu(fn)
        print(f"{name}_s={sec:.3f} ratio={sec / ref:.2f} reference_s={ref:.3f} mu_max={o.mu_max:.9f} "
              f"rho_max_linear={o.rho_max_linear:.9f} steps={o.steps} iterations={o.iterations} "
              f"multiplier_error={o.multiplier_error:.1e} liouville={o.liouville_residual:.1e}")
    make, p0, linear = parameter_family(sl, 12 * np.pi, g12, "omega_over_pi")
    start = periodic_orbit(sl, 12 * np.pi, g12)
    K = start.starts.shape[0]
    ds = 1.0 / args.points  # the orbit changes little over [11, 13]: about one range width of arclength
    spec = {"range": [12.0, 13.0], "ds": ds, "ds_min": ds / 64, "ds_max": ds, "max_points": args.points}

    def run():
        return continue_orbits(make, p0, spec, start.starts, start.steps // K, path="omega_over_pi")

    sec, ref, br = _cpu(run)
    print(f"continuation_s={sec:.3f} ratio={sec / ref:.2f} reference_s={ref:.3f} points={len(br.points)} "
          f"stop={br.stop!r} omega_over_pi=[{br.points['parameter'].min():.4f}, {br.points['parameter'].max():.4f}] "
          f"max_residual={br.points['residual'].max():.1e}")


if __name__ == "__main__":
    main()
