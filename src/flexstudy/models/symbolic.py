"""Symbolic derivation of a planar flexible chain's equations of motion, compiled to numpy.

A chain is a sequence of links ``(joint, body)`` from a fixed base.  Joint k is
revolute (it turns the frame by :math:`q_k`) or prismatic (it moves the frame by
:math:`q_k` along a unit vector :math:`(u_x, u_y)` of the previous frame).  Body k
is rigid (mass, length L to the next joint along its x axis, centre of mass
:math:`(c_x, c_y)`, inertia about it) or a flexible Euler-Bernoulli beam clamped at
radius r of an optional hub, whose points sit at (floating frame, assumed modes,
single-link eq. 1)

.. math::
    s(x) = \\big(r + x,\\; w(x)\\big),\\qquad w = \\sum_i X_i(x) q_{ei}.

The next joint sits at the deformed tip :math:`s(l)` and its frame is turned by the
tip slope :math:`\\theta = w'(l) = \\sum_i X_i'(l) q_{ei}` (exactly: the outboard frame's
angle is the joint angle plus θ, with no small-angle expansion); a tip payload (mass,
rotary inertia) and a hub (mass, inertia) are optional.

**The model is exact in these kinematics.**  Every body's kinetic energy is the exact
quadratic form :math:`\\tfrac12\\int|v|^2dm` of its velocity field and the gravity
potential is exact, in the joint and the elastic coordinates alike; the strain energy
is :math:`\\tfrac12 EI\\,q_e^Tk^*q_e`.  With :math:`\\Phi_b` the rows of body b's frame
velocity :math:`(v_x, v_y)` (its own axes), angular velocity ω and modal rates as
linear forms in :math:`\\dot q`, its kinetic energy is
:math:`\\tfrac12\\dot q^T\\Phi_b^TG_b\\Phi_b\\dot q` with :math:`G_b` the Gram matrix of its
velocity field; for a flexible body (:math:`\\mu = \\rho A`)

.. math::
    G_b = \\begin{pmatrix} \\mu l & 0 & -S_y & 0\\\\ 0 & \\mu l & S_x & \\mu C^T\\\\
          -S_y & S_x & I_s & \\mu(rC + D)^T\\\\ 0 & \\mu C & \\mu(rC + D) & \\mu m\\end{pmatrix},\\quad
    S_x = \\mu\\big(rl + \\tfrac{l^2}{2}\\big),\\ S_y = \\mu C^Tq_e,\\
    I_s = \\mu\\big(r^2l + rl^2 + \\tfrac{l^3}{3} + q_e^Tmq_e\\big),

so :math:`M(q) = \\sum_b\\Phi_b^TG_b\\Phi_b` is positive definite at any deflection, and
the modal constants of :mod:`flexstudy.models.modes` (:math:`X_i(l), X_i'(l), C_i, D_i, m_{ij},
k^*_{ij}`) are all the model needs.  The equations :math:`M(q)\\ddot q + b(q,\\dot q) = Q`
come by Kane's method (equivalent to Lagrange's equations):
:math:`b = \\sum_b\\Phi_b^Tf_b + \\alpha\\dot q + EIk^*q_e`, with :math:`f_b` the body's
inertia force at :math:`\\ddot q = 0` (velocity-product accelerations propagated
outwards, gravity as an upward acceleration of the base).

Option ``geometric_stiffness`` adds the axial shortening :math:`u(x) = -\\tfrac12\\int_0^x
w'^2d\\xi` (second order in :math:`q_e`) through its terms of second order: u times the
rigid motion, in the body itself and (by the shortened tip) in everything beyond it
(:func:`_axial_energies`; the single-link option, with :math:`G_u = \\int(l-x)X'X'^Tdx`,
:math:`G_x = \\int\\tfrac12(l^2-x^2)X'X'^Tdx`, :math:`S = \\int X'X'^Tdx`).  Option
``foreshortening`` puts :math:`u(l)` into the reported tip position only.

The linearization about the fundamental motion (:math:`q_e^R = 0`) is exact:
:math:`M_L = M(q^R)`, :math:`C_L = \\partial b/\\partial\\dot q`,
:math:`K_L = \\partial(M\\ddot q^R + b)/\\partial q`, and :math:`h_L = -(M\\ddot q^R + b)`
on the elastic rows (0 on the actuated rows, whose residual is the rigid actuator force),
by forward differentiation of the same equations (:class:`_Duals`).  It needs only the
Lagrangian's terms up to second order in the elastic coordinates.

Everything is derived with symbolic parameters, so the result depends only on the
chain's *structure* (joint types, body kinds, numbers of modes, options).  Every
intermediate quantity is a named temporary of one straight-line program
(:class:`_Program`), printed as vectorized numpy source and cached in memory and on disk
(keyed by a hash of the structure, this module's source and the SymPy version), so a
model is derived once per structure and machine.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from ..cache import CACHE_ENV, cache_dir, write_atomic  # noqa: F401  (CACHE_ENV, cache_dir re-exported)

__all__ = ["BodyStructure", "LinkStructure", "CompiledChain", "compile_chain", "parameter_names",
           "structure_key", "cache_dir"]


@dataclass(frozen=True)
class BodyStructure:
    """What the derivation needs to know about a body (no numbers).

    Attributes
    ----------
    kind : {"rigid", "flexible"}
    n_modes : int
        Assumed modes (0 for a rigid body).
    hub : bool
        The body has a hub (mass and inertia at its root joint).
    payload : bool
        The body carries a tip payload (mass and rotary inertia).
    geometric_stiffness : bool
        Keep the axial shortening u in the energies, through its second-order terms (flexible bodies).
    foreshortening : bool
        Keep u in the tip position reported by :func:`tip` (flexible bodies).
    """

    kind: str
    n_modes: int = 0
    hub: bool = False
    payload: bool = False
    geometric_stiffness: bool = False
    foreshortening: bool = False


@dataclass(frozen=True)
class LinkStructure:
    """A joint type (``"revolute"`` / ``"prismatic"``) and the body it moves."""

    joint: str
    body: BodyStructure


def parameter_names(structure) -> list:
    """Names of the numeric parameters of a chain structure, in the order of the parameter vector.

    Per link k (1-based): ``alpha_k`` (joint drag), ``ux_k, uy_k`` (prismatic
    direction); rigid body ``m_k, L_k, cx_k, cy_k, J_k``; flexible body ``mu_k, l_k,
    r_k, EI_k`` and per mode ``X_k_i, Xp_k_i, C_k_i, D_k_i`` and per pair i <= j
    ``m_k_i_j, k_k_i_j`` (and ``Gu_k_i_j, Gx_k_i_j`` with geometric stiffness,
    ``S_k_i_j`` with geometric stiffness or foreshortening); hub ``mh_k, Jh_k``;
    payload ``mE_k, JE_k``; finally gravity ``gx, gy``.
    """
    names = []
    for k, link in enumerate(structure, start=1):
        names.append(f"alpha_{k}")
        if link.joint == "prismatic":
            names += [f"ux_{k}", f"uy_{k}"]
        b = link.body
        if b.kind == "rigid":
            names += [f"m_{k}", f"L_{k}", f"cx_{k}", f"cy_{k}", f"J_{k}"]
        else:
            names += [f"mu_{k}", f"l_{k}", f"r_{k}", f"EI_{k}"]
            for i in range(1, b.n_modes + 1):
                names += [f"X_{k}_{i}", f"Xp_{k}_{i}", f"C_{k}_{i}", f"D_{k}_{i}"]
            pairs = [(i, j) for i in range(1, b.n_modes + 1) for j in range(i, b.n_modes + 1)]
            names += [f"m_{k}_{i}_{j}" for i, j in pairs] + [f"k_{k}_{i}_{j}" for i, j in pairs]
            if b.geometric_stiffness:
                names += [f"Gu_{k}_{i}_{j}" for i, j in pairs] + [f"Gx_{k}_{i}_{j}" for i, j in pairs]
            if b.geometric_stiffness or b.foreshortening:
                names += [f"S_{k}_{i}_{j}" for i, j in pairs]
        if b.hub:
            names += [f"mh_{k}", f"Jh_{k}"]
        if b.payload:
            names += [f"mE_{k}", f"JE_{k}"]
    return names + ["gx", "gy"]


def structure_key(structure) -> str:
    """Hash of the structure, this module's source and the SymPy version (the cache key)."""
    import sympy

    h = hashlib.sha256()
    h.update(repr(tuple(structure)).encode())
    h.update(Path(__file__).read_bytes())
    h.update(sympy.__version__.encode())
    return h.hexdigest()[:24]


