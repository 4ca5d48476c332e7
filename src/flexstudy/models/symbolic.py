"""Symbolic derivation of a planar flexible chain's equations of motion, compiled to numpy.

A chain is a sequence of links ``(joint, body)`` from a fixed base.  Joint k is
revolute (it turns the frame by :math:`q_k`) or prismatic (it moves the frame by
:math:`q_k` along a unit vector :math:`(u_x, u_y)` of the previous frame).  Body k
is rigid (mass, length L to the next joint along its x axis, centre of mass
:math:`(c_x, c_y)`, inertia about it) or a flexible Euler-Bernoulli beam clamped at
radius r of an optional hub, whose points sit at (floating frame, assumed modes,
single-link eq. 1)

.. math::
    s(x) = \\big(r + x + u(x),\\; w(x)\\big),\\qquad w = \\sum_i X_i(x) q_{ei},\\qquad
    u(x) = -\\tfrac12\\int_0^x w'^2 d\\xi ,

with the second-order axial shortening u kept only under the body option
``geometric_stiffness``.  The next joint sits at the deformed tip s(l) and its
frame turns with the tip slope :math:`w'(l)`; a tip payload (mass, rotary inertia)
and a hub (mass, inertia) are optional.

The kinetic and potential energies are expanded to **second order in the elastic
coordinates** :math:`(q_e, \\dot q_e)` and kept exact in the joint coordinates (the
assumed-mode Lagrangian the linearization needs; exact for an arm that ends with
its only flexible link and no axial shortening, as both papers' arms do).  The
expansion is carried out with truncated power series ("jets") in a bookkeeping
parameter :math:`\\varepsilon` (:math:`q_e \\to \\varepsilon q_e`).  Per flexible body,
with :math:`\\mu = \\rho A`, the modal integrals enter as parameters:

.. math::
    T_b = \\tfrac12\\mu l\\,|\\dot p|^2 + \\dot p\\cdot\\frac{d}{dt}(R S_1) + \\tfrac12\\dot\\varphi^2 I_s
          + \\dot\\varphi\\,\\mu(rC + D)^T\\dot q_e + \\tfrac12\\mu\\dot q_e^T m\\dot q_e,

.. math::
    S_1 = \\mu\\Big(rl + \\tfrac{l^2}{2} - \\tfrac12 q_e^TG_uq_e,\\; C^Tq_e\\Big),\\quad
    I_s = \\mu\\Big(r^2l + rl^2 + \\tfrac{l^3}{3} + q_e^Tmq_e - q_e^T(rG_u + G_x)q_e\\Big),

.. math::
    V_b = -\\mathbf g\\cdot(\\mu l\\,p + R S_1) + \\tfrac12 EI\\, q_e^Tk^*q_e,

with :math:`G_u = \\int(l-x)X'X'^Tdx`, :math:`G_x = \\int\\tfrac12(l^2-x^2)X'X'^Tdx`,
:math:`S = \\int X'X'^Tdx` (:math:`u(l) = -\\tfrac12 q_e^TSq_e`) and the constants of
:mod:`flexstudy.modes`.  Lagrange's equations
:math:`\\frac{d}{dt}\\partial_{\\dot q}T - \\partial_qT + \\partial_qV + \\alpha\\dot q = Q`
give :math:`M(q)\\ddot q + b(q,\\dot q) = Q`; the linearization about the
fundamental motion (:math:`q_e^R = 0`) is exact symbolic differentiation:
:math:`M_L = M(q^R)`, :math:`C_L = \\partial b/\\partial\\dot q`,
:math:`K_L = \\partial(M\\ddot q^R + b)/\\partial q`, and
:math:`h_L = -(M\\ddot q^R + b)` on the elastic rows (0 on the actuated rows, whose
residual is the rigid actuator force).

Everything is derived with symbolic parameters, so the result depends only on the
chain's *structure* (joint types, body kinds, numbers of modes, options); it is
common-subexpression-eliminated, printed as vectorized numpy source and cached in
memory and on disk (keyed by a hash of the structure, this module's source and the
SymPy version), so a model is derived once per structure and machine.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..cache import CACHE_ENV, cache_dir  # noqa: F401  (re-exported)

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
        Keep the axial shortening u in the energies (flexible bodies).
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
# truncated power series in the elastic bookkeeping parameter
# ----------------------------------------------------------------------------


class _Jet:
    """:math:`c_0 + \\varepsilon c_1 + \\varepsilon^2 c_2`, products truncated after :math:`\\varepsilon^2`."""

    __slots__ = ("c",)

    def __init__(self, c0=0, c1=0, c2=0):
        import sympy as sp

        self.c = (sp.sympify(c0), sp.sympify(c1), sp.sympify(c2))

    @staticmethod
    def lift(x):
        return x if isinstance(x, _Jet) else _Jet(x)

    def __add__(self, o):
        o = _Jet.lift(o)
        return _Jet(*(a + b for a, b in zip(self.c, o.c)))

    __radd__ = __add__

    def __neg__(self):
        return _Jet(*(-a for a in self.c))

    def __sub__(self, o):
        return self + (-_Jet.lift(o))

    def __rsub__(self, o):
        return _Jet.lift(o) - self

    def __mul__(self, o):
        o = _Jet.lift(o)
        a, b = self.c, o.c
        return _Jet(a[0] * b[0], a[0] * b[1] + a[1] * b[0], a[0] * b[2] + a[1] * b[1] + a[2] * b[0])

    __rmul__ = __mul__

    def total(self):
        return self.c[0] + self.c[1] + self.c[2]


def _jcos(j):
    import sympy as sp

    a, b, c = j.c
    return _Jet(sp.cos(a), -sp.sin(a) * b, -sp.sin(a) * c - sp.cos(a) * b**2 / 2)


def _jsin(j):
    import sympy as sp

    a, b, c = j.c
    return _Jet(sp.sin(a), sp.cos(a) * b, sp.cos(a) * c - sp.sin(a) * b**2 / 2)


# ----------------------------------------------------------------------------
# the chain's energies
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


def _energies(structure, q, qd, P, exact=False):
    """Kinetic and potential energy (second order in the elastic coordinates) and the tip.

    The velocities are propagated along the chain in each body's own frame (as in a
    recursive Newton-Euler pass), so the kinetic energy holds only the trigonometry
    of the *relative* rotations; the positions (for gravity and the tip) are
    propagated in the base frame.  With ``exact=True`` only the tip position is
    returned, with exact (not truncated) trigonometry of the slopes and u kept where
    ``foreshortening`` is set.
    """
    import sympy as sp

    n_act = len(structure)
    g = (P["gx"], P["gy"])
    half = sp.Rational(1, 2)

    def dt(expr):
        """Time derivative of an expression of the elastic coordinates."""
        return sum(sp.diff(expr, qi) * qdi for qi, qdi in zip(q[n_act:], qd[n_act:]))

    if exact:
        J = lambda c0, c1=0, c2=0: c0 + c1 + c2  # noqa: E731
        cos, sin = sp.cos, sp.sin
    else:
        J = _Jet
        cos, sin = _jcos, _jsin
    px, py, phi = J(0), J(0), J(0)          # base-frame position and angle of the current frame
    vx, vy, om = _Jet(0), _Jet(0), _Jet(0)  # its velocity (in its own axes) and angular velocity
    T, V = _Jet(0), _Jet(0)
    e0 = n_act
    for k, link in enumerate(structure, start=1):
        qj, qdj = q[k - 1], qd[k - 1]
        if link.joint == "revolute":
            phi = phi + J(qj)
            if not exact:
                cj, sj = sp.cos(qj), sp.sin(qj)
                vx, vy = cj * vx + sj * vy, cj * vy - sj * vx
                om = om + qdj
        else:
            ux, uy = P[f"ux_{k}"], P[f"uy_{k}"]
            c, s = cos(phi), sin(phi)
            px = px + (c * ux - s * uy) * qj
            py = py + (s * ux + c * uy) * qj
            if not exact:
                vx = vx + qdj * ux - om * qj * uy
                vy = vy + qdj * uy + om * qj * ux
        c, s = cos(phi), sin(phi)
        b = link.body
        if b.hub and not exact:
            mh, jh = P[f"mh_{k}"], P[f"Jh_{k}"]
            T = T + half * mh * (vx * vx + vy * vy) + half * jh * om * om
            V = V - mh * (g[0] * px + g[1] * py)
        if b.kind == "rigid":
            L = P[f"L_{k}"]
            if not exact:
                m, cx, cy, jc = P[f"m_{k}"], P[f"cx_{k}"], P[f"cy_{k}"], P[f"J_{k}"]
                vcx, vcy = vx - om * cy, vy + om * cx
                T = T + half * m * (vcx * vcx + vcy * vcy) + half * jc * om * om
                V = V - m * (g[0] * (px + c * cx - s * cy) + g[1] * (py + s * cx + c * cy))
            sx, sy, sdx, sdy, theta = J(L), J(0), _Jet(0), _Jet(0), J(0)
        else:
            nm = b.n_modes
            qe, qed = q[e0:e0 + nm], qd[e0:e0 + nm]
            e0 += nm
            mu, l, r, ei = P[f"mu_{k}"], P[f"l_{k}"], P[f"r_{k}"], P[f"EI_{k}"]
            w_l = sum(P[f"X_{k}_{i + 1}"] * qe[i] for i in range(nm))
            wp_l = sum(P[f"Xp_{k}_{i + 1}"] * qe[i] for i in range(nm))
            keep_u = b.foreshortening if exact else b.geometric_stiffness
            u_l = -_quad(P, "S", k, qe, qe) / 2 if keep_u else 0
            if not exact:
                int_u = -_quad(P, "Gu", k, qe, qe) / 2 if b.geometric_stiffness else 0
                int_xu = -_quad(P, "Gx", k, qe, qe) / 2 if b.geometric_stiffness else 0
                cq = sum(P[f"C_{k}_{i + 1}"] * qe[i] for i in range(nm))
                s1x, s1y = _Jet(mu * (r * l + l**2 / 2), 0, mu * int_u), _Jet(0, mu * cq, 0)
                s1xd, s1yd = _Jet(0, 0, mu * dt(int_u)), _Jet(0, mu * dt(cq), 0)
                i_s = _Jet(mu * (r**2 * l + r * l**2 + l**3 / 3), 0,
                           mu * _quad(P, "m", k, qe, qe) + 2 * mu * (r * int_u + int_xu))
                h = _Jet(0, mu * sum((r * P[f"C_{k}_{i + 1}"] + P[f"D_{k}_{i + 1}"]) * qed[i] for i in range(nm)), 0)
                # T_b = 1/2 mu l |v|^2 + v . (om J S1 + S1') + 1/2 om^2 I_s + om H + 1/2 mu qed^T m qed
                T = (T + half * mu * l * (vx * vx + vy * vy) + vx * (s1xd - om * s1y) + vy * (s1yd + om * s1x)
                     + half * om * om * i_s + om * h + _Jet(0, 0, half * mu * _quad(P, "m", k, qed, qed)))
                V = (V - g[0] * (mu * l * px + c * s1x - s * s1y) - g[1] * (mu * l * py + s * s1x + c * s1y)
                     + _Jet(0, 0, half * ei * _quad(P, "k", k, qe, qe)))
                sdx, sdy = _Jet(0, 0, dt(u_l)), _Jet(0, dt(w_l), 0)
            sx, sy, theta = J(r + l, 0, u_l), J(0, w_l, 0), J(0, wp_l, 0)
        px = px + c * sx - s * sy
        py = py + s * sx + c * sy
        phi = phi + theta
        if exact:
            continue
        # the end point: velocity in the body's axes, then the next frame turned by the tip slope
        vtx, vty = vx - om * sy + sdx, vy + om * sx + sdy
        om = om + _Jet(*(dt(ci) for ci in theta.c))
        if b.payload:
            me, je = P[f"mE_{k}"], P[f"JE_{k}"]
            T = T + half * me * (vtx * vtx + vty * vty) + half * je * om * om
            V = V - me * (g[0] * px + g[1] * py)
        ct, st = _jcos(theta), _jsin(theta)
        vx, vy = ct * vtx + st * vty, ct * vty - st * vtx
    if exact:
        return px, py
    return T.total(), V.total(), (px.total(), py.total())


def _quadratic_form(expr, v):
    """The symmetric matrix A of an expanded quadratic form :math:`\\tfrac12 v^TAv`."""
    import sympy as sp

    index = {s: i for i, s in enumerate(v)}
    n = len(v)
    terms = [[[] for _ in range(n)] for _ in range(n)]
    for term in sp.Add.make_args(expr):
        hits, rest = [], []
        for f in sp.Mul.make_args(term):
            base, ex = f.as_base_exp()
            if base in index:
                hits += [index[base]] * int(ex)
            else:
                rest.append(f)
        if len(hits) != 2:
            raise ValueError(f"kinetic energy term {term} is not quadratic in the velocities")
        i, j = sorted(hits)
        c = sp.Mul(*rest)
        terms[i][j].append(2 * c if i == j else c)
    A = [[sp.S.Zero] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            A[i][j] = A[j][i] = sp.Add(*terms[i][j])
    return A


# ----------------------------------------------------------------------------
# code generation
# ----------------------------------------------------------------------------


def _emit(name, args, binds, outputs, alloc, scalar=False):
    """Source of one vectorized function (or, with ``scalar``, one on Python floats).

    Parameters
    ----------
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
    import sympy as sp
    from sympy.printing.numpy import NumPyPrinter
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({"fully_qualified_modules": True}) if scalar else \
        NumPyPrinter({"fully_qualified_modules": True})
    exprs = [e for _, e in outputs]
    reps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
    used = set()
    for e in [r for _, r in reps] + reduced:
        used |= {s for s in e.free_symbols}
    lines = [f"def {name}({args}):"]
    for sym, src in binds.items():
        if sym in used:
            lines.append(f"    {sym.name} = {src}")
    for sym, e in reps:
        lines.append(f"    {sym.name} = {printer.doprint(e)}")
    lines += [f"    {a}" for a in alloc]
    for (target, _), e in zip(outputs, reduced):
        if e != 0:
            lines.append(f"    {target} = {printer.doprint(e)}")
    return "\n".join(lines)


