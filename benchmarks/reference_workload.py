"""A fixed reference workload: the yardstick every timing in ``docs/performance.md`` is divided by.

Machines here differ in speed by up to 3x and drift within an hour, so a time alone says little;
its ratio to this workload, measured in the same run, compares across machines.  The workload is
pure numpy/scipy on one thread and independent of flexstudy (so it does not change when flexstudy
does): 5000 ``scipy.linalg.expm`` of fixed 6 x 6 matrices and 5000 LU solves of fixed 40 x 40
systems, about 0.5 s of CPU on the reference machine.

Usage::

    python benchmarks/reference_workload.py          # prints "reference_workload_s=<best of 3>"

or, from another benchmark, ``reference_seconds()``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import time  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402


def workload() -> float:
    """Run the workload once; returns a checksum (so nothing is optimised away)."""
    rng = np.random.default_rng(20261217)
    a = rng.standard_normal((5000, 6, 6))
    b = rng.standard_normal((5000, 40, 40)) + 40.0 * np.eye(40)
    rhs = rng.standard_normal(40)
    s = 0.0
    for k in range(5000):
        s += scipy.linalg.expm(a[k])[0, 0]
        s += scipy.linalg.lu_solve(scipy.linalg.lu_factor(b[k]), rhs)[0]
    return s


def best_of(fn, reps: int, clock=time.perf_counter) -> float:
    """The smallest of ``reps`` timings of ``fn()`` by ``clock`` (the benchmarks' one timing loop)."""
    best = np.inf
    for _ in range(reps):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def reference_seconds(reps: int = 3) -> float:
    """Best-of-``reps`` CPU seconds of :func:`workload` in this process."""
    return best_of(workload, reps, time.process_time)


if __name__ == "__main__":
    print(f"reference_workload_s={reference_seconds():.3f}")