# ----------------------------------------------------------------------------
# straight-line programs: every intermediate quantity a named temporary
# ----------------------------------------------------------------------------


class _Program:
    """A straight-line program: temporaries ``_t<i> = <expression>`` in order of creation.

    :meth:`let` names every expression that is not an atom once (equal expressions share one
    temporary), so each definition is a small expression of earlier temporaries, symbols and
    parameters: the derivation never builds, differentiates or searches large expression trees.
    """

    def __init__(self, variables=()):
        self.defs = []   # [(temporary, expression)]
        self.index = {}  # temporary -> position in defs
        self.memo = {}   # expression -> temporary
        #: the state variables and the temporaries that depend on them (arrays in the vectorized code)
        self.arrays = set(variables)

    def let(self, e):
        import sympy as sp

        e = sp.sympify(e)
        if e.is_Atom or (e.is_Mul and len(e.args) == 2 and e.args[0] is sp.S.NegativeOne and e.args[1].is_Atom):
            return e
        s = self.memo.get(e)
        if s is None:
            # names that sort parameter-only temporaries (A<i>) before the parameters and the
            # state-dependent ones (z<i>) after them: SymPy orders a product's factors by name, so
            # the printed product multiplies its scalars first and touches each array once
            array = not self.arrays.isdisjoint(e.free_symbols)
            s = sp.Symbol(f"{'z' if array else 'A'}{len(self.defs)}")
            if array:
                self.arrays.add(s)
            self.memo[e] = s
            self.index[s] = len(self.defs)
            self.defs.append((s, e))
        return s

    def needed(self, exprs):
        """The definitions the expressions depend on, in program order."""
        need, stack = set(), [s for e in exprs for s in e.free_symbols if s in self.index]
        while stack:
            s = stack.pop()
            if s not in need:
                need.add(s)
                stack += [t for t in self.defs[self.index[s]][1].free_symbols if t in self.index and t not in need]
        return [self.defs[i] for i in sorted(self.index[s] for s in need)]


class _Exprs:
    """Values as SymPy expressions, named in a program (``prog``) or inline (``prog=None``)."""

    def __init__(self, prog=None):
        self.prog = prog

    def let(self, x):
        return self.prog.let(x) if self.prog is not None else x

    @staticmethod
    def c(x):
        import sympy as sp

        return sp.sympify(x)

    def cos(self, x):
        import sympy as sp

        return self.let(sp.cos(x))

    def sin(self, x):
        import sympy as sp

        return self.let(sp.sin(x))

    @staticmethod
    def is_zero(x):
        return x == 0


