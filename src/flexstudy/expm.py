"""Matrix exponentials of a stack of small matrices, vectorized with numpy.

``scipy.linalg.expm`` accepts stacks too, but it treats each matrix on its own;
the Floquet engine needs tens of thousands of 4x4 or 6x6 exponentials per
monodromy, and a single vectorized scaling-and-squaring pass over the whole
stack is several times faster (``benchmarks/floquet_bench.py`` measures it).
The algorithm is the degree-13 Pade approximant with scaling and squaring of
Higham (2005), with the scaling chosen per matrix.
"""

from __future__ import annotations

import numpy as np

__all__ = ["expm_stack"]

# Pade(13) coefficients and the 1-norm threshold theta_13 of Higham (2005), Table 2.1
_B13 = np.array(
    [
        64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
        1187353796428800.0, 129060195264000.0, 10559470521600.0,
        670442572800.0, 33522128640.0, 1323241920.0, 40840800.0,
        960960.0, 16380.0, 182.0, 1.0,
    ]
)
_THETA13 = 5.371920351148152


def expm_stack(a: np.ndarray) -> np.ndarray:
    """Return the matrix exponential of every matrix in a stack.

    Parameters
    ----------
    a : ndarray, shape (..., m, m)
        Real or complex square matrices.

    Returns
    -------
    ndarray, shape (..., m, m)
        ``exp(a[k])`` for every leading index ``k``, to about unit round-off
        relative to ``||a[k]||`` (Higham's backward-error bound).

    References
    ----------
    N. J. Higham, "The scaling and squaring method for the matrix exponential
    revisited", SIAM J. Matrix Anal. Appl. 26 (2005) 1179-1193.
    """
    a = np.asarray(a)
    shape = a.shape
    m = shape[-1]
    a = a.reshape(-1, m, m)
    norm1 = np.abs(a).sum(axis=-2).max(axis=-1)
    with np.errstate(divide="ignore"):
        s = np.maximum(0, np.ceil(np.log2(norm1 / _THETA13))).astype(int)
    s[~np.isfinite(norm1)] = 0
    a = a * (0.5 ** s)[:, None, None]
    eye = np.eye(m, dtype=a.dtype)
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a2 @ a4
    b = _B13
    u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2) + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * eye)
    v = a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2) + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * eye
    e = np.linalg.solve(v - u, v + u)
    smax = int(s.max()) if s.size else 0
    for j in range(smax):
        sq = s > j
        if sq.all():
            e = e @ e
        else:
            e[sq] = e[sq] @ e[sq]
    return e.reshape(shape)
