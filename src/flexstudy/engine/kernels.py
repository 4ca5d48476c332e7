"""Compiled kernels of the Floquet engine (Numba): step exponents, exponentials and products.

The engine (:mod:`flexstudy.engine.floquet`) spends its time in three operations per
Magnus step of every batch entry: the values of :math:`P` at the Gauss nodes
(for an affine system :math:`\\sum_k c_k G_k(t)`), the step exponent
:math:`\\Omega` and its exponential, and the product with the propagator so far.
For the 4 x 4 to 16 x 16 matrices of the arms here numpy's per-call overhead
dominates a vectorized formulation; these kernels do the same arithmetic in one
compiled loop per entry.

Specialised sizes and the generic kernel
    The source is ``_kernel_template.py``.  For a size in :data:`SPECIALISED` (the
    closed loops of the papers' arms, where the designs, maps and robustness batches
    spend the run's time) :func:`kernels` writes a copy with the module constant
    ``M = m`` into the cache folder (:func:`flexstudy.cache.cache_dir`, ``kernels/``):
    every loop has a constant trip count (unrolled by LLVM), the matrix product and
    the sums of the affine pieces at the nodes are written out for the size
    (``_mm_source``, ``_assemble_source``) and compiled with LLVM's SLP vectorizer on
    (``_slp_vectorize``: the rows of a product in SIMD registers), and the other
    helpers are inlined into the entry points.  Every other size uses one generic
    copy that reads the size from its arguments (``_generic_source``): one
    compilation for all sizes, slower per step (``benchmarks/kernel_sizes.py``
    measures both).  Numba caches the machine code beside each copy; the first use
    on a machine compiles it, under a file lock so that concurrent jobs wait for one
    compilation, and says so in the job's log; later processes load it.  Each loaded
    kernel is checked against numpy and scipy (``_self_check``, a millisecond).
    With the disk cache off (``FLEXSTUDY_CACHE_DIR=off``) the copies go to a folder of the
    system's temporary directory shared by the user's processes (see ``_folder``).

Arithmetic
    IEEE double precision as written: no fused multiply-add contraction, no
    reassociation.  The results are therefore a function of the source and the
    inputs alone: the specialised and the generic kernels give bit-identical
    results, and so do a process that compiles a kernel and one that loads it from
    the cache.  (With FMA contraction allowed, where LLVM fuses was seen to differ
    between code compiled in-process and the same code loaded from Numba's cache:
    last-bit differences, 2e-14 N m in a hub torque.)  Bit-identity holds between
    runs on one machine; other CPUs and libm versions may round differently.
The exponential (one implementation, also behind :func:`flexstudy.engine.expm.expm_stack`)
    Degree-16 Taylor polynomial by Paterson-Stockmeyer after exact scaling by a
    power of two to a Frobenius norm at most 0.75 (truncation error below unit
    round-off), then the squarings.
The determinant of every step propagator
    By LU with partial pivoting; the logarithms are summed along the period, so
    the Liouville check compares the computed propagators with the trace integral.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import logging
import os
import re
import sys
import tempfile
import time
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: no lock (concurrent first uses then compile twice)
    fcntl = None

import numpy as np

from ..cache import cache_dir, write_atomic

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


#: Matrix sizes with a kernel specialised (written out, unrolled) for the size: the closed loops of the
#: two papers' arms (4 states: single-link, N = 1; 6: T-R), where the designs, maps and robustness
#: batches spend the run's time.  Every other size uses the generic kernel (one compilation for all
#: sizes).  The two compute bit-identical results (same operations in the same order, no fused or
#: reassociated arithmetic; ``tests/test_floquet.py`` checks it), so this set trades only speed for
#: compilation time, never results.  ``$FLEXSTUDY_SPECIALISE`` (comma-separated sizes, or ``none``)
#: replaces it, e.g. for a chain arm of 12 states run over many designs.
SPECIALISED = (4, 6)
SPECIALISE_ENV = "FLEXSTUDY_SPECIALISE"

#: The functions of the template that use the size ``M``, and where the generic copy reads it from.
_SIZE_OF = {
    "_mm": "a.shape[0]",
    "_assemble": "buf.shape[1]",
    "_comm_add": "a.shape[0]",
    "_fro": "a.shape[0]",
    "_expm": "a.shape[0]",
    "_logabsdet": "a.shape[0]",
    "_exponent": "om.shape[0]",
    "_advance": "phi.shape[0]",
    "propagate": "phi.shape[1]",
    "expm_many": "a.shape[1]",
}

_log = logging.getLogger(__name__)


def specialised_sizes() -> frozenset:
    """The sizes compiled with a kernel of their own (:data:`SPECIALISED`, or ``$FLEXSTUDY_SPECIALISE``)."""
    env = os.environ.get(SPECIALISE_ENV)
    if env is None:
        return frozenset(SPECIALISED)
    if env.strip().lower() in ("", "none", "off", "0"):
        return frozenset()
    try:
        sizes = frozenset(int(x) for x in env.replace(" ", "").split(",") if x)
    except ValueError:
        raise ValueError(f"${SPECIALISE_ENV}: expected comma-separated matrix sizes (e.g. 4,6) or 'none'; "
                         f"got {env!r}") from None
    if any(m < 1 for m in sizes):
        raise ValueError(f"${SPECIALISE_ENV}: matrix sizes must be >= 1; got {env!r}")
    return sizes


class KernelSet:
    """The kernels for one matrix size: ``propagate`` (the engine's entry point) and
    ``observed_order`` from the module specialised for the size, or from the generic one;
    ``expm_many`` always from the generic module (only :func:`flexstudy.engine.expm.expm_stack` uses it; it
    would double each size's compilation), loaded on first use."""

    def __init__(self, mod, m: int):
        self.propagate = mod.propagate
        self.observed_order = mod.observed_order
        self.m = m
        self.path = mod.__file__

    def expm_many(self, a, out):
        """out[k] = exp(a[k]) for a stack (n, m, m), real or complex (the complex exponential is
        compiled on its first use)."""
        gen = _generic()
        if a.dtype.kind == "c" and not gen.expm_many.signatures[1:]:
            _compile_complex(gen)
        gen.expm_many(a, out)


def kernels(m: int) -> KernelSet:
    """The compiled kernels for ``m x m`` matrices (see :class:`KernelSet` and ``_kernel_template.py``):
    specialised for ``m`` when ``m`` is in :func:`specialised_sizes`, else the generic ones (the same
    results)."""
    m = int(m)
    ks = _LOADED.get(m)
    if ks is not None:
        return ks
    if m < 1:
        raise ValueError(f"matrix size must be >= 1; got {m}")
    if m in specialised_sizes():
        mod = _load(_specialised_source(m), f"flexstudy_kernels_m{m}", f"{m} x {m} systems", _warm_engine)
    else:
        mod = _generic()
    ks = KernelSet(mod, m)
    _self_check(ks, m, mod.__file__)
    _LOADED[m] = ks
    return ks


_GENERIC: list = []


def _generic():
    """The generic kernel module (loaded once per process)."""
    if not _GENERIC:
        _GENERIC.append(_load(_generic_source(), "flexstudy_kernels_generic", "systems of any size", _warm))
    return _GENERIC[0]


def _compile_complex(mod) -> None:
    """The complex signature of the generic ``expm_many`` (only :func:`flexstudy.engine.expm.expm_stack` of a
    complex stack needs it), compiled under the module's lock and the vectorizer setting."""
    folder = Path(mod.__file__).parent
    with open(folder / f"{mod.__name__}.lock", "w") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)
        if not mod.expm_many.signatures[1:]:
            a = np.zeros((1, 2, 2), dtype=complex)
            with _slp_vectorize():
                mod.expm_many(a, np.empty_like(a))


def _specialised_source(m: int) -> str:
    src = _TEMPLATE.read_text()
    marker = "\nM = 0  #"
    if marker not in src:
        raise RuntimeError(f"{_TEMPLATE.name}: the line 'M = 0  # ...' is missing")
    src = src.replace(marker, f"\nM = {m}  #", 1)
    return _with_written_out_blocks(src, m) + _SLP_NOTE


def _generic_source() -> str:
    """The template with the size read from the arguments in every function (``M = a.shape[0]`` after
    the docstring; the module constant removed): one compilation serves every size, loops with a
    run-time trip count."""
    src = _TEMPLATE.read_text()
    marker = "\nM = 0  #"
    if marker not in src:
        raise RuntimeError(f"{_TEMPLATE.name}: the line 'M = 0  # ...' is missing")
    src = src.replace(marker, "\n_GENERIC = True  # the size M is read from the arguments in each function; was", 1)
    for fn, expr in _SIZE_OF.items():
        pat = re.compile(r"(\ndef " + fn + r"\([^)]*\):\n    \"\"\".*?\"\"\"\n)", re.DOTALL)
        src, n = pat.subn(lambda mt: mt.group(1) + f"    M = {expr}\n", src, count=1)
        if n != 1:
            raise RuntimeError(f"{_TEMPLATE.name}: function {fn} with a docstring not found (generic kernel)")
    return src + _SLP_NOTE


_SLP_NOTE = "\n# compiled with LLVM's SLP vectorizer on (flexstudy.engine.kernels._slp_vectorize)\n"


def _load(src: str, stem: str, what: str, warm):
    """Write the module source into the cache folder and import it; Numba compiles its entry points
    on the first use on a machine (under a file lock: concurrent jobs wait for one compilation, then
    load it) and loads the machine code from its cache beside the file afterwards.  The job's log says
    when it compiles.
    """
    digest = hashlib.sha256(src.encode()).hexdigest()[:16]
    name = f"{stem}_{digest}"
    folder = _folder()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:  # a read-only home: a temporary folder of the process (compiles every time)
        _TMP.append(Path(tempfile.mkdtemp(prefix="flexstudy-kernels-")))
        folder = _TMP[-1]
    path = folder / f"{name}.py"
    if not path.exists() or path.read_text() != src:
        write_atomic(path, src)  # concurrent jobs see the whole file or none
    compiled = folder / f"{name}.compiled"
    with open(folder / f"{name}.lock", "w") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)
        first = not compiled.exists()
        if first:
            msg = f"flexstudy: compiling the Floquet kernel for {what}, once per machine (later runs load it)"
            _say(msg)
        t0 = time.perf_counter()
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
        with _slp_vectorize():
            warm(mod)
        # the engine's entry points have their one signature now: no compilation outside the
        # vectorizer setting (a call with other types, e.g. a read-only array, is an error)
        mod.propagate.disable_compile()
        mod.observed_order.disable_compile()
        if first:
            seconds = time.perf_counter() - t0
            _say(f"flexstudy: compiled the Floquet kernel for {what} in {seconds:.1f} s")
            compiled.write_text(f"compiled in {seconds:.1f} s\n")
    return mod


