"""Any planar open chain of rigid and flexible bodies, described by an arm file (``model: chain``).

The equations of motion are derived symbolically by :mod:`flexstudy.models.symbolic`
(SymPy; exact floating-frame kinematics, Kane's method) and compiled to
vectorized numpy; this module reads the chain description, computes the numeric
parameters (modal integrals by Gauss quadrature of the mode shapes, as
:mod:`flexstudy.models.modes`) and serves the :class:`~flexstudy.models.base.ArmModel`
interface, so that every study runs on a chain unchanged.

Coordinates: the joint coordinates in chain order (rad for a revolute joint, m
for a prismatic one), then the modal coordinates of the flexible bodies, body by
body, mode by mode (m).  The gains are ``kp1.. kpA, kd1.. kdA``, one pair per joint.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import ConfigError
from .modes import ModalConstants, TipLoad, clamped_free_sigma, modal_constants
from .motion import HarmonicLaw
from .base import ArmModel
from .symbolic import BodyStructure, LinkStructure, compile_chain, parameter_names

__all__ = ["ChainArm", "ChainModalConstants", "chain_structure", "outboard_load"]

#: up to this many states, mass and bias run the scalar (math-module) code row by row: the
#: nonlinear integrators evaluate 1-2 states per call, where numpy's per-operation overhead
#: makes the vectorized code 10-30x slower
_SCALAR_ROWS = 8


@dataclass(frozen=True)
class ChainModalConstants(ModalConstants):
    """The modal constants of all flexible bodies of a chain, concatenated mode by mode.

    ``m`` and ``k_star`` are block diagonal; ``length`` (m), ``body`` (the
    1-based link index) and ``sigma`` (None when every body is clamped-free) have one entry per mode.
    """

    body: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    def weighted_slope_products(self, weight):  # pragma: no cover - one beam per ModalConstants only
        raise NotImplementedError("weighted slope products are per body: use ChainArm.body_modes")


def chain_structure(chain: list) -> tuple:
    """The :class:`~flexstudy.models.symbolic.LinkStructure` tuple of a validated ``chain`` list."""
    out = []
    for link in chain:
        b = link["body"]
        opts = b.get("options", {})
        flexible = b["kind"] == "flexible"
        out.append(LinkStructure(
            joint=link["joint"]["type"],
            body=BodyStructure(
                kind=b["kind"],
                n_modes=int(b.get("modes", {}).get("count", 1)) if flexible else 0,
                hub="hub" in b,
                payload="payload" in b,
                geometric_stiffness=bool(opts.get("geometric_stiffness", False)) if flexible else False,
                foreshortening=bool(opts.get("foreshortening", False)) if flexible else False,
            ),
        ))
    return tuple(out)


def outboard_load(chain: list, index: int, configuration) -> TipLoad:
    """The rigid load at the tip of flexible body ``index``: everything outboard, joints locked.

    Body ``index``'s own payload, and every later hub, body and payload, in the configuration
    ``configuration`` of the later joints, the flexible bodies undeformed (line masses
    :math:`\\mu l`, as in the chain model), summed about the tip of body ``index`` in its axes.

    Parameters
    ----------
    chain : list of dict
        The validated ``chain`` entries.
    index : int
        0-based link index of a flexible body.
    configuration : sequence of float
        The coordinates of the joints after it (rad or m), ``len(chain) - index - 1`` values.

    Returns
    -------
    TipLoad
        Mass (kg), first moment along the tip's axis (kg m) and inertia about the tip (kg m^2);
        the first moment normal to the axis is dropped (see :class:`~flexstudy.models.modes.TipLoad`).
    """
    total = {"m": 0.0, "s": np.zeros(2), "J": 0.0}

    def add(mass, at, inertia=0.0):
        total["m"] += mass
        total["s"] = total["s"] + mass * at
        total["J"] += inertia + mass * float(at @ at)

    p, phi = np.zeros(2), 0.0
    pay = chain[index]["body"].get("payload", {})
    add(float(pay.get("mass", 0.0)), p, float(pay.get("inertia", 0.0)))
    for link, q in zip(chain[index + 1:], np.asarray(configuration, dtype=float)):
        j, b = link["joint"], link["body"]
        if j["type"] == "revolute":
            phi += q
        else:
            d = np.asarray(j["direction"], dtype=float)
            p = p + _rot(phi) @ (d / np.hypot(*d)) * q
        R = _rot(phi)
        hub = b.get("hub", {})
        add(float(hub.get("mass", 0.0)), p, float(hub.get("inertia", 0.0)))
        if b["kind"] == "rigid":
            length = float(b["length"])
            com = np.asarray(b.get("com", [0.5 * length, 0.0]), dtype=float)
            add(float(b["mass"]), p + R @ com, float(b.get("inertia", 0.0)))
            end = length
        else:
            length, r = float(b["length"]), float(hub.get("radius", 0.0))
            mass = float(b["density"]) * float(b["area"]) * length
            add(mass, p + R @ np.array([r + 0.5 * length, 0.0]), mass * length**2 / 12.0)
            end = r + length
        p = p + R @ np.array([end, 0.0])
        pay = b.get("payload", {})
        add(float(pay.get("mass", 0.0)), p, float(pay.get("inertia", 0.0)))
    return TipLoad(mass=total["m"], first_moment=float(total["s"][0]), inertia=total["J"])


def _rot(phi: float) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


def _check_chain(data: dict, source: str) -> None:
    """Cross-checks the schema cannot express (the message names file, key, expected and found)."""
    chain, motion = data["chain"], data["motion"]
    if len(motion) != len(chain):
        raise ConfigError(
            f"{source}: motion: expected {len(chain)} law(s), one per joint of `chain`; got {len(motion)}"
        )
    for k, (link, law) in enumerate(zip(chain, motion)):
        j, b = link["joint"], link["body"]
        if "joint" in law and "name" in j and law["joint"] != j["name"]:
            raise ConfigError(
                f"{source}: motion[{k}].joint: expected {j['name']!r} (chain[{k}].joint.name); got {law['joint']!r}"
            )
        if j["type"] == "prismatic":
            d = np.asarray(j["direction"], dtype=float)
            if not np.hypot(*d) > 0:
                raise ConfigError(
                    f"{source}: chain[{k}].joint.direction: expected a non-zero vector in the plane; got {j['direction']}"
                )
        if b["kind"] == "rigid" and b.get("hub", {}).get("radius", 0.0) != 0.0:
            raise ConfigError(
                f"{source}: chain[{k}].body.hub.radius: expected 0 for a rigid body (its length is measured "
                f"from the joint); got {b['hub']['radius']}"
            )
        if b["kind"] == "flexible":
            md = b.get("modes", {})
            bl = md.get("beta_l")
            if bl is not None and len(bl) != md.get("count", 1):
                raise ConfigError(
                    f"{source}: chain[{k}].body.modes.beta_l: expected {md.get('count', 1)} value(s) "
                    f"(modes.count); got {len(bl)}"
                )
            conf = md.get("configuration")
            if conf is not None:
                if md.get("shape", "clamped_free") != "loaded":
                    raise ConfigError(
                        f"{source}: chain[{k}].body.modes.configuration: expected only with modes.shape "
                        f"'loaded' (the configuration of the outboard load); got it with shape "
                        f"{md.get('shape', 'clamped_free')!r}"
                    )
                if len(conf) != len(chain) - k - 1:
                    raise ConfigError(
                        f"{source}: chain[{k}].body.modes.configuration: expected {len(chain) - k - 1} value(s), "
                        f"one per joint outboard of this body; got {len(conf)}"
                    )
    names = [link["joint"].get("name", f"q_a{k + 1}") for k, link in enumerate(chain)]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise ConfigError(f"{source}: chain[*].joint.name: expected distinct joint names; got {dup} more than once")


@dataclass
class ChainArm(ArmModel):
    """A planar chain arm whose equations come from :mod:`flexstudy.models.symbolic`.

    Build it with :meth:`from_arm_data` (what :func:`flexstudy.load_arm` does).

    Attributes
    ----------
    chain : list of dict
        The validated ``chain`` entries of the arm file.
    gravity : ndarray, shape (2,)
        Gravitational acceleration vector in the base frame, m/s^2.
    params : dict
        ``{name: value}`` of every parameter of :func:`~flexstudy.models.symbolic.parameter_names`, SI units.
    """

    chain: list = field(default_factory=list)
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, -9.81]))

    kind: ClassVar[str] = "chain"

    def __post_init__(self):
        self.structure = chain_structure(self.chain)
        names, units, fnames, funits = [], [], [], []
        for k, link in enumerate(self.chain, start=1):
            j = link["joint"]
            names.append(j.get("name", f"q_a{k}"))
            revolute = j["type"] == "revolute"
            units.append("rad" if revolute else "m")
            fnames.append(f"τ_{k}" if revolute else f"F_{k}")
            funits.append("N m" if revolute else "N")
        # instance-level labels (the class-level ones of ArmModel are for the fixed kinds)
        self.actuated_names, self.joint_units = tuple(names), tuple(units)
        self.force_names, self.force_units = tuple(fnames), tuple(funits)
        super().__post_init__()
        self._pvec = np.array([self.params[nm] for nm in parameter_names(self.structure)], dtype=float)
        self._plist = self._pvec.tolist()
        self._compiled = None

    # -- construction ---------------------------------------------------------
    @classmethod
    def from_arm_data(cls, data: dict, source: str, numerics: dict) -> "ChainArm":
        """Build a chain arm from schema-validated arm-file content.

        Raises
        ------
        ConfigError
            On what the schema cannot check: a motion list not matching the joints,
            a zero prismatic direction, ``beta_l`` not matching ``modes.count``, repeated
            ``beta_l``, a modal mass matrix that is not positive definite, ``beta_l`` off the
            roots of cos(b) cosh(b) = -1 when ``modes.check_roots`` is true
            (:func:`flexstudy.models.modes.modal_constants`).
        """
        _check_chain(data, source)
        chain = data["chain"]
        grav = data.get("gravity", {})
        direction = np.asarray(grav.get("direction", [0.0, -1.0]), dtype=float)
        if not np.hypot(*direction) > 0:
            raise ConfigError(f"{source}: gravity.direction: expected a non-zero vector; got {grav.get('direction')}")
        g = float(grav.get("magnitude", 9.81)) * direction / np.hypot(*direction)
        structure = chain_structure(chain)
        params, body_modes = {}, []
        for k, (link, st) in enumerate(zip(chain, structure), start=1):
            j, b = link["joint"], link["body"]
            params[f"alpha_{k}"] = float(j.get("drag", 0.0))
            if st.joint == "prismatic":
                d = np.asarray(j["direction"], dtype=float)
                params[f"ux_{k}"], params[f"uy_{k}"] = d / np.hypot(*d)
            if st.body.kind == "rigid":
                length = float(b["length"])
                com = b.get("com", [0.5 * length, 0.0])
                params.update({f"m_{k}": float(b["mass"]), f"L_{k}": length, f"cx_{k}": float(com[0]),
                               f"cy_{k}": float(com[1]), f"J_{k}": float(b.get("inertia", 0.0))})
            else:
                md = b.get("modes", {})
                length = float(b["length"])
                shape = md.get("shape", "clamped_free")
                load = {}
                if shape == "loaded":  # the outboard chain in the stated or the mean configuration, locked
                    conf = md.get("configuration", [law["offset"] for law in data["motion"][k:]])
                    load = {"tip_load": outboard_load(chain, k - 1, conf),
                            "mass_per_length": float(b["density"]) * float(b["area"])}
                mc = modal_constants(length, int(md.get("count", 1)), md.get("beta_l"),
                                     check_roots=bool(md.get("check_roots", False)), source=source,
                                     key=f"chain[{k - 1}].body.modes.beta_l", shape=shape, **load)
                body_modes.append((k, mc))
                params.update({f"mu_{k}": float(b["density"]) * float(b["area"]), f"l_{k}": length,
                               f"r_{k}": float(b.get("hub", {}).get("radius", 0.0)),
                               f"EI_{k}": float(b["youngs_modulus"]) * float(b["second_moment"])})
                slope = mc.X_slope
                for i in range(mc.n_modes):
                    params.update({f"X_{k}_{i + 1}": mc.X_tip[i], f"Xp_{k}_{i + 1}": slope[i],
                                   f"C_{k}_{i + 1}": mc.C[i], f"D_{k}_{i + 1}": mc.D[i]})
                mats = {"m": mc.m, "k": mc.k_star}
                if st.body.geometric_stiffness:
                    mats["Gu"] = mc.weighted_slope_products(lambda x, l=length: l - x)
                    mats["Gx"] = mc.weighted_slope_products(lambda x, l=length: 0.5 * (l**2 - x**2))
                if st.body.geometric_stiffness or st.body.foreshortening:
                    mats["S"] = mc.weighted_slope_products(np.ones_like)
                for nm, a in mats.items():
                    for i in range(mc.n_modes):
                        for jj in range(i, mc.n_modes):
                            params[f"{nm}_{k}_{i + 1}_{jj + 1}"] = float(a[i, jj])
            if st.body.hub:
                params[f"mh_{k}"] = float(b["hub"].get("mass", 0.0))
                params[f"Jh_{k}"] = float(b["hub"].get("inertia", 0.0))
            if st.body.payload:
                params[f"mE_{k}"] = float(b["payload"].get("mass", 0.0))
                params[f"JE_{k}"] = float(b["payload"].get("inertia", 0.0))
        params["gx"], params["gy"] = float(g[0]), float(g[1])
        laws = [HarmonicLaw(float(m["offset"]), float(m["amplitude"]), m["waveform"]) for m in data["motion"]]
        return cls(name=data["name"], params=params, modes=_concat_modes(body_modes), laws=laws,
                   numerics=numerics, source=source, options={}, chain=chain, gravity=g)

    # -- the compiled equations (derived on first use, cached) ------------------
    @property
    def equations(self):
        """The :class:`~flexstudy.models.symbolic.CompiledChain` of this chain's structure."""
        if self._compiled is None:
            self._compiled = compile_chain(self.structure)
        return self._compiled

    @property
    def body_modes(self) -> dict:
        """``{link index (1-based): ModalConstants}`` of the flexible bodies (split from :attr:`modes`)."""
        md, out = self.modes, {}
        for k in sorted(set(md.body.tolist())):
            sel = np.flatnonzero(md.body == k)
            blk = np.ix_(sel, sel)
            out[k] = ModalConstants(beta_l=md.beta_l[sel], X_tip=md.X_tip[sel], C=md.C[sel], D=md.D[sel],
                                    m=md.m[blk], k_star=md.k_star[blk], length=float(md.length[sel[0]]),
                                    sigma=None if md.sigma is None else md.sigma[sel])
        return out

    def mass(self, q):
        """Mass matrix :math:`M(q)`, shape (nt, n, n)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.shape[0] <= _SCALAR_ROWS:  # a few states: the scalar code (numpy's per-call overhead dominates)
            f = self.equations.mass_1
            return np.concatenate([f(row, self._plist) for row in q.tolist()])
        return self.equations.mass(q, self._pvec)

    def bias(self, q, qd):
        """Bias forces :math:`b(q, \\dot q)` (Coriolis, centrifugal, gravity, elastic, drag), shape (nt, n)."""
        q, qd = np.atleast_2d(np.asarray(q, dtype=float)), np.atleast_2d(np.asarray(qd, dtype=float))
        q, qd = np.broadcast_arrays(q, qd)
        if q.shape[0] <= _SCALAR_ROWS:
            f = self.equations.bias_1
            return np.concatenate([f(a, b, self._plist) for a, b in zip(q.tolist(), qd.tolist())])
        return self.equations.bias(q, qd, self._pvec)

    def potential(self, q):
        """Potential energy V(q) (J): gravity (exact in the slopes), strain and, with
        ``geometric_stiffness``, the shortening's gravity terms."""
        return self.equations.potential(np.atleast_2d(np.asarray(q, dtype=float)), self._pvec)

    def kinetic(self, q, qd):
        """Kinetic energy :math:`\\tfrac12\\dot q^TM(q)\\dot q` (J), shape (nt,)."""
        qd = np.atleast_2d(np.asarray(qd, dtype=float))
        return 0.5 * np.einsum("ti,tij,tj->t", qd, self.mass(q), qd)

    def linear_matrices(self, t, omega: float):
        """:math:`M_L, C_L, K_L` (nt, n, n) and :math:`h_L` (nt, n) about the fundamental motion."""
        qR, qdR, qddR = self.fundamental(t, omega)
        a = self.n_actuated
        return self.equations.linear(qR[:, :a], qdR[:, :a], qddR[:, :a], self._pvec)

    def tip(self, q):
        """Position of the end of the last body (m), exact in the slopes; u enters with ``foreshortening``."""
        return self.equations.tip(np.atleast_2d(np.asarray(q, dtype=float)), self._pvec)

    def mode_tip_deflection(self, q):
        """Transverse tip deflection :math:`w(l) = \\sum_i X_i(l) q_{ei}` of the last flexible body (m), (nt,)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        md = self.modes
        if md.n_modes == 0:
            return np.zeros(q.shape[0])
        last = md.body == md.body.max()
        return q[:, self.n_actuated:][:, last] @ md.X_tip[last]

    @property
    def coordinate_labels(self) -> list:
        """``Δ<joint>`` then ``q_e<i>`` (one flexible body) or ``q_e<body><i>`` (several: body and mode digit)."""
        act = [f"Δ{a}" for a in self.actuated_names]
        md = self.modes
        bodies = sorted(set(md.body.tolist()))
        if len(bodies) <= 1:
            el = ["q_e"] if md.n_modes == 1 else [f"q_e{i + 1}" for i in range(md.n_modes)]
        else:
            el, count = [], {}
            for b in md.body.tolist():
                count[b] = count.get(b, 0) + 1
                el.append(f"q_e{b}{count[b]}")
        return act + el


def _concat_modes(body_modes) -> ChainModalConstants:
    if not body_modes:
        z = np.zeros(0)
        return ChainModalConstants(beta_l=z, X_tip=z, C=z, D=z, m=np.zeros((0, 0)), k_star=np.zeros((0, 0)),
                                   length=z, body=np.zeros(0, dtype=int))
    from scipy.linalg import block_diag

    cat = lambda f: np.concatenate([getattr(mc, f) for _, mc in body_modes])  # noqa: E731
    sigma = None
    if any(mc.sigma is not None for _, mc in body_modes):
        sigma = np.concatenate([clamped_free_sigma(mc.beta_l) if mc.sigma is None else mc.sigma for _, mc in body_modes])
    return ChainModalConstants(
        beta_l=cat("beta_l"), X_tip=cat("X_tip"), C=cat("C"), D=cat("D"), sigma=sigma,
        m=block_diag(*[mc.m for _, mc in body_modes]), k_star=block_diag(*[mc.k_star for _, mc in body_modes]),
        length=np.concatenate([np.full(mc.n_modes, mc.length) for _, mc in body_modes]),
        body=np.concatenate([np.full(mc.n_modes, k, dtype=int) for k, mc in body_modes]),
    )
