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
    times faster than the same loops over a run-time size), and the helpers are
    inlined into the entry points (another 15-25 %).  Numba caches the machine
    code beside the copy; the first use of a size compiles it (about 10 s, once
    per machine and size, under a file lock so that concurrent jobs wait for one
    compilation), later processes load it (about 0.3 s with Numba's start-up).
    With the disk cache off (``FLEXSTUDY_CACHE_DIR=off``) the copies go to a folder of the
    system's temporary directory shared by the user's processes (see ``_folder``).

Arithmetic
    IEEE double precision as written, except that a product and a sum may be
    fused into one FMA instruction (``fastmath={"contract"}``: one rounding
    instead of two, ~10 % faster); no reassociation.  The machine code is the
    host's, so results are bit-identical between runs on one machine.
The exponential (one implementation, also behind :func:`flexstudy.expm.expm_stack`)
    Degree-16 Taylor polynomial by Paterson-Stockmeyer after exact scaling by a
    power of two to a Frobenius norm at most 0.75 (truncation error below unit
    round-off), then the squarings.
The determinant of every step propagator
    By LU with partial pivoting; the logarithms are summed along the period, so
    the Liouville check compares the computed propagators with the trace integral.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: no lock (concurrent first uses then compile twice)
    fcntl = None

import numpy as np

from .cache import cache_dir

__all__ = ["kernels", "no_values", "NO_COEF"]

_TEMPLATE = Path(__file__).with_name("_kernel_template.py")
_LOADED: dict = {}
_TMP: list = []


def _folder() -> Path:
    """``<cache_dir>/kernels``; with the disk cache off (``FLEXSTUDY_CACHE_DIR=off``, which is meant for the
    symbolic derivations) a folder shared by the processes of this user in the system's temporary
    directory: Numba reuses machine code across processes only from disk, and compiling in every job
    would cost ~10 s per matrix size each time."""
    base = cache_dir()
    if base is None:
        uid = os.getuid() if hasattr(os, "getuid") else "user"
        return Path(tempfile.gettempdir()) / f"flexstudy-kernels-{uid}"
    return base / "kernels"


def kernels(m: int):
    """The compiled kernel module for ``m x m`` matrices (``propagate``, the engine's entry point,
    compiled on loading; ``expm_many``, on first use; see ``_kernel_template.py``)."""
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
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:  # a read-only home: a temporary folder of the process (compiles every time)
        _TMP.append(Path(tempfile.mkdtemp(prefix="flexstudy-kernels-")))
        folder = _TMP[-1]
    path = folder / f"{name}.py"
    if not path.exists() or path.read_text() != src:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(src)
        os.replace(tmp, path)  # atomic: concurrent jobs see the whole file or none
    # one process compiles a size (or loads it from Numba's cache), concurrent ones wait and then load
    with open(folder / f"{name}.lock", "w") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
        _warm(mod, m)
    _LOADED[m] = mod
    return mod


def _warm(mod, m: int) -> None:
    """Compile (or load) the entry point for the argument types the engine passes."""
    phi = np.tile(np.eye(m), (1, 1, 1))
    ld = np.zeros(1)
    out = np.empty((1, 0, m, m))
    mod.propagate(np.ones((1, 1)), np.zeros((1, 2, 1, m, m)), no_values(m), 0.1, 4, 0, 0, phi, ld, out, True)


@functools.lru_cache(maxsize=None)
def no_values(m: int) -> np.ndarray:
    """The unused V argument of ``propagate`` for affine systems (of V's type)."""
    return np.zeros((1, 1, 1, m, m))


#: The unused coef argument of ``propagate`` for systems given by their values (no rows).
NO_COEF = np.zeros((0, 1))
