"""Shared check: an arm's analytic linearization against finite differences of its nonlinear equations."""

import numpy as np


def numerical_linearization(arm, q0, qd0, qdd0, hq=1e-5, hv=1e-3, ha=1.0):
    """Central differences of Q(q, qd, qdd) = M(q) qdd + b(q, qd) (linear in qdd, quadratic in qd)."""
    n = arm.n
    I = np.eye(n)
    Q = arm.generalized_forces
    rep = lambda v: np.repeat(v[None], n, axis=0)  # noqa: E731
    M = (Q(rep(q0), rep(qd0), qdd0 + ha * I) - Q(rep(q0), rep(qd0), qdd0 - ha * I)).T / (2 * ha)
    C = (Q(rep(q0), qd0 + hv * I, rep(qdd0)) - Q(rep(q0), qd0 - hv * I, rep(qdd0))).T / (2 * hv)
    K = (Q(q0 + hq * I, rep(qd0), rep(qdd0)) - Q(q0 - hq * I, rep(qd0), rep(qdd0))).T / (2 * hq)
    return M, C, K


def assert_mck_match(arm, t, omega, ML, CL, KL):
    """M_L, C_L, K_L at times t equal dQ/dqdd, dQ/dqd, dQ/dq about the fundamental motion."""
    qR, qdR, qddR = arm.fundamental(t, omega)
    for k in range(t.size):
        M, C, K = numerical_linearization(arm, qR[k], qdR[k], qddR[k])
        np.testing.assert_allclose(ML[k], M, rtol=1e-9, atol=1e-12 * np.abs(M).max())
        np.testing.assert_allclose(CL[k], C, rtol=1e-7, atol=1e-9 * max(1.0, np.abs(C).max()))
        # K spans EI k* (1.6e4 for the single link) down to O(1e-3) gravity terms:
        # absolute tolerance from the round-off of the differences, eps |Q| / hq ~ 1e-9
        np.testing.assert_allclose(KL[k], K, rtol=1e-6, atol=1e-7 * max(1.0, np.abs(K).max()))
