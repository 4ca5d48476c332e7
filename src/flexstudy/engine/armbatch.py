"""Closed loops of many arms at one Omega as one batch for the Floquet engine, and arms with parameters replaced.

:func:`sampled_arm` is an arm with some parameters replaced (its modal constants recomputed where
they depend on them); :class:`SampledArmsSystem` puts many (arm, gains) pairs at one
:math:`\\Omega` into one batch of the engine protocol (:class:`flexstudy.engine.floquet.FunctionSystem`:
``period``, ``batch``, ``P(t)``, ``trace(t)``, ``subset``).  The robustness analyses
(:mod:`flexstudy.design.robustness`) and the design-space sweeps (:mod:`flexstudy.sweeps.compute`) use both.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ConfigError
from ..models.modes import modal_constants

__all__ = ["sampled_arm", "SampledArmsSystem", "parameter_bounds"]

#: time grids whose per-arm matrices :class:`SampledArmsSystem` keeps
_GRIDS_KEPT = 6


def sampled_arm(arm, values: dict):
    """The arm with some parameters replaced (modal constants recomputed where they depend on them).

    Clamped-free shapes depend on ``length`` only. Loaded shapes (``modes.shape: loaded``, a tip point
    mass on the hand-written kinds) also depend on ``payload_mass``, ``density`` and ``area``; their
    roots are recomputed for the sampled values.
    """
    from ..models.modes import TipLoad

    params = {**arm.params, **{k: float(v) for k, v in values.items()}}
    kw = {"params": params}
    shape = getattr(arm.modes, "shape", "clamped_free")
    if shape == "clamped_free":
        if params["length"] != arm.params["length"]:
            kw["modes"] = modal_constants(params["length"], arm.modes.n_modes, list(arm.modes.beta_l))
    elif shape == "loaded" and getattr(arm, "kind", "") != "chain":
        deps = ("length", "payload_mass", "density", "area")
        if any(params.get(k) != arm.params.get(k) for k in deps):
            kw["modes"] = modal_constants(params["length"], arm.modes.n_modes, shape="loaded",
                                          tip_load=TipLoad(mass=float(params.get("payload_mass", 0.0))),
                                          mass_per_length=float(params["density"]) * float(params["area"]))
    else:
        raise ConfigError(f"arm '{arm.name}': sampled parameters of an arm with {shape!r} mode shapes "
                          f"({getattr(arm, 'kind', '?')} model) are not supported; got {sorted(values)}")
    return dataclasses.replace(arm, **kw)


class SampledArmsSystem:
    """Closed loops of many (arm, gains) pairs at one Omega, as one batch for the Floquet engine.

    Entry b is arm ``arms[arm_index[b]]`` with gain matrices ``kp[b]``, ``kd[b]``;
    :math:`P(t)` and :math:`\\mathrm{tr}P(t)` are built as in :class:`flexstudy.engine.linsys.ClosedLoopSystem`.

    Parameters
    ----------
    arms : list of ArmModel
    omega : float
        rad/s.
    arm_index : ndarray of int, shape (B,)
    kp, kd : ndarray, shape (B, n, n)
    """

    def __init__(self, arms, omega, arm_index, kp, kd, _cache=None, balance=None):
        self.arms, self.omega = list(arms), float(omega)
        self.arm_index, self.kp, self.kd = np.asarray(arm_index), kp, kd
        self._cache = {} if _cache is None else _cache
        #: the engine's scaling; None: from the batch (:func:`flexstudy.engine.floquet.balance_of`)
        self.balance = balance

    @property
    def period(self) -> float:
        return 2.0 * math.pi / self.omega

    @property
    def batch(self) -> int:
        return self.kp.shape[0]

    def subset(self, index):
        index = np.asarray(index)
        return SampledArmsSystem(self.arms, self.omega, self.arm_index[index], self.kp[index], self.kd[index],
                                 self._cache, self.balance)

    def _parts(self, t):
        """:math:`M_L^{-1}, C_L, K_L` of the entries' arms, (nt, B, n, n).

        Each arm's matrices on a time grid are computed once and kept for the last few grids (the
        engine asks for the same grid of the same or of other entries several times: stiffness
        rule, Magnus nodes, trace, error estimate).
        """
        t = np.asarray(t, dtype=float)
        gkey = (t.size, t.tobytes())
        per_arm = self._cache.get(gkey)
        if per_arm is None:
            while len(self._cache) >= _GRIDS_KEPT:
                self._cache.pop(next(iter(self._cache)))
            per_arm = self._cache[gkey] = {}
        used, pos = np.unique(self.arm_index, return_inverse=True)
        for a in used.tolist():
            if a not in per_arm:
                M, C, K = self.arms[a].linear_matrices(t, self.omega)[:3]
                if np.array_equal(np.broadcast_to(M[:1], M.shape), M):  # M_L constant over the period (single-link)
                    Minv = np.broadcast_to(np.linalg.inv(M[:1]), M.shape)
                else:
                    Minv = np.linalg.inv(M)
                per_arm[a] = (Minv, C, K)
        if used.size == 1:
            Minv, C, K = per_arm[int(used[0])]
            b = self.arm_index.size
            return tuple(np.broadcast_to(x[:, None], (x.shape[0], b) + x.shape[1:]) for x in (Minv, C, K))
        stack = [np.stack([per_arm[a][i] for a in used.tolist()], axis=1) for i in range(3)]
        return tuple(s[:, pos] for s in stack)

    def P(self, t):
        Minv, C, K = self._parts(t)
        n = self.kp.shape[-1]
        nt, b = Minv.shape[0], self.batch
        out = np.zeros((nt, b, 2 * n, 2 * n))
        out[:, :, :n, n:] = np.eye(n)
        out[:, :, n:, :n] = -Minv @ (K + self.kp[None])
        out[:, :, n:, n:] = -Minv @ (C + self.kd[None])
        return out

    def trace(self, t):
        Minv, C, _ = self._parts(t)
        return -np.einsum("tbij,tbji->tb", Minv, C + self.kd[None])


def parameter_bounds(arm, name: str) -> tuple[float, bool]:
    """Lower bound of an arm parameter and whether it is strict, from the arm schema.

    ``positive`` parameters must stay > 0, ``nonnegative`` ones >= 0; a parameter the schema does
    not bound keeps the sign of its nominal value.
    """
    from ..validation import load_schema

    defs = load_schema("arm").get("$defs", {})
    prop = defs.get(getattr(arm, "kind", ""), {}).get("properties", {}).get(name, {})
    ref = prop.get("$ref", "").rsplit("/", 1)[-1]
    spec = {**defs.get(ref, {}), **prop} if ref else prop
    if "exclusiveMinimum" in spec:
        return float(spec["exclusiveMinimum"]), True
    if "minimum" in spec:
        return float(spec["minimum"]), False
    nominal = float(arm.params[name])
    if nominal > 0:
        return 0.0, True
    if nominal == 0:
        return 0.0, False
    return -math.inf, False