def _say(msg: str) -> None:
    """To the job's log (the ``flexstudy`` logger, where a workflow script set it up) and to stderr."""
    if _log.hasHandlers():
        _log.warning(msg)
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def _mm_source(m: int) -> str:
    """``_mm`` for ``m x m`` written out: the loop of the template with every index a constant, the
    elements of b and of each row of a loaded into locals before the row is stored (no store can
    alias a later load, so the row's m products-and-sums become SIMD instructions)."""
    lines = ['@njit(cache=True, nogil=True)',
             "def _mm(a, b, out):",
             '    """out = a @ b (square; written out for this size by flexstudy.engine.kernels)."""']
    lines += [f"    b{k}_{j} = b[{k}, {j}]" for k in range(m) for j in range(m)]
    for i in range(m):
        lines += [f"    a{k} = a[{i}, {k}]" for k in range(m)]
        # the template's order and fusion:
        # acc = a_i0 b_0j, then acc = fma(a_ik, b_kj, acc) for k = 1 .. m-1
        for j in range(m):
            expr = f"a0 * b0_{j}"
            for kk in range(1, m):
                expr = f"fma(a{kk}, b{kk}_{j}, {expr})"
            lines.append(f"    r{j} = {expr}")
        lines += [f"    out[{i}, {j}] = r{j}" for j in range(m)]
    return "\n".join(lines) + "\n"


