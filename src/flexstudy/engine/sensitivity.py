"""Derivatives of the monodromy matrix and of the Floquet multipliers with respect to gains and arm parameters.

The tangent system
    The engine's Magnus step exponent is a polynomial in the values of :math:`P` at the
    Gauss nodes (``magnus4``: :math:`\\Omega = \\tfrac h2(A_1+A_2) + \\tfrac{\\sqrt3h^2}{12}[A_2,A_1]`),
    and the block upper-triangular matrices :math:`\\begin{bmatrix}X & Y\\\\0 & X\\end{bmatrix}`
    form an algebra in which the upper-right block of a product or of a commutator is the
    derivative of the product's diagonal block.  Integrating the tangent system

    .. math::
        \\dot Z = \\begin{bmatrix}P & \\partial_p P\\\\ 0 & P\\end{bmatrix} Z,\\qquad
        Z(T) = \\begin{bmatrix}\\Phi & \\partial_p\\Phi\\\\ 0 & \\Phi\\end{bmatrix}

    with the engine's own steps therefore gives, step by step, the exponential
    :math:`\\exp\\begin{bmatrix}\\Omega & \\partial_p\\Omega\\\\0 & \\Omega\\end{bmatrix}`
    whose upper-right block is the Fréchet derivative :math:`L(\\Omega, \\partial_p\\Omega)` of
    the step exponential, and over the period the exact derivative of the engine's discrete
    monodromy matrix :math:`\\Phi_N` at the step count :math:`N` the engine chose
    (:func:`flexstudy.engine.floquet.monodromies_at`, the same compiled kernels).
Error control, as the value's
    :math:`\\partial_p\\Phi_N` differs from :math:`\\partial_p\\Phi` by :math:`O(h^p)`: the
    derivatives at :math:`N` and :math:`N/2` give the Richardson estimate
    :math:`|d_N - d_{N/2}|/(2^p - 1)` of every multiplier's derivative; entries where it exceeds
    ``max(rtol |d|, floor)`` for a multiplier with :math:`|\\mu| \\ge |\\rho|_{\\max}/2` are
    refined by doubling the count (against the previous one) until it does not.  ``floor =
    tol max(1, |rho|max) / scale`` is the value's own accuracy: an error below it moves
    :math:`|\\rho|_{\\max}` by less than ``tol`` over a change of the parameter by its scale.
The derivatives of P
    Gains enter :math:`P` affinely: its derivative is a difference of two closed loops
    (exact).  An arm parameter (any numeric key path of the arm file, e.g. ``length``,
    ``payload_mass``, ``chain[1].body.length``) changes :math:`M_L, C_L, K_L` and the mode
    shapes non-linearly: :math:`\\partial_p P` is the fourth-order central difference of the
    system matrices with step :math:`10^{-3}|p|` (a one-sided fourth-order stencil at
    :math:`p = 0`), whose truncation and round-off errors are both near :math:`10^{-12}`
    relative; the monodromy's derivative itself comes from the tangent system.
Multipliers
    For a simple multiplier :math:`\\mu` with right and left eigenvectors :math:`u, v`:
    :math:`\\partial\\mu = v^H\\,\\partial\\Phi\\,u / v^H u` and
    :math:`\\partial|\\mu| = \\mathrm{Re}(\\bar\\mu\\,\\partial\\mu)/|\\mu|`.  :math:`|\\rho|_{\\max}` is
    differentiable where its largest multiplier (or complex pair) is simple; where several
    distinct multipliers share the largest modulus (within ``active_rtol``) it is not, and the
    result lists the gradients of all of them (the *active set* a nonsmooth method needs).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError
from .floquet import METHODS, DEFAULT_TOL, FloquetResult, balance_of, monodromies_at, solve_floquet

__all__ = ["MonodromySensitivity", "RhoSensitivity", "monodromy_sensitivity", "multiplier_derivatives",
           "rho_sensitivity", "gain_sensitivity", "DERIVATIVE_RTOL", "ACTIVE_RTOL"]

#: Requested relative accuracy of every multiplier's derivative.
DERIVATIVE_RTOL = 1e-7
#: Multipliers within this relative distance of |rho|max are active (share the maximum).
ACTIVE_RTOL = 1e-6
#: Largest number of refinements (doublings) of the tangent's step count.
_MAX_ROUNDS = 4
#: Relative step of the system-matrix differences of arm parameters (absolute where the value is 0).
_FD_REL = 1e-3
_FD_ABS = 1e-4
_CENTRAL = (np.array([-2.0, -1.0, 1.0, 2.0]), np.array([1.0, -8.0, 8.0, -1.0]) / 12.0)
_FORWARD = (np.array([0.0, 1.0, 2.0, 3.0, 4.0]), np.array([-25.0, 48.0, -36.0, 16.0, -3.0]) / 12.0)


class _TangentSystem:
    """The tangent systems of entries (b, g): :math:`[[P_b, \\partial_g P_b], [0, P_b]]`, size 2m.

    ``dP(t, idx)`` returns :math:`\\partial_g P` of base entries ``idx``, shape (nt, len(idx), G, m, m).
    """

    def __init__(self, system, dP, entries, balance=None):
        self.system, self.dP = system, dP
        self.entries = np.asarray(entries, dtype=np.int64).reshape(-1, 2)
        self.period = float(system.period)
        self.batch = self.entries.shape[0]
        self.balance = balance

    def _base(self):
        ub, inv = np.unique(self.entries[:, 0], return_inverse=True)
        return ub, inv

    def P(self, t):
        ub, inv = self._base()
        sub = self.system.subset(ub)
        P = np.asarray(sub.P(t), dtype=float)
        dP = np.asarray(self.dP(t, ub), dtype=float)
        nt, m = P.shape[0], P.shape[-1]
        out = np.zeros((nt, self.batch, 2 * m, 2 * m))
        out[:, :, :m, :m] = P[:, inv]
        out[:, :, m:, m:] = P[:, inv]
        out[:, :, :m, m:] = dP[:, inv, self.entries[:, 1]]
        return out

    def trace(self, t):
        ub, inv = self._base()
        return 2.0 * np.asarray(self.system.subset(ub).trace(t), dtype=float)[:, inv]

    def subset(self, index):
        return _TangentSystem(self.system, self.dP, self.entries[np.asarray(index)], self.balance)


class _AffineTangent:
    """The tangent systems of one arm's closed loops, affine in the gains: pieces and coefficients.

    With :math:`P_b = \\sum_k c_{bk}G_k` (:meth:`flexstudy.engine.linsys.ClosedLoopSystem.affine`), the
    tangent of entry b for a gain g is :math:`\\sum_k c_{bk}\\,\\mathrm{diag}(G_k, G_k) + \\sum_k
    (\\partial_g c_{bk}) [[0, G_k], [0, 0]]` and for an arm parameter p
    :math:`\\sum_k c_{bk}(\\mathrm{diag}(G_k, G_k) + [[0, \\partial_p G_k], [0, 0]])`.
    """

    def __init__(self, aff, d_pieces, dcoef, arm_slots, key):
        self.aff, self.d_pieces, self.dcoef, self.arm_slots, self.key = aff, d_pieces, dcoef, arm_slots, key

    def system(self, base_idx, G):
        from .floquet import AffineSystem

        aff, K = self.aff, self.aff.coef.shape[1]
        A = len(self.d_pieces)
        c = aff.coef[np.asarray(base_idx)]  # (b, K)
        b = c.shape[0]
        coef = np.zeros((b, G, K * (2 + A)))
        coef[:, :, :K] = c[:, None, :]
        coef[:, :, K:2 * K] = self.dcoef[None, :, :]  # (G, K): zero rows for arm parameters
        for j, a in self.arm_slots.items():
            coef[:, j, (2 + a) * K:(3 + a) * K] = c
        d_pieces = self.d_pieces

        def pieces(t):
            g = np.asarray(aff.pieces(t), dtype=float)
            nt, _, m, _ = g.shape
            out = np.zeros((nt, K * (2 + A), 2 * m, 2 * m))
            out[:, :K, :m, :m] = g
            out[:, :K, m:, m:] = g
            out[:, K:2 * K, :m, m:] = g
            for a, dp in enumerate(d_pieces):
                out[:, (2 + a) * K:(3 + a) * K, :m, m:] = dp(t)
            return out

        return AffineSystem(pieces, coef.reshape(b * G, -1), aff.period, key=self.key, owner=aff.owner)


def _tangent(system, dP, G, base_idx, steps, method, balance, context):
    """:math:`\\Phi_N` (b, m, m) and :math:`\\partial\\Phi_N` (b, G, m, m) of base entries ``base_idx`` at ``steps`` (b,)."""
    base_idx = np.asarray(base_idx, dtype=np.int64)
    b = base_idx.size
    if isinstance(dP, _AffineTangent):
        tsys = dP.system(base_idx, G)
    else:
        entries = np.stack([np.repeat(base_idx, G), np.tile(np.arange(G), b)], axis=1)
        bal = None if balance is None else np.concatenate([balance, balance])
        tsys = _TangentSystem(system, dP, entries, bal)
    z = monodromies_at(tsys, np.repeat(np.asarray(steps, dtype=np.int64), G), method=method, context=context)
    m = z.shape[-1] // 2
    z = z.reshape(b, G, 2 * m, 2 * m)
    return z[:, 0, :m, :m], z[:, :, :m, m:]


def multiplier_derivatives(phi, dphi):
    """Multipliers, their derivatives and condition numbers from :math:`\\Phi` and :math:`\\partial\\Phi`.

    :math:`\\partial\\mu_i = (V^{-1}\\,\\partial\\Phi\\,V)_{ii}` (:math:`V` the right eigenvectors; the
    rows of :math:`V^{-1}` are the left ones normalised to :math:`v_i^H u_i = 1`).

    Parameters
    ----------
    phi : ndarray, shape (B, m, m)
    dphi : ndarray, shape (B, G, m, m)

    Returns
    -------
    mult : ndarray, complex, shape (B, m)
        Sorted by decreasing modulus (stable).
    dmult : ndarray, complex, shape (B, G, m)
    condition : ndarray, shape (B, m)
        :math:`\\|u_i\\|\\,\\|v_i\\| / |v_i^H u_i|` (infinite for a defective multiplier).
    """
    w, V = np.linalg.eig(phi)
    order = np.argsort(-np.abs(w), axis=-1, kind="stable")
    w = np.take_along_axis(w, order, axis=-1)
    V = np.take_along_axis(V, order[:, None, :], axis=-1)
    with np.errstate(all="ignore"):
        W = np.linalg.inv(V)
        dmult = np.einsum("bij,bgjk,bki->bgi", W, dphi.astype(complex), V)
        cond = np.linalg.norm(W, axis=-1) * np.linalg.norm(V, axis=-2)
    cond = np.where(np.isfinite(cond), cond, np.inf)
    return w.astype(complex), dmult, cond


def _d_modulus(mult, dmult):
    """:math:`\\partial|\\mu| = \\mathrm{Re}(\\bar\\mu\\,\\partial\\mu)/|\\mu|`, (B, G, m) from (B, m) and (B, G, m)."""
    mod = np.abs(mult)
    with np.errstate(all="ignore"):
        return np.real(np.conj(mult)[:, None, :] * dmult) / np.where(mod > 0, mod, 1.0)[:, None, :]


def _match(ref, other):
    """Index into ``other`` (B, m) of the multiplier nearest each of ``ref`` (B, m)."""
    d = np.abs(ref[:, :, None] - other[:, None, :])
    return np.argmin(d, axis=-1)


@dataclass
class MonodromySensitivity:
    """Derivatives of the monodromy matrices and multipliers of a batch of systems.

    Attributes
    ----------
    monodromy : ndarray, shape (B, m, m)
        :math:`\\Phi_N` at the step count of the derivative.
    d_monodromy : ndarray, shape (B, G, m, m)
        :math:`\\partial\\Phi_N/\\partial p_g`.
    multipliers : ndarray, complex, shape (B, m)
        Eigenvalues of ``monodromy`` by decreasing modulus.
    d_multipliers : ndarray, complex, shape (B, G, m)
    condition : ndarray, shape (B, m)
        Eigenvalue condition numbers (large: nearly defective, the derivative is unreliable).
    error_estimate : ndarray, shape (B, G, m)
        Richardson estimate of the absolute error of ``d_multipliers``.
    modulus_error_estimate : ndarray, shape (B, G, m)
        The same for the derivatives of the moduli :math:`\\partial|\\mu_i|`.
    steps_used : ndarray of int, shape (B,)
    converged : ndarray of bool, shape (B,)
        The derivative of every controlled multiplier of the entry met ``rtol``.
    value : FloquetResult
        The engine's result for the value (its diagnostics: Liouville residual, error estimate).
    """

    monodromy: np.ndarray
    d_monodromy: np.ndarray
    multipliers: np.ndarray
    d_multipliers: np.ndarray
    condition: np.ndarray
    error_estimate: np.ndarray
    modulus_error_estimate: np.ndarray
    steps_used: np.ndarray
    converged: np.ndarray
    value: FloquetResult
    engine_calls: int = 0


def monodromy_sensitivity(system, dP, n_parameters: int, result: FloquetResult | None = None,
                          tol: float = DEFAULT_TOL, rtol: float = DERIVATIVE_RTOL, scale=None, control: float = 0.5,
                          method: str = "magnus4", balance=None, context: str = "", **engine) -> MonodromySensitivity:
    """Derivatives of :math:`\\Phi(T)` and of every multiplier of a batch of periodic systems (module notes).

    Parameters
    ----------
    system : object
        The engine's system protocol (:mod:`flexstudy.engine.floquet`).
    dP : callable
        ``dP(t, idx)``: :math:`\\partial P/\\partial p_g` of batch entries ``idx`` at times ``t`` (nt,),
        shape (nt, len(idx), G, m, m).
    n_parameters : int
        G.
    result : FloquetResult, optional
        The engine's result for ``system`` (its ``steps_used`` start the tangent); computed with
        ``tol``, ``method`` and ``engine`` options when omitted.
    tol : float
        The value's accuracy (sets the derivative's absolute floor, see the module notes).
    rtol : float
        Requested relative accuracy (above the value's ``tol``, see the module notes) of the
        derivatives of the multipliers with
        :math:`|\\mu| \\ge` ``control`` :math:`|\\rho|_{\\max}` (the others are returned, not controlled).
    control : float
        See ``rtol``.
    scale : array_like, shape (G,), optional
        Magnitude of each parameter (default 1).
    balance : ndarray, optional
        The engine's diagonal scaling of ``system`` (default: :func:`flexstudy.engine.floquet.balance_of`).

    Returns
    -------
    MonodromySensitivity
    """
    if not (np.isfinite(rtol) and rtol > 0):
        raise ConfigError(f"`rtol` must be a finite number > 0; got {rtol!r}")
    G = int(n_parameters)
    calls = 0
    if result is None:
        result = solve_floquet(system, tol=tol, method=method, context=context, **engine)
        calls += 1
    p = METHODS[result.method].order
    method = result.method
    B = result.rho_max.size
    bal = balance_of(system) if balance is None else np.asarray(balance, dtype=float)
    scale = np.ones(G) if scale is None else np.maximum(np.abs(np.asarray(scale, dtype=float)), 1e-300)
    n = np.asarray(result.steps_used, dtype=np.int64).copy()
    idx = np.arange(B)
    # the accepted count and its half in one engine call
    phi2, dphi2 = _tangent(system, dP, G, np.concatenate([idx, idx]), np.concatenate([n, np.maximum(n // 2, 1)]),
                           method, bal, context)
    calls += 1
    phi, dphi = phi2[:B], dphi2[:B]
    mult, dmult, cond = multiplier_derivatives(phi, dphi)
    mult_c, dmult_c, _ = multiplier_derivatives(phi2[B:], dphi2[B:])
    ratio = np.full(B, 2.0)

    def estimate(dm, mm, dm_c, mm_c, r):
        """Richardson estimates of the errors of the multipliers' derivatives and of their moduli'."""
        j = _match(mm, mm_c)
        prev = np.take_along_axis(dm_c, j[:, None, :], axis=-1)
        prev_m = np.take_along_axis(mm_c, j, axis=-1)
        f = r[:, None, None] ** p - 1.0
        return np.abs(dm - prev) / f, np.abs(_d_modulus(mm, dm) - _d_modulus(prev_m, prev)) / f

    est, est_mod = estimate(dmult, mult, dmult_c, mult_c, ratio)
    floor = (tol * np.maximum(1.0, np.abs(mult[:, :1])))[:, :, None] / scale[None, :, None]  # (B, G, 1)

    def ok(e, e_mod, dm, mm, dph, cn, fl):
        # the multipliers within ``control`` of |rho|max, as the value controls |rho|max; the floor also
        # covers the round-off of a derivative, eps * cond * |dPhi|
        ctl = np.abs(mm) >= control * np.abs(mm[:, :1])
        fl = np.maximum(fl, 1e2 * np.finfo(float).eps * np.where(np.isfinite(cn), cn, 1e300)[:, None, :]
                        * np.linalg.norm(dph, axis=(-2, -1))[:, :, None])
        good = (e <= np.maximum(rtol * np.abs(dm), fl)) & (e_mod <= np.maximum(rtol * np.abs(_d_modulus(mm, dm)), fl))
        return np.all(good | ~ctl[:, None, :], axis=(1, 2))

    conv = ok(est, est_mod, dmult, mult, dphi, cond, floor)
    for _ in range(_MAX_ROUNDS):
        sub = np.where(~conv)[0]
        if sub.size == 0:
            break
        n_new = 2 * n[sub]
        phi_a, dphi_a = _tangent(system, dP, G, sub, n_new, method, bal, context)
        calls += 1
        mult_a, dmult_a, cond_a = multiplier_derivatives(phi_a, dphi_a)
        est_a, est_mod_a = estimate(dmult_a, mult_a, dmult[sub], mult[sub], np.full(sub.size, 2.0))
        phi[sub], dphi[sub], mult[sub], dmult[sub], cond[sub], est[sub], est_mod[sub], n[sub] = \
            phi_a, dphi_a, mult_a, dmult_a, cond_a, est_a, est_mod_a, n_new
        conv[sub] = ok(est_a, est_mod_a, dmult_a, mult_a, dphi_a, cond_a, floor[sub])
    return MonodromySensitivity(monodromy=phi, d_monodromy=dphi, multipliers=mult, d_multipliers=dmult,
                                condition=cond, error_estimate=est, modulus_error_estimate=est_mod, steps_used=n,
                                converged=conv, value=result, engine_calls=calls)


# ------------------------------------------------------------------------------------------ arms
@dataclass
class RhoSensitivity:
    """:math:`|\\rho|_{\\max}`, its gradient and the active multipliers of a batch of (arm, gains) points.

    Attributes
    ----------
    parameters : list of str
        The G parameters (gain names and arm-file key paths), in the order of the gradient's columns.
    values : ndarray, shape (B, G)
        The parameters' values at each point.
    rho_max : ndarray, shape (B,)
    gradient : ndarray, shape (B, G)
        :math:`\\partial|\\rho|_{\\max}/\\partial p_g`: that of the largest multiplier; the gradient of
        :math:`|\\rho|_{\\max}` where ``simple``, else one element of the active set.
    gradient_error : ndarray, shape (B, G)
        Estimated absolute error of ``gradient``.
    simple : ndarray of bool, shape (B,)
        One multiplier (or one complex pair) has the largest modulus (``ACTIVE_RTOL``).
    active : list of ndarray
        Per point, the indices (into ``multipliers``) of the active multipliers, one of each
        complex-conjugate pair.
    active_gradients : list of ndarray
        Per point, (a, G): the gradient of :math:`|\\mu_i|` of each active multiplier.
    sensitivity : MonodromySensitivity
        Monodromy and multiplier derivatives, condition numbers, steps.
    liouville_residual : ndarray, shape (B,)
        Of the value's Floquet result.
    """

    parameters: list
    values: np.ndarray
    rho_max: np.ndarray
    gradient: np.ndarray
    gradient_error: np.ndarray
    simple: np.ndarray
    active: list
    active_gradients: list
    sensitivity: MonodromySensitivity
    liouville_residual: np.ndarray
    engine_calls: int = 0
    extra: dict = field(default_factory=dict, repr=False)

    @property
    def multipliers(self) -> np.ndarray:
        return self.sensitivity.multipliers

    @property
    def converged(self) -> np.ndarray:
        return self.sensitivity.converged


def _active_set(mult, dmult, active_rtol):
    """Active multipliers (one of each conjugate pair) and the gradients of their moduli, per entry."""
    mod = np.abs(mult)
    dmod = _d_modulus(mult, dmult)
    act, grads = [], []
    for b in range(mult.shape[0]):
        r = mod[b, 0]
        cand = np.where(mod[b] >= r * (1.0 - active_rtol))[0]
        keep = []
        for i in cand.tolist():
            z = mult[b, i]
            if z.imag < 0 and any(abs(mult[b, j] - np.conj(z)) <= 1e-12 * max(r, 1e-300) for j in cand if j != i):
                continue  # the partner of a conjugate pair: the same modulus and gradient
            keep.append(i)
        act.append(np.array(keep, dtype=np.int64))
        grads.append(dmod[b][:, keep].T.copy())
    return act, grads, dmod


def _arm_data(arm, arm_data):
    from ..models.arms import arm_from_dict

    if isinstance(arm, dict):
        return arm_from_dict(arm, arm.get("name", "<arm data>")), arm
    return arm, arm_data


def rho_sensitivity(arm, omega: float, gains: dict, parameters, values: dict | None = None, arm_data: dict | None = None,
                    tol: float | None = None, rtol: float = DERIVATIVE_RTOL, active_rtol: float = ACTIVE_RTOL,
                    method: str | None = None) -> RhoSensitivity:
    """:math:`|\\rho|_{\\max}` and its exact gradient w.r.t. gains and arm parameters at a batch of points.

    Parameters
    ----------
    arm : ArmModel or dict
        The arm, or its arm-file content (needed for arm parameters unless ``arm_data`` is given).
    omega : float
        rad/s.
    gains : dict
        ``{gain: array (B,)}``, every gain of the arm.
    parameters : list of str
        The parameters of the gradient: gain names (``kp1``, ``kd2``, ...) and numeric key paths of
        the arm file (``length``, ``payload_mass``, ``chain[1].body.length``, ...).
    values : dict, optional
        ``{key path: array (B,)}``: arm parameters that differ between the points (each point's arm
        is the file with these values written in).
    arm_data : dict, optional
        The arm file's content when ``arm`` is a model.
    tol : float, optional
        Accuracy of the value (default: the arm's ``numerics.tol``).
    rtol : float
        Relative accuracy of the derivatives (:func:`monodromy_sensitivity`).
    active_rtol : float
        Multipliers within this relative distance of :math:`|\\rho|_{\\max}` are active.

    Returns
    -------
    RhoSensitivity

    Raises
    ------
    ConfigError
        For a parameter that is neither a gain nor a numeric key path of the arm file (naming it),
        or an arm parameter without the arm file's content.

    Examples
    --------
    >>> from flexstudy.models.arms import read_yaml
    >>> from flexstudy.engine.sensitivity import rho_sensitivity
    >>> data = read_yaml("config/arms/single_link.yaml")
    >>> s = rho_sensitivity(data, 10 * 3.141592653589793, {"kp1": [20.0], "kd1": [6.0]},
    ...                     ["kp1", "kd1", "length"])
    >>> s.gradient.shape, bool(s.simple[0])
    ((1, 3), True)
    """
    from ..models.arms import arm_from_dict, parameter_path, set_path
    from .armbatch import SampledArmsSystem, sampled_arm
    from .linsys import closed_loop

    model, data = _arm_data(arm, arm_data)
    names = list(model.gain_names)
    parameters = list(parameters)
    if not parameters:
        raise ConfigError("`parameters`: expected at least one gain name or arm parameter path; got []")
    gains = {g: np.atleast_1d(np.asarray(gains[g], dtype=float)) if g in gains else None for g in names}
    missing = [g for g, v in gains.items() if v is None]
    if missing:
        raise ConfigError(f"arm '{model.name}': `gains` must give every gain of the arm {names}; missing {missing}")
    values = {} if values is None else dict(values)
    arm_params = [p for p in parameters if p not in names]
    bare = [p for p in arm_params + list(values) if p.split(".", 1)[-1] in getattr(model, "params", {})
            and p in (p.split(".", 1)[-1], f"parameters.{p.split('.', 1)[-1]}")]
    if data is None and getattr(model, "kind", "chain") != "chain" and len(bare) == len(arm_params) + len(values):
        # a hand-written arm's own ``params`` by name: the arm with them replaced (sampled_arm)
        data = {"model": model.kind, "parameters": dict(model.params),
                "modes": {"shape": getattr(model.modes, "shape", "clamped_free")}}
    if (arm_params or values) and data is None:
        raise ConfigError(f"arm '{model.name}': parameters {arm_params or sorted(values)} are arm-file key paths; "
                          "pass the arm file's content (`arm` as a dict, or `arm_data`)")
    paths = {}
    for i, p in enumerate(arm_params + [v for v in values if v not in arm_params]):
        paths[p] = parameter_path(data, p, where=f"parameters[{i}] ({p!r})" if p in arm_params else f"values.{p}",
                                  source=f"arm '{model.name}'")
    B = int(np.broadcast_shapes(*[v.shape for v in gains.values()],
                                *[np.atleast_1d(np.asarray(v, dtype=float)).shape for v in values.values()])[0])
    gains = {g: np.broadcast_to(v, (B,)).astype(float) for g, v in gains.items()}
    vals = {p: np.broadcast_to(np.atleast_1d(np.asarray(values[p], dtype=float)), (B,)) if p in values
            else np.full(B, paths[p][1]) for p in paths}
    fast = (data is not None and data.get("model") != "chain"
            and (data.get("modes") or {}).get("shape", "clamped_free") == "clamped_free"
            and all(t[0] == "parameters" and len(t) == 2 for t, _ in paths.values()))
    arms, cache = [], {}

    def arm_at(row: dict) -> int:
        key = tuple(sorted((k, float(v)) for k, v in row.items()))
        if key not in cache:
            if not row:
                a = model
            elif fast:
                a = sampled_arm(model, {paths[k][0][1]: float(v) for k, v in row.items()})
            else:
                d = copy.deepcopy(data)
                for k, v in row.items():
                    set_path(d, paths[k][0], float(v))
                a = arm_from_dict(d, f"arm '{model.name}' with {dict(row)}")
            arms.append(a)
            cache[key] = len(arms) - 1
        return cache[key]

    base_rows = [{p: float(vals[p][b]) for p in paths} for b in range(B)]
    base_index = np.array([arm_at(r) for r in base_rows], dtype=np.int64)
    # the arm parameters' stencils: for each parameter and offset, the arm index of every point
    steps_fd, stencils, stencils_1 = {}, {}, {}
    for p in arm_params:
        x = vals[p]
        h = np.where(x != 0.0, _FD_REL * np.abs(x), _FD_ABS)
        sten = [_FORWARD if x[b] == 0.0 else _CENTRAL for b in range(B)]
        steps_fd[p] = h
        if B and np.all(x == x[0]):
            o, w = sten[0]
            stencils_1[p] = ([arm_at({**base_rows[0], p: float(x[0] + oo * h[0])}) for oo in o], w)
        stencils[p] = [[(w, arm_at({**base_rows[b], p: float(x[b] + o * h[b])})) for o, w in zip(*sten[b])]
                       for b in range(B)]
    kp, kd = model.gain_matrices(gains)
    shared = {}
    G = len(parameters)
    single = np.unique(base_index).size == 1 and all(p in stencils_1 for p in arm_params)
    if single:  # one arm: the closed loops and their tangents are affine in the gains
        sys = closed_loop(arms[int(base_index[0])], omega, gains)
        aff = sys.affine()
        single = aff is not None
    if single:
        used = np.array(aff.key[-1], dtype=np.int64)
        zero = {g: np.zeros(1) for g in names}
        dcoef = np.zeros((G, aff.coef.shape[1]))
        for j, p in enumerate(parameters):
            if p in names:
                up, dn = model.gain_matrices({**zero, p: np.ones(1)}), model.gain_matrices(zero)
                unit = np.concatenate([(up[0] - dn[0]).reshape(-1), (up[1] - dn[1]).reshape(-1)])
                if np.any(np.delete(unit, used) != 0):  # a gain zero at every point has no piece
                    single = False
                dcoef[j, 1:] = unit[used]
    if single:
        bal = None
        slots, d_pieces = {}, []
        for j, p in enumerate(parameters):
            if p in names:
                continue
            offs, wts = stencils_1[p]
            parts = [(w, closed_loop(arms[ai], omega, gains).affine()) for w, ai in zip(wts, offs)]
            h1 = float(steps_fd[p][0])

            def dp(t, parts=parts, h1=h1):
                return sum(w * np.asarray(a.pieces(t), dtype=float) for w, a in parts) / h1

            slots[j] = len(d_pieces)
            d_pieces.append(dp)
        key = ("tangent",) + tuple(aff.key) + (tuple(parameters),)
        dP_arg = _AffineTangent(aff, d_pieces, dcoef, slots, key)
    else:
        sys = SampledArmsSystem(arms, omega, base_index, kp, kd, _cache=shared)
        bal = balance_of(sys)
        sys.balance = bal
    num = model.numerics
    tol = float(num["tol"] if tol is None else tol)
    method = method or num["method"]
    context = f"arm '{model.name}' at Omega = {omega:.6g} rad/s (sensitivities)"
    res = solve_floquet(sys, tol=tol, method=method, theta=num["stiffness_theta"], min_steps=num["min_steps"],
                        context=context)
    gain_h = {g: np.maximum(1.0, np.abs(gains[g])) for g in names}

    def dP(t, idx):
        idx = np.asarray(idx)
        nb = idx.size
        m = 2 * model.n
        out = np.empty((np.asarray(t).size, nb, G, m, m))
        for j, p in enumerate(parameters):
            if p in names:
                gp = {g: gains[g][idx] + (gain_h[g][idx] if g == p else 0.0) for g in names}
                gm = {g: gains[g][idx] - (gain_h[g][idx] if g == p else 0.0) for g in names}
                kpp, kdp = model.gain_matrices(gp)
                kpm, kdm = model.gain_matrices(gm)
                Pp = SampledArmsSystem(arms, omega, base_index[idx], kpp, kdp, _cache=shared).P(t)
                Pm = SampledArmsSystem(arms, omega, base_index[idx], kpm, kdm, _cache=shared).P(t)
                out[:, :, j] = (Pp - Pm) / (2.0 * gain_h[p][idx])[None, :, None, None]
            else:
                acc = np.zeros_like(out[:, :, j])
                sten = [stencils[p][b] for b in idx.tolist()]
                width = max(len(s) for s in sten)
                for k in range(width):
                    sel = np.array([b for b, s in enumerate(sten) if len(s) > k])
                    w = np.array([sten[b][k][0] for b in sel])
                    ai = np.array([sten[b][k][1] for b in sel], dtype=np.int64)
                    Pk = SampledArmsSystem(arms, omega, ai, kp[idx[sel]], kd[idx[sel]], _cache=shared).P(t)
                    acc[:, sel] += w[None, :, None, None] * Pk
                out[:, :, j] = acc / steps_fd[p][idx][None, :, None, None]
        return out

    X = np.stack([gains[p] if p in names else vals[p] for p in parameters], axis=1)
    scale = np.array([max(float(np.max(np.abs(X[:, j]))), 1e-12) for j in range(G)])
    sens = monodromy_sensitivity(sys, dP_arg if single else dP, G, result=res, tol=tol, rtol=rtol, scale=scale, balance=bal,
                                 context=context)
    act, grads, dmod = _active_set(sens.multipliers, sens.d_multipliers, active_rtol)
    err = sens.modulus_error_estimate[:, :, 0]
    simple = np.array([a.size == 1 for a in act])
    return RhoSensitivity(parameters=parameters, values=X, rho_max=np.abs(sens.multipliers[:, 0]),
                          gradient=dmod[:, :, 0], gradient_error=err, simple=simple, active=act,
                          active_gradients=grads, sensitivity=sens, liouville_residual=res.liouville_residual,
                          engine_calls=1 + sens.engine_calls)


def gain_sensitivity(arms, omega: float, arm_index, gains, names, tol: float | None = None,
                     rtol: float = DERIVATIVE_RTOL, active_rtol: float = ACTIVE_RTOL, balance=None, cache=None,
                     context: str = "") -> RhoSensitivity:
    """:math:`|\\rho|_{\\max}` and its exact gradient w.r.t. the gains of a batch of (arm, gains) pairs at one
    :math:`\\Omega` (the batched closed loops of :class:`flexstudy.engine.armbatch.SampledArmsSystem`).

    The gains enter :math:`P` affinely, so :math:`\\partial P/\\partial k_g` is a difference of two closed
    loops (exact to round-off); the monodromy's derivative comes from :func:`monodromy_sensitivity`
    with the value's steps and error control.

    Parameters
    ----------
    arms : list of ArmModel
        Entry b is ``arms[arm_index[b]]``; the arms share their gain names.
    omega : float
        rad/s.
    arm_index : array_like of int, shape (B,)
    gains : ndarray, shape (B, G)
        Gains in the order of ``names``.
    names : list of str
        The G gain names.
    tol : float, optional
        The value's accuracy (default: the first arm's ``numerics.tol``).
    balance : ndarray, optional
        The engine's scaling (default: from the batch).
    cache : dict, optional
        Shared cache of the arms' matrices (:class:`SampledArmsSystem`).

    Returns
    -------
    RhoSensitivity
        ``gradient`` is :math:`\\partial|\\rho|_{\\max}/\\partial k_g` (B, G); ``extra["steps"]`` the value's
        step counts.
    """
    from .armbatch import SampledArmsSystem

    arms = list(arms)
    names = list(names)
    idx = np.asarray(arm_index, dtype=np.int64)
    K = np.asarray(gains, dtype=float).reshape(idx.size, len(names))
    model = arms[0]
    num = model.numerics
    tol = float(num["tol"] if tol is None else tol)
    shared = {} if cache is None else cache
    G = len(names)

    def system(sub, Kc):
        kp, kd = model.gain_matrices({g: Kc[:, j] for j, g in enumerate(names)})
        return SampledArmsSystem(arms, omega, idx[sub], kp, kd, _cache=shared, balance=balance)

    sys = system(np.arange(idx.size), K)
    bal = balance_of(sys) if balance is None else np.asarray(balance, dtype=float)
    sys.balance = bal
    context = context or f"arm '{model.name}' at Omega = {omega:.6g} rad/s"
    res = solve_floquet(sys, tol=tol, method=num["method"], theta=num["stiffness_theta"], min_steps=num["min_steps"],
                        context=context + " (gradient)")
    h = np.maximum(1.0, np.abs(K))

    def dP(t, sub):
        sub = np.asarray(sub)
        m = 2 * model.n
        out = np.empty((np.asarray(t).size, sub.size, G, m, m))
        for j in range(G):
            e = np.zeros((sub.size, G))
            e[:, j] = h[sub, j]
            out[:, :, j] = (system(sub, K[sub] + e).P(t) - system(sub, K[sub] - e).P(t)) \
                / (2.0 * h[sub, j])[None, :, None, None]
        return out

    scale = np.array([max(float(np.max(np.abs(K[:, j]))), 1e-12) for j in range(G)]) if idx.size else np.ones(G)
    sens = monodromy_sensitivity(sys, dP, G, result=res, tol=tol, rtol=rtol, scale=scale, balance=bal,
                                 context=context + " (gradient)")
    act, grads, dmod = _active_set(sens.multipliers, sens.d_multipliers, active_rtol)
    simple = np.array([a.size == 1 for a in act], dtype=bool)
    return RhoSensitivity(parameters=names, values=K, rho_max=np.asarray(res.rho_max, dtype=float),
                          gradient=dmod[:, :, 0], gradient_error=sens.modulus_error_estimate[:, :, 0], simple=simple,
                          active=act, active_gradients=grads, sensitivity=sens,
                          liouville_residual=np.asarray(res.liouville_residual, dtype=float),
                          engine_calls=1 + sens.engine_calls,
                          extra={"steps": np.asarray(res.steps_used, dtype=int)})