class _Duals:
    """First-order forward differentiation at the fundamental motion.

    A value is ``D(v, d)``: its value v at the reference state (:math:`q_e = \\dot q_e = \\ddot q_e = 0`,
    the joint variables symbolic) and its derivatives ``d = {variable: derivative}`` there, with respect
    to every q, q̇ and q̈, each component a temporary of ``prog``.  Running the equations of motion on
    these values gives :math:`M_L, C_L, K_L` and :math:`h_L` directly.
    """

    def __init__(self, prog):
        import sympy as sp

        let = prog.let

        class D:
            __slots__ = ("v", "d")

            def __init__(self, v, d=None):
                self.v, self.d = v, (d or {})

            def __add__(self, o):
                o = lift(o)
                d = dict(self.d)
                for k, x in o.d.items():
                    d[k] = let(d[k] + x) if k in d else x
                return D(let(self.v + o.v), {k: x for k, x in d.items() if x != 0})

            __radd__ = __add__

            def __neg__(self):
                return D(-self.v, {k: -x for k, x in self.d.items()})

            def __sub__(self, o):
                return self + (-lift(o))

            def __rsub__(self, o):
                return lift(o) + (-self)

            def __mul__(self, o):
                o = lift(o)
                d = {}
                for k in list(self.d) + [k for k in o.d if k not in self.d]:
                    t = self.d[k] * o.v if k in self.d else 0
                    if k in o.d:
                        t = t + self.v * o.d[k]
                    t = let(t)
                    if t != 0:
                        d[k] = t
                return D(let(self.v * o.v), d)

            __rmul__ = __mul__

            def __truediv__(self, o):  # by a constant
                return self * (sp.S.One / sp.sympify(o))

        def lift(x):
            return x if isinstance(x, D) else D(sp.sympify(x))

        self.D, self.c, self.sp, self.prog = D, lift, sp, prog

    @staticmethod
    def let(x):
        return x

    def cos(self, x):
        let, sp = self.prog.let, self.sp
        c = let(sp.cos(x.v))
        if not x.d:
            return self.D(c)
        s = let(sp.sin(x.v))
        return self.D(c, {k: let(-s * dx) for k, dx in x.d.items()})

    def sin(self, x):
        let, sp = self.prog.let, self.sp
        s = let(sp.sin(x.v))
        if not x.d:
            return self.D(s)
        c = let(sp.cos(x.v))
        return self.D(s, {k: let(c * dx) for k, dx in x.d.items()})

    def is_zero(self, x):
        return (x.v == 0 and not x.d) if isinstance(x, self.D) else x == 0

    def variable(self, sym, value):
        """A coordinate (or its rate) with value ``value`` at the reference (the symbol or 0)."""
        return self.D(value, {sym: self.sp.S.One})


# linear forms in the velocities: {coordinate index: coefficient}


def _fadd(alg, a, b):
    out = dict(a)
    for k, x in b.items():
        out[k] = alg.let(out[k] + x) if k in out else x
    return {k: x for k, x in out.items() if not alg.is_zero(x)}


def _fscale(alg, a, s):
    out = {k: alg.let(x * s) for k, x in a.items()}
    return {k: x for k, x in out.items() if not alg.is_zero(x)}


def _fdot(alg, a, v):
    out = 0
    for k, x in a.items():
        out = out + x * v[k]
    return alg.let(out)


def _rotate(alg, angle, vx, vy, ax, ay):
    """Velocity forms (vx, vy) and acceleration (ax, ay) in axes turned by ``angle``."""
    c, s = alg.cos(angle), alg.sin(angle)
    nx = {k: alg.let(c * vx.get(k, 0) + s * vy.get(k, 0)) for k in list(vx) + [k for k in vy if k not in vx]}
    ny = {k: alg.let(c * vy.get(k, 0) - s * vx.get(k, 0)) for k in list(vx) + [k for k in vy if k not in vx]}
    return ({k: x for k, x in nx.items() if not alg.is_zero(x)}, {k: x for k, x in ny.items() if not alg.is_zero(x)},
            alg.let(c * ax + s * ay), alg.let(c * ay - s * ax))


# ----------------------------------------------------------------------------
# the chain's equations of motion (Kane's method, exact floating-frame kinematics)
# ----------------------------------------------------------------------------


def _symbols(structure):
    import sympy as sp

    n_act = len(structure)
    n_el = sum(l.body.n_modes for l in structure)
    n = n_act + n_el
    q = sp.symbols(f"q1:{n + 1}", real=True)
    qd = sp.symbols(f"qd1:{n + 1}", real=True)
    qdd = sp.symbols(f"qdd1:{n + 1}", real=True)
    P = {name: sp.Symbol(name, real=True) for name in parameter_names(structure)}
    return q, qd, qdd, P


def _quad(P, prefix, k, qa, qb):
    """:math:`q_a^T G q_b` of a symmetric modal matrix named ``prefix_k_i_j``."""
    n = len(qa)
    out = 0
    for i in range(n):
        for j in range(n):
            lo, hi = min(i, j) + 1, max(i, j) + 1
            out += P[f"{prefix}_{k}_{lo}_{hi}"] * qa[i] * qb[j]
    return out