def _assemble_source(m: int) -> str:
    """``_assemble`` for ``m x m`` written out: the template's sums over the pieces, their ``m * m``
    partial sums kept in locals and stored once per node (no store between the loads of the pieces)."""
    cells = [(i, j) for i in range(m) for j in range(m)]
    lines = ['@njit(cache=True, nogil=True)',
             "def _assemble(coef, G, e, k, buf):",
             '    """buf[q] = sum_c coef[e, c] G[k, q, c] (written out for this size by flexstudy.engine.kernels)."""',
             "    K = coef.shape[1]",
             "    for q in range(G.shape[1]):",
             "        cc = coef[e, 0]"]
    lines += [f"        r{i}_{j} = cc * G[k, q, 0, {i}, {j}]" for i, j in cells]
    lines += ["        for c in range(1, K):", "            cc = coef[e, c]"]
    lines += [f"            r{i}_{j} = fma(cc, G[k, q, c, {i}, {j}], r{i}_{j})" for i, j in cells]
    lines += [f"        buf[q, {i}, {j}] = r{i}_{j}" for i, j in cells]
    return "\n".join(lines) + "\n"


def _replace_block(src: str, name: str, code: str) -> str:
    start, end = src.find(f"# <{name}>"), src.find(f"# </{name}>")
    if start < 0 or end < 0:
        raise RuntimeError(f"{_TEMPLATE.name}: the '# <{name}>' ... '# </{name}>' block is missing")
    return src[:start] + code + src[end + len(f"# </{name}>\n"):]


