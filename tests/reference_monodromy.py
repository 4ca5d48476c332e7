"""Shared independent check: a monodromy matrix by scipy's adaptive integrators, not the Magnus engine."""

import numpy as np
from scipy.integrate import solve_ivp

from flexstudy.engine.linsys import closed_loop


def scipy_monodromy(arm, omega, gains, method="DOP853", rtol=1e-12, atol=1e-14):
    """Phi(T) of the homogeneous closed loop for one gain set, from dPhi/dt = P(t) Phi by solve_ivp."""
    sys = closed_loop(arm, omega, {k: np.atleast_1d(np.asarray(v, dtype=float))[:1] for k, v in gains.items()})
    m = 2 * arm.n

    def rhs(t, x):
        return (sys.P(np.array([t]))[0, 0] @ x.reshape(m, m)).ravel()

    kw = {"jac": lambda t, x: np.kron(sys.P(np.array([t]))[0, 0], np.eye(m))} if method in ("Radau", "BDF") else {}
    sol = solve_ivp(rhs, (0.0, sys.period), np.eye(m).ravel(), method=method, rtol=rtol, atol=atol, **kw)
    assert sol.success, sol.message
    return sol.y[:, -1].reshape(m, m)


def scipy_rho_max(arm, omega, gains, **kw):
    """|rho|max from :func:`scipy_monodromy`."""
    return float(np.abs(np.linalg.eigvals(scipy_monodromy(arm, omega, gains, **kw))).max())