def _bodies(structure, P, alg, q, qd):
    """Every body's velocity basis, generalized mass and velocity-product inertia force.

    Frames are propagated from the base outwards in their own axes: the velocity of frame
    k's origin as linear forms in q̇ (``vx, vy``), its angular velocity (``w``) and the
    acceleration of its origin at :math:`\\ddot q = 0` (``ax, ay``, with gravity as an
    upward acceleration of the base).  A body with velocity basis
    :math:`\\Phi = [v_x; v_y; \\omega; \\dot q_e]` (rows of forms) has the generalized mass G
    (the Gram matrix of its velocity field) and the inertia force f at :math:`\\ddot q = 0`;
    its share of the equations of motion is :math:`\\Phi^T(G\\Phi\\ddot q + f)`.

    Returns
    -------
    list of (rows, G, f)
        ``rows``: list of forms; ``G``: ``{(a, b): value}`` for a <= b; ``f``: list of values.
    """
    let, c = alg.let, alg.c
    vx, vy, w = {}, {}, {}
    ax, ay = c(-P["gx"]), c(-P["gy"])
    slope = None  # the tip slope of the previous (flexible) body, turning the next frame
    e0 = len(structure)
    out = []
    for k, link in enumerate(structure, start=1):
        j = k - 1
        if link.joint == "revolute":
            vx, vy, ax, ay = _rotate(alg, q[j] if slope is None else slope + q[j], vx, vy, ax, ay)
            w = _fadd(alg, w, {j: c(1)})
        else:
            if slope is not None:
                vx, vy, ax, ay = _rotate(alg, slope, vx, vy, ax, ay)
            ux, uy = c(P[f"ux_{k}"]), c(P[f"uy_{k}"])
            om = _fdot(alg, w, qd)
            dx, dy = let(q[j] * ux), let(q[j] * uy)
            vx = _fadd(alg, _fadd(alg, vx, _fscale(alg, w, -dy)), {j: ux})
            vy = _fadd(alg, _fadd(alg, vy, _fscale(alg, w, dx)), {j: uy})
            om2 = let(om * om)
            ax, ay = let(ax - om2 * dx - 2 * om * qd[j] * uy), let(ay - om2 * dy + 2 * om * qd[j] * ux)
        om = _fdot(alg, w, qd)
        om2 = let(om * om)
        b = link.body
        if b.hub:
            mh, jh = c(P[f"mh_{k}"]), c(P[f"Jh_{k}"])
            out.append(([vx, vy, w], {(0, 0): mh, (1, 1): mh, (2, 2): jh}, [let(mh * ax), let(mh * ay), 0]))
        if b.kind == "rigid":
            m, L, cx, cy, jc = (c(P[f"{s}_{k}"]) for s in ("m", "L", "cx", "cy", "J"))
            G = {(0, 0): m, (1, 1): m, (0, 2): let(-m * cy), (1, 2): let(m * cx),
                 (2, 2): let(jc + m * (cx * cx + cy * cy))}
            f = [let(m * (ax - om2 * cx)), let(m * (ay - om2 * cy)), let(m * (cx * ay - cy * ax))]
            out.append(([vx, vy, w], G, f))
            vy = _fadd(alg, vy, _fscale(alg, w, L))  # the next joint at (L, 0)
            ax = let(ax - om2 * L)
            slope = None
        else:
            nm = b.n_modes
            idx = list(range(e0, e0 + nm))
            e0 += nm
            mu, l, r = (c(P[f"{s}_{k}"]) for s in ("mu", "l", "r"))
            X, Xp, C, D = ([c(P[f"{s}_{k}_{i + 1}"]) for i in range(nm)] for s in ("X", "Xp", "C", "D"))
            m = [[c(P[f"m_{k}_{min(i, jj) + 1}_{max(i, jj) + 1}"]) for jj in range(nm)] for i in range(nm)]
            qe, qed = [q[e] for e in idx], [qd[e] for e in idx]
            mq = [let(sum((m[i][jj] * qe[jj] for jj in range(nm)), 0)) for i in range(nm)]
            s1x = let(mu * (r * l + l * l / 2))
            s1y = let(mu * sum((C[i] * qe[i] for i in range(nm)), 0))
            i_s = let(mu * (r * r * l + r * l * l + l * l * l / 3 + sum((qe[i] * mq[i] for i in range(nm)), 0)))
            G = {(0, 0): let(mu * l), (1, 1): let(mu * l), (0, 2): -s1y, (1, 2): s1x, (2, 2): i_s}
            for i in range(nm):
                G[(1, 3 + i)] = let(mu * C[i])
                G[(2, 3 + i)] = let(mu * (r * C[i] + D[i]))
                for jj in range(i, nm):
                    G[(3 + i, 3 + jj)] = let(mu * m[i][jj])
            cqd = sum((C[i] * qed[i] for i in range(nm)), 0)
            qmqd = sum((mq[i] * qed[i] for i in range(nm)), 0)
            f = [let(mu * l * ax - om2 * s1x - 2 * om * mu * cqd), let(mu * l * ay - om2 * s1y),
                 let(s1x * ay - s1y * ax + 2 * om * mu * qmqd)]
            f += [let(mu * (C[i] * ay - om2 * mq[i])) for i in range(nm)]
            out.append(([vx, vy, w] + [{e: c(1)} for e in idx], G, f))
            # the next joint at the deformed tip (r + l, w(l)), its frame turned by the slope w'(l)
            wl = let(sum((X[i] * qe[i] for i in range(nm)), 0))
            wld = let(sum((X[i] * qed[i] for i in range(nm)), 0))
            vx = _fadd(alg, vx, _fscale(alg, w, -wl))
            vy = _fadd(alg, _fadd(alg, vy, _fscale(alg, w, let(r + l))), dict(zip(idx, X)))
            ax, ay = let(ax - om2 * (r + l) - 2 * om * wld), let(ay - om2 * wl)
            w = _fadd(alg, w, dict(zip(idx, Xp)))
            slope = let(sum((Xp[i] * qe[i] for i in range(nm)), 0))
        if b.payload:
            me, je = c(P[f"mE_{k}"]), c(P[f"JE_{k}"])
            out.append(([vx, vy, w], {(0, 0): me, (1, 1): me, (2, 2): je}, [let(me * ax), let(me * ay), 0]))
    return out


def _gram(G, a, b):
    return G.get((a, b) if a <= b else (b, a))