def _with_written_out_blocks(src: str, m: int) -> str:
    """The template with its ``_mm`` and ``_assemble`` blocks replaced by their written-out forms."""
    return _replace_block(_replace_block(src, "_mm", _mm_source(m)), "_assemble", _assemble_source(m))


@contextlib.contextmanager
def _slp_vectorize():
    """LLVM's SLP vectorizer on while the kernels compile (Numba's default is off since its 0.57
    because of miscompilations reported on other code; :func:`_self_check` tests every loaded
    kernel against numpy and scipy, and the test suite against independent integrators)."""
    from numba.core import config

    old = config.SLP_VECTORIZE
    config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        config.SLP_VECTORIZE = old


def _self_check(mod, m: int, path) -> None:
    """Two Magnus-4 steps of a random affine system, a small one and one whose exponential needs
    squarings, against numpy and scipy: a kernel that was miscompiled fails here, before any result
    is computed with it."""
    from scipy.linalg import expm

    rng = np.random.default_rng(20261215)
    G = rng.standard_normal((1, 2, 2, m, m))
    coef = np.array([[1.0, 0.7]])
    got, ref, err_ld = [], [], 0.0
    for h in (0.3, 1.5):
        A1, A2 = (coef[0, 0] * G[0, q, 0] + coef[0, 1] * G[0, q, 1] for q in range(2))
        om = 0.5 * h * (A1 + A2) + (np.sqrt(3.0) * h * h / 12.0) * (A2 @ A1 - A1 @ A2)
        phi, ld = np.tile(np.eye(m), (1, 1, 1)), np.zeros(1)
        mod.propagate(coef, G, no_values(m), h, 4, 0, 0, phi, ld, np.empty((1, 0, m, m)), True)
        got.append(phi[0])
        ref.append(expm(om))
        err_ld = max(err_ld, abs(ld[0] - np.trace(om)) / max(1.0, abs(np.trace(om))))
    err = max(np.abs(g - r).max() / np.abs(r).max() for g, r in zip(got, ref))
    if not (err <= 1e-9 and err_ld <= 1e-9):  # rounding: ~1e-12; a miscompilation: O(1)
        raise RuntimeError(f"the compiled kernel {path} for {m} x {m} matrices disagrees with scipy "
                           f"(relative errors {err:.1e} and {err_ld:.1e}, expected <= 1e-9): delete the file "
                           "and its __pycache__ to recompile it, and report the Numba/llvmlite versions")


def _warm_engine(mod) -> None:
    """Compile (or load) the engine's entry points, ``propagate`` and ``observed_order``, for the
    argument types the engine passes (the types do not depend on the size: 2 x 2 arrays serve the
    generic kernel)."""
    m = mod.M if hasattr(mod, "M") else 2
    phi = np.tile(np.eye(m), (1, 1, 1))
    ld = np.zeros(1)
    out = np.empty((1, 0, m, m))
    mod.propagate(np.ones((1, 1)), np.zeros((1, 2, 1, m, m)), no_values(m), 0.1, 4, 0, 0, phi, ld, out, True)
    one = np.ones(1)
    mod.observed_order(one, 2.0 * one, one, 2.0 * one, 4.0, np.empty(1))


def _warm(mod) -> None:
    """Every entry point of the generic module (``expm_many`` for real stacks; complex on first use)."""
    _warm_engine(mod)
    a = np.zeros((1, 2, 2))
    mod.expm_many(a, np.empty_like(a))


@functools.lru_cache(maxsize=None)
def no_values(m: int) -> np.ndarray:
    """The unused V argument of ``propagate`` for affine systems (of V's type)."""
    return np.zeros((1, 1, 1, m, m))


#: The unused coef argument of ``propagate`` for systems given by their values (no rows).
NO_COEF = np.zeros((0, 1))
