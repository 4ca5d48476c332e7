"""Compiled kernels of the Floquet engine (Numba): step exponents, exponentials and products.

The engine (:mod:`flexstudy.floquet`) spends its time in three operations per
Magnus step of every batch entry: the values of :math:`P` at the Gauss nodes
(for an affine system :math:`\\sum_k c_k G_k(t)`), the step exponent
:math:`\\Omega` and its exponential, and the product with the propagator so far.
For the 4 x 4 to 16 x 16 matrices of the arms here numpy's per-call overhead
dominates a vectorized formulation; these kernels do the same arithmetic in one
compiled loop per entry.

Specialised per matrix size
    The source is ``_kernel_template.py`` with a module constant ``M``; for an
    ``m x m`` system :func:`kernels` writes a copy with ``M = m`` into the cache
    folder (:func:`flexstudy.cache.cache_dir`, ``kernels/``) and imports it, so
    every loop has a constant trip count (unrolled and vectorised by LLVM: 2-3
    times faster than the same loops over a run-time size).  Numba caches the
    machine code beside the copy; the first use of a size compiles (a few
    seconds), later processes load it.  With the disk cache off the copy goes
    to a temporary folder of the process.

The exponential (one implementation, also behind :func:`flexstudy.expm.expm_stack`)
    Degree-16 Taylor polynomial by Paterson-Stockmeyer after exact scaling by a
    power of two to a Frobenius norm at most 0.75 (truncation error below unit
    round-off), then the squarings.
The determinant of every step propagator
    By LU with partial pivoting; the logarithms are summed along the period, so
    the Liouville check compares the computed propagators with the trace integral.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path

from .cache import cache_dir

__all__ = ["kernels"]

_TEMPLATE = Path(__file__).with_name("_kernel_template.py")
_LOADED: dict = {}
_TMP: list = []


def _folder() -> Path:
    base = cache_dir()
    if base is None:
        if not _TMP:
            _TMP.append(Path(tempfile.mkdtemp(prefix="flexstudy-kernels-")))
        return _TMP[0]
    return base / "kernels"


def kernels(m: int):
    """The compiled kernel module for ``m x m`` matrices (functions ``propagate_affine``,
    ``propagate_values``, ``expm_many``; see ``_kernel_template.py``)."""
    m = int(m)
    mod = _LOADED.get(m)
    if mod is not None:
        return mod
    if m < 1:
        raise ValueError(f"matrix size must be >= 1; got {m}")
    src = _TEMPLATE.read_text()
    marker = "\nM = 0  #"
    if marker not in src:
        raise RuntimeError(f"{_TEMPLATE.name}: the line 'M = 0  # ...' is missing")
    src = src.replace(marker, f"\nM = {m}  #", 1)
    digest = hashlib.sha256(src.encode()).hexdigest()[:16]
    name = f"flexstudy_kernels_m{m}_{digest}"
    folder = _folder()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.py"
    if not path.exists() or path.read_text() != src:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(src)
        os.replace(tmp, path)  # atomic: concurrent jobs see the whole file or none
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    _LOADED[m] = mod
    return mod