def _mass_and_bias(alg, bodies, n):
    """:math:`M = \\sum \\Phi^TG\\Phi` (upper triangle, as lists of terms) and :math:`b = \\sum \\Phi^Tf`."""
    M = [[[] for _ in range(n)] for _ in range(n)]
    b = [[] for _ in range(n)]
    for rows, G, f in bodies:
        nr = len(rows)
        for cc in range(nr):
            h = {}
            for a in range(nr):
                g = _gram(G, a, cc)
                if g is not None and not alg.is_zero(g):
                    h = _fadd(alg, h, _fscale(alg, rows[a], g))
            for i, x in rows[cc].items():
                for jj, y in h.items():
                    if i <= jj:
                        M[i][jj].append(x * y)
        for a in range(nr):
            if not alg.is_zero(f[a]):
                for i, x in rows[a].items():
                    b[i].append(x * f[a])
    return M, b


def _equations_at_reference(alg, bodies, n, qdd):
    """:math:`E = \\sum\\Phi^T(G\\Phi\\ddot q + f)` as first-order values about the fundamental motion."""
    E = [alg.c(0) for _ in range(n)]
    for rows, G, f in bodies:
        nr = len(rows)
        acc = [_fdot(alg, r, qdd) for r in rows]
        for a in range(nr):
            g = f[a] if not isinstance(f[a], int) else alg.c(f[a])
            for cc in range(nr):
                gac = _gram(G, a, cc)
                if gac is not None:
                    g = g + gac * acc[cc]
            for i, x in rows[a].items():
                E[i] = E[i] + x * g
    return E


def _positions(structure, P, alg, q, foreshortening=False):
    """Gravity potential and tip position (base frame), exact in the joint angles and the slopes.

    With ``foreshortening`` the next joint of a body with that option sits at its shortened tip
    :math:`r + l + u(l)` (the reported tip position); the potential never holds u (the axial
    shortening's potential is :func:`_axial_energies`).
    """
    let, c = alg.let, alg.c
    gx, gy = c(P["gx"]), c(P["gy"])
    px, py, phi = c(0), c(0), c(0)
    V = 0
    e0 = len(structure)
    for k, link in enumerate(structure, start=1):
        j = k - 1
        if link.joint == "revolute":
            phi = let(phi + q[j])
            cs, sn = alg.cos(phi), alg.sin(phi)
        else:
            cs, sn = alg.cos(phi), alg.sin(phi)
            ux, uy = c(P[f"ux_{k}"]), c(P[f"uy_{k}"])
            px, py = let(px + (cs * ux - sn * uy) * q[j]), let(py + (sn * ux + cs * uy) * q[j])
        b = link.body
        if b.hub:
            V = V - c(P[f"mh_{k}"]) * (gx * px + gy * py)
        if b.kind == "rigid":
            m, L, cx, cy = (c(P[f"{s}_{k}"]) for s in ("m", "L", "cx", "cy"))
            V = V - m * (gx * (px + cs * cx - sn * cy) + gy * (py + sn * cx + cs * cy))
            sx, sy, th = L, 0, None
        else:
            nm = b.n_modes
            qe = q[e0:e0 + nm]
            mu, l, r = (c(P[f"{s}_{k}"]) for s in ("mu", "l", "r"))
            s1x = let(mu * (r * l + l * l / 2))
            s1y = let(mu * sum((c(P[f"C_{k}_{i + 1}"]) * qe[i] for i in range(nm)), 0))
            V = V - gx * (mu * l * px + cs * s1x - sn * s1y) - gy * (mu * l * py + sn * s1x + cs * s1y)
            sx = r + l
            if foreshortening and b.foreshortening:
                sx = sx - _quad({key: c(v) for key, v in P.items()}, "S", k, qe, qe) / 2
            sy = let(sum((c(P[f"X_{k}_{i + 1}"]) * qe[i] for i in range(nm)), 0))
            th = let(sum((c(P[f"Xp_{k}_{i + 1}"]) * qe[i] for i in range(nm)), 0))
            e0 += nm
        px, py = let(px + cs * sx - sn * sy), let(py + sn * sx + cs * sy)
        if th is not None:
            phi = let(phi + th)
        if b.payload:
            V = V - c(P[f"mE_{k}"]) * (gx * px + gy * py)
    return alg.let(V), (px, py)