def _generate(structure) -> str:
    """Derive the chain's equations and return the source of the compiled module."""
    import sympy as sp

    q, qd, qdd, P = _symbols(structure)
    n_act = len(structure)
    n = len(q)
    T, V, _ = _energies(structure, q, qd, P)
    tip = _energies(structure, q, qd, P, exact=True)

    # M(q): T is a quadratic form in qd; read its coefficients off the expanded polynomial
    M = _quadratic_form(sp.expand(T), qd)
    # dM[k][i][j] = dM_ij / dq_k, only where M_ij depends on q_k
    dM = [[[sp.diff(M[i][j], q[k]) if q[k] in M[i][j].free_symbols else sp.S.Zero for j in range(n)]
           for i in range(n)] for k in range(n)]
    V = sp.expand(V)
    dV = [sp.diff(V, v) for v in q]
    alpha = [P[f"alpha_{i + 1}"] if i < n_act else 0 for i in range(n)]

    def lagrange_rows(qdot):
        """b_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) qd_j qd_k + dV/dq_i + alpha_i qd_i (Christoffel form)."""
        out = []
        for i in range(n):
            terms = [(dM[k][i][j] - dM[i][j][k] / 2) * qdot[j] * qdot[k]
                     for j in range(n) for k in range(n) if qdot[j] != 0 and qdot[k] != 0]
            out.append(sp.Add(*terms) + dV[i] + alpha[i] * qdot[i])
        return out

    bias = lagrange_rows(qd)

    elastic = list(q[n_act:]) + list(qd[n_act:]) + list(qdd[n_act:])
    zero = {v: 0 for v in elastic}

    def derivative_at_reference(expr, var):
        """d expr / d var at q_e = qd_e = qdd_e = 0: the other elastic variables are zeroed first
        (exact, and it keeps the differentiated expressions small)."""
        if var not in zero:
            return sp.diff(expr.xreplace(zero), var)
        return sp.diff(expr.xreplace({v: 0 for v in elastic if v is not var}), var).xreplace({var: 0})

    # about the fundamental motion the elastic velocities and accelerations vanish
    qd_ref = [qd[i] if i < n_act else 0 for i in range(n)]
    b_ref = lagrange_rows(qd_ref)
    E_ref = [sp.Add(*[M[i][j] * qdd[j] for j in range(n_act)]) + b_ref[i] for i in range(n)]
    ML = [[M[i][j].xreplace(zero) for j in range(n)] for i in range(n)]
    # C_L = db/dqd = sum_k (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qd_k + alpha
    CL = [[(sp.Add(*[(dM[k][i][j] + dM[j][i][k] - dM[i][j][k]) * qd[k] for k in range(n_act)])
            .xreplace(zero) + (alpha[i] if i == j else 0)) for j in range(n)] for i in range(n)]
    KL = [[derivative_at_reference(E_ref[i], q[j]) for j in range(n)] for i in range(n)]
    hL = [-E_ref[i].xreplace(zero) for i in range(n_act, n)]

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
        _emit("mass", "q, p", {**qbind, **pbind},
              [(f"out[:, {i}, {j}]", M[i][j]) for i, j in sym],
              ["out = numpy.zeros((q.shape[0], %d, %d))" % (n, n)])
        + "\n    return _symmetrize(out)",
        _emit("bias", "q, qd, p", {**qbind, **qdbind, **pbind},
              [(f"out[:, {i}]", bias[i]) for i in range(n)],
              ["out = numpy.zeros((q.shape[0], %d))" % n]) + "\n    return out",
        _emit("mass_1", "q, p", {**qbind1, **pbind},
              [(f"out[{i}][{j}]", M[i][j]) for i, j in sym],
              [f"out = [[0.0] * {n} for _ in range({n})]"], scalar=True)
        + "\n    return _symmetrize(numpy.array(out)[None])",
        _emit("bias_1", "q, qd, p", {**qbind1, **qdbind1, **pbind},
              [(f"out[{i}]", bias[i]) for i in range(n)],
              [f"out = [0.0] * {n}"], scalar=True) + "\n    return numpy.array(out)[None]",
        _emit("linear", "qa, qad, qadd, p", {**rbind, **pbind},
              [(f"M[:, {i}, {j}]", ML[i][j]) for i, j in sym]
              + [(f"C[:, {i}, {j}]", CL[i][j]) for i in range(n) for j in range(n)]
              + [(f"K[:, {i}, {j}]", KL[i][j]) for i in range(n) for j in range(n)]
              + [(f"h[:, {n_act + i}]", hL[i]) for i in range(n - n_act)],
              ["nt = qa.shape[0]", f"M = numpy.zeros((nt, {n}, {n}))", f"C = numpy.zeros((nt, {n}, {n}))",
               f"K = numpy.zeros((nt, {n}, {n}))", f"h = numpy.zeros((nt, {n}))"])
        + "\n    return _symmetrize(M), C, K, h",
        _emit("potential", "q, p", {**qbind, **pbind}, [("out[:]", V)],
              ["out = numpy.zeros(q.shape[0])"]) + "\n    return out",
        _emit("tip", "q, p", {**qbind, **pbind}, [("x[:]", tip[0]), ("y[:]", tip[1])],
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
                path.parent.mkdir(parents=True, exist_ok=True)
                fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
                with os.fdopen(fd, "w") as fh:
                    fh.write(source)
                os.replace(tmp, path)
            except OSError:  # a read-only cache is not an error: the derivation is simply redone
                pass
    out = _MEMORY[key] = _load(source, key)
    return out
