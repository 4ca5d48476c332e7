"""Single-link flexible manipulator (single-link paper, Section II).

Coordinates :math:`q = [q_a, q_{e1}, \\dots, q_{eN}]`: the hub angle (rad,
from the horizontal) and N modal coordinates of the clamped-free link OE.
Equations of motion (13)-(14), derived here from Lagrange's equations with the
kinetic energy of eq. (6) and the potential of eq. (9):

.. math::
    M_{aa} = J_1 + m_E l^2 + \\tfrac13\\rho A l^3 + m_E w_E^2 + \\rho A\\, q_e^T m\\, q_e,\\quad
    M_{ae} = m_E l X(l) + \\rho A D,\\quad
    M_{ee} = m_E X(l)X(l)^T + \\rho A\\, m,

.. math::
    b_a = 2(m_E w_E\\dot w_E + \\rho A q_e^T m\\dot q_e)\\dot q_a
          + m_E g(l\\cos q_a - w_E\\sin q_a) + \\tfrac12 m_{OE} g l\\cos q_a
          - \\mu g\\sin q_a\\, C^T q_e + \\alpha\\dot q_a,

.. math::
    b_e = -\\dot q_a^2 (m_E X(l) w_E + \\rho A\\, m q_e) + EI k^* q_e
          + (m_E X(l) + \\mu C) g\\cos q_a.

With N = 1 these are eqs. (16)-(17); the printed torque eq. (65) halves the
Coriolis term by mistake, which this module does not.
"""

from __future__ import annotations

import numpy as np

from .base import ArmModel

__all__ = ["SingleLinkArm"]