def _axial_energies(structure, P, q, qd):
    """The energies' terms in the axial shortening u of the bodies with ``geometric_stiffness``.

    u(x) = -1/2 ∫_0^x w'^2 is second order in the elastic coordinates; its terms of second order
    (u times the rigid motion, the model's geometric stiffness) are kept, those of higher order
    are not.  A shortening u(x) of body k moves its points by (u, 0) in its frame and everything
    beyond its tip by (u(l), 0); to first order in u, with the rest of the chain rigid
    (:math:`q_e = 0`),

    .. math::
        T_u = \\mu\\big(v_x\\dot U + v_y\\omega U + \\omega^2(rU + U_x)\\big)
              + p_{out}\\cdot(\\dot u(l),\\ \\omega u(l)),\\qquad
        V_u = -(\\mathbf g\\cdot\\mathbf e_x)\\,(\\mu U + m_{out}u(l)),

    with :math:`U = \\int u = -\\tfrac12 q_e^TG_uq_e`, :math:`U_x = \\int xu = -\\tfrac12 q_e^TG_xq_e`,
    :math:`u(l) = -\\tfrac12 q_e^TSq_e`, :math:`(v_x, v_y, \\omega)` the body frame's velocity in its
    own axes, :math:`p_{out}` and :math:`m_{out}` the linear momentum (in those axes) and mass of
    everything beyond the tip.  Returns (T_u, V_u) as inline SymPy expressions.
    """
    import sympy as sp

    n_act = len(structure)
    # the rigid chain (q_e = 0) in the base frame: per item (link, beyond-tip flag) momentum and mass
    items = []  # (link k, at_tip, mass, momentum x, momentum y)
    frames = {}  # link k -> (phi, vx, vy, omega) of the body frame, base axes
    px_dot, py_dot, phi, om = 0, 0, 0, 0
    for k, link in enumerate(structure, start=1):
        j = k - 1
        if link.joint == "revolute":
            phi, om = phi + q[j], om + qd[j]
        else:
            ux, uy = P[f"ux_{k}"], P[f"uy_{k}"]
            cs, sn = sp.cos(phi), sp.sin(phi)
            dx, dy = cs * ux - sn * uy, sn * ux + cs * uy  # direction in the base frame
            px_dot, py_dot = px_dot + qd[j] * dx - om * q[j] * dy, py_dot + qd[j] * dy + om * q[j] * dx
        cs, sn = sp.cos(phi), sp.sin(phi)
        frames[k] = (phi, px_dot, py_dot, om)
        b = link.body
        if b.hub:
            mh = P[f"mh_{k}"]
            items.append((k, False, mh, mh * px_dot, mh * py_dot))
        if b.kind == "rigid":
            m, L, cx, cy = (P[f"{s}_{k}"] for s in ("m", "L", "cx", "cy"))
            rx, ry = cs * cx - sn * cy, sn * cx + cs * cy
            items.append((k, False, m, m * (px_dot - om * ry), m * (py_dot + om * rx)))
            tx, ty = cs * L, sn * L
        else:
            mu, l, r = (P[f"{s}_{k}"] for s in ("mu", "l", "r"))
            s1 = mu * (r * l + l**2 / 2)
            items.append((k, False, mu * l, mu * l * px_dot - om * sn * s1, mu * l * py_dot + om * cs * s1))
            tx, ty = cs * (r + l), sn * (r + l)
        px_dot, py_dot = px_dot - om * ty, py_dot + om * tx
        if b.payload:
            me = P[f"mE_{k}"]
            items.append((k, True, me, me * px_dot, me * py_dot))

    def dt(expr):
        return sum(sp.diff(expr, v) * vd for v, vd in zip(q[n_act:], qd[n_act:]))

    T, V = 0, 0
    e0 = n_act
    for k, link in enumerate(structure, start=1):
        b = link.body
        if b.kind == "rigid":
            continue
        qe = q[e0:e0 + b.n_modes]
        e0 += b.n_modes
        if not b.geometric_stiffness:
            continue
        phi, fx, fy, om = frames[k]
        cs, sn = sp.cos(phi), sp.sin(phi)
        vx, vy = cs * fx + sn * fy, cs * fy - sn * fx
        mu, r = P[f"mu_{k}"], P[f"r_{k}"]
        U, Ux, ul = (-_quad(P, s, k, qe, qe) / 2 for s in ("Gu", "Gx", "S"))
        out = [it for it in items if it[0] > k or (it[0] == k and it[1])]
        m_out = sum(it[2] for it in out)
        pxo, pyo = sum(it[3] for it in out), sum(it[4] for it in out)
        pox, poy = cs * pxo + sn * pyo, cs * pyo - sn * pxo
        T += mu * (vx * dt(U) + vy * om * U + om**2 * (r * U + Ux)) + pox * dt(ul) + poy * om * ul
        V -= (P["gx"] * cs + P["gy"] * sn) * (mu * U + m_out * ul)
    return T, V


# ----------------------------------------------------------------------------
# code generation
# ----------------------------------------------------------------------------


def _emit(prog, name, args, binds, outputs, alloc, scalar=False):
    """Source of one vectorized function (or, with ``scalar``, one on Python floats).

    Parameters
    ----------
    prog : _Program
        The temporaries the outputs are written in; those they need are emitted, in order.
    name : str
    args : str
        The argument list.
    binds : dict
        symbol -> source expression (e.g. ``q[:, 0]``), bound when used.
    outputs : list of (target, sympy expression)
    alloc : list of str
        Lines allocating the outputs (before the assignments).
    scalar : bool
        Print with the ``math`` module, for one state at a time (the nonlinear
        integrators call the model per state, where numpy's per-call overhead dominates).
    """
    from sympy.printing.numpy import NumPyPrinter
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({"fully_qualified_modules": True}) if scalar else \
        NumPyPrinter({"fully_qualified_modules": True})
    outputs = [(t, e) for t, e in outputs if e != 0]
    defs = prog.needed([e for _, e in outputs])
    # a temporary used once is written into its use: its array is then freed at once, instead of
    # every intermediate array staying alive (and out of the cache) until the function returns
    uses = {}
    for e in [e for _, e in defs] + [e for _, e in outputs]:
        for x in e.free_symbols:
            uses[x] = uses.get(x, 0) + 1
    inline, kept = {}, []
    for sym, e in defs:
        e = e.xreplace({x: inline[x] for x in e.free_symbols if x in inline})
        if uses[sym] == 1:
            inline[sym] = e
        else:
            kept.append((sym, e))
    outputs = [(t, e.xreplace({x: inline[x] for x in e.free_symbols if x in inline})) for t, e in outputs]
    used = set()
    for e in [e for _, e in kept] + [e for _, e in outputs]:
        used |= e.free_symbols
    lines = [f"def {name}({args}):"]
    for sym, src in binds.items():
        if sym in used:
            lines.append(f"    {sym.name} = {src}")
    for sym, e in kept:
        lines.append(f"    {sym.name} = {printer.doprint(e)}")
    lines += [f"    {a}" for a in alloc]
    for target, e in outputs:
        lines.append(f"    {target} = {printer.doprint(e)}")
    return "\n".join(lines)


