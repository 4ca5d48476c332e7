"""Tip motion and actuator forces reconstructed from the periodic response.

With :math:`q = q^R + y`, :math:`\\dot q = \\dot q^R + \\dot y` and
:math:`\\ddot q = \\ddot q^R + \\ddot y` (single-link eq. 59, T-R eq. 36), where
:math:`\\ddot y` comes from the linearized equation, the actuator forces are the
actuated rows of the nonlinear equations of motion (single-link eq. 16, T-R
eqs. 41-42), derived from Lagrange's equations in :mod:`flexstudy.models`;
the rigid forces are the same rows with :math:`y = 0` (single-link eq. 20/22).
Tip positions follow eqs. (62)-(63) / (39)-(40) and the position error eq. (64).
"""

from __future__ import annotations

import numpy as np

__all__ = ["inverse_dynamics"]


def inverse_dynamics(arm, omega: float, response) -> dict:
    """Tip motion, position error and actuator forces of a periodic response.

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s.
    response : PeriodicResponse or object with ``t``, ``y``, ``dy``, ``ddy``

    Returns
    -------
    dict of ndarray
        ``t``, ``x_E``, ``y_E``, ``x_E_rigid``, ``y_E_rigid``, ``d_e`` (m), ``w_E``
        (tip deflection, m), ``tau1..`` and ``tau1_rigid..`` (N m or N per joint).
    """
    t = np.asarray(response.t)
    qR, qdR, qddR = arm.fundamental(t, omega)
    q, qd, qdd = qR + response.y, qdR + response.dy, qddR + response.ddy
    xe, ye = arm.tip(q)
    xr, yr = arm.tip(qR)
    tau = arm.actuator_forces(q, qd, qdd)
    tau_r = arm.actuator_forces(qR, qdR, qddR)
    out = {"t": t, "x_E": xe, "y_E": ye, "x_E_rigid": xr, "y_E_rigid": yr,
           "d_e": np.hypot(xe - xr, ye - yr), "w_E": arm.mode_tip_deflection(q)}
    for j in range(arm.n_actuated):
        out[f"tau{j + 1}"] = tau[:, j]
    for j in range(arm.n_actuated):
        out[f"tau{j + 1}_rigid"] = tau_r[:, j]
    return out
