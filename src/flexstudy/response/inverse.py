"""Tip motion and actuator forces reconstructed from the periodic response.

With :math:`q = q^R + y`, :math:`\\dot q = \\dot q^R + \\dot y` and
:math:`\\ddot q = \\ddot q^R + \\ddot y` (single-link eq. 59, T-R eq. 36), where
:math:`\\ddot y` comes from the linearized equation, the actuator forces are the
actuated rows of the nonlinear equations of motion (single-link eq. 16, T-R
eqs. 41-42), derived from Lagrange's equations in :mod:`flexstudy.models`;
the rigid forces are the same rows with :math:`y = 0` (single-link eq. 20/22).
Tip positions follow eqs. (62)-(63) / (39)-(40) and the position error eq. (64).

These forces are a *reconstruction* (the paper's inverse-dynamics step, single-link
eq. 65): the nonlinear actuated rows evaluated on the solution of the linearized
equations.  For a closed loop the forces the controller actually applies are the
law :math:`\\tau^R(t) - K_P y - K_D\\dot y` on the same response
(:func:`applied_actuator_forces`); the two differ by the second-order terms the
linearization drops, which the law does not need.
"""

from __future__ import annotations

import numpy as np

from .periodic import single_gain_set

__all__ = ["inverse_dynamics", "applied_actuator_forces"]


def applied_actuator_forces(arm, omega: float, gains: dict, t, y, dy) -> np.ndarray:
    """Actuator forces the closed-loop law applies: :math:`\\tau^R(t) - K_P y_{act} - K_D\\dot y_{act}`.

    Single-link eq. (37), T-R eq. (12), with :math:`\\tau^R` the forces of the rigid
    fundamental motion (single-link eq. 20/22).

    Parameters
    ----------
    arm : ArmModel
    omega : float
        rad/s.
    gains : dict
        One gain set ``{"kp1": float, ...}``.
    t : ndarray (nt,)
        s.
    y, dy : ndarray (nt, n)
        Perturbations and their rates (SI units per coordinate).

    Returns
    -------
    ndarray (nt, A)
        N m per revolute joint, N per prismatic one.
    """
    a = arm.n_actuated
    kp, kd = arm.gain_matrices(single_gain_set(gains, "applied_actuator_forces"))
    y, dy = np.asarray(y, dtype=float), np.asarray(dy, dtype=float)
    return (arm.rigid_actuator_forces(np.asarray(t, dtype=float), omega)
            - y[:, :a] @ kp[0, :a, :a].T - dy[:, :a] @ kd[0, :a, :a].T)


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
