"""The trade of the Floquet kernels: specialised per size vs generic, with and without FMA contraction.

Usage::

    python benchmarks/kernel_sizes.py [--sizes 4 6 10 11] [--steps 512] [--batch 9] [--reps 5]

For every size it times the engine's entry point ``propagate`` (one block of ``--steps`` Magnus-4
steps of an affine system with 3 pieces, ``--batch`` entries, step determinants on: what a design or
map batch does) with three kernels built from the same template, in one process:

- ``specialised``: the kernel of ``flexstudy.engine.kernels`` for that size (written-out product, unrolled);
- ``generic``: the one generic kernel (size read from the arguments);
- ``contract``: the specialised kernel with ``fastmath={"contract"}`` (FMA fusion), the form the
  kernels had before their arithmetic was made a function of the source alone.

and prints microseconds per entry-step, the ratios, whether specialised and generic results are
bit-identical, the first-compilation seconds of each kernel (0 when it was already cached), and the
reference workload (``reference_workload.py``) measured in the same run.  The kernels are built in
a fresh temporary cache folder unless ``--cache`` names one.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from reference_workload import best_of, reference_seconds  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[4, 6, 10, 11])
    ap.add_argument("--steps", type=int, default=512)
    ap.add_argument("--batch", type=int, default=9)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--cache", default=None, help="cache folder (default: a fresh temporary one)")
    args = ap.parse_args(argv)
    os.environ["FLEXSTUDY_CACHE_DIR"] = args.cache or tempfile.mkdtemp(prefix="flexstudy-bench-")
    from flexstudy.engine import kernels as K

    ref = reference_seconds()
    print(f"reference workload: {ref:.3f} s (CPU, best of 3)")
    t0 = time.perf_counter()
    gen = K._generic()
    c_gen = time.perf_counter() - t0
    print(f"generic kernel: first load {c_gen:.1f} s ({c_gen / ref:.1f} x reference)")
    print("size  specialised us  generic us  contract us  generic/spec  contract/spec  identical  "
          "compile spec s (x ref)  compile contract s")
    for m in args.sizes:
        t0 = time.perf_counter()
        spec = K._load(K._specialised_source(m), f"flexstudy_kernels_m{m}", f"{m} x {m} systems", K._warm_engine)
        c_spec = time.perf_counter() - t0
        src = K._specialised_source(m).replace("@njit(cache=True, nogil=True", '@njit(cache=True, fastmath={"contract"}, nogil=True')
        t0 = time.perf_counter()
        con = K._load(src, f"flexstudy_kernels_contract_m{m}", f"{m} x {m} systems (contract)", K._warm_engine)
        c_con = time.perf_counter() - t0
        rng = np.random.default_rng(m)
        b, L = args.batch, args.steps
        G = rng.standard_normal((L, 2, 3, m, m)) * (0.5 / m)
        coef = rng.standard_normal((b, 3))
        h = 1.0 / L
        res, times = {}, {}
        for label, mod in (("spec", spec), ("gen", gen), ("con", con)):
            def call(mod=mod):
                phi = np.tile(np.eye(m), (b, 1, 1))
                ld = np.zeros(b)
                mod.propagate(coef, G, K.no_values(m), h, 4, 0, 0, phi, ld, np.empty((b, 0, m, m)), True)
                return phi, ld
            res[label] = call()
            times[label] = best_of(call, args.reps) / (b * L) * 1e6
        same = all(np.array_equal(x, y) for x, y in zip(res["spec"], res["gen"]))
        print(f"{m:4d}  {times['spec']:14.3f}  {times['gen']:10.3f}  {times['con']:11.3f}  "
              f"{times['gen'] / times['spec']:12.2f}  {times['con'] / times['spec']:13.3f}  {str(same):>9}  "
              f"{c_spec:8.1f} ({c_spec / ref:5.1f})  {c_con:10.1f}")


if __name__ == "__main__":
    main()
