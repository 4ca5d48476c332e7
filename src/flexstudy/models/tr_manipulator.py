"""Rigid-flexible two-link manipulator T-R (T-R paper, Section 2).

Coordinates :math:`q = [q_{a1}, q_{a2}, q_e]`: the vertical translation of
link 1 (m), the rotation of disc B (rad) and the modal coordinate of the
flexible link DE, clamped to the disc at radius r.  A point at distance x
along DE sits at :math:`(l_1 + (r+x)\\cos q_{a2} - w\\sin q_{a2},\\;
q_{a1} + (r+x)\\sin q_{a2} + w\\cos q_{a2})` (eqs. 39-40).  An optional tip
payload ``payload_mass`` (0 in the paper) is carried consistently.

With :math:`S = m_2(r + l_2/2) + m_E(r + l_2)`, :math:`c = \\mu C_1 + m_E X_1(l_2)`,
:math:`d = \\mu(rC_1 + D_1) + m_E(r + l_2)X_1(l_2)`, :math:`\\nu = \\mu n_{11} + m_E X_1^2(l_2)`,
:math:`J = J_B + m_2(r^2 + rl_2 + l_2^2/3) + m_E(r+l_2)^2` and :math:`m_t = m_1 + m_B + m_2 + m_E`,
Lagrange's equations give

.. math::
    M = \\begin{bmatrix} m_t & S\\cos q_{a2} - c q_e\\sin q_{a2} & c\\cos q_{a2}\\\\
         \\cdot & J + \\nu q_e^2 & d\\\\ \\cdot & \\cdot & \\nu\\end{bmatrix},

.. math::
    b_1 = -(S\\sin q_{a2} + c q_e\\cos q_{a2})\\dot q_{a2}^2 - 2c\\sin q_{a2}\\dot q_{a2}\\dot q_e + m_t g + \\alpha_1\\dot q_{a1},

.. math::
    b_2 = 2\\nu q_e\\dot q_e\\dot q_{a2} + g(S\\cos q_{a2} - c q_e\\sin q_{a2}) + \\alpha_2\\dot q_{a2},

.. math::
    b_3 = -\\nu q_e\\dot q_{a2}^2 + EIk^*_{11} q_e + g c\\cos q_{a2},

i.e. eqs. (41)-(42) (whose subscripts :math:`q_{e1}, q_{e2}` are typos for
:math:`q_e`), and linearized they give eqs. (6)-(9) plus the joint drag
:math:`\\mathrm{diag}(\\alpha_1, \\alpha_2, 0)` in :math:`C_L` that the printed eq. (7) omits.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .base import ArmModel

__all__ = ["TRManipulatorArm"]


class TRManipulatorArm(ArmModel):
    """Prismatic-revolute arm with a flexible second link (one assumed mode).

    Parameters (``params``): ``link1_length`` l1 (m), ``link1_mass`` m1 (kg),
    ``disc_mass`` m_B (kg), ``disc_radius`` r (m), ``disc_inertia`` J_B (kg m^2),
    ``length`` l2 (m), ``area`` A (m^2), ``density`` rho (kg/m^3),
    ``youngs_modulus`` E (Pa), ``second_moment`` I (m^4), ``drag_1`` alpha1
    (N s/m), ``drag_2`` alpha2 (N m s/rad), ``payload_mass`` m_E (kg), ``gravity`` g.
    """

    kind = "tr_manipulator"
    actuated_names = ("q_a1", "q_a2")
    force_units = ("N", "N m")
    force_names = ("F", "τ")
    joint_units = ("m", "rad")

    def __post_init__(self):
        super().__post_init__()
        if self.modes.n_modes != 1:
            raise ConfigError(
                f"{self.source}: modes.count: the T-R model supports exactly 1 assumed mode; "
                f"got {self.modes.n_modes}"
            )

    def constants(self):
        """Return the lumped constants (m_t, S, c, d, nu, J, EI k*)."""
        p = self.params
        mu = p["density"] * p["area"]
        l2, r, me = p["length"], p["disc_radius"], p["payload_mass"]
        m2 = mu * l2
        md = self.modes
        x1, c1, d1, n11, k11 = md.X_tip[0], md.C[0], md.D[0], md.m[0, 0], md.k_star[0, 0]
        mt = p["link1_mass"] + p["disc_mass"] + m2 + me
        s = m2 * (r + 0.5 * l2) + me * (r + l2)
        c = mu * c1 + me * x1
        d = mu * (r * c1 + d1) + me * (r + l2) * x1
        nu = mu * n11 + me * x1**2
        j = p["disc_inertia"] + m2 * (r**2 + r * l2 + l2**2 / 3.0) + me * (r + l2) ** 2
        return mt, s, c, d, nu, j, p["youngs_modulus"] * p["second_moment"] * k11

    def mass(self, q):
        q = np.atleast_2d(q)
        mt, s, c, d, nu, j, _ = self.constants()
        q2, qe = q[:, 1], q[:, 2]
        M = np.empty((q.shape[0], 3, 3))
        M[:, 0, 0] = mt
        M[:, 0, 1] = M[:, 1, 0] = s * np.cos(q2) - c * qe * np.sin(q2)
        M[:, 0, 2] = M[:, 2, 0] = c * np.cos(q2)
        M[:, 1, 1] = j + nu * qe**2
        M[:, 1, 2] = M[:, 2, 1] = d
        M[:, 2, 2] = nu
        return M

    def bias(self, q, qd):
        q, qd = np.atleast_2d(q), np.atleast_2d(qd)
        p = self.params
        g = p["gravity"]
        mt, s, c, d, nu, j, eik = self.constants()
        q2, qe = q[:, 1], q[:, 2]
        q1d, q2d, qed = qd[:, 0], qd[:, 1], qd[:, 2]
        sn, cs = np.sin(q2), np.cos(q2)
        b = np.empty_like(q)
        b[:, 0] = -(s * sn + c * qe * cs) * q2d**2 - 2.0 * c * sn * q2d * qed + mt * g + p["drag_1"] * q1d
        b[:, 1] = 2.0 * nu * qe * qed * q2d + g * (s * cs - c * qe * sn) + p["drag_2"] * q2d
        b[:, 2] = -nu * qe * q2d**2 + eik * qe + g * c * cs
        return b

    def potential(self, q):
        """Potential energy (J): gravity plus strain energy, shape (nt,).

        .. math::
            V = m_t g q_{a1} + g(S\\sin q_{a2} + c\\, q_e\\cos q_{a2}) + \\tfrac12 EIk^*_{11} q_e^2,

        whose gradient is the gravity and elastic part of :meth:`bias` (zero at
        :math:`q = 0`).
        """
        q = np.atleast_2d(q)
        g = self.params["gravity"]
        mt, s, c, d, nu, j, eik = self.constants()
        q1, q2, qe = q[:, 0], q[:, 1], q[:, 2]
        return mt * g * q1 + g * (s * np.sin(q2) + c * qe * np.cos(q2)) + 0.5 * eik * qe**2

    def linear_matrices(self, t, omega: float):
        """Linearized matrices of eqs. (6)-(9), with the joint drag in :math:`C_L`."""
        p = self.params
        g = p["gravity"]
        mt, s, c, d, nu, j, eik = self.constants()
        qR, qdR, qddR = self.fundamental(t, omega)
        q2, q2d, q2dd, q1dd = qR[:, 1], qdR[:, 1], qddR[:, 1], qddR[:, 0]
        sn, cs = np.sin(q2), np.cos(q2)
        nt = q2.size
        M = np.zeros((nt, 3, 3))
        M[:, 0, 0] = mt
        M[:, 0, 1] = M[:, 1, 0] = s * cs
        M[:, 0, 2] = M[:, 2, 0] = c * cs
        M[:, 1, 1] = j
        M[:, 1, 2] = M[:, 2, 1] = d
        M[:, 2, 2] = nu
        C = np.zeros((nt, 3, 3))
        C[:, 0, 0] = p["drag_1"]
        C[:, 1, 1] = p["drag_2"]
        C[:, 0, 1] = -2.0 * s * q2d * sn
        C[:, 0, 2] = -2.0 * c * q2d * sn
        K = np.zeros((nt, 3, 3))
        K[:, 0, 1] = -s * (q2dd * sn + q2d**2 * cs)
        K[:, 0, 2] = -c * (q2dd * sn + q2d**2 * cs)
        K[:, 1, 1] = -s * (q1dd + g) * sn
        K[:, 1, 2] = -c * (q1dd + g) * sn
        K[:, 2, 1] = -c * (q1dd + g) * sn
        K[:, 2, 2] = eik - nu * q2d**2
        h = np.zeros((nt, 3))
        h[:, 2] = -c * cs * (g + q1dd) - d * q2dd
        return M, C, K, h

    def tip(self, q):
        """Tip position, eqs. (39)-(40)."""
        q = np.atleast_2d(q)
        p = self.params
        q1, q2 = q[:, 0], q[:, 1]
        we = self.mode_tip_deflection(q)
        rl = p["disc_radius"] + p["length"]
        return (
            p["link1_length"] + rl * np.cos(q2) - we * np.sin(q2),
            q1 + rl * np.sin(q2) + we * np.cos(q2),
        )