def _derive(structure):
    """The chain's equations as expressions of one program: M, b, V, the tip and M_L, C_L, K_L, h_L."""
    import sympy as sp

    q, qd, qdd, P = _symbols(structure)
    n_act = len(structure)
    n = len(q)
    prog = _Program(q + qd + qdd)
    ex = _Exprs(prog)
    alpha = [P[f"alpha_{i + 1}"] if i < n_act else 0 for i in range(n)]

    # the nonlinear equations: M(q) qdd + b(q, qd) = Q
    Mt, bt = _mass_and_bias(ex, _bodies(structure, P, ex, list(q), list(qd)), n)
    # strain: 1/2 EI q_e^T k* q_e per flexible body
    strain, stiff = 0, [[0] * n for _ in range(n)]
    e0 = n_act
    for k, link in enumerate(structure, start=1):
        nm = link.body.n_modes
        for i in range(nm):
            for jj in range(nm):
                stiff[e0 + i][e0 + jj] = P[f"EI_{k}"] * P[f"k_{k}_{min(i, jj) + 1}_{max(i, jj) + 1}"]
        strain += P[f"EI_{k}"] * _quad(P, "k", k, q[e0:e0 + nm], q[e0:e0 + nm]) / 2 if nm else 0
        e0 += nm
    for i in range(n):
        bt[i].append(alpha[i] * qd[i] + sum(stiff[i][jj] * q[jj] for jj in range(n)))
    V, _ = _positions(structure, P, ex, q)
    V = V + strain
    tip = _positions(structure, P, ex, q, foreshortening=True)[1]

    # about the fundamental motion: first-order values (q_e = qd_e = qdd_e = 0)
    du = _Duals(prog)
    ref = [[du.variable(v[i], v[i] if i < n_act else sp.S.Zero) for i in range(n)] for v in (q, qd, qdd)]
    E = _equations_at_reference(du, _bodies(structure, P, du, ref[0], ref[1]), n, ref[2])
    ML = [[E[i].d.get(qdd[j], 0) for j in range(n)] for i in range(n)]
    CL = [[E[i].d.get(qd[j], 0) + (alpha[i] if i == j else 0) for j in range(n)] for i in range(n)]
    KL = [[E[i].d.get(q[j], 0) + stiff[i][j] for j in range(n)] for i in range(n)]
    hL = [-E[i].v for i in range(n_act, n)]

    if any(link.body.geometric_stiffness for link in structure):
        Tu, Vu = _axial_energies(structure, P, q, qd)
        dT = [sp.diff(Tu, v) for v in qd]
        Mu = [[sp.diff(dT[i], qd[j]) for j in range(n)] for i in range(n)]
        bu = [sum(sp.diff(dT[i], q[j]) * qd[j] for j in range(n)) - sp.diff(Tu, q[i]) + sp.diff(Vu, q[i])
              for i in range(n)]
        elastic = list(q[n_act:]) + list(qd[n_act:]) + list(qdd[n_act:])
        zero = {v: 0 for v in elastic}

        def at_reference(expr, var):
            """d expr / d var at q_e = qd_e = qdd_e = 0 (the other elastic variables zeroed first)."""
            if var not in zero:
                return sp.diff(expr.xreplace(zero), var)
            return sp.diff(expr.xreplace({v: 0 for v in elastic if v is not var}), var).xreplace({var: 0})

        Eu = [sum(Mu[i][j] * qdd[j] for j in range(n)) + bu[i] for i in range(n)]
        Ku = [[at_reference(Eu[i], q[j]) for j in range(n)] for i in range(n)]
        Cu = [[at_reference(Eu[i], qd[j]) for j in range(n)] for i in range(n)]
        # these terms are inline expressions: their common subexpressions become temporaries
        flat = [Vu] + bu + [Mu[i][j] for i in range(n) for j in range(i, n)] + [x for row in Ku + Cu for x in row]
        reps, flat = sp.cse(flat, symbols=sp.numbered_symbols("_u"))
        named = {}
        for sym, e in reps:
            named[sym] = prog.let(e.xreplace(named))
        flat = iter([prog.let(e.xreplace(named)) for e in flat])
        V = V + next(flat)
        for i in range(n):
            bt[i].append(next(flat))
        for i in range(n):
            for j in range(i, n):
                Mt[i][j].append(next(flat))
        for target in (KL, CL):  # in the order of flat: Ku, then Cu
            for i in range(n):
                for j in range(n):
                    target[i][j] = target[i][j] + next(flat)
    M = [[sp.Add(*Mt[i][j]) for j in range(n)] for i in range(n)]
    b = [sp.Add(*bt[i]) for i in range(n)]
    return prog, (q, qd, qdd, P), dict(M=M, b=b, V=V, tip=tip, ML=ML, CL=CL, KL=KL, hL=hL)


