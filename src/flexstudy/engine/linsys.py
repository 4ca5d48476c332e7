"""The closed-loop periodic linear system of an arm about its fundamental motion.

Single-link eqs. (38)-(45) / T-R eqs. (13)-(19):

.. math::
    M_L\\ddot y + (C_L + K_D)\\dot y + (K_L + K_P) y = h_L,\\qquad
    \\dot x = P(t)x + f(t),\\quad
    P = \\begin{bmatrix}0 & I\\\\ -M_L^{-1}(K_L+K_P) & -M_L^{-1}(C_L+K_D)\\end{bmatrix},\\quad
    f = \\begin{bmatrix}0\\\\ M_L^{-1}h_L\\end{bmatrix}.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["ClosedLoopSystem", "closed_loop"]


@dataclass
class ClosedLoopSystem:
    """A batch of closed-loop linear periodic systems of one arm at one Omega.

    Attributes
    ----------
    arm : ArmModel
    omega : float
        Excitation frequency :math:`\\Omega`, rad/s.
    kp, kd : ndarray, shape (B, n, n)
        PD gain matrices.
    """

    arm: object
    omega: float
    kp: np.ndarray
    kd: np.ndarray

    @property
    def period(self) -> float:
        return 2.0 * np.pi / self.omega

    @property
    def batch(self) -> int:
        return self.kp.shape[0]

    def subset(self, index):
        """The systems of the given batch entries."""
        index = np.asarray(index)
        return ClosedLoopSystem(self.arm, self.omega, self.kp[index], self.kd[index])

    def _parts(self, t):
        M, C, K, h = self.arm.linear_matrices(t, self.omega)
        Minv = np.linalg.inv(M)  # (nt, n, n)
        return Minv, C, K, h

    def P(self, t, parts=None):
        """State matrix :math:`P(t)`, shape (nt, B, 2n, 2n) (``parts``: :meth:`_parts` at ``t``, if known)."""
        Minv, C, K, _ = self._parts(t) if parts is None else parts
        n = self.arm.n
        nt, b = Minv.shape[0], self.batch
        out = np.zeros((nt, b, 2 * n, 2 * n))
        out[:, :, :n, n:] = np.eye(n)
        out[:, :, n:, :n] = -Minv[:, None] @ (K[:, None] + self.kp[None])
        out[:, :, n:, n:] = -Minv[:, None] @ (C[:, None] + self.kd[None])
        return out

    def affine(self, max_pieces: int | None = None):
        """The batch as an :class:`flexstudy.engine.floquet.AffineSystem`: :math:`P_b = G_0 + \\sum_k g_{bk} G_k`.

        :math:`G_0` is the closed loop without gains; there is one piece per entry of
        :math:`K_P` or :math:`K_D` that is non-zero somewhere in the batch,
        :math:`G_k = \\partial P/\\partial (K)_{ij}` (lower block column ``j``:
        :math:`-M_L^{-1}e_i`), with the gain values as coefficients.  None when there
        are more than ``max_pieces`` (default :math:`2n`) pieces; the engine then
        evaluates :meth:`P` directly.
        """
        from .floquet import AffineSystem

        n, b = self.arm.n, self.batch
        g = np.concatenate([self.kp.reshape(b, -1), self.kd.reshape(b, -1)], axis=1)
        used = np.where(np.any(g != 0.0, axis=0))[0]
        if used.size > (2 * n if max_pieces is None else max_pieces):
            return None
        where = [(u // (n * n), (u % (n * n)) // n, u % n) for u in used]  # (kp or kd, i, j)

        def pieces(t):
            Minv, C, K, _ = self._parts(t)
            out = np.zeros((Minv.shape[0], 1 + len(where), 2 * n, 2 * n))
            out[:, 0, :n, n:] = np.eye(n)
            out[:, 0, n:, :n] = -Minv @ K
            out[:, 0, n:, n:] = -Minv @ C
            for k, (kind, i, j) in enumerate(where):
                out[:, k + 1, n:, kind * n + j] = -Minv[:, :, i]
            return out

        coef = np.concatenate([np.ones((b, 1)), g[:, used]], axis=1)
        key = ("closed_loop", id(self.arm), self.omega, tuple(used.tolist()))
        return AffineSystem(pieces, coef, self.period, key=key, owner=self.arm)

    def trace(self, t):
        """:math:`\\mathrm{tr}P(t) = -\\mathrm{tr}(M_L^{-1}(C_L+K_D))`, shape (nt, B)."""
        Minv, C, _, _ = self._parts(t)
        return -np.einsum("tij,tbji->tb", Minv, C[:, None] + self.kd[None])

    def f(self, t, parts=None):
        """Forcing :math:`f(t)`, shape (nt, 2n) (the same for every batch entry)."""
        Minv, _, _, h = self._parts(t) if parts is None else parts
        n = self.arm.n
        out = np.zeros((Minv.shape[0], 2 * n))
        out[:, n:] = np.einsum("tij,tj->ti", Minv, h)
        return out

    def P_augmented(self, t):
        """Matrix of the augmented system :math:`[x; 1]' = [[P, f], [0, 0]][x; 1]`, (nt, B, 2n+1, 2n+1)."""
        parts = self._parts(t)  # M_L, its inverse and the rest once for both blocks
        Pt = self.P(t, parts)
        ft = self.f(t, parts)
        nt, b, m, _ = Pt.shape
        out = np.zeros((nt, b, m + 1, m + 1))
        out[:, :, :m, :m] = Pt
        out[:, :, :m, m] = ft[:, None, :]
        return out

    def accelerations(self, t, y, yd):
        """:math:`\\ddot y = M_L^{-1}(h_L - (C_L+K_D)\\dot y - (K_L+K_P)y)` for batch entry 0, (nt, n)."""
        M, C, K, h = self.arm.linear_matrices(t, self.omega)
        rhs = h - np.einsum("tij,tj->ti", C + self.kd[0], yd) - np.einsum("tij,tj->ti", K + self.kp[0], y)
        return np.linalg.solve(M, rhs[..., None])[..., 0]


def closed_loop(arm, omega: float, gains: dict) -> ClosedLoopSystem:
    """Build the closed-loop system of ``arm`` at ``omega`` for a batch of gain sets.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        :math:`\\Omega` > 0, rad/s.
    gains : dict
        ``{"kp1": array_like, ...}`` with every name of ``arm.gain_names``;
        ``None`` or ``{}`` means the uncontrolled system (all gains zero).
    """
    if not np.isfinite(omega) or omega <= 0:
        raise ConfigError(f"`omega` must be a finite number > 0 rad/s; got {omega!r}")
    if not gains:
        gains = {g: 0.0 for g in arm.gain_names}
    kp, kd = arm.gain_matrices(gains)
    return ClosedLoopSystem(arm=arm, omega=float(omega), kp=kp, kd=kd)
