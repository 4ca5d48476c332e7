"""Matrix exponentials of a stack of small matrices.

``scipy.linalg.expm`` accepts stacks too, but it treats each matrix on its own
with Python-level overhead; the Floquet engine needs tens of thousands of 4x4 to
12x12 exponentials per monodromy.  :func:`expm_stack` is the engine's own
exponential (``_expm`` of :mod:`flexstudy.engine.kernels`, compiled) applied to a stack: a
degree-16 Taylor polynomial by Paterson-Stockmeyer (six matrix products, no
linear solve), after scaling each matrix by a power of two (exact) so that
:math:`\\alpha = \\max(\\|A^4\\|^{1/4}, \\|A^5\\|^{1/5}) \\le 0.75` (Frobenius norm, at most
:math:`\\|A\\|`; Al-Mohy & Higham 2009, thm 4.2), followed by the squarings.

For :math:`\\alpha \\le 0.75` the truncation
error :math:`\\sum_{k>16}\\alpha^k/k!` is below :math:`2^{-53}e^{-\\alpha}` (4.7e-17 at
:math:`\\alpha = 0.75`), i.e. below unit round-off; what remains is the
round-off of the products and of the squarings.  The result for one matrix
does not depend on the other matrices of the stack.
"""

from __future__ import annotations

import numpy as np

__all__ = ["expm_stack"]


def expm_stack(a: np.ndarray) -> np.ndarray:
    """Return the matrix exponential of every matrix in a stack.

    Parameters
    ----------
    a : ndarray, shape (..., m, m)
        Real or complex square matrices.

    Returns
    -------
    ndarray, shape (..., m, m)
        ``exp(a[k])`` for every leading index ``k``: Taylor truncation below unit
        round-off, so the error is that of the products and squarings (normwise
        relative ~1e-15 for :math:`\\|A\\| \\lesssim 1`, growing with the number
        of squarings, :math:`\\lceil\\log_2(\\alpha/0.75)\\rceil`).  A matrix with a non-finite
        entry gives NaN.

    References
    ----------
    M. S. Paterson, L. J. Stockmeyer, "On the number of nonscalar multiplications
    necessary to evaluate polynomials", SIAM J. Comput. 2 (1973) 60-66;
    N. J. Higham, "Functions of Matrices", SIAM (2008), ch. 10;
    A. H. Al-Mohy, N. J. Higham, "A new scaling and squaring algorithm for the matrix
    exponential", SIAM J. Matrix Anal. Appl. 31 (2009) 970-989.
    """
    from .kernels import kernels

    a = np.asarray(a)
    dtype = np.result_type(a.dtype, float)
    shape = a.shape
    m = shape[-1]
    flat = np.ascontiguousarray(a.reshape(-1, m, m), dtype=dtype)
    if not flat.flags.writeable:  # the kernel's one signature per dtype (see flexstudy.engine.kernels)
        flat = flat.copy()
    out = np.empty_like(flat)
    if flat.shape[0]:
        kernels(m).expm_many(flat, out)
    return out.reshape(shape)