def _generate(structure) -> str:
    """Derive the chain's equations and return the source of the compiled module."""
    prog, (q, qd, qdd, P), eq = _derive(structure)
    n_act = len(structure)
    n = len(q)
    M, b, ML, CL, KL, hL = (eq[k] for k in ("M", "b", "ML", "CL", "KL", "hL"))
    names = parameter_names(structure)
    pbind = {P[nm]: f"p[{i}]" for i, nm in enumerate(names)}
    qbind = {v: f"q[:, {i}]" for i, v in enumerate(q)}
    qdbind = {v: f"qd[:, {i}]" for i, v in enumerate(qd)}
    qbind1 = {v: f"q[{i}]" for i, v in enumerate(q)}
    qdbind1 = {v: f"qd[{i}]" for i, v in enumerate(qd)}
    rbind = {**{q[i]: f"qa[:, {i}]" for i in range(n_act)}, **{qd[i]: f"qad[:, {i}]" for i in range(n_act)},
             **{qdd[i]: f"qadd[:, {i}]" for i in range(n_act)}}
    sym = [(i, j) for i in range(n) for j in range(i, n)]
    funcs = [
        _emit(prog, "mass", "q, p", {**qbind, **pbind},
              [(f"out[:, {i}, {j}]", M[i][j]) for i, j in sym],
              ["out = numpy.zeros((q.shape[0], %d, %d))" % (n, n)])
        + "\n    return _symmetrize(out)",
        _emit(prog, "bias", "q, qd, p", {**qbind, **qdbind, **pbind},
              [(f"out[:, {i}]", b[i]) for i in range(n)],
              ["out = numpy.zeros((q.shape[0], %d))" % n]) + "\n    return out",
        _emit(prog, "mass_1", "q, p", {**qbind1, **pbind},
              [(f"out[{i}][{j}]", M[i][j]) for i, j in sym],
              [f"out = [[0.0] * {n} for _ in range({n})]"], scalar=True)
        + "\n    return _symmetrize(numpy.array(out)[None])",
        _emit(prog, "bias_1", "q, qd, p", {**qbind1, **qdbind1, **pbind},
              [(f"out[{i}]", b[i]) for i in range(n)],
              [f"out = [0.0] * {n}"], scalar=True) + "\n    return numpy.array(out)[None]",
        _emit(prog, "linear", "qa, qad, qadd, p", {**rbind, **pbind},
              [(f"M[:, {i}, {j}]", ML[i][j]) for i, j in sym]
              + [(f"C[:, {i}, {j}]", CL[i][j]) for i in range(n) for j in range(n)]
              + [(f"K[:, {i}, {j}]", KL[i][j]) for i in range(n) for j in range(n)]
              + [(f"h[:, {n_act + i}]", hL[i]) for i in range(n - n_act)],
              ["nt = qa.shape[0]", f"M = numpy.zeros((nt, {n}, {n}))", f"C = numpy.zeros((nt, {n}, {n}))",
               f"K = numpy.zeros((nt, {n}, {n}))", f"h = numpy.zeros((nt, {n}))"])
        + "\n    return _symmetrize(M), C, K, h",
        _emit(prog, "potential", "q, p", {**qbind, **pbind}, [("out[:]", eq["V"])],
              ["out = numpy.zeros(q.shape[0])"]) + "\n    return out",
        _emit(prog, "tip", "q, p", {**qbind, **pbind}, [("x[:]", eq["tip"][0]), ("y[:]", eq["tip"][1])],
              ["x = numpy.zeros(q.shape[0])", "y = numpy.zeros(q.shape[0])"]) + "\n    return x, y",
    ]
    head = (
        '"""Generated by flexstudy.models.symbolic for the chain structure\n'
        f"{tuple(structure)!r}\n"
        f'(coordinates: {n_act} joint(s), {n - n_act} elastic; parameters: {", ".join(names)})."""\n'
        "import math\n"
        "import numpy\n\n\n"
        "def _symmetrize(a):\n"
        "    iu = numpy.triu_indices(a.shape[-1], 1)\n"
        "    a[:, iu[1], iu[0]] = a[:, iu[0], iu[1]]\n"
        "    return a\n"
    )
    return head + "\n\n" + "\n\n\n".join(funcs) + "\n"



@dataclass(frozen=True)
class CompiledChain:
    """The compiled equations of one chain structure.

    Every function is vectorized over its first axis (time nodes or states) and
    takes the parameter vector ``p`` (ordered as :func:`parameter_names`) last.

    Attributes
    ----------
    mass : callable
        ``mass(q, p)`` -> :math:`M(q)`, (nt, n, n).
    bias : callable
        ``bias(q, qd, p)`` -> :math:`b(q, \\dot q)`, (nt, n).
    mass_1, bias_1 : callable
        The same for one state given as lists of floats (``p`` a list too); (1, n, n) and (1, n).
    linear : callable
        ``linear(qa, qad, qadd, p)`` -> :math:`M_L, C_L, K_L` (nt, n, n), :math:`h_L` (nt, n),
        from the joint coordinates of the fundamental motion (nt, A).
    potential : callable
        ``potential(q, p)`` -> V (nt,), J.
    tip : callable
        ``tip(q, p)`` -> x, y (nt,), m.
    key : str
        The cache key.
    source : str
        The generated module's source.
    """

    mass: object
    bias: object
    mass_1: object
    bias_1: object
    linear: object
    potential: object
    tip: object
    key: str
    source: str


_MEMORY: dict = {}


def _load(source: str, key: str) -> CompiledChain:
    ns: dict = {}
    exec(compile(source, f"<flexstudy chain {key}>", "exec"), ns)  # noqa: S102 - our own generated code
    return CompiledChain(ns["mass"], ns["bias"], ns["mass_1"], ns["bias_1"], ns["linear"], ns["potential"], ns["tip"],
                         key, source)


def compile_chain(structure) -> CompiledChain:
    """Derive (or fetch from the cache) the compiled equations of a chain structure.

    Parameters
    ----------
    structure : sequence of LinkStructure

    Returns
    -------
    CompiledChain
    """
    structure = tuple(structure)
    key = structure_key(structure)
    hit = _MEMORY.get(key)
    if hit is not None:
        return hit
    folder = cache_dir()
    path = None if folder is None else folder / f"chain_{key}.py"
    source = None
    if path is not None and path.is_file():
        source = path.read_text()
    if source is None:
        source = _generate(structure)
        if path is not None:
            try:
                write_atomic(path, source)
            except OSError:  # a read-only cache is not an error: the derivation is simply redone
                pass
    out = _MEMORY[key] = _load(source, key)
    return out