class SingleLinkArm(ArmModel):
    """Single-link flexible arm with a hub rotor and a tip payload.

    Parameters (``params``): ``length`` l (m), ``area`` A (m^2), ``density`` rho
    (kg/m^3), ``second_moment`` I (m^4), ``youngs_modulus`` E (Pa),
    ``hub_inertia`` J1 (kg m^2), ``payload_mass`` m_E (kg), ``drag`` alpha
    (N m s/rad), ``gravity`` g (m/s^2).
    """

    kind = "single_link"
    actuated_names = ("q_a",)
    force_units = ("N m",)
    force_names = ("τ",)
    joint_units = ("rad",)

    def _consts(self):
        p = self.params
        mu = p["density"] * p["area"]
        l = p["length"]
        return p, mu, l, mu * l

    @property
    def rigid_inertia(self) -> float:
        """:math:`J_O = J_1 + m_E l^2 + \\rho A l^3/3` (eq. 19), kg m^2."""
        p, mu, l, _ = self._consts()
        return p["hub_inertia"] + p["payload_mass"] * l**2 + mu * l**3 / 3.0

    def _blocks(self):
        p, mu, l, _ = self._consts()
        md = self.modes
        me = p["payload_mass"]
        m_ae = me * l * md.X_tip + mu * md.D
        m_ee = me * np.outer(md.X_tip, md.X_tip) + mu * md.m
        return m_ae, m_ee

    def mass(self, q):
        q = np.atleast_2d(q)
        p, mu, l, _ = self._consts()
        md = self.modes
        qe = q[:, 1:]
        we = qe @ md.X_tip
        m_ae, m_ee = self._blocks()
        M = np.empty((q.shape[0], self.n, self.n))
        M[:, 0, 0] = self.rigid_inertia + p["payload_mass"] * we**2 + mu * np.einsum("ti,ij,tj->t", qe, md.m, qe)
        M[:, 0, 1:] = m_ae
        M[:, 1:, 0] = m_ae
        M[:, 1:, 1:] = m_ee
        if self.geometric_stiffness_on:  # foreshortening pulls the link's mass towards O
            M[:, 0, 0] -= np.einsum("ti,ij,tj->t", qe, self.axial_force_matrices[0], qe)
        return M

    def bias(self, q, qd):
        q, qd = np.atleast_2d(q), np.atleast_2d(qd)
        p, mu, l, m_oe = self._consts()
        md = self.modes
        g, me, ei = p["gravity"], p["payload_mass"], p["youngs_modulus"] * p["second_moment"]
        qa, qe, qad, qed = q[:, 0], q[:, 1:], qd[:, 0], qd[:, 1:]
        we, wed = qe @ md.X_tip, qed @ md.X_tip
        qm = qe @ md.m  # (nt, N): m_ee is symmetric, so q_e^T m qd_e = sum(qm * qd_e)
        ca, sa = np.cos(qa), np.sin(qa)
        b = np.empty_like(q)
        b[:, 0] = (
            2.0 * (me * we * wed + mu * np.sum(qm * qed, axis=1)) * qad
            + me * g * (l * ca - we * sa)
            + 0.5 * m_oe * g * l * ca
            - mu * g * sa * (qe @ md.C)
            + p["drag"] * qad
        )
        gvec = me * md.X_tip + mu * md.C
        b[:, 1:] = (
            -(qad**2)[:, None] * (me * we[:, None] * md.X_tip + mu * qm)
            + ei * qe @ md.k_star
            + g * ca[:, None] * gvec
        )
        if self.geometric_stiffness_on:
            gc, gg, _ = self.axial_force_matrices
            b[:, 0] += (-2.0 * qad * np.einsum("ti,ij,tj->t", qe, gc, qed)
                        - 0.5 * g * np.cos(qa) * np.einsum("ti,ij,tj->t", qe, gg, qe))
            b[:, 1:] += np.einsum("tij,tj->ti", self.geometric_stiffness(qa, qad), qe)
        return b

    def potential(self, q):
        """Potential energy (J) of eq. (9): gravity plus strain energy, shape (nt,).

        .. math::
            V = m_E g(l\\sin q_a + w_E\\cos q_a) + \\tfrac12 m_{OE} g l\\sin q_a
                + \\mu g\\cos q_a\\, C^T q_e + \\tfrac12 EI\\, q_e^T k^* q_e,

        whose gradient is the gravity and elastic part of :meth:`bias` (zero at the
        horizontal, undeformed link).
        """
        q = np.atleast_2d(q)
        p, mu, l, m_oe = self._consts()
        md = self.modes
        g, me, ei = p["gravity"], p["payload_mass"], p["youngs_modulus"] * p["second_moment"]
        qa, qe = q[:, 0], q[:, 1:]
        we = qe @ md.X_tip
        return (
            me * g * (l * np.sin(qa) + we * np.cos(qa))
            + 0.5 * m_oe * g * l * np.sin(qa)
            + mu * g * np.cos(qa) * (qe @ md.C)
            + 0.5 * ei * np.einsum("ti,ij,tj->t", qe, md.k_star, qe)
            + self._foreshortening_potential(qa, qe)
        )

    def linear_matrices(self, t, omega: float):
        """Linearized matrices of eqs. (32)-(35), for N modes.

        Returns
        -------
        M, C, K : ndarray, shape (nt, n, n)
        h : ndarray, shape (nt, n)
        """
        p, mu, l, m_oe = self._consts()
        md = self.modes
        g, me, ei = p["gravity"], p["payload_mass"], p["youngs_modulus"] * p["second_moment"]
        qR, qdR, qddR = self.fundamental(t, omega)
        qa, qad, qadd = qR[:, 0], qdR[:, 0], qddR[:, 0]
        nt, n = qa.size, self.n
        m_ae, m_ee = self._blocks()
        M = np.zeros((nt, n, n))
        M[:, 0, 0] = self.rigid_inertia
        M[:, 0, 1:] = m_ae
        M[:, 1:, 0] = m_ae
        M[:, 1:, 1:] = m_ee
        C = np.zeros((nt, n, n))
        C[:, 0, 0] = p["drag"]
        gvec = me * md.X_tip + mu * md.C
        K = np.zeros((nt, n, n))
        K[:, 0, 0] = -(me + 0.5 * m_oe) * g * l * np.sin(qa)
        K[:, 0, 1:] = -g * np.sin(qa)[:, None] * gvec
        K[:, 1:, 0] = K[:, 0, 1:]
        K[:, 1:, 1:] = ei * md.k_star - (qad**2)[:, None, None] * m_ee
        if self.geometric_stiffness_on:
            K[:, 1:, 1:] += self.geometric_stiffness(qa, qad)
        h = np.zeros((nt, n))
        h[:, 1:] = -g * np.cos(qa)[:, None] * gvec - qadd[:, None] * m_ae
        return M, C, K, h

    def tip(self, q):
        """Tip position, eqs. (62)-(63); with option ``foreshortening`` the tip sits at
        :math:`l + u_E` along the link, :math:`u_E = -\\tfrac12 q_e^T S q_e`."""
        q = np.atleast_2d(q)
        l = self.params["length"]
        qa = q[:, 0]
        we = self.mode_tip_deflection(q)
        if self.foreshortening_on:
            qe = q[:, 1:]
            l = l - 0.5 * np.einsum("ti,ij,tj->t", qe, self.axial_force_matrices[2], qe)
        return l * np.cos(qa) - we * np.sin(qa), l * np.sin(qa) + we * np.cos(qa)

    # -- model options (arm file `options`; all false: the paper's model) ---------------
    #
    # An inextensible link whose points deflect by w(x) also move towards O by the
    # foreshortening u(x) = -1/2 int_0^x w'^2 dxi, which eq. (1) drops.  Kept to second order
    # in q_e, it adds to the kinetic energy  mu qa'^2 int x u dx + m_E l qa'^2 u(l)
    #   = -1/2 qa'^2 q_e^T G_c q_e,  G_c = mu int (l^2 - x^2)/2 X'X'^T dx + m_E l S,
    # and to the potential  g sin(qa) (mu int u dx + m_E u(l)) = -1/2 g sin(qa) q_e^T G_g q_e,
    #   G_g = mu int (l - x) X'X'^T dx + m_E S,  S = int X'X'^T dx,
    # i.e. the potential 1/2 int N w'^2 dx of the axial force of the rigid motion
    # N(x) = mu qa'^2 (l^2 - x^2)/2 + m_E l qa'^2 - g sin(qa) (mu (l - x) + m_E)
    # (centrifugal tension, tangential gravity; the tangential inertia qa'' does not load
    # axially).  Lagrange's equations then add  K_g q_e = (qa'^2 G_c - g sin qa G_g) q_e  to
    # the elastic rows,  -q_e^T G_c q_e  to M_aa and  -2 qa' q_e^T G_c q_e' - 1/2 g cos qa
    # q_e^T G_g q_e  to the hub row; about q_e = 0 only K_ee changes, by K_g(t).
    @property
    def geometric_stiffness_on(self) -> bool:
        """Option ``geometric_stiffness``: the axial force of the rigid motion stiffens the link."""
        return bool((self.options or {}).get("geometric_stiffness", False))

    @property
    def foreshortening_on(self) -> bool:
        """Option ``foreshortening``: second-order foreshortening in the tip position."""
        return bool((self.options or {}).get("foreshortening", False))

    @property
    def axial_force_matrices(self):
        """:math:`G_c` (kg), :math:`G_g` (kg/m) and :math:`S = \\int X'X'^T dx` (1/m), each (N, N).

        :math:`K_g = \\dot q_a^2 G_c - g\\sin q_a\\, G_g` (see the comment above).
        """
        cached = self.__dict__.get("_axial_force_matrices")
        if cached is None:
            p, mu, l, _ = self._consts()
            me, md = p["payload_mass"], self.modes
            s = md.weighted_slope_products(lambda x: np.ones_like(x))
            gc = mu * md.weighted_slope_products(lambda x: 0.5 * (l**2 - x**2)) + me * l * s
            gg = mu * md.weighted_slope_products(lambda x: l - x) + me * s
            cached = self.__dict__["_axial_force_matrices"] = (gc, gg, s)
        return cached

    def geometric_stiffness(self, qa, qad):
        """Geometric stiffness :math:`K_g = \\int_0^l N X'X'^T dx` (N/m), shape (nt, N, N)."""
        gc, gg, _ = self.axial_force_matrices
        qa, qad = np.atleast_1d(qa), np.atleast_1d(qad)
        return (qad**2)[:, None, None] * gc - (self.params["gravity"] * np.sin(qa))[:, None, None] * gg

    def _foreshortening_potential(self, qa, qe):
        """Gravity potential of the foreshortening, :math:`-\\tfrac12 g\\sin q_a\\, q_e^T G_g q_e` (0 unless ``geometric_stiffness``)."""
        if not self.geometric_stiffness_on:
            return 0.0
        gg = self.axial_force_matrices[1]
        return -0.5 * self.params["gravity"] * np.sin(qa) * np.einsum("ti,ij,tj->t", qe, gg, qe)
